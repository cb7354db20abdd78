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
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.errors import UsageError
from core.geometry import (
    ARCMIN,
    best_rotation,
    disc_grid,
    field_angle,
    great_circle_residuals,
    ray_angle,
    valley_map,
)
from solvers import extract, registry
from solvers.circle import circle_tangent, image_circle
from solvers.curves import CurveSet
from solvers.objective import family_directions

DEFAULT_SOLVER = "paper+manhattan"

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
    """The image as an array (any depth, BGR); UsageError when it cannot be read."""
    if not os.path.isfile(path):
        raise UsageError(f"cannot read image {path}: no such file")
    if path.lower().endswith(".exr"):
        os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        raise UsageError(f"cannot read image {path}: not an image OpenCV can decode")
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


def _solve(solver, curves, nominal_fov_deg, max_points_per_curve, prior=None):
    opts = {} if nominal_fov_deg is None else {"nominal_fov_deg": float(nominal_fov_deg)}
    if max_points_per_curve and max_points_per_curve > 0:
        opts["max_points_per_curve"] = int(max_points_per_curve)
    if prior is not None:
        opts["fov_deg"], opts["fov_weight"] = prior
    return registry.solve(solver, curves=curves, **opts)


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


def residual_correlation(lens, curves, diagnostics):
    """How many residuals one independent measurement is worth: ``N / runs`` (at least 1).

    Real line extraction errs smoothly along a curve (a bent board, a soft
    edge), so neighbouring residuals are not independent.  The number of
    runs of one sign along the curves counts the independent pieces; the
    statistical uncertainty is inflated by ``N / runs`` (1 for white noise:
    about two points a run).
    """
    used = diagnostics.get("curves_used")
    cs = curves if used is None else curves.subset(used)
    pts = np.concatenate(cs.curves)
    idx = np.concatenate([np.full(len(c), i) for i, c in enumerate(cs.curves)])
    d, ok = lens.unproject(pts)
    d, idx = d[ok], idx[ok]
    ids, idx = np.unique(idx, return_inverse=True)
    res, _ = great_circle_residuals(d, idx, len(ids))
    sign = np.sign(res)
    runs = len(ids) + int(np.count_nonzero((sign[1:] != sign[:-1]) & (idx[1:] == idx[:-1])))
    # white noise has a run every two points: only what exceeds that is correlation
    return max(1.0, 0.5 * len(res) / max(runs, 1))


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
        ``sigma_px_mean``/``_p95``, ``statistical`` (True: residuals treated as
        independent; systematic errors are not in it).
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
    w, h = lens.image_size
    px = disc_grid(lens, n)
    px = px[(px[:, 0] >= 0) & (px[:, 1] >= 0) & (px[:, 0] <= w - 1) & (px[:, 1] <= h - 1)]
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
                   sigma_px_mean=float(np.mean(sig_px)), sigma_px_p95=float(np.percentile(sig_px, 95)))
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


