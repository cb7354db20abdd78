"""How well the data determine a calibration, and what is flagged.

A fit's result is only as good as what the lines can tell apart.  Four parts,
each a 2-sigma disc-mean uncertainty in pixels, added in quadrature by
:func:`judge`:

* the statistical one: the fit's parameter covariance propagated to every
  pixel (:func:`observability`), inflated for residuals correlated along a
  curve (:func:`residual_correlation`) and with the image circle's centre
  when the fit takes the principal point from it;
* the valley, the one global degeneracy of straight lines, which no local
  covariance sees (:func:`valley_probe`);
* the model: another lens family fitting the same curves as well
  (:func:`second_opinion`);
* and the flags that need no number: a full-frame image without a field of view.

Above :data:`MAX_SIGMA2_PX` the result is flagged, with what would settle it.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from scipy.optimize import brentq

from core.errors import UsageError
from core.geometry import ARCMIN, best_rotation, disc_grid, field_angle, great_circle_residuals, ray_angle, valley_map
from solvers.floor import fit_member
from solvers.grid import grid_chi2
from solvers.objective import family_directions, run_correlation


def prior_weight(diagnostics, fov_tol_deg):
    """The fit's ``fov_weight`` that makes the rim pin a Gaussian prior of ``fov_tol_deg`` (1 sigma).

    The pin adds ``fov_weight^2 N (theta_rim - theta_0)^2`` to the sum of squared
    residuals; a prior of standard deviation ``sigma_p`` against residuals of
    standard deviation ``s`` (rad, from the unpinned fit) adds
    ``(s / sigma_p)^2 (theta_rim - theta_0)^2``: ``fov_weight = s / (sigma_p sqrt N)``.
    """
    s = max(float(diagnostics.get("residual_rms_arcmin") or 0.0) / ARCMIN, 1e-9)
    n = max(int(diagnostics.get("n_points") or 1), 1)
    return s / (math.radians(float(fov_tol_deg)) * math.sqrt(n))

#: an unflagged result's disc-mean 2-sigma pixel uncertainty stays below this (px): the accuracy a
#: user can take as "usable" (the issue's bar for a real photo)
MAX_SIGMA2_PX = 2.0
#: width (deg) of the field-angle bins of the stated uncertainty's profile (``*_by_theta``)
THETA_BIN_DEG = 10.0


def by_theta(theta_rad, values, width=THETA_BIN_DEG):
    """``[[bin centre (deg), mean value, count], ...]`` of ``values`` over field-angle bins ``width`` wide
    (empty bins left out): how an uncertainty over the frame varies with the field angle."""
    t = np.degrees(np.asarray(theta_rad, float))
    v = np.asarray(values, float)
    ok = np.isfinite(t) & np.isfinite(v)
    k = np.floor(t[ok] / width).astype(int)
    return [[float((b + 0.5) * width), float(np.mean(v[ok][k == b])), int(np.count_nonzero(k == b))]
            for b in np.unique(k)]

def _curve_rays(lens, curves, diagnostics):
    """The curves the fit used (``curves_used``), the rays of their points by ``lens`` and each ray's
    curve index (0..n-1 over the curves with a valid ray): ``(curves, rays, idx, curve ids, pixels)``, the
    pixels those of the rays."""
    used = diagnostics.get("curves_used")
    cs = curves if used is None else curves.subset(np.asarray(used, int))
    pts = np.concatenate(cs.curves)
    idx = np.concatenate([np.full(len(c), i) for i, c in enumerate(cs.curves)])
    d, ok = lens.unproject(pts)
    ids, idx = np.unique(idx[ok], return_inverse=True)
    return cs, d[ok], idx, ids, pts[ok]


def _frame_grid(lens, n):
    """:func:`core.geometry.disc_grid` pixels of ``lens`` whose centres lie inside the frame."""
    w, h = lens.image_size
    g = disc_grid(lens, n)
    return g[(g[:, 0] >= 0) & (g[:, 1] >= 0) & (g[:, 0] <= w - 1) & (g[:, 1] <= h - 1)]


def residual_correlation(lens, curves, diagnostics):
    """How many residuals one independent measurement is worth: ``N / runs`` (at least 1).

    Real line extraction errs smoothly along a curve (a bent board, a soft
    edge), so neighbouring residuals are not independent.  The number of
    runs of one sign along the curves counts the independent pieces; the
    statistical uncertainty is inflated by ``N / runs`` (1 for white noise:
    about two points a run).
    """
    _, d, idx, ids, _ = _curve_rays(lens, curves, diagnostics)
    res, _ = great_circle_residuals(d, idx, len(ids))
    return run_correlation(res, idx)

def observability(lens, diagnostics, *, inflate=1.0, centre_sigma_px=0.0, n=48, fd_step=1e-6):
    """How well the fit determines the lens: the field of its statistical uncertainty.

    The fit's parameter covariance (``x_cov``: model vector and centre),
    times ``inflate`` (:func:`residual_correlation`), and, when the fit took
    the centre from the image circle, that circle's ``centre_sigma_px``, is
    propagated, by central differences of the rays, to every pixel of a grid
    over the lens's image circle inside the frame: ``sigma_arcmin`` (the RMS
    angle by which the ray of a pixel is uncertain) and ``sigma_px`` (the same
    through ``project_jacobian``, in pixels).  The rotation of a Manhattan fit
    is a nuisance and left out.

    Returns
    -------
    dict
        ``rim_theta_deg`` and ``rim_theta_sigma_deg`` (the field angle at the
        circle and its standard error), ``sigma_arcmin_mean``/``_max``,
        ``sigma_px_mean``/``_p95``, ``sigma_px_by_theta`` (its mean per
        field-angle bin, :func:`by_theta`), ``statistical`` (True: residuals
        treated as independent; systematic errors are not in it).
    """
    cov = np.asarray(diagnostics.get("x_cov", []), float)
    lay = diagnostics.get("x_layout") or {}
    nm, nc = int(lay.get("model", 0)), int(lay.get("centre", 0))
    out = {"rim_theta_deg": diagnostics.get("rim_theta_deg"), "statistical": True,
           "centre_refined": bool((diagnostics.get("x_layout") or {}).get("centre"))}
    if cov.size == 0 or nm == 0:
        return out
    cx0, cy0, R = diagnostics["circle"]
    x = np.asarray(diagnostics["x"], float)[:nm + nc]
    C = float(inflate) * cov[:nm + nc, :nm + nc]
    if not nc and centre_sigma_px > 0:  # the centre is the circle's: its uncertainty joins, in units of R
        x = np.concatenate([x, [0.0, 0.0]])
        C = np.block([[C, np.zeros((nm, 2))], [np.zeros((2, nm)), np.eye(2) * (centre_sigma_px / R) ** 2]])
        nc = 2
    px = _frame_grid(lens, n)
    ang = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    rim = np.stack([cx0 + R * np.cos(ang), cy0 + R * np.sin(ang)], 1)
    pts = np.concatenate([px, rim])
    cls = type(lens)

    def rays(xx):
        pp = (cx0 + R * xx[nm], cy0 + R * xx[nm + 1]) if nc else tuple(lens.principal_point)
        if nc and not lay.get("centre"):
            pp = (lens.principal_point[0] + R * xx[nm], lens.principal_point[1] + R * xx[nm + 1])
        d, ok = cls.from_vector(xx[:nm], lens.image_size, pp, R).rays(pts[:, 0], pts[:, 1])
        return d, ok

    d0, ok0 = rays(x)
    G = np.empty((len(pts), 3, len(x)))
    for k in range(len(x)):  # one column per parameter (a handful), vectorised over pixels
        e = np.zeros_like(x)
        e[k] = fd_step * max(1.0, abs(x[k]))
        dp, okp = rays(x + e)
        dm, okm = rays(x - e)
        ok0 &= okp & okm
        G[:, :, k] = (dp - dm) / (2 * e[k])
    cov_d = np.einsum("nik,kl,njl->nij", G, C, G)
    sig_ang = np.sqrt(np.maximum(np.trace(cov_d, axis1=1, axis2=2), 0.0))
    th = field_angle(d0)
    sig_th = np.sqrt(np.maximum(np.einsum("nk,kl,nl->n", _dtheta(d0, G), C, _dtheta(d0, G)), 0.0))
    ok = ok0 & np.all(np.isfinite(G), axis=(1, 2))
    npx = len(px)
    body, rim_ok = ok[:npx], ok[npx:]
    if np.any(rim_ok):
        out["rim_theta_deg"] = float(np.degrees(np.mean(th[npx:][rim_ok])))
        out["rim_theta_sigma_deg"] = float(np.degrees(np.mean(sig_th[npx:][rim_ok])))
    if np.any(body):
        _, Jd, _, jok = lens.project_jacobian(d0[:npx][body])
        cov_p = np.einsum("nai,nij,nbj->nab", Jd[jok], cov_d[:npx][body][jok], Jd[jok])
        sig_px = np.sqrt(np.maximum(np.trace(cov_p, axis1=1, axis2=2), 0.0))
        out.update(sigma_arcmin_mean=float(np.mean(sig_ang[:npx][body]) * ARCMIN),
                   sigma_arcmin_max=float(np.max(sig_ang[:npx][body]) * ARCMIN),
                   sigma_px_mean=float(np.mean(sig_px)), sigma_px_p95=float(np.percentile(sig_px, 95)),
                   sigma_px_by_theta=by_theta(th[:npx][body][jok], sig_px))
    return out

def _dtheta(d, G):
    """d theta / d parameters from the ray derivatives ``G`` (n, 3, p)."""
    rho = np.hypot(d[:, 0], d[:, 1])
    # theta = atan2(rho, z): d theta = (z d rho - rho dz) / (rho^2 + z^2), d rho = (x dx + y dy) / rho
    drho = (d[:, 0, None] * G[:, 0] + d[:, 1, None] * G[:, 1]) / np.maximum(rho, 1e-12)[:, None]
    return (d[:, 2, None] * drho - rho[:, None] * G[:, 2]) / (rho * rho + d[:, 2] * d[:, 2])[:, None]

#: chi-square increase along the valley still consistent with the data (2 sigma)
VALLEY_CHI2 = 4.0

VALLEY_A = np.geomspace(0.5, 2.0, 49)

#: curve points (evenly chosen) on which :func:`family_miss` fits the family along the valley
VALLEY_FAMILY_POINTS = 1500

def structure_pairs(curves, diagnostics):
    """The orthogonal family pairs a fit used, as labels of ``curves``: ``(pairs, family label per curve)``.

    Reads the fit's ``constraints`` (pairs of ``(image, family)``) after its
    ``merged_families`` (one 3D direction, one family); an older fit's
    ``families_used`` means every pair of them.
    """
    groups = np.asarray(getattr(curves, "groups", np.zeros(len(curves), int)), int)
    fams = np.asarray(curves.families, int).copy()
    if not diagnostics.get("manhattan"):
        return [], fams
    if "constraints" not in diagnostics:
        labels = [int(v) for v in diagnostics.get("families_used", []) if np.count_nonzero(fams == v) >= 2]
        return [(a, b) for i, a in enumerate(labels) for b in labels[i + 1:]], fams
    key = {}
    for m in diagnostics.get("merged_families", []):
        key[tuple(m["merged"])] = tuple(m["into"])
    code = {}
    out = -np.ones(len(fams), int)
    for i, (g, f) in enumerate(zip(groups.tolist(), fams.tolist())):
        if f < 0:
            continue
        k = (g, f)
        while k in key:
            k = key[k]
        out[i] = code.setdefault(k, len(code))
    pairs = []
    for c in diagnostics["constraints"]:
        a, b = (tuple(v) for v in c["pair"])
        while a in key:
            a = key[a]
        while b in key:
            b = key[b]
        if a in code and b in code and np.count_nonzero(out == code[a]) >= 2 and np.count_nonzero(out == code[b]) >= 2:
            pairs.append((code[a], code[b]))
    return pairs, out

def valley_probe(lens, curves, diagnostics, prior=None, a_values=VALLEY_A, inflate=1.0, family=None,
                 max_points=VALLEY_FAMILY_POINTS, boards=None, structure=False):
    """How far along the valley ``diag(a, a, 1)`` (:func:`core.geometry.valley_map`) the data let the lens move.

    The one degeneracy of straightness is global and curved, so no local
    covariance sees it: the rays of the fitted curves are mapped along it and
    what can tell ``a`` from 1 is re-evaluated.  Straightness cannot (a linear
    map keeps every great circle; measured in radians it only rescales the
    noise, which is what makes a fit slide), so the chi-square along the
    valley is the orthogonality of the fitted structure's pairs of free
    vanishing directions, ``(asin v_a . v_b)^2 / (s_a^2 + s_b^2)`` with their
    standard errors (:func:`solvers.objective.family_directions`), divided by
    ``inflate`` (correlated residuals), plus a prior ``(theta_deg, sigma_deg)``
    on the field angle at the circle.  That holds for a family flexible
    enough to follow the valley; given ``family`` (the fit's zoo family), the
    valley is also charged what that family cannot follow
    (:func:`family_miss`): a one-parameter lens cannot bend along it, so for
    it straightness does close the valley.  Checkerboards (``boards``, the fit's planar-grid
    term) are charged what their lattices cannot follow (:func:`solvers.grid.grid_chi2`, divided
    by ``inflate`` too).  The admissible interval is where it rises by at most
    :data:`VALLEY_CHI2` (2 sigma), its ends found by bisection.

    Returns
    -------
    dict
        ``a_range`` (the admissible interval of ``a`` around 1),
        ``a_range_open`` (an end reached the grid's edge: "at least"),
        ``valley_px_2sigma`` and ``valley_arcmin_2sigma`` (mean pixel and
        angular displacement of the rays inside the image circle and the
        frame at the interval's farther end), ``valley_px_by_theta`` (that
        pixel displacement per field-angle bin, :func:`by_theta`); with
        ``structure``, ``structure_valley_open``: ``a_range_open`` of the same
        probe without ``family`` and ``prior`` (the structure's and boards' own
        view of the valley), from the same evaluations of their terms.
    """
    cs, d, idx, ids, pts = _curve_rays(lens, curves, diagnostics)
    n_c = len(ids)
    pairs, fams = structure_pairs(cs, diagnostics)
    fams = fams[ids]
    rim = diagnostics.get("rim_theta_deg")
    miss = None if family is None else family_miss(lens, family, pts, d, diagnostics, max_points)
    # the boards' and the pairs' terms, evaluated once per a for both views of the valley
    terms = [functools.cache(t) for t in (grid_chi2(lens, boards, inflate) if boards else None,
                                          _pairs_chi2(d, idx, n_c, fams, pairs, inflate) if pairs else None) if t]

    def chi2(a, alone=False):
        """The valley's charge at ``a``; ``alone``: the structure's and the boards' terms only."""
        c = 0.0 if miss is None or alone else miss(a)
        for term in terms:
            c += term(a)
        if prior is not None and rim is not None and not alone:
            t = math.atan2(a * math.sin(math.radians(rim)), math.cos(math.radians(rim)))
            c += ((math.degrees(t) - prior[0]) / prior[1]) ** 2
        return c

    c0 = chi2(1.0)
    a_lo, open_lo = _valley_end(chi2, c0, a_values, -1)
    a_hi, open_hi = _valley_end(chi2, c0, a_values, +1)
    g = _frame_grid(lens, 48)
    r, rok = lens.unproject(g)
    g, r = g[rok], r[rok]
    worst_px, worst_am, profile = 0.0, 0.0, []
    for a in (a_lo, a_hi):
        q, qok = lens.project(valley_map(r, a))
        if np.any(qok):
            moved = np.hypot(*(q[qok] - g[qok]).T)
            if float(np.mean(moved)) >= worst_px:
                worst_px, profile = float(np.mean(moved)), by_theta(field_angle(r[qok]), moved)
            worst_am = max(worst_am, float(np.mean(ray_angle(r[qok], valley_map(r[qok], a))) * ARCMIN))
    out = {"a_range": [float(a_lo), float(a_hi)], "a_range_open": bool(open_lo or open_hi),
           "valley_px_2sigma": worst_px, "valley_arcmin_2sigma": worst_am, "valley_px_by_theta": profile}
    if structure:
        alone = functools.partial(chi2, alone=True)
        s0 = alone(1.0)
        out["structure_valley_open"] = _reaches_edge(alone, s0, a_values, -1) or _reaches_edge(alone, s0, a_values, +1)
    return out


def _pairs_chi2(d, idx, n_c, fams, pairs, inflate):
    """The structure's term of the valley: the orthogonality of its pairs of free vanishing directions
    from the rays ``d`` mapped to ``a``, in their standard errors, divided by ``inflate``."""
    labels = sorted({f for p in pairs for f in p})
    k = {f: i for i, f in enumerate(labels)}

    def chi2(a):
        v, sig, _ = family_directions(valley_map(d, a), idx, n_c, fams, labels)
        dots = np.array([v[k[f]] @ v[k[g]] for f, g in pairs])
        var = np.array([sig[k[f]] ** 2 + sig[k[g]] ** 2 for f, g in pairs])
        return float(np.sum(np.arcsin(np.clip(dots, -1, 1)) ** 2 / np.maximum(var, 1e-30))) / float(inflate)

    return chi2


def _outward(a_values, direction):
    """The grid's values of ``a`` beyond 1 towards its ``direction`` end, nearest first."""
    return a_values[a_values > 1.0] if direction > 0 else a_values[a_values < 1.0][::-1]


def _valley_end(chi2, c0, a_values, direction):
    """The farthest admissible ``a`` from 1 towards the grid's ``direction`` end, and whether it is the edge:
    walk out until the chi-square rises past the bound, then find the crossing (in log a)."""
    inside = 1.0
    for a in _outward(a_values, direction):
        if chi2(a) - c0 > VALLEY_CHI2:
            return math.exp(_crossing(lambda t: chi2(math.exp(t)) - c0 - VALLEY_CHI2,
                                      math.log(inside), math.log(a))), False
        inside = a
    return inside, True


def _reaches_edge(chi2, c0, a_values, direction):
    """Whether :func:`_valley_end` would reach the grid's edge (no crossing needed to know)."""
    return all(chi2(a) - c0 <= VALLEY_CHI2 for a in _outward(a_values, direction))

def _crossing(f, inside, outside, rel=2.0 ** -12):
    """The end of ``[inside, outside]`` where ``f`` (<= 0 at ``inside``, > 0 at ``outside``) crosses zero, to
    ``rel`` of the interval, on the admissible side: Brent's method, where a smooth chi-square needs a few
    evaluations for what bisection needs twelve (the same end, to ``rel``)."""
    tol = rel * abs(outside - inside)
    try:
        t = brentq(f, inside, outside, xtol=tol, rtol=4 * np.finfo(float).eps)
    except (ValueError, RuntimeError):  # no sign change after all (a non-finite value): bisect
        lo, hi = inside, outside
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if f(mid) <= 0 else (lo, mid)
        return lo
    return t


def family_miss(lens, family, pixels, rays, diagnostics, max_points=VALLEY_FAMILY_POINTS):
    """What the lines charge ``family`` for moving along the valley to ``a``: a function ``a -> chi2``.

    The ``rays`` (by ``lens``) of the fitted curves' points ``pixels`` are mapped by
    :func:`core.geometry.valley_map`; the member of ``family`` nearest to the
    mapped rays at those pixels (:func:`solvers.floor.fit_member`, started at
    the fit, centre free) misses them by ``delta`` (RMS angle).  Had the lens
    been the mapped one, that family could only reach it to within
    ``delta``.  A miss is smooth, like the extraction's own systematic errors
    that make up the fit's residual RMS ``s``, so it is told apart only when
    it is larger than ``s`` itself, not ``s / sqrt(N)``: the charge is
    ``VALLEY_CHI2 (delta / s)^2``, the 2-sigma bound exactly where the miss
    reaches the residual.  A free polynomial follows the valley far within
    ``s`` and its valley stays open; a one-parameter lens misses at once
    (on the axis-aligned room: ``a = 1.01`` costs the equisolid family 8
    arcmin against a 0.5 arcmin residual, the nine-parameter polynomial 0.03).
    The miss is counted above what the same fit gives at ``a = 1``; a fit
    that cannot reproduce the lens (or leaves a tenth of the rays invalid)
    charges nothing, so a failure can only leave the valley open.
    """
    pts, d = np.asarray(pixels, float), np.asarray(rays, float)
    if len(pts) > max_points:
        pick = np.linspace(0, len(pts) - 1, max_points).round().astype(int)
        pts, d = pts[pick], d[pick]
    nm = int((diagnostics.get("x_layout") or {}).get("model", 0))
    x0 = np.asarray(diagnostics.get("x", []), float)[:nm]
    R = float(diagnostics["circle"][2])
    pp = tuple(float(v) for v in lens.principal_point)
    s = max(float(diagnostics.get("residual_rms_arcmin") or 0.0) / ARCMIN, 1e-12)
    fitted = {}  # a -> the member's vector: the fit at a starts from the one at the nearest a done

    def miss2(a):
        target = valley_map(d, a)
        near = min(fitted, key=lambda b: abs(math.log(b / a)), default=None)
        start, k = (x0, None) if near is None else fitted[near]
        m, sol, _ = fit_member(pts, target, family, lens.image_size, (*pp, R), start, True, max_nfev=100,
                               tol=1e-10, centre0=k)
        fitted[a] = (sol.x[:nm], sol.x[nm:])
        b, bok = m.rays(pts[:, 0], pts[:, 1])
        bok &= np.all(np.isfinite(b), axis=1)
        if np.count_nonzero(bok) < 0.9 * len(pts):
            return float("nan")
        return float(np.mean(ray_angle(b[bok], target[bok]) ** 2))

    # the same procedure at a = 1 must give the fit back; where it cannot (a lens at the edge of its
    # family's domain), nothing is charged: the valley is then as open as the structure leaves it
    base = miss2(1.0) if nm else float("nan")
    usable = math.isfinite(base) and base <= s * s
    cache = {}

    def chi2(a):
        if not usable:
            return 0.0
        if a not in cache:
            m2 = miss2(a)
            cache[a] = VALLEY_CHI2 * max(m2 - base, 0.0) / (s * s) if math.isfinite(m2) else 0.0
        return cache[a]

    return chi2

#: the second opinion of a structure solver: another family, one that fits the centre
ALTERNATIVE = {"paper_poly": "kannala_brandt+manhattan"}

ALTERNATIVE_DEFAULT = "paper+manhattan"

def lens_disagreement(a, b, n=48):
    """Mean pixel distance between two lenses over ``a``'s image circle inside the frame, after the best
    rotation between their rays (the frame of an intrinsic calibration is free about the centre)."""
    g = _frame_grid(a, n)
    ra, oka = a.unproject(g)
    rb, okb = b.unproject(g)
    ok = oka & okb
    if np.count_nonzero(ok) < 3:
        return float("inf")
    Q = best_rotation(rb[ok], ra[ok])          # Q rb ~ ra
    q, okq = b.project(ra[ok] @ Q)            # b's pixel of a's ray, in b's frame
    return float(np.mean(np.hypot(*(q[okq] - g[ok][okq]).T))) if np.any(okq) else float("inf")

def credible(chi2, dk):
    """Whether a fit whose sum of squares is ``chi2`` above another's, with ``dk`` more or fewer
    parameters, fits as well: ``chi2 <= 4 + 2 |dk|``."""
    return bool(chi2 <= 4.0 + 2.0 * abs(dk))

def second_opinion(solver, res, inflate, refit):
    """Fit the same curves with another lens family; when it fits them as well (sum of squares within
    ``4 + 2 |p_a - p_b|`` chi-square, residuals ``inflate``-correlated) the two lenses' difference is a
    model uncertainty the statistics do not contain.

    ``refit(solver_name)`` fits the curves of ``res`` with another registered
    solver (the caller's options).  Returns a dict (empty when not applicable).
    """
    fam = res.diagnostics.get("family")
    alt = ALTERNATIVE.get(fam, ALTERNATIVE_DEFAULT)
    if "manhattan" not in solver or alt == solver:
        return {}
    try:
        other = refit(alt)
    except UsageError as e:
        return {"alternative": alt, "alternative_error": str(e)}
    if other.lens is None:
        return {"alternative": alt, "alternative_error": other.diagnostics.get("reason", "no lens")}
    d0, d1 = res.diagnostics, other.diagnostics
    s = max(float(d0.get("residual_rms_arcmin") or 0.0), 1e-9)
    n = int(d0.get("n_points") or 1)
    chi2 = n * (float(d1.get("residual_rms_arcmin") or 0.0) ** 2 - s ** 2) / (s ** 2 * max(float(inflate), 1.0))
    dp = abs(len(d1.get("x", [])) - len(d0.get("x", [])))
    return {"alternative": alt, "alternative_residual_arcmin": d1.get("residual_rms_arcmin"),
            "alternative_chi2": float(chi2), "alternative_credible": credible(chi2, dp),
            "alternative_px": lens_disagreement(res.lens, other.lens)}

def uncertainty_by_theta(obs, rest2=0.0):
    """The stated 2-sigma per field-angle bin, ``[[deg, px], ...]``: twice the statistical sigma and the
    valley's displacement of that bin, with ``rest2`` (the squared model and released-pair terms, known
    only as disc means) added in quadrature to every bin."""
    stat = {row[0]: 2.0 * row[1] for row in obs.get("sigma_px_by_theta") or []}
    valley = {row[0]: row[1] for row in obs.get("valley_px_by_theta") or []}
    return [[t, math.sqrt(stat.get(t, 0.0) ** 2 + valley.get(t, 0.0) ** 2 + rest2)]
            for t in sorted(set(stat) | set(valley))]


def judge(obs, circle_method, circle_measurement, prior):
    """The flags of a result: one line each, with what would settle it."""
    flags = []
    # the 2-sigma uncertainty of the lens, disc mean (px): statistics (inflated for correlated residuals,
    # with the circle's centre), the valley, and the spread of two credible lens families (each one
    # estimate: 2 sigma of either is sqrt 2 times their difference), added in quadrature
    stat = 2.0 * float(obs.get("sigma_px_mean", 0.0) or 0.0)
    valley = float(obs.get("valley_px_2sigma", 0.0) or 0.0)
    model = math.sqrt(2.0) * float(obs.get("alternative_px", 0.0) or 0.0) if obs.get("alternative_credible") else 0.0
    # an enforced orthogonal pair the data contradict when it is released (solvers.fit.release_pairs): the
    # lens without it is the other estimate, counted as a second family is
    cp = obs.get("contradicted_pair") or {}
    released = math.sqrt(2.0) * float(cp.get("released_px", 0.0) or 0.0)
    s2 = math.sqrt(stat ** 2 + valley ** 2 + model ** 2 + released ** 2)
    obs["uncertainty_px_2sigma"] = s2
    obs["uncertainty_px_2sigma_by_theta"] = uncertainty_by_theta(obs, model ** 2 + released ** 2)
    if not np.isfinite(s2) or s2 > MAX_SIGMA2_PX:
        cue = ("another photo of the same camera, or a target tilted against the optical axis"
               if prior is not None else
               "the lens's nominal field of view (--fov DEG), another photo of the same camera, or a target "
               "tilted against the optical axis")
        a_lo, a_hi = obs.get("a_range", (float("nan"), float("nan")))
        sc = float(obs.get("circle_centre_sigma_px", 0.0) or 0.0)
        if sc > 0 and not obs.get("centre_refined"):
            cue += ", or a solver that fits the centre (the principal point is the image circle's, +- %.2g px)" % sc
        alt = f"; {obs['alternative']} differs by {obs['alternative_px']:.3g} px" if model else ""
        if released:
            (ga, fa), (_, fb) = cp["pair"]
            alt += (f"; the families {fa} and {fb} of photo {ga + 1} are held orthogonal, but released they are "
                    f"{cp['angle_deg']:.2f} deg apart (tolerance {cp['tol_deg']:.2g}) and the lens moves by "
                    f"{cp['released_px']:.3g} px")
            cue += ", or a scene whose line families are orthogonal where they look it (a solver without +manhattan)"
        flags.append(f"the lines do not determine the lens: 2-sigma uncertainty {s2:.3g} px (disc mean: "
                     f"statistical {stat:.3g} px, residuals {float(obs.get('residual_correlation', 1.0)):.3g}x "
                     f"correlated; the valley {valley:.3g} px, a in [{a_lo:.3g}, {a_hi:.3g}]"
                     f"{' or wider' if obs.get('a_range_open') else ''}{alt}; rim field angle "
                     f"{obs.get('rim_theta_deg', float('nan')):.2f} deg); would settle it: {cue}")
    if circle_method == "full-frame" and not obs.get("centre_refined"):
        flags.append("full-frame image: the principal point is taken at the frame centre, not measured; would "
                     "settle it: a solver that fits the centre (e.g. --solver kannala_brandt+manhattan) or "
                     "--circle CX,CY,R")
    if circle_method == "full-frame":
        why = (circle_measurement or {}).get("reason") or "no rim in the image"
        if prior is None:
            flags.append(f"full-frame image: no image circle ({why}), so nothing but the lines fixes the field "
                         f"of view; would settle it: the lens's diagonal field of view (--fov DEG)")
    return flags
