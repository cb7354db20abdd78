"""The oracle resampler: a reference each method can fairly be held to.

Bilinear interpolation at ``n`` times the output resolution, then an
``n x n`` area average::

    n = clip(ceil(4 / scale), 2, 16)

with ``scale`` the view's output scale (:func:`correction.magnification`).
The fine view is the same view at ``n`` times the size, so its pixels tile
each output pixel exactly (``n`` sub-pixels per axis at
``u + (i + 0.5) / n - 0.5``, OpenCV centres), and every sub-pixel is mapped
exactly through the lens.  Under minification it samples the fisheye at
4 points per fisheye pixel and box-filters over the output pixel (the
antialiasing a resampler can afford with no other trick); under
magnification it is bilinear with a 2 x 2 box, so it is never sharper than
bilinear.  It is a reference, not a method: slow (``n^2`` map entries per
output pixel), and left out of :data:`correction.METHODS`.

The flicker measure (:func:`metrics.flicker.subpixel_flicker`) and the
report's PSNR / SSIM against it (``psnr_oracle``, ``ssim_oracle``: the
resampler's own error, without the detail the fisheye never had) use it.
"""
from __future__ import annotations

import math

import numpy as np

from core.errors import UsageError
from core.views import View
from correction.maps import build_map, centre_magnification
from correction.methods import apply_map, prepare_image

#: the oracle's sub-pixel factor is clip(ceil(ORACLE_FINE / scale), ORACLE_MIN, ORACLE_MAX)
ORACLE_FINE, ORACLE_MIN, ORACLE_MAX = 4.0, 2, 16


def oracle_factor(scale: float) -> int:
    """Sub-pixels per output pixel side of the oracle at output ``scale``: ``clip(ceil(4 / scale), 2, 16)``.

    The ceiling is taken of ``4 / scale - 0.05``, so that a view whose
    achieved scale is a whole-pixel rounding below the nominal one (1 %
    at 100 px wide) gets the nominal factor (4 at 1x, not 5).
    """
    scale = float(scale)
    if not (scale > 0 and math.isfinite(scale)):
        raise UsageError(f"scale must be > 0, got {scale:g}")
    return int(min(ORACLE_MAX, max(ORACLE_MIN, math.ceil(ORACLE_FINE / scale - 0.05))))


def oracle_correct(image, lens, view: View, n: int | None = None, fill=0, grey: bool = False):
    """The oracle resampler's output of ``image`` in ``view``: bilinear at ``n`` x, ``n x n`` area average.

    Parameters
    ----------
    image : (h, w) or (h, w, c) array
        The fisheye image (``(w, h) == lens.image_size``).
    lens : core.lens.LensModel
    view : core.views.View
        The output geometry.
    n : int, optional
        Sub-pixels per side; default :func:`oracle_factor` of the view's
        centre scale (:func:`correction.centre_magnification`).
    fill : scalar
        Value of output pixels none of whose sub-pixels the lens sees.
    grey : bool
        Convert BGR(A) to grey first.

    Returns
    -------
    out : (H, W[, c]) float32
        The mean of the valid sub-pixels' bilinear samples (a sub-pixel the
        lens does not see does not count).
    valid : (H, W) bool
        The output view's own validity (:attr:`correction.Map.valid` of
        ``view``), as every method reports it.
    """
    if n is None:
        n = oracle_factor(centre_magnification(lens, view))
    n = int(n)
    if n < 1:
        raise UsageError(f"oracle sub-pixel factor must be >= 1, got {n}")
    img = prepare_image(image, lens, grey).astype(np.float32, copy=False)
    w, h = view.size
    fine = build_map(lens, view.resized(w * n, h * n))
    s = apply_map(img, fine, "bilinear", 0).astype(np.float32)
    s = s.reshape(h * n, w * n, -1)                           # a channel axis, also for grey
    ok = fine.valid.astype(np.float32)
    acc = (s * ok[..., None]).reshape(h, n, w, n, s.shape[2]).sum(axis=(1, 3))
    cnt = ok.reshape(h, n, w, n).sum(axis=(1, 3))[..., None]
    out = np.where(cnt > 0, acc / np.maximum(cnt, 1.0), np.float32(fill)).astype(np.float32)
    if img.ndim == 2:
        out = out[..., 0]
    return out, build_map(lens, view).valid


__all__ = ["ORACLE_FINE", "ORACLE_MAX", "ORACLE_MIN", "oracle_correct", "oracle_factor"]
