"""The calibration pipeline: image circle -> lines -> families -> fit -> result.

One function, :func:`calibrate`, used by the command line (``python -m harness
calibrate``), the suite runner, the lens x solver table and the scale sweep
alike::

    >>> from solvers.pipeline import calibrate
    >>> cal = calibrate(image, solver="paper+manhattan")          # doctest: +SKIP
    >>> cal.lens.to_dict(), cal.diagnostics["residual_rms_arcmin"]  # doctest: +SKIP

Given curves (``curves=``: oracle curves, a render's truth, a saved
:class:`~solvers.curves.CurveSet`) skip the extraction; an image alone runs the
whole chain.  Degenerate input (no image circle, fewer than three usable
curves, only radial curves, too few families for a Manhattan solver, no valid
or a collapsed lens) raises :class:`~core.errors.UsageError` with one line.
"""
from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import cv2
import numpy as np

from core import lens as _lens
from core.errors import UsageError
from scenes import imageio
from solvers import extract, registry
from solvers.circle import circle_tangent, image_circle
from solvers.curves import CurveSet
from solvers.grid import board_residuals, detect_boards
from solvers.observability import (
    VALLEY_A,
    judge,
    lens_disagreement,
    observability,
    prior_weight,
    residual_correlation,
    second_opinion,
    valley_probe,
)
from solvers.selection import CANDIDATES, choose, heldout_objective, heldout_z, leave_one_out, within_residual

DEFAULT_SOLVER = "paper+manhattan"

#: the solver that chooses the lens family by the data (:mod:`solvers.selection`)
AUTO = "auto"

#: a detected board whose corners the fitted lens misses by more than this (RMS px, its pose fitted) is
#: dropped and the lens fitted again: a bent target or a wrong detection (measured on the urban photos'
#: hand-held paper boards: 0.29-0.57 px)
GRID_REJECT_PX = 2.0

#: the solver of ``python -m harness calibrate PHOTO`` with nothing else given
COMMAND_SOLVER = AUTO

#: the options of ``python -m harness calibrate PHOTO`` with nothing else given; a ``[real]`` suite
#: task calibrates with exactly these
COMMAND_DEFAULTS = {"circle": "auto", "mode": "auto", "fov_deg": None, "fov_tol_deg": 1.0, "nominal_fov_deg": 185.0,
                    "min_length_px": None, "max_points_per_curve": 200, "refine": False, "seed": 0}


@dataclass
class Calibration:
    """What :func:`calibrate` recovered, with everything it used.

    Attributes
    ----------
    lens : LensModel
        The recovered lens.
    diagnostics : dict
        The solver's diagnostics (``residual_rms_arcmin``, ``converged``,
        ``reason``, ``iterations``, ``time_s``, ``params``, ...).
    curves : CurveSet
        Every curve (after the refinement pass, when asked for).
    fitted, held : CurveSet, CurveSet or None
        The curves the fit saw and those held out (``holdout``).
    circle : (cx, cy, R) or None
        The image circle used, and ``circle_method`` how it was found
        (``given``, ``tangent``, ``auto (full|clipped)``, ``full-frame`` — then
        the circle is the frame's (:func:`frame_circle`) —, ``extraction``,
        ``truth`` or None); ``circle_measurement`` the automatic circle's
        evidence (:meth:`solvers.circle.ImageCircle.to_dict`).
    first_fit : dict or None
        The first fit's diagnostics when ``refine`` re-fitted.
    timings : dict
        Seconds per step (``circle_s``, ``lines_s``, ``solve_s``, ``refine_s``).
    flags : list of str
        What the data cannot determine, one line each with what would
        settle it (empty when nothing is flagged): a flagged result is still a
        lens, but not a success.
    observability : dict
        How well the data determine the result (e.g. ``rim_theta_deg`` and
        its standard error ``rim_theta_sigma_deg``).
    """

    lens: object
    diagnostics: dict
    curves: CurveSet
    fitted: CurveSet
    held: CurveSet | None = None
    circle: tuple | None = None
    circle_method: str | None = None
    first_fit: dict | None = None
    timings: dict = field(default_factory=dict)
    flags: list = field(default_factory=list)
    observability: dict = field(default_factory=dict)
    circle_measurement: dict | None = None

    @property
    def flagged(self) -> bool:
        """True when the data cannot determine the result (see :attr:`flags`)."""
        return bool(self.flags)


def read_image(path):
    """The image as an array (any depth, BGR; alpha dropped, floats clipped to [0, 1]); UsageError
    when it cannot be read (:func:`scenes.imageio.read_image`: missing, not an image, truncated)."""
    img = imageio.read_image(path)
    if img.ndim == 3 and img.shape[2] == 4:
        img = img[..., :3]
    if img.dtype.kind == "f":
        img = np.clip(np.nan_to_num(img), 0, 1)
    return img


def circle_spec(text):
    """``'auto'`` | ``'tangent'`` | ``'CX,CY,R'`` (or a 3-tuple) -> the method name or ``(cx, cy, R)``."""
    if text is None or text in ("auto", "tangent"):
        return text
    if isinstance(text, (tuple, list, np.ndarray)):
        vals = tuple(float(v) for v in text)
    else:
        try:
            vals = tuple(float(v) for v in str(text).split(","))
        except ValueError:
            vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals) or vals[2] <= 0:
        raise UsageError(f"--circle must be auto, tangent or CX,CY,R with R > 0, got {text!r}")
    return vals


