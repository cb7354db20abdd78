"""Validation of the sub-pixel pan flicker measure (``metrics.flicker.subpixel_flicker``) on its properties.

Exact procedural scenes (a band-limited zone plate and a line grid, both in
a generic pose) are rendered into one fisheye image each (192^2
equidistant, 185 deg, 4 x 4 samples per pixel); the image is corrected
through the sweep's pan (``harness.runner.sweep.pan_views``: an equirect
view, pitch = roll = 0, 15 frames 1/15 output px apart) by every method and
by the oracle resampler (``correction.oracle_correct``), and each sequence
is scored.  The ratio is F / the oracle's F on the same pan.  Thresholds are
the properties' own (issue 15); the comments give the measured numbers.

One stated property does not hold and cannot with this oracle:
"bilinear within 1.1x of the oracle at 2x and above".  Above 1x the oracle
*is* bilinear followed by a two-tap average at +-1/4 px, whose power
transfer ``cos^2(pi f / 2)`` averages 0.33 over the ``1/f^2`` spectrum of
bilinear's frame-difference steps above 0.5 cycles/px, so bilinear scores
``1 / sqrt(0.33) = 1.74`` times the oracle on any scene
(:func:`test_bilinear_above_1x_is_the_oracle_box_away`); the prototype's
1.06 came from 8-bit frames, whose rounding noise swamps both.  In the
camera-motion form (last tests) it does hold, and the fixed-point property
does not: there the fisheye grid stays put while the picture moves, so every
resampler shows the fisheye's own re-sampling, and one fixed map's 1/32-px
rounding is a static offset.
"""
import math

import cv2
import numpy as np
import pytest

from core import lens as L
from correction import correct, oracle_correct, oracle_factor
from correction.synthetic import ProceduralScene, render_fisheye
from harness.runner.sweep import pan_views
from metrics.flicker import subpixel_flicker

LENS = L.preset("equidistant", image_size=(192, 192))   # f = 59.5 px/rad: the fisheye's Nyquist is 29.7 cycles/rad
SCENES = {
    # local frequency k * theta <= 23.5 cycles/rad out to the pan view's corners (64 deg): below Nyquist
    "zone": ProceduralScene("zoneplate", k=21.0).posed(),
    "lines": ProceduralScene("lines", period=0.4, line_width=0.15).posed(),
}
SCALES = (0.25, 2.0, 4.0, 8.0)
METHODS = ("nearest", "bilinear", "bicubic", "lanczos4", "bilinear_fixed", "mipmap", "aniso", "supersample")
BLUR_SIGMA, MARGIN = 1.0, 6   # output px; the blurred frames are scored away from their reflected borders


def _frames(img, views, fn):
    """``fn(image, view)`` per frame, float64: one image through every view, or ``img`` a list of frames."""
    imgs = img if isinstance(img, list) else [img] * len(views)
    return np.stack([np.asarray(fn(im, v), np.float64) for im, v in zip(imgs, views)])


@pytest.fixture(scope="module")
def scores():
    """``{(scene, scale): {method: F, "oracle": F, "oracle_cropped": F, "blur": F, ...}}``."""
    out = {}
    for name, scene in SCENES.items():
        img = render_fisheye(scene, LENS, 4)[0].astype(np.float32)
        for s in SCALES:
            views = pan_views(LENS, s)
            n = oracle_factor(s)
            orc = _frames(img, views, fn=lambda im, v, n=n: oracle_correct(im, LENS, v, n)[0])
            row = {"oracle": subpixel_flicker(orc)["F"]}
            inner = np.zeros(orc.shape[1:3], bool)
            inner[:, MARGIN:-MARGIN] = True
            row["oracle_cropped"] = subpixel_flicker(orc, inner)["F"]
            row["blur"] = subpixel_flicker(np.stack([cv2.GaussianBlur(f, (0, 0), BLUR_SIGMA) for f in orc]),
                                           inner)["F"]
            for m in METHODS:
                fr = _frames(img, views, fn=lambda im, v, m=m: correct(im, LENS, v, m)[0])
                row[m] = subpixel_flicker(fr)["F"]
                if m == "bilinear":
                    row["bilinear_cropped"] = subpixel_flicker(fr, inner)["F"]
                    row["bilinear_blur"] = subpixel_flicker(
                        np.stack([cv2.GaussianBlur(f, (0, 0), BLUR_SIGMA) for f in fr]), inner)["F"]
            out[(name, s)] = row
    return out


