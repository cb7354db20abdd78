"""Automatic extraction of the images of straight 3D lines from a fisheye image.

Pipeline (:func:`extract_curves`), vectorised except the loops over curves:

1. **Points** (:func:`ridge_points_multiscale`, :func:`edge_points`): sub-pixel
   centre lines of thin dark or bright lines (Steger's Hessian ridge at a few
   scales, per pixel the scale-normalised strongest: the point where the first
   derivative across the line vanishes, accepted when it lies in its own pixel,
   the Hessian is anisotropic (drops crossings) and both sides of it are alike
   (drops the shoulders of step edges)), or step edges (gradient maxima along
   the gradient, parabola refined).  ``mode="auto"`` runs a first pass of both
   at half resolution and keeps ridges unless edges give far more straight
   length (:func:`choose_mode`).
2. **Linking** (:func:`link_points`): 8-neighbours are joined when their
   tangents agree, their offset runs along the tangent and the polarity
   matches; connected components are ordered breadth-first from an end point
   and cut wherever the order jumps (branches, loops); chain ends next to
   junctions are trimmed.
3. **Straightness** (:func:`split_curves`): with a lens guess every chain is
   mapped to rays and split, Douglas-Peucker style on the sphere, until each
   piece lies on one great circle within a tolerance of ``split_tol_px``
   (converted to an angle); corners are cut there.
4. **Merging** (:func:`merge_curves`): pieces of one line broken at crossings
   are joined end to end when the gap is short, the tangents continue, the
   points next to the join lie on one great circle tightly and the union on one
   great circle loosely.
5. **Second pass**: :func:`straighten_lens` (a two-parameter radial lens
   fitted to make the first pass's curves great circles) replaces the guess and
   steps 3-4 are redone with tight tolerances.
6. **Families** (:func:`group_families`): the pole (plane normal) of each
   curve's great circle; parallel 3D lines share a vanishing direction ``v``
   so their poles lie on the great circle ``n . v = 0``; sequential RANSAC
   finds the vanishing directions, near-identical ones are fused and every
   curve takes its nearest (-1: none within the tolerance).

Short curves, closed curves and short curves in no family are dropped.  The
first lens guess (:func:`lens_guess`) is equidistant from the image circle and
a nominal FOV; :func:`refine_with_lens` redoes steps 3, 4 and 6 with a fitted
lens.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components

from core.errors import UsageError
from core.lens import Equidistant, PaperPoly
from solvers.circle import circle_robust, to_grey
from solvers.curves import CurveSet

# -- lens guess -----------------------------------------------------------------------------


def lens_guess(image_size, circle=None, fov_deg=185.0):
    """An equidistant lens from the image circle (or the frame) and a nominal FOV.

    Without a circle the frame is taken as full-frame fisheye: centre at the
    image centre and the half diagonal at ``fov_deg / 2``.
    """

    w, h = (int(v) for v in image_size)
    if circle is None:
        cx, cy, R = (w - 1) / 2.0, (h - 1) / 2.0, 0.5 * math.hypot(w, h)
    else:
        cx, cy, R = (float(v) for v in circle)
    return Equidistant((w, h), (cx, cy), fov_deg, {"f": R / math.radians(fov_deg / 2.0)})


def _rays(lens, pts):
    """Unit rays of pixels; NaN rows where the lens is undefined."""
    d, ok = lens.unproject(np.asarray(pts, float).reshape(-1, 2))
    return d, ok


def great_circle(rays):
    """Pole (unit normal) of the least-squares great circle of unit rays, and its RMS (rad)."""
    S = rays.T @ rays
    wv, vv = np.linalg.eigh(S)
    return vv[:, 0], math.sqrt(max(wv[0], 0.0) / max(len(rays), 1))


# -- 1. points ------------------------------------------------------------------------------


def _blur(grey, sigma):
    return cv2.GaussianBlur(grey, (0, 0), sigma) if sigma > 0 else grey


def _derivs(g):
    k1 = np.array([[-0.5, 0.0, 0.5]], np.float32)
    k2 = np.array([[1.0, -2.0, 1.0]], np.float32)
    gx = cv2.filter2D(g, cv2.CV_32F, k1, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.filter2D(g, cv2.CV_32F, k1.T, borderType=cv2.BORDER_REPLICATE)
    gxx = cv2.filter2D(g, cv2.CV_32F, k2, borderType=cv2.BORDER_REPLICATE)
    gyy = cv2.filter2D(g, cv2.CV_32F, k2.T, borderType=cv2.BORDER_REPLICATE)
    gxy = cv2.filter2D(gx, cv2.CV_32F, k1.T, borderType=cv2.BORDER_REPLICATE)
    return gx, gy, gxx, gyy, gxy


class Points:
    """Sub-pixel feature points, at most one per pixel.

    Attributes
    ----------
    xy : (N, 2) float64 sub-pixel positions
    pix : (N, 2) int pixel (x, y) each point belongs to
    tangent : (N, 2) float64 unit tangent
    strength : (N,) float64
    polarity : (N,) int  (+1 dark line / -1 bright line for ridges; 0 for edges,
        whose normal already carries the sign)
    normal : (N, 2) float64 (edges: towards brighter)
    """

    def __init__(self, xy, pix, tangent, strength, polarity, normal):
        self.xy, self.pix, self.tangent = xy, pix, tangent
        self.strength, self.polarity, self.normal = strength, polarity, normal

    def __len__(self):
        return len(self.xy)

    def take(self, m):
        return Points(self.xy[m], self.pix[m], self.tangent[m], self.strength[m], self.polarity[m], self.normal[m])


def ridge_points(grey, mask=None, sigma=1.5, rel=0.12, abs_min=2e-3, anis=0.5, sym=0.5) -> Points:
    """Steger ridge points of thin dark and bright lines.

    Parameters
    ----------
    grey : (h, w) float32 in [0, 1]
    mask : (h, w) bool or None
        Where points may lie (inside the image circle).
    sigma : float
        Gaussian scale (px); about line width / sqrt(3) or more.
    rel : float
        Strength threshold relative to the 99.5th percentile of |lambda|.
    abs_min : float
        Absolute floor of the strength threshold.
    anis : float
        Accept only where |lambda_2| < anis * |lambda_1| (rejects crossings).
    sym : float
        Accept only where the two sides (2 sigma + 1 px away) differ by less
        than ``sym`` times the centre's contrast (rejects step edges).
    """
    g = _blur(grey, sigma)
    gx, gy, gxx, gyy, gxy = _derivs(g)
    half_tr = cv2.addWeighted(gxx, 0.5, gyy, 0.5, 0.0)
    disc = cv2.magnitude(cv2.addWeighted(gxx, 0.5, gyy, -0.5, 0.0), gxy)
    # |lambda_1| = |half_tr| + disc (the eigenvalue of the trace's sign), |lambda_2| = | |half_tr| - disc |
    aht = np.abs(half_tr)
    s = aht + disc
    valid = np.ones_like(s, bool) if mask is None else mask
    sv = s[::2, ::2][valid[::2, ::2]]
    if sv.size == 0:
        return _empty_points()
    thr = max(abs_min, rel * float(np.percentile(sv, 99.5)))
    cand = (s > thr)
    cand &= valid
    cand &= np.abs(aht - disc) < anis * s
    yy, xx = np.nonzero(cand)
    a, b, c = gxx[yy, xx].astype(np.float64), gxy[yy, xx].astype(np.float64), gyy[yy, xx].astype(np.float64)
    sc = s[yy, xx].astype(np.float64)
    lam = np.where(half_tr[yy, xx] >= 0, sc, -sc)
    # eigenvector of lam: (b, lam - a) or (lam - c, b), whichever is longer
    v1 = np.stack([b, lam - a], 1)
    v2 = np.stack([lam - c, b], 1)
    n = np.where((np.hypot(*v1.T) >= np.hypot(*v2.T))[:, None], v1, v2)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    gn = gx[yy, xx] * n[:, 0] + gy[yy, xx] * n[:, 1]
    t = -gn / lam
    off = t[:, None] * n
    keep = (np.abs(off[:, 0]) <= 0.5) & (np.abs(off[:, 1]) <= 0.5)
    xy = np.stack([xx, yy], 1)[keep] + off[keep]
    nn = n[keep]
    # a line, not the shoulder of a step edge: both sides alike, the centre unlike them
    side = 2.0 * sigma + 1.0
    ic = _sample(g, xy)
    ip, im = _sample(g, xy + side * nn), _sample(g, xy - side * nn)
    line_like = np.abs(ip - im) < sym * np.abs(ic - 0.5 * (ip + im))
    xy, nn, kk = xy[line_like], nn[line_like], np.flatnonzero(keep)[line_like]
    tan = np.stack([-nn[:, 1], nn[:, 0]], 1)
    pol = np.sign(lam[kk]).astype(int)
    return Points(xy, np.stack([xx, yy], 1)[kk], tan, s[yy, xx][kk].astype(np.float64), pol, nn)


def _sample(img, xy):
    """Bilinear samples of an image at (N, 2) points (clamped to the border)."""
    h, w = img.shape
    x = np.clip(xy[:, 0], 0, w - 1.000001)
    y = np.clip(xy[:, 1], 0, h - 1.000001)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    a, b = img[y0, x0], img[y0, x0 + 1]
    c, d = img[y0 + 1, x0], img[y0 + 1, x0 + 1]
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy


def ridge_points_multiscale(grey, mask=None, sigmas=(1.5, 3.0), gamma=0.75, **kw) -> Points:
    """Ridge points over several scales; per pixel the scale of largest sigma^(2 gamma) |lambda|.

    Thin and wide lines both need a scale of about their width (Steger: sigma
    >= width / (2 sqrt 3)); the scale-normalised strength (Lindeberg's gamma)
    picks it per pixel.
    """
    best = None
    for sg in sigmas:
        P = ridge_points(grey, mask, sg, **kw)
        P.strength = P.strength * sg ** (2 * gamma)
        P.scale = np.full(len(P), sg)
        if best is None:
            best = P
            continue
        allp = Points(np.r_[best.xy, P.xy], np.r_[best.pix, P.pix], np.r_[best.tangent, P.tangent],
                      np.r_[best.strength, P.strength], np.r_[best.polarity, P.polarity], np.r_[best.normal, P.normal])
        allp.scale = np.r_[best.scale, P.scale]
        # one point per pixel: the strongest
        key = allp.pix[:, 1].astype(np.int64) * grey.shape[1] + allp.pix[:, 0]
        order = np.lexsort((-allp.strength, key))
        first = np.r_[True, key[order][1:] != key[order][:-1]]
        sel = order[first]
        sc = allp.scale[sel]
        best = allp.take(sel)
        best.scale = sc
    return best


def edge_points(grey, mask=None, sigma=1.0, rel=0.15, abs_min=4e-3) -> Points:
    """Step-edge points: gradient maxima along the gradient, refined by a parabola."""
    g = _blur(grey, sigma)
    gx, gy, *_ = _derivs(g)
    mag = np.hypot(gx, gy)
    valid = np.ones_like(mag, bool) if mask is None else mask
    if not valid.any():
        return _empty_points()
    thr = max(abs_min, rel * float(np.percentile(mag[valid], 99.5)))
    h, w = mag.shape
    cand = valid & (mag > thr)
    cand[0, :] = cand[-1, :] = False
    cand[:, 0] = cand[:, -1] = False
    yy, xx = np.nonzero(cand)
    ang = np.arctan2(gy[yy, xx], gx[yy, xx])
    dx = np.rint(np.cos(ang)).astype(int)
    dy = np.rint(np.sin(ang)).astype(int)
    m0 = mag[yy, xx]
    mp = mag[yy + dy, xx + dx]
    mn = mag[yy - dy, xx - dx]
    keep = (m0 >= mp) & (m0 > mn)
    yy, xx, dx, dy, m0, mp, mn = (a[keep] for a in (yy, xx, dx, dy, m0, mp, mn))
    den = (mp - 2 * m0 + mn).astype(np.float64)
    off = np.where(den < 0, 0.5 * (mn - mp) / np.where(den < 0, den, -1.0), 0.0)
    off = np.clip(off, -0.5, 0.5) * np.hypot(dx, dy)
    nx, ny = np.cos(ang[keep]), np.sin(ang[keep])
    # the parabola is sampled along the quantised step; its offset projected on the normal
    step_dot_n = (dx * nx + dy * ny) / np.hypot(dx, dy)
    along = off * step_dot_n
    xy = np.stack([xx + along * nx, yy + along * ny], 1)
    nrm = np.stack([nx, ny], 1)
    tan = np.stack([-ny, nx], 1)
    return Points(xy, np.stack([xx, yy], 1), tan, m0.astype(np.float64), np.zeros(len(xx), int), nrm)


def _empty_points():
    z2 = np.zeros((0, 2))
    return Points(z2, z2.astype(int), z2, np.zeros(0), np.zeros(0, int), z2)


# -- 2. linking -----------------------------------------------------------------------------


def link_points(P: Points, shape, *, max_turn_deg=25.0, max_side_px=0.8, jump_px=2.5, trim=0):
    """Link neighbouring points into ordered chains.

    Parameters
    ----------
    P : Points
    shape : (h, w) of the image
    max_turn_deg : largest tangent change between linked neighbours
    max_side_px : largest offset across the tangent between linked neighbours
    jump_px : the BFS order is cut where consecutive points are farther apart
    trim : points dropped at both ends of every chain (ends next to a
        junction are pulled by the crossing line)

    Returns
    -------
    list of (N_i, 2) float64 ordered chains (index arrays into P are not kept)
    """
    n = len(P)
    if n == 0:
        return []
    h, w = shape
    index = -np.ones((h, w), np.int64)
    index[P.pix[:, 1], P.pix[:, 0]] = np.arange(n)
    rows, cols = [], []
    cos_turn = math.cos(math.radians(max_turn_deg))
    for dx, dy in ((1, 0), (1, 1), (0, 1), (-1, 1)):
        x2, y2 = P.pix[:, 0] + dx, P.pix[:, 1] + dy
        ok = (x2 >= 0) & (x2 < w) & (y2 < h)
        i = np.flatnonzero(ok)
        j = index[y2[ok], x2[ok]]
        i, j = i[j >= 0], j[j >= 0]
        if i.size == 0:
            continue
        ti, tj = P.tangent[i], P.tangent[j]
        dot = np.sum(ti * tj, axis=1)
        if np.all(P.polarity == 0):  # edges: normals (towards brighter) must agree in sign
            same = np.sum(P.normal[i] * P.normal[j], axis=1) > cos_turn
        else:
            same = (np.abs(dot) > cos_turn) & (P.polarity[i] == P.polarity[j])
        d = P.xy[j] - P.xy[i]
        side = np.abs(d[:, 0] * ti[:, 1] - d[:, 1] * ti[:, 0])
        along = np.abs(np.sum(d * ti, axis=1)) / np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        good = same & (side < max_side_px) & (along > 0.6)
        rows.append(i[good])
        cols.append(j[good])
    r = np.concatenate(rows) if rows else np.zeros(0, int)
    c = np.concatenate(cols) if cols else np.zeros(0, int)
    G = coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n)).tocsr()
    G = G + G.T
    ncomp, lab = connected_components(G, directed=False)
    sizes = np.bincount(lab, minlength=ncomp)
    chains = []
    first = np.full(ncomp, -1)
    first[lab[::-1]] = np.arange(n)[::-1]
    G = G.tocsr()
    for k in np.flatnonzero(sizes >= 5):
        # G is symmetric: a directed traversal of it is the undirected one, without conversions
        o = breadth_first_order(G, first[k], directed=True, return_predecessors=False)
        o = breadth_first_order(G, o[-1], directed=True, return_predecessors=False)
        pts = P.xy[o]
        gap = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        cuts = np.flatnonzero(gap > jump_px) + 1
        for piece in np.split(pts, cuts):
            if len(piece) > 5 + 2 * trim:
                chains.append(piece[trim:len(piece) - trim] if trim else piece)
    return chains


# -- 3. straightness on the sphere ---------------------------------------------------------


def _arc_len(c):
    return float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1))) if len(c) > 1 else 0.0


def _split_rec(rays, lo, hi, tol, min_pts, out):
    """Douglas-Peucker on the sphere: split rays[lo:hi] until each piece lies within ``tol``
    (rad) of the great circle through its two ends."""
    seg = rays[lo:hi]
    if hi - lo < min_pts:
        return
    a0, a1, a2 = seg[0]
    b0, b1, b2 = seg[-1]
    nc = (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)     # plain floats: cheap
    nn = math.sqrt(nc[0] ** 2 + nc[1] ** 2 + nc[2] ** 2)
    if nn < 1e-12:       # ends coincide (closed or degenerate): split in the middle
        k = len(seg) // 2
    else:
        dev = np.abs(seg @ np.array(nc) / nn)
        k = int(np.argmax(dev))
        if dev[k] <= math.sin(tol):
            out.append((lo, hi))
            return
    k = min(max(k, 1), len(seg) - 2)
    _split_rec(rays, lo, lo + k + 1, tol, min_pts, out)
    _split_rec(rays, lo + k, hi, tol, min_pts, out)


def split_curves(chains, lens, tol_deg=2.0, min_pts=8):
    """Split ordered chains into pieces that each lie on one great circle (under ``lens``).

    Points the lens cannot unproject are dropped first (the chain is cut there).
    """
    out = []
    tol = math.radians(tol_deg)
    if not chains:
        return out
    lens_n = np.cumsum([len(c) for c in chains])[:-1]
    d_all, ok_all = _rays(lens, np.concatenate(chains))
    for c, d, ok in zip(chains, np.split(d_all, lens_n), np.split(ok_all, lens_n)):
        if ok.all():           # the usual case: no cut needed
            if len(c) >= min_pts:
                pieces = []
                _split_rec(d, 0, len(d), tol, min_pts, pieces)
                out.extend(c[a:b] for a, b in pieces)
            continue
        cuts = np.flatnonzero(np.diff(ok.astype(int)) != 0) + 1
        for part, okp, dp in zip(np.split(c, cuts), np.split(ok, cuts), np.split(d, cuts)):
            if not okp[0] or len(part) < min_pts:
                continue
            pieces = []
            _split_rec(dp, 0, len(dp), tol, min_pts, pieces)
            out.extend(part[a:b] for a, b in pieces)
    return out


# -- 4. merging across junction gaps -----------------------------------------------------------


def _end_tangent(c, at_end, k=6):
    """Unit direction leaving the curve at its end (or start), from the last k points."""
    p, q = (c[max(len(c) - k, 0)], c[-1]) if at_end else (c[min(k, len(c)) - 1], c[0])
    vx, vy = float(q[0] - p[0]), float(q[1] - p[1])
    nv = math.hypot(vx, vy)
    return np.array([vx / nv, vy / nv]) if nv > 0 else np.zeros(2)


def _local_dev(ri, rj, ei, ej, W):
    """Worst distance (sin) of the W rays on each side of a join to their common great circle."""
    a = ri[-W:] if ei else ri[:W]
    b = rj[-W:] if ej else rj[:W]
    u = np.concatenate([a, b])
    n, _ = great_circle(u)
    return float(np.max(np.abs(u @ n)))


def merge_curves(curves, lens, *, gap_px=10.0, local_tol_deg=0.25, tol_deg=2.0, cos_join=0.95, window=25):
    """Join curves end to end across short gaps when they continue one great circle.

    Parameters
    ----------
    curves : list of ordered (N, 2) arrays
    lens : lens guess used for the great-circle tests
    gap_px : largest gap between the joined ends
    local_tol_deg : the ``window`` points on each side of the join must lie on
        one great circle within this angle (a corner fails here: locally the
        guess is good, so this can be tight)
    tol_deg : the whole union's worst point must stay within this angle of
        its great circle (loose: it absorbs the guess's error over long curves)
    cos_join : the ends' outward tangents and the gap direction must agree (cosine)
    window : points per side for the local test
    """
    from scipy.spatial import cKDTree

    curves = [np.asarray(c) for c in curves]
    if len(curves) < 2:
        return curves
    s_tol, s_loc = math.sin(math.radians(tol_deg)), math.sin(math.radians(local_tol_deg))
    lens_n = np.cumsum([len(c) for c in curves])[:-1]
    rays = [r for r in np.split(_rays(lens, np.concatenate(curves))[0], lens_n)]
    tan = [(_end_tangent(c, False), _end_tangent(c, True)) for c in curves]
    S = [r.T @ r for r in rays]
    changed = True
    while changed:
        changed = False
        ends = np.array([[c[0], c[-1]] for c in curves]).reshape(-1, 2)   # 2i: start, 2i+1: end
        tans = np.array(tan).reshape(-1, 2)
        tree = cKDTree(ends)
        pairs = tree.query_pairs(gap_px, output_type="ndarray")
        if len(pairs) == 0:
            break
        pa, pb = pairs[:, 0], pairs[:, 1]
        gvec = ends[pb] - ends[pa]
        dist = np.linalg.norm(gvec, axis=1)
        gu = gvec / np.maximum(dist, 1e-12)[:, None]
        ok = (pa // 2 != pb // 2) & (np.sum(tans[pa] * -tans[pb], axis=1) >= cos_join)
        ok &= (dist <= 1.0) | ((np.sum(tans[pa] * gu, axis=1) >= cos_join) & (np.sum(tans[pb] * -gu, axis=1) >= cos_join))
        pairs, dist = pairs[ok], dist[ok]
        if len(pairs) == 0:
            break
        used = np.zeros(len(curves), bool)
        new = []
        for (a, b) in pairs[np.argsort(dist)]:
            i, j = a // 2, b // 2
            if used[i] or used[j]:
                continue
            ei, ej = bool(a % 2), bool(b % 2)
            if _local_dev(rays[i], rays[j], ei, ej, window) > s_loc:
                continue
            pole = np.linalg.eigh(S[i] + S[j])[1][:, 0]
            if max(np.max(np.abs(rays[i] @ pole)), np.max(np.abs(rays[j] @ pole))) > s_tol:
                continue
            fi = (lambda x: x) if ei else (lambda x: x[::-1])     # ends at the join
            fj = (lambda x: x[::-1]) if ej else (lambda x: x)     # starts at the join
            cu = np.concatenate([fi(curves[i]), fj(curves[j])])
            new.append((cu, np.concatenate([fi(rays[i]), fj(rays[j])]), S[i] + S[j],
                        (_end_tangent(cu, False), _end_tangent(cu, True))))
            used[i] = used[j] = True
            changed = True
        keep = np.flatnonzero(~used)
        curves = [curves[k] for k in keep] + [n[0] for n in new]
        rays = [rays[k] for k in keep] + [n[1] for n in new]
        S = [S[k] for k in keep] + [n[2] for n in new]
        tan = [tan[k] for k in keep] + [n[3] for n in new]
    return curves


# -- 5. families by vanishing direction -------------------------------------------------------


def curve_poles(curves, lens):
    """Great-circle pole, RMS (rad) and angular extent (rad) of each curve under ``lens``."""
    poles, rms, ext = [], [], []
    for c in (curves.curves if isinstance(curves, CurveSet) else curves):
        d, ok = _rays(lens, c)
        d = d[ok]
        if len(d) < 3:
            poles.append(np.full(3, np.nan))
            rms.append(np.inf)
            ext.append(0.0)
            continue
        n, r = great_circle(d)
        poles.append(n)
        rms.append(r)
        ext.append(math.acos(float(np.clip(d[0] @ d[-1], -1, 1))))
    return np.array(poles).reshape(-1, 3), np.array(rms), np.array(ext)


def group_families(curves, lens_guess, *, tol_deg=2.0, min_size=3, max_families=6, iters=400, seed=0,
                   min_extent_deg=5.0, return_vps=False):
    """Label curves by parallel family: the vanishing direction their poles are orthogonal to.

    Parameters
    ----------
    curves : CurveSet or list of (N, 2) arrays
    lens_guess : LensModel used to map the curves to rays
    tol_deg : a curve belongs to a family when its great circle passes within
        this angle of the family's vanishing direction
    min_size : smallest family
    max_families : most families found
    iters : RANSAC hypotheses per family
    seed : RANSAC seed
    min_extent_deg : curves shorter than this (angle subtended) only join a
        family found from longer ones, never seed one
    return_vps : also return the (K, 3) vanishing directions

    Returns
    -------
    labels : (n,) int, families numbered by decreasing size, -1 for none
    """
    poles, rms, ext = curve_poles(curves, lens_guess)
    n = len(poles)
    labels = -np.ones(n, int)
    vps = []
    good = np.all(np.isfinite(poles), axis=1)
    seedable = good & (ext > math.radians(min_extent_deg))
    rng = np.random.default_rng(seed)
    s_tol = math.sin(math.radians(tol_deg))
    w = np.where(good, np.minimum(ext, 1.0), 0.0)      # weight: angular extent (capped)
    free = good.copy()
    for _ in range(max_families):
        idx = np.flatnonzero(free & seedable)
        if idx.size < 2:
            break
        a = rng.choice(idx, iters)
        b = rng.choice(idx, iters)
        v = np.cross(poles[a], poles[b])
        nv = np.linalg.norm(v, axis=1)
        okv = nv > 0.05
        if not okv.any():
            break
        v = v[okv] / nv[okv, None]
        inl = np.abs(poles[free] @ v.T) < s_tol                 # (n_free, k)
        score = w[free] @ inl
        best = v[int(np.argmax(score))]
        members = np.flatnonzero(free)[np.abs(poles[free] @ best) < s_tol]
        for _ in range(3):   # refine: direction orthogonal to the members' poles
            if members.size < 2:
                break
            M = (poles[members] * w[members, None]).T @ poles[members]
            best = np.linalg.eigh(M)[1][:, 0]
            members = np.flatnonzero(free)[np.abs(poles[free] @ best) < s_tol]
        if members.size < min_size or np.count_nonzero(seedable[members]) < 2:
            break
        labels[members] = len(vps)
        vps.append(best)
        free[members] = False
    # merge families whose vanishing directions coincide, then give every curve its best one
    if len(vps) > 1:
        vps, labels = _merge_vps(np.array(vps), poles, good, s_tol, w)
    # renumber by size
    if len(vps):
        order = np.argsort(-np.bincount(labels[labels >= 0], minlength=len(vps)), kind="stable")
        remap = -np.ones(len(vps) + 1, int)
        remap[order] = np.arange(len(vps))
        labels = np.where(labels >= 0, remap[labels], -1)
        vps = [vps[k] for k in order]
    if return_vps:
        return labels, np.array(vps).reshape(-1, 3)
    return labels


def _merge_vps(vps, poles, good, s_tol, w, same_deg=3.0):
    """Fuse vanishing directions closer than ``same_deg`` (or antipodal) and relabel all curves."""
    vps = list(vps)
    cs = math.cos(math.radians(same_deg))
    merged = True
    while merged and len(vps) > 1:
        merged = False
        for a in range(len(vps)):
            for b in range(a + 1, len(vps)):
                if abs(vps[a] @ vps[b]) > cs:
                    vps.pop(b)
                    merged = True
                    break
            if merged:
                break
    V = np.array(vps)
    P = np.where(good[:, None], poles, 0.0)
    dev = np.abs(P @ V.T)
    labels = np.where(good & (dev.min(axis=1) < s_tol), np.argmin(dev, axis=1), -1)
    for k in range(len(V)):   # refit each direction to its members
        m = labels == k
        if m.sum() >= 2:
            M = (P[m] * w[m, None]).T @ P[m]
            V[k] = np.linalg.eigh(M)[1][:, 0]
    dev = np.abs(P @ V.T)
    labels = np.where(good & (dev.min(axis=1) < s_tol), np.argmin(dev, axis=1), -1)
    return list(V), labels


# -- a quick straightening lens ----------------------------------------------------------------


def _batched_poles(rays, starts):
    """Pole of each run ``rays[starts[k]:starts[k+1]]`` (batched 3x3 eigh)."""
    outer = rays[:, :, None] * rays[:, None, :]
    S = np.add.reduceat(outer, starts[:-1], axis=0)
    return np.linalg.eigh(S)[1][:, :, 0]


def straighten_lens(curves, image_size, circle, fov_deg=185.0, min_pts=20, max_points=20000, seed=0):
    """A radial polynomial lens that maps the curves to great circles (least squares).

    ``theta(r) = theta_max (rho + a rho^2 + b rho^3) / (1 + a + b)``, ``rho = r / R``,
    centred on the circle: two parameters, theta(R) pinned to the nominal
    half FOV.  The paper's objective cannot tell lenses along its valley apart
    (method.md), and neither does this fit: it is not a calibration, only a lens
    under which straightness can be tested tightly.

    Returns
    -------
    core.lens.PaperPoly, or the equidistant guess when too few curves
    """
    from scipy.optimize import least_squares

    guess = lens_guess(image_size, circle, fov_deg)
    cl = [c for c in (curves.curves if isinstance(curves, CurveSet) else curves) if len(c) >= min_pts]
    if len(cl) < 3:
        return guess
    cx, cy = guess.principal_point
    R = circle[2] if circle is not None else 0.5 * math.hypot(*image_size)
    tmax = math.radians(fov_deg / 2)
    pts = np.concatenate(cl)
    lens_idx = np.repeat(np.arange(len(cl)), [len(c) for c in cl])
    if len(pts) > max_points:      # thin evenly along the curves
        keep = np.unique(np.linspace(0, len(pts) - 1, max_points).astype(int))
        pts, lens_idx = pts[keep], lens_idx[keep]
    starts = np.r_[0, np.flatnonzero(np.diff(lens_idx)) + 1, len(pts)]
    xb, yb = pts[:, 0] - cx, pts[:, 1] - cy
    rho = np.hypot(xb, yb) / R
    phi = np.arctan2(yb, xb)

    def rays_of(x):
        a, b = x
        th = tmax * (rho + a * rho ** 2 + b * rho ** 3) / (1 + a + b)
        st = np.sin(th)
        return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(th)], 1)

    def res(x):
        d = rays_of(x)
        poles = _batched_poles(d, starts)
        pi = np.repeat(poles, np.diff(starts), axis=0)
        return np.sum(d * pi, axis=1)

    sol = least_squares(res, [0.0, 0.0], loss="soft_l1", f_scale=math.radians(0.1), bounds=([-0.9, -0.9], [2, 2]))
    a, b = sol.x
    s = tmax / (1 + a + b)
    try:
        return PaperPoly(image_size, (cx, cy), fov_deg, {"k1": s / R, "k2": s * a / R ** 2, "k3": s * b / R ** 3})
    except Exception:   # not monotonic: keep the guess
        return guess


# -- the whole pipeline -----------------------------------------------------------------------


def _first_pass(g, mask, mode, sigmas, lens, split_tol_px, union_tol_deg):
    """Points, chains and merged straight pieces under the lens guess."""
    P = ridge_points_multiscale(g, mask, sigmas) if mode == "ridge" else edge_points(g, mask, 1.0)
    sigma = float(np.median(P.scale)) if mode == "ridge" and len(P) else 1.0
    trim = int(math.ceil(2 * sigma)) if mode == "ridge" else 1
    chains = link_points(P, g.shape, trim=trim)
    gap_px = 4 * sigma + 2 + 2 * trim
    tol_deg = split_tol_px * px_angle_deg(lens)
    pieces = split_curves(chains, lens, tol_deg)
    merged = merge_curves(pieces, lens, gap_px=gap_px, local_tol_deg=tol_deg, tol_deg=union_tol_deg)
    return P, chains, merged, gap_px


def choose_mode(g, circle, sigmas, lens, split_tol_px, union_tol_deg, min_length_px, rim_margin_px=4.0):
    """'ridge' or 'edge', from the length in long straight curves of each first pass.

    Edges count half (a line has two); ridges win unless the edges' score is
    more than 1/0.6 times theirs.  Images wider than 600 px are judged
    at half resolution (a quarter of the cost).
    """

    h, w = g.shape
    k = 2 if min(w, h) > 600 else 1
    if k > 1:
        g = cv2.resize(g, (w // k, h // k), interpolation=cv2.INTER_AREA)
        # pixel centres: x_small = (x + 0.5) / k - 0.5
        cx, cy = [(v + 0.5) / k - 0.5 for v in lens.principal_point]
        lens = Equidistant((w // k, h // k), (cx, cy), lens.fov_deg, {"f": lens.f / k}) \
            if isinstance(lens, Equidistant) else lens_guess((w // k, h // k), None, lens.fov_deg)
        if circle is not None:
            circle = ((circle[0] + 0.5) / k - 0.5, (circle[1] + 0.5) / k - 0.5, circle[2] / k)
        sigmas = tuple(max(1.0, s / k) for s in sigmas)
    hh, ww = g.shape
    if circle is not None:
        yy, xx = np.mgrid[0:hh, 0:ww]
        mask = np.hypot(xx - circle[0], yy - circle[1]) < circle[2] - rim_margin_px / k
    else:
        mask = np.ones((hh, ww), bool)
    score = {}
    for mode, weight in (("ridge", 1.0), ("edge", 0.5)):
        merged = _first_pass(g, mask, mode, sigmas, lens, split_tol_px, union_tol_deg)[2]
        score[mode] = weight * sum(_arc_len(c) for c in merged if _arc_len(c) >= min_length_px / k)
    # thin-line scenes give about equal scores (ratio 0.8-0.95 measured on the room, corridor,
    # lines, darkroom renders and the synthetic room); checkerboards and photographs of edges
    # give ridges less than 0.45 of the edges' score
    return "ridge" if score["ridge"] >= 0.6 * score["edge"] else "edge"


def extract_curves(image, circle=None, *, min_length_px=None, seed=0, mode="auto", sigmas=(1.5, 3.0),
                   lens=None, fov_deg=185.0, split_tol_px=0.6, union_tol_deg=2.0, family_tol_deg=2.0,
                   rim_margin_px=4.0, find_circle=True, straighten=True, keep_unlabelled_px=3.0,
                   outlier_rms_factor=4.0) -> CurveSet:
    """Curves (images of straight 3D lines) and their parallel families from a fisheye image.

    Parameters
    ----------
    image : array
        Grey or colour image.
    circle : (cx, cy, R) or None
        Image circle; found by :func:`solvers.circle.circle_robust` when None
        and ``find_circle`` (a full-frame image without a circle falls back to
        the whole frame).
    min_length_px : float or None
        Drop curves shorter than this (default ``max(20, 0.05 * R)``).
    seed : int
        Seed of the RANSAC steps.
    mode : 'auto' | 'ridge' | 'edge'
        Thin-line centres, step edges, or chosen from the image.
    sigmas : sequence of float
        Ridge scales (px); per pixel the best one is used.
    lens : LensModel or None
        Lens used for the straightness test and the families (default
        :func:`lens_guess` from the circle and ``fov_deg``).
    split_tol_px : float
        Local straightness tolerance (px, converted to an angle with the
        lens's scale at the centre): chains are split, Douglas-Peucker style,
        until each piece is this close to one great circle, and pieces are
        merged only when the join is (short pieces barely feel the guess's
        error, so this can be tight and still cut mild corners).
    union_tol_deg : float
        Tolerance of a merged curve as a whole (absorbs the guess's error).
    family_tol_deg : float
        Tolerance of the vanishing-direction grouping.
    rim_margin_px : float
        Points closer than this to the rim are ignored (the rim's own edge).
    find_circle : bool
        Look for the image circle when none is given.
    straighten : bool
        Second pass: fit :func:`straighten_lens` to the first pass's curves
        and re-split/re-merge/re-group under it with tight tolerances.
    outlier_rms_factor : float or None
        With ``straighten``: drop curves whose RMS distance to their great
        circle under the straightening lens exceeds this times the median
        curve's (joined lines, curved objects); None keeps them.
    keep_unlabelled_px : float or None
        Curves in no family are kept only when at least this many times
        ``min_length_px`` long (short family-less pieces are mostly junction
        and corner debris); None keeps them all.

    Returns
    -------
    CurveSet
        ``meta`` holds the mode, the lens used and counts.
    """
    g = to_grey(image)
    h, w = g.shape
    if circle is None and find_circle:
        try:
            circle = circle_robust(g, seed=seed)
        except UsageError:
            circle = None
    if circle is not None:
        cx, cy, R = circle
        yy, xx = np.mgrid[0:h, 0:w]
        mask = np.hypot(xx - cx, yy - cy) < R - rim_margin_px
    else:
        mask = np.ones((h, w), bool)
        R = 0.5 * math.hypot(w, h)
    if lens is None:
        lens = lens_guess((w, h), circle, fov_deg)
    if min_length_px is None:
        min_length_px = max(20.0, 0.05 * R)
    if mode == "auto":
        mode = choose_mode(g, circle, sigmas, lens, split_tol_px, union_tol_deg, min_length_px, rim_margin_px)
    if mode not in ("ridge", "edge"):
        raise UsageError(f"unknown extraction mode {mode!r}; valid: auto, ridge, edge")
    P, chains, merged, gap_px = _first_pass(g, mask, mode, sigmas, lens, split_tol_px, union_tol_deg)
    curves = [c for c in merged if _arc_len(c) >= min_length_px and not _closed(c)]
    curves.sort(key=lambda c: -_arc_len(c))
    circ = None if circle is None else tuple(float(v) for v in circle)
    meta = {"source": "extract", "mode": mode, "n_points": int(len(P)), "n_chains": len(chains),
            "lens_guess": lens.to_dict(), "seed": seed}
    if straighten and len(curves) >= 3:
        # second pass: re-split and re-merge the pieces under a lens that straightens them
        lens = straighten_lens(curves, (w, h), circle, fov_deg, seed=seed)
        tol_deg = split_tol_px * px_angle_deg(lens)
        pieces = split_curves(merged, lens, tol_deg)
        merged = merge_curves(pieces, lens, gap_px=gap_px, local_tol_deg=tol_deg,
                              tol_deg=max(3 * tol_deg, 0.2))
        curves = [c for c in merged if _arc_len(c) >= min_length_px and not _closed(c)]
        curves.sort(key=lambda c: -_arc_len(c))
        meta["lens_straighten"] = lens.to_dict()
        if outlier_rms_factor is not None and len(curves) >= 5:
            # a curve much less straight than the others under the straightening lens is
            # two lines joined, or a curved object: drop it
            rms = np.array([great_circle(_rays(lens, c)[0])[1] for c in curves])
            keep = rms <= outlier_rms_factor * max(float(np.median(rms)), 1e-9)
            meta["dropped_outliers"] = int(np.count_nonzero(~keep))
            curves = [c for c, k in zip(curves, keep) if k]
    cs = CurveSet(curves, None, (w, h), circ, None, meta)
    if len(cs):
        cs.families = group_families(cs, lens, tol_deg=family_tol_deg if not straighten else family_tol_deg / 2,
                                     seed=seed)
        if keep_unlabelled_px is not None:
            keep = [i for i, c in enumerate(cs.curves)
                    if cs.families[i] >= 0 or _arc_len(c) >= keep_unlabelled_px * min_length_px]
            meta["dropped_unlabelled"] = len(cs) - len(keep)
            cs = cs.subset(keep)
    return cs


def px_angle_deg(lens):
    """Angle (deg) subtended by one pixel at the principal point."""
    cx, cy = lens.principal_point
    d, _ = lens.unproject(np.array([[cx, cy], [cx + 1.0, cy]]))
    return math.degrees(math.acos(float(np.clip(d[0] @ d[1], -1, 1))))


def _closed(c, frac=0.1):
    """A curve whose ends meet (relative to its length)."""
    L = _arc_len(c)
    return L > 0 and np.linalg.norm(c[0] - c[-1]) < frac * L


def refine_with_lens(curves: CurveSet, lens, *, split_tol_px=0.6, union_tol_deg=0.5, family_tol_deg=1.0,
                     min_length_px=None, seed=0) -> CurveSet:
    """Re-split, re-merge and re-group extracted curves with a better (fitted) lens.

    The tolerances can be much tighter than with the guess; the result keeps
    the curve set's circle and image size.
    """
    R = curves.circle[2] if curves.circle is not None else 0.5 * math.hypot(*curves.image_size)
    if min_length_px is None:
        min_length_px = max(20.0, 0.05 * R)
    tol_deg = split_tol_px * px_angle_deg(lens)
    pieces = split_curves(curves.curves, lens, tol_deg)
    merged = merge_curves(pieces, lens, local_tol_deg=tol_deg, tol_deg=union_tol_deg)
    kept = [c for c in merged if _arc_len(c) >= min_length_px]
    kept.sort(key=lambda c: -_arc_len(c))
    out = CurveSet(kept, None, curves.image_size, curves.circle, None,
                   dict(curves.meta, refined_with=lens.to_dict()))
    if len(out):
        out.families = group_families(out, lens, tol_deg=family_tol_deg, seed=seed)
    return out


# -- drawing ----------------------------------------------------------------------------------

_PALETTE = [(0, 0, 255), (0, 200, 0), (255, 80, 0), (0, 200, 255), (255, 0, 255), (255, 255, 0),
            (0, 128, 255), (128, 0, 255)]


def draw_curves(image, curves: CurveSet, thickness=1) -> np.ndarray:
    """BGR uint8 image with the curves drawn over it, one colour per family (grey: none)."""
    g = to_grey(image)
    vis = cv2.cvtColor((np.clip(g, 0, 1) * 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    vis = (vis * 0.6).astype(np.uint8)
    if curves.circle is not None:
        cx, cy, R = curves.circle
        cv2.circle(vis, (int(round(cx * 16)), int(round(cy * 16))), int(round(R * 16)), (90, 90, 90), 1,
                   cv2.LINE_AA, shift=4)
    for c, f in zip(curves.curves, curves.families):
        col = (160, 160, 160) if f < 0 else _PALETTE[f % len(_PALETTE)]
        q = np.round(c * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(vis, [q], False, col, thickness, cv2.LINE_AA, shift=4)
    return vis
