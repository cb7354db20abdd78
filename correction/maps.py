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
import os
import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import cv2
import numpy as np

from core.errors import UsageError
from core.lens.base import NumpyOps
from core.views import CUBE_FACES, VIEWS, View, cubemap_face

#: map value stored at invalid output pixels (source pixels, far outside any image)
INVALID = -1000.0
#: kinds accepted by :func:`make_view` / :func:`view_at_scale`
VIEW_KINDS = (*VIEWS, "cubemap")
#: maps kept in the cache (a 2048^2 map with its mask is 36 MB)
CACHE_SIZE = 8
#: largest output accepted by :func:`view_at_scale` (pixels)
MAX_OUTPUT_PIXELS = 200_000_000
#: largest difference of a :func:`build_map` entry from the float64 map (:func:`exact_map`), in source
#: px per px of the larger source side: float32 arithmetic, about 1.3 units in the last place of the
#: coordinate (measured 1.3e-7 to 2.5e-7 over every model and view kind at 512^2, 1.6e-7 at 4096^2:
#: 6.6e-4 px; the rounding of the float64 map to float32 alone is 3e-8); tests/test_maps_fast.py
MAP_ACCURACY = 3e-7
#: bytes per output pixel of a map (two float32 tables and the mask)
MAP_BYTES_PER_PIXEL = 9
#: pixels per block of the map builder and the Jacobian (their float32 temporaries stay in cache)
CHUNK_PIXELS = 1 << 16
#: float32 pixels this close to a decision (z against cos(fov/2); source px to the image rectangle)
#: are decided in float64 (the float32 errors are below 1e-6 and 1e-3)
_BAND_Z = np.float32(1e-5)
_BAND_PX = np.float32(1e-2)


def _default_threads():
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:   # not Linux
        return max(1, os.cpu_count() or 1)


#: threads of the map builder and the Jacobian (numpy releases the GIL inside its loops);
#: change with :func:`set_threads`
THREADS = _default_threads()
_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def set_threads(n: int | None = None) -> int:
    """Set the map builder's thread count (``None``: one per CPU this process may use); returns it."""
    global THREADS, _POOL
    with _POOL_LOCK:
        THREADS = _default_threads() if n is None else max(1, int(n))
        if _POOL is not None:
            _POOL.shutdown(wait=False)
            _POOL = None
    return THREADS


def parallel(fn, items):
    """``[fn(i) for i in items]`` on :data:`THREADS` threads (in order; the first error is raised)."""
    items = list(items)
    if THREADS <= 1 or len(items) <= 1:
        return [fn(i) for i in items]
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(THREADS, thread_name_prefix="correction")
        pool = _POOL
    return list(pool.map(fn, items))


