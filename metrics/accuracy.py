"""Accuracy of a recovered lens against the true one.

All functions are pure (no I/O except :func:`plot_valley`), vectorised, and
report angles in arcminutes.

* :func:`angular_error` — angle between the true and the recovered ray of
  every pixel of a dense grid inside the TRUE image circle: mean, p95, max,
  binned by true field angle; raw, or after the best global rotation (the
  solvers' camera frame is only defined up to one).
* :func:`centre_error_px` — distance between the principal points.
* :func:`pixel_error` — the same comparison in pixels: where the recovered
  lens images each true (rotation-aligned) ray, minus the pixel it came from.
* :func:`disc_pixels` — the grid of the true disc, cut at a field angle and
  optionally to the image frame.
* :func:`published_score` — a lens recovered from a real photograph against
  the photo's published calibration (angles and pixels up to 85 deg, centres).
* :func:`spherical_residual` — RMS distance of curve points, mapped by a lens
  to the sphere, to their curves' best great circles.
* :func:`approximation_floor` — the error of the best member of a model
  family fitted directly to the true lens (:func:`solvers.floor.best_member`,
  no lines involved): no solver of that family can beat it.
* :func:`ambiguity_valley` — the objective and the error along the valley
  ``theta -> atan2(a sin theta, cos theta)`` that the great-circle objective
  cannot see; :func:`plot_valley` draws it.
"""
from __future__ import annotations

import math

import numpy as np

from core.geometry import (
    ARCMIN,
    best_rotation,
    disc_grid,
    family_labels,
    field_angle,
    great_circle_residuals,
    orthogonality_residuals,
    ray_angle,
    valley_map,
    vanishing_directions,
)


def angular_error(true_lens, est_lens, n=256, align_rotation=False, bin_deg=10.0, pixels=None, max_field_deg=None):
    """Angle between the true and the recovered ray over the true image circle.

    Parameters
    ----------
    true_lens, est_lens : LensModel
    n : int
        Grid points across the true circle's diameter (see :func:`disc_grid`).
    align_rotation : bool
        First rotate the recovered rays by the best global rotation (Kabsch).
    bin_deg : float
        Width of the field-angle bins (true theta).
    pixels : (M, 2) array or None
        Evaluate at these pixels instead of the grid.
    max_field_deg : float or None
        Only pixels whose true ray is within this angle of the axis.

    Returns
    -------
    dict
        ``mean``, ``p95``, ``max`` (arcmin, over pixels the recovered lens
        maps), ``coverage`` (fraction of grid pixels it maps at all),
        ``n``, ``by_field_angle``: list of ``(lo_deg, hi_deg, mean_arcmin)``,
        ``rotation`` (3x3 list, identity when not aligned).
    """
    px = disc_grid(true_lens, n) if pixels is None else np.asarray(pixels, float)
    a, ok_t = true_lens.unproject(px)
    if max_field_deg is not None:
        ok_t &= np.degrees(field_angle(np.nan_to_num(a))) <= max_field_deg
    b, ok_e = est_lens.unproject(px)
    ok = ok_t & ok_e
    Q = np.eye(3)
    if align_rotation and np.count_nonzero(ok) >= 3:
        Q = best_rotation(b[ok], a[ok])
        b = b @ Q.T
    ang = ray_angle(a[ok], b[ok]) * ARCMIN
    th = np.degrees(field_angle(a[ok]))
    edges = np.arange(0.0, np.degrees(true_lens.theta_max) + bin_deg, bin_deg)
    edges[-1] = max(edges[-1], np.degrees(true_lens.theta_max))
    bins = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (th >= lo) & (th < hi if hi < edges[-1] else th <= hi + 1e-9)
        bins.append((float(lo), float(min(hi, np.degrees(true_lens.theta_max))),
                     float(np.mean(ang[sel])) if np.any(sel) else float("nan")))
    nan = float("nan")
    return {"mean": float(np.mean(ang)) if ang.size else nan,
            "p95": float(np.percentile(ang, 95)) if ang.size else nan,
            "max": float(np.max(ang)) if ang.size else nan,
            "coverage": float(np.count_nonzero(ok) / max(np.count_nonzero(ok_t), 1)),
            "n": int(np.count_nonzero(ok)), "by_field_angle": bins, "rotation": Q.tolist()}