def find_circle(image, spec, seed=0):
    """The image circle by the chosen method: ``((cx, cy, R) or None, method, measurement or None)``.

    ``spec`` is a :func:`circle_spec` value: a given circle, ``'tangent'``
    (the paper's tangent method) or ``'auto'`` (:func:`solvers.circle.image_circle`,
    a measurement with its evidence).  An automatic circle that the evidence
    does not support is not used as a field stop: the result is ``None``
    with method ``'full-frame'`` (the lines alone must then fix the field of view).
    """
    if isinstance(spec, tuple):
        return spec, "given", None
    if spec == "tangent":
        return circle_tangent(image), "tangent", None
    ic = image_circle(image, seed=seed)
    if ic.confident:
        return ic.circle, f"auto ({ic.status})", ic.to_dict()
    return None, "full-frame", ic.to_dict()


def frame_circle(image_size):
    """The circle through the frame's corners, centred on the frame: the stand-in field stop of a
    full-frame image (its radius is the half diagonal; ``--fov`` then means the diagonal field of view)."""
    w, h = image_size
    return (0.5 * (w - 1), 0.5 * (h - 1), 0.5 * math.hypot(w, h))


def usable_summary(curves, centre, radial_tol_px=0.5, min_points=5):
    """Counts of usable and of non-radial curves (a radial line's image passes through the centre)."""
    n_use, n_off = 0, 0
    for c in curves.curves:
        if len(c) < min_points or not np.all(np.isfinite(c)):
            continue
        n_use += 1
        q = c - np.asarray(centre, float)
        if np.linalg.svd(q / math.sqrt(len(q)), compute_uv=False)[-1] >= radial_tol_px:
            n_off += 1
    return n_use, n_off


def check_degenerate(curves, solver, circle):
    """One clear :class:`UsageError` for curves that no fit can use."""
    n_use, n_off = usable_summary(curves, circle[:2])
    if n_use < 3:
        raise UsageError(f"fewer than three usable curves ({n_use} found); nothing to fit")
    if n_off == 0:
        raise UsageError("all curves pass through the image centre (radial lines carry no lens information)")
    if "manhattan" in solver:  # a structure needs at least one pair of families (one plane's two directions)
        fam = curves.families[curves.families >= 0]
        counts = np.bincount(fam) if fam.size else np.zeros(0, int)
        k = int(np.count_nonzero(counts >= 2))
        if k < 2:
            raise UsageError(f"solver {solver} needs two parallel-line families with >= 2 curves each, "
                             f"found {k}; try --solver paper")


def check_fit(res, solver, fov_deg=None):
    """:class:`UsageError` for no lens, or for a collapsed one (the whole image mapped to a tiny cone,
    where every curve fits a great circle trivially; checked when the nominal ``fov_deg`` is known)."""
    if res.lens is None:
        raise UsageError(f"solver {solver} found no valid lens: {res.diagnostics.get('reason') or 'no reason given'}")
    if fov_deg is not None and res.lens.fov_deg < 0.25 * fov_deg:
        raise UsageError(f"solver {solver} collapsed to a degenerate lens (FOV {res.lens.fov_deg:.3g} deg at the "
                         f"image circle); try another --fov or --solver")


class _Choice(NamedTuple):
    """What ``auto`` chose: the chosen fit's uncertainty, the selection table (as in the diagnostics), the
    rule's indices (:func:`solvers.selection.choose`), the credible second opinion's and the best fit's results,
    and every candidate's fit (``None`` where it did not fit)."""

    obs: dict
    sel: dict
    pick: dict
    alternative: object
    best: object
    fits: list


def split_holdout(curves, frac, seed):
    """Deterministic, family-stratified split of the curves into ``(fitted, held out or None)``.

    About ``frac`` of the curves of every family with at least four curves are
    held out (none when ``frac <= 0`` or there are fewer than six curves).
    """
    n = len(curves)
    if frac <= 0 or n < 6:
        return curves, None
    rng = np.random.default_rng(seed + 7919)
    held = []
    for fam in np.unique(curves.families):
        idx = np.nonzero(curves.families == fam)[0]
        k = int(round(frac * len(idx))) if len(idx) >= 4 else 0
        held += list(rng.choice(idx, k, replace=False)) if k else []
    held = sorted(held)
    held_set = set(held)
    fit = [i for i in range(n) if i not in held_set]
    return curves.subset(fit), (curves.subset(held) if held else None)


def _centre(curves, circ):
    """The circle's centre, else the image centre (OpenCV pixel convention)."""
    if circ is not None:
        return circ[:2]
    w, h = curves.image_size
    return (0.5 * (w - 1), 0.5 * (h - 1))


def _solve(solver, curves, nominal_fov_deg, max_points_per_curve, prior=None, **extra):
    opts = {} if nominal_fov_deg is None else {"nominal_fov_deg": float(nominal_fov_deg)}
    opts.update(extra)
    if max_points_per_curve and max_points_per_curve > 0:
        opts["max_points_per_curve"] = int(max_points_per_curve)
    if prior is not None:
        opts["fov_deg"], opts["fov_weight"] = prior
    return registry.solve(solver, curves=curves, **opts)


