"""Exact test images without a renderer: procedural radiance over ray directions.

A *radiance* is a function ``f(rays (N, 3) unit, camera frame) -> (N,)`` or
``(N, C)`` float64.  :func:`render_fisheye` samples it through
``lens.unproject`` and :func:`render_view` through ``view.rays_at``, both
with an ``ss x ss`` stratified grid per pixel (OpenCV pixel centres: sample
``(i, j)`` of pixel ``(u, v)`` sits at ``u + (i + 0.5) / ss - 0.5``) and a
box filter over the pixel, in float64, so a fisheye image and the ground
truth of any view of the same "scene" are exact images of it up to the
pixel filter.  Fisheye sub-samples outside the field of view count as black
(a render's dark surround); a view pixel is the mean of its sub-samples
that have a ray.

Radiances: :class:`ProceduralScene` (a checkered room, a line grid, a zone
plate in field angle; posable and rotatable, for camera motion),
:func:`great_circles` (images of straight 3D lines), :func:`rings`
(constant angular frequency), :func:`smooth_texture` (band-limited
sinusoids plus a great-circle grid, for PSNR).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.geometry import rotation


@dataclass(frozen=True)
class ProceduralScene:
    """A radiance over ray directions (camera frame), in ``[lo, hi]``; call it on rays.

    Kinds:

    * ``checker`` — a room: each face of the unit cube around the camera
      carries a checkerboard of cell ``period`` (face coordinates
      ``(p, q) = (other two components) / |dominant component|``, so its
      edges are straight lines in space, as the renderer's line-grid walls);
    * ``lines`` — the same room with dark lines of width
      ``line_width * period`` on a bright ground (a line grid);
    * ``zoneplate`` — ``0.5 + 0.5 cos(pi k theta^2)`` in the angle ``theta``
      from the optical axis: local frequency ``k theta`` cycles per radian,
      every frequency up to the fisheye's Nyquist limit.

    ``rotation`` (3x3) turns the scene: the radiance of ray ``d`` is that of
    ``rotation.T @ d`` in the unrotated scene.
    """

    kind: str = "checker"
    period: float = 0.1
    line_width: float = 0.2
    k: float = 20.0
    lo: float = 0.1
    hi: float = 0.9
    rotation: tuple | None = None

    def __post_init__(self):
        if self.kind not in ("checker", "lines", "zoneplate"):
            raise ValueError(f"unknown procedural scene {self.kind!r}; valid: checker, lines, zoneplate")

    def posed(self, yaw=0.11, pitch=0.07, roll=0.05) -> ProceduralScene:
        """This scene in a generic pose (radians about y, x, z), so that no scene
        edge lines up with the image axes or the pixel grid of a centred lens."""
        return self.rotated("z", roll).rotated("x", pitch).rotated("y", yaw)

    def rotated(self, axis: str, angle_rad: float) -> ProceduralScene:
        """This scene turned by ``angle_rad`` about camera ``axis`` (after its own rotation)."""
        R = rotation(axis, angle_rad) @ (np.eye(3) if self.rotation is None else np.asarray(self.rotation))
        d = dict(self.__dict__)
        d["rotation"] = tuple(map(tuple, R))
        return ProceduralScene(**d)

    def __call__(self, d) -> np.ndarray:
        """Radiance ``(N,)`` of unit rays ``d (N, 3)`` (NaN rays give ``lo``)."""
        d = np.asarray(d, np.float64)
        if self.rotation is not None:
            d = d @ np.asarray(self.rotation)  # = (R.T @ d.T).T
        if self.kind == "zoneplate":
            th = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
            t = 0.5 + 0.5 * np.cos(math.pi * self.k * th * th)
        else:
            d = np.where(np.isfinite(d), d, 0.0)
            x, y, z = d[:, 0], d[:, 1], d[:, 2]
            ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
            on_x = (ax >= ay) & (ax >= az)
            on_y = ~on_x & (ay >= az)
            n = np.maximum(np.maximum(ax, ay), np.maximum(az, 1e-300))
            # face coordinates: the two other components (cyclic order) over the dominant one
            p = np.where(on_x, y, np.where(on_y, z, x)) / n
            q = np.where(on_x, z, np.where(on_y, x, y)) / n
            a = np.where(on_x, 0, np.where(on_y, 1, 2))
            if self.kind == "checker":
                sgn = np.where(on_x, x, np.where(on_y, y, z)) > 0
                par = (np.floor(p / self.period) + np.floor(q / self.period) + a + sgn) % 2
                t = par.astype(np.float64)
            else:
                fp = (p / self.period) % 1.0
                fq = (q / self.period) % 1.0
                t = 1.0 - ((fp < self.line_width) | (fq < self.line_width)).astype(np.float64)
        out = self.lo + (self.hi - self.lo) * t
        return np.where(np.isfinite(out), out, self.lo)

    radiance = __call__


def _offsets(ss):
    return (np.arange(ss) + 0.5) / ss - 0.5


def _channels(fn):
    probe = np.asarray(fn(np.array([[0.0, 0.0, 1.0]])))
    return 1 if probe.ndim == 1 else probe.shape[1]


def supersample(fn, size, rays_of, ss: int = 4, rows_per_chunk: int = 128):
    """Box-filtered render of radiance ``fn``: ``(sum of sub-sample values / ss^2, coverage)``.

    Parameters
    ----------
    fn : callable
        ``fn(rays (N, 3)) -> (N,)`` or ``(N, C)``.
    size : (int, int)
        Output ``(width, height)``.
    rays_of : callable
        ``rays_of(u, v) -> (rays (..., 3), ok (...))`` for float pixel
        coordinates (``lens.unproject`` or ``view.rays_at``).
    ss : int
        Sub-samples per side (``ss * ss`` per pixel, stratified).
    rows_per_chunk : int
        Rows rendered at once (bounds the temporaries).

    Returns
    -------
    img : (h, w, C) float64
        Mean over all ``ss^2`` sub-samples, those without a ray counting 0.
    coverage : (h, w) float64
        Fraction of each pixel's sub-samples that have a ray.
    """
    nch = _channels(fn)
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
                d = np.asarray(d).reshape(-1, 3)
                ok = np.asarray(ok, bool).reshape(-1)
                val = np.zeros((d.shape[0], nch))
                if ok.any():
                    val[ok] = np.asarray(fn(d[ok]), np.float64).reshape(int(ok.sum()), nch)
                out[r0:r1] += val.reshape(r1 - r0, w, nch)
                cnt[r0:r1] += ok.reshape(r1 - r0, w)
    return out / (ss * ss), cnt / (ss * ss)


def render_fisheye(fn, lens, ss: int = 4, rows_per_chunk: int = 128):
    """The fisheye image of radiance ``fn`` through ``lens`` (``lens.image_size``).

    Returns
    -------
    img : (h, w[, C]) float64
        Box-filtered over each pixel; sub-samples outside the field of view are black.
    coverage : (h, w) float64
        Fraction of a pixel's sub-samples inside the field of view.
    """
    def rays_of(u, v):
        return lens.unproject(np.stack([u.ravel(), v.ravel()], 1))

    img, cov = supersample(fn, lens.image_size, rays_of, ss, rows_per_chunk)
    return (img[..., 0] if img.shape[2] == 1 else img), cov


def render_view(fn, view, ss: int = 4, rows_per_chunk: int = 128) -> np.ndarray:
    """Ground truth ``(h, w[, C])`` float64 of radiance ``fn`` in ``view`` (box-filtered over each pixel)."""
    img, cov = supersample(fn, view.size, view.rays_at, ss, rows_per_chunk)
    img = img / np.maximum(cov, 1e-12)[..., None]
    return img[..., 0] if img.shape[2] == 1 else img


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


__all__ = ["ProceduralScene", "supersample", "render_fisheye", "render_view", "great_circles", "rings",
           "smooth_texture"]
