"""Resampling methods: fisheye image + map -> corrected view.

Methods (:data:`METHODS`):

* ``nearest``, ``bilinear`` (the paper's), ``bicubic``, ``lanczos4`` — one
  ``cv2.remap`` with the float32 map, ``BORDER_CONSTANT`` with the fill
  value (so invalid pixels, whose map holds ``INVALID``, come out as the
  fill); the few valid pixels whose kernel reaches past the frame (within
  0, 0, 1 and 3 px of its outer pixel centres) are resampled again with
  the frame's edge pixels repeated past it (``BORDER_REPLICATE``, compact
  maps), so no valid pixel reads the fill.  Every method keeps that rule:
  a constant image comes out as the constant at every valid pixel
  (tests/test_edges.py).
* ``nearest_fixed``, ``bilinear_fixed``, ``bicubic_fixed``,
  ``lanczos4_fixed`` — the same with fixed-point maps
  (``cv2.convertMaps(..., CV_16SC2)``: positions quantised to 1/32 px, what
  ``cv2.fisheye.undistortImage`` uses).  ``nearest_fixed`` rounds to the
  nearest pixel as ``nearest`` does.
* ``prefilter`` — antialiased at bilinear's per-frame cost: each pixel is one
  bilinear sample of the source, or of a Gaussian-prefiltered copy of it
  where the map shrinks the image (:func:`prefilter_plan`): the copy whose
  blur is the largest at most half an output pixel (``sigma <= rho / 2``,
  ``rho`` the RMS of the Jacobian's two column lengths), from a ladder of
  copies about a half-octave apart (sigma 0.71, 0.96, 1.50, 1.98, 3.0, 4.0,
  ... source px; each level box-averaged from the one below, then blurred
  once, so a copy's samples are at least 0.7 sigma apart and bilinear reads
  it without the level-to-level jumps of trilinear mip-mapping).  Only the
  parts of the copies some pixel samples are made, per frame; pixels with
  ``rho < 1.41`` read the source itself, so a map that nowhere shrinks the
  image by more than that costs one remap and gives ``bilinear`` bit for bit.
  Measured at 0.25x on the analytic checkered room (tests/test_prefilter.py):
  PSNR 22.5 dB against bilinear's 22.1 and mipmap's 16.2; flicker of a
  sub-pixel pan 0.27 against mipmap's 0.30 and bilinear's 0.79.
* ``mipmap`` — antialiased trilinear mip-mapping (Williams 1983) whose
  footprint follows the map's local Jacobian: a Gaussian pyramid
  (``cv2.pyrDown``; level k pixel i sits at source ``2**k * i``), a
  per-pixel level ``L = log2(rho) + lod_bias`` with ``rho`` the larger of
  the two column lengths of ``J`` (source px per output px along u and
  along v), a bilinear sample at levels ``floor(L)`` and ``floor(L) + 1``
  and a linear blend.  All levels live in one padded atlas so each of the
  two samples is a single ``cv2.remap``.  Where ``L <= 0`` (magnified) it
  equals ``bilinear``.
* ``aniso`` — anisotropic mip-mapping (the GPU idea, an approximation of
  EWA): the footprint ellipse from ``J J^T``, ``n`` trilinear taps along its
  major axis, each at the level of ``max(minor, major / n)``; ``n`` from the
  map's 99th-percentile anisotropy, at most 8.  Sharper than ``mipmap``
  where the map squeezes one direction only (equirect near the poles);
  ``2 n`` remaps, a quality method rather than a fast one.
* ``supersample`` — brute-force quality reference: ``n x n`` stratified
  sub-pixel positions per output pixel, each mapped exactly through the
  lens (not through the Jacobian) and sampled bilinearly, averaged (a box
  filter over the output pixel).  ``n`` defaults to
  ``clip(ceil(2 * rho_99), 2, 8)``.  Slow; sub-maps are not cached.

Colour images are OpenCV BGR (``grey=True`` converts with
``cv2.COLOR_BGR2GRAY`` first, as the paper does).  Note: ``cv2.remap``
(OpenCV 5.1) interpolates 2-channel and >4-channel float images through
its 1/32-px fixed-point tables (errors ~1e-2 measured against exact
bilinear), so such images are remapped one channel at a time.  Measured
on the ramp ``0.7 x + 0.3 y`` (float32, 256^2 equisolid -> 120^2
perspective), the largest error is 3e-5 for ``bilinear`` with float32
maps and 0.016 (= 1/64 px per axis) for ``bilinear_fixed``, but 0.048 for
``bicubic`` and 0.030 for ``lanczos4`` even with float32 maps (cv2 evaluates those two from
quantised kernel tables; ``lanczos4`` output is identical to
``lanczos4_fixed``).
"""
from __future__ import annotations

import math
import threading

import cv2
import numpy as np

from core.errors import UsageError
from core.views import View
from correction.maps import (
    CHUNK_PIXELS,
    INVALID,
    MAP_BYTES_PER_PIXEL,
    Map,
    build_map,
    check_memory,
    is_cached,
    parallel,
    source_positions,
    view_at_scale,
)

_CV_INTERP = {"nearest": cv2.INTER_NEAREST, "bilinear": cv2.INTER_LINEAR,
              "bicubic": cv2.INTER_CUBIC, "lanczos4": cv2.INTER_LANCZOS4}

#: every method name accepted by :func:`correct`
METHODS = (*_CV_INTERP, *(f"{k}_fixed" for k in _CV_INTERP), "prefilter", "mipmap", "aniso", "supersample")
#: the antialiased methods (filter footprint follows the local Jacobian)
ANTIALIASED = ("prefilter", "mipmap", "aniso")

_PAD = 2  # atlas tile padding (px) holding the fill value
_ROW = 4096  # row length of compact (sparse) maps
#: cv2.remap needs source and output sides below this
MAX_SIDE = 32767


# -- input handling -----------------------------------------------------------
def prepare_image(image, lens, grey: bool = False) -> np.ndarray:
    """Check ``image`` against ``lens.image_size`` and bring it to a dtype cv2.remap takes.

    uint8 / uint16 / int16 / float32 pass through, other dtypes become
    float32; ``(h, w, 1)`` becomes ``(h, w)``; ``grey`` converts BGR(A) to grey.
    """
    a = np.asarray(image)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.ndim not in (2, 3) or a.size == 0:
        raise UsageError(f"image must be (h, w) or (h, w, channels), got shape {a.shape}")
    h, w = a.shape[:2]
    if (w, h) != tuple(lens.image_size):
        raise UsageError(f"image is {w}x{h} but the lens model is for {lens.image_size[0]}x{lens.image_size[1]}")
    if a.dtype not in (np.uint8, np.uint16, np.int16, np.float32):
        a = a.astype(np.float32)
    if grey and a.ndim == 3:
        if a.shape[2] == 3:
            a = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY)
        elif a.shape[2] == 4:
            a = cv2.cvtColor(a, cv2.COLOR_BGRA2GRAY)
        else:
            raise UsageError(f"grey conversion needs 3 or 4 channels, got {a.shape[2]}")
    return np.ascontiguousarray(a)


