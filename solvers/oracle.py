"""Oracle mode: the solvers' input taken from the ground truth instead of extraction.

Two pieces, both pure numpy:

* :func:`synthetic_room` builds a truth dictionary analytically — a box room
  with grid lines on all six walls (the scenes' grid room,
  :func:`scenes.library.room_lines`), seen from inside through a lens — in the
  same schema as the renderer's ``truth.json``::

      {"lens": lens dict, "pose": {"R_world_from_cam": 3x3, "centre": [x, y, z]},
       "circle": [cx, cy, R], "families": {"<id>": [dx, dy, dz]},
       "lines": [{"id", "family", "p0", "p1", "segments": [[[u, v], ...], ...]}]}

  ``segments`` are the visible parts of each line's image (inside the field of
  view; a convex room seen from inside has no occlusion), sampled at most 1 px
  apart.

* :func:`from_truth` turns such a truth (dict or path) into a
  :class:`~solvers.curves.CurveSet`, optionally with Gaussian pixel noise and
  a fraction of outlier curves (bent away from the true image), so that the
  error of the extraction can be separated from the error of the model.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from core import lens as _lens
from core.errors import UsageError
from core.geometry import euler_rotation
from scenes.library import room_lines
from solvers.curves import CurveSet

#: the oracle's room: half extents of the box (x, y, z) in scene units
ROOM_HALF = (2.0, 1.5, 2.5)


def fraction_positions(grid):
    """Stripe positions of the oracle's room: ``grid`` lines at the fractions
    ``k / (grid + 1)`` across each wall (for :func:`scenes.library.box_grid`)."""
    fr = (np.arange(1, grid + 1) / (grid + 1)) * 2.0 - 1.0  # in (-1, 1)
    return lambda half_extent, axis: fr


def _runs(mask):
    """``(start, stop)`` index pairs of the runs of True in a 1-D bool array."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def line_image(model, R_wc, centre, p0, p1, max_gap_px=1.0, n0=512):
    """Visible image segments of the 3D segment ``p0 -> p1``.

    The segment is sampled uniformly in the angle it subtends at the camera
    (uniform arc length on the sphere), densified until consecutive image
    points are at most ``max_gap_px`` apart; where a run leaves the field of
    view its end is moved onto the rim (bisection of the crossing).  Returns
    a list of ``(N, 2)`` arrays, one per run of points inside the field of
    view.
    """
    c = np.asarray(centre, float)
    a = R_wc.T @ (np.asarray(p0, float) - c)
    b = R_wc.T @ (np.asarray(p1, float) - c)
    total = math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b))
    an, bn = a / np.linalg.norm(a), b / np.linalg.norm(b)
    # great-circle slerp from an to bn: points on the plane of the line
    n = n0
    for _ in range(8):
        t = np.linspace(0.0, 1.0, n)
        s = math.sin(total)
        w0 = np.sin((1 - t) * total) / s
        w1 = np.sin(t * total) / s
        d = w0[:, None] * an + w1[:, None] * bn
        px, ok = model.project(d)
        gaps = np.hypot(*np.diff(px, axis=0).T)
        both = ok[1:] & ok[:-1]
        g = float(np.max(gaps[both])) if np.any(both) else 0.0
        if g <= max_gap_px:
            break
        n = int(n * math.ceil(g / max_gap_px * 1.1)) + 1
    def dirs(tt):
        return (np.sin((1 - tt) * total)[:, None] * an + np.sin(tt * total)[:, None] * bn) / s

    # move each run's ends onto the rim: bisect the FOV crossing (inside end kept)
    runs = _runs(ok)
    ends = [(i - 1, i) for i, _ in runs if i > 0] + [(j, j - 1) for _, j in runs if j < n]
    rim = {}
    if ends:
        out_t = np.array([t[o] for o, _ in ends])
        in_t = np.array([t[k] for _, k in ends])
        for _ in range(60):
            mid = 0.5 * (out_t + in_t)
            _, okm = model.project(dirs(mid))
            in_t = np.where(okm, mid, in_t)
            out_t = np.where(okm, out_t, mid)
        p_rim, ok_rim = model.project(dirs(in_t))
        inner = np.array([px[k] for _, k in ends])
        for frac in (0.0, 1e-9, 1e-7, 1e-5, 1e-3):  # keep the rim pixel inside after a round trip
            cand = p_rim + frac * (inner - p_rim)
            _, back = model.unproject(np.where(np.isfinite(cand), cand, inner))
            if frac == 0.0:
                p_best, done = cand.copy(), back & ok_rim
            else:
                take = ~done & back & ok_rim
                p_best[take] = cand[take]
                done |= take
        rim = {k: p_best[q] for q, (_, k) in enumerate(ends) if done[q]}
    segs = []
    for i, j in runs:
        parts = [px[i:j]]
        if i > 0 and i in rim and np.hypot(*(rim[i] - px[i])) > 1e-9:
            parts.insert(0, rim[i][None])
        if j < n and (j - 1) in rim and np.hypot(*(rim[j - 1] - px[j - 1])) > 1e-9:
            parts.append(rim[j - 1][None])
        seg = np.concatenate(parts)
        if len(seg) >= 2:
            segs.append(seg)
    return segs


