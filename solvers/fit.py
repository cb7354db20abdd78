"""Fitting a lens model to the images of straight lines (the great-circle fit).

One fitter serves the paper's solver, its well-posed extension and the
parametric baselines: a *family* is a zoo model class, which declares how a
dimensionless parameter vector maps to a lens (``to_vector``/``from_vector``
scaled by the circle radius, ``vector_bounds``, the start ``initial``); :func:`fit_curves` minimises, with
``scipy.optimize.least_squares``,

* the paper's objective: every point's spherical distance to its curve's
  great circle (pole = smallest eigenvector of the curve's scatter),
* plus, optionally, the Manhattan constraint: the vanishing directions of
  the three largest line families are the columns of a rotation Q (three
  more parameters) and every curve of those families is fitted with the
  best great circle *through* its family's direction — orthogonality holds
  exactly and no weight is needed (``manhattan_mode="constrained"``, the
  default).  The alternative ``"penalty"`` keeps free poles and adds
  ``manhattan_weight * sqrt(N points) * asin(v_a . v_b)`` for the free
  vanishing directions (each the smallest eigenvector of its family's pole
  scatter); it is noisier, because a short arc's pole, and so a free
  vanishing direction, is poorly determined,
* plus, optionally, a rim pin: ``theta`` at the image circle equal to half a
  known field of view, weighted by ``fov_weight * sqrt(N / 16)`` per rim point.

Options off by default: joint refinement of the centre (``refine_centre``;
the parametric baselines turn it on, as "f + centre"), and a robust loss for
outlier curves (``robust``: per-curve Cauchy weights by iteratively
reweighted least squares on each curve's RMS residual).

In the paper's vector form ``r`` is divided by the circle radius R and ``phi``
by 2 pi (``theta = sum kt_i (r/R)^i``, ``phi'/2pi = sum ct_i (phi/2pi)^i``
with ``sum ct_i = 1``, which is eq. 11); the parameters are also reported in
the paper's units (``k_i = kt_i / R^i`` rad/px^i, ``c_i = ct_i (2 pi)^(1-i)``).

The residuals are those of unprojected rays (each point's ray by the model's
own formula, :meth:`LensModel.rays`); their Jacobian is by finite
differences (``least_squares``' 2-point scheme): the poles, the Manhattan
rotation and the rim pin all depend on the rays, so an analytic Jacobian
needs, beyond the models' ``unproject_jacobian`` (d ray / d params by
implicit differentiation of ``project``), the derivative of each curve's
pole (an eigenvector of its scatter) and of the constrained poles; that
chain is not written yet.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from core.errors import UsageError
from core.geometry import (
    ARCMIN,
    align_signs,
    family_labels,
    nearest_rotation,
    orthogonality_residuals,
    per_curve_rms,
    point_residuals,
    poles_through,
    rms_arcmin,
    scatter,
    smallest_eigvec,
    vanishing_directions,
)
from core.lens import MODELS, LensSpecError
from solvers.objective import Packed

TWO_PI = 2.0 * math.pi
#: the refined centre stays within this fraction of the circle radius of the circle's centre
CENTRE_BOUND = 0.25


# -- families ----------------------------------------------------------------

def family_class(family):
    """The zoo class of a fit family (any registered model name); UsageError otherwise.

    The class declares everything the fit needs: its vector form
    (``to_vector``/``from_vector``, scaled by the circle radius R, and
    ``vector_bounds``) and its start (``initial``).
    """
    if family not in MODELS:
        raise UsageError(f"unknown lens family {family!r}; valid: {', '.join(MODELS)}")
    return MODELS[family]


def start_vector(cls, image_size, circle, theta):
    """The family's start (its :meth:`initial` through ``circle`` at field angle ``theta``) as a vector."""
    return cls.initial(image_size, circle, theta).to_vector(circle[2])


def vector_bounds(cls, nm, nc=0, nq=0):
    """Bounds of the fit's vector ``[model (nm), centre (nc), rotation (nq)]``, or None when there are none."""
    flo, fhi = cls.vector_bounds(nm)
    if not (np.any(np.isfinite(flo)) or np.any(np.isfinite(fhi)) or nc):
        return None
    return (np.concatenate([flo, [-CENTRE_BOUND] * nc, [-np.inf] * nq]),
            np.concatenate([fhi, [CENTRE_BOUND] * nc, [np.inf] * nq]))


# -- input checks ------------------------------------------------------------

