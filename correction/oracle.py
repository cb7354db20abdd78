"""The oracle resampler: a reference each method can fairly be held to, and a floor for flicker.

Bilinear samples of the fisheye on a grid ``n`` times finer than the output
(``n`` sub-pixels per output pixel side, at ``u + (k + 0.5) / n - 0.5``,
OpenCV centres, every one mapped exactly through the lens), low-passed at
the output's Nyquist frequency by a windowed sinc (Lanczos, ``a = 2``, in
output pixels: ``sinc(d) sinc(d / 2)`` for ``|d| < 2``), separable, and read
at the output pixel centres::

    n = clip(ceil(4 / scale), 8, 16)

with ``scale`` the view's output scale (:func:`correction.magnification`).
It is what a resampler with no budget does: reconstruct the fisheye finely,
remove what the output grid cannot hold, sample.  The kernel reaches two
output pixels past the view, so the fine grid extends three output pixels
beyond it (the same view's rays continued).  A sub-pixel the lens does not
see does not count (normalised convolution); an output pixel with less than
half of its kernel's weight seen falls back to the mean of its own seen
sub-pixels (the fill where none is).

Why this filter (measured on the CI suite's room at 192 px, docs/decisions.md):
the previous oracle, an ``n x n`` box over the output pixel, passes much of
what lies above the output's Nyquist limit, so antialiased methods flickered
less than it (at 0.125x prefilter F 0.66 at 25.4 dB against its 0.91 at
25.1 dB): it was no floor.  Lanczos-2 has a lower pan flicker F than the box
at every scale with a PSNR against the ground truth as high or higher
(0.125x: 0.62 / 27.3 dB; 0.25x: 0.55 / 28.6; 0.5x: 0.21 / 27.9; 1x: 0.05 /
21.7), and its F stops changing from ``n = 8`` (1x: 0.078 at 4, 0.053 at 8,
0.050 at 16).  The box stays available (``kernel="box"``).  It is a
reference, not a method: slow (``n^2`` samples per output pixel), left out of
:data:`correction.METHODS`.

The flicker measure (:func:`metrics.flicker.subpixel_flicker`) and the
report's PSNR / SSIM against it (``psnr_oracle``, ``ssim_oracle``: the
resampler's own error, without the detail the fisheye never had) use it.
"""
from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from core.errors import UsageError
from core.views import CylindricalView, EquirectView, PerspectiveView, View
from correction.maps import INVALID, build_map, centre_magnification, source_positions
from correction.methods import prepare_image

#: the oracle's sub-pixel factor is clip(ceil(ORACLE_FINE / scale), ORACLE_MIN, ORACLE_MAX)
ORACLE_FINE, ORACLE_MIN, ORACLE_MAX = 4.0, 8, 16
#: the oracle's low-pass: Lanczos lobes (output px); the kernel names :func:`oracle_correct` takes
LANCZOS_A = 2
KERNELS = ("lanczos2", "box")
#: fine samples per band of the computation (memory bound)
_BAND_SAMPLES = 4_000_000


#: fine samples of one oracle output at most, where :func:`oracle_factor` is given its size
ORACLE_BUDGET = 16_000_000


def oracle_factor(scale: float, size=None) -> int:
    """Sub-pixels per output pixel side of the oracle at output ``scale``: ``clip(ceil(4 / scale), 8, 16)``.

    The ceiling is taken of ``4 / scale - 0.05``, so that a view whose
    achieved scale is a whole-pixel rounding below the nominal one (1 %
    at 100 px wide) gets the nominal factor.  With the output ``size``
    ``(w, h)``, ``n`` is lowered (not below 2) to keep ``n^2 w h`` within
    :data:`ORACLE_BUDGET`: a large still when magnifying, whose PSNR does
    not depend on ``n`` there (room at 4x: 16.77 dB at n = 4, 8, 16); the
    sweep's pans (at most 256 px wide) always get the full ``n``.
    """
    scale = float(scale)
    if not (scale > 0 and math.isfinite(scale)):
        raise UsageError(f"scale must be > 0, got {scale:g}")
    n = int(min(ORACLE_MAX, max(ORACLE_MIN, math.ceil(ORACLE_FINE / scale - 0.05))))
    if size is not None:
        w, h = (int(v) for v in size)
        n = min(n, max(2, int(math.sqrt(ORACLE_BUDGET / max(1, w * h)))))
    return n


def _taps(n, kernel):
    """``(offsets j, weights)``: output pixel ``u`` is ``sum_j w_j s[n u + j]`` over the fine samples ``s``
    (fine sample ``n u + j`` sits ``(j + 0.5) / n - 0.5`` output px from ``u``); weights sum to 1."""
    reach = LANCZOS_A + 1 if kernel == "lanczos2" else 1
    j = np.arange(-reach * n, reach * n)
    d = (j + 0.5) / n - 0.5
    if kernel == "lanczos2":
        w = np.where(np.abs(d) < LANCZOS_A, np.sinc(d) * np.sinc(d / LANCZOS_A), 0.0)
    else:
        w = (np.abs(d) < 0.5).astype(np.float64)
    keep = w != 0
    return j[keep], w[keep] / w[keep].sum()


