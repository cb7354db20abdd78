"""Optical centre from a planar target by the radial alignment constraint (RAC).

Tsai (1987): with purely radial distortion about the centre ``c``, the image
vector ``p_i - c`` of a target point is parallel to the first two camera
coordinates ``(x_i, y_i)`` of that point, whatever the radial function (so
it holds for a fisheye as for a pinhole).  For a planar target ``Z = 0``::

    (u_i - cx) (r21 X_i + r22 Y_i + ty) = (v_i - cy) (r11 X_i + r12 Y_i + tx)

is linear and homogeneous in ``m = (r11, r12, tx, r21, r22, ty)`` for a fixed
centre (:func:`rac_linear`).  The centre is found by minimising the angle
between the two vectors over ``(cx, cy, m)`` (Levenberg-Marquardt, started
from the linear solution at ``init``), iterating while the residual falls -
the paper's "iterate until the residual vanishes".

A pure perspective camera cannot fix the centre this way (a shift of ``c``
is absorbed by ``tx, ty``); the fisheye's radial distortion is what makes the
centre observable from one view.  Several views (``list`` inputs) share the
centre and each have their own ``m``.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from core.errors import UsageError


def _as_views(image_points, board_points):
    if isinstance(image_points, (list, tuple)) and len(image_points) and np.ndim(image_points[0]) == 2:
        ims, bds = list(image_points), list(board_points)
    else:
        ims, bds = [image_points], [board_points]
    out = []
    for ip, bp in zip(ims, bds):
        ip = np.asarray(ip, float).reshape(-1, 2)
        bp = np.asarray(bp, float)
        bp = bp.reshape(len(ip), -1)
        ok = np.all(np.isfinite(ip), axis=1) & np.all(np.isfinite(bp), axis=1)
        if bp.shape[1] == 3:
            bp = _plane_coords(bp, ok)
        if ok.sum() < 6:
            raise UsageError(f"rac_centre: a view needs at least 6 points, got {int(ok.sum())}")
        out.append((ip[ok], bp[ok]))
    return out


def _plane_coords(P, ok):
    """2-D coordinates of coplanar 3-D points in their own plane (UsageError if not coplanar).

    Z-constant boards keep their X, Y; any other plane (world coordinates of
    a tilted board) gets an orthonormal in-plane basis.
    """
    out = np.full((len(P), 2), np.nan)
    Q = P[ok]
    if len(Q) < 3:
        return out
    if np.ptp(Q[:, 2]) <= 1e-9 * max(1.0, float(np.ptp(Q[:, :2]))):
        out[ok] = Q[:, :2]
        return out
    q0 = Q.mean(axis=0)
    _, sv, vt = np.linalg.svd(Q - q0, full_matrices=False)
    if sv[2] > 1e-6 * sv[0]:
        raise UsageError("rac_centre: board points must be coplanar")
    out[ok] = (Q - q0) @ vt[:2].T
    return out


def _design(ip, bp, c):
    xd, yd = ip[:, 0] - c[0], ip[:, 1] - c[1]
    X, Y = bp[:, 0], bp[:, 1]
    return np.column_stack([yd * X, yd * Y, yd, -xd * X, -xd * Y, -xd])


def rac_linear(image_points, board_points, centre):
    """Tsai's linear RAC solution ``m = (r11, r12, tx, r21, r22, ty)`` (unit norm) for a fixed centre.

    Returns
    -------
    m : (6,) and the smallest singular value (residual) of the scaled system
    """
    A = _design(np.asarray(image_points, float), np.asarray(board_points, float), centre)
    scale = np.linalg.norm(A, axis=1, keepdims=True)
    An = A / np.maximum(scale, 1e-12)
    _, s, vt = np.linalg.svd(An, full_matrices=False)
    return vt[-1], float(s[-1])


def _angles(ip, bp, c, m):
    """Signed angle (rad) from the predicted (x, y) of each point to its p - c."""
    xd, yd = ip[:, 0] - c[0], ip[:, 1] - c[1]
    X, Y = bp[:, 0], bp[:, 1]
    xc = m[0] * X + m[1] * Y + m[2]
    yc = m[3] * X + m[4] * Y + m[5]
    return np.arctan2(xc * yd - yc * xd, xc * xd + yc * yd)


def _oriented(ip, bp, c, m):
    """m with the sign that points (x, y) the same way as p - c for most points."""
    return m if np.mean(np.abs(_angles(ip, bp, c, m)) < np.pi / 2) >= 0.5 else -m


def rac_centre(image_points, board_points, init=None, *, return_info=False, min_radius_px=3.0,
               max_shift_px=None):
    """Optical centre from planar-target correspondences by the radial alignment constraint.

    Parameters
    ----------
    image_points : (N, 2) array, or a list of them (one per view)
        Observed target points (OpenCV pixels); NaN rows are ignored.
    board_points : (N, 2) or (N, 3) array, or a list of them
        The same points on the target plane (any unit); 3-D points must be
        coplanar (Z constant, or any plane: world coordinates of a board).
    init : (cx, cy)
        Start (e.g. the image-circle centre); default the mean image point.
    return_info : bool
        Also return a dict: ``rms_rad`` (RMS of the angle residuals),
        ``iterations``, ``history`` (residual per outer iteration).
    min_radius_px : float
        Points closer than this to the current centre carry no direction and
        are ignored.
    max_shift_px : float or None
        Bound on the distance of the centre from ``init`` in each coordinate
        (default: a quarter of the points' spread, at least 20 px); a view
        that barely constrains the centre (a small, far, near-perspective
        target) otherwise runs away.  ``info["centre_std_px"]`` says how well
        the data fix it.

    Returns
    -------
    (cx, cy) or ((cx, cy), info)

    Notes
    -----
    The sign of the linear solution is chosen so that ``(x, y)`` and
    ``p - c`` point the same way for most points; the residual is the full
    signed angle between them.
    """
    views = _as_views(image_points, board_points)
    if init is None:
        init = np.concatenate([v[0] for v in views]).mean(axis=0)
    c = np.asarray(init, float)
    ms = [_oriented(ip, bp, c, rac_linear(ip, bp, c)[0]) for ip, bp in views]
    history = []

    def resid(x):
        cc = x[:2]
        out = []
        for k, (ip, bp) in enumerate(views):
            m = x[2 + 6 * k: 8 + 6 * k]
            r = _angles(ip, bp, cc, m / np.linalg.norm(m))
            far = np.hypot(ip[:, 0] - cc[0], ip[:, 1] - cc[1]) > min_radius_px
            out.append(np.where(far, r, 0.0))
        return np.concatenate(out)

    allp = np.concatenate([v[0] for v in views])
    if max_shift_px is None:
        max_shift_px = max(20.0, 0.25 * float(np.max(np.ptp(allp, axis=0))))
    c0 = c.copy()
    nm = 6 * len(views)
    lo = np.r_[c0 - max_shift_px, np.full(nm, -np.inf)]
    hi = np.r_[c0 + max_shift_px, np.full(nm, np.inf)]

    # block-sparse Jacobian: every residual depends on the centre and its own view's m only,
    # so finite differences need 2 + 6 evaluations, not 2 + 6 * views
    from scipy.sparse import lil_matrix

    nres = [len(v[0]) for v in views]
    sp = lil_matrix((sum(nres), 2 + nm), dtype=int)
    sp[:, :2] = 1
    r0 = 0
    for k, nk in enumerate(nres):
        sp[r0:r0 + nk, 2 + 6 * k: 8 + 6 * k] = 1
        r0 += nk

    def fit(x0):
        x0 = x0.copy()
        x0[:2] = np.clip(x0[:2], lo[:2] + 1e-9, hi[:2] - 1e-9)
        return least_squares(resid, x0, method="trf", bounds=(lo, hi), x_scale="jac", jac_sparsity=sp)

    def rms_of(sol):
        """RMS angle over the points used (those far enough from the centre), per degree of freedom:
        the centre and each view's m up to its scale (5) are fitted."""
        cc = sol.x[:2]
        far = np.concatenate([np.hypot(ip[:, 0] - cc[0], ip[:, 1] - cc[1]) > min_radius_px for ip, _ in views])
        dof = max(int(np.count_nonzero(far)) - 2 - 5 * len(views), 1)
        return float(np.sqrt(np.sum(sol.fun[far] ** 2) / dof))

    x = np.concatenate([c] + ms)
    best, sol = None, None
    it = 0
    for it in range(1, 21):     # outer loop: relinearise m at the new centre, refine jointly
        s = fit(x)
        rms = rms_of(s)
        history.append(rms)
        if sol is not None and rms >= best * (1 - 1e-6):
            break
        best, sol = rms, s
        c = sol.x[:2]
        x = np.concatenate([c] + [_oriented(ip, bp, c, rac_linear(ip, bp, c)[0]) for ip, bp in views])
    x = sol.x  # the centre returned and the Jacobian of its uncertainty: the same iterate
    out = (float(x[0]), float(x[1]))
    if return_info:
        J = sol.jac.toarray() if hasattr(sol.jac, "toarray") else sol.jac
        try:
            cov = np.linalg.pinv(J.T @ J) * best ** 2
            std = float(np.sqrt(max(cov[0, 0], 0) + max(cov[1, 1], 0)))
        except np.linalg.LinAlgError:
            std = float("inf")
        at_bound = bool(np.any(np.abs(np.abs(x[:2] - c0) - max_shift_px) < 1e-6))
        return out, {"rms_rad": best, "iterations": it, "history": history, "centre_std_px": std,
                     "at_bound": at_bound}
    return out
