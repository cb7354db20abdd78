"""The parametric baselines, fitted to the same curves with the same objective.

Equidistant, equisolid, stereographic and orthographic (``f`` + centre),
Kannala–Brandt (``fx fy k1..k4`` + centre), UCM (``fx fy xi`` + centre) and
double sphere (``fx fy xi alpha`` + centre): each minimises the paper's
great-circle objective (:func:`solvers.fit.fit_curves`), with or without the
Manhattan orthogonality of the vanishing directions.  Unlike the paper's
nine-parameter polynomial these families are too stiff to follow the
``theta -> atan2(a sin theta, cos theta)`` valley, but a family that does
not contain the true lens pays its approximation floor.
"""
from __future__ import annotations

from core.errors import UsageError
from core.lens import MODELS
from solvers.fit import FitResult, fit_curves


def baseline_models() -> dict[str, str]:
    """The baseline families: every zoo model that declares a ``baseline`` line, name -> that line."""
    return {name: cls.baseline for name, cls in MODELS.items() if cls.baseline}


def fit_baseline(curves, model, manhattan=False, refine_centre=True, **options) -> FitResult:
    """Fit one parametric family by the great-circle objective.

    Parameters
    ----------
    curves : CurveSet
    model : str
        A baseline family (:func:`baseline_models`).
    manhattan : bool
        Add the orthogonality of the vanishing directions (see
        :func:`solvers.fit.fit_curves`).
    refine_centre : bool
        Fit the centre jointly (default: yes, "f + centre").
    **options
        Passed to :func:`solvers.fit.fit_curves`.

    Returns
    -------
    FitResult
    """
    names = baseline_models()
    if model not in names:
        raise UsageError(f"unknown baseline {model!r}; valid: {', '.join(names)}")
    return fit_curves(curves, model, manhattan=manhattan, refine_centre=refine_centre, **options)