def _margin(n, taps):
    """Output px the fine grid must extend past the view for ``taps``."""
    return -(-max(0, -int(taps[0].min())) // n)


def _filter(a, n, taps, axis, count, margin):
    """``count`` outputs along ``axis`` of fine samples ``a``: output ``u`` is ``sum_j w_j a[n (u + margin)
    + j]`` (``a`` starts ``margin`` output px before the first output)."""
    j, w = taps
    a = np.moveaxis(a, axis, 0)
    out = np.zeros((count,) + a.shape[1:], np.float64)
    for jj, ww in zip(j, w):
        start = n * margin + int(jj)
        out += ww * a[start:start + n * count:n]
    return np.moveaxis(out, 0, axis)


def _padded(view, M):
    """``view`` extended by ``M`` output px on every side, its pixels where they were (None for a kind
    this does not know)."""
    w, h = view.size
    W, H = w + 2 * M, h + 2 * M
    if isinstance(view, PerspectiveView):
        return dataclasses.replace(view, width=W, height=H,
                                   fov_deg=2 * math.degrees(math.atan((W / 2) / view.focal)))
    if isinstance(view, EquirectView):
        return dataclasses.replace(view, width=W, height=H, fov_deg=view.fov_deg * W / w,
                                   vfov_deg=view.vfov_deg * H / h)
    if isinstance(view, CylindricalView):
        t = math.tan(math.radians(view.vfov_deg) / 2) * H / h
        return dataclasses.replace(view, width=W, height=H, fov_deg=view.fov_deg * W / w,
                                   vfov_deg=2 * math.degrees(math.atan(t)))
    return None


def oracle_correct(image, lens, view: View, n: int | None = None, fill=0, grey: bool = False,
                   kernel: str = "lanczos2"):
    """The oracle resampler's output of ``image`` in ``view`` (module docstring).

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
    kernel : ``"lanczos2"`` (the oracle) or ``"box"`` (the mean of the output pixel's own
        ``n x n`` sub-pixels: the previous oracle, the definition of ``supersample``).

    Returns
    -------
    out : (H, W[, c]) float32
    valid : (H, W) bool
        The output view's own validity (:attr:`correction.Map.valid` of
        ``view``), as every method reports it.
    """
    if kernel not in KERNELS:
        raise UsageError(f"unknown oracle kernel {kernel!r}; valid: {', '.join(KERNELS)}")
    if n is None:
        n = oracle_factor(centre_magnification(lens, view))
    n = int(n)
    if n < 1:
        raise UsageError(f"oracle sub-pixel factor must be >= 1, got {n}")
    img = prepare_image(image, lens, grey).astype(np.float32, copy=False)
    nch = 1 if img.ndim == 2 else img.shape[2]
    w, h = view.size
    taps = _taps(n, kernel)
    M = _margin(n, taps)
    sub = (np.arange(n) + 0.5) / n - 0.5
    fu = (np.arange(-M, w + M)[:, None] + sub[None, :]).ravel()           # fine columns, output coords
    box = _taps(n, "box")
    out = np.empty((h, w, nch), np.float32)
    padded = _padded(view, M)
    whole = padded is not None and n * n * (w + 2 * M) * (h + 2 * M) <= 4 * _BAND_SAMPLES
    rows = h if whole else max(1, _BAND_SAMPLES // (n * n * (w + 2 * M)) - 2 * M)
    for r0 in range(0, h, rows):
        r1 = min(h, r0 + rows)
        if whole:         # the fine grid as a view: the map on threads, float32
            fine = build_map(lens, padded.resized(n * (w + 2 * M), n * (h + 2 * M)))
            mx, my, ok = fine.map_x, fine.map_y, fine.valid
        else:             # rows of it, exactly (float64 positions)
            fv = (np.arange(r0 - M, r1 + M)[:, None] + sub[None, :]).ravel()
            U, V = np.meshgrid(fu, fv)
            x, y, ok = source_positions(lens, view, U, V)
            mx = np.where(ok, x, INVALID).astype(np.float32)
            my = np.where(ok, y, INVALID).astype(np.float32)
        s = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).reshape(
            mx.shape + (nch,)).astype(np.float64)
        okf = ok.astype(np.float64)[..., None]
        s *= okf

        def both(a, t):
            return _filter(_filter(a, n, t, 0, r1 - r0, M), n, t, 1, w, M)

        num, den = both(s, taps), both(okf, taps)
        o = num / np.where(den >= 0.5, den, 1.0)
        short = den[..., 0] < 0.5
        if short.any():          # under half the kernel seen: the mean of the pixel's own seen sub-pixels
            bnum, bden = both(s, box), both(okf, box)
            with np.errstate(invalid="ignore", divide="ignore"):
                mean = np.where(bden > 0, bnum / np.where(bden > 0, bden, 1.0), float(fill))
            o[short] = mean[short]
        out[r0:r1] = o
    if img.ndim == 2:
        out = out[..., 0]
    return out, build_map(lens, view).valid


__all__ = ["KERNELS", "LANCZOS_A", "ORACLE_BUDGET", "ORACLE_FINE", "ORACLE_MAX", "ORACLE_MIN", "oracle_correct", "oracle_factor"]