def _model_vector(res):
    """The model part of a fit's vector (the start of a refit near it)."""
    d = res.diagnostics
    return list(d["x"][:int(d["x_layout"]["model"])])


def combine_circles(found):
    """One camera's image circle from the circles measured in several of its photos.

    ``found`` holds :func:`find_circle`'s results.  The supported circles are
    averaged with inverse-variance weights; none supported makes every photo
    full-frame.  Returns ``(circle or None, method, measurement, flags)``: a
    flag when two circles differ by more than three times their combined
    standard error (other crops or zoom settings are not one camera).
    """
    if len(found) == 1:
        return (*found[0], [])
    good = [(c, m) for c, meth, m in found if c is not None]
    measured = {"per_image": [m for _, _, m in found]}
    if not good:
        return None, "full-frame", measured, []
    sc = np.array([max((m or {}).get("sigma_centre_px", 1.0), 1e-3) for _, m in good])
    sr = np.array([max((m or {}).get("sigma_radius_px", 1.0), 1e-3) for _, m in good])
    C = np.array([c for c, _ in good], float)
    wc, wr = 1 / sc ** 2, 1 / sr ** 2
    cx, cy = (C[:, :2] * wc[:, None]).sum(0) / wc.sum()
    R = float((C[:, 2] * wr).sum() / wr.sum())
    measured.update(sigma_centre_px=float(1 / math.sqrt(wc.sum())), sigma_radius_px=float(1 / math.sqrt(wr.sum())),
                    n_supported=len(good))
    flags = []
    for i in range(len(C)):
        for j in range(i + 1, len(C)):
            dc = math.hypot(*(C[i, :2] - C[j, :2]))
            if dc > 3 * math.hypot(sc[i], sc[j]):
                flags.append(f"the image circles of photos {i + 1} and {j + 1} differ by {dc:.1f} px, more than "
                             f"their uncertainty: not one camera setting? would settle it: --circle CX,CY,R")
    return (float(cx), float(cy), R), f"auto ({len(good)} of {len(found)} photos)", measured, flags


@dataclass
class CalibrateOptions:
    """How :func:`calibrate` calibrates (every field has the default the library uses; the command's
    are :data:`COMMAND_DEFAULTS`).

    Attributes
    ----------
    solver : str
        A line solver of :data:`solvers.registry.SOLVERS` (default the well-posed ``paper+manhattan``;
        ``paper`` is the paper's own), or ``'auto'``: every family of
        :data:`solvers.selection.CANDIDATES` fitted and measured, the family chosen by the data
        (:func:`solvers.selection.choose`; the table in ``diagnostics['selection']``).
    circle : 'auto', 'tangent', (cx, cy, R), 'CX,CY,R' or None
        The image circle: measured (:func:`solvers.circle.image_circle`; a circle the evidence does not
        support makes the image full-frame), the paper's tangent method, a given circle, or None to let
        the extraction look for one and fall back to the whole frame.
    mode : 'auto', 'ridge' or 'edge'
        Extraction of thin-line centres or step edges.
    fov_deg, fov_tol_deg : float or None, float
        The lens's nominal field of view across the image circle (the frame diagonal for a full-frame
        image), from its data sheet, used as a Gaussian prior of standard deviation ``fov_tol_deg`` on
        the field angle at the circle (:func:`prior_weight`). None: no prior.
    nominal_fov_deg : float or None
        The extraction's and the solver's starting guess and the collapse check (None: ``fov_deg``, else
        the solver's default, 185).
    min_length_px, max_points_per_curve : float or None, int or None
        Drop extracted curves shorter than this; thin each curve to at most this many points.
    refine : bool
        Re-split, merge and group the extracted curves with the fitted lens, then fit again.
    holdout : float
        Fraction of each family's curves held out of the fit (:func:`split_holdout`).
    check : bool
        Refuse degenerate curves before fitting (:func:`check_degenerate`).
    observe : bool
        Propagate the fit's uncertainty (:func:`observability`) and flag what the data cannot
        determine (:func:`judge`).
    grid : bool or None
        Look for a checkerboard in each photo (:func:`solvers.grid.detect_boards`) and fit its corners
        as a planar lattice with the lines.  None: with ``observe`` (the command's path; the suite's
        render tasks, which measure against the truth with ``observe=False``, stay without).
    seed : int
        Seed of the RANSAC steps and of the held-out split.
    jobs : int
        Processes for ``auto``'s independent fits (its families, its held-out folds;
        :func:`parallel_map`); above 1 the boards are also found on a thread beside the circle and the
        lines.  The answer does not depend on it.  1 inside a suite, whose task pool owns the cores.
    """

    solver: str = DEFAULT_SOLVER
    circle: object = "auto"
    mode: str = "auto"
    fov_deg: float | None = None
    fov_tol_deg: float = 1.0
    nominal_fov_deg: float | None = None
    min_length_px: float | None = None
    max_points_per_curve: int | None = None
    refine: bool = False
    holdout: float = 0.0
    check: bool = True
    observe: bool = True
    grid: bool | None = None
    seed: int = 0
    jobs: int = 1


def calibrate_options(options=None, **changes) -> CalibrateOptions:
    """``options`` (default :class:`CalibrateOptions`) with ``changes``; UsageError for an unknown option."""
    unknown = sorted(set(changes) - set(CalibrateOptions.__dataclass_fields__))
    if unknown:
        raise UsageError(f"unknown calibrate option(s) {', '.join(unknown)}")
    return replace(options or CalibrateOptions(), **changes)