def centre_error_px(true_lens, est_lens):
    """Distance (px) between the true and the recovered principal point."""
    (a, b), (c, d) = true_lens.principal_point, est_lens.principal_point
    return float(math.hypot(c - a, d - b))


def disc_pixels(true_lens, n=256, max_field_deg=None, in_frame=False):
    """The :func:`disc_grid` pixels of the true lens, cut at a field angle and to the frame.

    Parameters
    ----------
    true_lens : LensModel
    n : int
        Grid points across the true circle's diameter.
    max_field_deg : float or None
        Keep pixels whose true ray is at most this far from the axis (deg).
    in_frame : bool
        Keep only pixels inside the image rectangle (``-0.5 <= u <= w - 0.5``,
        ``-0.5 <= v <= h - 0.5``): a calibration fitted to a photograph says
        nothing about the disc beyond its frame.

    Returns
    -------
    (M, 2) float array of pixels.
    """
    px = disc_grid(true_lens, n)
    keep = np.ones(len(px), bool)
    if max_field_deg is not None:
        a, ok = true_lens.unproject(px)
        keep &= ok & (np.degrees(field_angle(np.nan_to_num(a))) <= max_field_deg)
    if in_frame:
        w, h = true_lens.image_size
        keep &= (px[:, 0] >= -0.5) & (px[:, 0] <= w - 0.5) & (px[:, 1] >= -0.5) & (px[:, 1] <= h - 0.5)
    return px[keep]


def rotation_angle_deg(Q):
    """Angle (deg) of the rotation matrix ``Q`` (0 for the identity; ``atan2``, exact near 0)."""
    Q = np.asarray(Q, float)
    s = 0.5 * np.linalg.norm([Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]])
    return float(np.degrees(math.atan2(s, 0.5 * (float(np.trace(Q)) - 1.0))))


def pixel_error(true_lens, est_lens, n=256, align_rotation=True, max_field_deg=85.0, pixels=None):
    """Pixel distance between each pixel and where the recovered lens images its true ray.

    For each pixel ``p`` with true ray ``a`` the error is
    ``|est.project(Q^T a) - p|``, ``Q`` the best global rotation of
    :func:`angular_error` (``Q b ~ a`` for the recovered rays ``b``; the
    identity when not aligned): the image-space size of the angular error.

    Parameters
    ----------
    true_lens, est_lens : LensModel
    n : int
        Grid points across the true circle's diameter (see :func:`disc_grid`).
    align_rotation : bool
        Compare after the best global rotation (an intrinsic calibration
        leaves the camera frame's rotation free).
    max_field_deg : float or None
        Only pixels whose true ray is within this angle of the axis (deg).
    pixels : (M, 2) array or None
        Evaluate at these pixels instead of the grid.

    Returns
    -------
    dict
        ``mean``, ``p95``, ``max`` (px, over the pixels whose aligned ray the
        recovered lens can project), ``coverage`` (that fraction of the
        pixels scored), ``n``, ``rotation`` (3x3 list) and ``rotation_deg``
        (its angle).
    """
    px = disc_grid(true_lens, n) if pixels is None else np.asarray(pixels, float).reshape(-1, 2)
    a, ok_t = true_lens.unproject(px)
    if max_field_deg is not None:
        ok_t &= np.degrees(field_angle(np.nan_to_num(a))) <= max_field_deg
    px, a = px[ok_t], a[ok_t]
    nan = float("nan")
    if not len(px):
        return {"mean": nan, "p95": nan, "max": nan, "coverage": 0.0, "n": 0, "rotation": np.eye(3).tolist(),
                "rotation_deg": 0.0}
    Q = np.eye(3)
    if align_rotation:
        Q = np.asarray(angular_error(true_lens, est_lens, align_rotation=True, pixels=px)["rotation"])
    q, ok_e = est_lens.project(a @ Q)  # rows: (Q^T a)^T
    d = np.hypot(q[ok_e, 0] - px[ok_e, 0], q[ok_e, 1] - px[ok_e, 1])
    return {"mean": float(np.mean(d)) if d.size else nan,
            "p95": float(np.percentile(d, 95)) if d.size else nan,
            "max": float(np.max(d)) if d.size else nan,
            "coverage": float(np.count_nonzero(ok_e) / len(px)), "n": int(d.size), "rotation": Q.tolist(),
            "rotation_deg": rotation_angle_deg(Q)}