def _border(fill, nch):
    """cv2 border scalar (4 values) from a scalar or per-channel fill."""
    f = np.atleast_1d(np.asarray(fill, dtype=np.float64))
    if f.size == 1:
        return (float(f[0]),) * 4
    if f.size != nch or nch > 4:
        raise UsageError(f"fill has {f.size} values but the image has {nch} channel(s)")
    return tuple(float(x) for x in f) + (0.0,) * (4 - f.size)


def _remap(img, mx, my, interp, border, mode=cv2.BORDER_CONSTANT):
    """cv2.remap with a constant (or ``mode``) border; 2- and >4-channel images one channel at a time.

    ``mx`` may be a CV_16SC2 table with ``my`` its CV_16UC1 table or None (fixed-point maps).
    """
    nch = 1 if img.ndim == 2 else img.shape[2]
    if nch in (1, 3, 4):
        return cv2.remap(img, mx, my, interp, borderMode=mode, borderValue=border)
    chans = [cv2.remap(np.ascontiguousarray(img[..., c]), mx, my, interp, borderMode=mode,
                       borderValue=_channel_border(border, c)) for c in range(nch)]
    return np.stack(chans, -1)


#: how far (source px) past the pixel its position falls in each cv2 kernel reads: a valid pixel whose
#: position lies within this of the frame's outer pixel centres would read the fill beyond the frame
_REACH = {cv2.INTER_NEAREST: 0, cv2.INTER_LINEAR: 0, cv2.INTER_CUBIC: 1, cv2.INTER_LANCZOS4: 3}