def valley_probe(lens, curves, diagnostics, prior=None, a_values=VALLEY_A, inflate=1.0):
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
    on the field angle at the circle.  The admissible interval is where it rises by at most
    :data:`VALLEY_CHI2` (2 sigma), its ends found by bisection.

    Returns
    -------
    dict
        ``a_range`` (the admissible interval of ``a`` around 1),
        ``a_range_open`` (an end reached the grid's edge: "at least"),
        ``valley_px_2sigma`` and ``valley_arcmin_2sigma`` (mean pixel and
        angular displacement of the rays inside the image circle and the
        frame at the interval's farther end).
    """
    used = diagnostics.get("curves_used")
    keep = np.arange(len(curves)) if used is None else np.asarray(used, int)
    cs = curves.subset(keep)
    pts = np.concatenate(cs.curves)
    idx = np.concatenate([np.full(len(c), i) for i, c in enumerate(cs.curves)])
    d, ok = lens.unproject(pts)
    d, idx = d[ok], idx[ok]
    ids, idx = np.unique(idx, return_inverse=True)
    n_c = len(ids)
    pairs, fams = structure_pairs(cs, diagnostics)
    fams = fams[ids]
    rim = diagnostics.get("rim_theta_deg")

    def chi2(a):
        c = 0.0
        if pairs:
            labels = sorted({f for p in pairs for f in p})
            v, sig, _ = family_directions(valley_map(d, a), idx, n_c, fams, labels)
            k = {f: i for i, f in enumerate(labels)}
            dots = np.array([v[k[f]] @ v[k[g]] for f, g in pairs])
            var = np.array([sig[k[f]] ** 2 + sig[k[g]] ** 2 for f, g in pairs])
            c += float(np.sum(np.arcsin(np.clip(dots, -1, 1)) ** 2 / np.maximum(var, 1e-30))) / float(inflate)
        if prior is not None and rim is not None:
            t = math.atan2(a * math.sin(math.radians(rim)), math.cos(math.radians(rim)))
            c += ((math.degrees(t) - prior[0]) / prior[1]) ** 2
        return c

    c0 = chi2(1.0)

    def end(direction):
        """The farthest admissible ``a`` from 1 towards the grid's ``direction`` end, and whether it is the edge."""
        grid = a_values[a_values > 1.0] if direction > 0 else a_values[a_values < 1.0][::-1]
        inside = 1.0
        for a in grid:  # walk out until the chi-square rises past the bound, then bisect (in log a)
            if chi2(a) - c0 > VALLEY_CHI2:
                lo, hi = math.log(inside), math.log(a)
                for _ in range(12):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if chi2(math.exp(mid)) - c0 <= VALLEY_CHI2 else (lo, mid)
                return math.exp(lo), False
            inside = a
        return inside, True

    a_lo, open_lo = end(-1)
    a_hi, open_hi = end(+1)
    g = disc_grid(lens, 48)
    w, h = lens.image_size
    g = g[(g[:, 0] >= 0) & (g[:, 1] >= 0) & (g[:, 0] <= w - 1) & (g[:, 1] <= h - 1)]
    r, rok = lens.unproject(g)
    g, r = g[rok], r[rok]
    worst_px, worst_am = 0.0, 0.0
    for a in (a_lo, a_hi):
        q, qok = lens.project(valley_map(r, a))
        if np.any(qok):
            worst_px = max(worst_px, float(np.mean(np.hypot(*(q[qok] - g[qok]).T))))
            worst_am = max(worst_am, float(np.mean(ray_angle(r[qok], valley_map(r[qok], a))) * ARCMIN))
    return {"a_range": [float(a_lo), float(a_hi)], "a_range_open": bool(open_lo or open_hi),
            "valley_px_2sigma": worst_px, "valley_arcmin_2sigma": worst_am}


#: the second opinion of a structure solver: another family, one that fits the centre
ALTERNATIVE = {"paper_poly": "kannala_brandt+manhattan"}
ALTERNATIVE_DEFAULT = "paper+manhattan"


def lens_disagreement(a, b, n=48):
    """Mean pixel distance between two lenses over ``a``'s image circle inside the frame, after the best
    rotation between their rays (the frame of an intrinsic calibration is free about the centre)."""
    w, h = a.image_size
    g = disc_grid(a, n)
    g = g[(g[:, 0] >= 0) & (g[:, 1] >= 0) & (g[:, 0] <= w - 1) & (g[:, 1] <= h - 1)]
    ra, oka = a.unproject(g)
    rb, okb = b.unproject(g)
    ok = oka & okb
    if np.count_nonzero(ok) < 3:
        return float("inf")
    Q = best_rotation(rb[ok], ra[ok])          # Q rb ~ ra
    q, okq = b.project(ra[ok] @ Q)            # b's pixel of a's ray, in b's frame
    return float(np.mean(np.hypot(*(q[okq] - g[ok][okq]).T))) if np.any(okq) else float("inf")


def second_opinion(solver, fitted, res, nominal, max_points_per_curve, inflate):
    """Fit the same curves with another lens family; when it fits them as well (sum of squares within
    ``4 + 2 |p_a - p_b|`` chi-square, residuals ``inflate``-correlated) the two lenses' difference is a
    model uncertainty the statistics do not contain.  Returns a dict (empty when not applicable)."""
    fam = registry.family_of(solver)
    alt = ALTERNATIVE.get(fam, ALTERNATIVE_DEFAULT)
    if "manhattan" not in solver or alt == solver:
        return {}
    try:
        other = _solve(alt, fitted, nominal, max_points_per_curve)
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
            "alternative_chi2": float(chi2), "alternative_credible": bool(chi2 <= 4 + 2 * dp),
            "alternative_px": lens_disagreement(res.lens, other.lens)}


def judge(obs, circle_method, circle_measurement, prior):
    """The flags of a result: one line each, with what would settle it."""
    flags = []
    # the 2-sigma uncertainty of the lens, disc mean (px): statistics (inflated for correlated residuals,
    # with the circle's centre), the valley, and the spread of two credible lens families (each one
    # estimate: 2 sigma of either is sqrt 2 times their difference), added in quadrature
    stat = 2.0 * float(obs.get("sigma_px_mean", 0.0) or 0.0)
    valley = float(obs.get("valley_px_2sigma", 0.0) or 0.0)
    model = math.sqrt(2.0) * float(obs.get("alternative_px", 0.0) or 0.0) if obs.get("alternative_credible") else 0.0
    s2 = math.sqrt(stat ** 2 + valley ** 2 + model ** 2)
    obs["uncertainty_px_2sigma"] = s2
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


def calibrate(image=None, *, images=None, curves=None, solver=DEFAULT_SOLVER, circle="auto", mode="auto", fov_deg=None,
              fov_tol_deg=1.0, nominal_fov_deg=None, min_length_px=None, max_points_per_curve=None, refine=False,
              holdout=0.0, check=True, observe=True, seed=0) -> Calibration:
    """Recover the lens of a fisheye image (or of given curves) from its straight lines.

    Parameters
    ----------
    image : ndarray, optional
        The fisheye image (grey or BGR, any depth). Needed unless ``curves``
        or ``images`` are given.
    images : sequence of ndarray, optional
        Several photos of one camera: one lens is fitted to all of them, each
        photo with its own families and structure (its own rotation); their
        circles are combined (:func:`combine_circles`).
    curves : CurveSet, optional
        Line curves to fit (skips the extraction); their ``circle`` is used
        unless ``circle`` names another.
    solver : str
        A line solver of :data:`solvers.registry.SOLVERS` (default the
        well-posed ``paper+manhattan``; ``paper`` is the paper's own).
    circle : 'auto', 'tangent', (cx, cy, R), 'CX,CY,R' or None
        The image circle: measured (:func:`solvers.circle.image_circle`; a
        circle the evidence does not support makes the image full-frame), the
        paper's tangent method, a given circle, or None to let the extraction
        look for one and fall back to the whole frame.
    mode : 'auto', 'ridge' or 'edge'
        Extraction of thin-line centres or step edges.
    fov_deg, fov_tol_deg : float, optional
        The lens's nominal field of view across the image circle (the frame
        diagonal for a full-frame image), from its data sheet, used as a
        Gaussian prior of standard deviation ``fov_tol_deg`` on the field
        angle at the circle (:func:`prior_weight`). None: no prior.
    nominal_fov_deg : float, optional
        The extraction's and the solver's starting guess and the collapse
        check (None: the solver's default, 185).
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
    observe : bool
        Propagate the fit's uncertainty (:func:`observability`) and flag what
        the data cannot determine (:func:`judge`).
    seed : int
        Seed of the RANSAC steps and of the held-out split.

    Returns
    -------
    Calibration
    """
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
    nominal = nominal_fov_deg if nominal_fov_deg is not None else fov_deg
    t = {}
    t0 = time.perf_counter()
    spec = circle_spec(circle)
    circ, method, measured, flags = None, None, None, []
    if images is not None and spec is not None and (curves is None or isinstance(spec, tuple) or spec == "tangent"
                                                    or curves.circle is None):
        circ, method, measured, flags = combine_circles([find_circle(im, spec, seed) for im in images])
    t["circle_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    extracted = curves is None
    if extracted:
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
    t["lines_s"] = time.perf_counter() - t0

    def fit(cs):
        fitted, held = split_holdout(cs, holdout, seed)
        if check:
            check_degenerate(fitted, solver, _centre(cs, circ))
        res = _solve(solver, fitted, nominal, max_points_per_curve)
        check_fit(res, solver, nominal)
        if fov_deg is not None:
            res = _solve(solver, fitted, nominal, max_points_per_curve,
                         prior=(float(fov_deg), prior_weight(res.diagnostics, fov_tol_deg)))
            check_fit(res, solver, nominal)
        return res, fitted, held

    t0 = time.perf_counter()
    res, fitted, held = fit(curves)
    t["solve_s"] = time.perf_counter() - t0
    first = None
    if refine and extracted:
        t0 = time.perf_counter()
        first = res.diagnostics
        if len(images) == 1:
            curves = extract.refine_with_lens(curves, res.lens, seed=seed)
        else:  # each photo's curves on their own: families never span photos
            curves = CurveSet.concat([extract.refine_with_lens(curves.subset(np.nonzero(curves.groups == g)[0]),
                                                               res.lens, seed=seed)
                                      for g in range(curves.n_groups)])
        res, fitted, held = fit(curves)
        t["refine_s"] = time.perf_counter() - t0
    obs = {}
    if observe:
        t0 = time.perf_counter()
        F = residual_correlation(res.lens, fitted, res.diagnostics)
        sc = float((measured or {}).get("sigma_centre_px", 0.0) or 0.0) if method != "full-frame" else 0.0
        obs = observability(res.lens, res.diagnostics, inflate=F, centre_sigma_px=sc)
        obs.update(residual_correlation=F, circle_centre_sigma_px=sc)
        prior = None if fov_deg is None else (0.5 * float(fov_deg), 0.5 * float(fov_tol_deg))
        obs.update(valley_probe(res.lens, fitted, res.diagnostics, prior, inflate=F))
        obs.update(second_opinion(solver, fitted, res, nominal, max_points_per_curve, F))
        if fov_deg is not None:
            obs["fov_prior_deg"] = [float(fov_deg), float(fov_tol_deg)]
        flags += judge(obs, method, measured, fov_deg)
        t["observe_s"] = time.perf_counter() - t0
    return Calibration(res.lens, res.diagnostics, curves, fitted, held, circ, method, first, t, flags, obs, measured)
