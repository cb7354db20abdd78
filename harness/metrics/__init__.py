"""Metrics: calibration accuracy (:mod:`.accuracy`) and image artefacts —
PSNR / SSIM (:mod:`.image`), the mosaic index (:mod:`.mosaic`), the flicker
index and tOF (:mod:`.flicker`), the scale sweep (:mod:`.sweep`) and its
figures (:mod:`.figures`)."""
from .flicker import flicker_index, flicker_index_matched, tof
from .image import mosaic_index, psnr, ssim
from .sweep import SweepCase, default_cases, run_scale_sweep

__all__ = ["psnr", "ssim", "mosaic_index", "flicker_index", "flicker_index_matched", "tof",
           "run_scale_sweep", "SweepCase", "default_cases"]