def available_memory() -> int | None:
    """Bytes of memory available to allocate now (``MemAvailable`` of /proc/meminfo), or None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(nbytes: int, what: str):
    """Raise UsageError (one line) when ``nbytes`` exceed the memory available now (:func:`available_memory`)."""
    avail = available_memory()
    if avail is not None and nbytes > avail:
        raise UsageError(f"{what} needs {nbytes / 2**30:.1f} GiB but only {avail / 2**30:.1f} GiB of memory "
                         "is available; choose a smaller output")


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


def _diff_rows(a, ok, lo, hi, axis):
    """Derivative along ``axis`` (unit spacing) of rows ``lo:hi`` of ``a`` from valid neighbours only.

    ``a, ok`` are the whole (h, w) arrays; along axis 0 the rows either side
    of the block are read too.  Central difference ``(a[i+1] - a[i-1]) / 2``
    where both neighbours are valid, one-sided where one is, NaN where none
    is (or the pixel is invalid).  Each is one correctly rounded subtraction
    (halved exactly), so float32 tables give what float64 arithmetic rounded
    to float32 gives.
    """
    h = a.shape[0]
    if axis == 0:
        a0, a1 = max(0, lo - 1), min(h, hi + 1)
        blk, okb = a[a0:a1], ok[a0:a1]
        top, bot = lo - a0, a1 - hi          # halo rows read (0 at the image's own edge)
    else:
        blk, okb = a[lo:hi].T, ok[lo:hi].T   # the same code along the columns
        top = bot = 0
    n = blk.shape[0]
    out = np.empty(blk.shape, blk.dtype)
    if n >= 3:
        out[1:-1] = (blk[2:] - blk[:-2]) * 0.5
        both = np.zeros(blk.shape, bool)
        both[1:-1] = okb[2:] & okb[:-2]
    else:
        both = np.zeros(blk.shape, bool)
    fix = np.flatnonzero(okb & ~both)        # valid pixels without two valid neighbours (few: edges of the valid region)
    if fix.size:
        i, j = np.divmod(fix, blk.shape[1])
        up = np.minimum(i + 1, n - 1)
        dn = np.maximum(i - 1, 0)
        okr = (i + 1 < n) & okb[up, j]
        okl = (i > 0) & okb[dn, j]
        out[i, j] = np.where(okr, blk[up, j] - blk[i, j], np.where(okl, blk[i, j] - blk[dn, j], np.nan))
    out = np.where(okb, out, np.nan)
    out = out[top:n - bot]
    return out if axis == 0 else out.T


def map_jacobian(map_x, map_y, valid=None) -> np.ndarray:
    """The Jacobian of a remap table: ``(h, w, 2, 2)`` float32, ``J[..., i, j] = d src_i / d out_j``.

    Parameters
    ----------
    map_x, map_y : (h, w) arrays
        Source pixel coordinates of every output pixel (float32 tables are
        differenced in float32, others in float64).
    valid : (h, w) bool, optional
        Pixels whose map entries count (default: where both are finite).

    Returns
    -------
    (h, w, 2, 2) float32
        Source pixels per output pixel: central differences over one output
        pixel where both neighbours are valid, one-sided where only one is,
        NaN where none is (or the pixel itself is invalid).  Computed over
        row blocks on :data:`THREADS` threads.
    """
    mx, my = np.asarray(map_x), np.asarray(map_y)
    if mx.dtype != np.float32 or my.dtype != np.float32:
        mx, my = mx.astype(np.float64), my.astype(np.float64)
    if valid is None:
        valid = np.isfinite(mx) & np.isfinite(my)
    valid = np.asarray(valid, bool)
    h, w = mx.shape
    J = np.empty((h, w, 2, 2), np.float32)
    rows = max(1, CHUNK_PIXELS // max(1, w))

    def block(lo):
        hi = min(h, lo + rows)
        for i, a in enumerate((mx, my)):
            for j, axis in enumerate((1, 0)):
                J[lo:hi, :, i, j] = _diff_rows(a, valid, lo, hi, axis)

    parallel(block, range(0, h, rows))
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


def is_cached(lens, view: View) -> bool:
    """Whether :func:`build_map` holds the map of ``(lens, view)`` already."""
    with _LOCK:
        return cache_key(lens, view) in _CACHE


def clear_cache():
    """Drop every cached map."""
    with _LOCK:
        _CACHE.clear()


def exact_map(lens, view: View, *, rows_per_chunk: int = 256):
    """The float64 reference of :func:`build_map`: ``(map_x, map_y, valid)`` through :func:`source_positions`.

    Every output pixel goes through ``view.rays_at`` and ``lens.project`` in
    float64; ``map_x, map_y`` are float64 (NaN where not valid).  Not cached;
    for tests and benchmarks (it is what :func:`build_map` computed before it
    went to float32).
    """
    w, h = view.size
    mx = np.empty((h, w))
    my = np.empty((h, w))
    ok = np.empty((h, w), bool)
    us = np.arange(w, dtype=np.float64)
    for r0 in range(0, h, rows_per_chunk):
        r1 = min(h, r0 + rows_per_chunk)
        u, v = np.meshgrid(us, np.arange(r0, r1, dtype=np.float64))
        mx[r0:r1], my[r0:r1], ok[r0:r1] = source_positions(lens, view, u, v)
    return mx, my, ok


def build_map(lens, view: View) -> Map:
    """The remap table of ``view`` on ``lens`` (cached per ``(lens.to_dict(), view.to_dict())``).

    Computed in float32 (:func:`_map_rows`) over blocks of about
    :data:`CHUNK_PIXELS` pixels on :data:`THREADS` threads, through the
    view's one ray formula (``View.local_rays_xp``) and the lens's one
    projection formula (``LensModel._project``).  Measured against the
    float64 reference (:func:`exact_map`): entries within :data:`MAP_ACCURACY`
    times the larger source side (6e-4 px for a 2048^2 image; measured
    3.3e-4), and ``valid`` equal to the
    float64 test pixel for pixel (pixels near the FOV limit or the image
    rectangle are decided, and their entries computed, in float64).  See the
    module docstring for validity and :data:`INVALID`.

    Raises
    ------
    UsageError
        When the map would not fit in the memory available (:func:`check_memory`).
    """
    key = cache_key(lens, view)
    with _LOCK:
        m = _CACHE.get(key)
        if m is not None:
            _CACHE.move_to_end(key)
            return m
    w, h = view.size
    check_memory(w * h * MAP_BYTES_PER_PIXEL, f"the {w}x{h} map")
    map_x = np.empty((h, w), np.float32)
    map_y = np.empty((h, w), np.float32)
    valid = np.empty((h, w), bool)
    rows = max(1, CHUNK_PIXELS // w)
    parallel(lambda r0: _map_rows(lens, view, r0, min(h, r0 + rows), map_x, map_y, valid), range(0, h, rows))
    m = Map(map_x, map_y, valid, tuple(lens.image_size), key)
    with _LOCK:
        _CACHE[key] = m
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return m


#: grid step (output px) of :func:`draft_map`'s exact samples (a power of two: see there)
DRAFT_STEP = 4


def draft_map(lens, view: View, step: int = DRAFT_STEP) -> Map:
    """An approximate map for a view that is moving (the viewer's drag): the map on a grid, bilinear between.

    :func:`build_map`'s positions (:func:`_grid_positions`) on output pixels
    ``u, v = 0, step, 2 step, ...`` (one sample at or past the last pixel), then
    ``cv2.warpAffine`` at ``u / step, v / step``; with ``step`` a power of
    two up to 32 those fractions are exact in OpenCV's 1/32 interpolation
    table.  A cell with some corners the lens does not see has its pixels
    computed exactly (one with none seen is unseen), so the rim and the
    frame's edge are drawn as :func:`build_map` draws them.  About 1/step^2 of the projections and
    not cached: the view it was made for is usually gone by the next frame.
    The error is the map's curvature over a cell (``tests/test_maps_fast``).
    """
    if step not in (1, 2, 4, 8, 16, 32):
        raise ValueError(f"step must be a power of two up to 32, got {step}")
    w, h = view.size
    check_memory(w * h * MAP_BYTES_PER_PIXEL, f"the {w}x{h} map")
    gw, gh = -(-(w - 1) // step) + 1, -(-(h - 1) // step) + 1
    gx, gy, gok = _grid_positions(lens, view, np.arange(gw) * step, np.arange(gh) * step)
    A = np.array([[1.0 / step, 0, 0], [0, 1.0 / step, 0]])

    def warp(g):
        return cv2.warpAffine(np.where(gok, g, np.float32(0)).astype(np.float32), A, (w, h),
                              flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE)
    map_x, map_y = warp(gx), warp(gy)
    valid = np.ones((h, w), bool)
    if not gok.all():   # cells with no seen corner are unseen, those with some are computed exactly
        seen = gok[:-1, :-1].astype(np.int8) + gok[1:, :-1] + gok[:-1, 1:] + gok[1:, 1:]
        seen = np.pad(seen, ((0, 1), (0, 1)), mode="edge")      # the last grid line: the cell before it
        seen = np.repeat(np.repeat(seen, step, 0), step, 1)[:h, :w]
        valid = seen == 4
        near = np.flatnonzero((seen > 0) & ~valid)
        ex, ey, eok = source_positions(lens, view, (near % w).astype(np.float64), (near // w).astype(np.float64))
        map_x.ravel()[near], map_y.ravel()[near], valid.ravel()[near] = ex, ey, eok
        bad = np.float32(INVALID)
        map_x[~valid] = bad
        map_y[~valid] = bad
    return Map(map_x, map_y, valid, tuple(lens.image_size), "draft:" + cache_key(lens, view))


def _rotated(view: View, x, y, z):
    """Camera-frame components of view-frame rays (float32 where the inputs are)."""
    R = view.R
    if np.array_equal(R, np.eye(3)):
        return x, y, z
    r = [[float(R[i, j]) for j in range(3)] for i in range(3)]   # Python floats keep float32 arrays float32
    return tuple(r[i][0] * x + r[i][1] * y + r[i][2] * z for i in range(3))


def _map_rows(lens, view: View, r0, r1, map_x, map_y, valid):
    """Rows ``r0:r1`` of a map, in float32, written into ``map_x, map_y, valid`` (:func:`_grid_positions`)."""
    mx, my, ok = _grid_positions(lens, view, np.arange(view.size[0]), np.arange(r0, r1))
    bad = np.float32(INVALID)
    map_x[r0:r1] = np.where(ok, mx, bad)
    map_y[r0:r1] = np.where(ok, my, bad)
    valid[r0:r1] = ok


def _grid_positions(lens, view: View, us, vs):
    """Source positions of the output coordinates ``us`` (columns) x ``vs`` (rows), in float32.

    Rays from ``view.local_rays_xp`` on float32 coordinates broadcast as a
    row ``(1, w)`` and a column ``(n, 1)`` (so a separable view evaluates its
    trigonometry per row and per column only), turned to the camera frame,
    then ``lens._project`` on all of them at once (its rays arrive as
    contiguous columns).  Field of view: ``z >= cos(fov / 2)``.  Points
    within :data:`_BAND_Z` of that limit or :data:`_BAND_PX` of the image
    rectangle are computed again by :func:`source_positions` (float64), so
    ``ok`` is the float64 decision (a point whose float32 position is not
    finite is not ok; the lens's own domain test, where it is not the FOV,
    is the float32 one).  Returns ``(x, y, ok)`` of shape ``(n, w)``.
    """
    us, vs = np.asarray(us), np.asarray(vs)
    w, n = us.size, vs.size
    sw, sh = lens.image_size
    u = us.astype(np.float32)[None, :]
    v = vs.astype(np.float32)[:, None]
    with np.errstate(all="ignore"):
        x, y, z = _rotated(view, *view.local_rays_xp(NumpyOps, u, v))
        d = np.empty((3, n, w), np.float32)
        d[0], d[1], d[2] = x, y, z
        d = d.reshape(3, n * w)
        cos_t = np.float32(math.cos(min(math.pi, lens.theta_max * (1 + 1e-12))))
        zc = d[2]
        inside = zc >= cos_t
        if np.count_nonzero(inside) * 2 >= inside.size:   # cheaper to project every ray than to gather
            px, lok = lens._project(d.T)
            mx = np.asarray(px[:, 0], np.float32)
            my = np.asarray(px[:, 1], np.float32)
        else:   # only the rays inside the FOV
            mx = np.full(n * w, np.nan, np.float32)
            my = np.full(n * w, np.nan, np.float32)
            lok = np.zeros(n * w, bool)
            if inside.any():
                px, lok[inside] = lens._project(np.ascontiguousarray(d[:, inside]).T)
                mx[inside], my[inside] = px[:, 0], px[:, 1]
        # inside the rectangle [-0.5, sw - 0.5] x [-0.5, sh - 0.5]: |x - centre| <= half side
        tx = np.abs(mx - np.float32((sw - 1) / 2))
        ty = np.abs(my - np.float32((sh - 1) / 2))
        ok = inside & np.asarray(lok, bool) & (tx <= np.float32(sw / 2)) & (ty <= np.float32(sh / 2))
        band = np.abs(zc - cos_t) <= _BAND_Z
        band |= np.abs(tx - np.float32(sw / 2)) <= _BAND_PX
        band |= np.abs(ty - np.float32(sh / 2)) <= _BAND_PX
    idx = np.flatnonzero(band)
    if idx.size:
        ex, ey, eok = source_positions(lens, view, us[idx % w].astype(np.float64), vs[idx // w].astype(np.float64))
        mx[idx], my[idx], ok[idx] = ex, ey, eok
    return mx.reshape(n, w), my.reshape(n, w), ok.reshape(n, w)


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


__all__ = ["Map", "INVALID", "VIEW_KINDS", "build_map", "draft_map", "exact_map", "is_cached", "set_threads", "check_memory", "map_jacobian", "magnification_from_jacobian",
           "magnification", "jacobian_at", "centre_magnification",
           "view_at_scale", "make_view", "natural_aspect", "source_positions", "clear_cache", "cache_key"]
