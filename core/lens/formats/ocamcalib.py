"""OCamCalib ``calib_results.txt`` (Scaramuzza's toolbox; the model is
:class:`core.lens.ocamcalib.OCamCalib`).

The file holds, each after a ``#`` comment line: ``n a0 a1 ...`` (``ss``, the direct
polynomial ``cam2world`` uses), ``n p0 p1 ...`` (``invpol``, the inverse polynomial
``world2cam`` uses), the centre ``row col`` (0-based, "C convention"), the affine
``c d e`` and ``height width``.  OCamCalib's ``world2cam`` images a point ``(x, y,
z)`` of its frame (x = row, y = column, z = -z here) at::

    t = atan(z / sqrt(x^2 + y^2));  rho = p0 + p1 t + p2 t^2 + ...
    (row, col) = (c, d; e, 1) (x, y) rho / sqrt(x^2 + y^2) + (xc, yc)

``t`` is the field angle less 90 deg.  The reader ignores ``invpol`` (projection
inverts ``ss`` exactly); the writer fits it to the exact inverse of ``ss`` over the
field of view (:func:`inverse_polynomial`, the smallest degree within
:data:`INVPOL_TOL_PX`) and appends the field of view after a comment of its own,
past the lines OCamCalib's readers take.
"""
from __future__ import annotations

import math
import os

import numpy as np
from numpy.polynomial import Chebyshev, Polynomial

from core.lens.base import LensModel, LensSpecError, invert_monotonic
from core.lens.formats.common import Target
from core.lens.ocamcalib import OCamCalib

#: the inverse polynomial is the lowest degree whose image radius is within this of the exact one
INVPOL_TOL_PX = 0.005
INVPOL_MAX_DEGREE = 30
FOV_COMMENT = "#fov_deg"


class OCamCalibFit(OCamCalib):
    """OCamCalib as a fit family: started from a degree-4 ``ss`` (the toolbox's usual degree)."""

    @classmethod
    def initial(cls, image_size, circle, theta):
        cx, cy, R = circle
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"ss": cls._ss(R, theta) + [0.0, 0.0]}, check=False)


def ocamcalib_of(lens: LensModel):
    """The OCamCalib member equal to ``lens`` (only an OCamCalib model itself), or None."""
    if isinstance(lens, OCamCalib):
        return OCamCalib(lens.image_size, lens.principal_point, lens.fov_deg, lens.params)
    return None


def _rho_exact(m: OCamCalib, theta):
    return invert_monotonic(m.theta_of_rho, theta, 0.0, m.rho_max * (1 + 1e-9))


def inverse_polynomial(m: OCamCalib, tol_px=INVPOL_TOL_PX, max_degree=INVPOL_MAX_DEGREE):
    """``world2cam``'s inverse polynomial of ``m``: ``(coefficients p0 p1 ..., max error px)``.

    Least squares (in the Chebyshev basis, then written as powers of ``t``) of the
    exact image radius over ``t = theta - 90 deg`` for ``theta`` in ``[0, fov/2]``;
    the error is the largest image-space distance on a grid four times finer than
    the fit's (the radius error times the affine map's largest stretch).
    """
    th_fit = np.linspace(0.0, m.theta_max, 800)
    th_chk = np.linspace(0.0, m.theta_max, 3201)
    rho_fit, rho_chk = _rho_exact(m, th_fit), _rho_exact(m, th_chk)
    stretch = float(np.linalg.svd(np.array([[m.c, m.d], [m.e, 1.0]]), compute_uv=False)[0])
    best = None
    for deg in range(2, max_degree + 1):
        cheb = Chebyshev.fit(th_fit - math.pi / 2, rho_fit, deg)
        coef = cheb.convert(kind=Polynomial, domain=[-1, 1], window=[-1, 1]).coef
        t = th_chk - math.pi / 2
        acc = np.zeros_like(t)
        for c in coef[::-1]:
            acc = acc * t + c
        err = float(np.max(np.abs(acc - rho_chk))) * stretch
        if best is None or err < best[1]:
            best = (coef.tolist(), err)
        if err <= tol_px:
            break
    return best


def read(path, fov_deg: float | None = None) -> LensModel:
    """Read an OCamCalib ``calib_results.txt`` as an :class:`OCamCalib` model.

    ``fov_deg`` defaults to the file's ``#fov_deg`` line (this project's), else to
    what the farthest image corner sees.
    """
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            lines = [ln.strip() for ln in fh if ln.strip()]
        rows, comment = [], ""
        for ln in lines:
            if ln.startswith("#"):
                comment = ln
            else:
                rows.append((comment, [float(x) for x in ln.split()]))
        nums = [r for _, r in rows]
        ss = nums[0][1:1 + int(nums[0][0])]
        xc, yc = nums[2][:2]
        c, d, e = nums[3][:3]
        h, w = (round(x) for x in nums[4][:2])
    except (OSError, ValueError, IndexError) as err:
        raise LensSpecError(f"{path}: not an OCamCalib calib_results file ({err})") from None
    pp = (yc, xc)
    if fov_deg is None:
        fov_deg = next((r[0] for cm, r in rows[5:] if cm.startswith(FOV_COMMENT) and r), None)
    if fov_deg is None:
        fov_deg = OCamCalib.largest_monotonic_fov(ss, (w, h), pp, c, d, e)
    try:
        return OCamCalib((w, h), pp, fov_deg, {"ss": ss, "c": c, "d": d, "e": e})
    except LensSpecError as err:
        raise LensSpecError(f"{path}: {err}") from None


def write(model: LensModel, path) -> None:
    """Write an :class:`OCamCalib` member as ``calib_results.txt`` (with a fitted ``invpol``)."""
    if not isinstance(model, OCamCalib):
        raise LensSpecError(f"ocamcalib: a file holds an ocamcalib member, not {model.name}")
    inv, _ = inverse_polynomial(model)
    cx, cy = model.principal_point

    def seq(vals):
        return f"{len(vals)} " + " ".join(repr(float(v)) for v in vals)

    text = ("#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). "
            "These are used by cam2world\n\n"
            f"{seq(model.ss)}\n\n"
            "#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). "
            "These are used by world2cam\n\n"
            f"{seq(inv)}\n\n"
            "#center: \"row\" and \"column\", starting from 0 (C convention)\n\n"
            f"{float(cy)!r} {float(cx)!r}\n\n"
            "#affine parameters \"c\", \"d\", \"e\"\n\n"
            f"{float(model.c)!r} {float(model.d)!r} {float(model.e)!r}\n\n"
            "#image size: \"height\" and \"width\"\n\n"
            f"{int(model.image_size[1])} {int(model.image_size[0])}\n\n"
            f"{FOV_COMMENT} (the field of view, written by fisheye-harness; OCamCalib's readers stop above)\n\n"
            f"{float(model.fov_deg)!r}\n")
    with open(os.fspath(path), "w", encoding="utf-8") as fh:
        fh.write(text)


def notes(model: OCamCalib) -> list:
    """The report line on ``world2cam``'s inverse polynomial."""
    inv, err = inverse_polynomial(model)
    return [f"world2cam's inverse polynomial: degree {len(inv) - 1}, within {err:.4f} px of the exact projection"]


TARGET = Target("ocamcalib", "", OCamCalibFit, "OCamCalib's world2cam / cam2world", ocamcalib_of, write,
                (".txt",), "calib_results.txt", notes=notes)
