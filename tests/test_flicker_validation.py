"""Validation of the sub-pixel pan flicker measure (``metrics.flicker.subpixel_flicker``) on its properties.

Exact procedural scenes (a band-limited zone plate and a line grid, both in
a generic pose) are rendered into one fisheye image each (192^2
equidistant, 185 deg, 4 x 4 samples per pixel); the image is corrected
through the sweep's pan (``harness.runner.sweep.pan_views``: an equirect
view, pitch = roll = 0, 15 frames 1/15 output px apart) by every method and
by the oracle resampler (``correction.oracle_correct``), and each sequence
is scored.  The ratio is F / the oracle's F on the same pan.  Thresholds are
the properties' own (issue 15); the comments give the measured numbers.

The oracle is the Lanczos-2 low-pass at the output's Nyquist (correction.oracle).
Above 1x bilinear's excess over it is its slope steps, a static property:
its ratio is flat in scale (2x, 4x, 8x within 15 %) and a blur of its frames
removes half of it, while nearest's ratio grows with scale.  In the
camera-motion form (last tests) the fixed-point property does not hold:
there the fisheye grid stays put while the picture moves, so every
resampler shows the fisheye's own re-sampling, and one fixed map's 1/32-px
rounding is a static offset.
"""
import math

import cv2
import numpy as np
import pytest

from core import lens as L
from correction import ANTIALIASED, correct, oracle_correct, oracle_factor, view_at_scale
from correction.synthetic import ProceduralScene, render_fisheye, render_view
from harness.runner.sweep import pan_views
from metrics.flicker import subpixel_flicker
from metrics.image import psnr

LENS = L.preset("equidistant", image_size=(192, 192))   # f = 59.5 px/rad: the fisheye's Nyquist is 29.7 cycles/rad
SCENES = {
    # local frequency k * theta <= 23.5 cycles/rad out to the pan view's corners (64 deg): below Nyquist
    "zone": ProceduralScene("zoneplate", k=21.0).posed(),
    "lines": ProceduralScene("lines", period=0.4, line_width=0.15).posed(),
}
SCALES = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
METHODS = ("nearest", "bilinear", "bicubic", "lanczos4", "bilinear_fixed", "prefilter", "mipmap", "aniso",
           "supersample")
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
            if s < 1:       # PSNR against the truth of a still perspective view, the oracle's and each method's
                still = view_at_scale(LENS, "perspective", s, fov_deg=90.0)
                truth = render_view(scene, still, 8)
                row["psnr"] = {"oracle": psnr(oracle_correct(img, LENS, still)[0], truth),
                               **{m: psnr(correct(img, LENS, still, m)[0], truth) for m in METHODS}}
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
    for s in (0.25, 2.0, 4.0, 8.0):
        r = scores[(scene, s)]
        # measured blurred / unblurred oracle: zone 0.35 / 0.38 / 0.38 / 0.40, lines 0.57 / 0.40 / 0.42 / 0.42
        assert r["blur"] <= r["oracle_cropped"], (s, r["blur"], r["oracle_cropped"])
        if s >= 2:
            # measured 0.48-0.53
            assert r["bilinear_blur"] <= r["bilinear_cropped"], s


@pytest.mark.parametrize("scene", SCENES)
def test_minification_aliasing_is_flicker_and_antialiasing_removes_it(scores, scene):
    r = scores[(scene, 0.25)]
    print(scene, {m: round(_ratio(r, m), 2) for m in ("nearest", "bilinear", *ANTIALIASED, "supersample")})
    assert _ratio(r, "nearest") >= 1.8 and _ratio(r, "bilinear") >= 1.8
    for m in ANTIALIASED:
        assert _ratio(r, m) <= 1.5, (m, _ratio(r, m))


