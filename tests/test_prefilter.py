"""``prefilter``: one bilinear sample per pixel from a Gaussian-prefiltered copy chosen by the Jacobian.

Checked against its own definition (every copy made whole, sampled with
``cv2.remap``), against bilinear where the output magnifies (identical), and
for quality at 0.25x on the analytic checkered room (equisolid 384^2, 185
deg): PSNR against the box-filtered direct render, and the flicker of a
sub-pixel pan measured here (the measure of the issue "Figures that measure
what they name", implemented locally for this test: an equirect view,
pitch = roll = 0, panned by exactly 1/15 output px per frame; frames
interleaved column-wise ``G[v, 15 u + t] = o_t[v, u]``; the RMS share of the
spectral energy of ``diff(G)`` along rows above 0.5 cycles per output pixel,
Hann-windowed).  Measured values beside each assertion.
"""
import dataclasses
import math

import cv2
import numpy as np
import pytest

from core import lens as L
from correction import apply_map, build_map, correct, view_at_scale
from correction import synthetic as S
from correction.methods import (
    PREFILTER_KERNELS,
    PREFILTER_SIGMA,
    footprint_rms,
    prefilter_ladder,
    prefilter_plan,
)
from metrics.image import psnr

PAN_N = 15


def pan_flicker(frames, n=PAN_N):
    """RMS share of the frame-difference spectrum above 0.5 cycles per output px (module docstring)."""
    f = np.asarray(frames, np.float64)
    T, h, w = f.shape[:3]
    g = f.transpose(1, 2, 0).reshape(h, w * T)
    d = np.diff(g, axis=1)
    d = d - d.mean(axis=1, keepdims=True)
    X = np.fft.rfft(d * np.hanning(d.shape[1]), axis=1)
    freq = np.fft.rfftfreq(d.shape[1], d=1.0 / n)          # cycles per output pixel
    E = np.abs(X) ** 2
    return float(math.sqrt(E[:, freq > 0.5].sum() / E.sum()))


def pan_views(view, n=PAN_N):
    step = view.fov_deg / view.width / n                   # 1/n output px of yaw per frame
    return [dataclasses.replace(view, yaw=view.yaw + t * step) for t in range(n)]


@pytest.fixture(scope="module")
def checker():
    m = L.preset("equisolid", (384, 384))
    scene = S.ProceduralScene("checker", period=0.1).posed()
    fish = S.render_fisheye(scene, m, 4)[0].astype(np.float32)
    return m, scene, fish


def _scores(m, scene, fish, scale, methods):
    pv = view_at_scale(m, "perspective", scale, fov_deg=90.0)
    ev = view_at_scale(m, "equirect", scale, fov_deg=90.0, vfov_deg=60.0)
    spp = int(min(16, max(2, math.ceil(4 / scale))))
    ref_p, ref_e = S.render_view(scene, pv, spp), S.render_view(scene, ev, spp)
    pans = pan_views(ev)
    maps = [build_map(m, v) for v in pans]
    assert all(mp.valid.all() for mp in maps)            # the pan stays inside the image circle
    out = {}
    for meth in methods:
        out[meth] = (psnr(correct(fish, m, pv, meth)[0], ref_p), psnr(apply_map(fish, maps[0], meth), ref_e),
                     pan_flicker([apply_map(fish, mp, meth) for mp in maps]))
    return out


def test_quarter_scale_sharper_than_mipmap_steadier_than_bilinear(checker):
    """At 0.25x: PSNR no worse than bilinear's, flicker no worse than mipmap's."""
    s = _scores(*checker, 0.25, ("bilinear", "mipmap", "prefilter"))
    print({k: tuple(round(x, 3) for x in v) for k, v in s.items()})
    (bp, be, bf), (mp_, me, mf), (pp, pe, pf) = s["bilinear"], s["mipmap"], s["prefilter"]
    # measured (perspective PSNR, equirect PSNR, flicker): bilinear 22.13 / 18.90 / 0.788,
    # mipmap 16.20 / 15.62 / 0.304, prefilter 22.53 / 20.47 / 0.268 (an oracle, bilinear at 16x then a
    # 16x16 area average: 31.5 / 34.4 / 0.41)
    assert pp >= bp and pe >= be
    assert pp > mp_ + 5 and pe > me + 4
    assert pf <= mf
    assert pf < 0.5 * bf


def test_magnified_output_is_bilinear_bit_for_bit(checker):
    m, _, fish = checker
    for v in (view_at_scale(m, "perspective", 2.0, fov_deg=90.0), view_at_scale(m, "equirect", 1.0)):
        mp = build_map(m, v)
        assert prefilter_plan(mp)["atlas_size"] is None and prefilter_plan(mp)["share"] == 0.0
        assert np.array_equal(apply_map(fish, mp, "prefilter"), apply_map(fish, mp, "bilinear"))
    u8 = (fish * 255).astype(np.uint8)
    v = view_at_scale(m, "perspective", 4.0, fov_deg=60.0)
    assert np.array_equal(correct(u8, m, v, "prefilter")[0], correct(u8, m, v, "bilinear")[0])