def check_curves(curves, centre, min_curves=3, min_points=5, radial_tol_px=0.5):
    """Indices of usable curves; UsageError for input no solver can use.

    A curve is usable with at least ``min_points`` points.  A curve whose
    points all lie within ``radial_tol_px`` of one line through the centre is
    the image of a line through the optical axis, which every radial model
    maps to a great circle: it carries no information.
    """
    usable = [i for i, c in enumerate(curves.curves) if len(c) >= min_points and np.all(np.isfinite(c))]
    if len(usable) < min_curves:
        raise UsageError(f"need at least {min_curves} curves with >= {min_points} points, got {len(usable)}")
    cx, cy = centre
    off = []
    for i in usable:
        q = curves.curves[i] - (cx, cy)
        s = np.linalg.svd(q / math.sqrt(len(q)), compute_uv=False)
        off.append(s[-1])
    if max(off) < radial_tol_px:
        raise UsageError("all curves pass through the image centre (radial lines carry no lens information)")
    return usable


# -- the fit ----------------------------------------------------------------

@dataclass
class FitResult:
    """A fitted zoo lens (None if no valid lens could be built) and diagnostics."""

    lens: object
    diagnostics: dict = field(default_factory=dict)


def _circle_of(curves):
    w, h = curves.image_size
    if curves.circle is not None:
        cx, cy, R = (float(v) for v in curves.circle)
        return cx, cy, R, "curves.circle"
    return (w - 1) / 2.0, (h - 1) / 2.0, 0.5 * min(w, h), "image centre and half the shorter side (no circle given)"


def _rim_points(cx, cy, R, n=16):
    a = np.linspace(0, TWO_PI, n, endpoint=False) + 0.1
    return cx + R * np.cos(a), cy + R * np.sin(a)


def build_lens(model, image_size, pp, params, rim_theta_max):
    """The validated zoo lens with ``fov = 2 * rim_theta_max`` (shrunk until valid).

    Returns ``(lens or None, reason or "")``.
    """
    cls = family_class(model)
    fov = min(2 * math.degrees(rim_theta_max) * (1 + 1e-9), cls.max_fov_deg)
    last = ""
    for s in (1.0, 0.999, 0.995, 0.99, 0.98, 0.96, 0.93, 0.9, 0.85, 0.8, 0.7, 0.6, 0.5):
        try:
            return cls(image_size, pp, fov * s, params), ("" if s == 1.0 else
                                                          f"valid only to fov {fov * s:.2f} deg: {last}")
        except LensSpecError as e:
            last = str(e)
    return None, f"no valid lens from the fitted parameters: {last}"


