"""Correction to the last pixel: every method near the frame's edges, aniso's taps, the flicker block.

A constant image must come out as the constant at every valid output pixel
(the lens sees it there), whatever the method, the output scale, the
parity of the frame's sides, and whether the image circle lies inside the
frame or is cropped by it on all four sides (issue 27: the antialiased
methods read the fill frame there).
"""
import math

import cv2
import numpy as np
import pytest

from core import lens as L
from correction import METHODS, build_map, correct, view_at_scale
from correction.maps import Map
from correction.methods import apply_map
from metrics.flicker import _scored_block, flicker_index_matched

VALUE = np.float32(0.8)


def _lens(size, circle):
    """Equisolid 185 deg; ``inside``: the image circle fills 96 % of the short side; ``cropped``: its
    radius is 0.56 x the long side, so the frame cuts it on all four sides (corners outside)."""
    m = L.preset("equisolid", size)
    if circle == "cropped":
        r_fill = 0.96 * min(size) / 2
        m = m.with_params(f=m.params["f"] * 0.56 * max(size) / r_fill)
    return m


@pytest.mark.parametrize("scale", [0.5, 0.25, 0.125, 2.0])
@pytest.mark.parametrize("circle", ["inside", "cropped"])
@pytest.mark.parametrize("size", [(256, 192), (255, 191)])
def test_constant_image_is_constant_at_every_valid_pixel(size, circle, scale):
    m = _lens(size, circle)
    v = view_at_scale(m, "equirect", scale, fov_deg=185.0, vfov_deg=185.0)
    mp = build_map(m, v)
    w, h = size
    if circle == "cropped":    # the valid region reaches every edge of the frame
        x, y = mp.map_x[mp.valid], mp.map_y[mp.valid]
        assert x.min() < 0.5 and x.max() > w - 1.5 and y.min() < 0.5 and y.max() > h - 1.5
    img = np.full((h, w), VALUE, np.float32)
    bad = {}
    for meth in METHODS:
        out, valid = correct(img, m, v, meth)
        assert valid.sum() > 50
        err = np.abs(out[valid] - VALUE)
        if err.max() > 1e-4:
            bad[meth] = (float(out[valid].min()), int((err > 1e-4).sum()))
    assert not bad, f"{v.width}x{v.height}: (worst value, wrong pixels) {bad}"


def test_antialiased_blend_is_unbiased():
    """mipmap and aniso blend two levels without cv2.blendLinear's 1e-5 (0.8 -> 0.799992)."""
    m = L.preset("equisolid", (256, 256))
    v = view_at_scale(m, "perspective", 0.3, fov_deg=90.0)
    img = np.full((256, 256), VALUE, np.float32)
    for meth in ("mipmap", "aniso"):
        out, valid = correct(img, m, v, meth)
        assert np.abs(out[valid] - VALUE).max() < 1e-6, meth


def _squeezed_map(change_far_row=False):
    """64 x 48 output over a 256^2 source, squeezed 3.9x along x (s1 = 3.9 source px, s2 = 1): no pixel
    needs a coarser level.  ``change_far_row``: the last row's first 2 pixels jump 8 px in y, so that
    they (and only they and their neighbours) need level 2."""
    vv, uu = np.mgrid[0:64, 0:48].astype(np.float32)
    mx = 20 + 3.9 * uu
    my = 20 + vv
    if change_far_row:
        my[63, :2] += 8
    return Map(mx, my, np.ones((64, 48), bool), (256, 256), f"squeezed{change_far_row}")


def test_aniso_filters_a_squeezed_map_and_ignores_distant_pixels():
    xx = np.arange(256, dtype=np.float32)
    img = np.ascontiguousarray(np.broadcast_to(0.5 + 0.5 * np.cos(2 * np.pi * xx / 2.5), (256, 256)), np.float32)
    a = apply_map(img, _squeezed_map(), "aniso")
    b = apply_map(img, _squeezed_map(), "bilinear")
    # a 2.5-px grating read every 3.9 px aliases in bilinear (std 0.22); 4 taps 1 px apart cut it
    assert b.std() > 0.2
    assert np.abs(a - b).max() > 0.2 and a.std() < 0.1
    far = apply_map(img, _squeezed_map(True), "aniso")
    assert np.abs(far[:60] - a[:60]).max() < 1e-6


def _disc(h, w, cx, cy, r):
    yy, xx = np.mgrid[0:h, 0:w]
    return (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r


@pytest.mark.parametrize("r,cx,cy", [(40.0, 60.0, 45.0), (33.3, 50.2, 41.7)])
def test_flicker_block_of_a_disc_is_the_inscribed_square(r, cx, cy):
    ok = _disc(100, 130, cx, cy, r)
    rows, sl = _scored_block(ok)
    nr, nc = int(rows.sum()), sl.stop - sl.start
    side = r * math.sqrt(2)
    assert abs(nr - side) <= 1 and abs(nc - side) <= 1, (nr, nc, side)
    r_idx = np.flatnonzero(rows)
    assert np.all(np.diff(r_idx) == 1) and ok[r_idx[0]:r_idx[-1] + 1, sl].all()


def test_matched_flicker_blurs_the_truth_inside_its_mask():
    """The blur-matched truth is a normalised blur over the valid pixels: a correction that is the truth
    blurred (with the truth whole) has no excess at the mask's edge."""
    rng = np.random.default_rng(0)
    base = cv2.GaussianBlur(rng.random((60, 240)), (0, 0), 3.0)
    gt = np.stack([0.5 + 4 * base[:, t:t + 80] for t in range(0, 12, 2)])        # a pan, 2 px per frame
    hat = np.stack([cv2.GaussianBlur(f, (0, 0), 1.0, borderType=cv2.BORDER_REFLECT) for f in gt])
    valid = _disc(60, 80, 40, 30, 26)
    full = flicker_index_matched(hat, gt)
    masked = flicker_index_matched(hat, gt, valid)
    assert full["sigma"] == pytest.approx(1.0, rel=0.2) and masked["sigma"] == full["sigma"]
    assert masked["excess"] < 0.05 * masked["gt_change"]