def _edge_plan(m: Map, mx, my, interp, fixed=False, tag="map"):
    """The valid pixels of map ``mx, my`` whose ``interp`` kernel reaches past the frame (cached in ``m``).

    Returns None when there are none (a view inside the frame), else ``(idx, ex, ey)``: their flat
    indices and their positions as compact ``(rows, _ROW)`` maps (:data:`INVALID` padding), or the
    fixed-point tables of those (``fixed``: the same 1/32-px rounding as :func:`fixed_maps`).
    """
    key = ("edges", tag, int(interp), bool(fixed))
    if key in m.extras:
        return m.extras[key]
    w, h = m.lens_size
    r = _REACH[interp] + 1.0 / 16            # 1/16: a position that rounds onto the 1/32 grid past it
    with np.errstate(invalid="ignore"):
        near = m.valid & (mx != INVALID) & ((mx < r) | (mx > w - 1 - r) | (my < r) | (my > h - 1 - r))
    idx = np.flatnonzero(near)
    plan = None
    if idx.size:
        n_pad = -(-idx.size // _ROW) * _ROW
        ex = np.full(n_pad, INVALID, np.float32)
        ey = np.full(n_pad, INVALID, np.float32)
        ex[:idx.size] = mx.reshape(-1)[idx]
        ey[:idx.size] = my.reshape(-1)[idx]
        ex, ey = ex.reshape(-1, _ROW), ey.reshape(-1, _ROW)
        if fixed:
            ex, ey = cv2.convertMaps(ex, ey, cv2.CV_16SC2, nninterpolation=interp == cv2.INTER_NEAREST)
            ey = ey if ey is not None and ey.size else None
        plan = (idx, ex, ey)
    m.extras[key] = plan
    return plan


def _fix_edges(out, img, edges, interp, border):
    """Resample ``edges`` (:func:`_edge_plan`) with the frame's edge pixels repeated past it, into ``out``."""
    if edges is None:
        return out
    idx, ex, ey = edges
    vals = _remap(img, ex, ey, interp, border, cv2.BORDER_REPLICATE)
    nch = 1 if out.ndim == 2 else out.shape[2]
    out.reshape(-1, nch)[idx] = vals.reshape(-1, nch)[:idx.size]
    return out


def _cv_method(img, m: Map, interp, border, mx=None, my=None, tag="map"):
    """One ``cv2.remap`` of ``img`` through ``m`` (or through ``mx, my``: a map of ``m``'s shape with some
    pixels :data:`INVALID`) with a constant border, valid pixels near the frame's edge redone with the
    edge repeated: no valid pixel reads the fill."""
    if mx is None:
        mx, my = m.map_x, m.map_y
    out = _remap(img, mx, my, interp, border)
    return _fix_edges(out, img, _edge_plan(m, mx, my, interp, tag=tag), interp, border)


def _channel_border(border, c):
    return (border[c] if c < 4 else border[0],) * 4


def _fill_pixel(border, nch, dtype):
    """The fill value as one pixel (``(nch,)`` array, or a scalar array for one channel)."""
    vals = [border[c] if c < 4 else border[0] for c in range(nch)]
    return np.asarray(vals if nch > 1 else vals[0], dtype=np.float64).astype(dtype)


# -- methods ------------------------------------------------------------------
def fixed_maps(m: Map, nearest: bool = False):
    """``cv2.convertMaps`` CV_16SC2 tables of ``m`` (cached): (map1, map2 or None)."""
    key = ("fixed", nearest)
    if key not in m.extras:
        m1, m2 = cv2.convertMaps(m.map_x, m.map_y, cv2.CV_16SC2, nninterpolation=nearest)
        m.extras[key] = (m1, m2 if m2 is not None and m2.size else None)
    return m.extras[key]


def _apply_fixed(img, m, interp, border):
    m1, m2 = fixed_maps(m, interp == cv2.INTER_NEAREST)
    out = _remap(img, m1, m2, interp, border)
    return _fix_edges(out, img, _edge_plan(m, m.map_x, m.map_y, interp, fixed=True), interp, border)


def footprint(m: Map) -> np.ndarray:
    """``rho (h, w)``: the larger column length of the map Jacobian (source px per output px); NaN if unknown."""
    J = m.jacobian()
    h, w = J.shape[:2]
    out = np.empty((h, w), np.float32)
    rows = max(1, CHUNK_PIXELS // max(1, w))

    def block(lo):
        b = J[lo:lo + rows]
        out[lo:lo + rows] = np.fmax(np.hypot(b[..., 0, 0], b[..., 1, 0]), np.hypot(b[..., 0, 1], b[..., 1, 1]))

    parallel(block, range(0, h, rows))
    return out


def _atlas_layout(src_w, src_h, K, pad=_PAD):
    """Tile origins ``[(x0, y0, wk, hk)]`` (level k's pixel (0, 0) at atlas ``(x0, y0)``) and atlas (W, H).

    Level 0 on the left, levels 1..K stacked on its right; every tile has a
    ``pad``-pixel frame of the fill value.
    """
    tiles = [(pad, pad, src_w, src_h)]
    wk, hk = src_w, src_h
    y = 0
    x_right = src_w + 2 * pad
    for _ in range(K):
        wk, hk = (wk + 1) // 2, (hk + 1) // 2
        tiles.append((x_right + pad, y + pad, wk, hk))
        y += hk + 2 * pad
    W = x_right + (tiles[1][2] + 2 * pad if K else 0)
    H = max(src_h + 2 * pad, y)
    return tiles, (W, H)


def max_level(src_w, src_h):
    return max(0, int(math.floor(math.log2(max(1, min(src_w, src_h))))))


def _levels(rho, lod_bias, valid, src_size):
    """Mip level ``L = log2(rho) + lod_bias`` (0 where unknown) and the number of levels K above 0 needed."""
    with np.errstate(divide="ignore", invalid="ignore"):
        L = np.log2(rho) + lod_bias
    L = np.where(np.isfinite(L), L, 0.0)
    Lmax = float(L[valid].max()) if valid.any() else 0.0
    return L, min(max_level(*src_size), max(0, int(math.ceil(Lmax))))


def _trilinear_maps(x, y, L, valid, tiles, K):
    """Atlas maps of the two levels around ``L`` for source positions ``x, y`` (float32 maps) and their weights.

    Returns ``(ax0, ay0, ax1, ay1, w0, w1)`` float32; level k's pixel i sits at source ``2**k * i``,
    and a position is clipped to the level's first and last pixel centres (``[0, wk - 1]``: the
    level's edge pixels repeated past it), so a valid pixel never reads the tile's fill frame.  The
    weights are scaled by :data:`_WSCALE` (see :func:`_blend`).  In float32 over row blocks on the
    map's threads: each entry is one correctly rounded sum of the tile origin (an integer) and an
    exact quantity (a float32 position times a power of two, clipped to integers), as the float64
    sum rounded to float32.
    """
    h, w = x.shape
    ox, oy, wk, hk = (np.array([tl[i] for tl in tiles], np.float32) for i in range(4))
    inv = np.exp2(-np.arange(K + 1, dtype=np.float32))
    out = [np.empty((h, w), np.float32) for _ in range(6)]
    rows = max(1, CHUNK_PIXELS // max(1, w))
    bad = np.float32(INVALID)

    def block(lo):
        sl = slice(lo, lo + rows)
        Lb = np.clip(L[sl], 0.0, K)
        k0 = np.minimum(np.floor(Lb), K - 1).astype(np.int32)
        t = (Lb - k0).astype(np.float32)
        vb = valid[sl]
        for j, k in enumerate((k0, k0 + 1)):
            s = inv[k]
            out[2 * j][sl] = np.where(vb, ox[k] + np.clip(x[sl] * s, 0.0, wk[k] - 1), bad)
            out[2 * j + 1][sl] = np.where(vb, oy[k] + np.clip(y[sl] * s, 0.0, hk[k] - 1), bad)
        out[4][sl] = (1.0 - t) * _WSCALE
        out[5][sl] = t * _WSCALE

    parallel(block, range(0, h, rows))
    return tuple(out)


#: below this fraction of pixels that blend two levels, ``mipmap`` samples the
#: second level only at those pixels (compact (n, 1) maps) instead of everywhere
SPARSE_BLEND = 0.5


def mip_plan(m: Map, lod_bias: float = 0.0, sparse: bool | None = None) -> dict:
    """Per-pixel trilinear sampling plan of ``m`` (cached per ``lod_bias`` and ``sparse``).

    Returns a dict with ``K`` (levels above 0 used), ``tiles``/``atlas_size``
    (see :func:`_atlas_layout`), atlas maps ``ax0, ay0`` (level floor(L)),
    ``ax1, ay1`` (level floor(L)+1) and blend weights ``w0, w1`` (float32).
    With ``sparse`` (default: when fewer than :data:`SPARSE_BLEND` of the
    pixels have a non-zero second weight) ``ax1, ay1, w0, w1`` are ``(n, 1)``
    arrays for the flat pixel indices ``idx`` that blend; elsewhere the first
    level alone is exact.
    """
    key = ("mip", float(lod_bias), sparse)
    if key in m.extras:
        return m.extras[key]
    L, K = _levels(footprint(m), lod_bias, m.valid, m.lens_size)
    plan = {"K": K}
    if K:
        tiles, size = _atlas_layout(*m.lens_size, K)
        names = ("ax0", "ay0", "ax1", "ay1", "w0", "w1")
        plan.update(zip(names, _trilinear_maps(m.map_x, m.map_y, L, m.valid, tiles, K)))
        plan["tiles"], plan["atlas_size"] = tiles, size
        blend = (plan["w1"] > 0) & m.valid
        use_sparse = (blend.mean() < SPARSE_BLEND) if sparse is None else bool(sparse)
        if use_sparse:
            idx = np.flatnonzero(blend)
            plan["idx"] = idx
            n_pad = -(-idx.size // _ROW) * _ROW          # cv2.remap wants both sides < 32767: rows of _ROW
            for k, pad_value in (("ax1", INVALID), ("ay1", INVALID), ("w0", _WSCALE), ("w1", 0.0)):
                a = np.full(n_pad, pad_value, np.float32)
                a[:idx.size] = plan[k].reshape(-1)[idx]
                plan[k] = a.reshape(-1, _ROW)
    m.extras[key] = plan
    return plan


def ellipse(m: Map):
    """Footprint ellipse of each output pixel in the source (from ``J J^T``).

    Returns ``(s1, s2, e1)`` float32 (cached with the map): the singular
    values of J (``s1 >= s2``), i.e. the lengths in source px that one output
    pixel spans along the ellipse's major and minor axes, and the unit major
    direction ``e1 (h, w, 2)`` in source coordinates.
    """
    if "ellipse" in m.extras:
        return m.extras["ellipse"]
    J = m.jacobian().astype(np.float64)
    a = J[..., 0, 0] ** 2 + J[..., 0, 1] ** 2          # (J J^T)_xx
    c = J[..., 1, 0] ** 2 + J[..., 1, 1] ** 2          # (J J^T)_yy
    b = J[..., 0, 0] * J[..., 1, 0] + J[..., 0, 1] * J[..., 1, 1]
    mean, diff = 0.5 * (a + c), np.sqrt(0.25 * (a - c) ** 2 + b * b)
    l1, l2 = mean + diff, np.maximum(mean - diff, 0.0)
    ang = 0.5 * np.arctan2(2 * b, a - c)
    out = (np.sqrt(l1).astype(np.float32), np.sqrt(l2).astype(np.float32),
           np.stack([np.cos(ang), np.sin(ang)], -1).astype(np.float32))
    m.extras["ellipse"] = out
    return out


def aniso_taps(m: Map, max_taps: int = 8) -> int:
    """Taps of ``aniso`` for map ``m``: ``clip(ceil(p99 of s1 / s2), 1, max_taps)`` (cached)."""
    key = ("aniso_taps", int(max_taps))
    if key not in m.extras:
        s1, s2, _ = ellipse(m)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = (s1 / s2)[m.valid]
        r = r[np.isfinite(r)]
        m.extras[key] = int(np.clip(math.ceil(np.percentile(r, 99)) if r.size else 1, 1, max_taps))
    return m.extras[key]


def aniso_plan(m: Map, lod_bias: float = 0.0, taps: int | None = None) -> dict:
    """Sampling plan of ``aniso`` (cached per ``lod_bias`` and tap count); see :func:`_apply_aniso`.

    Per pixel and for each level it reads (the two around ``L``; level 0
    alone where no pixel needs a coarser one): the atlas position of the
    footprint centre ``b`` (clipped to the level's first and last pixel
    centres) and the step ``d`` such that tap ``c`` (in ``[-0.5, 0.5]``)
    samples ``b + c d``.  The atlas frame (``pad``) is wide enough that no
    tap leaves its tile's frame, so taps need no clipping, except at the
    pixels some tap of which would leave the tile itself (near the frame's
    edge): ``edge`` lists those, with every tap clipped to its level's pixel
    centres (compact maps), and they are redone.  ``bilinear``: True where
    every tap coincides and no pixel needs a coarser level (a magnified
    map): ``aniso`` is then ``bilinear``.
    """
    n = aniso_taps(m) if taps is None else int(taps)
    if n < 1:
        raise UsageError(f"aniso taps must be >= 1, got {n}")
    key = ("aniso", float(lod_bias), n)
    if key in m.extras:
        return m.extras[key]
    s1, s2, e1 = (a.astype(np.float64) for a in ellipse(m))
    rho = np.fmax(s2, s1 / n)
    L, K = _levels(rho, lod_bias, m.valid, m.lens_size)
    valid = m.valid
    # the taps spread over what their own filter does not cover: at least one source px (bilinear's
    # support at level 0), so a footprint under one source px along its major axis needs no spread
    with np.errstate(invalid="ignore"):
        span = np.where(valid & np.isfinite(s1 - rho), np.maximum(s1 - np.fmax(rho, 1.0), 0.0), 0.0)
    plan = {"K": K, "n": n, "bilinear": K == 0 and not np.any(span > 0)}
    if plan["bilinear"]:
        m.extras[key] = plan
        return plan
    pad = int(math.ceil(n * 2.0 ** max(0.0, -lod_bias))) + 2
    tiles, size = _atlas_layout(*m.lens_size, K, pad)
    L = np.clip(L, 0.0, K)
    k0 = np.minimum(np.floor(L), max(K - 1, 0)).astype(np.int32)
    levels = (k0, k0 + 1) if K else (k0,)
    span = np.minimum(span, 2.0 * (pad - 2) * np.exp2(k0))     # taps stay inside the frame
    e1 = np.where(np.isfinite(e1), e1, 0.0)
    ox, oy, wk, hk = (np.array([tl[i] for tl in tiles], np.float64) for i in range(4))
    x = m.map_x.astype(np.float64)
    y = m.map_y.astype(np.float64)
    edge = np.zeros(m.shape, bool)
    parts = []
    for j, k in enumerate(levels):
        sc = np.exp2(-k.astype(np.float64))
        cx = np.clip(x * sc, 0.0, wk[k] - 1)
        cy = np.clip(y * sc, 0.0, hk[k] - 1)
        dx = span * e1[..., 0] * sc
        dy = span * e1[..., 1] * sc
        edge |= valid & ((cx - 0.5 * np.abs(dx) < 0) | (cx + 0.5 * np.abs(dx) > wk[k] - 1)
                         | (cy - 0.5 * np.abs(dy) < 0) | (cy + 0.5 * np.abs(dy) > hk[k] - 1))
        plan[f"bx{j}"] = np.where(valid, ox[k] + cx, INVALID).astype(np.float32)
        plan[f"by{j}"] = np.where(valid, oy[k] + cy, INVALID).astype(np.float32)
        plan[f"dx{j}"] = np.where(valid, dx, 0.0).astype(np.float32)
        plan[f"dy{j}"] = np.where(valid, dy, 0.0).astype(np.float32)
        parts.append((k, cx, cy, dx, dy))
    if K:
        t = L - k0
        plan["w0"] = np.ascontiguousarray((1.0 - t) * _WSCALE, np.float32)
        plan["w1"] = np.ascontiguousarray(t * _WSCALE, np.float32)
    idx = np.flatnonzero(edge)
    if idx.size:
        n_pad = -(-idx.size // _ROW) * _ROW

        def compact(a, pad_value):
            out = np.full(n_pad, pad_value, np.float32)
            out[:idx.size] = a
            return out.reshape(-1, _ROW)

        tap_maps = []
        for i in range(n):
            c = i / (n - 1) - 0.5 if n > 1 else 0.0
            per_level = []
            for k, cx, cy, dx, dy in parts:
                kk = k.ravel()[idx]
                tx = ox[kk] + np.clip(cx.ravel()[idx] + c * dx.ravel()[idx], 0.0, wk[kk] - 1)
                ty = oy[kk] + np.clip(cy.ravel()[idx] + c * dy.ravel()[idx], 0.0, hk[kk] - 1)
                per_level.append((compact(tx, INVALID), compact(ty, INVALID)))
            tap_maps.append(per_level)
        weights = ((compact(plan["w0"].ravel()[idx], _WSCALE), compact(plan["w1"].ravel()[idx], 0.0))
                   if K else None)
        plan["edge"] = (idx, tap_maps, weights)
    plan["tiles"], plan["atlas_size"] = tiles, size
    m.extras[key] = plan
    return plan


#: the blend weights of mipmap and aniso plans are ``(1 - t, t)`` times this: ``cv2.blendLinear``
#: divides by ``w0 + w1 + 1e-5``, which biased every blended pixel by -1e-5 relative with unit
#: weights (0.8 -> 0.799992) and leaves 1e-11 (below float32 rounding) with these
_WSCALE = np.float32(2.0 ** 20)


def _blend(a, b, w0, w1):
    """Per-pixel ``(a w0 + b w1) / (w0 + w1)`` in the dtype of ``a`` (weights scaled by :data:`_WSCALE`)."""
    nch = 1 if a.ndim == 2 else a.shape[2]
    if nch in (1, 3, 4) and a.dtype in (np.uint8, np.float32):
        return cv2.blendLinear(a, b, w0, w1)
    if a.ndim == 3:
        w0, w1 = w0[..., None], w1[..., None]
    out = (a.astype(np.float32) * w0 + b.astype(np.float32) * w1) * np.float32(1.0 / _WSCALE)
    return _cast(out, a.dtype)


def _cast(out, dtype):
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        out = np.clip(np.rint(out), info.min, info.max)
    return out.astype(dtype)


def _apply_aniso(img, m, border, lod_bias=0.0, taps=None):
    """Anisotropic mip-mapping: ``n`` trilinear taps along the footprint's major axis.

    Per pixel, with footprint lengths ``s1 >= s2`` (:func:`ellipse`): each tap
    filters ``rho = max(s2, s1 / n)`` (its level ``log2(rho) + lod_bias``),
    and the ``n`` taps are spread evenly over ``+-(s1 - max(rho, 1)) / 2``
    along the major direction (a tap at level 0 is a bilinear sample, itself
    one source px wide), equally weighted, so together they cover the major
    axis while the minor axis gets the level's own filter; this holds where
    no pixel needs a coarser level too (a map squeezed along one direction
    only).  Where the footprint is isotropic every tap coincides and this is
    trilinear mip-mapping at ``rho = s1``.  A tap never reads past the
    frame: near its edge the taps are clipped to the level's edge pixels.
    """
    plan = aniso_plan(m, lod_bias, taps)
    if plan["bilinear"]:
        return _cv_method(img, m, cv2.INTER_LINEAR, border)
    n = plan["n"]
    two = "bx1" in plan
    atlas = build_atlas(img, plan["tiles"], plan["atlas_size"], border)

    def tap(ax0, ay0, ax1=None, ay1=None, w0=None, w1=None):
        s = _remap(atlas, ax0, ay0, cv2.INTER_LINEAR, border)
        if ax1 is not None:
            s = _blend(s, _remap(atlas, ax1, ay1, cv2.INTER_LINEAR, border), w0, w1)
        return s.astype(np.float32)

    def add(acc, s):
        return s if acc is None else cv2.add(acc, s) if s.ndim == 2 or s.shape[2] <= 4 else acc + s

    acc = None
    for i in range(n):
        c = i / (n - 1) - 0.5 if n > 1 else 0.0
        ax0, ay0 = cv2.scaleAdd(plan["dx0"], c, plan["bx0"]), cv2.scaleAdd(plan["dy0"], c, plan["by0"])
        if two:
            ax1, ay1 = cv2.scaleAdd(plan["dx1"], c, plan["bx1"]), cv2.scaleAdd(plan["dy1"], c, plan["by1"])
            acc = add(acc, tap(ax0, ay0, ax1, ay1, plan["w0"], plan["w1"]))
        else:
            acc = add(acc, tap(ax0, ay0))
    if "edge" in plan:                       # the pixels whose taps reach past the frame, taps clipped
        idx, tap_maps, weights = plan["edge"]
        e = None
        for per_level in tap_maps:
            e = add(e, tap(*per_level[0], *per_level[1], *weights) if two else tap(*per_level[0]))
        nch = 1 if acc.ndim == 2 else acc.shape[2]
        acc.reshape(-1, nch)[idx] = e.reshape(-1, nch)[:idx.size]
    return _cast(acc * np.float32(1.0 / n), img.dtype)


def build_atlas(img, tiles, size, border):
    """The Gaussian pyramid of ``img`` packed into one atlas, tiles padded with the fill value."""
    W, H = size
    if max(W, H) >= MAX_SIDE:
        raise UsageError(f"the mip atlas of a {img.shape[1]}x{img.shape[0]} image is {W}x{H}, above cv2.remap's "
                         f"{MAX_SIDE} px limit")
    shape = (H, W) + img.shape[2:]
    atlas = np.empty(shape, img.dtype)   # only the tiles and their frames are ever sampled
    fillv = _fill_pixel(border, 1 if img.ndim == 2 else img.shape[2], img.dtype)
    p = tiles[0][0]                      # frame width (level 0 sits at (p, p))
    level = img
    for k, (x0, y0, wk, hk) in enumerate(tiles):
        if k:
            level = cv2.pyrDown(level)
        atlas[y0 - p:y0, x0 - p:x0 + wk + p] = fillv
        atlas[y0 + hk:y0 + hk + p, x0 - p:x0 + wk + p] = fillv
        atlas[y0:y0 + hk, x0 - p:x0] = fillv
        atlas[y0:y0 + hk, x0 + wk:x0 + wk + p] = fillv
        atlas[y0:y0 + hk, x0:x0 + wk] = level
    return atlas


def _apply_mipmap(img, m, border, lod_bias=0.0, sparse=None):
    plan = mip_plan(m, lod_bias, sparse)
    if plan["K"] == 0:
        return _cv_method(img, m, cv2.INTER_LINEAR, border)
    atlas = build_atlas(img, plan["tiles"], plan["atlas_size"], border)
    a = _remap(atlas, plan["ax0"], plan["ay0"], cv2.INTER_LINEAR, border)
    b = _remap(atlas, plan["ax1"], plan["ay1"], cv2.INTER_LINEAR, border)
    if "idx" not in plan:
        return _blend(a, b, plan["w0"], plan["w1"])
    idx = plan["idx"]
    if idx.size:
        flat = a.reshape(a.shape[0] * a.shape[1], -1)
        sub = np.zeros((b.shape[0] * _ROW, flat.shape[1]), a.dtype)
        sub[:idx.size] = flat[idx]
        sub = sub.reshape(b.shape)
        flat[idx] = _blend(sub, b, plan["w0"], plan["w1"]).reshape(-1, flat.shape[1])[:idx.size]
    return a


# -- prefilter: one remap of per-pixel-chosen Gaussian-prefiltered copies ------------
#: the two blur kernels of each pyramid level (ksize, sigma of cv2.GaussianBlur): about
#: [1 2 1] / 4 and a 5-tap Gaussian, so the ladder of blurs steps by about sqrt(2)
PREFILTER_KERNELS = ((3, 0.85), (5, 1.0))
#: ``prefilter`` samples the most blurred copy whose Gaussian sigma is at most this
#: fraction of the pixel's footprint (source px per output px): half an output pixel
PREFILTER_SIGMA = 0.5
_FRAME = 2   # fill frame (px) between atlas tiles


def _kernel_var(ksize, sigma):
    k = cv2.getGaussianKernel(ksize, sigma).ravel()
    x = np.arange(ksize) - (ksize - 1) / 2
    return float(np.sum(k * x * x))


def _level_side(n, j):
    """Pixels along a side of ``n`` source px at ``prefilter``'s level ``j``: ``ceil(n / 2**j)``."""
    return -(-int(n) // (1 << int(j)))


def prefilter_ladder(src_size, levels: int | None = None):
    """The blurred copies ``prefilter`` may sample: ``[(level, kernel index, sigma)]``, sigma increasing.

    Level ``j`` is the source box-averaged over ``2**j x 2**j`` pixels
    (``cv2.resize(..., INTER_AREA)`` halving ``j`` times, an odd last row or
    column repeated first: its pixel ``i`` covers source ``[2**j i, 2**j (i +
    1))``, the frame's edge pixels repeated past it; ``ceil(side / 2**j)``
    pixels a side);
    a copy is that level blurred by one of :data:`PREFILTER_KERNELS`.  Its
    ``sigma`` (source px) is exact for the filter applied: ``sqrt((4**j - 1) / 12
    + 4**j var(kernel))``.  Sigmas: 0.71, 0.96, 1.50, 1.98, 3.04, 3.99, ...
    Levels stop where a side would fall below 2 px.
    """
    w, h = src_size
    out = []
    j = 0
    while (w >> j) >= 2 and (h >> j) >= 2 and (levels is None or j < levels):
        s2 = 4.0 ** j
        for k, (ks, sg) in enumerate(PREFILTER_KERNELS):
            out.append((j, k, math.sqrt((s2 - 1) / 12 + s2 * _kernel_var(ks, sg))))
        j += 1
    return out


def footprint_rms(m: Map) -> np.ndarray:
    """``sqrt((|J_u|^2 + |J_v|^2) / 2)`` (h, w) float32: the RMS of the Jacobian's two column lengths.

    Source px per output px: ``rho`` for an isotropic map, between the
    geometric mean and the larger column where the footprint is anisotropic.
    NaN where the Jacobian is unknown.
    """
    J = m.jacobian()
    h, w = J.shape[:2]
    out = np.empty((h, w), np.float32)
    rows = max(1, CHUNK_PIXELS // max(1, w))

    def block(lo):
        b = J[lo:lo + rows].reshape(-1, 4)
        out[lo:lo + rows] = np.sqrt(np.float32(0.5) * np.einsum("ij,ij->i", b, b)).reshape(-1, w)

    parallel(block, range(0, h, rows))
    return out


def _shelf_pack(sizes, width):
    """Origins ``[(x, y)]`` of rectangles ``[(w, h)]`` in shelves of ``width``, with a :data:`_FRAME` border
    around each (the atlas edges included); returns the origins and the atlas height."""
    order = sorted(range(len(sizes)), key=lambda i: -sizes[i][1])
    pos = [None] * len(sizes)
    x = y = _FRAME
    shelf = 0
    for i in order:
        w, h = sizes[i]
        if x > _FRAME and x + w + _FRAME > width:
            x, y, shelf = _FRAME, y + shelf + _FRAME, 0
        pos[i] = (x, y)
        x += w + _FRAME
        shelf = max(shelf, h)
    return pos, y + shelf + _FRAME


#: rows per block when finding the bands of output rows that sample a blurred copy
_BAND_ROWS = 32


def prefilter_plan(m: Map, lod_bias: float = 0.0) -> dict:
    """Sampling plan of ``prefilter`` for map ``m`` (cached per ``lod_bias``); see :func:`_apply_prefilter`.

    Per valid pixel the copy (:func:`prefilter_ladder`) with the largest
    ``sigma <= PREFILTER_SIGMA * rho * 2**lod_bias`` (``rho`` =
    :func:`footprint_rms`), or the source itself where none qualifies.  Only
    the part of each copy that some pixel samples is made (its bounding box,
    in level pixels), and only the part of each level those need; the
    copies are packed into one atlas, each framed by the fill value.

    Returns a dict: ``share`` (fraction of valid pixels that sample a copy),
    ``map_x, map_y`` (the map with those pixels set to :data:`INVALID`: the
    first remap, of the source itself), ``tiles`` (``[(level, kernel, sigma,
    (x0, x1, y0, y1) box in level px, (X, Y) atlas origin of the box)]``),
    ``levels`` (``{j: box of level j needed}``), ``atlas_size`` ``(W, H)``
    (None when no pixel needs a copy: ``prefilter`` is then ``bilinear``),
    and ``bands``: ``[(r0, r1, ax, ay)]``, the output rows that sample the
    atlas and their atlas coordinates (:data:`INVALID` elsewhere).
    """
    key = ("prefilter", float(lod_bias))
    if key in m.extras:
        return m.extras[key]
    sw, sh = m.lens_size
    ladder = prefilter_ladder(m.lens_size)
    sig = np.array([t[2] for t in ladder], np.float32) / np.float32(PREFILTER_SIGMA * 2.0 ** lod_bias)
    rho = footprint_rms(m)
    sel = np.empty(m.shape, np.int16)                                    # -1: the source itself
    rows = max(1, CHUNK_PIXELS // max(1, m.shape[1]))

    def block(lo):
        r = rho[lo:lo + rows]
        sel[lo:lo + rows] = -1
        with np.errstate(invalid="ignore"):
            big = (r >= sig[0]) & m.valid[lo:lo + rows]                  # NaN footprints stay -1
        if big.any():
            sel[lo:lo + rows][big] = np.searchsorted(sig, r[big], side="right") - 1

    parallel(block, range(0, m.shape[0], rows))
    plan = {"tiles": [], "levels": {}, "atlas_size": None, "bands": [], "map_x": m.map_x, "map_y": m.map_y,
            "lock": threading.Lock()}
    use = sel >= 0
    plan["share"] = float(np.count_nonzero(use)) / max(1, int(m.valid.sum()))
    if not use.any():
        m.extras[key] = plan
        return plan
    s_px = np.exp2(-np.array([t[0] for t in ladder], np.float64))          # level px per source px
    boxes = []
    idx = np.flatnonzero(use)
    t_of = sel.ravel()[idx]
    sc = s_px[t_of]
    lw = np.array([_level_side(sw, t[0]) for t in ladder])                 # level sides (odd ones rounded up)
    lh = np.array([_level_side(sh, t[0]) for t in ladder])
    # the position in the copy's level, clipped to its first and last pixel centres: the edge pixels
    # repeated past them, so no valid pixel reads the fill between the tiles
    tx = np.clip((m.map_x.ravel()[idx].astype(np.float64) + 0.5) * sc - 0.5, 0.0, lw[t_of] - 1)
    ty = np.clip((m.map_y.ravel()[idx].astype(np.float64) + 0.5) * sc - 0.5, 0.0, lh[t_of] - 1)
    for t in np.unique(t_of):
        j, k, s = ladder[t]
        on = t_of == t
        wj, hj = lw[t], lh[t]
        box = (int(np.floor(tx[on].min())), min(int(wj), int(np.floor(tx[on].max())) + 2),
               int(np.floor(ty[on].min())), min(int(hj), int(np.floor(ty[on].max())) + 2))
        boxes.append((int(t), j, k, s, box))
    # the part of each level the copies need (their boxes widened by the kernel radius), and of
    # the level below for the box average; level 0 is the source itself
    need = {}
    for t, j, k, s, (x0, x1, y0, y1) in boxes:
        r = PREFILTER_KERNELS[k][0] // 2
        need[j] = _union(need.get(j), (x0 - r, x1 + r, y0 - r, y1 + r), (_level_side(sw, j), _level_side(sh, j)))
    for j in range(max(need), 0, -1):
        x0, x1, y0, y1 = need[j]
        need[j - 1] = _union(need.get(j - 1), (2 * x0, 2 * x1, 2 * y0, 2 * y1),
                             (_level_side(sw, j - 1), _level_side(sh, j - 1)))
    sizes = [(b[1] - b[0], b[3] - b[2]) for *_, b in boxes]
    width = max(sw, max(w for w, _ in sizes) + 2 * _FRAME)
    pos, height = _shelf_pack(sizes, width)
    origin_x = np.zeros(len(ladder))
    origin_y = np.zeros(len(ladder))
    for (t, j, k, s, box), (X, Y) in zip(boxes, pos):
        origin_x[t], origin_y[t] = X - box[0], Y - box[2]
        plan["tiles"].append((j, k, s, box, (X, Y)))
    if max(width, height) >= MAX_SIDE:
        raise UsageError(f"the prefilter atlas of a {sw}x{sh} image is {width}x{height}, above cv2.remap's "
                         f"{MAX_SIDE} px limit")
    h, w = m.shape
    ax = np.full(h * w, INVALID, np.float32)
    ay = np.full(h * w, INVALID, np.float32)
    ax[idx] = origin_x[t_of] + tx
    ay[idx] = origin_y[t_of] + ty
    ax, ay = ax.reshape(h, w), ay.reshape(h, w)
    first_x, first_y = m.map_x.copy(), m.map_y.copy()
    first_x[use] = INVALID
    first_y[use] = INVALID
    rows = use.any(axis=1)
    blocks = np.flatnonzero(np.add.reduceat(rows, np.arange(0, h, _BAND_ROWS)))   # blocks of rows with copies
    for b in blocks:
        r0, r1 = b * _BAND_ROWS, min(h, (b + 1) * _BAND_ROWS)
        if plan["bands"] and plan["bands"][-1][1] == r0:
            r0 = plan["bands"].pop()[0]
        plan["bands"].append((r0, r1, None, None))
    plan["bands"] = [(r0, r1, ax[r0:r1], ay[r0:r1]) for r0, r1, _, _ in plan["bands"]]
    plan.update(levels=need, atlas_size=(width, height), map_x=first_x, map_y=first_y)
    m.extras[key] = plan
    return plan


def _union(a, b, size):
    """Bounding box of boxes ``a`` (or None) and ``b`` ``(x0, x1, y0, y1)``, clipped to ``size`` (w, h)."""
    if a is not None:
        b = (min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3]))
    return (max(0, b[0]), min(size[0], b[1]), max(0, b[2]), min(size[1], b[3]))


def _prefilter_atlas(plan, img, border):
    """The atlas buffer of ``plan`` for images like ``img`` (made once per shape, dtype and fill)."""
    key = (img.shape[2:], img.dtype.str, border)
    atl = plan.setdefault("atlases", {})
    if key not in atl:
        W, H = plan["atlas_size"]
        buf = np.empty((H, W) + img.shape[2:], img.dtype)
        buf[...] = _fill_pixel(border, 1 if img.ndim == 2 else img.shape[2], img.dtype)
        atl.clear()            # one buffer per plan: a new kind of image replaces the last
        atl[key] = buf
    return atl[key]


def _remap_into(src, mx, my, dst):
    """Bilinear ``cv2.remap`` into ``dst`` with a transparent border: pixels whose 2x2 footprint is not
    inside ``src`` (e.g. :data:`INVALID` entries) keep their value."""
    nch = 1 if src.ndim == 2 else src.shape[2]
    if nch in (1, 3, 4):
        cv2.remap(src, mx, my, cv2.INTER_LINEAR, dst=dst, borderMode=cv2.BORDER_TRANSPARENT)
        return
    for c in range(nch):
        d = np.ascontiguousarray(dst[..., c])
        cv2.remap(np.ascontiguousarray(src[..., c]), mx, my, cv2.INTER_LINEAR, dst=d,
                  borderMode=cv2.BORDER_TRANSPARENT)
        dst[..., c] = d


def _apply_prefilter(img, m, border, lod_bias=0.0):
    """``prefilter``: bilinear ``cv2.remap`` of the source and, where the footprint asks for it, of a
    Gaussian-blurred copy (:func:`prefilter_plan`).

    Per frame: each level's needed box is box-averaged from the one below
    (``cv2.resize`` INTER_AREA), each copy's box blurred from its level
    (``cv2.GaussianBlur``, reflected only at the level's own edges) into its
    place in the atlas, the copies on the map's threads; then one remap of
    the source itself for the pixels that need no copy, and one of the atlas
    over the bands of rows that do (into the same output, border
    transparent).  Every pixel comes from exactly one bilinear sample.
    Where no pixel needs a copy (every footprint below ``2 * 0.71`` source px)
    it is ``bilinear`` exactly, at its cost.
    """
    plan = prefilter_plan(m, lod_bias)
    tag = "map" if plan["map_x"] is m.map_x else ("prefilter", float(lod_bias))
    out = _cv_method(img, m, cv2.INTER_LINEAR, border, plan["map_x"], plan["map_y"], tag)
    if plan["atlas_size"] is None:
        return out
    sw, sh = m.lens_size
    with plan["lock"]:
        atlas = _prefilter_atlas(plan, img, border)
        levels = {0: (img, (0, sw, 0, sh))}
        for j in range(1, max(plan["levels"]) + 1):
            x0, x1, y0, y1 = plan["levels"][j]
            lo, (px0, _, py0, _) = levels[j - 1]
            src = lo[2 * y0 - py0:2 * y1 - py0, 2 * x0 - px0:2 * x1 - px0]
            dy, dx = 2 * (y1 - y0) - src.shape[0], 2 * (x1 - x0) - src.shape[1]
            if dx or dy:       # an odd last column / row: repeated, so the last pixel is its own average
                src = cv2.copyMakeBorder(src, 0, dy, 0, dx, cv2.BORDER_REPLICATE)
            levels[j] = (cv2.resize(src, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA), (x0, x1, y0, y1))

        def tile(entry):
            j, k, _, (x0, x1, y0, y1), (X, Y) = entry
            lv, (lx0, lx1, ly0, ly1) = levels[j]
            ks, sg = PREFILTER_KERNELS[k]
            r = ks // 2
            ex0, ex1, ey0, ey1 = max(lx0, x0 - r), min(lx1, x1 + r), max(ly0, y0 - r), min(ly1, y1 + r)
            part = lv[ey0 - ly0:ey1 - ly0, ex0 - lx0:ex1 - lx0]
            blurred = cv2.GaussianBlur(part, (ks, ks), sg, borderType=cv2.BORDER_REFLECT_101)
            atlas[Y:Y + y1 - y0, X:X + x1 - x0] = blurred[y0 - ey0:y1 - ey0, x0 - ex0:x1 - ex0].reshape(
                (y1 - y0, x1 - x0) + img.shape[2:])

        parallel(tile, plan["tiles"])
        for r0, r1, ax, ay in plan["bands"]:
            _remap_into(atlas, ax, ay, out[r0:r1])
    return out


def supersample_n(m: Map) -> int:
    """Default sub-pixel grid size of ``supersample`` for map ``m``."""
    rho = footprint(m)[m.valid]
    rho = rho[np.isfinite(rho)]
    r99 = float(np.percentile(rho, 99)) if rho.size else 1.0
    return int(np.clip(math.ceil(2 * r99), 2, 8))


def _apply_supersample(img, lens, view, m, border, n=None, rows_per_chunk=256):
    n = supersample_n(m) if n is None else int(n)
    if n < 1:
        raise UsageError(f"supersample grid must be >= 1, got {n}")
    w, h = view.size
    src = img.astype(np.float32)
    nch = 1 if src.ndim == 2 else src.shape[2]
    acc = np.zeros((h, w, nch), np.float32)
    cnt = np.zeros((h, w, 1), np.float32)
    offs = (np.arange(n) + 0.5) / n - 0.5
    us = np.arange(w, dtype=np.float64)
    for r0 in range(0, h, rows_per_chunk):
        r1 = min(h, r0 + rows_per_chunk)
        U, V = np.meshgrid(us, np.arange(r0, r1, dtype=np.float64))
        for dv in offs:
            for du in offs:
                x, y, ok = source_positions(lens, view, U + du, V + dv)
                mx = np.where(ok, x, INVALID).astype(np.float32)
                my = np.where(ok, y, INVALID).astype(np.float32)
                s = _remap(src, mx, my, cv2.INTER_LINEAR, border, cv2.BORDER_REPLICATE).reshape(r1 - r0, w, nch)
                acc[r0:r1] += s * ok[..., None]
                cnt[r0:r1] += ok[..., None]
    out = acc / np.maximum(cnt, 1.0)
    out = out[..., 0] if img.ndim == 2 else out
    if np.issubdtype(img.dtype, np.integer):
        info = np.iinfo(img.dtype)
        out = np.clip(np.rint(out), info.min, info.max)
    out = out.astype(img.dtype)
    out[~m.valid] = _fill_pixel(border, nch, img.dtype)
    return out


def apply_map(img, m: Map, method: str = "bilinear", fill=0, *, lens=None, view=None,
              lod_bias: float = 0.0, supersample: int | None = None, taps: int | None = None) -> np.ndarray:
    """Resample a prepared image (:func:`prepare_image`) through map ``m`` with ``method``.

    ``supersample`` needs ``lens`` and ``view`` (its sub-pixel positions are
    mapped exactly); the other methods use only the map.
    """
    if method not in METHODS:
        raise UsageError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    if tuple(img.shape[1::-1]) != tuple(m.lens_size):
        raise UsageError(f"image is {img.shape[1]}x{img.shape[0]} but the map samples a "
                         f"{m.lens_size[0]}x{m.lens_size[1]} image")
    if max(m.shape) >= MAX_SIDE or max(img.shape[:2]) >= MAX_SIDE:
        raise UsageError(f"cv2.remap handles sides below {MAX_SIDE} px; the output is {m.shape[1]}x{m.shape[0]}, "
                         f"the image {img.shape[1]}x{img.shape[0]}")
    nch = 1 if img.ndim == 2 else img.shape[2]
    border = _border(fill, nch)
    if method in _CV_INTERP:
        return _cv_method(img, m, _CV_INTERP[method], border)
    if method.endswith("_fixed"):
        return _apply_fixed(img, m, _CV_INTERP[method[:-6]], border)
    if method == "prefilter":
        return _apply_prefilter(img, m, border, lod_bias)
    if method == "mipmap":
        return _apply_mipmap(img, m, border, lod_bias)
    if method == "aniso":
        return _apply_aniso(img, m, border, lod_bias, taps)
    if lens is None or view is None:
        raise UsageError("supersample needs the lens and the view")
    return _apply_supersample(img, lens, view, m, border, supersample)


#: bytes per output pixel a method keeps beside the map and the output (its plan, the Jacobian),
#: an upper estimate for :func:`check_output`
PLAN_BYTES_PER_PIXEL = {"prefilter": 16 + 4 + 2 + 16, "mipmap": 16 + 4 + 24, "aniso": 16 + 4 + 12 + 40,
                        "supersample": 16 + 4 + 16}


def check_output(view: View, image_shape, dtype, method: str = "bilinear"):
    """Refuse, in one line, an output ``cv2.remap`` cannot make or that would not fit in memory.

    Called by :func:`correct` before the map is built: sides must be below
    :data:`MAX_SIDE`; the map (9 bytes per pixel), the output and the
    method's plan (:data:`PLAN_BYTES_PER_PIXEL`) must fit in the memory
    available now (:func:`correction.maps.check_memory`).
    """
    w, h = view.size
    if max(w, h) >= MAX_SIDE:
        raise UsageError(f"a {w}x{h} output: cv2.remap handles sides below {MAX_SIDE} px")
    shape = tuple(image_shape)
    nch = 1 if len(shape) == 2 else int(np.prod(shape[2:]))
    per_px = MAP_BYTES_PER_PIXEL + nch * np.dtype(dtype).itemsize + PLAN_BYTES_PER_PIXEL.get(method, 4)
    check_memory(w * h * per_px, f"a {w}x{h} {method} output")


def correct(image, lens, view: View | None = None, method: str = "bilinear", fill=0, grey: bool = False, *,
            kind: str | None = None, scale: float | None = None, aspect: float | None = None,
            lod_bias: float = 0.0, supersample: int | None = None, taps: int | None = None, prebuilt=None,
            **view_kwargs):
    """Correct a fisheye ``image`` taken through ``lens`` into a view: the one correction entry point.

    The output geometry is either ``view`` itself, or the view of ``kind`` at
    output ``scale`` that :func:`correction.view_at_scale` picks (``aspect``
    and ``view_kwargs`` — ``fov_deg``, ``vfov_deg``, ``yaw``, ``pitch``,
    ``roll``, ``face`` — describe its extent).  The command line
    (``python -m harness correct``), ``calibrate``'s corrected previews, the
    scale sweep and the harness's correction tasks all correct through here.

    Parameters
    ----------
    image : (h, w) or (h, w, c) array
        The fisheye image, ``(w, h) == lens.image_size`` (BGR for colour).
    lens : core.lens.LensModel
        The lens the image was taken through (true or recovered).
    view : core.views.View, optional
        The output geometry; its size sets the output scale (see
        :func:`correction.magnification`).  Give either ``view`` or
        ``kind`` / ``scale`` / ``view_kwargs``, not both.
    method : str
        One of :data:`METHODS`.
    fill : scalar or per-channel sequence
        Value of pixels the lens does not see.
    grey : bool
        Convert BGR(A) to grey first (the paper's output).
    kind : str, optional
        Without ``view``: the view kind (:data:`correction.VIEW_KINDS`;
        default ``perspective``).
    scale : float, optional
        Without ``view``: output pixels per fisheye pixel at the view centre
        (default 1).
    aspect : float, optional
        Without ``view``: height / width (default
        :func:`correction.natural_aspect` of the kind).
    lod_bias : float
        ``mipmap`` / ``aniso``: added to the level (positive = blurrier).
    supersample : int, optional
        ``supersample`` only: sub-pixel grid size per axis.
    taps : int, optional
        ``aniso`` only: taps along the major axis (default :func:`aniso_taps`).
    prebuilt : Map, optional
        A map of ``view`` already made, used instead of :func:`build_map`'s (the viewer's
        :func:`correction.draft_map` while the view moves).
    **view_kwargs
        Without ``view``: the view's extent and orientation.

    Returns
    -------
    out : (H, W[, c]) array of the input dtype (float32 for other float dtypes)
        The corrected view.
    valid : (H, W) bool
        :attr:`Map.valid` (False where ``out`` holds ``fill``).

    Raises
    ------
    UsageError
        An unknown method, an image that does not match the lens, both
        ``view`` and a kind / scale / extent, a scale
        :func:`view_at_scale` rejects, or an output :func:`check_output`
        refuses (too large for cv2.remap or for the memory available).

    Examples
    --------
    >>> out, valid = correct(img, lens, kind="perspective", scale=2.0, fov_deg=100)   # doctest: +SKIP
    >>> out, valid = correct(img, lens, make_view("equirect", 720, 360), "mipmap")    # doctest: +SKIP
    """
    if method not in METHODS:
        raise UsageError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    if view is None:
        view = view_at_scale(lens, kind or "perspective", 1.0 if scale is None else scale, aspect=aspect,
                             **view_kwargs)
    elif kind is not None or scale is not None or aspect is not None or view_kwargs:
        raise UsageError("give a view or its kind / scale / extent, not both")
    img = prepare_image(image, lens, grey)
    if not is_cached(lens, view):     # a sequence's later frames reuse the map: checked once
        check_output(view, img.shape, img.dtype, method)
    m = build_map(lens, view) if prebuilt is None else prebuilt
    out = apply_map(img, m, method, fill, lens=lens, view=view, lod_bias=lod_bias, supersample=supersample,
                    taps=taps)
    return out, m.valid


__all__ = ["METHODS", "ANTIALIASED", "correct", "apply_map", "prepare_image", "fixed_maps", "mip_plan",
           "prefilter_plan", "prefilter_ladder", "footprint_rms", "check_output",
           "footprint", "ellipse", "aniso_taps", "aniso_plan", "supersample_n", "build_atlas"]
