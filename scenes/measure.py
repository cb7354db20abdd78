"""Measure line centres in a render against the truth curves (sub-pixel).

For every truth sample along a visible curve, the image is sampled (bilinear)
along the curve's normal and the background-subtracted centroid of that
profile is the measured line centre; its signed distance from the truth
point is the error.  Samples near another line, near a segment end or near
the image-circle rim are skipped (their profiles are not a single stripe).
"""
from __future__ import annotations

import numpy as np


def _normals(poly):
    t = np.gradient(poly, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    return np.stack([-t[:, 1], t[:, 0]], 1)


def line_centre_errors(gray, truth, half_window=4.0, step=0.25, exclusion=7.0, end_margin=8.0,
                       rim_margin=8.0, min_contrast=0.05):
    """Signed normal offsets (px) of measured line centres from the truth curves.

    Parameters
    ----------
    gray : (H, W) float array
        The render (linear, one channel).
    truth : dict
        ``truth.json`` content (uses ``lines[*].segments`` and ``circle``).

    half_window : float
        Half length (px) of the profile along the normal; keep it below
        ``exclusion - 2`` so that no other line enters the profile.
    exclusion : float
        Samples with a point of another curve closer than this (px) are skipped.

    Returns
    -------
    errors : (N,) float array
    ids : (N,) int array of the line id of each error
    """
    import cv2
    from scipy.spatial import cKDTree

    polys, ids = [], []
    for L in truth["lines"]:
        for s in L["segments"]:
            if len(s) >= 5:
                polys.append(np.asarray(s, float))
                ids.append(L["id"])
    if not polys:
        return np.zeros(0), np.zeros(0, int)
    allp = np.concatenate(polys)
    owner = np.concatenate([np.full(len(p), k) for k, p in enumerate(polys)])
    tree = cKDTree(allp)
    cx, cy, R = truth.get("circle", (0.0, 0.0, np.inf))   # reference views have no image circle
    offs = np.arange(-half_window, half_window + 1e-9, step)
    errs, eids = [], []
    img = np.ascontiguousarray(gray, dtype=np.float32)
    for k, P in enumerate(polys):
        # arc length from both ends
        seg = np.r_[0.0, np.cumsum(np.hypot(*np.diff(P, axis=0).T))]
        keep = (seg >= end_margin) & (seg <= seg[-1] - end_margin)
        keep &= np.hypot(P[:, 0] - cx, P[:, 1] - cy) <= R - rim_margin
        if not np.any(keep):
            continue
        near = tree.query_ball_point(P, exclusion)
        keep &= np.array([np.all(owner[n] == k) for n in near])
        if not np.any(keep):
            continue
        Q, N = P[keep], _normals(P)[keep]
        X = (Q[:, None, 0] + offs[None, :] * N[:, None, 0]).astype(np.float32)
        Y = (Q[:, None, 1] + offs[None, :] * N[:, None, 1]).astype(np.float32)
        prof = cv2.remap(img, X, Y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
        bg = 0.5 * (prof[:, :3].mean(1) + prof[:, -3:].mean(1))
        w = np.maximum(prof - bg[:, None], 0.0)
        sw = w.sum(1)
        ok = (prof.max(1) - bg) > min_contrast
        c = (w * offs[None, :]).sum(1) / np.where(sw > 0, sw, 1.0)
        errs.append(c[ok])
        eids.append(np.full(int(ok.sum()), ids[k]))
    if not errs:
        return np.zeros(0), np.zeros(0, int)
    return np.concatenate(errs), np.concatenate(eids)
