"""Metrics, pure scoring functions: calibration accuracy (:mod:`.accuracy`) and
image artefacts — PSNR / SSIM (:mod:`.image`), the mosaic index
(:mod:`.mosaic`), the flicker index and tOF (:mod:`.flicker`) — and the
metric registry (:mod:`.registry`: names, labels, units, better direction,
gate tolerances, ground-truth keys).  The scale sweep that loops over them
is :mod:`harness.runner.sweep`; tables and figures are :mod:`reports`."""
from metrics.flicker import flicker_index, flicker_index_matched, tof
from metrics.image import psnr, ssim
from metrics.mosaic import mosaic_details, mosaic_index
from metrics.registry import METRICS

__all__ = ["psnr", "ssim", "mosaic_index", "mosaic_details", "flicker_index", "flicker_index_matched", "tof",
           "METRICS"]