def fit_curves(curves, family="paper_poly", *, manhattan=False, fov_deg=None, refine_centre=False, robust=False,
               nominal_fov_deg=185.0, manhattan_mode="constrained", manhattan_weight=1.0, fov_weight=1.0,
               max_points_per_curve=None, x0=None, max_nfev=400, robust_rounds=4, robust_scale=3.0,
               tol=1e-12) -> FitResult:
    """Fit a lens family to the curves by the great-circle objective.

    Parameters
    ----------
    curves : CurveSet
        Images of straight lines (pixels) with family labels and the circle.
    family : str
        A zoo model name (``core.lens.MODELS``).
    manhattan : bool
        Require the vanishing directions of the three largest families of
        parallel lines (labels >= 0, >= 2 curves each) to be mutually
        orthogonal.
    manhattan_mode : {"constrained", "penalty"}
        ``"constrained"`` (default): the three directions are the columns of
        a rotation Q fitted with the lens, and every curve of those families
        gets the best great circle *through* its family's direction (the
        constraint holds exactly; no weight).  ``"penalty"``: free poles,
        vanishing directions as the smallest eigenvectors of the families'
        pole scatters, and ``manhattan_weight * sqrt(N) * asin(v_a . v_b)``
        added as residuals.
    fov_deg : float or None
        Pin theta at the image circle to ``fov_deg / 2`` (16 rim points,
        weight ``fov_weight * sqrt(N / 16)`` each).
    refine_centre : bool
        Fit the principal point jointly (else it is the circle's centre).
    robust : bool
        Cauchy weights per curve (IRLS on per-curve RMS, scale
        ``robust_scale`` x the median curve RMS), ``robust_rounds`` rounds.
    nominal_fov_deg : float
        Field of view of the equidistant start.
    max_points_per_curve : int or None
        Keep at most this many points per curve (evenly spaced).
    x0 : sequence or None
        Start vector of the model part (the family's vector form, ``to_vector(R)``).

    Returns
    -------
    FitResult
    """
    t_start = time.perf_counter()
    cls = family_class(family)
    if manhattan_mode not in ("constrained", "penalty"):
        raise UsageError(f"manhattan_mode must be 'constrained' or 'penalty', got {manhattan_mode!r}")
    cx0, cy0, R, circle_src = _circle_of(curves)
    usable = check_curves(curves, (cx0, cy0))
    cs = curves.subset(usable)
    labels = family_labels(cs.families)
    if manhattan and len(labels) < 3:
        raise UsageError(f"the Manhattan term needs >= 3 line families with >= 2 curves each, got {len(labels)}")
    if manhattan:  # the three largest families are the room's axes
        counts = {l: int(np.count_nonzero(cs.families == l)) for l in labels}
        labels = sorted(sorted(labels, key=lambda l: -counts[l])[:3])
    pk = Packed.from_curves(cs, max_points_per_curve)
    N = len(pk.u)
    theta_nom = math.radians(nominal_fov_deg) / 2
    xm = np.asarray(start_vector(cls, cs.image_size, (cx0, cy0, R), theta_nom) if x0 is None else x0, float)
    nm = len(xm)
    nc = 2 if refine_centre else 0
    hard = manhattan and manhattan_mode == "constrained"
    nq = 3 if hard else 0
    x_init = np.concatenate([xm, np.zeros(nc + nq)])
    bounds = vector_bounds(cls, nm, nc, nq)
    if bounds is not None:
        lo, hi = bounds
        eps = np.where(np.isfinite(lo), 1e-9 * np.maximum(1, np.abs(np.where(np.isfinite(lo), lo, 0))), 0)
        x_init = np.clip(x_init, lo + eps, hi)
    else:
        bounds = (-np.inf, np.inf)
    rim_u, rim_v = _rim_points(cx0, cy0, R)
    fam_col = np.full(pk.n_curves, -1)
    for k, l in enumerate(labels if manhattan else []):
        fam_col[pk.families == l] = k
    in_m = fam_col >= 0
    state = {"poles": None, "vd": None, "w": np.ones(pk.n_curves), "Q0": np.eye(3)}

    def model_of(x):
        pp = (cx0 + R * x[nm], cy0 + R * x[nm + 1]) if refine_centre else (cx0, cy0)
        return cls.from_vector(x[:nm], cs.image_size, pp, R)

    def rotation_of(x):
        return state["Q0"] @ Rotation.from_rotvec(x[nm + nc:nm + nc + 3]).as_matrix()

    def terms(x):
        m = model_of(x)
        rays, ok = m.rays(pk.u, pk.v)
        w = state["w"]
        S = scatter(rays * np.sqrt(w[pk.idx])[:, None], pk.idx, pk.n_curves)
        poles = smallest_eigvec(S)
        out = {"m": m, "rays": rays, "ok": ok}
        if hard:
            Q = rotation_of(x)
            poles[in_m] = poles_through(S[in_m], Q.T[fam_col[in_m]])
            out["vd"] = Q.T.copy()
            out["orth"] = np.zeros(3)
        poles = align_signs(poles, state["poles"])
        out["poles"] = poles
        out["res"] = point_residuals(rays, poles, pk.idx)
        if manhattan and not hard:
            vd = vanishing_directions(poles * np.sqrt(w)[:, None], pk.families, labels, state["vd"])
            out["vd"] = vd
            out["orth"] = orthogonality_residuals(vd)
        if fov_deg is not None:
            rr, _ = m.rays(rim_u, rim_v)
            out["rim"] = np.arctan2(np.hypot(rr[:, 0], rr[:, 1]), rr[:, 2]) - math.radians(fov_deg) / 2
        return out

    def fun(x):
        t = terms(x)
        parts = [t["res"] * np.sqrt(state["w"][pk.idx])]
        if manhattan and not hard:
            parts.append(manhattan_weight * math.sqrt(N) * t["orth"])
        if fov_deg is not None:
            parts.append(fov_weight * math.sqrt(N / len(rim_u)) * t["rim"])
        return np.concatenate(parts)

    def solve(x):
        if hard:
            x = x.copy()
            if state.get("q_set"):  # keep the rotation reached so far
                state["Q0"] = rotation_of(x)
            else:  # start at the orthogonalised free vanishing directions of the start lens
                rays, _ = model_of(x).rays(pk.u, pk.v)
                S = scatter(rays * np.sqrt(state["w"][pk.idx])[:, None], pk.idx, pk.n_curves)
                vd = vanishing_directions(smallest_eigvec(S) * np.sqrt(state["w"])[:, None], pk.families, labels)
                state["Q0"] = nearest_rotation(vd.T)
                state["q_set"] = True
            x[nm + nc:] = 0.0
        state["poles"] = None
        t = terms(x)  # fix the sign references at the start point
        state["poles"] = t["poles"]
        state["vd"] = t.get("vd")
        return least_squares(fun, x, method="trf", x_scale="jac", ftol=tol, xtol=tol, gtol=tol,
                             max_nfev=max_nfev, bounds=bounds)

    sol = solve(x_init)
    nfev, njev = sol.nfev, (sol.njev or 0)
    rejected, rounds = [], 0
    if robust:
        for rounds in range(1, robust_rounds + 1):
            t = terms(sol.x)
            crms = per_curve_rms(t["res"], pk.idx, pk.n_curves)
            s = robust_scale * max(float(np.median(crms)), 1e-12)
            state["w"] = 1.0 / (1.0 + (crms / s) ** 2)
            sol = solve(sol.x)
            nfev += sol.nfev
            njev += sol.njev or 0
        rejected = [int(usable[i]) for i in np.nonzero(state["w"] < 0.1)[0]]
    t = terms(sol.x)
    m = t["m"]
    params = cls.params_from_vector(sol.x[:nm], R)
    pp = m.principal_point
    # field of view of the fitted lens: the largest theta it reaches on the circle
    ru, rv = _rim_points(cx0, cy0, R, 360)
    rr, rok = m.rays(ru, rv)
    rim_theta = np.arctan2(np.hypot(rr[:, 0], rr[:, 1]), rr[:, 2])
    rim_theta_max = float(np.max(rim_theta[rok])) if np.any(rok) else theta_nom
    lens, lens_reason = build_lens(family, cs.image_size, pp, params, rim_theta_max)
    rim_mean_deg = float(math.degrees(np.mean(rim_theta[rok]))) if np.any(rok) else float("nan")
    collapse = ""
    if not (0.5 * math.degrees(theta_nom) <= rim_mean_deg <= 1.5 * math.degrees(theta_nom)):
        collapse = (f"degenerate minimum: the image circle maps to theta = {rim_mean_deg:.1f} deg "
                    f"(nominal {math.degrees(theta_nom):.1f})")
    converged = bool(sol.status > 0) and lens is not None and not lens_reason and not collapse
    reason = "" if converged else "; ".join(r for r in (
        "" if sol.status > 0 else f"least_squares: {sol.message}", lens_reason, collapse) if r)
    diag = {
        "family": family, "manhattan": bool(manhattan), "manhattan_mode": manhattan_mode if manhattan else None,
        "fov_deg_pinned": fov_deg, "refine_centre": bool(refine_centre),
        "robust": bool(robust), "residual_rms_arcmin": rms_arcmin(t["res"]),
        "iterations": int(njev if njev else nfev), "nfev": int(nfev), "time_s": time.perf_counter() - t_start,
        "converged": converged, "reason": reason, "optimizer_message": sol.message,
        "cost": float(sol.cost), "n_curves": pk.n_curves, "n_points": N, "curves_used": [int(i) for i in usable],
        "invalid_point_frac": float(np.mean(~t["ok"])) if N else 0.0,
        "circle": [cx0, cy0, R], "circle_source": circle_src, "principal_point": [float(pp[0]), float(pp[1])],
        "rim_theta_deg": rim_mean_deg,
        "params": params, "x": sol.x.tolist(), "families_used": labels,
    }
    if manhattan:
        diag["orthogonality_arcmin"] = (np.abs(t["orth"]) * ARCMIN).tolist()
        diag["vanishing_directions"] = t["vd"].tolist()
        # the same with every curve's own pole (no constraint): how orthogonal the data say they are
        free = smallest_eigvec(scatter(t["rays"] * np.sqrt(state["w"][pk.idx])[:, None], pk.idx, pk.n_curves))
        vfree = vanishing_directions(free * np.sqrt(state["w"])[:, None], pk.families, labels)
        diag["free_orthogonality_arcmin"] = (np.abs(orthogonality_residuals(vfree)) * ARCMIN).tolist()
    if robust:
        diag["robust_rounds"] = rounds
        diag["curve_weights"] = state["w"].tolist()
        diag["rejected_curves"] = rejected
    if lens is not None and hasattr(lens, "paper_params"):  # the paper's units beside the normalised ones
        diag["params"] = lens.paper_params(R)
    diag["x_cov"] = parameter_covariance(sol.jac, sol.fun).tolist()
    diag["x_layout"] = {"model": nm, "centre": nc, "rotation": nq}
    return FitResult(lens, diag)


def parameter_covariance(jac, residuals, rel_floor=1e-12):
    """Covariance of the fitted vector: ``s^2 (J^T J)^-1`` with ``s^2`` the residual variance.

    A direction the data leave (almost) free keeps a huge variance: ``J^T J``
    is regularised by ``rel_floor`` times its largest eigenvalue rather than
    pseudo-inverted, which would report a free direction as exact.  The
    residuals are treated as independent, so this is the statistical part
    of the uncertainty only.
    """
    J = np.asarray(jac, float)
    r = np.asarray(residuals, float)
    n, p = J.shape
    s2 = float(r @ r) / max(n - p, 1)
    A = J.T @ J
    w, V = np.linalg.eigh(A)
    w = np.maximum(w, rel_floor * max(float(w[-1]), 1e-300))
    return s2 * (V / w) @ V.T
