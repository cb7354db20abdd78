"""The curves of a set packed once into one point array and an index (:class:`Packed`), and the
scale-free form of the great-circle residual (:func:`pixel_scale`).

The great-circle objective (the paper's) and the orthogonality constraints
(the extension) evaluate the sphere geometry of :mod:`core.geometry` on these
arrays; :mod:`solvers.fit` minimises them.

Why a scale-free residual.  A common scaling of every field angle
(``theta -> s theta``) keeps straight lines nearly straight, and a residual
measured in radians shrinks with the field: the paper's objective rewards
shrinking, and flexible models slide towards ``theta -> 0``.  Dividing each
curve's angular residuals by the angle one pixel subtends *across* that
curve (:func:`pixel_scale`, the gradient of ``asin(ray . pole)`` with respect
to the pixel at the curve's middle point) turns them into pixels, the unit of
the measurement noise: the quotient is unchanged by a common scaling of the
field angles, and under isotropic pixel noise it is the maximum-likelihood
weighting (first order).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: pixel step of the finite difference in :func:`pixel_scale` (the rays are smooth over a pixel)
SCALE_STEP_PX = 0.5


@dataclass
class Packed:
    """All points of a curve set in one array.

    Attributes
    ----------
    u, v : (N,) float arrays
        Pixel coordinates of every point.
    idx : (N,) int array
        Curve index of each point (0..n_curves-1).
    n_curves : int
    families : (n_curves,) int array
    groups : (n_curves,) int array
        Image index of each curve (:attr:`CurveSet.groups`).
    mid : (n_curves,) int array
        Index into ``u``/``v`` of each curve's middle point.
    """

    u: np.ndarray
    v: np.ndarray
    idx: np.ndarray
    n_curves: int
    families: np.ndarray
    groups: np.ndarray = None
    mid: np.ndarray = None

    def __post_init__(self):
        if self.groups is None:
            self.groups = np.zeros(self.n_curves, int)
        if self.mid is None:
            counts = np.bincount(self.idx, minlength=self.n_curves)
            self.mid = np.concatenate([[0], np.cumsum(counts)[:-1]]) + counts // 2 if self.n_curves else \
                np.zeros(0, int)

    @classmethod
    def from_curves(cls, curves, max_points=None, seed=0):
        """Pack a :class:`CurveSet` (optionally keeping at most ``max_points`` per curve, evenly)."""
        pts, idx = [], []
        for i, c in enumerate(curves.curves):
            if max_points is not None and len(c) > max_points:
                c = c[np.round(np.linspace(0, len(c) - 1, max_points)).astype(int)]
            pts.append(c)
            idx.append(np.full(len(c), i))
        p = np.concatenate(pts) if pts else np.zeros((0, 2))
        groups = getattr(curves, "groups", None)
        return cls(p[:, 0].copy(), p[:, 1].copy(), np.concatenate(idx) if idx else np.zeros(0, int),
                   len(curves), np.asarray(curves.families, int),
                   None if groups is None else np.asarray(groups, int))


def pixel_scale(model, pk, rays, poles, step=SCALE_STEP_PX):
    """Radians per pixel across each curve's great circle, at the curve's middle point.

    ``|d asin(ray . n) / d(u, v)|`` at the middle point of curve ``c`` with
    pole ``n`` (forward differences of ``step`` px): dividing the curve's
    angular residuals by it gives (first order) pixel distances to the
    image of the great circle.  Where the model is undefined there, the
    median of the others is used.

    Parameters
    ----------
    model : LensModel
    pk : Packed
    rays : (N, 3) rays of every packed point under ``model``
    poles : (n_curves, 3) poles of the curves' great circles
    step : float
        Finite-difference step (px).

    Returns
    -------
    (n_curves,) float, rad/px
    """
    m = pk.mid
    ru, _ = model.rays(pk.u[m] + step, pk.v[m])
    rv, _ = model.rays(pk.u[m], pk.v[m] + step)
    return scale_across(rays[m], ru, rv, poles, step)


def scale_across(r0, ru, rv, poles, step=SCALE_STEP_PX, tangents=None):
    """:func:`pixel_scale` from the rays at the middle points ``r0`` and one ``step`` right (``ru``) and
    down (``rv``); with ``tangents = (dr0, dru, drv, dpoles)`` (each ``(C, 3, T)``) also its tangent
    ``(C, T)`` (that of the filled median where the scale is undefined)."""
    gu = np.sum((ru - r0) * poles, axis=1)
    gv = np.sum((rv - r0) * poles, axis=1)
    s = np.hypot(gu, gv) / step
    good = np.isfinite(s) & (s > 0)
    fill = float(np.median(s[good])) if np.any(good) else 1.0
    out = np.where(good, s, fill)
    if tangents is None:
        return out
    dr0, dru, drv, dn = tangents
    dgu = np.einsum("cit,ci->ct", dru - dr0, poles) + np.einsum("ci,cit->ct", ru - r0, dn)
    dgv = np.einsum("cit,ci->ct", drv - dr0, poles) + np.einsum("ci,cit->ct", rv - r0, dn)
    ds = (gu[:, None] * dgu + gv[:, None] * dgv) / np.maximum(np.hypot(gu, gv), 1e-300)[:, None] / step
    if not np.all(good):
        g = np.nonzero(good)[0]
        order = g[np.argsort(s[g], kind="stable")]
        mid = order[[(len(g) - 1) // 2, len(g) // 2]] if len(g) else []
        dfill = np.mean(ds[mid], axis=0) if len(g) else np.zeros(ds.shape[1])
        ds[~good] = dfill
    return out, ds


def run_correlation(res, idx):
    """How many residuals one independent measurement is worth: ``N / (2 runs)``, at least 1.

    ``res``: the residuals of the curves' points in curve order, ``idx`` each
    one's curve.  Real line extraction errs smoothly along a curve (a bent
    board, a soft edge), so neighbouring residuals are not independent; the
    runs of one sign along the curves count the independent pieces (white
    noise has a run every two points: only what exceeds that is correlation).
    """
    res, idx = np.asarray(res), np.asarray(idx)
    sign = np.sign(res)
    runs = len(np.unique(idx)) + int(np.count_nonzero((sign[1:] != sign[:-1]) & (idx[1:] == idx[:-1])))
    return max(1.0, 0.5 * len(res) / max(runs, 1))


# -- the structure constraints: which families are orthogonal ---------------------------------

#: two families of one image whose free vanishing directions are closer than this (deg) are one
#: 3D direction: the extraction's grouping tolerance (1-2 deg) cannot tell such directions apart,
#: and two distinct directions of a scene are rarely that close
MERGE_TOL_DEG = 2.0
#: a pair of families is taken as orthogonal when its free angle is within
#: max(ORTH_TOL_DEG, 3 sigma) of 90 deg at the solution (sigma: the standard error of the angle);
#: built orthogonality (walls, boards, tiles) holds to well under a degree, and a truly orthogonal
#: pair fitted with the constraint keeps a free angle within its own estimation noise of 90 deg
ORTH_TOL_DEG = 1.5
#: a pair whose angle is less well determined than this (3 sigma, deg) is never constrained:
#: the check could not tell it from a pair 5 deg off
ORTH_CAP_DEG = 4.5
#: at the start lens (a nominal equidistant guess, not a fit) the tolerance is this loose; every
#: pair so chosen is rechecked at the fitted lens with the tight tolerance
START_TOL_DEG = 15.0


@dataclass
class Structure:
    """Orthogonality constraints among the families of one image.

    The ``hub`` family's direction is orthogonal to every partner's (an
    Atlanta world: one vertical, several horizontals); the partners are not
    orthogonal to each other, except ``partners[fixed90]``, which is
    orthogonal to ``partners[0]`` (with the hub, a Manhattan triple).  One
    partner is one plane's two directions (a checkerboard, a façade).
    Parametrised by a rotation ``Q``: hub = ``Q[:, 2]``, ``partners[0]`` =
    ``Q[:, 0]``, ``partners[fixed90]`` = ``Q[:, 1]``, every other partner
    ``cos a Q[:, 0] + sin a Q[:, 1]`` with its own angle ``a``.
    """

    group: int
    hub: int
    partners: list
    fixed90: int | None = None

    @property
    def free(self) -> list:
        """Indices into :attr:`partners` of those with a free angle in the hub's plane."""
        return [j for j in range(1, len(self.partners)) if j != self.fixed90]

    @property
    def n_params(self) -> int:
        return 3 + len(self.free)

    def pairs(self) -> list:
        """The constrained pairs ``(a, b)`` (family labels, ``a < b``)."""
        p = [(self.hub, q) for q in self.partners]
        if self.fixed90 is not None:
            p.append((self.partners[0], self.partners[self.fixed90]))
        return sorted(tuple(sorted(ab)) for ab in p)

    @property
    def kind(self) -> str:
        if len(self.partners) == 1:
            return "pair"
        if self.fixed90 is not None:
            return "manhattan" if len(self.partners) == 2 else "manhattan+atlanta"
        return "atlanta"

    def to_dict(self, name=None) -> dict:
        """The structure as plain data, families shown by ``name(label)`` (default the label)."""
        nm = (lambda f: f) if name is None else name
        return {"group": int(self.group), "kind": self.kind, "hub": nm(self.hub),
                "partners": [nm(p) for p in self.partners],
                "fixed90": None if self.fixed90 is None else nm(self.partners[self.fixed90])}


