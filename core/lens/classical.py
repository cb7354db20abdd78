"""The four classical fisheye projections, ``r = R(theta)`` with one focal length ``f`` (px).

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

import numpy as np

from core.lens.base import RadialLens

_F_DOC = {"f": "focal length in pixels"}


class Equidistant(RadialLens):
    """Equidistant (f-theta) projection: ``r = f * theta``."""

    name = "equidistant"
    param_names = ("f",)
    param_doc = _F_DOC
    max_fov_deg = 360.0

    def r_of_theta(self, theta):
        return self.f * theta

    def theta_of_r(self, ops, r):
        return r / self.f, r >= 0


class Equisolid(RadialLens):
    """Equisolid-angle (equal-area) projection: ``r = 2 f sin(theta / 2)``."""

    name = "equisolid"
    param_names = ("f",)
    param_doc = _F_DOC
    max_fov_deg = 359.0

    def r_of_theta(self, theta):
        return 2.0 * self.f * np.sin(theta / 2.0)

    def theta_of_r(self, ops, r):
        s = r / (2.0 * self.f)
        return 2.0 * ops.asin(s), s <= 1.0 + 1e-12


class Stereographic(RadialLens):
    """Stereographic (conformal) projection: ``r = 2 f tan(theta / 2)``."""

    name = "stereographic"
    param_names = ("f",)
    param_doc = _F_DOC
    max_fov_deg = 359.0

    def r_of_theta(self, theta):
        return 2.0 * self.f * np.tan(theta / 2.0)

    def theta_of_r(self, ops, r):
        return 2.0 * ops.atan2(r, 2.0 * self.f), r >= 0


class Orthographic(RadialLens):
    """Orthographic (sine) projection: ``r = f sin(theta)``, at most 180 deg."""

    name = "orthographic"
    param_names = ("f",)
    param_doc = _F_DOC
    max_fov_deg = 180.0

    def r_of_theta(self, theta):
        return self.f * np.sin(theta)

    def theta_of_r(self, ops, r):
        s = r / self.f
        return ops.asin(s), s <= 1.0 + 1e-12
