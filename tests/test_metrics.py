"""Unit tests of the image and temporal metrics on images with known answers."""
import math

import cv2
import numpy as np
import pytest
from scipy import ndimage

from correction import magnification_from_jacobian, map_jacobian
from metrics.flicker import flicker_index, subpixel_flicker, tof
from metrics.image import psnr, ssim
from metrics.mosaic import mosaic_details, mosaic_index


def _rng(seed=0):
    return np.random.default_rng(seed)


# -- PSNR ---------------------------------------------------------------------------------------

def test_psnr_known_value_and_mask():
    a = _rng().uniform(0.2, 0.8, (40, 50, 3))
    b = a + 0.1                          # MSE = 0.01 -> exactly 20 dB
    assert psnr(a, b) == pytest.approx(20.0, abs=1e-9)
    assert psnr(a, b, peak=2.0) == pytest.approx(20.0 + 20 * math.log10(2.0), abs=1e-9)
    valid = np.ones((40, 50), bool)
    valid[:, :10] = False
    b2 = b.copy()
    b2[:, :10] = 5.0                     # garbage outside the mask ...
    b2[0, 0, 0] = np.nan                 # ... and a NaN: neither counts
    assert psnr(a, b2, valid) == pytest.approx(20.0, abs=1e-9)
    assert psnr(a, a) == math.inf
    assert math.isnan(psnr(a, b, np.zeros((40, 50), bool)))


# -- SSIM ---------------------------------------------------------------------------------------

def _ssim_reference(a, b):
    """Independent SSIM (scipy Gaussian, the same 11-tap 1.5 window), mean over the 'valid' interior."""
    g = lambda x: ndimage.gaussian_filter(x, 1.5, truncate=5 / 1.5, mode="reflect")
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    ma, mb = g(a), g(b)
    va, vb, cab = g(a * a) - ma ** 2, g(b * b) - mb ** 2, g(a * b) - ma * mb
    s = (2 * ma * mb + c1) * (2 * cab + c2) / ((ma ** 2 + mb ** 2 + c1) * (va + vb + c2))
    return float(s[5:-5, 5:-5].mean())


def test_ssim_matches_independent_implementation():
    rng = _rng(1)
    a = ndimage.gaussian_filter(rng.uniform(0, 1, (48, 64)), 2.0)
    b = np.clip(a + rng.normal(0, 0.05, a.shape), 0, 1)
    mine = ssim(a, b)
    assert mine == pytest.approx(_ssim_reference(a, b), abs=1e-9)
    assert 0.3 < mine < 0.95             # measured 0.57: a real, partial similarity
    assert ssim(a, a) == pytest.approx(1.0, abs=1e-12)


def test_ssim_decreases_with_noise_and_ignores_masked_pixels():
    rng = _rng(2)
    a = ndimage.gaussian_filter(rng.uniform(0, 1, (64, 64)), 1.5)
    vals = [ssim(a, a + rng.normal(0, s, a.shape)) for s in (0.01, 0.03, 0.1)]
    assert vals[0] > vals[1] > vals[2]
    valid = np.zeros((64, 64), bool)
    valid[8:56, 8:56] = True
    b = a.copy()
    b[~valid] = rng.uniform(0, 1, int((~valid).sum()))   # garbage outside the mask
    assert ssim(a, b, valid) == pytest.approx(1.0, abs=1e-12)
    assert ssim(a, b) < 0.99


# -- mosaic -------------------------------------------------------------------------------------

def _upscale_map(n, m):
    """Area-consistent map of an n x n source upscaled m times: out px u samples (u + 0.5) / m - 0.5."""
    u = (np.arange(n * m) + 0.5) / m - 0.5
    mx, my = np.meshgrid(u, u)
    return mx.astype(np.float32), my.astype(np.float32)


def _mag(mx, my):
    """The map's magnification, as the caller of the metric computes it (correction's one definition)."""
    return magnification_from_jacobian(map_jacobian(mx, my))


