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
Newton), not through OCamCalib's approximate ``invpol``.
"""
from __future__ import annotations

import math

import numpy as np

from core.lens.base import LensModel, LensSpecError, horner, invert_monotonic


class OCamCalib(LensModel):
    """OCamCalib polynomial model; ``ss`` coefficients in pixels, constant first."""

    name = "ocamcalib"
    param_names = ("ss", "c", "d", "e")
    param_doc = {"ss": "polynomial a0, a1, a2, ... of rho (px); a0 < 0",
                 "c": "affine c", "d": "affine d", "e": "affine e"}
    param_defaults = {"c": 1.0, "d": 0.0, "e": 0.0}
    max_fov_deg = 360.0

    def _coerce(self, key, value):
        if key != "ss":
            return super()._coerce(key, value)
        try:
            ss = [float(x) for x in value]
        except (TypeError, ValueError):
            raise LensSpecError(f"{self.name}: ss must be a list of numbers, got {value!r}")
        if len(ss) < 2 or not all(math.isfinite(x) for x in ss):
            raise LensSpecError(f"{self.name}: ss needs at least two finite coefficients")
        return ss

    def theta_of_rho(self, rho):
        return np.arctan2(rho, -horner(self.ss, rho))

    def _validate(self):
        super()._validate()
        if self.ss[0] >= 0:
            raise LensSpecError(f"{self.name}: ss[0] must be negative (OCamCalib convention), got {self.ss[0]:g}")
        det = self.c - self.d * self.e
        if abs(det) < 1e-12:
            raise LensSpecError(f"{self.name}: affine matrix [[c, d], [e, 1]] is singular")
        w, h = self.image_size
        rho = np.linspace(0.0, 4.0 * math.hypot(w, h), 200001)
        th = self.theta_of_rho(rho)
        reach = np.nonzero(th >= self.theta_max)[0]
        if len(reach) == 0:
            raise LensSpecError(
                f"{self.name}: the model never reaches fov/2 = {self.fov_deg / 2:g} deg "
                f"within rho <= {rho[-1]:.0f} px")
        i = reach[0]
        if np.any(np.diff(th[: i + 1]) <= 0):
            j = np.nonzero(np.diff(th[: i + 1]) <= 0)[0][0]
            raise LensSpecError(
                f"{self.name}: theta(rho) is not monotonic inside the requested field of view "
                f"(turns at rho = {rho[j]:.1f} px, theta = {math.degrees(th[j]):.2f} deg)")
        self.rho_max = float(invert_monotonic(self.theta_of_rho, np.array(self.theta_max), 0.0, rho[i]))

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
        rho = np.linspace(0.0, rmax, 20001)
        th = np.arctan2(rho, -horner(list(ss), rho))
        inc = np.nonzero(np.diff(th) <= 0)[0]
        t = th[inc[0]] if len(inc) else th[-1]
        return float(np.floor(2 * math.degrees(t) * 100) / 100)

    def _project(self, dvec):
        # ray in OCamCalib's frame: (row, col, z) = (y, x, -z)
        xo, yo, zo = dvec[:, 1], dvec[:, 0], -dvec[:, 2]
        n = np.hypot(xo, yo)
        theta = np.arctan2(n, -zo)
        rho = invert_monotonic(self.theta_of_rho, theta, 0.0, self.rho_max * (1 + 1e-9))
        safe = np.where(n > 0, n, 1.0)
        xp, yp = rho * xo / safe, rho * yo / safe
        dr = self.c * xp + self.d * yp
        dc = self.e * xp + yp
        cx, cy = self.principal_point
        return np.stack([cx + dc, cy + dr], 1), np.ones(len(dvec), bool)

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