def synthetic_room(lens, rotation_deg=(17.0, -23.0, 11.0), offset=(0.31, -0.22, 0.17), grid=7,
                   half=ROOM_HALF, min_points=20) -> dict:
    """Analytic truth of a box room with wall grids seen through ``lens``.

    Parameters
    ----------
    lens : core.lens.LensModel or dict
        The true lens (a zoo model or its dict).
    rotation_deg : 3 floats
        Camera orientation (rx, ry, rz), ``R_world_from_cam = Rz Ry Rx``
        (degrees, :func:`core.geometry.euler_rotation` of ``"zyx"`` with the
        angles reversed).  (0, 0, 0) puts the optical axis along the room's z
        axis.
    offset : 3 floats
        Camera centre in the room (the room is centred on the origin).
    grid : int
        Lines per wall and per direction (``6 * 2 * grid`` lines in all), at
        :func:`fraction_positions` of the grid room
        :func:`scenes.library.room_lines` (ids in its order).
    half : 3 floats
        Half extents of the room.
    min_points : int
        Visible segments with fewer points are dropped.

    Returns
    -------
    dict
        Truth in the renderer's schema (see the module docstring); lines with
        no visible part are left out.
    """
    model = _lens.from_dict(lens) if isinstance(lens, dict) else lens
    R = euler_rotation("zyx", tuple(rotation_deg)[::-1])
    centre = np.asarray(offset, float)
    if np.any(np.abs(centre) >= np.asarray(half)):
        raise UsageError(f"camera offset {list(offset)} is outside the room {list(half)}")
    lines = []
    for i, (fam, p0, p1) in enumerate(room_lines(half, fraction_positions(grid))):
        segs = [s for s in line_image(model, R, centre, p0, p1) if len(s) >= min_points]
        if segs:
            lines.append({"id": i, "family": int(fam), "p0": p0.tolist(), "p1": p1.tolist(),
                          "segments": [s.tolist() for s in segs]})
    cx, cy, rad = model.image_circle()
    return {"lens": model.to_dict(), "pose": {"R_world_from_cam": R.tolist(), "centre": centre.tolist()},
            "circle": [cx, cy, rad], "families": {"0": [1.0, 0.0, 0.0], "1": [0.0, 1.0, 0.0], "2": [0.0, 0.0, 1.0]},
            "lines": lines, "meta": {"source": "synthetic_room", "rotation_deg": list(rotation_deg),
                                     "grid": grid, "half": list(half)}}


def _bend(curve, amplitude):
    """Displace a curve along its normal by ``amplitude * sin(pi s)`` (s = arc fraction)."""
    d = np.gradient(curve, axis=0)
    nrm = np.stack([-d[:, 1], d[:, 0]], 1)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    seg = np.hypot(*np.diff(curve, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    s = s / max(s[-1], 1e-12)
    return curve + (amplitude * np.sin(math.pi * s))[:, None] * nrm


def load_truth(truth) -> dict:
    """A truth dict from a dict, a path to ``truth.json`` or its folder."""
    if isinstance(truth, dict):
        return truth
    p = os.fspath(truth)
    if os.path.isdir(p):
        p = os.path.join(p, "truth.json")
    try:
        with open(p) as fh:
            return json.load(fh)
    except (OSError, ValueError) as e:
        raise UsageError(f"cannot read truth {p}: {e}")


def from_truth(truth, sigma_px=0.0, outlier_frac=0.0, seed=0, min_points=20, outlier_px=(5.0, 20.0)) -> CurveSet:
    """Curves of the truth lines, with optional noise and outlier curves.

    Parameters
    ----------
    truth : dict or path
        The renderer's ``truth.json`` (or its folder) or a dict of that schema.
    sigma_px : float
        Standard deviation of independent Gaussian noise added to each
        coordinate of every point (px).
    outlier_frac : float
        Fraction of curves (rounded) replaced by outliers: the true curve bent
        along its normal by ``A sin(pi s)``, ``A`` uniform in ``outlier_px``
        with a random sign.  Their family label is kept (a mislabelled,
        non-straight curve); their indices are in ``meta["outliers"]``.
    seed : int
        Seed of the noise and outlier draw.
    min_points : int
        Lines with fewer visible points are dropped.

    Returns
    -------
    CurveSet
        One curve per truth line (its visible segments concatenated in order),
        family labels from the truth, the truth image circle, truth line ids.
    """
    t = load_truth(truth)
    if not (sigma_px >= 0 and 0.0 <= outlier_frac <= 1.0):
        raise UsageError(f"need sigma_px >= 0 and outlier_frac in [0, 1], got {sigma_px}, {outlier_frac}")
    rng = np.random.default_rng(seed)
    curves, fams, ids = [], [], []
    for ln in t["lines"]:
        segs = [np.asarray(s, float).reshape(-1, 2) for s in ln["segments"]]
        pts = np.concatenate(segs) if segs else np.zeros((0, 2))
        if len(pts) < min_points:
            continue
        curves.append(pts)
        fams.append(int(ln["family"]))
        ids.append(ln["id"])
    n_out = int(round(outlier_frac * len(curves)))
    outliers = sorted(rng.choice(len(curves), n_out, replace=False).tolist()) if n_out else []
    for i in outliers:
        amp = rng.uniform(*outlier_px) * rng.choice([-1.0, 1.0])
        curves[i] = _bend(curves[i], amp)
    if sigma_px > 0:
        curves = [c + rng.normal(0.0, sigma_px, c.shape) for c in curves]
    size = t["lens"]["image_size"]
    circle = tuple(float(v) for v in t["circle"]) if t.get("circle") is not None else None
    return CurveSet(curves, np.array(fams, int), size, circle, ids,
                    {"source": "oracle", "sigma_px": float(sigma_px), "outlier_frac": float(outlier_frac),
                     "seed": int(seed), "outliers": outliers})