@pytest.mark.parametrize("scene", SCENES)
def test_bicubic_above_1x_is_no_worse_than_bilinear_nor_the_oracle(scores, scene):
    for s in (2.0, 4.0, 8.0):
        r = scores[(scene, s)]
        # its C1 kernel has no slope steps; F measured zone 0.063 against bilinear's 0.21 at 2x
        assert r["bicubic"] <= 0.5 * r["bilinear"], (s, r["bicubic"], r["bilinear"])


@pytest.mark.parametrize("scene", SCENES)
def test_bilinear_ratio_above_1x_is_flat_in_scale_and_nearest_rises(scores, scene):
    """Above 1x bilinear's excess over the oracle is its slope steps, the same at every scale: its ratio at
    2x, 4x and 8x agree within 15 %, while nearest's (whole-pixel jumps) grows with the scale."""
    bl = [_ratio(scores[(scene, s)], "bilinear") for s in (2.0, 4.0, 8.0)]
    nn = [_ratio(scores[(scene, s)], "nearest") for s in (2.0, 4.0, 8.0)]
    print(scene, "bilinear", np.round(bl, 2), "nearest", np.round(nn, 1))
    assert max(bl) <= 1.15 * min(bl), bl
    assert nn[0] < nn[1] < nn[2], nn


@pytest.mark.parametrize("scene", SCENES)
def test_the_papers_flicker_claim_as_F(scores, scene):
    """Bilinear flickers more as the output shrinks (F at 0.25x at least twice its F at 1x, and rising
    over 1, 0.5, 0.25, 0.125x); every antialiased method cuts bilinear's F at 0.25x by at least 30 %.
    (The PSNR half of the claim is the CI suite's, tests/test_claims_ci.py: against these box-filtered
    truths of band-limited patterns, which alias as bilinear does, prefilter is 0.2-5 dB below bilinear.)"""
    f = {s: scores[(scene, s)]["bilinear"] for s in (1.0, 0.5, 0.25, 0.125)}
    print(scene, {s: round(v, 3) for s, v in f.items()})
    assert f[0.25] >= 2 * f[1.0], f
    assert f[1.0] < f[0.5] < f[0.25] < f[0.125], f
    r = scores[(scene, 0.25)]
    for m in ANTIALIASED:
        print(scene, m, round(r[m] / r["bilinear"], 3), round(r["psnr"][m], 2), round(r["psnr"]["bilinear"], 2))
        assert r[m] <= 0.7 * r["bilinear"], (m, r[m], r["bilinear"])


@pytest.mark.parametrize("scene", SCENES)
def test_the_oracle_is_a_floor(scores, scene):
    """Below 1x a lower F than the oracle's does not come free: a method whose F is below the oracle's by
    more than the measure's noise (2 % of it) has a PSNR against the truth at least 1 dB below the
    oracle's (it is blurrier, not steadier)."""
    for s in (0.125, 0.25, 0.5):
        r = scores[(scene, s)]
        for m in METHODS:
            if r[m] < 0.98 * r["oracle"]:
                print(scene, s, m, round(r[m], 3), round(r["oracle"], 3), round(r["psnr"][m], 2),
                      round(r["psnr"]["oracle"], 2))
                assert r["psnr"][m] <= r["psnr"]["oracle"] - 1.0, (s, m, r[m], r["oracle"], r["psnr"])


@pytest.mark.parametrize("scene", SCENES)
def test_bilinear_excess_above_1x_is_spatial_not_temporal(scores, scene):
    """What bilinear has above the oracle when magnifying is its slope steps (a static property): a 1-px
    Gaussian blur of its frames, the same for every frame, already removes half of its F (a judder,
    frames that stay and jump, would stay)."""
    for s in (2.0, 4.0, 8.0):
        r = scores[(scene, s)]
        print(scene, s, round(r["bilinear_blur"] / r["bilinear_cropped"], 3))
        # measured at 2x: zone 0.108 / 0.213, lines 0.132 / 0.261
        assert r["bilinear_blur"] <= 0.7 * r["bilinear_cropped"], (s, r["bilinear_blur"], r["bilinear_cropped"])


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