def calibrate(image=None, *, images=None, curves=None, boards=None, options=None, progress=None,
              **changes) -> Calibration:
    """Recover the lens of a fisheye image (or of given curves) from its straight lines.

    Parameters
    ----------
    image : ndarray, optional
        The fisheye image (grey or BGR, any depth). Needed unless ``curves`` or ``images`` are given.
    images : sequence of ndarray, optional
        Several photos of one camera: one lens is fitted to all of them, each photo with its own
        families and structure (its own rotation); their circles are combined (:func:`combine_circles`).
    curves : CurveSet, optional
        Line curves to fit (skips the extraction); their ``circle`` is used unless ``circle`` names
        another.
    boards : list of solvers.grid.Board, optional
        Checkerboards already found (the detection is skipped; with curves too).
    options : CalibrateOptions, optional
        How to calibrate; keyword ``changes`` override its fields (``calibrate(im, solver="auto")``).
    progress : callable, optional
        Called with a short line as each step begins (the circle, the lines, the boards, each family's
        fit, each held-out fold, the release test, the uncertainty): the command's progress display.

    Returns
    -------
    Calibration
    """
    o = calibrate_options(options, **changes)
    images = _inputs(image, images, curves, o.fov_deg, o.fov_tol_deg)
    nominal = o.nominal_fov_deg if o.nominal_fov_deg is not None else o.fov_deg
    note = progress or (lambda step: None)
    t, clock = {}, _Clock()
    extracted = curves is None
    detect = not boards and (o.observe if o.grid is None else o.grid) and images is not None and extracted
    # the boards need only the photos: with more than one job they are found beside the circle and the lines
    found = _detect_beside(images) if detect and o.jobs > 1 else None
    circ, method, measured, flags = _circles(images, curves, o.circle, o.seed, note)
    t["circle_s"] = clock.lap()
    curves, circ, method = _lines(images, curves, circ, method, o.mode, o.min_length_px, o.seed, nominal, note)
    t["lines_s"] = clock.lap()
    boards, grid_log = list(boards or ()), ([[{"given": len(boards)}]] if boards else [])
    if detect:
        boards, grid_log = _detect(images, note) if found is None else _waited(found, note)
        t["grid_s"] = clock.lap()
    job = _Job.of(o, nominal, circ, method, measured, boards, note)
    res, fitted, held, auto, rejected = _solve_checking_boards(job, curves)
    prior = None
    if job.prior is not None and o.observe:  # a data sheet can be wrong: the lines alone judge its prior
        prior = _prior_test(job, curves, res, auto)
        if prior["contradicted"]:  # reported and flagged, not obeyed: the lens is the lines' alone
            job = replace(job, fov_deg=None, prior=None)
            res, fitted, held, auto = _run(job, curves)
            flags.append(_prior_flag(prior))
    t["solve_s"] = clock.lap()
    first = None
    if o.refine and extracted:
        first = res.diagnostics
        curves = _refined(curves, res.lens, o.seed)
        res, fitted, held, auto = _run(job, curves)
        t["refine_s"] = clock.lap()
    if grid_log:
        res.diagnostics["boards"] = {
            "n_boards": len(boards), "detection": grid_log, "rejected": rejected, "reject_px": GRID_REJECT_PX,
            "boards": [b.to_dict(r) for b, (r, _) in zip(job.boards, board_residuals(res.lens, job.boards))]}
    obs = {}
    if o.observe:
        obs, more = _observe(job, res, fitted, auto, curves)
        flags += more + judge(obs, method, measured, job.fov_deg)
        if prior is not None:
            obs["fov_prior"] = prior
        t["observe_s"] = clock.lap()
    return Calibration(res.lens, res.diagnostics, curves, fitted, held, circ, method, first, t, flags, obs, measured)


class _Clock:
    """Seconds since the last lap."""

    def __init__(self):
        self.t = time.perf_counter()

    def lap(self):
        t, self.t = self.t, time.perf_counter()
        return self.t - t


def _detect(images, note):
    """Every photo's checkerboards (:func:`solvers.grid.detect_boards`): ``(boards, the detection logs)``."""
    note("checkerboards")
    boards, logs = [], []
    for k, im in enumerate(images):
        found, log = detect_boards(im, group=k)
        boards += found
        logs.append(log)
    return boards, logs


def _detect_beside(images):
    """:func:`_detect` on a thread of its own (OpenCV's detector releases the GIL): a future."""
    from concurrent.futures import ThreadPoolExecutor

    pool = ThreadPoolExecutor(1, thread_name_prefix="boards")
    try:
        return pool.submit(_detect, images, lambda step: None)
    finally:
        pool.shutdown(wait=False)


def _waited(found, note):
    """The result of :func:`_detect_beside` (``grid_s`` is then the time waited for it, not its own)."""
    if not found.done():
        note("checkerboards")
    return found.result()


