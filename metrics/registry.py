"""The metric registry: what every measured quantity is called, in what unit,
which way is better, how much it may drift, and what the ground truth scores.

Every consumer reads it: the report's tables (:data:`TABLES`, column headers
from :attr:`Metric.label`), the results CSV (column order), the report's
figures (:attr:`Metric.title`, :attr:`Metric.log`, :attr:`Metric.gt`), the
regression gate (:data:`GATED`, :attr:`Metric.better`, :attr:`Metric.tol_abs`,
:attr:`Metric.tol_rel`) and the correction task (:data:`RECORDED`, what it
keeps of its scale-sweep record).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    """One measured quantity.

    Attributes
    ----------
    name : str
        Record key.
    label : str
        Short column header of the report's tables.
    unit : str
        Unit (``""`` for a pure number).
    better : str or None
        ``"lower"``, ``"higher"``, or None (a description, not a score).
    tol_abs, tol_rel : float or None
        Gate tolerance: a regression is worse than the baseline by more than
        ``max(tol_abs, tol_rel * |baseline|)`` (None: not gated).
    gt : str, float or None
        The ground truth's own value: the record key holding it (a floor
        measured per case, e.g. ``mosaic_gt``), a constant, or None.
    title : str
        Long description (figure titles and axes).
    log : bool
        Draw on a log axis.
    reference : str
        What ``gt`` is the value of (figure legends): the ground truth, or
        the oracle resampler for the metrics measured against it.
    """

    name: str
    label: str
    unit: str = ""
    better: str | None = None
    tol_abs: float | None = None
    tol_rel: float | None = None
    gt: str | float | None = None
    title: str = ""
    log: bool = False
    reference: str = "ground truth"


_ALL = [
    # calibration
    Metric("centre_err_px", "centre err px", "px", "lower", 0.1, 0.3, 0.0, "optical-centre error"),
    Metric("mean_arcmin", "mean ′", "arcmin", "lower", 0.25, 0.3, 0.0, "mean angular error", log=True),
    Metric("p95_arcmin", "p95 ′", "arcmin", "lower", 0.5, 0.3, 0.0, "95th-percentile angular error", log=True),
    Metric("max_arcmin", "max ′", "arcmin", "lower", title="largest angular error", log=True),
    Metric("mean_aligned_arcmin", "mean ′ (rot.-aligned)", "arcmin", "lower",
           title="mean angular error after the best rotation", log=True),
    Metric("residual_fit_arcmin", "resid. fit ′", "arcmin", "lower",
           title="spherical residual of the fitted curves"),
    Metric("residual_held_arcmin", "resid. held-out ′", "arcmin", "lower",
           title="spherical residual of the held-out curves"),
    Metric("floor_arcmin", "floor ′", "arcmin", None,
           title="approximation floor of the solver's model family"),
    Metric("solve_time_s", "time s", "s", "lower", title="solver time"),
    # circle
    Metric("radius_err_px", "radius err px", "px", "lower", 0.1, 0.3, 0.0, "image-circle radius error"),
    Metric("method_time_s", "time s", "s", "lower", title="method time"),
    # correction
    Metric("psnr", "PSNR dB", "dB", "higher", 0.5, 0.0, None, "PSNR vs ground truth (dB)"),
    Metric("ssim", "SSIM", "", "higher", 0.01, 0.0, 1.0, "SSIM vs ground truth"),
    Metric("psnr_oracle", "PSNR vs oracle dB", "dB", "higher", 0.5, 0.0, None,
           "PSNR vs the oracle resampler (dB): the resampler's own error"),
    Metric("ssim_oracle", "SSIM vs oracle", "", "higher", None, None, 1.0, "SSIM vs the oracle resampler",
           reference="oracle"),
    Metric("mosaic", "mosaic", "", "lower", gt="mosaic_gt", title="mosaic index", log=True),
    Metric("mosaic_gt", "mosaic GT", "", None, title="the ground truth's own mosaic index", log=True),
    Metric("mosaic_ratio", "mosaic ratio", "", "lower", 0.05, 0.1, 1.0, "mosaic index / ground truth's",
           log=True),
    Metric("flicker", "flicker F", "", "lower", gt="flicker_oracle",
           title="pan flicker F (share of frame change above 0.5 cycles/px)", reference="oracle"),
    Metric("flicker_oracle", "oracle F", "", None, title="the oracle resampler's pan flicker F"),
    Metric("flicker_ratio", "flicker ratio", "", "lower", 0.05, 0.1, 1.0, "pan flicker F / oracle's",
           log=True, reference="oracle"),
    # diagnostics: the excess formula against ground-truth sequences (charges blur; metrics.flicker)
    Metric("flicker_excess", "flicker excess", "", "lower", gt=0.0,
           title="flicker excess vs GT sequence (charges blur; mean, [0,1] units)"),
    Metric("flicker_gt_change", "GT frame change", "", None, title="the ground truth's mean frame change"),
    Metric("flicker_excess_ratio", "excess ratio", "", "lower", gt=1.0,
           title="flicker excess ratio (÷ GT change; charges blur)"),
    Metric("flicker_change", "frame change", "", None, title="the correction's mean frame change"),
    Metric("flicker_change_ratio", "frame change ratio", "", None, gt=1.0,
           title="frame change / ground truth's"),
    Metric("flicker_matched_ratio", "blur-matched", "", "lower", gt=1.0,
           title="blur-matched excess ratio (1 = ground truth)"),
    Metric("pan_excess_ratio", "pan excess ratio", "", "lower", gt=1.0,
           title="excess ratio of a perspective pan (1 = ground truth; charges blur)"),
    Metric("magnification_median", "median magnification", "", None,
           title="median magnification over the scored pixels"),
    # real photographs, against the published calibration (over its disc up to 85 deg inside the frame,
    # rotation-aligned); not gated (GATED has no "real"): the tolerances are those a gate would use
    Metric("circle_centre_err_px", "circle centre err px", "px", "lower", 0.5, 0.3, 0.0,
           "image-circle centre vs the published principal point"),
    Metric("mean_pub_arcmin", "mean ′ vs published", "arcmin", "lower", 1.0, 0.3, 0.0,
           "mean angular error vs the published calibration (rot.-aligned, <= 85 deg)", log=True),
    Metric("p95_pub_arcmin", "p95 ′ vs published", "arcmin", "lower", 2.0, 0.3, 0.0,
           "95th-percentile angular error vs the published calibration (rot.-aligned, <= 85 deg)", log=True),
    Metric("mean_pub_px", "mean px vs published", "px", "lower", 0.1, 0.3, 0.0,
           "mean pixel error vs the published calibration (rot.-aligned, <= 85 deg)", log=True),
    Metric("p95_pub_px", "p95 px vs published", "px", "lower", 0.2, 0.3, 0.0,
           "95th-percentile pixel error vs the published calibration (rot.-aligned, <= 85 deg)", log=True),
    Metric("rotation_pub_deg", "rotation °", "deg", None,
           title="angle of the rotation aligning the recovered rays with the published ones"),
    Metric("rim_theta_deg", "rim θ °", "deg", None,
           title="recovered field angle at the image circle (the pipeline's observability)"),
    Metric("rim_theta_sigma_deg", "rim θ σ °", "deg", "lower",
           title="standard error of the field angle at the image circle (the pipeline's observability)"),
    # the second reference: the camera's published board corners refitted, outliers rejected (solvers.reference)
    Metric("mean_ref_px", "mean px vs corner refit", "px", "lower", 0.1, 0.3, 0.0,
           "mean pixel error vs the published corners' outlier-rejected refit (rot.-aligned, <= 85 deg)", log=True),
    Metric("board_rms_px", "board rms px", "px", "lower", 0.05, 0.3, 0.0,
           "RMS reprojection error of the photo's published board corners under the recovered lens (each "
           "board's pose fitted); the published lens's own is board_rms_published_px"),
    Metric("board_rms_published_px", "board rms px (published)", "px", None,
           title="RMS reprojection error of the photo's published board corners under the published lens"),
    Metric("stated_2sigma_px", "stated 2σ px", "px", None,
           title="the pipeline's stated 2-sigma uncertainty of the lens (disc mean px): it covers the row "
                 "when the mean px error is at most this"),
]

#: every metric by record key, in registry order
METRICS: dict[str, Metric] = {m.name: m for m in _ALL}

#: the report's table columns per task kind
TABLES = {
    "calibration": ("centre_err_px", "mean_arcmin", "p95_arcmin", "max_arcmin", "mean_aligned_arcmin",
                    "residual_fit_arcmin", "residual_held_arcmin", "floor_arcmin", "solve_time_s"),
    "correction": ("psnr", "ssim", "psnr_oracle", "ssim_oracle", "mosaic", "mosaic_gt", "mosaic_ratio", "flicker",
                   "flicker_oracle", "flicker_ratio"),
    "circle": ("centre_err_px", "radius_err_px", "method_time_s"),
    "real": ("circle_centre_err_px", "mean_pub_arcmin", "p95_pub_arcmin", "mean_pub_px", "p95_pub_px",
             "stated_2sigma_px", "rim_theta_deg", "rim_theta_sigma_deg", "mean_ref_px", "board_rms_px",
             "board_rms_published_px"),
    # a render scored as a photo (the same columns as "real": the reference is the true lens)
    "realistic": ("circle_centre_err_px", "mean_pub_arcmin", "p95_pub_arcmin", "mean_pub_px", "p95_pub_px",
                  "stated_2sigma_px", "rim_theta_deg", "rim_theta_sigma_deg"),
}

#: the metrics the regression gate tracks per task kind (tolerances on each :class:`Metric`)
GATED = {
    "calibration": ("mean_arcmin", "p95_arcmin", "centre_err_px"),
    "circle": ("centre_err_px", "radius_err_px"),
    "correction": ("psnr", "ssim", "psnr_oracle", "mosaic_ratio", "flicker_ratio"),
}

#: what a task keeps of its measurement (correction: of its scale-sweep record)
RECORDED = {
    "correction": ("psnr", "ssim", "psnr_oracle", "ssim_oracle", "mosaic", "mosaic_gt", "mosaic_ratio", "flicker",
                   "flicker_oracle", "flicker_ratio", "flicker_excess", "flicker_gt_change", "flicker_excess_ratio",
                   "flicker_change", "flicker_change_ratio", "flicker_matched_ratio", "pan_excess_ratio",
                   "magnification_median"),
}

#: the metrics the report draws against output scale
SCALE_FIGURES = ("psnr", "psnr_oracle", "ssim", "mosaic_ratio", "flicker", "flicker_ratio")

#: the paper's two claims at a glance (:func:`reports.figures.claims_figure`)
CLAIMS_FIGURE = ("mosaic_ratio", "flicker")


def metric(name: str) -> Metric:
    """The :class:`Metric` of ``name`` (a bare one, labelled by its name, if unregistered)."""
    return METRICS.get(name) or Metric(name, name, title=name)


def labels(names) -> list[str]:
    """The table headers of ``names``."""
    return [metric(n).label for n in names]


def tracked(kind: str) -> dict:
    """``{metric: (better, tol_abs, tol_rel)}`` the gate tracks for task ``kind``."""
    return {n: (METRICS[n].better, METRICS[n].tol_abs, METRICS[n].tol_rel) for n in GATED.get(kind, ())}


__all__ = ["CLAIMS_FIGURE", "GATED", "METRICS", "RECORDED", "SCALE_FIGURES", "TABLES", "Metric", "labels", "metric", "tracked"]