def _ratio(row, m):
    return row[m] / row["oracle"]


@pytest.mark.parametrize("scene", SCENES)
def test_blur_is_not_flicker(scores, scene):
    """A Gaussian-blurred oracle output scores at or below the oracle (so does blurred bilinear above 1x).

    Not asserted for bilinear at 0.25x: blurring each frame of an aliased
    sequence filters it with taps a whole pixel apart, which pass content
    near 1, 2, ... cycles/px untouched: the aliasing stays, the steady part
    shrinks (measured on the line grid 0.85 -> 0.93), as it should.
    """
    for s in SCALES:
        r = scores[(scene, s)]
        # measured blurred / unblurred oracle: zone 0.35 / 0.38 / 0.38 / 0.40, lines 0.57 / 0.40 / 0.42 / 0.42
        assert r["blur"] <= r["oracle_cropped"], (s, r["blur"], r["oracle_cropped"])
        if s >= 2:
            # measured 0.48-0.53
            assert r["bilinear_blur"] <= r["bilinear_cropped"], s


@pytest.mark.parametrize("scene", SCENES)
def test_minification_aliasing_is_flicker_and_antialiasing_removes_it(scores, scene):
    r = scores[(scene, 0.25)]
    # measured (ratio to the oracle) zone: nearest 1.70, bilinear 1.46; lines: 1.61, 1.44
    assert _ratio(r, "nearest") >= 1.3 and _ratio(r, "bilinear") >= 1.3
    # measured zone: mipmap 0.74, aniso 0.74, supersample 1.01; lines: 0.73, 0.71, 1.01
    for m in ("mipmap", "aniso", "supersample"):
        assert _ratio(r, m) <= 1.1, (m, _ratio(r, m))


@pytest.mark.parametrize("scene", SCENES)
def test_bicubic_above_1x_is_no_worse_than_bilinear_nor_the_oracle(scores, scene):
    for s in (2.0, 4.0, 8.0):
        r = scores[(scene, s)]
        # measured zone 0.52 / 0.54 / 0.49, lines 0.40 / 0.21 / 0.10 (its C1 kernel has no slope steps)
        assert r["bicubic"] <= r["bilinear"] and _ratio(r, "bicubic") <= 1.1, (s, _ratio(r, "bicubic"))


@pytest.mark.parametrize("scene", SCENES)
def test_bilinear_above_1x_is_the_oracle_box_away(scores, scene):
    """Bilinear / oracle above 1x is the oracle's own 2-tap box: 1 / sqrt(mean cos^2(pi f / 2)) = 1.74.

    The weight is the ``1/f^2`` power spectrum of the steps that bilinear's
    slope changes put into the frame differences, over 0.5 .. N/2 cycles/px.
    """
    f = np.linspace(0.5, 7.5, 100001)
    predicted = 1.0 / math.sqrt(float(np.sum(np.cos(np.pi * f / 2) ** 2 / f ** 2) / np.sum(1 / f ** 2)))
    assert predicted == pytest.approx(1.74, abs=0.005)
    for s in (2.0, 4.0, 8.0):
        # measured zone 1.75 / 1.72 / 1.74, lines 1.74 / 1.72 / 1.73: the same on any scene, not <= 1.1
        assert _ratio(scores[(scene, s)], "bilinear") == pytest.approx(predicted, abs=0.06), s


@pytest.mark.parametrize("scene", SCENES)
def test_bilinear_excess_above_1x_is_spatial_not_temporal(scores, scene):
    """What bilinear has above the oracle when magnifying is its slope steps (a static property):
    a 1-px Gaussian blur of its frames already scores below the oracle."""
    for s in (2.0, 4.0, 8.0):
        r = scores[(scene, s)]
        # measured blurred bilinear / oracle: zone 0.91 / 0.82 / 0.84, lines 0.88 / 0.90 / 0.88
        assert r["bilinear_blur"] <= r["oracle_cropped"], (s, r["bilinear_blur"], r["oracle_cropped"])


