"""The seed paper's general polynomial model (Wu et al., eqs. 9-11).

Image point relative to the principal point in polar form ``(r, phi)``, with
``phi = atan2(y - cy, x - cx)`` taken in ``[0, 2 pi)``; then

    theta = k1 r + k2 r^2 + k3 r^3 + k4 r^4 + k5 r^5          (9)
    phi'  = c1 phi + c2 phi^2 + c3 phi^3 + c4 phi^4 + c5 phi^5   (10)
    c5    = (1 - c1 - 2 pi c2 - 4 pi^2 c3 - 8 pi^3 c4) / (16 pi^4)   (11)

and the ray is ``(sin theta cos phi', sin theta sin phi', cos theta)``.
``r`` is in pixels, so ``k_i`` are in rad / px^i ("the paper's units").  Nine
free parameters ``k1..k5, c1..c4``; ``c5`` is derived.  ``k1 = 1/f, c1 = 1``
(others 0) is the equidistant model.
"""
from __future__ import annotations

import math

import numpy as np

from core.lens.base import LensModel, LensSpecError, horner, invert_monotonic, poly_derivative

TWO_PI = 2.0 * math.pi


def c5_from(c1, c2, c3, c4):
    """Eq. 11: the c5 that makes phi'(2 pi) = 2 pi."""
    return (1.0 - c1 - TWO_PI * c2 - 4 * math.pi ** 2 * c3 - 8 * math.pi ** 3 * c4) / (16 * math.pi ** 4)


class PaperPoly(LensModel):
    """theta(r) and phi'(phi) quintic polynomials, nine free parameters."""

    name = "paper_poly"
    param_names = ("k1", "k2", "k3", "k4", "k5", "c1", "c2", "c3", "c4")
    param_doc = {**{f"k{i}": f"theta coefficient of r^{i} (rad/px^{i})" for i in range(1, 6)},
                 **{f"c{i}": f"phi' coefficient of phi^{i}" for i in range(1, 5)}}
    param_defaults = {"k2": 0.0, "k3": 0.0, "k4": 0.0, "k5": 0.0,
                      "c1": 1.0, "c2": 0.0, "c3": 0.0, "c4": 0.0}
    max_fov_deg = 360.0

    @property
    def c5(self) -> float:
        return c5_from(self.c1, self.c2, self.c3, self.c4)

    @property
    def k_coeffs(self):
        """theta(r) coefficients, constant term first (it is 0)."""
        return [0.0, self.k1, self.k2, self.k3, self.k4, self.k5]

    @property
    def c_coeffs(self):
        return [0.0, self.c1, self.c2, self.c3, self.c4, self.c5]

    def _validate(self):
        super()._validate()
        kc, dk = self.k_coeffs, poly_derivative(self.k_coeffs)
        # r range: up to where theta first reaches theta_max; search far enough
        w, h = self.image_size
        rs = np.linspace(0.0, 4.0 * math.hypot(w, h), 200001)
        th = horner(kc, rs)
        reach = np.nonzero(th >= self.theta_max)[0]
        i = reach[0] if len(reach) else len(rs) - 1
        turn = np.nonzero(horner(dk, rs[: i + 1]) <= 0)[0]
        if len(turn):
            j = turn[0]
            raise LensSpecError(
                f"{self.name}: theta(r) is not monotonic inside the requested field of view "
                f"(turns at r = {rs[j]:.1f} px, theta = {math.degrees(th[j]):.2f} deg "
                f"of {self.fov_deg / 2:g})")
        if len(reach) == 0:
            raise LensSpecError(
                f"{self.name}: theta(r) never reaches fov/2 = {self.fov_deg / 2:g} deg "
                f"within r <= {rs[-1]:.0f} px (check k1..k5)")
        self.r_max = float(invert_monotonic(lambda r: horner(kc, r), np.array(self.theta_max),
                                            0.0, rs[i], dfn=lambda r: horner(dk, r)))
        ph = np.linspace(0.0, TWO_PI, 20001)
        if np.any(horner(poly_derivative(self.c_coeffs), ph) <= 0):
            raise LensSpecError(f"{self.name}: phi'(phi) is not monotonic on [0, 2 pi] (check c1..c4)")

    def _project(self, d):
        theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
        phi_p = np.mod(np.arctan2(d[:, 1], d[:, 0]), TWO_PI)
        kc, cc = self.k_coeffs, self.c_coeffs
        r = invert_monotonic(lambda x: horner(kc, x), theta, 0.0, self.r_max * (1 + 1e-9),
                             dfn=lambda x: horner(poly_derivative(kc), x))
        phi = invert_monotonic(lambda x: horner(cc, x), phi_p, 0.0, TWO_PI,
                               dfn=lambda x: horner(poly_derivative(cc), x))
        cx, cy = self.principal_point
        return np.stack([cx + r * np.cos(phi), cy + r * np.sin(phi)], 1), np.ones(len(d), bool)

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        xb = u - cx
        yb = v - cy
        r = ops.sqrt(xb * xb + yb * yb)
        phi = ops.atan2(yb, xb)
        phi = ops.select(phi < 0, phi + TWO_PI, phi)
        theta = horner(self.k_coeffs, r)
        phi_p = horner(self.c_coeffs, phi)
        st = ops.sin(theta)
        return st * ops.cos(phi_p), st * ops.sin(phi_p), ops.cos(theta), r <= self.r_max * (1 + 1e-9)
