"""The unified camera model (Mei & Rives 2007) and the double-sphere model
(Usenko, Demmel & Cremers 2018).

UCM, parameters ``fx, fy, xi``::

    d = |X|;  u = fx x / (z + xi d) + cx;  v = fy y / (z + xi d) + cy

``xi = 0`` is a pinhole, ``xi = 1`` the stereographic projection (with
``f = 2 f_stereo``).  Rays project while ``z + xi d > 0`` and the image
radius grows while ``1 + xi cos(theta) > 0``.

Double sphere, parameters ``fx, fy, xi, alpha``::

    d1 = |X|;  d2 = |(x, y, xi d1 + z)|
    u = fx x / (alpha d2 + (1 - alpha)(xi d1 + z)) + cx   (v likewise)

with the closed-form inverse of the paper (eq. 50).
"""
from __future__ import annotations

import numpy as np

from core.lens.base import LensModel, LensSpecError


class UnifiedCamera(LensModel):
    """Mei's unified camera model (xi form)."""

    name = "ucm"
    param_names = ("fx", "fy", "xi")
    param_doc = {"fx": "focal length x (px)", "fy": "focal length y (px)",
                 "xi": "mirror parameter (distance of the projection centre from the sphere centre)"}
    max_fov_deg = 360.0

    def _validate(self):
        super()._validate()
        if self.xi < 0:
            raise LensSpecError(f"{self.name}: xi must be >= 0, got {self.xi:g}")
        self._check_monotonic()

    def _project(self, d):
        den = d[:, 2] + self.xi  # |d| = 1
        ok = den > 0
        cx, cy = self.principal_point
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.stack([cx + self.fx * d[:, 0] / den, cy + self.fy * d[:, 1] / den], 1), ok

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        mx = (u - cx) / self.fx
        my = (v - cy) / self.fy
        r2 = mx * mx + my * my
        disc = 1.0 + (1.0 - self.xi * self.xi) * r2
        ok = disc >= 0
        k = (self.xi + ops.sqrt(ops.maximum(disc, 0.0))) / (r2 + 1.0)
        return k * mx, k * my, k - self.xi, ok


class DoubleSphere(LensModel):
    """Usenko et al.'s double-sphere model."""

    name = "double_sphere"
    param_names = ("fx", "fy", "xi", "alpha")
    param_doc = {"fx": "focal length x (px)", "fy": "focal length y (px)",
                 "xi": "distance between the two unit spheres' centres",
                 "alpha": "mixing between the second sphere and the pinhole, in [0, 1]"}
    max_fov_deg = 360.0

    def _validate(self):
        super()._validate()
        if not (0.0 <= self.alpha <= 1.0):
            raise LensSpecError(f"{self.name}: alpha must be in [0, 1], got {self.alpha:g}")
        self._check_monotonic()

    def _project(self, d):
        xi, a = self.xi, self.alpha
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        d1 = 1.0
        zz = xi * d1 + z
        d2 = np.sqrt(x * x + y * y + zz * zz)
        den = a * d2 + (1 - a) * zz
        w1 = a / (1 - a) if a <= 0.5 else (1 - a) / a
        w2 = (w1 + xi) / np.sqrt(2 * w1 * xi + xi * xi + 1)
        ok = (z > -w2 * d1) & (den > 0)
        cx, cy = self.principal_point
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.stack([cx + self.fx * x / den, cy + self.fy * y / den], 1), ok

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        xi, a = self.xi, self.alpha
        mx = (u - cx) / self.fx
        my = (v - cy) / self.fy
        r2 = mx * mx + my * my
        q = 1.0 - (2 * a - 1) * r2
        ok = q >= 0
        mz = (1.0 - a * a * r2) / (a * ops.sqrt(ops.maximum(q, 0.0)) + 1.0 - a)
        disc = mz * mz + (1.0 - xi * xi) * r2
        ok = ok & (disc >= 0)
        k = (mz * xi + ops.sqrt(ops.maximum(disc, 0.0))) / (mz * mz + r2)
        return k * mx, k * my, k * mz - xi, ok
