"""The four classical fisheye projections, ``r = f g(theta)`` with one focal length ``f`` (px).

========================  =========================  ======================
model                     image radius r(theta)      largest FOV
========================  =========================  ======================
``equidistant``           f * theta                  360 deg
``equisolid``             2 f sin(theta / 2)         360 deg (r peaks there)
``stereographic``         2 f tan(theta / 2)         < 360 deg
``orthographic``          f sin(theta)               180 deg
========================  =========================  ======================
"""
from __future__ import annotations

import math

import numpy as np

from core.lens.base import RadialLens
from core.lens.registry import register


@register
class Equidistant(RadialLens):
    """Equidistant (f-theta) projection: ``r = f * theta``."""

    name = "equidistant"
    max_fov_deg = 360.0
    baseline = "r = f theta (f + centre)"

    def g(self, theta):
        return theta

    def dg(self, theta):
        return np.ones_like(theta)

    def r_of_theta(self, theta):
        return self.f * theta

    def theta_of_r(self, ops, r):
        return r / self.f, r >= 0


@register
class Equisolid(RadialLens):
    """Equisolid-angle (equal-area) projection: ``r = 2 f sin(theta / 2)``."""

    name = "equisolid"
    max_fov_deg = 359.0
    baseline = "r = 2 f sin(theta/2) (f + centre)"

    def g(self, theta):
        return 2 * np.sin(theta / 2)

    def dg(self, theta):
        return np.cos(theta / 2)

    def r_of_theta(self, theta):
        return 2.0 * self.f * np.sin(theta / 2.0)

    def theta_of_r(self, ops, r):
        s = r / (2.0 * self.f)
        return 2.0 * ops.asin(s), s <= 1.0 + 1e-12


@register
class Stereographic(RadialLens):
    """Stereographic (conformal) projection: ``r = 2 f tan(theta / 2)``."""

    name = "stereographic"
    max_fov_deg = 359.0
    baseline = "r = 2 f tan(theta/2) (f + centre)"

    def g(self, theta):
        return 2 * np.tan(theta / 2)

    def dg(self, theta):
        return 1.0 / np.cos(theta / 2) ** 2

    def r_of_theta(self, theta):
        return 2.0 * self.f * np.tan(theta / 2.0)

    def theta_of_r(self, ops, r):
        return 2.0 * ops.atan2(r, 2.0 * self.f), r >= 0


@register
class Orthographic(RadialLens):
    """Orthographic (sine) projection: ``r = f sin(theta)``, at most 180 deg."""

    name = "orthographic"
    max_fov_deg = 180.0
    baseline = "r = f sin(theta) (f + centre; at most 180 deg, rays beyond r = f clamp to 90 deg)"

    def g(self, theta):
        return np.sin(theta)

    def dg(self, theta):
        return np.cos(theta)

    @classmethod
    def _g_at(cls, theta):
        return math.sin(min(theta, math.pi / 2))  # a wider circle is seen at 90 deg

    def r_of_theta(self, theta):
        return self.f * np.sin(theta)

    def theta_of_r(self, ops, r):
        s = r / self.f
        return ops.asin(s), s <= 1.0 + 1e-12
