"""Exact test images without a renderer: procedural radiance over ray directions.

A *radiance* is a function ``f(rays (N, 3) unit, camera frame) -> (N,)`` or
``(N, C)`` float64.  :func:`render_fisheye` samples it through
``lens.unproject`` and :func:`render_view` through ``view.rays_at``, both
with an ``ss x ss`` stratified grid per pixel and a box filter over the
pixel, so a fisheye image and the ground truth of any view of the same
"scene" are exact up to the pixel filter.  Fisheye sub-samples outside the
field of view count as black (a render's dark surround).

Radiances: :func:`great_circles` (images of straight 3D lines),
:func:`zone_plate` (a radial chirp in field angle, for aliasing),
:func:`smooth_texture` (band-limited sinusoids plus a great-circle grid, for
PSNR).
"""
from __future__ import annotations

import numpy as np


def _offsets(ss):
    return (np.arange(ss) + 0.5) / ss - 0.5


def _render(fn, size, rays_of, ss, rows_per_chunk, nch):
    w, h = size
    out = np.zeros((h, w, nch), np.float64)
    cnt = np.zeros((h, w), np.float64)
    us = np.arange(w, dtype=np.float64)
    for r0 in range(0, h, rows_per_chunk):
        r1 = min(h, r0 + rows_per_chunk)
        U, V = np.meshgrid(us, np.arange(r0, r1, dtype=np.float64))
        for dv in _offsets(ss):
            for du in _offsets(ss):
                d, ok = rays_of(U + du, V + dv)
                d = d.reshape(-1, 3)
                ok = ok.reshape(-1)
                val = np.zeros((d.shape[0], nch))
                if ok.any():
                    val[ok] = np.asarray(fn(d[ok]), np.float64).reshape(int(ok.sum()), nch)
                out[r0:r1] += val.reshape(r1 - r0, w, nch)
                cnt[r0:r1] += ok.reshape(r1 - r0, w)
    return out / (ss * ss), cnt / (ss * ss)


def _channels(fn):
    probe = np.asarray(fn(np.array([[0.0, 0.0, 1.0]])))
    return 1 if probe.ndim == 1 else probe.shape[1]


def render_fisheye(fn, lens, ss: int = 4, rows_per_chunk: int = 128):
    """The fisheye image of radiance ``fn`` through ``lens``: ``(img (h, w[, C]) float32, coverage (h, w))``.

    ``coverage`` is the fraction of a pixel's sub-samples inside the field of view.
    """
    nch = _channels(fn)

    def rays_of(u, v):
        d, ok = lens.unproject(np.stack([u.ravel(), v.ravel()], 1))
        return d, ok

    img, cov = _render(fn, lens.image_size, rays_of, ss, rows_per_chunk, nch)
    img = img[..., 0] if nch == 1 else img
    return img.astype(np.float32), cov


def render_view(fn, view, ss: int = 4, rows_per_chunk: int = 128):
    """Ground truth of radiance ``fn`` in ``view`` (box-filtered over each output pixel)."""
    nch = _channels(fn)
    img, cov = _render(fn, view.size, view.rays_at, ss, rows_per_chunk, nch)
    img = img / np.maximum(cov, 1e-12)[..., None]
    img = img[..., 0] if nch == 1 else img
    return img.astype(np.float32)


def great_circles(normals, sigma_rad: float, separate: bool = False):
    """Bright lines on black: the images of straight 3D lines through planes with unit ``normals``.

    Profile ``exp(-d^2 / 2 sigma^2)`` of the angular distance ``d = asin|ray . n|``;
    ``separate`` puts each line in its own channel (else their maximum).
    """
    n = np.asarray(normals, np.float64).reshape(-1, 3)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)

    def fn(rays):
        c = np.abs(rays @ n.T)
        if not separate:   # the profile falls with distance: the max over lines is the nearest line's
            c = c.min(axis=1)
        d = np.arcsin(np.clip(c, 0.0, 1.0))
        return np.exp(-0.5 * (d / sigma_rad) ** 2)

    return fn


def zone_plate(nu_max: float, theta_max: float, axis=(0.0, 0.0, 1.0)):
    """``0.5 + 0.5 cos(pi nu_max t^2 / theta_max)``, t = angle from ``axis``.

    Local frequency ``nu_max * t / theta_max`` cycles per radian: a radial
    chirp from 0 at the axis to ``nu_max`` at ``theta_max``.
    """
    a = np.asarray(axis, np.float64)
    a = a / np.linalg.norm(a)

    def fn(rays):
        t = np.arccos(np.clip(rays @ a, -1.0, 1.0))
        return 0.5 + 0.5 * np.cos(np.pi * nu_max * t * t / theta_max)

    return fn


def rings(nu: float, axis=(0.0, 0.0, 1.0), phase: float = 0.0):
    """Concentric rings ``0.5 + 0.5 cos(2 pi nu t + phase)``, t = angle from ``axis``
    (``nu`` cycles per radian everywhere: a grating of constant angular frequency)."""
    a = np.asarray(axis, np.float64)
    a = a / np.linalg.norm(a)

    def fn(rays):
        t = np.arccos(np.clip(rays @ a, -1.0, 1.0))
        return 0.5 + 0.5 * np.cos(2 * np.pi * nu * t + phase)

    return fn


def smooth_texture(nu: float = 6.0, line_sigma_rad: float = 0.01, seed: int = 0):
    """Band-limited texture: random plane waves in ray space (up to ``nu`` cycles per
    radian) plus a grid of great circles (meridians and parallels' planes), in [0, 1]."""
    rng = np.random.default_rng(seed)
    k = rng.normal(size=(8, 3))
    k = k / np.linalg.norm(k, axis=1, keepdims=True) * rng.uniform(0.3, 1.0, size=(8, 1)) * (2 * np.pi * nu)
    ph = rng.uniform(0, 2 * np.pi, size=8)
    ang = np.radians(np.arange(-75, 90, 15))
    normals = np.concatenate([np.stack([np.cos(ang), np.zeros_like(ang), -np.sin(ang)], 1),
                              np.stack([np.zeros_like(ang), np.cos(ang), -np.sin(ang)], 1)])
    lines = great_circles(normals, line_sigma_rad)

    def fn(rays):
        waves = np.cos(rays @ k.T + ph).mean(axis=1)
        return np.clip(0.3 + 0.25 * waves + 0.45 * lines(rays), 0.0, 1.0)

    return fn


def psnr(a, b, mask=None, peak: float = 1.0) -> float:
    """PSNR in dB of ``a`` against ``b`` (over ``mask``)."""
    d = np.asarray(a, np.float64) - np.asarray(b, np.float64)
    if mask is not None:
        d = d[mask]
    mse = float(np.mean(d * d))
    return float("inf") if mse == 0 else 10 * np.log10(peak * peak / mse)


__all__ = ["render_fisheye", "render_view", "great_circles", "zone_plate", "rings", "smooth_texture", "psnr"]
