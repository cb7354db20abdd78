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
from solvers.fit import FitResult, fit_curves

#: baseline families (zoo model names) and one line on each
BASELINES = {
    "equidistant": "r = f theta (f + centre)",
    "equisolid": "r = 2 f sin(theta/2) (f + centre)",
    "stereographic": "r = 2 f tan(theta/2) (f + centre)",
    "orthographic": "r = f sin(theta) (f + centre; at most 180 deg, rays beyond r = f clamp to 90 deg)",
    "kannala_brandt": "theta_d = theta (1 + k1 theta^2 + .. + k4 theta^8) (fx fy k1..k4 + centre)",
    "ucm": "Mei's unified camera model (fx fy xi + centre)",
    "double_sphere": "Usenko et al.'s double sphere (fx fy xi alpha + centre)",
}


def fit_baseline(curves, model, manhattan=False, refine_centre=True, **options) -> FitResult:
    """Fit one parametric family by the great-circle objective.

    Parameters
    ----------
    curves : CurveSet
    model : str
        A key of :data:`BASELINES`.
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
    if model not in BASELINES:
        raise UsageError(f"unknown baseline {model!r}; valid: {', '.join(BASELINES)}")
    return fit_curves(curves, model, manhattan=manhattan, refine_centre=refine_centre, **options)
