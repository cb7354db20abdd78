"""The extraction pipeline: :func:`extract_curves` and :func:`refine_with_lens`.

Points (:mod:`.points`), chains, straight pieces and merges under a first lens
guess (:mod:`.chains`), a second pass under a lens that straightens the first
pass's curves (:func:`straighten_lens`), then families (:mod:`.families`).
The first guess (:func:`lens_guess`) is equidistant from the image circle and
a nominal FOV; ``mode="auto"`` runs a first pass of ridges and of edges and
keeps ridges unless edges give far more straight length (:func:`choose_mode`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.optimize import least_squares

from core.errors import UsageError
from core.lens import Equidistant, PaperPoly
from solvers.circle import circle_robust, to_grey
from solvers.curves import CurveSet
from solvers.extract.chains import (
    arc_length,
    great_circle,
    is_closed,
    link_points,
    merge_curves,
    pixel_rays,
    split_curves,
)
from solvers.extract.families import group_families
from solvers.extract.points import edge_points, ridge_points_multiscale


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


def px_angle_deg(lens):
    """Angle (deg) subtended by one pixel at the principal point."""
    return math.degrees(1.0 / lens.pixels_per_radian())


def _batched_poles(rays, starts):
    """Pole of each run ``rays[starts[k]:starts[k+1]]`` (batched 3x3 eigh)."""
    outer = rays[:, :, None] * rays[:, None, :]
    S = np.add.reduceat(outer, starts[:-1], axis=0)
    return np.linalg.eigh(S)[1][:, :, 0]


def straighten_lens(curves, image_size, circle, fov_deg=185.0, min_pts=20, max_points=20000):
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
        score[mode] = weight * sum(arc_length(c) for c in merged if arc_length(c) >= min_length_px / k)
    # thin-line scenes give about equal scores (ratio 0.8-0.95 measured on the room, corridor,
    # lines, darkroom renders and the synthetic room); checkerboards and photographs of edges
    # give ridges less than 0.45 of the edges' score
    return "ridge" if score["ridge"] >= 0.6 * score["edge"] else "edge"


@dataclass
class ExtractOptions:
    """How :func:`extract_curves` extracts (every field has the default it uses).

    Attributes
    ----------
    min_length_px : float or None
        Drop curves shorter than this (default ``max(20, 0.05 * R)``).
    seed : int
        Seed of the RANSAC steps.
    mode : 'auto' | 'ridge' | 'edge'
        Thin-line centres, step edges, or chosen from the image (:func:`choose_mode`).
    sigmas : sequence of float
        Ridge scales (px); per pixel the best one is used.
    lens : LensModel or None
        Lens of the straightness test and the families (default :func:`lens_guess` from the circle and
        ``fov_deg``).
    fov_deg : float
        The guess's field of view across the circle.
    split_tol_px : float
        Local straightness tolerance (px, an angle by the lens's scale at the centre): chains are split,
        Douglas-Peucker style, until each piece is this close to one great circle, and pieces are merged
        only when the join is (short pieces barely feel the guess's error, so this can be tight).
    union_tol_deg, family_tol_deg : float
        Tolerance of a merged curve as a whole (absorbs the guess's error); of the vanishing-direction
        grouping.
    rim_margin_px : float
        Points closer than this to the rim are ignored (the rim's own edge).
    find_circle : bool
        Look for the image circle when none is given.
    straighten : bool
        Second pass: fit :func:`straighten_lens` to the first pass's curves and re-split, re-merge and
        re-group under it with tight tolerances.
    outlier_rms_factor : float or None
        With ``straighten``: drop curves whose RMS distance to their great circle under the straightening
        lens exceeds this times the median curve's (joined lines, curved objects); None keeps them.
    keep_unlabelled_px : float or None
        Curves in no family are kept only when at least this many times ``min_length_px`` long (short
        family-less pieces are mostly junction and corner debris); None keeps them all.
    """

    min_length_px: float | None = None
    seed: int = 0
    mode: str = "auto"
    sigmas: tuple = (1.5, 3.0)
    lens: object = None
    fov_deg: float = 185.0
    split_tol_px: float = 0.6
    union_tol_deg: float = 2.0
    family_tol_deg: float = 2.0
    rim_margin_px: float = 4.0
    find_circle: bool = True
    straighten: bool = True
    keep_unlabelled_px: float | None = 3.0
    outlier_rms_factor: float | None = 4.0


def extract_curves(image, circle=None, options=None, **changes) -> CurveSet:
    """Curves (images of straight 3D lines) and their parallel families from a fisheye image.

    Parameters
    ----------
    image : array
        Grey or colour image.
    circle : (cx, cy, R) or None
        Image circle; found by :func:`solvers.circle.circle_robust` when None and ``find_circle`` (a
        full-frame image without a circle falls back to the whole frame).
    options : ExtractOptions, optional
        How to extract; keyword ``changes`` override its fields (``extract_curves(im, seed=1)``).

    Returns
    -------
    CurveSet
        ``meta`` holds the mode, the lens used and counts.
    """
    unknown = sorted(set(changes) - set(ExtractOptions.__dataclass_fields__))
    if unknown:
        raise UsageError(f"unknown extraction option(s) {', '.join(unknown)}")
    o = replace(options or ExtractOptions(), **changes)
    g = to_grey(image)
    h, w = g.shape
    circle, mask, R = _circle_mask(g, circle, o)
    lens = o.lens if o.lens is not None else lens_guess((w, h), circle, o.fov_deg)
    min_len = o.min_length_px if o.min_length_px is not None else max(20.0, 0.05 * R)
    mode = o.mode
    if mode == "auto":
        mode = choose_mode(g, circle, o.sigmas, lens, o.split_tol_px, o.union_tol_deg, min_len, o.rim_margin_px)
    if mode not in ("ridge", "edge"):
        raise UsageError(f"unknown extraction mode {mode!r}; valid: auto, ridge, edge")
    P, chains, merged, gap_px = _first_pass(g, mask, mode, o.sigmas, lens, o.split_tol_px, o.union_tol_deg)
    curves = _long_open(merged, min_len)
    meta = {"source": "extract", "mode": mode, "n_points": int(len(P)), "n_chains": len(chains),
            "lens_guess": lens.to_dict(), "seed": o.seed}
    if o.straighten and len(curves) >= 3:
        lens, curves = _second_pass(curves, merged, gap_px, (w, h), circle, min_len, o, meta)
    circ = None if circle is None else tuple(float(v) for v in circle)
    cs = CurveSet(curves, None, (w, h), circ, None, meta)
    if len(cs):
        cs.families = group_families(cs, lens, tol_deg=o.family_tol_deg / (2 if o.straighten else 1), seed=o.seed)
        if o.keep_unlabelled_px is not None:
            keep = [i for i, c in enumerate(cs.curves)
                    if cs.families[i] >= 0 or arc_length(c) >= o.keep_unlabelled_px * min_len]
            meta["dropped_unlabelled"] = len(cs) - len(keep)
            cs = cs.subset(keep)
    return cs


def _circle_mask(g, circle, o):
    """The circle (found when None and ``o.find_circle``; None when none is), the mask of the pixels inside
    it less ``o.rim_margin_px`` (the whole frame without a circle) and its radius (half the diagonal
    without one)."""
    h, w = g.shape
    if circle is None and o.find_circle:
        try:
            circle = circle_robust(g, seed=o.seed)
        except UsageError:
            circle = None
    if circle is None:
        return None, np.ones((h, w), bool), 0.5 * math.hypot(w, h)
    cx, cy, R = circle
    yy, xx = np.mgrid[0:h, 0:w]
    return circle, np.hypot(xx - cx, yy - cy) < R - o.rim_margin_px, R


def _long_open(curves, min_length_px):
    """The curves at least ``min_length_px`` long that are not closed, longest first."""
    kept = [c for c in curves if arc_length(c) >= min_length_px and not is_closed(c)]
    kept.sort(key=lambda c: -arc_length(c))
    return kept


def _second_pass(curves, merged, gap_px, size, circle, min_len, o, meta):
    """The first pass's pieces re-split and re-merged under a lens that straightens its curves
    (:func:`straighten_lens`), and the curves much less straight than the others under it dropped (two
    lines joined, or a curved object): ``(that lens, the curves)``; ``meta`` records both."""
    lens = straighten_lens(curves, size, circle, o.fov_deg)
    tol_deg = o.split_tol_px * px_angle_deg(lens)
    pieces = split_curves(merged, lens, tol_deg)
    merged = merge_curves(pieces, lens, gap_px=gap_px, local_tol_deg=tol_deg, tol_deg=max(3 * tol_deg, 0.2))
    curves = _long_open(merged, min_len)
    meta["lens_straighten"] = lens.to_dict()
    if o.outlier_rms_factor is not None and len(curves) >= 5:
        rms = np.array([great_circle(pixel_rays(lens, c)[0])[1] for c in curves])
        keep = rms <= o.outlier_rms_factor * max(float(np.median(rms)), 1e-9)
        meta["dropped_outliers"] = int(np.count_nonzero(~keep))
        curves = [c for c, k in zip(curves, keep) if k]
    return lens, curves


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
    kept = [c for c in merged if arc_length(c) >= min_length_px]
    kept.sort(key=lambda c: -arc_length(c))
    out = CurveSet(kept, None, curves.image_size, curves.circle, None,
                   dict(curves.meta, refined_with=lens.to_dict()))
    if len(out):
        out.families = group_families(out, lens, tol_deg=family_tol_deg, seed=seed)
    return out