@pytest.mark.parametrize("m", [2, 4, 8])
def test_mosaic_of_integer_upscale(m):
    src = _rng(3).uniform(0, 1, (24, 24)).astype(np.float32)
    mx, my = _upscale_map(24, m)
    mag = _mag(mx, my)
    assert np.nanmedian(mag) == pytest.approx(m, rel=1e-5)
    near = cv2.remap(src, mx, my, cv2.INTER_NEAREST)
    lin = cv2.remap(src, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    d = mosaic_details(near, (mx, my), mag)
    # nearest: all change on the cell edges, (n - 1) of every row's (n m - 1) pairs -> index = 1 / that
    fb = 23 / (24 * m - 1)
    assert d["boundary_fraction"] == pytest.approx(fb, rel=1e-9)
    assert d["index"] == pytest.approx(1 / fb, rel=1e-9)
    # bilinear of white noise: a little grid-locked structure (its kinks sit at integer source
    # positions, where neighbouring slopes of white noise partly cancel; 1D theory 4/3 at m = 2,
    # 8/7 at m = 4), far below nearest.  Measured 1.33 / 1.17 / 1.10 for m = 2 / 4 / 8.
    b = mosaic_index(lin, (mx, my), mag)
    assert 1.0 < b < 1.0 + 1.0 / m
    assert b < 0.7 * d["index"]


def test_mosaic_of_grid_independent_image_is_one():
    """An image whose edges ignore the source grid (a finely rendered random texture) scores ~1."""
    rng = _rng(4)
    big = cv2.resize(rng.uniform(0, 1, (37, 37)), (192, 192), interpolation=cv2.INTER_CUBIC)
    mx, my = _upscale_map(24, 8)
    v = mosaic_index(big, (mx, my), _mag(mx, my))
    assert abs(v - 1.0) < 0.1            # measured 1.00


def test_mosaic_needs_block_positions_and_magnification():
    img = np.zeros((16, 16))
    with pytest.raises(ValueError, match="source_map"):
        mosaic_index(img, np.full((16, 16), 4.0), np.full((16, 16), 4.0))
    mx, my = _upscale_map(16, 1)        # magnification 1 ...
    mx, my = mx * 2, my * 2             # ... halved: minification, no block can be seen
    mag = _mag(mx, my)
    assert np.allclose(mag, 0.5)
    assert math.isnan(mosaic_index(np.random.default_rng(0).uniform(size=(16, 16)), (mx, my), mag))
    with pytest.raises(ValueError, match="magnification"):
        mosaic_index(img, (mx, my), np.ones((8, 8)))


# -- flicker ------------------------------------------------------------------------------------

def test_flicker_hand_computed():
    T, h, w = 5, 6, 7
    gt = np.stack([np.full((h, w), 0.1 * t) for t in range(T)])          # changes 0.1 every frame
    hat = np.stack([np.full((h, w), 0.2 * (t // 2)) for t in range(T)])  # 0, 0.2, 0, 0.2: same mean, in steps
    f = flicker_index(hat, gt)
    assert f["excess"] == pytest.approx(0.05, abs=1e-12)     # mean(max(0, 0 - .1), max(0, .2 - .1))
    assert f["gt_change"] == pytest.approx(0.1, abs=1e-12)
    assert f["hat_change"] == pytest.approx(0.1, abs=1e-12)
    assert f["ratio"] == pytest.approx(1.5, abs=1e-12)
    same = flicker_index(gt, gt)
    assert same["excess"] == 0.0 and same["ratio"] == 1.0


def test_flicker_mask_and_nan():
    rng = _rng(5)
    gt = rng.uniform(0, 1, (4, 8, 8, 3))
    hat = gt.copy()
    hat[:, :, :2] = rng.uniform(0, 1, (4, 8, 2, 3))   # flicker only in two masked-out columns
    hat[1, 5, 5, 0] = np.nan
    valid = np.ones((8, 8), bool)
    valid[:, :2] = False
    f = flicker_index(hat, gt, valid)
    assert f["excess"] == 0.0 and f["ratio"] == 1.0
    assert f["n"] == 3 * 48 - 2        # 3 frame pairs of 48 valid pixels; the NaN leaves both pairs it is in
    assert flicker_index(hat, gt)["excess"] > 0.01     # measured 0.038 unmasked


# -- sub-pixel pan flicker ----------------------------------------------------------------------

def _pan(fn, n_steps=15, w=200, h=3):
    """Frames of a signal ``fn(x)`` (x in output px) panned by 1/n_steps px: frame t, column u sees u + t / n."""
    u = np.arange(w, dtype=np.float64)
    return np.stack([np.broadcast_to(fn(u + t / n_steps), (h, w)) for t in range(n_steps)])


def test_subpixel_flicker_interleaves_exactly_and_splits_at_nyquist():
    """Two cosines, 0.2 and 0.8 cycles/px: the frame differences hold them with amplitudes
    2 A sin(pi f / N), so the share above 0.5 is known in closed form."""
    n, a_lo, a_hi, f_lo, f_hi = 15, 1.0, 0.1, 0.2, 0.8
    frames = _pan(lambda x: a_lo * np.cos(2 * np.pi * f_lo * x) + a_hi * np.cos(2 * np.pi * f_hi * x + 0.3), n)
    e_lo, e_hi = (a_lo * np.sin(np.pi * f_lo / n)) ** 2, (a_hi * np.sin(np.pi * f_hi / n)) ** 2
    r = subpixel_flicker(frames)
    assert r["F"] == pytest.approx(math.sqrt(e_hi / (e_lo + e_hi)), rel=0.01)     # 0.371; measured 0.370
    assert r["steps"] == n and r["rows"] == 3 and r["cols"] == 200
    # a band-limited picture moving rigidly is consistent: only the window's leakage is left
    assert subpixel_flicker(_pan(lambda x: np.cos(2 * np.pi * 0.2 * x) + 0.5 * np.sin(2 * np.pi * 0.45 * x)))["F"] < 1e-3
    # the same frames in the wrong order are not a rigid motion
    assert subpixel_flicker(frames[::-1])["F"] > 0.5                                 # measured 0.99


def test_subpixel_flicker_charges_frames_that_stay_put_and_jump():
    """Positions rounded to 1/5 px (3 steps of 1/15 each): a smooth picture, a jerky motion."""
    def smooth(x):
        return np.cos(2 * np.pi * 0.1 * x)

    steady = subpixel_flicker(_pan(smooth))["F"]
    u = np.arange(200.0)
    judder = np.stack([np.broadcast_to(smooth(u + np.floor(t / 3) * 3 / 15), (3, 200)) for t in range(15)])
    jf = subpixel_flicker(judder)["F"]
    assert steady < 1e-3 and jf > 0.5, (steady, jf)     # measured 5e-8 and 0.82


def test_subpixel_flicker_scores_the_full_block_of_valid_columns():
    rng = _rng(7)
    frames = _pan(lambda x: np.cos(2 * np.pi * 0.2 * x), w=60, h=4).copy()
    noisy = frames.copy()
    noisy[:, :, :5] = rng.uniform(-1, 1, (15, 4, 5))    # garbage in five masked-out columns ...
    noisy[3, 2, 50] = np.nan                             # ... and a NaN: its column drops out with the right edge
    ok = np.ones((4, 60), bool)
    ok[:, :5] = False
    r = subpixel_flicker(noisy, ok)
    assert r["cols"] == 45 and r["rows"] == 4            # columns 5..49: the longest run valid on every row
    assert r["F"] < 1e-3
    assert subpixel_flicker(noisy)["F"] > 0.1
    assert math.isnan(subpixel_flicker(frames, np.zeros((4, 60), bool))["F"])
    with pytest.raises(ValueError, match="valid"):
        subpixel_flicker(frames, np.ones((5, 5), bool))


def test_tof_zero_for_identical_and_positive_for_wrong_motion():
    rng = _rng(6)
    base = ndimage.gaussian_filter(rng.uniform(0, 1, (64, 64)), 2.0)
    base = (base - base.min()) / (base.max() - base.min())
    moving = np.stack([np.roll(base, t, axis=1) for t in range(4)])
    still = np.stack([base] * 4)
    assert tof(moving, moving)["tof"] == 0.0
    r = tof(still, moving)
    assert r["gt_flow"] > 0.5 and r["tof"] > 0.5          # measured ~1 px: the flow of a 1 px/frame motion
