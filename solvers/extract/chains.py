"""Stages 2-4 of the extraction: points linked into chains, chains split into
straight pieces and pieces merged across junction gaps.

* :func:`link_points`: 8-neighbours are joined when their tangents agree,
  their offset runs along the tangent and the polarity matches; connected
  components are ordered breadth-first from an end point and cut wherever the
  order jumps (branches, loops); chain ends next to junctions are trimmed.
* :func:`split_curves`: every chain is mapped to rays by a lens and split,
  Douglas-Peucker style on the sphere, until each piece lies on one great
  circle within a tolerance; corners are cut there.
* :func:`merge_curves`: pieces of one line broken at crossings are joined end
  to end when the gap is short, the tangents continue, the points next to the
  join lie on one great circle tightly and the union on one great circle
  loosely.

Also the sphere helpers of every stage: :func:`pixel_rays`,
:func:`great_circle`, :func:`arc_length`, :func:`is_closed`.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components
from scipy.spatial import cKDTree

from solvers.extract.points import Points


def pixel_rays(lens, pts):
    """Unit rays of pixels; NaN rows where the lens is undefined."""
    d, ok = lens.unproject(np.asarray(pts, float).reshape(-1, 2))
    return d, ok


def great_circle(rays):
    """Pole (unit normal) of the least-squares great circle of unit rays, and its RMS (rad)."""
    S = rays.T @ rays
    wv, vv = np.linalg.eigh(S)
    return vv[:, 0], math.sqrt(max(wv[0], 0.0) / max(len(rays), 1))


def arc_length(c):
    return float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1))) if len(c) > 1 else 0.0


def is_closed(c, frac=0.1):
    """A curve whose ends meet (relative to its length)."""
    L = arc_length(c)
    return L > 0 and np.linalg.norm(c[0] - c[-1]) < frac * L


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
    d_all, ok_all = pixel_rays(lens, np.concatenate(chains))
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
    curves = [np.asarray(c) for c in curves]
    if len(curves) < 2:
        return curves
    s_tol, s_loc = math.sin(math.radians(tol_deg)), math.sin(math.radians(local_tol_deg))
    lens_n = np.cumsum([len(c) for c in curves])[:-1]
    rays = [r for r in np.split(pixel_rays(lens, np.concatenate(curves))[0], lens_n)]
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