@pytest.mark.parametrize("scene", SCENES)
def test_fixed_point_and_table_driven_kernels_judder_when_magnifying(scores, scene):
    """1/32-px positions: at 4x and 8x the frames stay put for 2-4 steps of 1/15 px, then jump."""
    for s in (4.0, 8.0):
        r = scores[(scene, s)]
        # measured bilinear_fixed / bilinear: zone 6.7 / 18.1, lines 3.8 / 6.4
        assert r["bilinear_fixed"] >= 1.5 * r["bilinear"], (s, r["bilinear_fixed"], r["bilinear"])
        # cv2's lanczos4 evaluates 1/32-px kernel tables even with float maps: measured 11.5 / 31.6 (zone)
        assert _ratio(r, "lanczos4") >= 3.0, (s, _ratio(r, "lanczos4"))


def test_nearest_flickers_at_every_scale(scores):
    for (scene, s), r in scores.items():
        # measured F 0.96-0.97 everywhere: its frames jump a whole source pixel at a time
        assert r["nearest"] > 0.9 and _ratio(r, "nearest") > 1.3, (scene, s)


# -- the camera-motion form: the scene turns, the map stays, the fisheye is re-rendered ---------------

CAM_LENS = L.preset("equidistant", image_size=(128, 128))   # Nyquist 19.8 cycles/rad
CAM_ZONE = ProceduralScene("zoneplate", k=14.0).posed()      # k theta <= 15.7 cycles/rad over the view: band-limited


@pytest.fixture(scope="module")
def camera():
    """The same measure on a camera motion: the scene turns by 1/15 output px per frame about the view's
    vertical axis, each fisheye frame is rendered anew (4 x 4 samples: the zone plate is band-limited, so
    its image moves smoothly) and corrected through one fixed view."""
    out = {}
    for s in (0.25, 4.0, 8.0):
        view = pan_views(CAM_LENS, s)[0]
        step = math.radians(view.fov_deg / view.width / 15)
        fish = [render_fisheye(CAM_ZONE.rotated("y", -t * step), CAM_LENS, 4)[0].astype(np.float32)
                for t in range(15)]
        n = oracle_factor(s)
        row = {"oracle": subpixel_flicker(_frames(fish, [view] * 15, fn=lambda f, v, n=n: oracle_correct(
            f, CAM_LENS, v, n)[0]))["F"]}
        for m in ("nearest", "bilinear", "bilinear_fixed", "mipmap", "aniso"):
            row[m] = subpixel_flicker(_frames(fish, [view] * 15, fn=lambda f, v, m=m: correct(
                f, CAM_LENS, v, m)[0]))["F"]
        out[s] = row
    return out


def test_camera_motion_form_shrinking(camera):
    r = camera[0.25]
    # measured nearest 1.55, bilinear 1.45; mipmap 0.18, aniso 0.25 (x the oracle)
    assert _ratio(r, "nearest") >= 1.3 and _ratio(r, "bilinear") >= 1.3
    assert _ratio(r, "mipmap") <= 1.1 and _ratio(r, "aniso") <= 1.1


def test_camera_motion_form_magnifying(camera):
    """With the source grid fixed and the picture moving, every resampler shows the fisheye's own
    re-sampling: bilinear is within 1.1x of the oracle here, and one fixed map's 1/32-px rounding is a
    static offset, not a temporal step."""
    for s in (4.0, 8.0):
        r = camera[s]
        # measured bilinear 1.04 / 1.02, bilinear_fixed 1.06 / 1.06, nearest 1.57 / 2.03
        assert _ratio(r, "bilinear") <= 1.1, (s, _ratio(r, "bilinear"))
        assert r["bilinear_fixed"] <= 1.1 * r["bilinear"], s
        assert _ratio(r, "nearest") >= 1.3, s
