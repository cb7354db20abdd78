"""Fitting a lens model to the images of straight lines (the great-circle fit).

One fitter serves the paper's solver, its well-posed extension and the
parametric baselines: a *family* (:class:`Family`) says how a dimensionless
parameter vector maps to a zoo lens; :func:`fit_curves` minimises, with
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

Internally the paper's ``r`` is divided by the circle radius R and ``phi`` by
2 pi (``theta = sum kt_i (r/R)^i``, ``phi'/2pi = sum ct_i (phi/2pi)^i`` with
``sum ct_i = 1``, which is eq. 11); the parameters are also reported in the
paper's units (``k_i = kt_i / R^i`` rad/px^i, ``c_i = ct_i (2 pi)^(1-i)``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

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
from core.lens import MODELS, LensSpecError, NumpyOps
from solvers.objective import Packed

TWO_PI = 2.0 * math.pi
#: the refined centre stays within this fraction of the circle radius of the circle's centre
CENTRE_BOUND = 0.25


# -- families ----------------------------------------------------------------

@dataclass(frozen=True)
class Family:
    """How a dimensionless vector ``x`` maps to the parameters of a zoo model.

    Attributes
    ----------
    model : str
        Zoo model name (``core.lens.MODELS``).
    init : callable(R, theta_nom) -> x0
        Start vector from the circle radius and a nominal half field of view.
    decode : callable(x, R) -> dict
        Model parameters (model units) from the vector.
    lower, upper : callable(n) -> bounds, or None
    """

    model: str
    init: Callable
    decode: Callable
    lower: tuple | None = None
    upper: tuple | None = None


def _classical_init(model):
    def init(R, t):
        if model == "equidistant":
            f = R / t
        elif model == "equisolid":
            f = R / (2 * math.sin(t / 2))
        elif model == "stereographic":
            f = R / (2 * math.tan(t / 2))
        else:  # orthographic
            f = R / math.sin(min(t, math.pi / 2))
        return [f / R]
    return init


def _paper_decode(x, R):
    kt, ct = x[:5], x[5:9]
    p = {f"k{i + 1}": float(kt[i] / R ** (i + 1)) for i in range(5)}
    p.update({f"c{i + 1}": float(ct[i] * TWO_PI ** (-i)) for i in range(4)})
    return p


FAMILIES = {
    **{m: Family(m, _classical_init(m), lambda x, R: {"f": float(x[0] * R)}, (1e-3,), (np.inf,))
       for m in ("equidistant", "equisolid", "stereographic", "orthographic")},
    "kannala_brandt": Family(
        "kannala_brandt", lambda R, t: [1 / t, 1 / t, 0.0, 0.0, 0.0, 0.0],
        lambda x, R: {"fx": float(x[0] * R), "fy": float(x[1] * R), "k1": float(x[2]), "k2": float(x[3]),
                      "k3": float(x[4]), "k4": float(x[5])},
        (1e-3, 1e-3, -np.inf, -np.inf, -np.inf, -np.inf), (np.inf,) * 6),
    "ucm": Family(
        "ucm", lambda R, t: [(math.cos(t) + 1) / math.sin(t)] * 2 + [1.0],
        lambda x, R: {"fx": float(x[0] * R), "fy": float(x[1] * R), "xi": float(x[2])},
        (1e-3, 1e-3, 0.0), (np.inf, np.inf, np.inf)),
    "double_sphere": Family(
        "double_sphere", lambda R, t: [0.5 * (1 + math.cos(t)) / math.sin(t)] * 2 + [0.0, 0.5],
        lambda x, R: {"fx": float(x[0] * R), "fy": float(x[1] * R), "xi": float(x[2]), "alpha": float(x[3])},
        (1e-3, 1e-3, -1.0, 0.0), (np.inf, np.inf, 1.0, 1.0)),
    "paper_poly": Family(
        "paper_poly", lambda R, t: [t, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], _paper_decode),
}


def paper_params(lens_model, R):
    """The paper's parameters of a ``paper_poly`` lens in both unit systems.

    Returns ``{"k1".."k5", "c1".."c5"}`` in the paper's units (``k_i`` in
    rad/px^i, ``r`` in pixels) and ``{"kt1".., "ct1"..}`` normalised (``r/R``,
    ``phi/2pi``).
    """
    p = dict(lens_model.params)
    p["c5"] = lens_model.c5
    out = {k: float(p[k]) for k in ("k1", "k2", "k3", "k4", "k5", "c1", "c2", "c3", "c4", "c5")}
    out.update({f"kt{i}": float(p[f"k{i}"] * R ** i) for i in range(1, 6)})
    out.update({f"ct{i}": float(p[f"c{i}"] * TWO_PI ** (i - 1)) for i in range(1, 6)})
    return out


def raw_model(model, image_size, principal_point, params):
    """A zoo model instance *without* validation, for evaluation inside the fit.

    The fit visits parameter vectors a validated constructor would reject
    (non-monotonic on the way); the formula (``_unproject_xp``) is the zoo's
    own, so the fitted lens is exactly the model that was optimised.
    """
    cls = MODELS[model]
    m = cls.__new__(cls)
    m.image_size = tuple(image_size)
    m.principal_point = (float(principal_point[0]), float(principal_point[1]))
    m.fov_deg = 360.0
    m.params = dict(params)
    for k, v in params.items():
        setattr(m, k, v)
    if model == "kannala_brandt":
        m._td_max = np.inf
    if model == "paper_poly":
        m.r_max = np.inf
    return m


def raw_rays(m, u, v):
    """Unit rays of pixels ``(u, v)`` by a (raw) model's formula, and its domain mask."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        x, y, z, ok = m._unproject_xp(NumpyOps, u, v)
        d = np.stack([x, y, z], 1)
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
    ok = np.asarray(ok, bool) & np.all(np.isfinite(d), axis=1)
    return np.where(np.isfinite(d), d, 0.0), ok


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
    cls = MODELS[model]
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
        A key of :data:`FAMILIES` (a zoo model name).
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
        Start vector of the model part (dimensionless, as the family's ``init``).

    Returns
    -------
    FitResult
    """
    t_start = time.perf_counter()
    if family not in FAMILIES:
        raise UsageError(f"unknown lens family {family!r}; valid: {', '.join(FAMILIES)}")
    if manhattan_mode not in ("constrained", "penalty"):
        raise UsageError(f"manhattan_mode must be 'constrained' or 'penalty', got {manhattan_mode!r}")
    fam = FAMILIES[family]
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
    xm = np.asarray(fam.init(R, theta_nom) if x0 is None else x0, float)
    nm = len(xm)
    nc = 2 if refine_centre else 0
    hard = manhattan and manhattan_mode == "constrained"
    nq = 3 if hard else 0
    x_init = np.concatenate([xm, np.zeros(nc + nq)])
    if fam.lower is not None or refine_centre:
        flo = fam.lower if fam.lower is not None else (-np.inf,) * nm
        fhi = fam.upper if fam.upper is not None else (np.inf,) * nm
        lo = np.concatenate([flo, [-CENTRE_BOUND] * nc, [-np.inf] * nq])
        hi = np.concatenate([fhi, [CENTRE_BOUND] * nc, [np.inf] * nq])
        eps = np.where(np.isfinite(lo), 1e-9 * np.maximum(1, np.abs(np.where(np.isfinite(lo), lo, 0))), 0)
        x_init = np.clip(x_init, lo + eps, hi)
        bounds = (lo, hi)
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
        return raw_model(fam.model, cs.image_size, pp, fam.decode(x[:nm], R))

    def rotation_of(x):
        return state["Q0"] @ Rotation.from_rotvec(x[nm + nc:nm + nc + 3]).as_matrix()

    def terms(x):
        m = model_of(x)
        rays, ok = raw_rays(m, pk.u, pk.v)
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
            rr, _ = raw_rays(m, rim_u, rim_v)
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
                rays, _ = raw_rays(model_of(x), pk.u, pk.v)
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
    params = fam.decode(sol.x[:nm], R)
    pp = m.principal_point
    # field of view of the fitted lens: the largest theta it reaches on the circle
    ru, rv = _rim_points(cx0, cy0, R, 360)
    rr, rok = raw_rays(m, ru, rv)
    rim_theta = np.arctan2(np.hypot(rr[:, 0], rr[:, 1]), rr[:, 2])
    rim_theta_max = float(np.max(rim_theta[rok])) if np.any(rok) else theta_nom
    lens, lens_reason = build_lens(fam.model, cs.image_size, pp, params, rim_theta_max)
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
    if family == "paper_poly" and lens is not None:
        diag["params"] = paper_params(lens, R)
    return FitResult(lens, diag)
