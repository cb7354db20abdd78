"""Stage 6 of the extraction: curves grouped by parallel family.

The pole (plane normal) of each curve's great circle; parallel 3D lines share
a vanishing direction ``v`` so their poles lie on the great circle
``n . v = 0``; sequential RANSAC (:func:`group_families`) finds the vanishing
directions, near-identical ones are fused and every curve takes its nearest
(-1: none within the tolerance).
"""
from __future__ import annotations

import math

import numpy as np

from solvers.curves import CurveSet
from solvers.extract.chains import great_circle, pixel_rays


def curve_poles(curves, lens):
    """Great-circle pole, RMS (rad) and angular extent (rad) of each curve under ``lens``."""
    poles, rms, ext = [], [], []
    for c in (curves.curves if isinstance(curves, CurveSet) else curves):
        d, ok = pixel_rays(lens, c)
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
    poles, _, ext = curve_poles(curves, lens_guess)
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
