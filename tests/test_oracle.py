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
    assert got == {0.1: 16, 0.25: 16, 0.3: 14, 0.5: 8, 1.0: 4, 0.995: 4, 1.5: 3, 2.0: 2, 4.0: 2, 8.0: 2}
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(UsageError, match="scale"):
            oracle_factor(bad)


@pytest.mark.parametrize("scale", [0.25, 1.0, 3.0])
def test_oracle_is_the_box_mean_of_exact_subpixel_samples(scale):
    """On a ramp bilinear interpolation is exact, so the oracle must equal the mean of the ramp at the
    n x n sub-pixel centres mapped through the lens (float64, no cv2, no fine map)."""
    view = view_at_scale(LENS, "perspective", scale, fov_deg=90)
    yy, xx = np.mgrid[0:128, 0:128].astype(np.float64)
    ramp = (0.2 + 0.004 * xx + 0.002 * yy).astype(np.float32)
    n = oracle_factor(scale)
    out, valid = oracle_correct(ramp, LENS, view, n)
    w, h = view.size
    off = (np.arange(n) + 0.5) / n - 0.5
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    acc = np.zeros((h, w))
    for dv in off:
        for du in off:
            x, y, ok = source_positions(LENS, view, u + du, v + dv)
            assert ok.all()                     # a 90 deg view at the centre of a 185 deg lens
            acc += 0.2 + 0.004 * x + 0.002 * y
    assert valid.all() and out.shape == (h, w) and out.dtype == np.float32
    assert np.abs(out - acc / n ** 2).max() < 2e-5      # float32 maps and image: measured <= 1.4e-7
    # the same definition as `supersample` with the oracle's n (two implementations): measured <= 6e-7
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
    # measured 27.7 vs 17.2 dB: the box over the output pixel removes the aliasing bilinear keeps
    assert p_or > p_bl + 6, (p_or, p_bl)
    big = view_at_scale(LENS, "perspective", 4.0, fov_deg=40)
    o, _ = oracle_correct(fish, LENS, big)
    b, _ = correct(fish, LENS, big, "bilinear")
    # at 4x its 2 x 2 sub-samples are 1/8 fisheye px apart: measured 50.6 dB from bilinear's own output
    assert 40 < psnr(o, b) < math.inf