def published_score(published, est_lens, circle=None, n=256, max_field_deg=85.0, in_frame=True):
    """Score a lens recovered from a real photograph against its published calibration.

    Both errors are taken after the best global rotation (a published
    intrinsic calibration fixes no camera rotation; OCamCalib's affine part
    can carry one about the axis), over the published lens's disc up to
    ``max_field_deg`` and, by default, inside the image frame
    (:func:`disc_pixels`).

    Parameters
    ----------
    published : LensModel
        The published calibration (e.g. :func:`core.lens.load_ocamcalib` with
        a FOV that covers ``2 max_field_deg``).
    est_lens : LensModel
        The recovered lens.
    circle : (cx, cy, R) or None
        The image circle the pipeline found (scored against the published
        principal point when given).
    n : int
        Grid points across the published circle's diameter.
    max_field_deg : float
        Field angle (deg) the scoring stops at.
    in_frame : bool
        Score only pixels inside the image.

    Returns
    -------
    dict
        ``centre_err_px`` (recovered vs published principal point),
        ``circle_centre_err_px`` (circle centre vs published principal point,
        None without a circle), ``mean_pub_arcmin``, ``p95_pub_arcmin``,
        ``mean_pub_px``, ``p95_pub_px``, ``coverage_pub`` (fraction of the
        scored pixels the recovered lens maps), ``rotation_pub_deg`` (angle of
        the aligning rotation), ``n_pub`` (pixels scored).
    """
    px = disc_pixels(published, n, max_field_deg=max_field_deg, in_frame=in_frame)
    ea = angular_error(published, est_lens, align_rotation=True, pixels=px)
    ep = pixel_error(published, est_lens, align_rotation=True, max_field_deg=None, pixels=px)
    cc = None
    if circle is not None:
        (pu, pv), (cu, cv) = published.principal_point, circle[:2]
        cc = float(math.hypot(cu - pu, cv - pv))
    return {"centre_err_px": centre_error_px(published, est_lens), "circle_centre_err_px": cc,
            "mean_pub_arcmin": ea["mean"], "p95_pub_arcmin": ea["p95"],
            "mean_pub_px": ep["mean"], "p95_pub_px": ep["p95"], "coverage_pub": ea["coverage"],
            "rotation_pub_deg": rotation_angle_deg(ea["rotation"]), "n_pub": len(px)}


def curve_rays(lens, curves):
    """Rays of every curve point by ``lens``: ``(rays (N,3), curve index (N,), valid (N,))``."""
    pts = np.concatenate(curves.curves)
    idx = np.concatenate([np.full(len(c), i) for i, c in enumerate(curves.curves)])
    d, ok = lens.unproject(pts)
    return d, idx, ok


def great_circle_distances(rays, idx, n_curves):
    """Distance (rad) of each ray to the best great circle of its curve (``asin |p.n|``)."""

    res, _ = great_circle_residuals(rays, idx, n_curves)
    return np.abs(res)


def spherical_residual(lens, curves):
    """RMS (arcmin) spherical distance of curve points to their curves' great circles.

    Points the lens cannot map (outside its field of view) are left out;
    each curve's pole is fitted to its own mapped points.

    Parameters
    ----------
    lens : LensModel
    curves : CurveSet

    Returns
    -------
    float
    """
    d, idx, ok = curve_rays(lens, curves)
    if not np.any(ok):
        return float("nan")
    keep_idx = idx[ok]
    labels, inv = np.unique(keep_idx, return_inverse=True)
    res = great_circle_distances(d[ok], inv, len(labels))
    return float(np.sqrt(np.mean(res * res)) * ARCMIN)


