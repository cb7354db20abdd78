"""Remap tables from a lens and a view, their Jacobian, and the output scale.

A *map* gives, for every output pixel ``(u, v)`` of a view, the fisheye
source position ``(x, y) = lens.project(view.rays_at(u, v))`` (OpenCV pixel
coordinates, integer = pixel centre) as float32 arrays ready for
``cv2.remap``.  Pixels whose ray has no image (outside the lens's field of
view, outside the lens model's domain, or projecting outside the source
image rectangle ``[-0.5, w - 0.5] x [-0.5, h - 0.5]``) are marked invalid in
``Map.valid`` and their map entries hold :data:`INVALID` (far outside any
image, so every interpolator with a constant border returns the border
value there).

The map Jacobian is computed here only (:func:`map_jacobian` over a map's
grid, :func:`jacobian_at` exactly at given output positions) and the output
scale is defined once, in :func:`magnification_from_jacobian` (see
:func:`magnification`).
"""
from __future__ import annotations

import json
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from core.errors import UsageError
from core.views import CUBE_FACES, VIEWS, View, cubemap_face

#: map value stored at invalid output pixels (source pixels, far outside any image)
INVALID = -1000.0
#: kinds accepted by :func:`make_view` / :func:`view_at_scale`
VIEW_KINDS = (*VIEWS, "cubemap")
#: maps kept in the cache (a 2048^2 map with its mask is 36 MB)
CACHE_SIZE = 8
#: largest output accepted by :func:`view_at_scale` (pixels)
MAX_OUTPUT_PIXELS = 200_000_000


@dataclass(eq=False)
class Map:
    """A remap table for one (lens, view) pair.

    Attributes
    ----------
    map_x, map_y : (h, w) float32
        Source pixel coordinates of every output pixel centre; :data:`INVALID`
        where ``valid`` is False.
    valid : (h, w) bool
        True where the output pixel's ray is seen by the lens inside the image.
    lens_size : (int, int)
        ``lens.image_size`` (source width, height) the map samples.
    key : str
        Cache key (JSON of ``lens.to_dict()`` and ``view.to_dict()``).
    extras : dict
        Derived tables cached with the map (Jacobian, fixed-point maps, mip plans).
    """

    map_x: np.ndarray
    map_y: np.ndarray
    valid: np.ndarray
    lens_size: tuple
    key: str
    extras: dict = field(default_factory=dict, repr=False)

    @property
    def shape(self):
        return self.valid.shape

    def jacobian(self) -> np.ndarray:
        """``(h, w, 2, 2)`` float32 ``J[..., i, j] = d src_i / d out_j`` (src px per output px).

        Central differences of the map over one output pixel where both
        neighbours are valid, one-sided where only one is, NaN where none is
        (or the pixel itself is invalid).  Computed once and cached.
        """
        if "jacobian" not in self.extras:
            self.extras["jacobian"] = map_jacobian(self.map_x, self.map_y, self.valid)
        return self.extras["jacobian"]


def _diff_axis(a, ok, axis):
    """Derivative of ``a`` along ``axis`` (unit spacing) using valid neighbours only."""
    a = a.astype(np.float64)
    fwd = np.full(a.shape, np.nan)
    bwd = np.full(a.shape, np.nan)
    sl = [slice(None)] * a.ndim

    def s(lo, hi):
        t = list(sl)
        t[axis] = slice(lo, hi)
        return tuple(t)

    d = a[s(1, None)] - a[s(None, -1)]
    both = ok[s(1, None)] & ok[s(None, -1)]
    d = np.where(both, d, np.nan)
    fwd[s(None, -1)] = d      # a[i+1] - a[i]
    bwd[s(1, None)] = d       # a[i] - a[i-1]
    out = np.where(np.isfinite(fwd) & np.isfinite(bwd), 0.5 * (fwd + bwd), np.where(np.isfinite(fwd), fwd, bwd))
    return np.where(ok, out, np.nan)


