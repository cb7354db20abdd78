"""Resampling methods: fisheye image + map -> corrected view.

Methods (:data:`METHODS`):

* ``nearest``, ``bilinear`` (the paper's), ``bicubic``, ``lanczos4`` — one
  ``cv2.remap`` with the float32 map, ``BORDER_CONSTANT`` with the fill
  value (so invalid pixels, whose map holds ``INVALID``, come out as the
  fill, and valid pixels within half a pixel of the source border blend
  towards it, exactly as ``cv2.remap`` does).
* ``nearest_fixed``, ``bilinear_fixed``, ``bicubic_fixed``,
  ``lanczos4_fixed`` — the same with fixed-point maps
  (``cv2.convertMaps(..., CV_16SC2)``: positions quantised to 1/32 px, what
  ``cv2.fisheye.undistortImage`` uses).  ``nearest_fixed`` rounds to the
  nearest pixel as ``nearest`` does.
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

import cv2
import numpy as np

from core.errors import UsageError
from core.views import View
from correction.maps import INVALID, Map, build_map, source_positions, view_at_scale

_CV_INTERP = {"nearest": cv2.INTER_NEAREST, "bilinear": cv2.INTER_LINEAR,
              "bicubic": cv2.INTER_CUBIC, "lanczos4": cv2.INTER_LANCZOS4}

#: every method name accepted by :func:`correct`
METHODS = (*_CV_INTERP, *(f"{k}_fixed" for k in _CV_INTERP), "mipmap", "aniso", "supersample")
#: the antialiased methods (filter footprint follows the local Jacobian)
ANTIALIASED = ("mipmap", "aniso")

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


def _remap(img, mx, my, interp, border):
    """cv2.remap with a constant border; 2- and >4-channel images one channel at a time."""
    nch = 1 if img.ndim == 2 else img.shape[2]
    if nch in (1, 3, 4):
        return cv2.remap(img, mx, my, interp, borderMode=cv2.BORDER_CONSTANT, borderValue=border)
    chans = [cv2.remap(np.ascontiguousarray(img[..., c]), mx, my, interp, borderMode=cv2.BORDER_CONSTANT,
                       borderValue=_channel_border(border, c)) for c in range(nch)]
    return np.stack(chans, -1)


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
    nch = 1 if img.ndim == 2 else img.shape[2]
    args = (m1, m2) if m2 is not None else (m1, None)
    if nch in (1, 3, 4):
        return cv2.remap(img, *args, interp, borderMode=cv2.BORDER_CONSTANT, borderValue=border)
    return np.stack([cv2.remap(np.ascontiguousarray(img[..., c]), *args, interp, borderMode=cv2.BORDER_CONSTANT,
                               borderValue=_channel_border(border, c)) for c in range(nch)], -1)


def footprint(m: Map) -> np.ndarray:
    """``rho (h, w)``: the larger column length of the map Jacobian (source px per output px); NaN if unknown."""
    J = m.jacobian()
    a = np.hypot(J[..., 0, 0], J[..., 1, 0])
    b = np.hypot(J[..., 0, 1], J[..., 1, 1])
    return np.fmax(a, b)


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
    """Atlas maps of the two levels around ``L`` for source positions ``x, y`` (float64) and their weights.

    Returns ``(ax0, ay0, ax1, ay1, w0, w1)`` float32; level k's pixel i sits at source ``2**k * i``.
    """
    L = np.clip(L, 0.0, K)
    k0 = np.minimum(np.floor(L), K - 1).astype(np.int32)
    t = (L - k0).astype(np.float32)
    ox, oy, wk, hk = (np.array([tl[i] for tl in tiles], np.float64) for i in range(4))

    def at(k):
        s = np.exp2(k.astype(np.float64))
        ax = ox[k] + np.clip(x / s, -0.5, wk[k] - 0.5)
        ay = oy[k] + np.clip(y / s, -0.5, hk[k] - 0.5)
        return (np.where(valid, ax, INVALID).astype(np.float32),
                np.where(valid, ay, INVALID).astype(np.float32))

    ax0, ay0 = at(k0)
    ax1, ay1 = at(k0 + 1)
    return ax0, ay0, ax1, ay1, np.ascontiguousarray(1.0 - t, np.float32), np.ascontiguousarray(t, np.float32)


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
        x = m.map_x.astype(np.float64)
        y = m.map_y.astype(np.float64)
        names = ("ax0", "ay0", "ax1", "ay1", "w0", "w1")
        plan.update(zip(names, _trilinear_maps(x, y, L, m.valid, tiles, K)))
        plan["tiles"], plan["atlas_size"] = tiles, size
        blend = (plan["w1"] > 0) & m.valid
        use_sparse = (blend.mean() < SPARSE_BLEND) if sparse is None else bool(sparse)
        if use_sparse:
            idx = np.flatnonzero(blend)
            plan["idx"] = idx
            n_pad = -(-idx.size // _ROW) * _ROW          # cv2.remap wants both sides < 32767: rows of _ROW
            for k, pad_value in (("ax1", INVALID), ("ay1", INVALID), ("w0", 1.0), ("w1", 0.0)):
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

    Per pixel and for both levels around ``L``: the atlas position of the
    footprint centre ``b`` and the step ``d`` such that tap ``c`` (in
    ``[-0.5, 0.5]``) samples ``b + c d``; the atlas frame (``pad``) is wide
    enough that no tap leaves its tile's frame, so taps need no clipping.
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
    plan = {"K": K, "n": n}
    if K:
        pad = int(math.ceil(n * 2.0 ** max(0.0, -lod_bias))) + 2
        tiles, size = _atlas_layout(*m.lens_size, K, pad)
        L = np.clip(L, 0.0, K)
        k0 = np.minimum(np.floor(L), K - 1).astype(np.int32)
        t = (L - k0).astype(np.float32)
        span = np.where(np.isfinite(s1 - rho), np.maximum(s1 - rho, 0.0), 0.0)
        span = np.minimum(span, 2.0 * (pad - 2) * np.exp2(k0))     # taps stay inside the frame
        e1 = np.where(np.isfinite(e1), e1, 0.0)
        ox, oy, wk, hk = (np.array([tl[i] for tl in tiles], np.float64) for i in range(4))
        x = m.map_x.astype(np.float64)
        y = m.map_y.astype(np.float64)
        for j, k in enumerate((k0, k0 + 1)):
            sc = np.exp2(-k.astype(np.float64))
            bx = ox[k] + np.clip(x * sc, -0.5, wk[k] - 0.5)
            by = oy[k] + np.clip(y * sc, -0.5, hk[k] - 0.5)
            plan[f"bx{j}"] = np.where(m.valid, bx, INVALID).astype(np.float32)
            plan[f"by{j}"] = np.where(m.valid, by, INVALID).astype(np.float32)
            plan[f"dx{j}"] = np.where(m.valid, span * e1[..., 0] * sc, 0.0).astype(np.float32)
            plan[f"dy{j}"] = np.where(m.valid, span * e1[..., 1] * sc, 0.0).astype(np.float32)
        plan["w0"] = np.ascontiguousarray(1.0 - t, np.float32)
        plan["w1"] = np.ascontiguousarray(t, np.float32)
        plan["tiles"], plan["atlas_size"] = tiles, size
    m.extras[key] = plan
    return plan


def _blend(a, b, w0, w1):
    """Per-pixel ``a w0 + b w1`` in the dtype of ``a``."""
    nch = 1 if a.ndim == 2 else a.shape[2]
    if nch in (1, 3, 4) and a.dtype in (np.uint8, np.float32):
        return cv2.blendLinear(a, b, w0, w1)
    if a.ndim == 3:
        w0, w1 = w0[..., None], w1[..., None]
    out = a.astype(np.float32) * w0 + b.astype(np.float32) * w1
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
    and the ``n`` taps are spread evenly over ``+-(s1 - rho) / 2`` along the
    major direction, equally weighted, so together they cover the major axis
    while the minor axis gets the level's own filter.  Where the footprint is
    isotropic every tap coincides and this is trilinear mip-mapping at
    ``rho = s1``.
    """
    plan = aniso_plan(m, lod_bias, taps)
    if plan["K"] == 0:
        return _remap(img, m.map_x, m.map_y, cv2.INTER_LINEAR, border)
    n = plan["n"]
    atlas = build_atlas(img, plan["tiles"], plan["atlas_size"], border)
    acc = None
    for i in range(n):
        c = i / (n - 1) - 0.5 if n > 1 else 0.0
        a = _remap(atlas, cv2.scaleAdd(plan["dx0"], c, plan["bx0"]), cv2.scaleAdd(plan["dy0"], c, plan["by0"]),
                   cv2.INTER_LINEAR, border)
        b = _remap(atlas, cv2.scaleAdd(plan["dx1"], c, plan["bx1"]), cv2.scaleAdd(plan["dy1"], c, plan["by1"]),
                   cv2.INTER_LINEAR, border)
        s = _blend(a, b, plan["w0"], plan["w1"]).astype(np.float32)
        acc = s if acc is None else cv2.add(acc, s) if s.ndim == 2 or s.shape[2] <= 4 else acc + s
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
        return _remap(img, m.map_x, m.map_y, cv2.INTER_LINEAR, border)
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
                s = _remap(src, mx, my, cv2.INTER_LINEAR, border).reshape(r1 - r0, w, nch)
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
        return _remap(img, m.map_x, m.map_y, _CV_INTERP[method], border)
    if method.endswith("_fixed"):
        return _apply_fixed(img, m, _CV_INTERP[method[:-6]], border)
    if method == "mipmap":
        return _apply_mipmap(img, m, border, lod_bias)
    if method == "aniso":
        return _apply_aniso(img, m, border, lod_bias, taps)
    if lens is None or view is None:
        raise UsageError("supersample needs the lens and the view")
    return _apply_supersample(img, lens, view, m, border, supersample)


def correct(image, lens, view: View | None = None, method: str = "bilinear", fill=0, grey: bool = False, *,
            kind: str | None = None, scale: float | None = None, aspect: float | None = None,
            lod_bias: float = 0.0, supersample: int | None = None, taps: int | None = None, **view_kwargs):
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
        ``view`` and a kind / scale / extent, or a scale
        :func:`view_at_scale` rejects.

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
    m = build_map(lens, view)
    out = apply_map(img, m, method, fill, lens=lens, view=view, lod_bias=lod_bias, supersample=supersample,
                    taps=taps)
    return out, m.valid


__all__ = ["METHODS", "ANTIALIASED", "correct", "apply_map", "prepare_image", "fixed_maps", "mip_plan",
           "footprint", "ellipse", "aniso_taps", "aniso_plan", "supersample_n", "build_atlas"]
