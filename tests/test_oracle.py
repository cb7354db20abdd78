"""The oracle resampler (correction.oracle): its sub-pixel rule, its definition checked against an
independent computation, and its place between the methods."""
import math

import numpy as np
import pytest

from core import lens as L
from core.errors import UsageError
from correction import correct, oracle_correct, oracle_factor, source_positions, view_at_scale
from correction import synthetic as S
from metrics.image import psnr

LENS = L.preset("equisolid", image_size=(128, 128))


def test_oracle_factor_is_clip_of_4_over_scale():
    got = {s: oracle_factor(s) for s in (0.1, 0.25, 0.3, 0.5, 1.0, 0.995, 1.5, 2.0, 4.0, 8.0)}
    assert got == {0.1: 16, 0.25: 16, 0.3: 14, 0.5: 8, 1.0: 8, 0.995: 8, 1.5: 8, 2.0: 8, 4.0: 8, 8.0: 8}
    # a large still keeps n^2 w h within the budget (not below 2); a pan-sized view gets the full n
    assert oracle_factor(8.0, (1280, 1280)) == 3 and oracle_factor(8.0, (4000, 4000)) == 2
    assert oracle_factor(8.0, (256, 128)) == 8
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(UsageError, match="scale"):
            oracle_factor(bad)


def _lanczos2(d):
    return np.where(np.abs(d) < 2, np.sinc(d) * np.sinc(d / 2), 0.0)


@pytest.mark.parametrize("scale", [0.25, 1.0, 3.0])
@pytest.mark.parametrize("kernel", ["lanczos2", "box"])
def test_oracle_is_the_lowpass_of_exact_subpixel_samples(scale, kernel):
    """On a ramp bilinear interpolation is exact, so the oracle must equal the kernel-weighted mean of the
    ramp at the sub-pixel centres (spaced 1/n output px, continued past the view) mapped through the lens
    (float64, no cv2, no fine map)."""
    view = view_at_scale(LENS, "perspective", scale, fov_deg=90)
    yy, xx = np.mgrid[0:128, 0:128].astype(np.float64)
    ramp = (0.2 + 0.004 * xx + 0.002 * yy).astype(np.float32)
    n = 4
    out, valid = oracle_correct(ramp, LENS, view, n, kernel=kernel)
    w, h = view.size
    reach = 2 if kernel == "lanczos2" else 0
    off = (np.arange(-reach * n, (reach + 1) * n) + 0.5) / n - 0.5
    wt = _lanczos2(off) if kernel == "lanczos2" else (np.abs(off) < 0.5).astype(float)
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    acc = np.zeros((h, w))
    tot = 0.0
    for dv, wv in zip(off, wt):
        for du, wu in zip(off, wt):
            if wu * wv == 0:
                continue
            x, y, ok = source_positions(LENS, view, u + du, v + dv)
            assert ok.all()                     # a 90 deg view at the centre of a 185 deg lens
            acc += wu * wv * (0.2 + 0.004 * x + 0.002 * y)
            tot += wu * wv
    assert valid.all() and out.shape == (h, w) and out.dtype == np.float32
    assert np.abs(out - acc / tot).max() < 2e-5      # float32 maps and image
    if kernel == "box":
        # the same definition as `supersample` with the oracle's n (two implementations)
        ss, _ = correct(ramp, LENS, view, "supersample", supersample=n)
        assert np.abs(out - ss).max() < 1e-5


def test_oracle_keeps_channels_and_the_view_validity():
    view = view_at_scale(LENS, "equirect", 1.0, fov_deg=200, vfov_deg=100)   # wider than the lens sees
    img = np.random.default_rng(0).uniform(0.1, 0.9, (128, 128, 3)).astype(np.float32)
    out, valid = oracle_correct(img, LENS, view, fill=0.5)
    _, valid_bilinear = correct(img, LENS, view, "bilinear")
    assert out.shape == (view.height, view.width, 3)
    assert np.array_equal(valid, valid_bilinear) and not valid.all()
    assert np.all(out[~valid & (out[..., 0] == 0.5)] == 0.5)   # no sub-pixel seen: the fill
    grey, _ = oracle_correct(img[..., 0], LENS, view)
    assert grey.shape == (view.height, view.width)
    assert np.allclose(grey[valid], out[..., 0][valid], atol=1e-6)


def test_oracle_is_antialiased_when_shrinking_and_bilinear_when_magnifying():
    scene = S.ProceduralScene("checker", period=0.08).posed()
    fish = S.render_fisheye(scene, LENS, 4)[0].astype(np.float32)
    small = view_at_scale(LENS, "perspective", 0.25, fov_deg=90)
    truth = S.render_view(scene, small, 16)
    p_or = psnr(oracle_correct(fish, LENS, small)[0], truth)
    p_bl = psnr(correct(fish, LENS, small, "bilinear")[0], truth)
    # the low-pass at the output's Nyquist removes the aliasing bilinear keeps: measured 23.1 vs 17.2 dB
    # (the box oracle: 27.7, closer to this truth, itself a 16 x 16 box over each pixel of a hard checker)
    assert p_or > p_bl + 5, (p_or, p_bl)
    big = view_at_scale(LENS, "perspective", 4.0, fov_deg=40)
    o, _ = oracle_correct(fish, LENS, big)
    b, _ = correct(fish, LENS, big, "bilinear")
    # at 4x it is bilinear's own output low-passed at the output's Nyquist (above the fisheye's)
    assert 35 < psnr(o, b) < math.inf, psnr(o, b)