def pole_errors(rays, idx, n_curves):
    """Each curve's free pole and its error, by first-order propagation of isotropic ray noise.

    The pole ``n`` is the smallest eigenvector of the curve's scatter ``sum x x^T``
    (eigenvalues ``l0 <= l1 <= l2``, eigenvectors ``n, a, b``); the noise
    variance is estimated as ``s^2 = l0 / (count - 2)`` (two fitted: the unit
    pole), and a perturbation of the points moves the pole by ``s^2 / l1``
    along ``a`` (its middle axis: the rotation about the arc's middle, the
    worse determined) and ``s^2 / l2`` along ``b``, independently.

    Returns
    -------
    poles : (n_curves, 3); axes : (n_curves, 2, 3) ``a``, ``b``;
    var : (n_curves, 2) the pole's error variance along each (rad^2)
    """
    S = np.zeros((n_curves, 3, 3))
    ok = np.all(np.isfinite(rays), axis=1)
    for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
        s = np.bincount(idx[ok], weights=rays[ok, a] * rays[ok, b], minlength=n_curves)
        S[:, a, b] = s
        S[:, b, a] = s
    w, V = np.linalg.eigh(S)
    dof = np.maximum(np.bincount(idx[ok], minlength=n_curves) - 2, 1)
    s2 = np.maximum(w[:, 0], 0) / dof
    var = s2[:, None] / np.maximum(w[:, 1:], 1e-300)
    return V[:, :, 0], np.transpose(V[:, :, 1:], (0, 2, 1)), var