def map_jacobian(map_x, map_y, valid=None) -> np.ndarray:
    """The Jacobian of a remap table: ``(h, w, 2, 2)`` float32, ``J[..., i, j] = d src_i / d out_j``.

    Parameters
    ----------
    map_x, map_y : (h, w) arrays
        Source pixel coordinates of every output pixel.
    valid : (h, w) bool, optional
        Pixels whose map entries count (default: where both are finite).

    Returns
    -------
    (h, w, 2, 2) float32
        Source pixels per output pixel: central differences over one output
        pixel where both neighbours are valid, one-sided where only one is,
        NaN where none is (or the pixel itself is invalid).
    """
    if valid is None:
        valid = np.isfinite(map_x) & np.isfinite(map_y)
    J = np.empty(np.shape(map_x) + (2, 2), np.float32)
    J[..., 0, 0] = _diff_axis(np.asarray(map_x), valid, 1)
    J[..., 0, 1] = _diff_axis(np.asarray(map_x), valid, 0)
    J[..., 1, 0] = _diff_axis(np.asarray(map_y), valid, 1)
    J[..., 1, 1] = _diff_axis(np.asarray(map_y), valid, 0)
    return J


def magnification_from_jacobian(J) -> np.ndarray:
    """Local magnification ``1 / sqrt|det J|`` (output px per source px) of Jacobians ``(..., 2, 2)``.

    The definition of output scale; see :func:`magnification`.  Returns
    float64 of shape ``J.shape[:-2]``; NaN where ``J`` is NaN, ``inf`` where
    it is singular.
    """
    J = np.asarray(J, np.float64)
    det = np.abs(J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        return 1.0 / np.sqrt(det)


def source_positions(lens, view: View, u, v):
    """Exact float64 source positions of output coords ``u, v`` (any equal shapes).

    Returns ``(x, y, ok)``; ``ok`` as :attr:`Map.valid`; x, y NaN where not ok.
    """
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    d, vok = view.rays_at(u, v)
    px, lok = lens.project(d.reshape(-1, 3))
    x = px[:, 0].reshape(u.shape)
    y = px[:, 1].reshape(u.shape)
    w, h = lens.image_size
    with np.errstate(invalid="ignore"):
        ok = (np.asarray(vok, bool) & lok.reshape(u.shape) & (x >= -0.5) & (x <= w - 0.5)
              & (y >= -0.5) & (y <= h - 0.5))
    x = np.where(ok, x, np.nan)
    y = np.where(ok, y, np.nan)
    return x, y, ok


def cache_key(lens, view: View) -> str:
    return json.dumps([lens.to_dict(), view.to_dict()], sort_keys=True)


_CACHE: "OrderedDict[str, Map]" = OrderedDict()
_LOCK = threading.Lock()


def clear_cache():
    """Drop every cached map."""
    with _LOCK:
        _CACHE.clear()


def build_map(lens, view: View, *, rows_per_chunk: int = 256) -> Map:
    """The remap table of ``view`` on ``lens`` (cached per ``(lens.to_dict(), view.to_dict())``).

    Vectorised over row blocks of ``rows_per_chunk`` rows (bounds the float64
    temporaries).  See the module docstring for validity and :data:`INVALID`.
    """
    key = cache_key(lens, view)
    with _LOCK:
        m = _CACHE.get(key)
        if m is not None:
            _CACHE.move_to_end(key)
            return m
    w, h = view.size
    map_x = np.empty((h, w), np.float32)
    map_y = np.empty((h, w), np.float32)
    valid = np.empty((h, w), bool)
    us = np.arange(w, dtype=np.float64)
    for r0 in range(0, h, rows_per_chunk):
        r1 = min(h, r0 + rows_per_chunk)
        u, v = np.meshgrid(us, np.arange(r0, r1, dtype=np.float64))
        x, y, ok = source_positions(lens, view, u, v)
        map_x[r0:r1] = np.where(ok, x, INVALID)
        map_y[r0:r1] = np.where(ok, y, INVALID)
        valid[r0:r1] = ok
    m = Map(map_x, map_y, valid, tuple(lens.image_size), key)
    with _LOCK:
        _CACHE[key] = m
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return m


def magnification(lens, view: View) -> np.ndarray:
    """Local magnification of a view: output pixels per source pixel, ``(h, w)`` float64.

    **Definition of output scale (the one place it is defined).**  Let
    ``J = d(x, y) / d(u, v)`` be the Jacobian of the map from output pixel
    coordinates ``(u, v)`` to fisheye source pixel coordinates ``(x, y)``
    (source pixels per output pixel).  The local magnification is

        m(u, v) = 1 / sqrt(|det J(u, v)|)

    i.e. the linear size, in output pixels, of one source pixel's area (the
    geometric mean of the two principal magnifications; where the map is
    anisotropic the two directions differ, and ``m`` is their geometric
    mean).  The **output scale** of a view is ``m`` at the view centre
    ``((w - 1) / 2, (h - 1) / 2)``: 1 means the view's centre is drawn at the
    fisheye image's own resolution there, 2 twice as many pixels per unit
    length (magnified, the paper's "mosaic" regime beyond ~4), 0.25 a
    quarter (minified, its "flicker" regime).  :func:`view_at_scale` picks
    the output size from it; the CLI's ``--scale`` means the same thing.

    Here ``J`` comes from central differences of the (float32) map over one
    output pixel (:meth:`Map.jacobian`), accurate to ~1e-4 relative; NaN at
    invalid pixels.
    """
    return magnification_from_jacobian(build_map(lens, view).jacobian())


def jacobian_at(lens, view: View, u, v, delta: float = 1e-3) -> np.ndarray:
    """Exact float64 map Jacobians ``(..., 2, 2)`` at output positions ``u, v`` (equal shapes).

    Central differences of :func:`source_positions` with step ``delta``
    output pixels (no float32 map involved); NaN where a probe is not seen.
    """
    u = np.asarray(u, np.float64)
    v = np.asarray(v, np.float64)
    du = np.stack([u + delta, u - delta, u, u])
    dv = np.stack([v, v, v + delta, v - delta])
    x, y, _ = source_positions(lens, view, du, dv)
    J = np.empty(u.shape + (2, 2))
    J[..., 0, 0] = (x[0] - x[1]) / (2 * delta)
    J[..., 1, 0] = (y[0] - y[1]) / (2 * delta)
    J[..., 0, 1] = (x[2] - x[3]) / (2 * delta)
    J[..., 1, 1] = (y[2] - y[3]) / (2 * delta)
    return J


def centre_magnification(lens, view: View, delta: float = 1e-3) -> float:
    """:func:`magnification` at the view centre, from exact float64 differences of step ``delta``."""
    cx, cy = view.centre
    J = jacobian_at(lens, view, cx, cy, delta)
    if not np.all(np.isfinite(J)):
        raise UsageError(f"{view.kind} view: its centre is not seen by the lens (outside the field of view "
                         "or the image), so it has no scale; give an explicit size")
    return float(magnification_from_jacobian(J))


def make_view(kind: str, width: int, height: int | None = None, **kw) -> View:
    """A view of ``kind`` (``perspective``, ``equirect``, ``cylindrical``, ``cubemap``).

    ``cubemap`` takes ``face`` (front, right, back, left, up, down) and
    ``yaw``/``pitch`` of the whole cube, and is square (``width``).  Other
    keyword arguments go to the view class (``fov_deg``, ``vfov_deg``,
    ``yaw``, ``pitch``, ``roll``).
    """
    if kind == "cubemap":
        face = kw.pop("face", "front")
        if face not in CUBE_FACES:
            raise UsageError(f"unknown cube face {face!r}; valid: {', '.join(CUBE_FACES)}")
        unknown = set(kw) - {"yaw", "pitch"}
        if unknown:
            raise UsageError(f"cubemap view: unsupported option(s) {', '.join(sorted(unknown))}")
        return cubemap_face(face, int(width), **kw)
    if kind not in VIEWS:
        raise UsageError(f"unknown view {kind!r}; valid: {', '.join(VIEW_KINDS)}")
    try:
        return VIEWS[kind](int(width), int(height if height is not None else width), **kw)
    except TypeError as e:
        raise UsageError(f"{kind} view: {e}") from None


def natural_aspect(kind: str, aspect: float | None = None, **kw) -> float:
    """Height / width giving square output pixels at the view centre.

    perspective: ``aspect`` (default 1); cubemap: 1; equirect:
    ``vfov / fov``; cylindrical: ``2 tan(vfov / 2) / fov`` (fov in radians).
    An explicit ``aspect`` overrides every kind but cubemap.
    """
    if kind == "cubemap":
        return 1.0
    if aspect is not None:
        if not (aspect > 0 and math.isfinite(aspect)):
            raise UsageError(f"aspect must be positive, got {aspect:g}")
        return float(aspect)
    if kind == "equirect":
        fov = kw.get("fov_deg", VIEWS["equirect"].fov_deg)
        vfov = kw.get("vfov_deg", VIEWS["equirect"].vfov_deg)
        return float(vfov) / float(fov)
    if kind == "cylindrical":
        fov = kw.get("fov_deg", VIEWS["cylindrical"].fov_deg)
        vfov = kw.get("vfov_deg", VIEWS["cylindrical"].vfov_deg)
        return 2 * math.tan(math.radians(vfov) / 2) / math.radians(fov)
    return 1.0


def view_at_scale(lens, kind: str, scale: float, aspect: float | None = None, **view_kwargs) -> View:
    """A view of ``kind`` whose output scale (see :func:`magnification`) is ``scale``.

    The angular extent comes from ``view_kwargs`` (``fov_deg``, ``vfov_deg``,
    ``yaw``, ``pitch``, ``roll``, ``face``); the size is chosen: the
    magnification at the centre is proportional to the width at fixed
    angular extent (and height at fixed aspect), so ``width = round(w0 * scale
    / m0)`` from a probe view of width ``w0 = 100000``, and ``height =
    round(width * aspect)`` with the :func:`natural_aspect` of the kind.  The
    achieved centre scale differs from ``scale`` only by that rounding
    (relative error <= 0.5 / width + 0.5 / height).

    Raises UsageError for ``scale <= 0``, a centre the lens does not see, or
    an output above :data:`MAX_OUTPUT_PIXELS`.
    """
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise UsageError(f"scale must be a number, got {scale!r}") from None
    if not (scale > 0 and math.isfinite(scale)):
        raise UsageError(f"scale must be > 0, got {scale:g}")
    asp = natural_aspect(kind, aspect, **view_kwargs)
    w0 = 100_000
    probe = make_view(kind, w0, max(1, round(w0 * asp)), **view_kwargs)
    m0 = centre_magnification(lens, probe)
    w = max(1, round(w0 * scale / m0))
    h = max(1, round(w * asp))
    if max(w, h) >= 32767:
        raise UsageError(f"scale {scale:g} gives a {w}x{h} output; cv2.remap handles sides below 32767 px")
    if w * h > MAX_OUTPUT_PIXELS:
        raise UsageError(f"scale {scale:g} gives a {w}x{h} output, above the {MAX_OUTPUT_PIXELS / 1e6:g} Mpix limit")
    return make_view(kind, w, h, **view_kwargs)


__all__ = ["Map", "INVALID", "VIEW_KINDS", "build_map", "map_jacobian", "magnification_from_jacobian",
           "magnification", "jacobian_at", "centre_magnification",
           "view_at_scale", "make_view", "natural_aspect", "source_positions", "clear_cache", "cache_key"]
