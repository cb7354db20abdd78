"""Fitting a lens model to the images of straight lines (the great-circle fit).

One fitter serves the paper's solver, its well-posed extension and the
parametric baselines: a *family* is a zoo model class, which declares how a
dimensionless parameter vector maps to a lens (``to_vector``/``from_vector``
scaled by the circle radius, ``vector_bounds``, the start ``initial``); :func:`fit_curves` minimises, with
``scipy.optimize.least_squares``,

* the paper's objective: every point's spherical distance to its curve's
  great circle (pole = smallest eigenvector of the curve's scatter), by
  divided, in the well-posed fits (``manhattan=True``, by default), by the
  angle one pixel subtends across the curve (``residual="pixel"``,
  :func:`solvers.objective.pixel_scale`): a common scaling of the field
  angles leaves it unchanged, where the paper's radians (``residual="angle"``,
  the default of the paper's own solvers) reward shrinking the field,
* plus, optionally (``manhattan=True``), structure constraints checked
  before they are used: rim arcs are left out (:func:`rim_arcs`); families of
  one image whose free vanishing directions coincide within
  :data:`~solvers.objective.MERGE_TOL_DEG` at the fitted lens are merged;
  orthogonality is imposed only between families whose free directions are
  orthogonal within ``max(ORTH_TOL_DEG, 3 sigma)`` at the solution (a
  Manhattan triple, an Atlanta world: one vertical, several horizontals, or
  one plane's pair; :class:`~solvers.objective.Structure`).  The start
  grows from the near-orthogonal pair of the largest families at a nominal
  lens (loose tolerance), then fit -> free directions -> the pairs within
  tolerance -> refit, until the chosen set is stable (a pair dropped twice
  is not tried again).  Each structure's directions are built from a
  rotation (and one angle per extra Atlanta horizontal) fitted with the lens,
  and every curve of those families gets the best great circle *through*
  its family's direction, so the constraints hold exactly
  (``manhattan_mode="constrained"``); ``"penalty"`` keeps free poles and adds
  ``manhattan_weight * sqrt(N points) * asin(v_a . v_b)`` per chosen pair.
  Families in no structure still count for straightness.  The diagnostics
  list the structures, constraints (with their free angles), merged,
  dropped and unconstrained families, and every round,
* plus, optionally, a rim pin: ``theta`` at the image circle equal to half a
  known field of view, weighted by ``fov_weight * sqrt(N / 16)`` per rim point.

Several images of one camera (:meth:`CurveSet.concat`, ``groups``): one lens
is fitted to all curves; structures are chosen per image and every image has
its own rotations.  Multi-start: with the final structures the fit is also
started from other nominal fields of view (:data:`MULTISTART_FOVS_DEG`) and
the lowest objective is kept (``diagnostics["multistart"]``).

Options off by default: joint refinement of the centre (``refine_centre``;
the parametric baselines turn it on, as "f + centre"), and a robust loss for
outlier curves (``robust``: per-curve Cauchy weights by iteratively
reweighted least squares on each curve's RMS residual).

In the paper's vector form ``r`` is divided by the circle radius R and ``phi``
by 2 pi (``theta = sum kt_i (r/R)^i``, ``phi'/2pi = sum ct_i (phi/2pi)^i``
with ``sum ct_i = 1``, which is eq. 11); the parameters are also reported in
the paper's units (``k_i = kt_i / R^i`` rad/px^i, ``c_i = ct_i (2 pi)^(1-i)``).

The residuals are those of unprojected rays (each point's ray by the model's
own formula, :meth:`LensModel.rays`).  Their Jacobian is exact, in forward
mode through every term (:meth:`_Problem.fun_jac`, the building blocks in
:mod:`solvers.jacobian`): the rays' tangents, each pole's by eigenvector
perturbation, the constrained poles' and the structures' rotations', the
pixel scale's, the penalty's and the rim pin's; the boards' rows with each
pose eliminated (Kaufman's variable-projection form: exact gradient).  SciPy
sees it compressed to ``len(x) + 1`` rows (:func:`compress`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from core.errors import UsageError
from core.geometry import (
    ARCMIN,
    family_labels,
    per_curve_rms,
    point_residuals,
    poles_through,
    rms_arcmin,
    scatter,
)
from core.lens import MODELS, LensModel, LensSpecError
from solvers.grid import board_residuals, board_terms
from solvers.jacobian import (
    asin_dot_tangent,
    eigvec_tangent,
    poles_through_tangent,
    ray_tangents,
    rotvec_derivatives,
    scatter_tangent,
    theta_tangent,
)
from solvers.objective import (
    MERGE_TOL_DEG,
    ORTH_CAP_DEG,
    ORTH_TOL_DEG,
    SCALE_STEP_PX,
    START_TOL_DEG,
    Packed,
    choose_structures,
    family_directions,
    orthogonal_pairs,
    pair_angles,
    run_correlation,
    scale_across,
    structure_directions,
    structure_frame,
)

TWO_PI = 2.0 * math.pi
#: the refined centre stays within this fraction of the circle radius of the circle's centre
CENTRE_BOUND = 0.25


# -- families ----------------------------------------------------------------

def family_class(family):
    """The zoo class of a fit family (any registered model name, or a :class:`LensModel`
    subclass itself, such as an export format's family); UsageError otherwise.

    The class declares everything the fit needs: its vector form
    (``to_vector``/``from_vector``, scaled by the circle radius R, and
    ``vector_bounds``) and its start (``initial``).
    """
    if isinstance(family, type) and issubclass(family, LensModel):
        return family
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

#: a rim arc lies within this fraction of R of the image circle: the soft rim ramp (vignetting
#: darkens the last 5-10 % of the radius, and an edge mask narrower than the ramp lets its arcs
#: through) and the circle's own error
RIM_BAND_FRAC = 0.1
#: ... and its distance from the centre changes by less than this fraction of its length: a rim
#: whose centre is off by ``d`` from the circle's changes its radius by at most ``d / R`` per pixel
#: along it; the circle is taken to be right within 5 % of R.  The image of a straight line near
#: the 90 deg field angle (a horizon with the camera pitched by p) is locally an arc about a centre
#: off by about ``p`` rad times R: lines within about 3 deg of a horizon are lost with the rim
#: (measured: a box room's horizons at 10 deg pitch change their radius by 0.06-0.08 px per px)
RIM_SLOPE = 0.05
#: ... plus this (px): extraction noise is sub-pixel
RIM_FLAT_PX = 1.5


def rim_arcs(curves, circle, band_frac=RIM_BAND_FRAC, slope=RIM_SLOPE, flat_px=RIM_FLAT_PX):
    """Curves that are arcs of the rim (a circle about the centre near the circle radius), not lines.

    Such a curve keeps an almost constant distance from the centre, near
    the circle radius; every radial lens maps it to a small circle about
    the axis, which a flexible model makes a great circle by putting
    theta = 90 deg there.  The test: the median distance of its points from
    the circle's centre is within ``band_frac R`` of ``R`` and their distances
    spread (5th to 95th percentile) by at most ``flat_px + slope * length``.
    A straight line's image passes it only where it runs within about
    ``atan(slope)`` (3 deg) of tangent to the circles about the centre all
    along: a horizon near the 90 deg field angle, which only pins
    theta = 90 deg at one radius and cannot be told from the rim.

    Parameters
    ----------
    curves : CurveSet
    circle : (cx, cy, R)

    Returns
    -------
    list of (index, reason)
    """
    cx, cy, R = circle
    out = []
    for i, c in enumerate(curves.curves):
        if len(c) < 3 or not np.all(np.isfinite(c)):
            continue
        r = np.hypot(c[:, 0] - cx, c[:, 1] - cy)
        length = float(np.sum(np.hypot(*np.diff(c, axis=0).T)))
        p5, med, p95 = np.percentile(r, [5, 50, 95])
        if abs(med - R) <= band_frac * R and p95 - p5 <= flat_px + slope * length:
            why = f"rim arc: radius {med:.1f} px (R {R:.1f}) varies {p95 - p5:.2f} px over {length:.0f} px"
            out.append((i, why))
    return out


def check_curves(curves, centre, min_curves=3, min_points=5, radial_tol_px=0.5, exclude=()):
    """Indices of usable curves; UsageError for input no solver can use.

    A curve is usable with at least ``min_points`` points (and not in
    ``exclude``).  A curve whose points all lie within ``radial_tol_px`` of
    one line through the centre is the image of a line through the optical
    axis, which every radial model maps to a great circle: it carries no
    information.
    """
    skip = set(exclude)
    usable = [i for i, c in enumerate(curves.curves)
              if i not in skip and len(c) >= min_points and np.all(np.isfinite(c))]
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


def usable_curves(curves, reject_rim=True):
    """The curves a fit uses: rim arcs left out (:func:`rim_arcs`, when the curves carry a circle and
    ``reject_rim``), then :func:`check_curves` about the circle's centre (the image centre without one).

    Returns ``(usable indices, rim)``, ``rim`` as :func:`rim_arcs` gives it; UsageError as
    :func:`check_curves` raises it.
    """
    cx0, cy0, R, _ = _circle_of(curves)
    rim = rim_arcs(curves, (cx0, cy0, R)) if reject_rim and curves.circle is not None else []
    return check_curves(curves, (cx0, cy0), exclude=[i for i, _ in rim]), rim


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


def _family_keys(cs):
    """Internal family labels 0..K-1, one per (image, family) pair, and each one's ``(group, label)``."""
    key = -np.ones(len(cs), int)
    names = []
    seen = {}
    for i, (g, f) in enumerate(zip(cs.groups.tolist(), cs.families.tolist())):
        if f < 0:
            continue
        if (g, f) not in seen:
            seen[(g, f)] = len(names)
            names.append((int(g), int(f)))
        key[i] = seen[(g, f)]
    return key, names


def _seed_pairs(pairs, labels, fam, fam_group):
    """The start's structure: per image, the near-orthogonal pair of the largest families, plus a
    family near-orthogonal to both (a triple), if any.

    At the start lens angles are uncertain by degrees, so the start grows from
    the one pair most likely true (most curves in its smaller family), not
    from every pair within the loose tolerance; the rounds at fitted lenses
    add the others.  With no near-orthogonal pair at all the three largest
    families are tried (the former rule), to be checked at the solution.
    """
    cnt = {lab: int(np.count_nonzero(fam == lab)) for lab in labels}
    out = set()
    for g in sorted({int(fam_group[lab]) for lab in labels}):
        mine = [p for p in pairs if fam_group[p[0]] == g]
        if not mine:
            top = sorted([lab for lab in labels if fam_group[lab] == g], key=lambda lab: -cnt[lab])[:3]
            out |= {(a, b) for a in top for b in top if a < b}
            continue
        a, b = max(mine, key=lambda p: (min(cnt[p[0]], cnt[p[1]]), max(cnt[p[0]], cnt[p[1]])))
        out.add((a, b))
        third = [c for c in labels if c not in (a, b) and tuple(sorted((a, c))) in pairs
                 and tuple(sorted((b, c))) in pairs]
        if third:
            c = max(third, key=lambda c: cnt[c])
            out |= {tuple(sorted((a, c))), tuple(sorted((b, c)))}
    return out


class _Problem:
    """The least-squares problem of one fit: the lens, the centre and the structures' rotations."""

    def __init__(self, cls, pk, image_size, circle, nm, o, coarse=None):
        self.cls, self.image_size = cls, image_size
        self.full, self.coarse = pk, coarse
        self.cx0, self.cy0, self.R = circle
        self.nm, self.nc = nm, (2 if o.refine_centre else 0)
        self.residual, self.fov_deg, self.fov_weight = o.residual, o.fov_deg, o.fov_weight
        self.mode, self.mweight = o.manhattan_mode, o.manhattan_weight
        boards, grid_weight = o.boards, o.grid_weight
        self.rim_u, self.rim_v = _rim_points(self.cx0, self.cy0, self.R)
        self.w = np.ones(pk.n_curves)
        self.fam = pk.families.copy()
        self.structures, self.pairs = [], []
        self.frames, self.alpha0 = [], []
        self.ref_poles, self.ref_vd = None, None
        self.s0 = 1.0
        self.boards, self.grid_weight = list(boards or ()), float(grid_weight)
        self._grid_key, self._grid, self._poses = None, None, {}
        self.use(coarse=False)

    def use(self, coarse):
        """Fit on the subsample of each curve's points (``coarse``, where there is one) or on all of them.

        A subsampled point stands for ``n_full / n_coarse`` of its curve's points (its weight is the root of
        that), so both problems have the same objective up to the subsampling of each curve.
        """
        pk = self.coarse if coarse and self.coarse is not None else self.full
        counts = np.bincount(pk.idx, minlength=pk.n_curves)
        full = np.bincount(self.full.idx, minlength=pk.n_curves)
        self.pk = pk
        self._starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self._point_w = np.sqrt(full / np.maximum(counts, 1))[pk.idx]

    # -- parameters
    def model_of(self, x):
        pp = (self.cx0 + self.R * x[self.nm], self.cy0 + self.R * x[self.nm + 1]) if self.nc else (self.cx0, self.cy0)
        return self.cls.from_vector(x[:self.nm], self.image_size, pp, self.R)

    @property
    def hard(self):
        return self.mode == "constrained" and bool(self.structures)

    @property
    def nq(self):
        return sum(st.n_params for st in self.structures) if self.hard else 0

    def directions(self, x, tangents=False):
        """``{family: direction}`` of every constrained family at ``x`` (hard mode); with ``tangents``
        also ``{family: d direction / d x (3, len(x))}``."""
        d, dd, off = {}, {}, self.nm + self.nc
        for st, Q0, a0 in zip(self.structures, self.frames, self.alpha0):
            q = x[off:off + st.n_params]
            Q = Q0 @ Rotation.from_rotvec(q[:3]).as_matrix()
            alphas = a0 + q[3:]
            d.update(structure_directions(st, Q, alphas))
            if tangents:
                dQ = np.einsum("ij,kjl->kil", Q0, rotvec_derivatives(q[:3]))  # dQ[i] = d Q / d q_i
                cols = {st.hub: 2, st.partners[0]: 0}
                if st.fixed90 is not None:
                    cols[st.partners[st.fixed90]] = 1
                for f, c in cols.items():
                    dd[f] = np.zeros((3, len(x)))
                    dd[f][:, off:off + 3] = dQ[:, :, c].T
                for k, (j, a) in enumerate(zip(st.free, alphas)):
                    f = st.partners[j]
                    dd[f] = np.zeros((3, len(x)))
                    dd[f][:, off:off + 3] = (math.cos(a) * dQ[:, :, 0] + math.sin(a) * dQ[:, :, 1]).T
                    dd[f][:, off + 3 + k] = -math.sin(a) * Q[:, 0] + math.cos(a) * Q[:, 1]
            off += st.n_params
        return (d, dd) if tangents else d

    def free_analysis(self, x, labels):
        pk = self.full  # every point: the directions' standard errors decide which pairs are orthogonal
        rays, _ = self.model_of(x).rays(pk.u, pk.v)
        return family_directions(rays, pk.idx, pk.n_curves, self.fam, labels)

    def set_structures(self, x, structures, pairs, labels):
        """Use ``structures`` (hard) or ``pairs`` (penalty) from ``x``: rotations start at the free directions."""
        self.structures, self.pairs = list(structures), list(pairs)
        self.frames, self.alpha0 = [], []
        if structures:
            v, _, _ = self.free_analysis(x, labels)
            vv = np.zeros((max(labels) + 1, 3))
            vv[labels] = v
            for st in structures:
                Q, a = structure_frame(st, vv)
                self.frames.append(Q)
                self.alpha0.append(a)
        self.labels = list(labels)

    def n_eliminated(self):
        """Parameters fitted inside :meth:`fun`, not columns of its Jacobian: each curve's pole (2; 1 through its
        structure's direction in hard mode) and each board's pose (6): the residuals' degrees of freedom lose them."""
        con = {f for st in self.structures for f in (st.hub, *st.partners)} if self.hard else set()
        used = np.bincount(self.pk.idx, minlength=self.pk.n_curves) > 0
        return 2 * int(np.count_nonzero(used)) - int(np.count_nonzero(used & np.isin(self.fam, list(con)))) \
            + 6 * len(self.boards)

    # -- residuals
    def terms(self, x, tangents=False):
        """Every term of the objective at ``x`` (a dict); with ``tangents`` also each term's derivative
        by ``x`` (keys ``d_res``, ``d_orth``, ``d_rim``, ``d_grid``: one more trailing axis)."""
        pk = self.pk
        m = self.model_of(x)
        C, N = pk.n_curves, len(pk.u)
        if tangents:  # the rays and their derivatives, of the points, the middle points' neighbours and the
            mid = pk.mid  # rim (where it is pinned: past a member's reach it costs differences) at once
            rim_u, rim_v = (self.rim_u, self.rim_v) if self.fov_deg is not None else ((), ())
            D, every, ok_all = ray_tangents(self.model_of, x, (self.nm, self.nc, self.R),
                                            np.concatenate([pk.u, pk.u[mid] + SCALE_STEP_PX, pk.u[mid], rim_u]),
                                            np.concatenate([pk.v, pk.v[mid], pk.v[mid] + SCALE_STEP_PX, rim_v]),
                                            with_rays=True)
            dR, dRu, dRv, dRim = D[:N], D[N:N + C], D[N + C:N + 2 * C], D[N + 2 * C:]
            rays, ok = every[:N], ok_all[:N]
            near = (every[N:N + C], every[N + C:N + 2 * C], every[N + 2 * C:])
        else:
            rays, ok = m.rays(pk.u, pk.v)
            near = None
        out = {"m": m, "rays": rays, "ok": ok}
        S = scatter(rays * np.sqrt(self.w[pk.idx])[:, None], pk.idx, C)
        wS, VS = np.linalg.eigh(S)
        poles = VS[:, :, 0]
        if tangents:  # the rays depend on the lens's columns alone: the scatters' and free poles' tangents
            k, T = self.nm + self.nc, dR.shape[-1]  # are computed on those and zero on the structures' columns
            dS = _zero_columns(scatter_tangent(rays, dR[..., :k], self.w, self._starts), T)
            dpoles = _zero_columns(eigvec_tangent(wS, VS, dS[..., :k]), T)
        if self.hard:
            d, dd = self.directions(x, True) if tangents else (self.directions(x), None)
            con = np.isin(self.fam, list(d))
            if np.any(con):
                dirs = np.stack([d[f] for f in self.fam[con]])
                if tangents:
                    poles[con], dpoles[con] = poles_through_tangent(S[con], dS[con], dirs,
                                                                    np.stack([dd[f] for f in self.fam[con]]))
                else:
                    poles[con] = poles_through(S[con], dirs)
            out["dirs"] = d
        sign = _signs(poles, self.ref_poles)
        poles = poles * sign[:, None]
        out["poles"] = poles
        res = point_residuals(rays, poles, pk.idx)
        out["res_rad"] = res
        if tangents:
            dpoles = dpoles * sign[:, None, None]
            dres = asin_dot_tangent(rays, poles[pk.idx], dR, dpoles[pk.idx])
        if self.residual == "pixel":
            if near is not None:
                ru, rv = near[:2]
            else:
                ru, _ = m.rays(pk.u[pk.mid] + SCALE_STEP_PX, pk.v[pk.mid])
                rv, _ = m.rays(pk.u[pk.mid], pk.v[pk.mid] + SCALE_STEP_PX)
            if tangents:
                scale, dscale = scale_across(rays[pk.mid], ru, rv, poles, SCALE_STEP_PX,
                                             (dR[pk.mid], dRu, dRv, dpoles))
                dres = dres / scale[pk.idx, None] - (res / scale[pk.idx] ** 2)[:, None] * dscale[pk.idx]
            else:
                scale = scale_across(rays[pk.mid], ru, rv, poles, SCALE_STEP_PX)
            out["scale"] = scale
            res = res / scale[pk.idx]
        out["res"] = res
        if tangents:
            out["d_res"] = dres
        if self.pairs and not self.hard:
            self._penalty_terms(out, poles, dpoles if tangents else None)
        if self.fov_deg is not None:
            rr = near[2] if near is not None else m.rays(self.rim_u, self.rim_v)[0]
            out["rim"] = np.arctan2(np.hypot(rr[:, 0], rr[:, 1]), rr[:, 2]) - math.radians(self.fov_deg) / 2
            if tangents:
                out["d_rim"] = theta_tangent(rr, dRim)
        if self.boards:  # the planar-grid term: each board's pose eliminated (solvers.grid); it depends on
            key = x[:self.nm + self.nc].tobytes()  # the lens alone, not on the structures' rotations
            if tangents:
                g = board_terms(m, self.boards, self.residual == "pixel", self._poses,
                                lambda q: ray_tangents(self.model_of, x, (self.nm, self.nc, self.R), q[:, 0], q[:, 1],
                                                       with_rays=True))
                self._grid_key, self._grid = key, [(r, inv) for r, inv, _ in g]
                out["d_grid"] = [dr for _, _, dr in g]
            elif key != self._grid_key:
                self._grid_key = key
                self._grid = board_residuals(m, self.boards, pixel=self.residual == "pixel", poses=self._poses)
            out["grid"] = self._grid
        return out

    def _penalty_terms(self, out, poles, dpoles):
        """The penalty mode's vanishing directions (``vd``) and orthogonality residuals (``orth``), with
        their tangents when ``dpoles`` is given."""
        lab = sorted({f for p in self.pairs for f in p})
        sw = np.sqrt(self.w)
        M = np.stack([(poles * sw[:, None])[self.fam == f].T @ (poles * sw[:, None])[self.fam == f] for f in lab])
        wM, VM = np.linalg.eigh(M)
        vd = VM[:, :, 0]
        sign = _signs(vd, self.ref_vd)
        vd = vd * sign[:, None]
        out["vd"] = vd
        ix = {f: k for k, f in enumerate(lab)}
        ia = [ix[a] for a, _ in self.pairs]
        ib = [ix[b] for _, b in self.pairs]
        out["orth"] = np.arcsin(np.clip(np.sum(vd[ia] * vd[ib], 1), -1, 1))
        if dpoles is not None:
            dM = np.stack([np.einsum("ci,cjt->ijt", (poles * self.w[:, None])[self.fam == f], dpoles[self.fam == f])
                           for f in lab])
            dM = dM + np.swapaxes(dM, 1, 2)
            dvd = eigvec_tangent(wM, VM, dM) * sign[:, None, None]
            out["d_orth"] = asin_dot_tangent(vd[ia], vd[ib], dvd[ia], dvd[ib])

    def _weights(self):
        """The weight of each part of the residual vector, in the order of :meth:`fun`."""
        N = len(self.full.u)
        return (np.sqrt(self.w[self.pk.idx]) * self._point_w, self.mweight * math.sqrt(N) / self.s0,
                self.fov_weight * math.sqrt(N / len(self.rim_u)) / self.s0, self.grid_weight)

    def fun(self, x):
        """The residual vector: the curves' points, the penalty's pairs, the rim pin, the boards' corners."""
        return self._stack(self.terms(x), "")

    def fun_jac(self, x):
        """The residual vector and its exact Jacobian (forward mode through :meth:`terms`)."""
        t = self.terms(x, tangents=True)
        return self._stack(t, ""), self._stack(t, "d_")

    def _stack(self, t, d):
        wp, wo, wr, wg = self._weights()
        cols = () if not d else (len(t["d_res"][0]) if len(t["d_res"]) else 0,)
        parts = [t[d + "res"] * (wp[:, None] if d else wp)]
        if "orth" in t:
            parts.append(wo * t[d + "orth"])
        if self.fov_deg is not None:
            parts.append(wr * t[d + "rim"])
        if "grid" in t:
            parts += [wg * (r.reshape(-1, *cols)) for r in (t["d_grid"] if d else [r for r, _ in t["grid"]])]
        return np.concatenate(parts)

    def solve(self, xm, bounds_of, tol, max_nfev, q=None):
        """Least squares from the model part ``xm`` (+ centre), the structures' parameters from ``q`` or 0.

        SciPy's trust-region method is given the exact Jacobian in a compressed form of the same
        problem (:func:`compress`: ``len(x) + 1`` residuals with the same sum of squares, gradient and
        ``J^T J`` at every ``x``, so the same steps); the solution carries the true residuals and
        Jacobian.
        """
        x = np.concatenate([xm[:self.nm + self.nc] if len(xm) >= self.nm + self.nc else
                            np.concatenate([xm, np.zeros(self.nc)]), np.zeros(self.nq) if q is None else q])
        lo, hi = bounds_of(self.nm, self.nc, self.nq)
        if lo is not None:
            eps = np.where(np.isfinite(lo), 1e-9 * np.maximum(1, np.abs(np.where(np.isfinite(lo), lo, 0))), 0)
            x = np.clip(x, lo + eps, hi)
            bounds = (lo, hi)
        else:
            bounds = (-np.inf, np.inf)
        self.ref_poles, self.ref_vd = None, None
        self.s0 = 1.0
        t = self.terms(x)  # fix the sign references and the residual scale at the start point
        self.ref_poles, self.ref_vd = t["poles"], t.get("vd")
        if self.residual == "pixel":
            self.s0 = float(np.median(t["scale"]))
        return least_squares_exact(self.fun_jac, x, bounds, tol, max_nfev)


def least_squares_exact(fun_jac, x0, bounds, tol, max_nfev):
    """SciPy's trust-region least squares of ``fun_jac(x) -> (residuals, exact Jacobian)``.

    The optimiser sees the compressed problem (:func:`compress`), the same steps at a fraction of the
    cost; the solution carries the true residuals (``fun``) and Jacobian (``jac``).
    """
    memo = {}

    def at(xv):
        key = xv.tobytes()
        if key not in memo:
            memo.clear()
            f, J = fun_jac(xv)
            memo[key] = (f, J, *compress(f, J))
        return memo[key]

    sol = least_squares(lambda xv: at(xv)[2], x0, jac=lambda xv: at(xv)[3], method="trf", x_scale="jac",
                        ftol=tol, xtol=tol, gtol=tol, max_nfev=max_nfev, bounds=bounds)
    sol.fun, sol.jac = at(sol.x)[:2]
    return sol


def _zero_columns(a, T):
    """``a`` with zero columns appended along its last axis up to ``T``."""
    k = a.shape[-1]
    return a if k == T else np.concatenate([a, np.zeros(a.shape[:-1] + (T - k,))], axis=-1)


def compress(f, J, rel_floor=1e-15):
    """A problem of ``p + 1`` residuals equivalent to ``(f, J)`` (``J`` ``(n, p)``) for a Gauss-Newton method.

    ``(f~, J~)`` with ``J~^T J~ = J^T J``, ``J~^T f~ = J^T f`` and ``|f~| = |f|``: the trust-region
    steps, the predicted and actual reductions and the convergence tests are those of the full problem,
    and the optimiser's factorisation costs ``p^3`` instead of ``n p^2``.  Built from the eigenvectors of
    the column-scaled ``J^T J`` (directions below ``rel_floor`` of its largest eigenvalue carry no
    gradient and are left at zero).
    """
    d = np.linalg.norm(J, axis=0)
    d = np.where(d > 0, d, 1.0)
    Js = J / d
    lam, V = np.linalg.eigh(Js.T @ Js)
    keep = lam > rel_floor * max(float(lam[-1]), 1e-300)
    sq = np.sqrt(np.where(keep, lam, 0.0))
    Jt = (sq[:, None] * V.T) * d[None, :]
    head = np.where(keep, (V.T @ (Js.T @ f)) / np.where(keep, sq, 1.0), 0.0)
    tail = math.sqrt(max(_sumsq(f) - _sumsq(head), 0.0))
    return np.concatenate([head, [tail]]), np.vstack([Jt, np.zeros((1, J.shape[1]))])


def _signs(vecs, ref):
    """The signs (+-1 per row) that turn ``vecs`` the way of ``ref`` (:func:`core.geometry.align_signs`)."""
    if ref is None or ref.shape != vecs.shape:
        return np.ones(len(vecs))
    s = np.sign(np.sum(vecs * ref, axis=1))
    s[s == 0] = 1.0
    return s


#: function evaluations of each release fit (from the final solution; the test needs where the released
#: pair moves the lens, not its last digit; a fit not run to convergence stays nearer the constrained
#: lens, which only makes the test call fewer pairs contradicted)
RELEASE_NFEV = 15


def release_pairs(f, x, cost, pairs, sizes, max_nfev=RELEASE_NFEV):
    """The release test of every enforced orthogonal pair: is it orthogonal at a lens that does not assume it?

    The check at the constrained solution alone cannot see a false pair: the
    lens fitted with the constraint bends until the pair looks orthogonal.  So
    for each enforced pair of the fit ``f`` the structures are chosen again
    from the other candidate ``pairs`` (``sizes``: the families' curve counts),
    the fit is rerun from ``x`` for ``max_nfev`` evaluations and the pair
    judged there by the rule that chose it (:func:`solvers.objective.orthogonal_pairs`),
    ``sigma`` including the released lens's own uncertainty (:func:`_angle_sd`:
    an angle the data cannot fix contradicts nothing).  Further from 90 deg,
    the pair is ``contradicted``.  The test only reports (the fit keeps its
    pairs); the released lens goes beside the row, and the pipeline counts its
    distance in the uncertainty.  ``f.prob`` is left as it was.

    Returns
    -------
    list of dict: ``pair`` (family names), ``angle_deg``, ``tol_deg``, ``lens_sigma_deg``, ``chi2`` (what
    the release gains, ``2 (cost - cost_released) / (s^2 F)``, ``F`` the residuals' correlation),
    ``contradicted``, ``nfev``, and for a contradicted pair ``released_lens`` (a lens dict or None).
    """
    prob, names, fam_group, o = f.prob, f.names, f.fam_group, f.o
    orth_tol_deg, orth_cap_deg = o.orth_tol_deg, o.orth_cap_deg
    saved = (prob.structures, prob.pairs, prob.frames, prob.alpha0, prob.labels)
    labels = list(prob.labels)
    pos = {f: k for k, f in enumerate(labels)}
    F = run_correlation(prob.terms(np.concatenate([x, np.zeros(prob.nq)]))["res"], prob.pk.idx)
    out = []
    try:
        for p in sorted(saved[1]):
            structures = choose_structures(sorted(set(pairs) - {p}), sizes, fam_group)
            prob.set_structures(x, structures, sorted({q for st in structures for q in st.pairs()}), labels)
            s2 = prob.solve(x, f.bounds_of, o.tol, max_nfev)
            var = max(float(np.mean(prob.terms(s2.x)["res"] ** 2)), 1e-30)
            v, sig, _ = prob.free_analysis(s2.x, labels)
            a, b = sorted((pos[p[0]], pos[p[1]]))
            _, table = orthogonal_pairs(v, sig, fam_group[labels], orth_tol_deg, orth_cap_deg)
            row = next(r for r in table if r["pair"] == [a, b])
            lens_sd = _angle_sd(prob, s2, labels, a, b, F)
            tol_all = max(float(row["tol_deg"]), 3.0 * math.hypot(float(row["sigma_deg"]), lens_sd))
            bad = bool(90.0 - float(row["angle_deg"]) > tol_all)
            r = {"pair": [list(names[p[0]]), list(names[p[1]])], "angle_deg": float(row["angle_deg"]),
                 "tol_deg": tol_all, "lens_sigma_deg": lens_sd,
                 "chi2": 2.0 * (float(cost) - float(s2.cost)) / (var * F), "contradicted": bad,
                 "nfev": int(s2.nfev)}
            if bad:
                L = f.lens_at(s2.x)
                r["released_lens"] = None if L is None else L.to_dict()
            out.append(r)
    finally:
        prob.structures, prob.pairs, prob.frames, prob.alpha0, prob.labels = saved
    return out


def _angle_sd(prob, s2, labels, a, b, F, rel_step=1e-6):
    """Standard error (deg) of the free angle between families ``labels[a]``, ``labels[b]`` from the
    uncertainty of the fitted lens of ``s2`` alone (its covariance times ``F``; the angle's derivative
    by forward differences in the lens part of the vector)."""
    k = prob.nm + prob.nc

    def angle(xv):
        v, _, _ = prob.free_analysis(xv, labels)
        return float(pair_angles(v)[a, b])

    x0 = np.asarray(s2.x, float)
    a0 = angle(x0)
    J = np.zeros(k)
    for i in range(k):
        h = rel_step * max(1.0, abs(x0[i]))
        xp = x0.copy()
        xp[i] += h
        J[i] = (angle(xp) - a0) / h
    C = parameter_covariance(s2.jac, s2.fun, n_eliminated=prob.n_eliminated())[:k, :k] * max(float(F), 1.0)
    return float(math.sqrt(max(float(J @ C @ J), 0.0)))


def _lens_of(m, cls, family, image_size, xm, circle, theta_nom):
    """The zoo lens of a fitted model ``m`` (the problem's model at vector ``xm``; ``theta_nom`` the rim's
    field angle where no rim point maps): ``(lens or None, reason, params, principal point, rim theta mean
    deg or nan)``."""
    cx0, cy0, R = circle
    params = cls.params_from_vector(xm, R)
    pp = m.principal_point
    # field of view of the fitted lens: the largest theta it reaches on the circle
    ru, rv = _rim_points(cx0, cy0, R, 360)
    rr, rok = m.rays(ru, rv)
    rim_theta = np.arctan2(np.hypot(rr[:, 0], rr[:, 1]), rr[:, 2])
    rim_max = float(np.max(rim_theta[rok])) if np.any(rok) else theta_nom
    lens, reason = build_lens(family, image_size, pp, params, rim_max)
    rim_mean = float(math.degrees(np.mean(rim_theta[rok]))) if np.any(rok) else float("nan")
    return lens, reason, params, pp, rim_mean


def _start_fovs(cls, nominal, given):
    """The nominal field of view first, then the multi-start's others within the model's limit."""
    fovs = [float(nominal)] + [float(f) for f in (MULTISTART_FOVS_DEG if given is None else given)]
    lim = float(getattr(cls, "max_fov_deg", 360.0))
    out = []
    for f in fovs:
        f = min(f, 0.98 * lim)
        if f > 0 and all(abs(f - g) > 1.0 for g in out):
            out.append(f)
    return out


#: points per curve of the fit's early solves (:attr:`FitOptions.coarse_points`); a curve's great circle is
#: fixed by a few dozen points as well as by hundreds, and its residuals' sum is scaled to stand for all
COARSE_POINTS = 24
#: the subsample is used only where it keeps less than this fraction of the points
COARSE_GAIN = 0.7
#: the multi-start's nominal fields of view (deg), beside ``nominal_fov_deg``: the objective has
#: several basins (a stiff model's start decides which one it ends in)
MULTISTART_FOVS_DEG = (150.0, 220.0)
#: function evaluations of the multi-start's probe: a start whose objective is not below the best
#: one's after them is abandoned (the fits from the nominal start converge in about 15-40)
MULTISTART_PROBE_NFEV = 8
#: evaluations of each structure round's fit: the pairs are judged again where it got to (a structure the
#: data reject shows long before the optimum); the chosen structures' fit is then finished
ROUND_NFEV = 15

#: another start replaces the nominal one only when its objective is lower by this fraction
#: (equal minima reached from several starts differ by rounding only)
MULTISTART_GAIN = 1e-6


@dataclass
class FitOptions:
    """How :func:`fit_curves` fits (every field has the default the fit uses).

    Attributes
    ----------
    manhattan : bool
        Use the structure constraints: orthogonality between families whose
        directions are orthogonal at the solution (the module docstring:
        merged families, a Manhattan triple, an Atlanta world or one plane's
        pair, chosen and rechecked until stable).
    manhattan_mode : {"constrained", "penalty"}
        ``"constrained"``: each structure's directions built from a rotation
        (and free angles) fitted with the lens, every curve of those families
        on the best great circle *through* its family's direction.
        ``"penalty"``: free poles and ``manhattan_weight * sqrt(N) * asin(v_a . v_b)``
        per chosen pair.
    fov_deg, fov_weight : float or None, float
        Pin theta at the image circle to ``fov_deg / 2`` (16 rim points, weight
        ``fov_weight * sqrt(N / 16)`` each).
    refine_centre : bool
        Fit the principal point jointly (else it is the circle's centre).
    robust, robust_rounds, robust_scale : bool, int, float
        Cauchy weights per curve (IRLS on each curve's RMS, scale
        ``robust_scale`` x the median curve RMS), ``robust_rounds`` rounds.
    nominal_fov_deg : float
        Field of view of the (first) equidistant-like start.
    max_points_per_curve : int or None
        Keep at most this many points per curve (evenly spaced).
    coarse_points : int or None
        Points per curve (evenly spaced, each weighted for the points it stands for) of every solve but
        the last: the structure rounds and the multi-start; the last solve starts at their solution and
        uses every point.  None: every point throughout.
    x0 : sequence or None
        Start vector of the model part (``to_vector(R)``); no multi-start then.
    residual : {"pixel", "angle"} or None
        Each curve's great-circle residuals in px across it
        (:func:`solvers.objective.pixel_scale`: a common scaling of the field
        angles does not lower it) or the paper's radians; None: ``"pixel"``
        with the structure constraints, ``"angle"`` without (the paper's own
        solvers keep the paper's objective exactly).
    start_fovs_deg : sequence of float or None
        The multi-start's other nominal fields of view (default
        :data:`MULTISTART_FOVS_DEG`; ``()`` for one start), each probed with
        :data:`MULTISTART_PROBE_NFEV` evaluations and finished only while below
        the best.
    orth_tol_deg, orth_cap_deg, merge_tol_deg, start_tol_deg : float
        The structure tolerances (:mod:`solvers.objective`).
    max_structure_rounds : int
        Most refits while the chosen constraints change.
    reject_rim : bool
        Leave out rim arcs (:func:`rim_arcs`).
    boards, grid_weight : list of solvers.grid.Board or None, float
        Checkerboards whose corners join the fit (each pose eliminated,
        :func:`solvers.grid.board_residuals`), both residual components times
        ``grid_weight``.
    grid_correlated : bool
        With boards: once the structures are chosen, the grid's weight times
        ``sqrt(F)`` (``F`` the curves' residual correlation,
        :func:`solvers.objective.run_correlation`) and fit again.
    release_test : bool
        With constrained structures: each enforced pair released in turn at the
        solution and judged there (:func:`release_pairs`, in
        ``diagnostics["release_tests"]``; the fit unchanged).
    max_nfev, tol : int, float
        The optimiser's budget and tolerances.
    """

    manhattan: bool = False
    manhattan_mode: str = "constrained"
    manhattan_weight: float = 1.0
    fov_deg: float | None = None
    fov_weight: float = 1.0
    refine_centre: bool = False
    robust: bool = False
    robust_rounds: int = 4
    robust_scale: float = 3.0
    nominal_fov_deg: float = 185.0
    max_points_per_curve: int | None = None
    coarse_points: int | None = COARSE_POINTS
    x0: object = None
    residual: str | None = None
    start_fovs_deg: object = None
    orth_tol_deg: float = ORTH_TOL_DEG
    orth_cap_deg: float = ORTH_CAP_DEG
    merge_tol_deg: float = MERGE_TOL_DEG
    start_tol_deg: float = START_TOL_DEG
    max_structure_rounds: int = 5
    reject_rim: bool = True
    boards: object = None
    grid_weight: float = 1.0
    grid_correlated: bool = True
    release_test: bool = False
    max_nfev: int = 400
    tol: float = 1e-12

    def checked(self):
        """These options with ``residual`` resolved; UsageError for a mode or residual the fit has not."""
        if self.manhattan_mode not in ("constrained", "penalty"):
            raise UsageError(f"manhattan_mode must be 'constrained' or 'penalty', got {self.manhattan_mode!r}")
        res = self.residual if self.residual is not None else ("pixel" if self.manhattan else "angle")
        if res not in ("pixel", "angle"):
            raise UsageError(f"residual must be 'pixel' or 'angle', got {res!r}")
        return replace(self, residual=res)


def fit_options(options=None, **changes) -> FitOptions:
    """``options`` (default :class:`FitOptions`) with ``changes``; UsageError for an unknown option."""
    unknown = sorted(set(changes) - set(FitOptions.__dataclass_fields__))
    if unknown:
        raise UsageError(f"unknown fit option(s) {', '.join(unknown)}")
    return replace(options or FitOptions(), **changes).checked()


@dataclass
class _Fit:
    """One fit in progress: the problem, its families and the optimiser's counts."""

    cls: type
    family: object
    cs: object
    usable: list
    rim: list
    names: list
    fam_group: np.ndarray
    prob: "_Problem"
    circle: tuple
    theta_nom: float
    o: FitOptions
    nfev: int = 0
    njev: int = 0

    def bounds_of(self, nm, nc, nq):
        b = vector_bounds(self.cls, nm, nc, nq)
        return (None, None) if b is None else b

    def solve(self, x, max_nfev=None, q=None):
        """:meth:`_Problem.solve` with the fit's bounds and tolerance, counted."""
        sol = self.prob.solve(x, self.bounds_of, self.o.tol, self.o.max_nfev if max_nfev is None else max_nfev, q)
        self.nfev += sol.nfev
        self.njev += sol.njev or 0
        return sol

    def lens_at(self, xv):
        lens, *_ = _lens_of(self.prob.terms(xv)["m"], self.cls, self.family, self.cs.image_size,
                            xv[:self.prob.nm], self.circle, self.theta_nom)
        return lens


def fit_curves(curves, family="paper_poly", options=None, **changes) -> FitResult:
    """Fit a lens family to the curves by the great-circle objective.

    Parameters
    ----------
    curves : CurveSet
        Images of straight lines (pixels) with family labels and the circle;
        curves of several images of the camera carry their image in
        ``groups`` (:meth:`CurveSet.concat`): one lens is fitted to all, each
        image with its own structures and rotations.
    family : str or LensModel subclass
        A zoo model name (``core.lens.MODELS``) or class.
    options : FitOptions, optional
        How to fit; keyword ``changes`` override its fields
        (``fit_curves(cs, "ucm", manhattan=True)``).

    Returns
    -------
    FitResult
    """
    t_start = time.perf_counter()
    f = _setup(curves, family, fit_options(options, **changes))
    o, prob = f.o, f.prob
    x = np.concatenate([f.o.x0 if o.x0 is not None else start_vector(f.cls, f.cs.image_size, f.circle, f.theta_nom),
                        np.zeros(prob.nc)]).astype(float)
    log = {"rounds": [], "merged": [], "drops": {}, "pairs": set(), "sizes": None}
    nc = prob.nm + prob.nc
    prob.use(coarse=True)  # the structures and the starts on a subsample of each curve's points
    sol = _structure_rounds(f, x, log) if o.manhattan else f.solve(x)
    line_corr = None
    if prob.boards and o.grid_correlated:  # corners are independent, the curves' points F-fold correlated
        prob.use(coarse=False)  # (the correlation along a curve is that of all its points)
        line_corr = run_correlation(prob.terms(sol.x)["res"], f.prob.pk.idx)
        prob.use(coarse=True)
        prob.grid_weight = float(o.grid_weight) * math.sqrt(line_corr)
        sol = f.solve(sol.x[:nc], q=sol.x[nc:])
    sol, starts = _multistart(f, sol)
    if prob.coarse is not None:  # the last solve on every point, from the subsample's solution
        prob.use(coarse=False)
        sol = f.solve(sol.x[:nc], q=sol.x[nc:])
    x_sol = _reanchor(prob, sol.x)
    rejected, rounds = [], 0
    if o.robust:
        for rounds in range(1, o.robust_rounds + 1):
            crms = per_curve_rms(prob.terms(x_sol)["res"], prob.pk.idx, prob.pk.n_curves)
            s = o.robust_scale * max(float(np.median(crms)), 1e-12)
            prob.w = 1.0 / (1.0 + (crms / s) ** 2)
            sol = f.solve(x_sol[:prob.nm + prob.nc], q=x_sol[prob.nm + prob.nc:])
            x_sol = sol.x
        rejected = [int(f.usable[i]) for i in np.nonzero(prob.w < 0.1)[0]]
    lens, diag = _diagnostics(f, sol, x_sol, starts, line_corr, log)
    if o.robust:
        diag.update(robust_rounds=rounds, curve_weights=prob.w.tolist(), rejected_curves=rejected)
    diag["time_s"] = time.perf_counter() - t_start
    return FitResult(lens, diag)


def _setup(curves, family, o):
    """The problem of one fit: the usable curves packed, their families keyed per photo."""
    cls = family_class(family)
    cx0, cy0, R, circle_src = _circle_of(curves)
    usable, rim = usable_curves(curves, o.reject_rim)
    cs = curves.subset(usable)
    key, names = _family_keys(cs)
    cs.families = key
    if o.manhattan and len(family_labels(key)) < 2:
        raise UsageError(f"the orthogonality constraints need >= 2 line families with >= 2 curves each, "
                         f"got {len(family_labels(key))}")
    pk = Packed.from_curves(cs, o.max_points_per_curve)
    coarse = None
    if o.coarse_points:
        coarse = Packed.from_curves(cs, min(int(o.coarse_points), o.max_points_per_curve or len(pk.u)))
        coarse = coarse if len(coarse.u) < COARSE_GAIN * len(pk.u) else None
    theta_nom = math.radians(o.nominal_fov_deg) / 2
    nm = len(o.x0) if o.x0 is not None else len(start_vector(cls, cs.image_size, (cx0, cy0, R), theta_nom))
    prob = _Problem(cls, pk, cs.image_size, (cx0, cy0, R), nm, o, coarse)
    prob.circle_src = circle_src
    return _Fit(cls, family, cs, usable, rim, names, np.array([g for g, _ in names], int), prob,
                (cx0, cy0, R), theta_nom, o)


def _merge_coinciding(f, v, labels, rnd, log):
    """Merge the first two families of one photo whose directions coincide (one 3D direction); True if
    one was merged."""
    prob, ang = f.prob, pair_angles(v)
    for a in range(len(labels)):
        for b in range(a + 1, len(labels)):
            la, lb = labels[a], labels[b]
            if f.fam_group[la] == f.fam_group[lb] and ang[a, b] <= f.o.merge_tol_deg:
                big, small = (la, lb) if np.sum(prob.fam == la) >= np.sum(prob.fam == lb) else (lb, la)
                prob.fam[prob.fam == small] = big
                log["merged"].append({"group": int(f.fam_group[big]), "into": list(f.names[big]),
                                      "merged": list(f.names[small]), "angle_deg": round(float(ang[a, b]), 3),
                                      "tol_deg": f.o.merge_tol_deg, "round": rnd})
                return True
    return False


def _structure_rounds(f, x, log):
    """Choose the orthogonal pairs at the current lens, fit, recheck at the fitted lens, until stable.

    A pair dropped twice is not tried again (no cycles); merged families start the choice again, except in
    the last round.
    """
    prob, o, names = f.prob, f.o, f.names
    chosen, sol, tabu = None, None, set()
    for rnd in range(o.max_structure_rounds + 1):
        labels = family_labels(prob.fam)
        v, sig, _ = prob.free_analysis(x, labels)
        if sol is not None and rnd < o.max_structure_rounds and _merge_coinciding(f, v, labels, rnd, log):
            chosen = None  # the families changed: choose again (never in the last round, which must choose
            continue       # the structures of the families as they are)
        idx_pairs, table = orthogonal_pairs(v, sig, f.fam_group[labels], o.orth_tol_deg, o.orth_cap_deg,
                                            o.start_tol_deg if sol is None else None)
        pairs = {(labels[a], labels[b]) for a, b in idx_pairs} - tabu
        if sol is None:
            pairs = _seed_pairs(pairs, labels, prob.fam, f.fam_group)
        sizes = np.bincount(prob.fam[prob.fam >= 0], minlength=len(names))
        structures = choose_structures(sorted(pairs), sizes, f.fam_group)
        enforced = {p for st in structures for p in st.pairs()}
        log["rounds"].append({"round": rnd, "lens": "start" if sol is None else "fitted",
                              "pairs": [[list(names[labels[r["pair"][0]]]), list(names[labels[r["pair"][1]]]),
                                         r["angle_deg"], r["tol_deg"], r["orthogonal"]] for r in table],
                              "enforced": sorted([list(names[a]), list(names[b])] for a, b in enforced)})
        log["pairs"], log["sizes"] = pairs, sizes
        if sol is not None and enforced == chosen:
            break
        if chosen is not None:
            for p in chosen - enforced:
                log["drops"][p] = log["drops"].get(p, 0) + 1
            tabu |= {p for p, k in log["drops"].items() if k >= 2}
        chosen = enforced
        prob.set_structures(x, structures, sorted(enforced), labels)
        sol = f.solve(x, ROUND_NFEV)
        x = sol.x[:prob.nm + prob.nc]
    if sol.status <= 0:  # the round's budget ran out: the chosen structures' fit finished
        sol = f.solve(x, q=sol.x[prob.nm + prob.nc:])
    return sol


def _multistart(f, sol):
    """The fit also started from other nominal fields of view, with the final structures; the lowest
    objective kept.  Returns ``(solution, one row per start)``."""
    prob, o, nc = f.prob, f.o, f.prob.nm + f.prob.nc
    starts = []
    if o.x0 is None and (o.start_fovs_deg is None or len(o.start_fovs_deg)):
        fovs = _start_fovs(f.cls, o.nominal_fov_deg, o.start_fovs_deg)
        starts.append({"start_fov_deg": fovs[0], "cost": float(sol.cost), "completed": True})
        best, best_frames, best_row = sol, (prob.frames, prob.alpha0), 0
        for fov in fovs[1:]:
            try:
                xs = np.asarray(start_vector(f.cls, f.cs.image_size, f.circle, math.radians(fov) / 2), float)
            except (LensSpecError, ValueError) as e:
                starts.append({"start_fov_deg": fov, "error": str(e)})
                continue
            xs = np.concatenate([xs, np.zeros(prob.nc)])
            if prob.structures:
                prob.set_structures(xs, prob.structures, prob.pairs, family_labels(prob.fam))
            # a short run first: a start that is not below the best after it is abandoned
            s2 = f.solve(xs, min(MULTISTART_PROBE_NFEV, o.max_nfev))
            done = s2.status > 0
            if not done and s2.cost < best.cost * (1 - MULTISTART_GAIN):
                s2 = f.solve(s2.x[:nc], q=s2.x[nc:])
                done = s2.status > 0
            starts.append({"start_fov_deg": fov, "cost": float(s2.cost), "completed": bool(done)})
            if done and s2.cost < best.cost * (1 - MULTISTART_GAIN):
                best, best_frames, best_row = s2, (prob.frames, prob.alpha0), len(starts) - 1
        for k, row in enumerate(starts):
            row["kept"] = k == best_row
        sol = best
        prob.frames, prob.alpha0 = best_frames
    if not starts:
        starts.append({"start_fov_deg": float(o.nominal_fov_deg) if o.x0 is None else None, "cost": float(sol.cost),
                       "completed": bool(sol.status > 0), "kept": True})
    return sol, starts


def _reanchor(prob, x):
    """The constrained structures' frames moved to the solution ``x`` (its rotation part then zero), for the
    robust rounds and the report; ``x`` as it is otherwise."""
    if not prob.hard:
        return x
    d = prob.directions(x)
    labels = family_labels(prob.fam)
    vv = np.zeros((max(labels) + 1, 3))
    for fam, dv in d.items():
        vv[fam] = dv
    prob.frames, prob.alpha0 = map(list, zip(*(structure_frame(st, vv) for st in prob.structures)))
    return np.concatenate([x[:prob.nm + prob.nc], np.zeros(prob.nq)])


def _diagnostics(f, sol, x_sol, starts, line_corr, log):
    """The lens of the solution and the fit's diagnostics (plain data)."""
    prob, o, pk = f.prob, f.o, f.prob.pk
    cx0, cy0, R = f.circle
    nm, N = prob.nm, len(pk.u)
    t = prob.terms(x_sol)
    lens, lens_reason, params, pp, rim_mean_deg = _lens_of(t["m"], f.cls, f.family, f.cs.image_size, x_sol[:nm],
                                                           f.circle, f.theta_nom)
    collapse = ""
    if not (0.5 * math.degrees(f.theta_nom) <= rim_mean_deg <= 1.5 * math.degrees(f.theta_nom)):
        collapse = (f"degenerate minimum: the image circle maps to theta = {rim_mean_deg:.1f} deg "
                    f"(nominal {math.degrees(f.theta_nom):.1f})")
    converged = bool(sol.status > 0) and lens is not None and not lens_reason and not collapse
    reason = "" if converged else "; ".join(r for r in (
        "" if sol.status > 0 else f"least_squares: {sol.message}", lens_reason, collapse) if r)
    res_px = t["res"] if o.residual == "pixel" else None
    diag = {
        "family": f.family, "manhattan": bool(o.manhattan), "manhattan_mode": o.manhattan_mode if o.manhattan else None,
        "fov_deg_pinned": o.fov_deg, "refine_centre": bool(o.refine_centre), "residual": o.residual,
        "robust": bool(o.robust), "residual_rms_arcmin": rms_arcmin(t["res_rad"]),
        "residual_rms_px": float(np.sqrt(np.mean(res_px ** 2))) if res_px is not None and N else None,
        "iterations": int(f.njev if f.njev else f.nfev), "nfev": int(f.nfev), "time_s": None,
        "converged": converged, "reason": reason, "optimizer_message": sol.message,
        "cost": float(sol.cost), "n_curves": pk.n_curves, "n_points": N, "curves_used": [int(i) for i in f.usable],
        "n_groups": int(f.cs.n_groups),
        "rejected_rim_curves": [{"curve": int(i), "reason": r} for i, r in f.rim],
        "invalid_point_frac": float(np.mean(~t["ok"])) if N else 0.0,
        "circle": [cx0, cy0, R], "circle_source": prob.circle_src, "principal_point": [float(pp[0]), float(pp[1])],
        "rim_theta_deg": rim_mean_deg,
        "params": params, "x": x_sol.tolist(),
        "multistart": starts,
    }
    if prob.boards:
        unit = "px" if o.residual == "pixel" else "rad"
        diag["grid"] = {"n_boards": len(prob.boards), "weight": prob.grid_weight, "line_correlation": line_corr,
                        "boards": [{"group": int(b.group), "n_corners": len(b.corners), "invalid": inv,
                                    f"rms_{unit}": float(np.sqrt(np.mean(np.sum(r ** 2, 1)))),
                                    f"max_{unit}": float(np.max(np.hypot(r[:, 0], r[:, 1])))}
                                   for b, (r, inv) in zip(prob.boards, t["grid"])]}
    ok_costs = [s["cost"] for s in starts if "cost" in s]
    if ok_costs:
        diag["multistart_cost_spread"] = float(max(ok_costs) - min(ok_costs))
    if o.manhattan:
        diag.update(_structure_diagnostics(f, sol, x_sol, t, log))
    if lens is not None and hasattr(lens, "paper_params"):  # the paper's units beside the normalised ones
        diag["params"] = lens.paper_params(R)
    diag["residual_dof"] = int(len(sol.fun) - sol.jac.shape[1] - prob.n_eliminated())
    diag["x_cov"] = parameter_covariance(sol.jac, sol.fun, n_eliminated=prob.n_eliminated()).tolist()
    diag["x_layout"] = {"model": nm, "centre": prob.nc, "rotation": prob.nq}
    return lens, diag


def _structure_diagnostics(f, sol, x_sol, t, log):
    """The structures, constraints (with their free angles), merged, dropped and unconstrained families, every
    round, and (with ``release_test``) the release test of each enforced pair."""
    prob, o, names = f.prob, f.o, f.names
    labels = family_labels(prob.fam)
    v, sig, _ = prob.free_analysis(x_sol, labels)
    ix = {fam: k for k, fam in enumerate(labels)}
    ang = pair_angles(v)
    used = {fam for p in prob.pairs for fam in p}
    d = {"families_used": sorted({names[fam][1] for fam in used}),
         "structures": [st.to_dict(lambda fam: list(names[fam])) for st in prob.structures],
         "constraints": [{"pair": [list(names[a]), list(names[b])], "free_angle_deg": float(ang[ix[a], ix[b]]),
                          "sigma_deg": float(math.degrees(math.hypot(sig[ix[a]], sig[ix[b]])))}
                         for a, b in prob.pairs],
         "unconstrained_families": [list(names[fam]) for fam in labels if fam not in used],
         "merged_families": log["merged"], "structure_rounds": log["rounds"],
         "dropped_constraints": sorted([list(names[a]), list(names[b])] for a, b in log["drops"]
                                       if (a, b) not in set(prob.pairs))}
    if not prob.pairs:
        d["structure_note"] = "no orthogonal pair of families verified: straightness only (scale not pinned)"
    orth = [math.asin(float(np.clip(abs(t["dirs"][a] @ t["dirs"][b]), 0, 1))) for a, b in prob.pairs] \
        if prob.hard else (np.abs(t["orth"]).tolist() if "orth" in t else [])
    d["orthogonality_arcmin"] = (np.abs(np.asarray(orth, float)) * ARCMIN).tolist()
    d["vanishing_directions"] = ([t["dirs"][fam].tolist() for fam in sorted(used)] if prob.hard
                                 else t["vd"].tolist() if "vd" in t else [])
    d["free_orthogonality_arcmin"] = [abs(90.0 - float(ang[ix[a], ix[b]])) * 60.0 for a, b in prob.pairs]
    if o.release_test and prob.pairs and prob.hard:
        d["release_tests"] = release_pairs(f, x_sol[:prob.nm + prob.nc], float(sol.cost), log["pairs"],
                                           log["sizes"])
    return d


def parameter_covariance(jac, residuals, rel_floor=1e-12, n_eliminated=0):
    """Covariance of the fitted vector: ``s^2 (J^T J)^-1`` with ``s^2`` the residual variance.

    ``s^2 = RSS / (n - p - n_eliminated)``: ``n_eliminated`` counts what the
    residual function fits inside itself (the curves' poles, the boards'
    poses), which ``J``'s ``p`` columns do not show.

    A direction the data leave (almost) free keeps a huge variance: ``J^T J``
    is regularised by ``rel_floor`` times its largest eigenvalue rather than
    pseudo-inverted, which would report a free direction as exact.  The
    residuals are treated as independent, so this is the statistical part
    of the uncertainty only.
    """
    J = np.asarray(jac, float)
    s2 = residual_variance(residuals, J.shape[1] + int(n_eliminated))
    A = J.T @ J
    w, V = np.linalg.eigh(A)
    w = np.maximum(w, rel_floor * max(float(w[-1]), 1e-300))
    return s2 * (V / w) @ V.T


def residual_variance(residuals, n_params):
    """The residuals' variance ``RSS / (n - p)``, ``p`` the fitted parameters (the one place it is computed)."""
    r = np.asarray(residuals, float)
    return _sumsq(r) / max(len(r) - int(n_params), 1)


def _sumsq(a):
    """``a . a`` without BLAS's threaded dot product (which waits for a busy core on a loaded machine)."""
    return float(np.einsum("i,i->", a, a))