def family_directions(rays, idx, n_curves, fam, labels, axes=False):
    """Free vanishing direction of each family and its standard error.

    Per curve: the pole ``n`` of its great circle (smallest eigenvector of its
    points' scatter, eigenvalues ``l0 <= l1 <= l2``, eigenvectors ``n, a, b``)
    and its error, by first-order propagation of isotropic ray noise of
    variance ``s^2 = l0 / (count - 2)`` (two fitted: the pole): ``s^2 / l1``
    along ``a`` and ``s^2 / l2`` along ``b``; what moves a family's direction is
    the pole's error along that direction, ``s^2 ((a.v)^2 / l1 + (b.v)^2 / l2)``.
    Per family: the direction ``v`` most orthogonal to its poles (smallest
    eigenvector of ``M = sum n n^T``, eigenvalues ``m0 <= m1 <= m2``,
    eigenvectors ``v, e1, e2``) and its error along ``e_j``, first order,
    ``sqrt(sum (e_j.n)^2 var(n.v)) / (m_j - m0)``; ``sigma`` is the larger of
    the two (the worse-determined axis).  The poles' misfit to ``v`` is not
    counted: at a lens that is not yet right it measures the lens's error,
    which the rounds of the fit are there to remove, not how well the data
    determine the direction.  The direction is robust: poles farther from the
    first one than 3 robust standard deviations (1.4826 x their median
    distance, or 3 of their own worst-axis standard errors ``s / sqrt(l1)``)
    are left out of a second pass (a curve of another direction grouped into
    the family).

    Parameters
    ----------
    rays : (N, 3) unit rays of the packed points
    idx : (N,) curve index of each ray
    n_curves : int
    fam : (n_curves,) family label of each curve
    labels : list of int
        Families wanted (each with >= 2 curves).
    axes : bool
        Also return each direction's two error axes and its error along each.

    Returns
    -------
    v : (K, 3) unit directions
    sigma : (K,) standard errors (rad)
    poles : (n_curves, 3) free poles of the curves
    sigma_axes : (K, 2) errors along ``e1``, ``e2`` (rad; only with ``axes``)
    e : (K, 2, 3) the axes ``e1``, ``e2`` (only with ``axes``)
    """
    poles, ab, var = pole_errors(rays, idx, n_curves)
    var_a, var_b = var[:, 0], var[:, 1]
    sig_n = np.sqrt(var_a)
    v = np.zeros((len(labels), 3))
    sig = np.zeros(len(labels))
    sig_ax = np.zeros((len(labels), 2))
    e_ax = np.zeros((len(labels), 2, 3))
    for k, lab in enumerate(labels):
        sel = fam == lab
        P, sn = poles[sel], sig_n[sel]
        keep = np.ones(len(P), bool)
        for _ in range(2):  # a second pass without the poles far off the first direction
            used = keep
            mw, mv = np.linalg.eigh(P[keep].T @ P[keep])
            r = P @ mv[:, 0]
            mad = 1.4826 * float(np.median(np.abs(r)))
            new = np.abs(r) <= np.maximum(3.0 * mad, 3.0 * sn)
            if new.sum() < 2 or np.array_equal(new, keep):
                break
            keep = new
        v[k] = mv[:, 0]
        Pk = P[used]
        var_v = (var_a[sel][used] * (ab[sel][used][:, 0] @ v[k]) ** 2
                 + var_b[sel][used] * (ab[sel][used][:, 1] @ v[k]) ** 2)
        for j in (1, 2):
            num = float(np.sum((Pk @ mv[:, j]) ** 2 * var_v))
            sig_ax[k, j - 1] = math.sqrt(num) / max(float(mw[j] - mw[0]), 1e-300)
            e_ax[k, j - 1] = mv[:, j]
        sig[k] = float(np.max(sig_ax[k]))
    if axes:
        return v, sig, poles, sig_ax, e_ax
    return v, sig, poles