def ambiguity_valley(true_lens, curves, a_values=None, n=128):
    """The great-circle objective and the lens error along the valley.

    For each ``a`` the lens ``theta -> atan2(a sin theta, cos theta)`` (the
    true lens followed by ``M = diag(a, a, 1)``) maps the curves to the
    sphere.  M keeps planes through the origin, so on noise-free curves the
    great-circle residual does not change, while the lens error grows.  The
    Manhattan residual (pairwise orthogonality of the families' vanishing
    directions) does change unless the camera is aligned with the room.

    Parameters
    ----------
    true_lens : LensModel
    curves : CurveSet
    a_values : sequence of float, default ``geomspace(0.5, 2, 13)``
    n : int
        Grid for the angular error.

    Returns
    -------
    list of dict
        Per ``a``: ``a``, ``residual_rms_arcmin``, ``objective`` (sum of
        squared distances, rad^2), ``orthogonality_max_arcmin`` (NaN with
        fewer than three families), ``error_mean_arcmin``,
        ``error_max_arcmin``, ``theta45_deg`` (where 45 deg goes),
        ``rim_deg`` (where the rim goes).
    """

    a_values = np.geomspace(0.5, 2.0, 13) if a_values is None else np.asarray(a_values, float)
    d, idx, ok = curve_rays(true_lens, curves)
    d, idx = d[ok], idx[ok]
    labels_c, inv = np.unique(idx, return_inverse=True)
    fams = np.asarray(curves.families)[labels_c]
    labels = family_labels(fams)
    px = disc_grid(true_lens, n)
    g, gok = true_lens.unproject(px)
    g = g[gok]
    out = []
    for a in a_values:
        dm = valley_map(d, a)
        res, poles = great_circle_residuals(dm, inv, len(labels_c))
        orth = float("nan")
        if len(labels) >= 3:
            vd = vanishing_directions(poles, fams, labels)
            orth = float(np.max(np.abs(orthogonality_residuals(vd))) * ARCMIN)
        ang = ray_angle(g, valley_map(g, a)) * ARCMIN
        t = true_lens.theta_max
        out.append({"a": float(a), "residual_rms_arcmin": float(np.sqrt(np.mean(res ** 2)) * ARCMIN),
                    "objective": float(np.sum(res ** 2)), "orthogonality_max_arcmin": orth,
                    "error_mean_arcmin": float(np.mean(ang)), "error_max_arcmin": float(np.max(ang)),
                    "theta45_deg": float(np.degrees(math.atan2(a * math.sin(math.pi / 4), math.cos(math.pi / 4)))),
                    "rim_deg": float(np.degrees(math.atan2(a * math.sin(t), math.cos(t)) % (2 * math.pi)))})
    return out


def plot_valley(records, path, title="the great-circle objective along the valley"):
    """Write a PNG of :func:`ambiguity_valley` records (objective, orthogonality, error vs a).

    Parameters
    ----------
    records : list of dict
    path : str or path-like
    title : str

    Returns
    -------
    str : the path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = [r["a"] for r in records]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    floor = 1e-12
    ax.semilogy(a, [max(r["residual_rms_arcmin"], floor) for r in records], "o-", label="great-circle residual RMS")
    ax.semilogy(a, [max(r["orthogonality_max_arcmin"], floor) for r in records], "s-",
                label="Manhattan: max |v_a.v_b| (asin)")
    ax.semilogy(a, [max(r["error_mean_arcmin"], floor) for r in records], "^-", label="lens error, mean")
    ax.set_xscale("log")
    ax.set_xlabel("a   (theta -> atan2(a sin theta, cos theta))")
    ax.set_ylabel("arcmin")
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return str(path)


def approximation_floor(true_lens, best, reason=""):
    """Score the best member of a family (:func:`solvers.floor.best_member`) against the true lens.

    Returns
    -------
    dict
        ``mean``, ``p95``, ``max``, ``coverage`` (arcmin / fraction), ``lens``
        (``best``), ``reason``; NaN when no valid member exists (``best`` None).
    """
    if best is None:
        return {"mean": float("nan"), "p95": float("nan"), "max": float("nan"), "lens": None, "reason": reason}
    e = angular_error(true_lens, best)
    return {"mean": e["mean"], "p95": e["p95"], "max": e["max"], "coverage": e["coverage"], "lens": best,
            "reason": reason}
