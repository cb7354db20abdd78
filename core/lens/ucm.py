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

import math

import numpy as np

from core.lens.base import LensModel, LensSpecError, Param, fill_radius, focal
from core.lens.registry import register

_FXY = (focal("fx", "focal length x (px)"), focal("fy", "focal length y (px)"))


def _rational_jacobian(d, den, dden):
    """``m = (x, y) / den`` and ``dm/dd (N, 2, 3)`` from ``den`` and its gradient ``(N, 3)``."""
    m = d[:, :2] / den[:, None]
    J = np.zeros((len(d), 2, 3))
    J[:, 0, 0] = 1.0 / den
    J[:, 1, 1] = 1.0 / den
    J -= (m / den[:, None])[:, :, None] * dden[:, None, :]
    return m, J


@register
class UnifiedCamera(LensModel):
    """Mei's unified camera model (xi form)."""

    name = "ucm"
    params_spec = (*_FXY, Param("xi", "distortion", "mirror parameter (distance of the projection centre "
                                                    "from the sphere centre)", lower=0.0))
    max_fov_deg = 360.0
    baseline = "Mei's unified camera model (fx fy xi + centre)"

    @classmethod
    def initial(cls, image_size, circle, theta):
        """Stereographic through the circle (``xi = 1``)."""
        cx, cy, R = circle
        f = R * ((math.cos(theta) + 1) / math.sin(theta))
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"fx": f, "fy": f, "xi": 1.0}, check=False)

    @classmethod
    def preset(cls, image_size, fov_deg, principal_point=None, R=None):
        R = fill_radius(image_size) if R is None else R
        t, xi = math.radians(fov_deg) / 2.0, 0.9
        f = R * (math.cos(t) + xi) / math.sin(t)
        return cls(image_size, principal_point, fov_deg, {"fx": f, "xi": xi, "fy": f})

    def _validate(self):
        super()._validate()
        if self.xi < 0:
            raise LensSpecError(f"{self.name}: xi must be >= 0, got {self.xi:g}")

    def _project_jacobian(self, d):
        den = d[:, 2] + self.xi
        m, J = _rational_jacobian(d, den, d * self.xi + [0.0, 0.0, 1.0])
        f = np.array([self.fx, self.fy])
        Jp = np.zeros((len(d), 2, 3))
        Jp[:, 0, 0] = m[:, 0]
        Jp[:, 1, 1] = m[:, 1]
        Jp[:, :, 2] = -f * m / den[:, None]
        return np.array(self.principal_point) + f * m, f[None, :, None] * J, Jp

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


@register
class DoubleSphere(LensModel):
    """Usenko et al.'s double-sphere model."""

    name = "double_sphere"
    params_spec = (*_FXY,
                   Param("xi", "distortion", "distance between the two unit spheres' centres", lower=-1.0, upper=1.0),
                   Param("alpha", "distortion", "mixing between the second sphere and the pinhole, in [0, 1]",
                         lower=0.0, upper=1.0))
    max_fov_deg = 360.0
    baseline = "Usenko et al.'s double sphere (fx fy xi alpha + centre)"

    @classmethod
    def initial(cls, image_size, circle, theta):
        """Stereographic through the circle (``xi = 0``, ``alpha = 1/2``)."""
        cx, cy, R = circle
        f = R * (0.5 * (1 + math.cos(theta)) / math.sin(theta))
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"fx": f, "fy": f, "xi": 0.0, "alpha": 0.5}, check=False)

    @classmethod
    def preset(cls, image_size, fov_deg, principal_point=None, R=None):
        R = fill_radius(image_size) if R is None else R
        t, xi, a = math.radians(fov_deg) / 2.0, -0.2, 0.6
        x, z = math.sin(t), math.cos(t)
        d2 = math.sqrt(x * x + (xi + z) ** 2)
        f = R * (a * d2 + (1 - a) * (xi + z)) / x
        return cls(image_size, principal_point, fov_deg, {"fx": f, "fy": f, "xi": xi, "alpha": a})

    def _validate(self):
        super()._validate()
        if not (0.0 <= self.alpha <= 1.0):
            raise LensSpecError(f"{self.name}: alpha must be in [0, 1], got {self.alpha:g}")

    def _project_jacobian(self, d):
        xi, a = self.xi, self.alpha
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        zz = xi + z  # |d| = 1
        d2 = np.sqrt(x * x + y * y + zz * zz)
        den = a * d2 + (1 - a) * zz
        dzz = d * xi + [0.0, 0.0, 1.0]
        dd2 = (np.stack([x, y, np.zeros_like(x)], 1) + zz[:, None] * dzz) / d2[:, None]
        m, J = _rational_jacobian(d, den, a * dd2 + (1 - a) * dzz)
        f = np.array([self.fx, self.fy])
        Jp = np.zeros((len(d), 2, 4))
        Jp[:, 0, 0] = m[:, 0]
        Jp[:, 1, 1] = m[:, 1]
        dden_dxi = a * zz / d2 + (1 - a)
        Jp[:, :, 2] = -f * m * (dden_dxi / den)[:, None]
        Jp[:, :, 3] = -f * m * ((d2 - zz) / den)[:, None]
        return np.array(self.principal_point) + f * m, f[None, :, None] * J, Jp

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