def pair_angles(v):
    """Angle (deg, 0..90) between every two directions (rows of ``v``; sign-free)."""
    c = np.clip(np.abs(v @ v.T), 0.0, 1.0)
    return np.degrees(np.arccos(c))


def orthogonal_pairs(v, sigma, groups, tol_deg=ORTH_TOL_DEG, cap_deg=ORTH_CAP_DEG, loose_deg=None):
    """Which pairs of families are orthogonal, and why the others are not.

    Parameters
    ----------
    v : (K, 3) family directions; sigma : (K,) their standard errors (rad)
    groups : (K,) image of each family (pairs only within one image)
    tol_deg, cap_deg : the tolerance ``max(tol_deg, 3 sigma_ab)`` on
        ``|angle - 90|`` and the largest ``3 sigma_ab`` a pair may have
        (``sigma_ab = sqrt(sigma_a^2 + sigma_b^2)``)
    loose_deg : float or None
        A fixed tolerance instead, and no ``cap_deg``: at the start lens,
        which is not fitted, the curves' misfit is the lens's error, not
        noise, and says nothing of how well an angle is determined.

    Returns
    -------
    pairs : list of (a, b) index pairs (a < b) judged orthogonal
    table : list of dicts, one per pair of one image: ``pair``, ``angle_deg``,
        ``sigma_deg``, ``tol_deg``, ``orthogonal`` and, if not, ``why``
    """
    ang = pair_angles(v)
    out, table = [], []
    K = len(v)
    for a in range(K):
        for b in range(a + 1, K):
            if groups[a] != groups[b]:
                continue
            s3 = 3.0 * math.degrees(math.hypot(sigma[a], sigma[b]))
            tol = loose_deg if loose_deg is not None else max(tol_deg, s3)
            dev = 90.0 - float(ang[a, b])
            row = {"pair": [a, b], "angle_deg": round(float(ang[a, b]), 4), "sigma_deg": round(s3 / 3, 4),
                   "tol_deg": round(tol, 4)}
            if loose_deg is None and s3 > cap_deg:
                row.update(orthogonal=False, why=f"angle undetermined (3 sigma {s3:.2f} > {cap_deg:g} deg)")
            elif dev > tol:
                row.update(orthogonal=False, why=f"{dev:.2f} deg from orthogonal > {tol:.2f}")
            else:
                row["orthogonal"] = True
                out.append((a, b))
            table.append(row)
    return out, table


