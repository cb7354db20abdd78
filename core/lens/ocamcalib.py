"""Scaramuzza's OCamCalib omnidirectional model.

OCamCalib works in (row, column) and its ``cam2world`` is::

    [xp, yp] = inv([[c, d], [e, 1]]) @ [row - xc, col - yc]
    rho = |(xp, yp)|;  ray_ocam = (xp, yp, ss(rho)),  ss(rho) = a0 + a1 rho + ...

with ``ss(0) < 0`` (scene points have negative z there).  In this project's
frame (x right = column, y down = row, z forward) the same ray is
``(yp, xp, -ss(rho))``; the principal point is ``(cx, cy) = (yc, xc)``
(``calib_results.txt`` gives the centre 0-based, "C convention").

Parameters: ``ss`` (list a0, a1, ..., any length), affine ``c, d, e``.
``project`` inverts ``theta(rho) = atan2(rho, -ss(rho))`` exactly (safeguarded
Newton), not through OCamCalib's approximate ``invpol``; its Jacobians are
analytic through that inverse (``d rho / d theta = 1 / theta'(rho)``).
"""
from __future__ import annotations

import math

import numpy as np

from core.lens.base import (
    LensModel,
    LensSpecError,
    Param,
    fill_radius,
    INVERSE_TOL,
    horner,
    increasing_reach,
    invert_monotonic,
    monotonic_grid,
    polar_jacobian,
    poly_derivative,
)
from core.lens.registry import register