def _solve_checking_boards(job, curves):
    """:func:`_run`, and again without the boards whose lattice the fitted lens misses (no flat lattice, or a
    wrong detection): ``(result, fitted, held, auto, the rejected boards' rows)``; ``job.boards`` keeps the
    others."""
    res, fitted, held, auto = _run(job, curves)
    if not job.boards:
        return res, fitted, held, auto, []
    rms = [float(np.sqrt(np.mean(np.sum(r ** 2, 1)))) for r, _ in board_residuals(res.lens, job.boards)]
    rejected = [{**b.to_dict(), "rms_px": v} for b, v in zip(job.boards, rms) if v > GRID_REJECT_PX]
    if rejected:
        job.boards[:] = [b for b, v in zip(job.boards, rms) if v <= GRID_REJECT_PX]
        res, fitted, held, auto = _run(job, curves)
    return res, fitted, held, auto, rejected


#: a field-of-view prior further than this many standard deviations (its own and the lines', combined)
#: from the field angle the lines give alone is contradicted by them: reported, flagged and not used
PRIOR_CONTRADICTED_Z = 3.0


def _prior_test(job, curves, res, auto):
    """The lines' own verdict on the field-of-view prior (``job.prior``, on the rim's field angle).

    The chosen solver is refitted without the prior (from the result); the rim's field angle it gives has
    the standard deviation of its 2-sigma valley interval (:func:`valley_probe`, the weak direction of
    lines) and of its local standard error, combined.  ``z`` is the prior's distance from it in the
    standard deviations of both; beyond :data:`PRIOR_CONTRADICTED_Z` the prior is ``contradicted``,
    unless the valley is open on the prior's side (the lines cannot bound the angle there).  Angles are
    reported as fields of view across the circle (twice the rim's field angle), in degrees; the lines'
    standard deviation is None where they cannot bound the angle.
    """
    free = replace(job, fov_deg=None, prior=None, note=lambda step: None)
    name = res.diagnostics.get("chosen_solver") or job.solver
    again = {} if auto is None else {"refine_centre": job.centre_free}
    job.note("the field-of-view prior against the lines alone")
    r0, fitted, _ = _fit(free, curves, name, x0=_model_vector(res), **again)
    o = _measure(free, r0, fitted, r0.diagnostics.get("family") if auto is not None else None)
    th, (pth, psd) = float(r0.diagnostics["rim_theta_deg"]), job.prior
    s, c = math.sin(math.radians(th)), math.cos(math.radians(th))
    a = o["a_range"][1] if pth > th else o["a_range"][0]
    open_side = a >= VALLEY_A[-1] if pth > th else a <= VALLEY_A[0]
    valley_sd = abs(math.degrees(math.atan2(a * s, c)) - th) / 2.0
    sd = math.hypot(valley_sd, float(o.get("rim_theta_sigma_deg", 0.0) or 0.0))
    z = abs(pth - th) / math.hypot(sd, psd)
    return {"fov_deg": 2.0 * pth, "tol_deg": 2.0 * psd, "lines_fov_deg": 2.0 * th,
            "lines_sigma_deg": None if open_side else 2.0 * sd, "lines_open": bool(open_side), "z": float(z), "z_max": PRIOR_CONTRADICTED_Z,
            "contradicted": bool(z > PRIOR_CONTRADICTED_Z and not open_side), "lines_solver": name}


def _prior_flag(p):
    """The flag of a contradicted field-of-view prior: what the lines say instead, and what would settle it."""
    return (f"the field-of-view prior {p['fov_deg']:.4g} +- {p['tol_deg']:.2g} deg is contradicted by the lines: "
            f"alone they give {p['lines_fov_deg']:.4g} +- {p['lines_sigma_deg']:.2g} deg across the image circle "
            f"({p['z']:.2g} standard deviations apart), so the prior was not used and this lens is the lines' "
            f"alone; would settle it: the data sheet's field of view across the image circle (not the frame's "
            f"diagonal or another lens's), or a wider --fov tolerance")


def _refined(curves, lens, seed):
    """The curves re-split, merged and grouped with ``lens`` (:func:`solvers.extract.refine_with_lens`),
    each photo's on their own."""
    if curves.n_groups <= 1:
        return extract.refine_with_lens(curves, lens, seed=seed)
    return CurveSet.concat([extract.refine_with_lens(curves.subset(np.nonzero(curves.groups == g)[0]), lens,
                                                     seed=seed) for g in range(curves.n_groups)])


def _inputs(image, images, curves, fov_deg, fov_tol_deg):
    """The photos to calibrate (None with curves alone); UsageError for input that cannot be calibrated."""
    if images is not None:
        if image is not None or curves is not None:
            raise UsageError("give image, images or curves, not several")
        images = list(images)
        if not images:
            raise UsageError("calibrate needs at least one image")
        if len({im.shape[:2] for im in images}) > 1:
            raise UsageError(f"the photos of one camera must have one size, got "
                             f"{sorted({im.shape[1::-1] for im in images})}")
    elif image is not None:
        images = [image]
    if images is None and curves is None:
        raise UsageError("calibrate needs an image or curves")
    if fov_deg is not None and not (0 < float(fov_deg) <= 360 and float(fov_tol_deg) > 0):
        raise UsageError(f"--fov must be in (0, 360] deg with a tolerance > 0, got {fov_deg} +- {fov_tol_deg}")
    return images


