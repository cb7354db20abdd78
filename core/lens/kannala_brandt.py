"""Kannala–Brandt, as OpenCV's ``cv2.fisheye`` model.

``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``,
``u = cx + fx theta_d cos(phi)``, ``v = cy + fy theta_d sin(phi)`` (no skew).
With ``k1..k4 = 0`` and ``fx = fy = f`` it is the equidistant model.  Unlike
``cv2.fisheye`` (which works on ``x/z`` and so stops at 90 deg) ``theta`` is
taken from the ray itself, so the model holds beyond 180 deg.
"""
from __future__ import annotations

import math

import numpy as np

from core.lens.base import LensModel, Param, azimuth, fill_radius, focal, polar_jacobian
from core.lens.registry import register

#: fixed Newton iterations of the image-to-ray inverse (shared by numpy and Dr.Jit)
NEWTON_ITERS = 12
#: the inverse is a solution when ``|theta_d(theta) - td| <= NEWTON_TOL (1 + td)``: a float32 render kernel's
#: rounding stays far below it (0.003 px at f = 300 px), a member that cannot reach ``td`` misses by far more
NEWTON_TOL = 1e-5
#: the preset's distortion
PRESET_K = {"k1": -0.02, "k2": 0.003, "k3": -0.0005, "k4": 0.0}


@register
class KannalaBrandt(LensModel):
    """OpenCV fisheye / Kannala–Brandt model (parameters ``fx, fy, k1..k4``)."""

    name = "kannala_brandt"
    params_spec = (
        focal("fx", "focal length x (px)"), focal("fy", "focal length y (px)"),
        *(Param(f"k{i}", "distortion", f"theta^{2 * i + 1} coefficient", default=0.0) for i in range(1, 5)),
    )
    max_fov_deg = 360.0
    baseline = "theta_d = theta (1 + k1 theta^2 + .. + k4 theta^8) (fx fy k1..k4 + centre)"

    def theta_d(self, theta):
        t2 = theta * theta
        return theta * (1.0 + t2 * (self.k1 + t2 * (self.k2 + t2 * (self.k3 + t2 * self.k4))))

    def dtheta_d(self, theta):
        t2 = theta * theta
        return 1.0 + t2 * (3 * self.k1 + t2 * (5 * self.k2 + t2 * (7 * self.k3 + t2 * 9 * self.k4)))

    @classmethod
    def initial(cls, image_size, circle, theta):
        """Equidistant through the circle (``k = 0``)."""
        cx, cy, R = circle
        f = R * (1 / theta)
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"fx": f, "fy": f}, check=False)

    @classmethod
    def preset(cls, image_size, fov_deg, principal_point=None, R=None):
        R = fill_radius(image_size) if R is None else R
        t = math.radians(fov_deg) / 2.0
        k = PRESET_K
        td = t * (1 + k["k1"] * t**2 + k["k2"] * t**4 + k["k3"] * t**6)
        return cls(image_size, principal_point, fov_deg, {"fx": R / td, "fy": R / td, **k})

    def _derive(self):
        self._td_max = float(self.theta_d(self.theta_max)) if self.checked else np.inf

    def _project(self, d):
        rho = np.hypot(d[:, 0], d[:, 1])
        theta = np.arctan2(rho, d[:, 2])
        td = self.theta_d(theta)
        safe = np.where(rho > 0, rho, 1.0)
        cx, cy = self.principal_point
        return np.stack([cx + self.fx * td * d[:, 0] / safe, cy + self.fy * td * d[:, 1] / safe], 1), \
            np.ones(len(d), bool)

    def _project_jacobian(self, d):
        theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
        m, J = polar_jacobian(d, self.theta_d(theta), self.dtheta_d(theta))
        f = np.array([self.fx, self.fy])
        px = np.array(self.principal_point) + f * m
        unit = azimuth(d)
        Jp = np.zeros((len(d), 2, 6))
        Jp[:, 0, 0] = m[:, 0]
        Jp[:, 1, 1] = m[:, 1]
        for i in range(1, 5):  # d theta_d / d k_i = theta^(2i+1)
            Jp[:, :, 1 + i] = f * unit * (theta ** (2 * i + 1))[:, None]
        return px, f[None, :, None] * J, Jp

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        mx = (u - cx) / self.fx
        my = (v - cy) / self.fy
        td = ops.sqrt(mx * mx + my * my)
        ok = td <= self._td_max * (1 + 1e-9)
        # Newton on theta_d(theta) = td, clamped to [0, theta_max * 1.01]; a checked lens is monotonic
        # there.  An unchecked member (the fitter's) may not reach td: the residual says whether it did
        tmax = self.theta_max * 1.01
        theta = ops.minimum(td, tmax)
        for _ in range(NEWTON_ITERS):
            prev = theta
            theta = theta - (self.theta_d(theta) - td) / self.dtheta_d(theta)
            theta = ops.minimum(ops.maximum(theta, 0.0), tmax)
            if ops.settled(theta, prev):
                break
        ok = ok & (ops.abs(self.theta_d(theta) - td) <= NEWTON_TOL * (1.0 + td))
        s = ops.sin(theta) / ops.maximum(td, 1e-30)
        return s * mx, s * my, ops.cos(theta), ok
