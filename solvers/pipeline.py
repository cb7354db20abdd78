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
import time
from dataclasses import dataclass, field

import numpy as np

from core.errors import UsageError
from solvers import extract, registry
from solvers.circle import circle_robust, circle_tangent
from solvers.curves import CurveSet

DEFAULT_SOLVER = "paper+manhattan"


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
        (``given``, ``tangent``, ``robust``, ``truth`` or None).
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

    @property
    def flagged(self) -> bool:
        """True when the data cannot determine the result (see :attr:`flags`)."""
        return bool(self.flags)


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
    """The image circle by the chosen method: ``((cx, cy, R), method)``.

    ``spec`` is a :func:`circle_spec` value: a given circle, ``'tangent'``
    (the paper's tangent method) or ``'auto'`` (the robust rim fit).
    """
    if isinstance(spec, tuple):
        return spec, "given"
    if spec == "tangent":
        return circle_tangent(image), "tangent"
    try:
        return circle_robust(image, seed=seed), "robust"
    except UsageError as e:
        raise UsageError(f"{e}; pass --circle CX,CY,R for a full-frame image") from None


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
    if "manhattan" in solver:
        fam = curves.families[curves.families >= 0]
        counts = np.bincount(fam) if fam.size else np.zeros(0, int)
        k = int(np.count_nonzero(counts >= 2))
        if k < 3:
            raise UsageError(f"solver {solver} needs three parallel-line families with >= 2 curves each, "
                             f"found {k}; try --solver paper")


def check_fit(res, solver, fov_deg=None):
    """:class:`UsageError` for no lens, or for a collapsed one (the whole image mapped to a tiny cone,
    where every curve fits a great circle trivially; checked when the nominal ``fov_deg`` is known)."""
    if res.lens is None:
        raise UsageError(f"solver {solver} found no valid lens: {res.diagnostics.get('reason') or 'no reason given'}")
    if fov_deg is not None and res.lens.fov_deg < 0.25 * fov_deg:
        raise UsageError(f"solver {solver} collapsed to a degenerate lens (FOV {res.lens.fov_deg:.3g} deg at the "
                         f"image circle); try another --fov or --solver")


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


def _solve(solver, curves, fov_deg, max_points_per_curve):
    opts = {} if fov_deg is None else {"nominal_fov_deg": float(fov_deg)}
    if max_points_per_curve and max_points_per_curve > 0:
        opts["max_points_per_curve"] = int(max_points_per_curve)
    return registry.solve(solver, curves=curves, **opts)


def calibrate(image=None, *, curves=None, solver=DEFAULT_SOLVER, circle="auto", mode="auto", fov_deg=None,
              min_length_px=None, max_points_per_curve=None, refine=False, holdout=0.0, check=True,
              seed=0) -> Calibration:
    """Recover the lens of a fisheye image (or of given curves) from its straight lines.

    Parameters
    ----------
    image : ndarray, optional
        The fisheye image (grey or BGR, any depth). Needed unless ``curves``
        are given.
    curves : CurveSet, optional
        Line curves to fit (skips the extraction); their ``circle`` is used
        unless ``circle`` names another.
    solver : str
        A line solver of :data:`solvers.registry.SOLVERS` (default the
        well-posed ``paper+manhattan``; ``paper`` is the paper's own).
    circle : 'auto', 'tangent', (cx, cy, R), 'CX,CY,R' or None
        The image circle: the robust rim fit (an image without one is an
        error), the paper's tangent method, a given circle, or None to let
        the extraction look for one and fall back to the whole frame.
    mode : 'auto', 'ridge' or 'edge'
        Extraction of thin-line centres or step edges.
    fov_deg : float, optional
        The nominal field of view: the extraction's and the solver's starting
        guess, and the collapse check. None: the solver's default.
    min_length_px : float, optional
        Drop extracted curves shorter than this.
    max_points_per_curve : int, optional
        Thin each curve to at most this many points for the fit.
    refine : bool
        Re-split, merge and group the extracted curves with the fitted lens,
        then fit again.
    holdout : float
        Fraction of each family's curves held out of the fit
        (:func:`split_holdout`), for a held-out residual.
    check : bool
        Refuse degenerate curves before fitting (:func:`check_degenerate`).
    seed : int
        Seed of the RANSAC steps and of the held-out split.

    Returns
    -------
    Calibration
    """
    if image is None and curves is None:
        raise UsageError("calibrate needs an image or curves")
    t = {}
    t0 = time.perf_counter()
    spec = circle_spec(circle)
    circ, method = None, None
    if image is not None and spec is not None and (curves is None or isinstance(spec, tuple) or spec == "tangent"
                                                   or curves.circle is None):
        circ, method = find_circle(image, spec, seed)
    t["circle_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    extracted = curves is None
    if extracted:
        kw = {} if fov_deg is None else {"fov_deg": float(fov_deg)}
        curves = extract.extract_curves(image, circ, min_length_px=min_length_px, seed=seed, mode=mode, **kw)
        if circ is None and curves.circle is not None:
            circ, method = tuple(curves.circle), "extraction"
    elif circ is not None:
        curves.circle = tuple(circ)
    elif curves.circle is not None:
        circ, method = tuple(curves.circle), "truth"
    t["lines_s"] = time.perf_counter() - t0

    fitted, held = split_holdout(curves, holdout, seed)
    if check:
        check_degenerate(fitted, solver, _centre(curves, circ))
    t0 = time.perf_counter()
    res = _solve(solver, fitted, fov_deg, max_points_per_curve)
    t["solve_s"] = time.perf_counter() - t0
    check_fit(res, solver, fov_deg)
    first = None
    if refine and extracted:
        t0 = time.perf_counter()
        first = res.diagnostics
        curves = extract.refine_with_lens(curves, res.lens, seed=seed)
        fitted, held = split_holdout(curves, holdout, seed)
        if check:
            check_degenerate(fitted, solver, _centre(curves, circ))
        res = _solve(solver, fitted, fov_deg, max_points_per_curve)
        t["refine_s"] = time.perf_counter() - t0
        check_fit(res, solver, fov_deg)
    return Calibration(res.lens, res.diagnostics, curves, fitted, held, circ, method, first, t)