def _circles(images, curves, circle, seed, note):
    """The camera's image circle from its photos, when it is to be measured: ``(circle, method, measured,
    flags)`` (Nones and no flags otherwise)."""
    spec = circle_spec(circle)
    if images is not None and spec is not None and (curves is None or isinstance(spec, tuple) or spec == "tangent"
                                                    or curves.circle is None):
        note("image circle")
        return combine_circles([find_circle(im, spec, seed) for im in images])
    return None, None, None, []


def _lines(images, curves, circ, method, mode, min_length_px, seed, nominal, note):
    """The curves (extracted from the photos unless given) and the circle they are fitted with:
    ``(curves, circle, method)``."""
    if curves is None:
        note(f"lines of {len(images)} photo{'s' if len(images) > 1 else ''}")
        kw = {} if nominal is None else {"fov_deg": float(nominal)}
        full_frame = method == "full-frame"
        sets = [extract.extract_curves(im, circ, min_length_px=min_length_px, seed=seed, mode=mode,
                                       find_circle=not full_frame, **kw) for im in images]
        curves = sets[0] if len(sets) == 1 else CurveSet.concat(sets)
        if full_frame:
            circ = frame_circle(curves.image_size)
            curves.circle = circ
        elif circ is None and curves.circle is not None:
            circ, method = tuple(curves.circle), "extraction"
    elif circ is not None:
        curves.circle = tuple(circ)
    elif curves.circle is not None:
        circ, method = tuple(curves.circle), "truth"
    return curves, circ, method


@dataclass
class _Job:
    """What every fit of one calibration shares: the settings, the circle, the boards, the progress note,
    the circle centre's uncertainty ``sc`` (px), the prior on the rim's field angle, whether auto's
    families fit the centre (``centre_free``: only where the circle was not measured) and the processes
    its independent fits may use (``jobs``, :func:`parallel_map`)."""

    solver: str
    nominal: float | None
    max_points_per_curve: int | None
    holdout: float
    seed: int
    check: bool
    fov_deg: float | None
    fov_tol_deg: float
    circ: tuple | None
    boards: list
    note: object
    sc: float = 0.0
    prior: tuple | None = None
    centre_free: bool = False
    jobs: int = 1

    @classmethod
    def of(cls, o, nominal, circ, method, measured, boards, note):
        """The job of options ``o`` with the circle found by ``method`` (its measurement ``measured``)."""
        sc = float((measured or {}).get("sigma_centre_px", 0.0) or 0.0) if method != "full-frame" else 0.0
        prior = None if o.fov_deg is None else (0.5 * float(o.fov_deg), 0.5 * float(o.fov_tol_deg))
        return cls(o.solver, nominal, o.max_points_per_curve, o.holdout, o.seed, o.check, o.fov_deg,
                   o.fov_tol_deg, circ, boards, note, sc=sc, prior=prior,
                   centre_free=method == "full-frame" or circ is None, jobs=max(1, int(o.jobs)))


def _fit(job, cs, name=None, release=False, **extra):
    """One solver on ``cs``: ``(result, fitted, held)``; ``release``: the final solve also runs the release
    test of its pairs; with a field-of-view prior, fitted again with the prior's weight at the first fit."""
    name = job.solver if name is None else name
    if job.boards:
        extra = {"boards": job.boards, **extra}
    fitted, held = split_holdout(cs, job.holdout, job.seed)
    if job.check:
        check_degenerate(fitted, name, _centre(cs, job.circ))
    last = {"release_test": True} if release else {}
    mp, nominal = job.max_points_per_curve, job.nominal
    res = _solve(name, fitted, nominal, mp, **extra, **({} if job.fov_deg is not None else last))
    check_fit(res, name, nominal)
    if job.fov_deg is not None:
        res = _solve(name, fitted, nominal, mp, prior=(float(job.fov_deg), prior_weight(res.diagnostics, job.fov_tol_deg)),
                     **extra, **last)
        check_fit(res, name, nominal)
    return res, fitted, held


def _measure(job, res, fitted, family=None):
    """The uncertainty of one fit: correlation, statistics, the valley (as ``family`` can follow it)."""
    F = residual_correlation(res.lens, fitted, res.diagnostics)
    o = observability(res.lens, res.diagnostics, inflate=F, centre_sigma_px=job.sc)
    o.update(residual_correlation=F, circle_centre_sigma_px=job.sc)
    # with a family, also the structure's own view of the valley, whatever the family and the prior
    o.update(valley_probe(res.lens, fitted, res.diagnostics, job.prior, inflate=F, family=family,
                          boards=job.boards, structure=family is not None))
    return o