def test_each_pixel_takes_the_most_blurred_copy_within_half_its_footprint():
    m = L.preset("equidistant", (512, 512))
    mp = build_map(m, view_at_scale(m, "perspective", 0.2, fov_deg=120.0))   # footprints from about 2.5 to 5
    plan = prefilter_plan(mp)
    ladder = prefilter_ladder(mp.lens_size)
    sig = np.array([t[2] for t in ladder])
    assert np.all(np.diff(sig) > 0) and abs(sig[0] - 0.707) < 0.01 and abs(sig[2] - 1.5) < 0.01
    rho = footprint_rms(mp).astype(np.float64)
    used = sorted({(j, k) for j, k, *_ in plan["tiles"]})
    assert len(used) >= 3
    for j, k, s, box, _ in plan["tiles"]:
        # this copy is used by pixels with s <= rho / 2 < the next sigma
        nxt = sig[np.searchsorted(sig, s, side="right")] if s < sig[-1] else np.inf
        assert np.any((rho * PREFILTER_SIGMA >= s) & (rho * PREFILTER_SIGMA < nxt))
    share = np.mean(rho[mp.valid] * PREFILTER_SIGMA >= sig[0])
    assert plan["share"] == pytest.approx(share, abs=1e-9)


def _definition(img, mp):
    """The method by its definition: every copy made whole, each pixel remapped from its own copy."""
    ladder = prefilter_ladder(mp.lens_size)
    sig = np.array([t[2] for t in ladder])
    rho = footprint_rms(mp)
    sel = np.where(mp.valid & np.isfinite(rho), np.searchsorted(sig, rho * PREFILTER_SIGMA, side="right") - 1, -1)
    out = cv2.remap(img, mp.map_x, mp.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    levels = [img]
    for t in np.unique(sel[sel >= 0]):
        j, k, _ = ladder[t]
        while len(levels) <= j:      # odd last rows / columns repeated, then a 2 x 2 box
            a = levels[-1]
            a = cv2.copyMakeBorder(a, 0, a.shape[0] % 2, 0, a.shape[1] % 2, cv2.BORDER_REPLICATE)
            levels.append(cv2.resize(a, (a.shape[1] // 2, a.shape[0] // 2), interpolation=cv2.INTER_AREA))
        ks, sg = PREFILTER_KERNELS[k]
        copy = cv2.GaussianBlur(levels[j], (ks, ks), sg, borderType=cv2.BORDER_REFLECT_101)
        tx = ((mp.map_x + 0.5) / 2 ** j - 0.5).astype(np.float32)
        ty = ((mp.map_y + 0.5) / 2 ** j - 0.5).astype(np.float32)
        o = cv2.remap(copy, tx, ty, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        out[sel == t] = o[sel == t]
    out[~mp.valid] = 0
    return out, sel


@pytest.mark.parametrize("kind,scale,kw,crop", [("equirect", 0.3, {}, 1.0),
                                                ("perspective", 0.5, {"fov_deg": 150.0, "yaw": 30.0}, 1.0),
                                                ("cylindrical", 0.15, {"vfov_deg": 120.0}, 1.0),
                                                ("equirect", 0.2, {}, 1.45)])
def test_atlas_and_bands_equal_the_definition(kind, scale, kw, crop):
    """Boxes of the copies, the atlas and the two remaps give the whole-copy definition (to the rounding
    of the atlas coordinates: measured max 2e-6 on [0, 1] float images, 0 on most pixels); ``crop``: the
    image circle that much larger, cut by the frame on all four sides."""
    m = L.preset("kannala_brandt", (401, 333))                 # odd sides: the levels repeat a row / column
    m = m.with_params(fx=m.params["fx"] * crop, fy=m.params["fy"] * crop)
    img = np.random.default_rng(3).random((333, 401)).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), 1.0)
    mp = build_map(m, view_at_scale(m, kind, scale, **kw))
    got = apply_map(img, mp, "prefilter")
    ref, sel = _definition(img, mp)
    print(kind, np.unique(sel[mp.valid], return_counts=True), np.abs(got - ref).max())
    assert len(np.unique(sel[sel >= 0])) >= 2
    assert np.abs(got - ref).max() < 1e-4
    assert np.all(got[~mp.valid] == 0)


def test_colour_integer_and_many_channel_images():
    m = L.preset("equisolid", (300, 300))
    mp = build_map(m, view_at_scale(m, "equirect", 0.3))
    rgb = np.random.default_rng(4).integers(0, 256, (300, 300, 3), dtype=np.uint8)
    out = apply_map(rgb, mp, "prefilter", fill=(1, 2, 3))
    assert out.dtype == np.uint8 and np.all(out[~mp.valid] == (1, 2, 3))
    for c in range(3):
        assert np.array_equal(out[..., c], apply_map(np.ascontiguousarray(rgb[..., c]), mp, "prefilter", fill=c + 1))
    f5 = np.random.default_rng(5).random((300, 300, 5)).astype(np.float32)
    o5 = apply_map(f5, mp, "prefilter")
    # cv2 blurs 5 channels and 1 channel on different vector paths: equal to float rounding
    assert np.allclose(o5[..., 4], apply_map(np.ascontiguousarray(f5[..., 4]), mp, "prefilter"), rtol=0, atol=1e-6)
    assert apply_map(rgb, mp, "prefilter").shape == (mp.shape[0], mp.shape[1], 3)   # the atlas is reused


def test_keeps_a_ramp():
    """A linear ramp survives every symmetric normalised filter: the output is the map position."""
    m = L.preset("equisolid", (256, 256))
    mp = build_map(m, view_at_scale(m, "equirect", 0.3))
    yy, xx = np.mgrid[0:256, 0:256].astype(np.float32)
    out = apply_map(0.5 * xx + 0.2 * yy, mp, "prefilter")
    inner = mp.valid & (mp.map_x > 20) & (mp.map_x < 235) & (mp.map_y > 20) & (mp.map_y < 235)
    assert prefilter_plan(mp)["share"] > 0.9
    err = np.abs(out - (0.5 * mp.map_x + 0.2 * mp.map_y))[inner].max()
    assert err < 1e-3            # measured 3.1e-5 (float32 rounding of values up to 160)
