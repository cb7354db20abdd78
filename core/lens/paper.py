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

The vector form (the fit's) divides ``r`` by the circle radius R and ``phi``
by 2 pi: ``kt_i = k_i R^i``, ``ct_i = c_i (2 pi)^(i-1)`` (:meth:`PaperPoly.paper_params`).
"""
from __future__ import annotations

import math

import numpy as np

from core.lens.base import (
    INVERSE_TOL,
    LensModel,
    LensSpecError,
    Param,
    fill_radius,
    horner,
    increasing_reach,
    invert_monotonic,
    monotonic_grid,
    poly_derivative,
)
from core.lens.registry import register

TWO_PI = 2.0 * math.pi


def c5_from(c1, c2, c3, c4):
    """Eq. 11: the c5 that makes phi'(2 pi) = 2 pi."""
    return (1.0 - c1 - TWO_PI * c2 - 4 * math.pi ** 2 * c3 - 8 * math.pi ** 3 * c4) / (16 * math.pi ** 4)


@register
class PaperPoly(LensModel):
    """theta(r) and phi'(phi) quintic polynomials, nine free parameters."""

    name = "paper_poly"
    params_spec = (
        Param("k1", "focal", "theta coefficient of r^1 (rad/px^1)", r_power=-1),
        *(Param(f"k{i}", "distortion", f"theta coefficient of r^{i} (rad/px^{i})", default=0.0, r_power=-i)
          for i in range(2, 6)),
        Param("c1", "distortion", "phi' coefficient of phi^1", default=1.0),
        *(Param(f"c{i}", "distortion", f"phi' coefficient of phi^{i}", default=0.0, unit=TWO_PI ** (1 - i))
          for i in range(2, 5)),
    )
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

    def paper_params(self, R) -> dict:
        """The paper's parameters in both unit systems.

        Returns ``{"k1".."k5", "c1".."c5"}`` in the paper's units (``k_i`` in
        rad/px^i, ``r`` in pixels) and ``{"kt1".., "ct1"..}`` normalised
        (``r/R``, ``phi/2pi``).
        """
        p = dict(self.params)
        p["c5"] = self.c5
        out = {k: float(p[k]) for k in ("k1", "k2", "k3", "k4", "k5", "c1", "c2", "c3", "c4", "c5")}
        out.update({f"kt{i}": float(p[f"k{i}"] * R ** i) for i in range(1, 6)})
        out.update({f"ct{i}": float(p[f"c{i}"] * TWO_PI ** (i - 1)) for i in range(1, 6)})
        return out

    @classmethod
    def initial(cls, image_size, circle, theta):
        """Equidistant through the circle: ``theta = theta_R r / R``, ``phi' = phi``."""
        cx, cy, R = circle
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"k1": theta / R}, check=False)

    @classmethod
    def preset(cls, image_size, fov_deg, principal_point=None, R=None):
        """``theta = a r + b r^3`` with 85 % of fov/2 carried by the linear term."""
        R = fill_radius(image_size) if R is None else R
        t = math.radians(fov_deg) / 2.0
        return cls(image_size, principal_point, fov_deg, {"k1": 0.85 * t / R, "k3": 0.15 * t / R**3})

    def _reach(self, theta):
        """An r (px) where theta(r) first reaches ``theta`` on the grid up to 4 image diagonals (or its end)."""
        w, h = self.image_size
        rs = monotonic_grid(0.0, 4.0 * math.hypot(w, h))
        reach = np.nonzero(horner(self.k_coeffs, rs) >= theta)[0]
        return float(rs[reach[0]] if len(reach) else rs[-1])

    def _radial_profile(self, theta_hi):
        rs = monotonic_grid(0.0, self._reach(theta_hi))
        th = horner(self.k_coeffs, rs)
        return th[None], rs[None], np.ones((1, len(rs)), bool)

    def _validate(self):
        super()._validate()
        if np.any(horner(poly_derivative(self.c_coeffs), monotonic_grid(0.0, TWO_PI)) <= 0):
            raise LensSpecError(f"{self.name}: phi'(phi) is not monotonic on [0, 2 pi] (check c1..c4)")

    def _derive(self):
        kc = self.k_coeffs
        if not self.checked:  # the domain unlimited; the inverse searches the finite reach of theta(r)
            w, h = self.image_size
            self.r_max = np.inf
            self._r_hi = increasing_reach(lambda r: horner(kc, r), 4.0 * math.hypot(w, h), self.theta_max)
            return
        self.r_max = float(invert_monotonic(lambda r: horner(kc, r), np.array(self.theta_max),
                                            0.0, self._reach(self.theta_max), dfn=lambda r: horner(poly_derivative(kc), r)))
        self._r_hi = self.r_max

    def _polar(self, d):
        rho = np.hypot(d[:, 0], d[:, 1])
        theta = np.arctan2(rho, d[:, 2])
        # phi' = 0 on the axis (atan2(0, -0.0) is pi), as the Jacobian's azimuth there
        phi_p = np.where(rho > 0, np.mod(np.arctan2(d[:, 1], d[:, 0]), TWO_PI), 0.0)
        kc, cc = self.k_coeffs, self.c_coeffs
        r = invert_monotonic(lambda x: horner(kc, x), theta, 0.0, self._r_hi * (1 + 1e-9),
                             dfn=lambda x: horner(poly_derivative(kc), x))
        phi = invert_monotonic(lambda x: horner(cc, x), phi_p, 0.0, TWO_PI,
                               dfn=lambda x: horner(poly_derivative(cc), x))
        return r, phi

    def _project(self, d):
        r, phi = self._polar(d)
        cx, cy = self.principal_point
        theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])  # beyond an unchecked member's reach: no pixel
        ok = np.abs(horner(self.k_coeffs, r) - theta) <= INVERSE_TOL
        return np.stack([cx + r * np.cos(phi), cy + r * np.sin(phi)], 1), ok

    def _project_jacobian(self, d):
        """Analytic, through the inverse functions: ``dr/dtheta = 1/theta'(r)``, ``dphi/dphi' = 1/phi''(phi)``."""
        r, phi = self._polar(d)
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        rho = np.hypot(x, y)
        pos = rho > 0
        safe = np.where(pos, rho, 1.0)
        cp, sp = np.where(pos, x / safe, 1.0), np.where(pos, y / safe, 0.0)  # of phi'
        dr = 1.0 / horner(poly_derivative(self.k_coeffs), r)
        dphi = 1.0 / horner(poly_derivative(self.c_coeffs), phi)
        r_rho = np.where(pos, r / safe, dr)
        c, s = np.cos(phi), np.sin(phi)
        gt = np.stack([z * cp, z * sp, -rho], 1)  # grad theta
        gp = np.stack([-sp, cp, np.zeros_like(sp)], 1)  # rho grad phi'
        J = np.empty((len(d), 2, 3))
        J[:, 0] = (c * dr)[:, None] * gt - (r_rho * s * dphi)[:, None] * gp
        J[:, 1] = (s * dr)[:, None] * gt + (r_rho * c * dphi)[:, None] * gp
        Jp = np.empty((len(d), 2, 9))
        for i in range(1, 6):  # theta(r) = sum k_i r^i: dr/dk_i = -r^i / theta'(r)
            g = -(r ** i) * dr
            Jp[:, 0, i - 1] = c * g
            Jp[:, 1, i - 1] = s * g
        for i in range(1, 5):  # phi'(phi) with c5(c1..c4): d phi'/d c_i = phi^i - phi^5 (2 pi)^(i-5)
            g = -(phi ** i - phi ** 5 * TWO_PI ** (i - 5)) * dphi
            Jp[:, 0, 4 + i] = -r * s * g
            Jp[:, 1, 4 + i] = r * c * g
        px = np.array(self.principal_point) + np.stack([r * c, r * s], 1)
        return px, J, Jp

    def _ray_jacobian(self, u, v):
        """Forward through the unprojection: ``theta = sum k_i r^i`` and ``phi' = sum c_i phi^i`` are closed
        formulas of the pixel's polar coordinates (the projection's inverses are not needed)."""
        cx, cy = self.principal_point
        xb, yb = u - cx, v - cy
        r2 = xb * xb + yb * yb
        r = np.sqrt(r2)
        phi = np.mod(np.arctan2(yb, xb), TWO_PI)
        kc, cc = self.k_coeffs, self.c_coeffs
        theta, phi_p = horner(kc, r), horner(cc, phi)
        st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(phi_p), np.cos(phi_p)
        d_theta = np.stack([ct * cp, ct * sp, -st], 1)  # d ray / d theta
        d_phi = np.stack([-st * sp, st * cp, np.zeros_like(st)], 1)  # d ray / d phi'
        Jq = np.empty((len(u), 3, 9))
        for i in range(1, 6):
            Jq[:, :, i - 1] = d_theta * (r ** i)[:, None]
        for i in range(1, 5):  # c5 follows from c1..c4 (phi'(2 pi) = 2 pi)
            Jq[:, :, 4 + i] = d_phi * (phi ** i - phi ** 5 * TWO_PI ** (i - 5))[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            dr = np.stack([-xb / r, -yb / r], 1)  # d r / d (cx, cy)
            dphi = np.stack([yb / r2, -xb / r2], 1)
        gt, gp = horner(poly_derivative(kc), r), horner(poly_derivative(cc), phi)
        Jc = d_theta[:, :, None] * (gt[:, None] * dr)[:, None, :] + d_phi[:, :, None] * (gp[:, None] * dphi)[:, None, :]
        return Jq, Jc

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
