"""Full-reference image metrics against a ground-truth render of the same view.

Both images must be renders of the *same* output view at the *same* size
with the same pixel-centre convention (OpenCV: integer = pixel centre); a
half-pixel shift between them dominates every full-reference score.

Images are float arrays in ``[0, 1]``, grey ``(h, w)`` or colour
``(h, w, c)``.  ``valid`` is an optional ``(h, w)`` boolean mask (pixels the
correction could fill and the reference covers); non-finite pixels of either
image are treated as invalid too.  The mosaic index is :mod:`metrics.mosaic`.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

#: SSIM constants of Wang et al. 2004: K1, K2, Gaussian window size and sigma.
SSIM_K1, SSIM_K2, SSIM_WIN, SSIM_SIGMA = 0.01, 0.03, 11, 1.5


def as_float_image(img, name="image") -> np.ndarray:
    """``img`` as float64 with a channel axis: ``(h, w, c)``.

    Accepts ``(h, w)`` or ``(h, w, c)``; integer images are *not* rescaled
    (pass floats in [0, 1]).
    """
    a = np.asarray(img, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3:
        raise ValueError(f"{name} must be (h, w) or (h, w, c), got shape {np.shape(img)}")
    return a


def joint_valid(a, b, valid=None) -> np.ndarray:
    """Boolean ``(h, w)`` mask: ``valid`` (if given) and every channel of both images finite."""
    ok = np.all(np.isfinite(a), axis=2) & np.all(np.isfinite(b), axis=2)
    if valid is not None:
        v = np.asarray(valid, bool)
        if v.shape != ok.shape:
            raise ValueError(f"valid must have shape {ok.shape}, got {v.shape}")
        ok &= v
    return ok


def _pair(a, b, valid):
    a = as_float_image(a, "a")
    b = as_float_image(b, "b")
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    return a, b, joint_valid(a, b, valid)


def psnr(a, b, valid=None, peak=1.0) -> float:
    """Peak signal-to-noise ratio over valid pixels, in dB.

    ``PSNR = 10 log10(peak^2 / MSE)``, ``MSE = mean over valid pixels and
    channels of (a - b)^2``.  Returns ``inf`` for identical images and
    ``nan`` when no pixel is valid.
    """
    a, b, ok = _pair(a, b, valid)
    if not ok.any():
        return float("nan")
    mse = float(np.mean((a[ok] - b[ok]) ** 2))
    if mse == 0.0:
        return float("inf")
    return 10.0 * math.log10(peak * peak / mse)


def ssim_map(a, b, peak=1.0) -> np.ndarray:
    """Per-pixel SSIM ``(h, w, c)`` of Wang, Bovik, Sheikh & Simoncelli (2004).

    ``SSIM = (2 mu_a mu_b + C1)(2 s_ab + C2) / ((mu_a^2 + mu_b^2 + C1)(s_a^2 + s_b^2 + C2))``
    with local means, variances and covariance taken under an 11x11 Gaussian
    window of sigma 1.5 (``cv2.GaussianBlur``), ``C1 = (0.01 peak)^2``,
    ``C2 = (0.03 peak)^2``.  Inputs must be finite.
    """
    a = as_float_image(a, "a")
    b = as_float_image(b, "b")
    c1 = (SSIM_K1 * peak) ** 2
    c2 = (SSIM_K2 * peak) ** 2

    def blur(x):
        out = cv2.GaussianBlur(x, (SSIM_WIN, SSIM_WIN), SSIM_SIGMA, borderType=cv2.BORDER_REFLECT)
        return out.reshape(x.shape)

    mu_a, mu_b = blur(a), blur(b)
    s_aa = blur(a * a) - mu_a * mu_a
    s_bb = blur(b * b) - mu_b * mu_b
    s_ab = blur(a * b) - mu_a * mu_b
    num = (2 * mu_a * mu_b + c1) * (2 * s_ab + c2)
    den = (mu_a * mu_a + mu_b * mu_b + c1) * (s_aa + s_bb + c2)
    return num / den


def ssim(a, b, valid=None, peak=1.0) -> float:
    """Mean SSIM (Wang et al. 2004, Gaussian window 11 / 1.5) over valid pixels.

    Invalid pixels are set to 0 in both images, and the mean is taken only
    over pixels whose whole 11x11 window is valid and inside the image (the
    valid mask eroded by 5 px, as the reference implementation's 'valid'
    filtering), so neither the mask edge nor the image border enters the
    score.  Colour: the mean over channels.  ``nan`` if no pixel remains.
    """
    a, b, ok = _pair(a, b, valid)
    a = np.where(ok[:, :, None], a, 0.0)
    b = np.where(ok[:, :, None], b, 0.0)
    k = np.ones((SSIM_WIN, SSIM_WIN), np.uint8)
    inner = cv2.erode(ok.astype(np.uint8), k, borderType=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)
    if not inner.any():
        return float("nan")
    return float(np.mean(ssim_map(a, b, peak)[inner]))


__all__ = ["psnr", "ssim", "ssim_map", "as_float_image", "joint_valid"]
