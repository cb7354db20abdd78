"""The solver registry: every solver a named entry with one call.

>>> from solvers import registry
>>> sorted(registry.SOLVERS)[:3]
['double_sphere', 'double_sphere+manhattan', 'equidistant']

``solve(name, curves=..., **options)`` (or ``image=...``, which runs the
automatic line extraction ``solvers.extract.extract_curves`` first) returns a
:class:`SolveResult`: ``.lens`` (a zoo lens, None when no valid lens could be
built) and ``.diagnostics`` (``residual_rms_arcmin``, ``iterations``,
``time_s``, ``converged``, ``reason``, ``params`` — the paper's units for
``paper*`` — and more).

Line-based solvers (input: a :class:`~solvers.curves.CurveSet`):

* ``paper`` — the paper exactly: nine-parameter polynomial, great-circle
  objective, centre from the circle, equidistant start at a nominal FOV.
* ``paper+fov`` — the same with theta at the circle pinned to a known FOV.
* ``paper+manhattan`` — the well-posed extension: plus orthogonal vanishing
  directions of three line families.
* ``paper+manhattan+fov`` — both.
* ``auto`` — the family chosen by the data (:mod:`solvers.selection`);
  only through :func:`solvers.pipeline.calibrate`.
* ``<baseline>`` and ``<baseline>+manhattan`` for every zoo model that
  declares a ``baseline`` line (equidistant, equisolid, stereographic,
  orthographic, kannala_brandt, ucm, double_sphere: parameters + centre,
  same objective).

Each entry records the lens family it fits (``Entry.family``, a zoo model
name), which the approximation floor and the reports use.

Options of every line-based solver (see :func:`solvers.fit.fit_curves`):
``refine_centre``, ``robust``, ``nominal_fov_deg``, ``fov_deg`` (for the
``+fov`` entries, default 185), ``max_points_per_curve``, ``manhattan_mode``.

Target-based: ``opencv_checker`` — ``cv2.fisheye.calibrate`` on checkerboard
views; pass ``views=[(object_points (N,3), image_points (N,2)), ...]`` and
``image_size=(w, h)``, or ``images=[...]`` (corners by
``cv2.findChessboardCornersSB``) with ``board=(cols, rows)`` and ``square``.
It takes no curves.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from core.errors import UsageError
from solvers import extract
from solvers.baselines import baseline_models, fit_baseline
from solvers.fit import fit_curves
from solvers.opencv_baseline import calibrate, corners_from_images


@dataclass
class SolveResult:
    """A recovered lens (zoo model, or None) and the solver's diagnostics."""

    name: str
    lens: object
    diagnostics: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Entry:
    """One solver: its name, a one-line description, its input kind, its function and the
    lens family (zoo model name) it fits."""

    name: str
    description: str
    input: str  # "curves", "checkerboard views" or "pipeline" (auto)
    fn: Callable
    family: str


def _paper(manhattan, fov):
    def run(curves, **opt):
        if fov:
            opt.setdefault("fov_deg", 185.0)
        return fit_curves(curves, "paper_poly", manhattan=manhattan, **opt)
    return run


def _baseline(model, manhattan):
    def run(curves, **opt):
        return fit_baseline(curves, model, manhattan=manhattan, **opt)
    return run


def _opencv(curves=None, views=None, images=None, image_size=None, board=(9, 6), square=0.08, fov_deg=185.0,
            **opt):
    if views is None and images is None:
        raise UsageError("opencv_checker is target-based: pass views=[(object_points, image_points), ...] "
                         "or images=[...] (checkerboard), not curves")
    if views is None:
        views = corners_from_images(images, board, square)
        if image_size is None:
            image_size = images[0].shape[1], images[0].shape[0]
    if image_size is None:
        raise UsageError("opencv_checker needs image_size=(w, h) with views")
    lens, diag = calibrate(views, image_size, fov_deg=fov_deg, **opt)
    return lens, diag


SOLVERS: dict[str, Entry] = {}


def _add(name, description, fn, family, input="curves"):
    SOLVERS[name] = Entry(name, description, input, fn, family)


_add("paper", "the paper exactly: theta = k1 r..k5 r^5, phi' = c1 phi..c5 phi^5 (9 params), "
              "great-circle objective, centre from the circle", _paper(False, False), "paper_poly")
_add("paper+fov", "paper + theta at the image circle pinned to a known FOV (fov_deg, default 185)",
     _paper(False, True), "paper_poly")
_add("paper+manhattan", "paper + mutually orthogonal vanishing directions of three line families "
                        "(the well-posed extension)", _paper(True, False), "paper_poly")
_add("paper+manhattan+fov", "paper+manhattan + theta at the circle pinned to a known FOV", _paper(True, True),
     "paper_poly")
for _m, _d in baseline_models().items():
    _add(_m, f"{_d}, great-circle objective", _baseline(_m, False), _m)
    _add(f"{_m}+manhattan", f"{_d}, great-circle objective + orthogonal vanishing directions",
         _baseline(_m, True), _m)
def _auto(curves=None, **opt):
    raise UsageError("solver auto chooses among the line solvers by the data: run it through "
                     "solvers.pipeline.calibrate(..., solver='auto') or python -m harness calibrate")


_add("auto", "the lens family chosen by the data: every family of solvers.selection.CANDIDATES fitted with the "
             "structure constraints, the lowest information criterion that the lines determine "
             "(solvers.pipeline.calibrate only)", _auto, "auto", "pipeline")
_add("opencv_checker", "target-based: cv2.fisheye.calibrate (Kannala-Brandt) on checkerboard views "
                       "(views=[(obj, img)] + image_size, or images=[...])", _opencv, "kannala_brandt",
     "checkerboard views")


def family_of(name: str) -> str:
    """The lens family (zoo model name) a registered solver fits; UsageError for an unknown solver."""
    if name not in SOLVERS:
        raise UsageError(f"unknown solver {name!r}; valid: {', '.join(SOLVERS)}")
    return SOLVERS[name].family


def solver_names() -> list[str]:
    """Registered solver names, in registration order."""
    return list(SOLVERS)


def solve(name, curves=None, image=None, **options) -> SolveResult:
    """Run one registered solver.

    Parameters
    ----------
    name : str
        A key of :data:`SOLVERS`.
    curves : CurveSet or None
        Line images (line-based solvers).
    image : array or None
        A fisheye image instead of curves: ``solvers.extract.extract_curves``
        is run on it first (``circle=`` and ``extract_options={...}`` may be
        passed in options; they go to the extraction).
    **options
        Solver options (see the module docstring).

    Returns
    -------
    SolveResult
    """
    if name not in SOLVERS:
        raise UsageError(f"unknown solver {name!r}; valid: {', '.join(SOLVERS)}")
    entry = SOLVERS[name]
    if entry.input != "curves":
        lens, diag = entry.fn(curves, **options)
        return SolveResult(name, lens, {"solver": name, **diag})
    if curves is None:
        if image is None:
            raise UsageError(f"solver {name} needs curves= (a CurveSet) or image=")
        curves = extract.extract_curves(image, circle=options.pop("circle", None), **options.pop("extract_options", {}))
    res = entry.fn(curves, **options)
    return SolveResult(name, res.lens, {"solver": name, **res.diagnostics})
