"""A checkerboard's own grid as a calibration cue: its corners form a planar lattice.

Straightness and orthogonality leave one global degeneracy, the valley
``diag(a, a, 1)`` on the rays (:func:`core.geometry.valley_map`): a linear map of
the rays keeps every great circle and every homography of a plane.  A board's
corners say more: the ray of corner ``(i, j)`` is ``∝ R (i, j, 0) + t`` for one
pose ``(R, t)`` per board (the squares are square and equal), which the valley
breaks unless the board faces the camera.

* :func:`detect_boards`: the inner corners of a checkerboard and their grid
  indices, found directly in the fisheye photo
  (``cv2.findChessboardCornersSBWithMeta``, partial boards allowed, a few
  minimal pattern sizes tried, the largest detection kept) and checked
  (:func:`grid_consistent`: every row and column of the grid a smooth curve).
* :func:`board_residuals`: for a lens, each board's pose fitted to its
  corners' rays (a homography by DLT, made a rotation, then Gauss-Newton on
  the angular residual, in each corner's pixel units) and the corners'
  residuals (px): the planar-grid term of :func:`solvers.fit.fit_curves`
  (``boards=``), the pose eliminated at every evaluation (variable
  projection, so the fit's vector and its covariance keep their layout).
* :func:`grid_chi2`: the same residuals along the valley, for
  :func:`solvers.observability.valley_probe`.

No board found: nothing changes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from core.geometry import cross, valley_map
from core.lens.base import tangent_basis

#: minimal inner-corner pattern sizes tried (``CALIB_CB_LARGER`` lets a detection grow past them)
DETECT_SIZES = ((9, 6), (7, 5), (5, 4))
#: a grid row or column may leave a cubic in its index by at most this fraction of its spacing
#: (measured: 0.11 on the urban photos' boards, 0.27 for a misordered 3x4 detection)
#: (perspective and the lens bend and stretch a row smoothly; a misordered corner jumps by a square)
SMOOTH_FRAC = 0.2
#: at least this many corners make a board (a few rows of a few corners say little of the scale)
MIN_CORNERS = 20
#: pixel step of the finite differences of a corner's pixel scale
SCALE_STEP_PX = 0.5
#: a corner is kept while its point asymmetry (:func:`corner_asymmetry`) stays at or below this: an
#: X-junction is point-symmetric (0), one displaced by d from the point scores about (4 / pi) d / r on a
#: circle of radius r, so 0.3 keeps a junction within about a quarter of the sampling radius; an
#: L-junction (a square's corner on the board's border, where the detector may put a corner) scores
#: about 0.5.  Measured: a rendered board's inner corners at most 0.04 and its border's L-junctions
#: 0.49-0.63 (tests/test_grid.py); the urban photos' 144 detected corners at most 0.10; the detected
#: border column of the target render at tilt3 (L-junctions) 0.49-0.63; the 190-degree set's detected
#: corners 4-9 px off the published ones 0.35-0.51, those within 0.7 px of them at most 0.20
ASYMMETRY_MAX = 0.3
#: sampling radii of the asymmetry, as fractions of the corner's smallest grid spacing (inside its four
#: squares)
ASYMMETRY_RADII = (0.25, 0.4)


@dataclass
class Board:
    """One detected checkerboard: ``corners`` (n, 2) px, ``ij`` (n, 2) grid indices (column, row; one
    square a unit), ``group`` the photo, ``pattern`` (columns, rows) of the detected inner corners."""

    corners: np.ndarray
    ij: np.ndarray
    group: int = 0
    pattern: tuple = (0, 0)

    def to_dict(self, residual_px=None) -> dict:
        d = {"group": int(self.group), "pattern": [int(v) for v in self.pattern], "n_corners": len(self.corners),
             "corners": np.round(self.corners, 3).tolist(), "ij": self.ij.astype(int).tolist()}
        if residual_px is not None:
            r = np.hypot(residual_px[:, 0], residual_px[:, 1])
            d.update(rms_px=float(np.sqrt(np.mean(r ** 2))), max_px=float(np.max(r)))
        return d


def _grey8(image):
    """The image as 8-bit grey (any depth, grey or BGR)."""
    g = image if image.ndim == 2 else cv2.cvtColor(image[..., :3], cv2.COLOR_BGR2GRAY)
    if g.dtype == np.uint8:
        return g
    if g.dtype.kind == "f":
        return np.clip(np.nan_to_num(g) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return (g.astype(np.float64) * (255.0 / np.iinfo(g.dtype).max) + 0.5).astype(np.uint8)


def grid_consistent(corners, shape, frac=SMOOTH_FRAC):
    """Whether a detection's corners, a ``shape = (rows, cols)`` grid in row-major order, are one lattice.

    Every row and column of at least four corners must follow a cubic in its
    index (a quadratic for four) (perspective and the lens bend and stretch a row smoothly; a
    misordered corner jumps by a square) to within ``frac`` of its median
    spacing, and no two neighbours may be closer than 2 px.  Returns
    ``(ok, reason)``.
    """
    rows, cols = shape
    P = np.asarray(corners, float).reshape(rows, cols, 2)
    for name, Q in (("row", P), ("column", P.transpose(1, 0, 2))):
        n = Q.shape[1]
        d = np.diff(Q, axis=1)
        step = np.hypot(d[..., 0], d[..., 1])
        if np.any(step < 2.0):
            return False, f"corners closer than 2 px along a {name}"
        if n < 4:
            continue
        k = np.arange(n, dtype=float)
        V = np.vander(k, min(4, n - 1))  # a cubic (a quadratic for four corners)
        coef = np.linalg.lstsq(V, Q.transpose(1, 0, 2).reshape(n, -1), rcond=None)[0]
        dev = np.abs(V @ coef - Q.transpose(1, 0, 2).reshape(n, -1)).reshape(n, -1, 2)
        worst = float(np.max(np.hypot(dev[..., 0], dev[..., 1]).max(0) / np.median(step, axis=1)))
        if worst > frac:
            return False, f"a {name} leaves a cubic by {worst:.2f} of its spacing (> {frac})"
    return True, ""


def corner_asymmetry(grey, corners, ij, radii=ASYMMETRY_RADII, n=32):
    """How far each detected corner is from a checkerboard X-junction: the point asymmetry of the image
    about it, ``mean |I(c + v) - I(c - v)| / contrast`` over ``n`` directions on circles of radius
    ``f * s`` (``f`` of ``radii``, ``s`` the corner's smallest spacing to its grid neighbours, at least
    1.5 px), the largest over the radii; ``contrast`` the 90th minus the 10th percentile on the circle.

    An X-junction looks the same turned by 180 deg about its centre (0); a point off the junction, or an
    L-junction on the board's border, does not (about 0.5).  ``grey`` float or 8-bit, ``ij`` the grid
    indices (column, row).  Returns ``(n_corners,)`` float.
    """
    g = cv2.GaussianBlur(np.asarray(grey, np.float32), (0, 0), 0.7)
    c = np.asarray(corners, float)
    ij = np.asarray(ij, int)
    pos = {(int(a), int(b)): k for k, (a, b) in enumerate(ij)}
    s = np.full(len(c), np.inf)
    for k, (a, b) in enumerate(ij):
        for da, db in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            j = pos.get((int(a) + da, int(b) + db))
            if j is not None:
                s[k] = min(s[k], float(np.hypot(*(c[j] - c[k]))))
    s[~np.isfinite(s)] = 3.0 / min(radii)  # a corner without a grid neighbour: its smallest circle 3 px
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    worst = np.zeros(len(c))
    for f in radii:
        r = np.maximum(f * s, 1.5)[:, None]
        x = (c[:, :1] + r * np.cos(th)).astype(np.float32)
        y = (c[:, 1:] + r * np.sin(th)).astype(np.float32)
        v = cv2.remap(g, x, y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        contrast = np.maximum(np.percentile(v, 90, axis=1) - np.percentile(v, 10, axis=1), 1e-6)
        e = np.mean(np.abs(v - np.roll(v, n // 2, axis=1)), axis=1) / contrast
        worst = np.maximum(worst, e)
    return worst


def detect_boards(image, group=0, sizes=DETECT_SIZES, min_corners=MIN_CORNERS, asymmetry_max=ASYMMETRY_MAX):
    """The checkerboard of a fisheye photo, with its corners' grid indices: ``(boards, log)``.

    Each minimal pattern size of ``sizes`` is tried with
    ``cv2.findChessboardCornersSBWithMeta`` (exhaustive, sub-pixel accurate,
    ``CALIB_CB_LARGER``: a partly hidden or larger board is found as the
    grid actually seen); detections failing :func:`grid_consistent` are
    rejected, corners that are no X-junction (:func:`corner_asymmetry` above
    ``asymmetry_max``: the border's L-junctions, corners off their junction)
    are left out, and the largest detection left is kept (one board a photo).

    Returns
    -------
    boards : list of Board (empty or one)
    log : list of dict, one per size tried (``size``, ``found``, ``n``, ``dropped`` (corners no
    X-junction), ``why``)
    """
    g = _grey8(np.asarray(image))
    flags = cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY | cv2.CALIB_CB_LARGER
    best, log = None, []
    for size in sizes:
        ok, c, meta = cv2.findChessboardCornersSBWithMeta(g, tuple(int(v) for v in size), flags)
        row = {"size": [int(v) for v in size], "found": bool(ok)}
        if ok and c is not None and meta is not None:
            rows, cols = meta.shape[:2]
            c = np.asarray(c, float).reshape(-1, 2)
            row["n"] = len(c)
            good, why = (False, "corner count does not match the grid") if len(c) != rows * cols else \
                grid_consistent(c, (rows, cols))
            k = np.arange(len(c))
            ij = np.stack([k % cols, k // cols], 1).astype(float)
            if good:
                keep = corner_asymmetry(g, c, ij) <= asymmetry_max
                row["dropped"] = int(np.count_nonzero(~keep))
                c, ij = c[keep], ij[keep]
            if good and len(c) < min_corners:
                good, why = False, f"fewer than {min_corners} corners"
            row["accepted"] = bool(good)
            if why:
                row["why"] = why
            if good and (best is None or len(c) > len(best.corners)):
                best = Board(c, ij, int(group), (cols, rows))
        log.append(row)
    return ([best] if best is not None else []), log


# -- the planar-grid residual --------------------------------------------------------------

def _rotvec(w):
    """Rotation matrix of the rotation vector ``w`` (Rodrigues)."""
    th = float(np.linalg.norm(w))
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]], float)
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + math.sin(th) / th * K + (1 - math.cos(th)) / th ** 2 * (K @ K)


def _dlt_pose(rays, ij):
    """A start pose from the homography ``ray ∝ H (i, j, 1)`` (DLT), made a rotation: ``(R, t)``."""
    x = np.column_stack([ij, np.ones(len(ij))])
    # normalise the board coordinates for a well-conditioned DLT
    m, s = ij.mean(0), max(float(np.std(ij)), 1e-9)
    T = np.array([[1 / s, 0, -m[0] / s], [0, 1 / s, -m[1] / s], [0, 0, 1]])
    xn = x @ T.T
    A = np.zeros((2 * len(x), 9))
    e1, e2 = np.moveaxis(tangent_basis(rays), 2, 0)
    for k, e in enumerate((e1, e2)):  # e . (H x) = 0 for both tangent directions
        A[k::2] = (e[:, :, None] * xn[:, None, :]).reshape(len(x), 9)
    H = np.linalg.eigh(A.T @ A)[1][:, 0].reshape(3, 3) @ T  # the null vector (9 x 9: cheaper than A's SVD)
    if np.sum(np.einsum("ni,ni->n", rays, x @ H.T)) < 0:
        H = -H
    lam = 2.0 / (np.linalg.norm(H[:, 0]) + np.linalg.norm(H[:, 1]))
    r1, r2, t = lam * H[:, 0], lam * H[:, 1], lam * H[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, cross(r1, r2)]))
    R = U @ Vt
    if np.linalg.det(R) < 0:
        R = U @ np.diag([1, 1, -1]) @ Vt
    return R, t


def fit_pose(rays, ij, scale, iters=30, start=None):
    """The pose ``(R, t)`` that best explains one board's corner ``rays``, and the residuals (px).

    Minimises ``sum_k |tan-plane offset of R (i, j, 0) + t from ray k| / scale_k``
    (``scale_k`` rad per px at the corner: the residual in pixels) by
    Newton's method (the exact Hessian, :func:`_pose_hessian`, where it is
    positive definite, else Gauss-Newton's) from :func:`_dlt_pose` (or from
    ``start``, a pose ``(R, t)`` near the answer: the previous evaluation's),
    with a halving line search, to convergence (a smooth function of the rays,
    as the fit's finite differences need).

    Returns
    -------
    R, t, residual (n, 2) px
    """
    X = np.column_stack([ij, np.zeros(len(ij))])
    e1, e2 = np.moveaxis(tangent_basis(rays), 2, 0)
    E = np.stack([e1, e2], 1)  # (n, 2, 3)
    w = 1.0 / scale

    def resid(R, t):
        p = X @ R.T + t
        rp = np.einsum("ni,ni->n", rays, p)
        return p, rp, np.einsum("nki,ni->nk", E, p) / rp[:, None] * w[:, None]

    R, t = _dlt_pose(rays, ij) if start is None else start
    p, rp, res = resid(R, t)
    if start is not None and not np.all(rp > 0):
        R, t = _dlt_pose(rays, ij)
        p, rp, res = resid(R, t)
    cost = float(np.sum(res ** 2))
    for _ in range(iters):
        ep = np.einsum("nki,ni->nk", E, p)
        D = (E - (ep / rp[:, None])[:, :, None] * rays[:, None, :]) / rp[:, None, None] * w[:, None, None]
        # d res / d omega (R <- exp(omega) R moves p by omega x (p - t)): (p - t) x D
        J = np.concatenate([cross((p - t)[:, None, :], D), D], 2).reshape(-1, 6)
        A = _pose_hessian(rays, E, w, p - t, rp, ep, res, D, J)
        g = J.T @ res.reshape(-1)
        delta = -np.linalg.solve(A + 1e-12 * np.trace(A) * np.eye(6), g)
        if np.linalg.norm(delta) <= 1e-13 * (1 + np.linalg.norm(t)):
            break  # converged: a line search would only meet rounding
        for half in range(8):
            R2, t2 = _rotvec(delta[:3]) @ R, t + delta[3:]
            p2, rp2, res2 = resid(R2, t2)
            c2 = float(np.sum(res2 ** 2)) if np.all(rp2 > 0) else math.inf
            if c2 <= cost:
                break
            if half == 0 and -float(g @ delta) <= 1e-12 * cost:
                half = 8  # the full step's predicted decrease is rounding: converged, no line search
                break
            delta = 0.5 * delta
        else:
            break
        if half == 8:
            break
        done = cost - c2 <= 1e-15 * max(cost, 1e-300) or np.linalg.norm(delta) <= 1e-13 * (1 + np.linalg.norm(t))
        R, t, p, rp, res, cost = R2, t2, p2, rp2, res2, c2
        if done:
            break
    return R, t, res


def _pose_hessian(rays, E, w, q, rp, ep, res, D, J):
    """Half the Hessian of a board's sum of squares by its pose step ``(omega, tau)`` (``R <- exp(omega) R``,
    ``t <- t + tau``): ``J^T J`` plus the residuals times their second derivatives, or ``J^T J`` alone
    (Gauss-Newton) where that sum is not positive definite.

    The second derivatives: of ``res = w (e . p) / (r . p)`` by the corner ``p``,
    ``w (2 (e . p) r r^T / (r . p)^3 - (e r^T + r e^T) / (r . p)^2)``, through ``dp = [-q]_x omega + tau``
    (``q = p - t``); and of ``p`` by ``omega``, ``(e_i q_j + e_j q_i) / 2 - delta_ij q`` (the exponential's
    second-order term).  Gauss-Newton alone converges only linearly here, where the board's distance is
    weakly determined (a sixth of the error left per step on the urban photos' board); Newton's in a few.
    """
    A = J.T @ J
    u = np.einsum("nk,n,nki->ni", res, w, E)
    beta = np.einsum("nk,n,nk->n", res, w, ep)
    M = (2.0 * (beta / rp ** 3)[:, None, None] * rays[:, :, None] * rays[:, None, :]
         - (u[:, :, None] * rays[:, None, :] + rays[:, :, None] * u[:, None, :]) / (rp ** 2)[:, None, None])
    Qx = np.zeros(q.shape + (3,))  # [-q]_x
    Qx[:, 0, 1], Qx[:, 0, 2], Qx[:, 1, 2] = q[:, 2], -q[:, 1], q[:, 0]
    Qx[:, 1, 0], Qx[:, 2, 0], Qx[:, 2, 1] = -q[:, 2], q[:, 1], -q[:, 0]
    MQ = M @ Qx
    S = np.zeros((6, 6))
    S[:3, :3] = np.einsum("nji,njk->ik", Qx, MQ)
    S[:3, 3:] = np.einsum("nji,njk->ik", Qx, M)
    S[3:, :3] = S[:3, 3:].T
    S[3:, 3:] = M.sum(0)
    g = np.einsum("nk,nki->ni", res, D)
    S[:3, :3] += 0.5 * (g.T @ q + q.T @ g) - float(np.sum(g * q)) * np.eye(3)
    H = A + S
    try:
        np.linalg.cholesky(H)
    except np.linalg.LinAlgError:
        return A
    return H


def corner_scale(rays_at, corners, step=SCALE_STEP_PX):
    """Radians per pixel at each corner: ``sqrt |dr/du x dr/dv|`` (forward differences) of the ray function
    ``rays_at(pixels) -> (rays, ok)``, called once on the corners and their neighbours (:func:`_steps`);
    the median where undefined.  Returns ``(rays, ok, scale)`` of the corners."""
    r, ok = rays_at(_steps(corners, step))
    return _scale_of(r, ok, len(corners), step)[:3]


def _steps(q, step=SCALE_STEP_PX):
    """The corners ``q``, then each moved ``step`` px along x, then along y: ``(3 n, 2)``."""
    q = np.asarray(q, float)
    return np.vstack([q, q + [step, 0.0], q + [0.0, step]])


def _scale_of(r, ok, n, step):
    """:func:`corner_scale` of the rays ``r`` and mask ``ok`` of :func:`_steps`'s ``3 n`` pixels:
    ``(rays, ok, scale, rays one step along x, along y)`` of the corners."""
    r0, ru, rv = r[:n], r[n:2 * n], r[2 * n:]
    ok0, oku, okv = ok[:n], ok[n:2 * n], ok[2 * n:]
    s = np.sqrt(np.linalg.norm(cross(ru - r0, rv - r0), axis=1)) / step
    good = ok0 & oku & okv & np.isfinite(s) & (s > 0)
    fill = float(np.median(s[good])) if np.any(good) else 1.0
    return r0, ok0, np.where(good, s, fill), ru, rv


def board_residuals(model, boards, pixel=True, poses=None):
    """Each board's corner residuals (n, 2) under ``model`` (px with ``pixel``, else radians), pose fitted.

    Corners whose ray is undefined get a zero residual (their count is
    ``invalid``).  ``poses``: a dict kept between calls, each board's last
    pose (the start of its next fit).  Returns a list of ``(residual, invalid count)``.
    """
    return [(r, inv) for r, inv, _ in board_terms(model, boards, pixel, poses)]


def board_terms(model, boards, pixel=True, poses=None, tangents=None):
    """:func:`board_residuals` and, with ``tangents`` (pixels ``(M, 2)`` -> ``(d ray / d x (M, 3, T), rays,
    ok)``, :func:`solvers.jacobian.ray_tangents` with its rays), each board's residual tangent
    ``(n, 2, T)`` with its pose eliminated (:func:`_eliminated_tangent`).  Each board's corners and their
    neighbours are unprojected once.

    Returns a list of ``(residual, invalid count, tangent or None)``.
    """
    out = []
    for k, b in enumerate(boards):
        n = len(b.corners)
        if tangents is None:
            r, rok = model.unproject(_steps(b.corners))
            D = None
        else:
            D, r, rok = tangents(_steps(b.corners))
            th = np.arctan2(np.hypot(r[:, 0], r[:, 1]), r[:, 2])  # the field-of-view test of unproject
            rok = rok & (th <= model.theta_max * (1 + 1e-12))
            r = np.where(rok[:, None], r, np.nan)
        r0, ok, s, ru, rv = _scale_of(r, rok, n, SCALE_STEP_PX)
        if not pixel:
            s = np.ones_like(s)
        res = np.zeros((n, 2))
        dres = None if D is None else np.zeros((n, 2, D.shape[2]))
        if np.count_nonzero(ok) >= 6:
            Rb, tb, res_ok = fit_pose(r0[ok], b.ij[ok], s[ok], start=None if poses is None else poses.get(k))
            res[ok] = res_ok
            if poses is not None:
                poses[k] = (Rb, tb)
            if D is not None:
                dres[ok] = _eliminated_tangent(b.ij[ok], (r0[ok], ru[ok], rv[ok]), s[ok], (Rb, tb), pixel,
                                               (D[:n][ok], D[n:2 * n][ok], D[2 * n:][ok]))
        out.append((res, int(np.count_nonzero(~ok)), dres))
    return out


def _eliminated_tangent(ij, rays, s, pose, pixel, tangents):
    """Tangent ``(n, 2, T)`` of one board's residuals, its pose eliminated (variable projection).

    ``rays``: the corners' rays and those one ``step`` along x and y; ``tangents``: their derivatives.
    The residuals' tangent at the fitted pose, less its projection on the pose's own six directions
    (Kaufman's form of the variable-projection Jacobian): the gradient of the sum of squares it gives is
    exact (the pose is optimal), the second-order term of the pose's response is left out.
    """
    r, ru, rv = rays
    d0, du, dv = tangents
    n, T = d0.shape[0], d0.shape[2]
    ds = np.zeros((n, T))
    if pixel:
        a, c = ru - r, rv - r
        cr = cross(a, c)
        ncr = np.linalg.norm(cr, axis=1)
        dcr = _cross_t(du - d0, c[:, :, None]) + _cross_t(a[:, :, None], dv - d0)
        good = np.isfinite(ncr) & (ncr > 0)
        ds[good] = (s[good] / (2 * ncr[good] ** 2))[:, None] * np.einsum("ni,nit->nt", cr[good], dcr[good])
    R, t = pose
    p = np.column_stack([ij, np.zeros(n)]) @ R.T + t
    rp = np.einsum("ni,ni->n", r, p)
    e1, e2 = np.moveaxis(tangent_basis(r), 2, 0)  # its helper axis is ax below
    ax = np.where(np.abs(r[:, 2:3]) < 0.9, np.array([[0.0, 0.0, 1.0]]), np.array([[1.0, 0.0, 0.0]]))
    nc = np.linalg.norm(cross(r, ax), axis=1)
    dc = _cross_t(d0, ax[:, :, None])
    de1 = (dc - e1[:, :, None] * np.einsum("ni,nit->nt", e1, dc)[:, None, :]) / nc[:, None, None]
    de2 = _cross_t(d0, e1[:, :, None]) + _cross_t(r[:, :, None], de1)
    E, dE = np.stack([e1, e2], 1), np.stack([de1, de2], 1)  # (n, 2, 3), (n, 2, 3, T)
    w = 1.0 / s
    ep = np.einsum("nki,ni->nk", E, p)
    res = ep / rp[:, None] * w[:, None]
    drp = np.einsum("nit,ni->nt", d0, p)
    dx = (np.einsum("nkit,ni->nkt", dE, p) / rp[:, None, None]
          - (ep / rp[:, None] ** 2)[:, :, None] * drp[:, None, :]) * w[:, None, None] \
        - res[:, :, None] * (ds / s[:, None])[:, None, :]
    G = (E - (ep / rp[:, None])[:, :, None] * r[:, None, :]) / rp[:, None, None] * w[:, None, None]
    Jp = np.concatenate([cross((p - t)[:, None, :], G), G], 2).reshape(-1, 6)
    Jx = dx.reshape(-1, T)
    A = Jp.T @ Jp
    Jx = Jx - Jp @ np.linalg.solve(A + 1e-12 * np.trace(A) * np.eye(6), Jp.T @ Jx)
    return Jx.reshape(n, 2, T)


def _cross_t(a, b):
    """Cross product along axis 1 of arrays ``(n, 3, T)`` (either may have ``T = 1``)."""
    return cross(a, b, axis=1)


def grid_chi2(lens, boards, inflate=1.0):
    """What the boards charge a move along the valley to ``a``: a function ``a -> chi2`` (0 at ``a = 1``).

    The corners' rays (and those half a pixel off, for the pixel scale) by
    ``lens`` are mapped by :func:`core.geometry.valley_map`; each board's pose
    is refitted (:func:`fit_pose`) and the rise of the sum of squared pixel
    residuals is charged in units of their variance at ``a = 1``
    (per component, ``2n - 6`` degrees of freedom a board), divided by
    ``inflate`` (the residuals' correlation).
    """
    data = []
    for b in boards:
        q = np.asarray(b.corners, float)
        _, ok, _ = corner_scale(lambda p: lens.unproject(p), q)
        if np.count_nonzero(ok) >= 6:
            data.append((q[ok], b.ij[ok]))
    if not data:
        return None

    starts = {}

    def sums(a):
        out = []
        for k, (q, ij) in enumerate(data):
            r, _, s = corner_scale(lambda p: (valley_map(lens.unproject(p)[0], a), np.ones(len(p), bool)), q)
            R, t, res = fit_pose(r, ij, s, start=starts.get(k))
            starts.setdefault(k, (R, t))  # every a starts from the pose at a = 1
            out.append(float(np.sum(res ** 2)))
        return np.array(out)

    base = sums(1.0)
    dof = np.array([max(2 * len(q) - 6, 1) for q, _ in data], float)
    var = np.maximum(base / dof, 1e-12)

    def chi2(a):
        return float(np.sum((sums(a) - base) / var)) / float(inflate)

    return chi2