@register
class OCamCalib(LensModel):
    """OCamCalib polynomial model; ``ss`` coefficients in pixels, constant first."""

    name = "ocamcalib"
    params_spec = (
        Param("ss", "distortion", "polynomial a0, a1, a2, ... of rho (px); a0 < 0", size=True, r_power=1, r_step=-1),
        Param("c", "distortion", "affine c", default=1.0),
        Param("d", "distortion", "affine d", default=0.0),
        Param("e", "distortion", "affine e", default=0.0),
    )
    max_fov_deg = 360.0

    def theta_of_rho(self, rho):
        return np.arctan2(rho, -horner(self.ss, rho))

    @classmethod
    def initial(cls, image_size, circle, theta):
        """``ss = [a0, 0, a2]`` with ``a0 = -0.62 R`` through the circle (as the preset)."""
        cx, cy, R = circle
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"ss": cls._ss(R, theta)}, check=False)

    @staticmethod
    def _ss(R, t):
        a0 = -0.62 * R
        return [a0, 0.0, (-R / math.tan(t) - a0) / R**2]

    @classmethod
    def preset(cls, image_size, fov_deg, principal_point=None, R=None):
        R = fill_radius(image_size) if R is None else R
        return cls(image_size, principal_point, fov_deg,
                   {"ss": cls._ss(R, math.radians(fov_deg) / 2.0), "c": 1.0, "d": 0.0, "e": 0.0})

    def _validate(self):
        super()._validate()
        if self.ss[0] >= 0:
            raise LensSpecError(f"{self.name}: ss[0] must be negative (OCamCalib convention), got {self.ss[0]:g}")
        det = self.c - self.d * self.e
        if abs(det) < 1e-12:
            raise LensSpecError(f"{self.name}: affine matrix [[c, d], [e, 1]] is singular")

    def _reach(self, theta):
        """A rho (px) where theta(rho) first reaches ``theta`` on the grid up to 4 image diagonals (or its end)."""
        w, h = self.image_size
        rho = monotonic_grid(0.0, 4.0 * math.hypot(w, h))
        reach = np.nonzero(self.theta_of_rho(rho) >= theta)[0]
        return float(rho[reach[0]] if len(reach) else rho[-1])

    def _radial_profile(self, theta_hi):
        rho = monotonic_grid(0.0, self._reach(theta_hi))
        return self.theta_of_rho(rho)[None], rho[None], np.ones((1, len(rho)), bool)

    def _derive(self):
        if not self.checked:  # the domain unlimited; the inverse searches the finite reach of theta(rho)
            w, h = self.image_size
            self.rho_max = np.inf
            self._rho_hi = increasing_reach(self.theta_of_rho, 4.0 * math.hypot(w, h), self.theta_max)
            return
        self.rho_max = float(invert_monotonic(self.theta_of_rho, np.array(self.theta_max), 0.0,
                                              self._reach(self.theta_max)))
        self._rho_hi = self.rho_max

    @staticmethod
    def largest_monotonic_fov(ss, image_size, principal_point, c=1.0, d=0.0, e=0.0):
        """The FOV (deg) seen at the image corner farthest from the centre,
        capped where theta(rho) stops increasing: a default for imports."""
        w, h = image_size
        cx, cy = principal_point
        corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
        dr, dc = corners[:, 1] - cy, corners[:, 0] - cx
        det = c - d * e
        xp, yp = (dr - d * dc) / det, (-e * dr + c * dc) / det
        rmax = float(np.max(np.hypot(xp, yp)))
        rho = monotonic_grid(0.0, rmax)
        th = np.arctan2(rho, -horner(list(ss), rho))
        inc = np.nonzero(np.diff(th) <= 0)[0]
        t = th[inc[0]] if len(inc) else th[-1]
        return float(np.floor(2 * math.degrees(t) * 100) / 100)

    def _rho_of(self, dvec):
        theta = np.arctan2(np.hypot(dvec[:, 0], dvec[:, 1]), dvec[:, 2])
        return invert_monotonic(self.theta_of_rho, theta, 0.0, self._rho_hi * (1 + 1e-9))

    def _project(self, dvec):
        # ray in OCamCalib's frame: (row, col, z) = (y, x, -z)
        xo, yo = dvec[:, 1], dvec[:, 0]
        n = np.hypot(xo, yo)
        rho = self._rho_of(dvec)
        theta = np.arctan2(n, dvec[:, 2])  # beyond an unchecked member's reach: no pixel
        ok = np.abs(self.theta_of_rho(rho) - theta) <= INVERSE_TOL
        safe = np.where(n > 0, n, 1.0)
        xp, yp = rho * xo / safe, rho * yo / safe
        dr = self.c * xp + self.d * yp
        dc = self.e * xp + yp
        cx, cy = self.principal_point
        return np.stack([cx + dc, cy + dr], 1), ok

    def _project_jacobian(self, dvec):
        rho = self._rho_of(dvec)
        s, ds = horner(self.ss, rho), horner(poly_derivative(self.ss), rho)
        q = rho * ds - s  # theta'(rho) (rho^2 + s^2)
        m, J = polar_jacobian(dvec, rho, (rho * rho + s * s) / q)  # m = (yp, xp)
        A = np.array([[1.0, self.e], [self.d, self.c]])  # (u - cx, v - cy) = A (yp, xp)
        px = np.array(self.principal_point) + m @ A.T
        cs = m / np.where(rho > 0, rho, 1.0)[:, None]
        cs = np.where((rho > 0)[:, None], cs, [1.0, 0.0])
        n = len(self.ss)
        Jp = np.zeros((len(dvec), 2, n + 3))
        for i in range(n):  # d rho / d a_i = -rho^(i+1) / (rho ss' - ss)
            Jp[:, :, i] = (cs @ A.T) * (-(rho ** (i + 1)) / q)[:, None]
        Jp[:, 1, n] = m[:, 1]      # dv/dc = xp
        Jp[:, 1, n + 1] = m[:, 0]  # dv/dd = yp
        Jp[:, 0, n + 2] = m[:, 1]  # du/de = xp
        return px, A[None] @ J, Jp

    def _ray_jacobian(self, u, v):
        """Forward through the unprojection ``n = (yp, xp, -ss(rho))`` (the affine map inverted, a closed
        formula), then its normalisation."""
        cx, cy = self.principal_point
        U, V = u - cx, v - cy
        c, d, e = self.c, self.d, self.e
        det = c - d * e
        xp, yp = (V - d * U) / det, (-e * V + c * U) / det
        rho = np.hypot(xp, yp)
        s, ds = horner(self.ss, rho), horner(poly_derivative(self.ss), rho)
        n = np.stack([yp, xp, -s], 1)
        norm = np.linalg.norm(n, axis=1)
        r = n / norm[:, None]
        P = (np.eye(3)[None] - r[:, :, None] * r[:, None, :]) / norm[:, None, None]  # d (n / |n|) / d n
        k = len(self.ss)
        dn = np.zeros((len(u), 3, k + 5))  # ss, c, d, e, then cx, cy
        for i in range(k):
            dn[:, 2, i] = -(rho ** i)
        one = np.ones_like(U)
        # d (xp, yp) by c, d, e, cx, cy
        dxp = [-xp / det, (-U + e * xp) / det, d * xp / det, d * one / det, -one / det]
        dyp = [(U - yp) / det, e * yp / det, (-V + d * yp) / det, -c * one / det, e * one / det]
        with np.errstate(divide="ignore", invalid="ignore"):
            for j, (a, b) in enumerate(zip(dxp, dyp)):
                drho = np.where(rho > 0, (xp * a + yp * b) / np.where(rho > 0, rho, 1.0), 0.0)
                dn[:, 0, k + j], dn[:, 1, k + j], dn[:, 2, k + j] = b, a, -ds * drho
        J = np.einsum("nij,njk->nik", P, dn)
        return J[:, :, :k + 3], J[:, :, k + 3:]

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        dr = v - cy
        dc = u - cx
        det = self.c - self.d * self.e
        xp = (dr - self.d * dc) / det
        yp = (-self.e * dr + self.c * dc) / det
        rho = ops.sqrt(xp * xp + yp * yp)
        zo = horner(self.ss, rho)
        return yp, xp, -zo, rho <= self.rho_max * (1 + 1e-9)
