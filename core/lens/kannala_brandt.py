"""Kannala–Brandt, as OpenCV's ``cv2.fisheye`` model.

``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``,
``u = cx + fx theta_d cos(phi)``, ``v = cy + fy theta_d sin(phi)`` (no skew).
With ``k1..k4 = 0`` and ``fx = fy = f`` it is the equidistant model.  Unlike
``cv2.fisheye`` (which works on ``x/z`` and so stops at 90 deg) ``theta`` is
taken from the ray itself, so the model holds beyond 180 deg.
"""
from __future__ import annotations

import numpy as np

from core.lens.base import LensModel, LensSpecError

#: fixed Newton iterations of the image-to-ray inverse (shared by numpy and Dr.Jit)
NEWTON_ITERS = 12


class KannalaBrandt(LensModel):
    """OpenCV fisheye / Kannala–Brandt model (parameters ``fx, fy, k1..k4``)."""

    name = "kannala_brandt"
    param_names = ("fx", "fy", "k1", "k2", "k3", "k4")
    param_doc = {"fx": "focal length x (px)", "fy": "focal length y (px)",
                 "k1": "theta^3 coefficient", "k2": "theta^5 coefficient",
                 "k3": "theta^7 coefficient", "k4": "theta^9 coefficient"}
    param_defaults = {"k1": 0.0, "k2": 0.0, "k3": 0.0, "k4": 0.0}
    max_fov_deg = 360.0

    def theta_d(self, theta):
        t2 = theta * theta
        return theta * (1.0 + t2 * (self.k1 + t2 * (self.k2 + t2 * (self.k3 + t2 * self.k4))))

    def dtheta_d(self, theta):
        t2 = theta * theta
        return 1.0 + t2 * (3 * self.k1 + t2 * (5 * self.k2 + t2 * (7 * self.k3 + t2 * 9 * self.k4)))

    def _validate(self):
        super()._validate()
        th = np.linspace(0.0, self.theta_max, 4097)
        bad = self.dtheta_d(th) <= 0
        if np.any(bad):
            raise LensSpecError(
                f"{self.name}: theta_d(theta) is not monotonic inside the requested field of view "
                f"(turns at theta = {np.degrees(th[bad][0]):.2f} deg of {self.fov_deg / 2:g})")
        self._td_max = float(self.theta_d(self.theta_max))

    def _project(self, d):
        rho = np.hypot(d[:, 0], d[:, 1])
        theta = np.arctan2(rho, d[:, 2])
        td = self.theta_d(theta)
        safe = np.where(rho > 0, rho, 1.0)
        cx, cy = self.principal_point
        return np.stack([cx + self.fx * td * d[:, 0] / safe, cy + self.fy * td * d[:, 1] / safe], 1), \
            np.ones(len(d), bool)

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        mx = (u - cx) / self.fx
        my = (v - cy) / self.fy
        td = ops.sqrt(mx * mx + my * my)
        ok = td <= self._td_max * (1 + 1e-9)
        # Newton on theta_d(theta) = td, clamped to [0, theta_max * 1.01]; the
        # model is monotonic there (checked in _validate).
        tmax = self.theta_max * 1.01
        theta = ops.minimum(td, tmax)
        for _ in range(NEWTON_ITERS):
            theta = theta - (self.theta_d(theta) - td) / self.dtheta_d(theta)
            theta = ops.minimum(ops.maximum(theta, 0.0), tmax)
        s = ops.sin(theta) / ops.maximum(td, 1e-30)
        return s * mx, s * my, ops.cos(theta), ok