def _heldout(job, cs, rows, fits):
    """Leave-one-photo-out for ``auto`` on several photos: every candidate whose misfit the lines' own
    residual covers (:func:`solvers.selection.within_residual`) refitted without each photo in turn, from
    its fit to all photos, and scored on it (:func:`solvers.selection.heldout_objective`); the sum over the
    folds goes into its row as ``heldout``.  A fold that some candidate cannot fit is left out for all."""
    ok = [i for i, f in enumerate(fits) if f is not None]
    if not ok:
        return
    rb = min(float(rows[i]["rms_px"]) for i in ok)
    cands = [i for i in ok if within_residual(rows[i]["rms_px"], rb)]
    if len(cands) < 2:
        return
    splits = {g: leave_one_out(cs, job.boards, g) for g in range(cs.n_groups)}
    splits = {g: sp for g, sp in splits.items() if len(sp[0]) and (len(sp[2]) or sp[3])}
    work = [(g, i) for g in splits for i in cands]

    def one(gi):  # a fold differs from the fit to all photos by one photo: it starts there
        g, i = gi
        train, tb, test, hb = splits[g]
        res, _, _ = _fit(job, train, rows[i]["solver"], refine_centre=job.centre_free,
                         x0=_model_vector(fits[i][0]), **({"boards": tb} if job.boards else {}))
        return {"photo": g, **heldout_objective(res.lens, test, hb, job.max_points_per_curve or 200)}

    done = dict(zip(work, parallel_map(one, work, job.jobs, lambda k: job.note(
        f"held-out fold: photo {work[k][0] + 1} of {cs.n_groups} left out, {rows[work[k][1]]['solver']}"))))
    folds = {i: [] for i in cands}
    for g in splits:
        if all(done[(g, i)][0] for i in cands):  # a fold some candidate cannot fit counts for none
            for i in cands:
                folds[i].append(done[(g, i)][1])
    scored = [i for i in cands if folds[i]]
    if len(scored) < 2:
        return
    total = {i: float(sum(f["total"] for f in folds[i])) for i in scored}
    lead = min(scored, key=lambda i: (total[i], i))
    for i in scored:
        rows[i]["heldout"] = total[i]
        rows[i]["heldout_z"] = float(heldout_z(folds[i], folds[lead]))
        rows[i]["heldout_folds"] = [{k: v for k, v in f.items() if not k.startswith("_")} for f in folds[i]]


_FORKED = None  # (function, items) of the running parallel_map, inherited by its forked workers


def _forked(k):
    fn, items = _FORKED
    try:
        return True, fn(items[k])
    except UsageError as e:
        return False, e


def parallel_map(fn, items, jobs=1, note=None):
    """``[(True, fn(item)) or (False, its UsageError) for item in items]``, in order, on up to ``jobs`` forked
    processes (serially for one job or one item, where the platform cannot fork, or inside a daemonic worker).

    ``fn`` reaches the workers by the fork (it may be a closure); its results come back pickled.  ``note(k)``
    is called in this process as item ``k`` begins (serially) or is done (in parallel).
    """
    import multiprocessing as mp

    global _FORKED
    note = note or (lambda k: None)
    n = min(int(jobs), len(items))
    if n <= 1 or "fork" not in mp.get_all_start_methods() or mp.current_process().daemon:
        out = []
        for k, item in enumerate(items):
            note(k)
            try:
                out.append((True, fn(item)))
            except UsageError as e:
                out.append((False, e))
        return out
    _FORKED = (fn, list(items))
    try:
        with mp.get_context("fork").Pool(n) as pool:
            out = []
            for k, r in enumerate(pool.imap(_forked, range(len(items)))):
                note(k)
                out.append(r)
            return out
    finally:
        _FORKED = None


def _auto_gave_up(job, rows):
    """The one line of ``auto`` when no candidate family fitted: what it tried, why each failed (said once
    per reason, not as one candidate's requirement) and what would settle it."""
    reasons = {}
    for r in rows:
        msg = re.sub(r"^solver \S+ ", "", r.get("error") or "no result").split("; try ")[0]
        reasons.setdefault(msg, []).append(r["solver"])
    names = [r["solver"].split("+")[0] for r in rows]
    tried = f"all {len(rows)} lens families ({', '.join(names)}, each with the room's orthogonal structure)"
    why = "; ".join(f"{m} ({len(v)} of {len(rows)})" if len(reasons) > 1 else m for m, v in reasons.items())
    settle = ["a checkerboard in view", "another photo of the same camera (several images)",
              "--solver paper (the lines alone, no structure), best with --fov DEG (the field of view across "
              "the image circle, from the lens's data sheet)"]
    if job.circ is None:
        settle.insert(0, "--circle CX,CY,R (no image circle was found)")
    return UsageError(f"solver auto found no lens: {tried} failed: {why}; would settle it: {', '.join(settle)}")


def _select(job, cs):
    """``auto``: every candidate family fitted and measured, one chosen (:func:`solvers.selection.choose`)."""
    rows, fits = [], []

    def one(name):
        res, fitted, held = _fit(job, cs, name, refine_centre=job.centre_free)
        return res, fitted, held, _measure(job, res, fitted, res.diagnostics.get("family"))

    done = parallel_map(one, CANDIDATES, job.jobs,
                        lambda k: job.note(f"family {k + 1} of {len(CANDIDATES)}: {CANDIDATES[k]}"))
    for name, (ok, got) in zip(CANDIDATES, done):
        if not ok:
            rows.append({"solver": name, "error": str(got)})
            fits.append(None)
            continue
        res, fitted, held, o = got
        d = res.diagnostics
        lay = d.get("x_layout") or {}
        rows.append({"solver": name, "family": d.get("family"), "k": int(lay.get("model", 0)) + int(lay.get("centre", 0)),
                     "n_points": int(d.get("n_points") or 0), "rms_px": d.get("residual_rms_px"),
                     "residual_rms_arcmin": d.get("residual_rms_arcmin"), "inflate": o["residual_correlation"],
                     "stat_px_2sigma": 2.0 * float(o.get("sigma_px_mean", 0.0) or 0.0),
                     "valley_px_2sigma": float(o.get("valley_px_2sigma", 0.0) or 0.0),
                     "valley_open": bool(o.get("a_range_open")),
                     "structure_open": bool(o.get("structure_valley_open")),
                     "rim_theta_deg": d.get("rim_theta_deg")})
        fits.append((res, fitted, held, o))
    if cs.n_groups >= 2:
        _heldout(job, cs, rows, fits)
    pick = choose(rows)
    if pick["chosen"] is None:
        raise _auto_gave_up(job, rows)
    res, fitted, held, o = fits[pick["chosen"]]
    table = pick["table"]
    sel = {"candidates": table, "chosen": table[pick["chosen"]]["solver"],
           "best": table[pick["best"]]["solver"], "assumed": pick["assumed"],
           "alternative": None if pick["alternative"] is None else table[pick["alternative"]]["solver"],
           "criterion": pick["criterion"]}
    alt = None if pick["alternative"] is None else fits[pick["alternative"]][0]
    res.diagnostics["selection"] = sel
    res.diagnostics["solver"] = AUTO
    res.diagnostics["chosen_solver"] = sel["chosen"]
    return res, fitted, held, _Choice(o, sel, pick, alt, fits[pick["best"]][0], fits)


