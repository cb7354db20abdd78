"""Metrics, pure scoring functions: calibration accuracy (:mod:`.accuracy`) and
image artefacts — PSNR / SSIM (:mod:`.image`), the mosaic index
(:mod:`.mosaic`), the flicker index and tOF (:mod:`.flicker`) — and their
figures (:mod:`.figures`).  The scale sweep that loops over them is
:mod:`harness.runner.sweep`."""
from metrics.flicker import flicker_index, flicker_index_matched, tof
from metrics.image import mosaic_index, psnr, ssim

__all__ = ["psnr", "ssim", "mosaic_index", "flicker_index", "flicker_index_matched", "tof"]