def choose_structures(pairs, sizes, groups):
    """Structures (:class:`Structure`) that enforce the orthogonal ``pairs``, greedily.

    Per image, while pairs remain: the hub is the family with most
    orthogonal partners (ties: most curves); its partners all families
    orthogonal to it, largest first; the first partner orthogonal to
    ``partners[0]`` is fixed at 90 deg to it (a Manhattan triple), the others
    keep a free angle about the hub (Atlanta).  Pairs touching the families
    taken are then set aside (not enforced; listed by the caller).

    Parameters
    ----------
    pairs : list of (a, b) family indices
    sizes : (K,) curves per family
    groups : (K,) image of each family

    Returns
    -------
    list of Structure
    """
    left = {tuple(sorted(p)) for p in pairs}
    out = []
    while left:
        deg = {}
        for a, b in left:
            deg[a] = deg.get(a, 0) + 1
            deg[b] = deg.get(b, 0) + 1
        hub = max(deg, key=lambda f: (deg[f], sizes[f], -f))
        partners = sorted({b if a == hub else a for a, b in left if hub in (a, b)}, key=lambda f: (-sizes[f], f))
        fixed = next((j for j in range(1, len(partners))
                      if tuple(sorted((partners[0], partners[j]))) in left), None)
        out.append(Structure(int(groups[hub]), int(hub), [int(p) for p in partners], fixed))
        taken = {hub, *partners}
        left = {p for p in left if not (set(p) & taken)}
    return out


def structure_frame(st, v):
    """Start rotation ``Q`` and partner angles of a structure from free directions ``v`` (rows by family)."""
    a = v[st.hub] / np.linalg.norm(v[st.hub])
    b = v[st.partners[0]] - (v[st.partners[0]] @ a) * a
    b /= np.linalg.norm(b)
    Q = np.stack([b, np.cross(a, b), a], 1)
    alphas = np.array([math.atan2(float(v[st.partners[j]] @ Q[:, 1]), float(v[st.partners[j]] @ Q[:, 0]))
                       for j in st.free])
    return Q, alphas


def structure_directions(st, Q, alphas):
    """``{family: direction}`` of a structure for rotation ``Q`` and free angles ``alphas``."""
    d = {st.hub: Q[:, 2], st.partners[0]: Q[:, 0]}
    if st.fixed90 is not None:
        d[st.partners[st.fixed90]] = Q[:, 1]
    for j, a in zip(st.free, alphas):
        d[st.partners[j]] = math.cos(a) * Q[:, 0] + math.sin(a) * Q[:, 1]
    return d