def _run(job, cs):
    """The solver (``auto``'s choice among the candidates, or the one named) on ``cs``:
    ``(result, fitted, held, auto's choice or None)``."""
    if job.solver == AUTO:
        return _select(job, cs)
    job.note(f"fit {job.solver}")
    return (*_fit(job, cs), None)


def _observe(job, res, fitted, auto, curves):
    """The stated uncertainty of the result (:func:`observability` and the valley; for ``auto`` the model
    uncertainty among the families the lines cannot tell apart) and the release test of its pairs:
    ``(obs, flags)``."""
    if res.diagnostics.get("constraints"):
        # the release test of the enforced orthogonal pairs, on the final fit (refitted from its lens:
        # the same inputs give the same lens; auto's families are fitted with the centre as select fits it)
        again = {} if auto is None else {"refine_centre": job.centre_free}
        job.note("release test of the orthogonal pairs")
        rel, _, _ = _fit(job, curves, res.diagnostics.get("chosen_solver") or job.solver, release=True,
                         x0=_model_vector(res), **again)
        res.diagnostics["release_tests"] = rel.diagnostics.get("release_tests", [])
    job.note("uncertainty")
    if auto is None:
        obs = _measure(job, res, fitted)
        obs.update(second_opinion(job.solver, res, obs["residual_correlation"],
                                  lambda alt: _solve(alt, fitted, job.nominal, job.max_points_per_curve)))
        flags = []
    else:
        obs, flags = _model_uncertainty(res, auto)
    bad = [r for r in res.diagnostics.get("release_tests", []) if r["contradicted"]]
    if bad:  # what the contradicted pair can cost: how far the lens moves without it
        gap = [lens_disagreement(res.lens, _lens.from_dict(r["released_lens"])) if r.get("released_lens")
               else float("inf") for r in bad]
        k = int(np.argmax(gap))
        obs["contradicted_pair"] = {"pair": bad[k]["pair"], "angle_deg": bad[k]["angle_deg"],
                                    "tol_deg": bad[k]["tol_deg"], "released_px": float(gap[k]),
                                    "n_contradicted": len(bad)}
    if job.fov_deg is not None:
        obs["fov_prior_deg"] = [float(job.fov_deg), float(job.fov_tol_deg)]
    return obs, flags


def _model_uncertainty(res, auto):
    """``auto``'s uncertainty: the chosen fit's, with the largest disagreement with a family the lines cannot
    tell apart (the best one excluded when the result already says it rests on another family), and the
    flag when the result assumes a family the best-fitting one is not: ``(obs, flags)``."""
    obs, sel, alt, flags = dict(auto.obs), auto.sel, auto.alternative, []
    obs["conditional_on_family"] = sel["chosen"] if sel["assumed"] else None
    cands = [i for i in auto.pick["alternatives"] if not (sel["assumed"] and i == auto.pick["best"])]
    if alt is not None and not (sel["assumed"] and sel["alternative"] == sel["best"]):
        cands.append(auto.pick["alternative"])
    dis = {i: lens_disagreement(res.lens, auto.fits[i][0].lens) for i in dict.fromkeys(cands)}
    if dis:
        i = max(dis, key=lambda j: (dis[j], -j))
        obs.update(alternative=auto.pick["table"][i]["solver"], alternative_credible=True,
                   alternative_residual_arcmin=auto.fits[i][0].diagnostics.get("residual_rms_arcmin"),
                   alternative_px=dis[i])
    if sel["assumed"]:
        rows = auto.pick["table"]
        best, chosen = rows[auto.pick["best"]], rows[auto.pick["chosen"]]
        flags.append(f"the best-fitting family ({sel['best']}) does not determine the lens (2-sigma "
                     f"{best['uncertainty_px_2sigma']:.3g} px): this lens assumes the {sel['chosen']} "
                     f"family, which fits the lines worse (chi2 {chosen['chi2']:.3g}) and differs from it "
                     f"by {lens_disagreement(res.lens, auto.best.lens):.3g} px; would settle it: another "
                     f"photo of the same camera, a target tilted against the optical axis, or the field "
                     f"of view to a fraction of a degree (--fov DEG --fov-tol DEG)")
    return obs, flags
