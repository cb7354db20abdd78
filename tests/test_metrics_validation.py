"""Validation of the metrics themselves, measured on exact analytic ground truth: PSNR, the mosaic
index and the ground-truth-sequence flicker diagnostics (the excess formula; the sub-pixel pan
flicker measure is validated in tests/test_flicker_validation.py).

A procedural scene (a zone plate and a checkered room, both in a generic
pose) is rendered by supersampling through the true lens (fisheye, 128^2
equidistant, 185 deg) and through each output view (the reference), then the
fisheye is corrected by ``correction`` and scored.  Every threshold is
set from the measured number in the comment beside it, with a margin; the
orderings are the issue's claims, measured.
"""
import math

import pytest

from core import lens as L
from correction import view_at_scale
from correction.synthetic import ProceduralScene
from harness.runner import sweep as S
from metrics.flicker import flicker_index, flicker_index_matched

from .sweep_cases import analytic_case

LENS = L.preset("equidistant", image_size=(128, 128))
ZONE = ProceduralScene("zoneplate", k=10).posed()
CHECK = ProceduralScene("checker", period=0.15).posed()


def _by(recs):
    return {(r["case"], r["method"], r["scale"]): r for r in recs if r.get("lens_source", "true") == "true"}


@pytest.fixture(scope="module")
def still():
    """Mosaic / PSNR sweep at magnifying scales (no sequences)."""
    cases = [analytic_case("zone", LENS, ZONE, n_frames=0, flicker_steps=0, oracle=False),
             analytic_case("check", LENS, CHECK, n_frames=0, flicker_steps=0, oracle=False)]
    recs = S.run_scale_sweep(cases, (1, 2, 4, 8), ("nearest", "bilinear", "lanczos4"), progress=False)
    assert not [r for r in recs if r["error"]]
    return _by(recs)


@pytest.fixture(scope="module")
def motion():
    """Flicker under camera motion (0.1 fisheye px per frame at the centre, 8 frames)."""
    case = analytic_case("zone", LENS, ZONE, n_frames=8, step_px=0.1, flicker_steps=0, oracle=False)
    recs = S.run_scale_sweep([case], (0.25, 0.5, 1), ("nearest", "bilinear", "bilinear_fixed"), progress=False)
    assert not [r for r in recs if r["error"]]
    return _by(recs)


@pytest.fixture(scope="module")
def pan():
    """Flicker under a sub-pixel view pan (0.01 fisheye px per frame, 10 frames) at scale 1."""
    case = analytic_case("zone", LENS, ZONE, n_frames=0, pan_frames=10, pan_step_px=0.01, flicker_steps=0,
                         oracle=False)
    recs = S.run_scale_sweep([case], (1,), ("bilinear", "bilinear_fixed", "nearest"), progress=False)
    assert not [r for r in recs if r["error"]]
    return _by(recs)


@pytest.mark.parametrize("case", ["zone", "check"])
def test_ground_truth_scores_its_floor(still, case):
    for s in (1, 2, 4, 8):
        g = still[(case, S.GT, s)]
        # the truth's changes ignore the fisheye pixel grid: measured 0.953-0.962 (zone), 0.973-0.999 (check)
        assert 0.9 < g["mosaic"] < 1.1, (s, g["mosaic"])
        assert g["mosaic_ratio"] == 1.0 and g["psnr"] == math.inf and g["ssim"] == 1.0


@pytest.mark.parametrize("case", ["zone", "check"])
def test_nearest_mosaic_grows_with_scale_bilinear_does_not(still, case):
    near = [still[(case, "nearest", s)]["mosaic_ratio"] for s in (1, 2, 4, 8)]
    lin = [still[(case, "bilinear", s)]["mosaic_ratio"] for s in (1, 2, 4, 8)]
    # measured nearest 1.36 / 2.61 / 5.15 / 10.2 (zone), 1.30 / 2.52 / 5.09 / 10.1 (check)
    assert near[0] < near[1] < near[2] < near[3]
    assert near[2] > 3.0 and near[3] > 6.0            # clearly above the floor at >= 4x
    # measured bilinear 1.03 / 1.02 / 1.01 / 1.00 (zone), 1.01 / 1.02 / 1.03 / 1.02 (check)
    assert max(lin) < 1.1
    assert all(b < n for b, n in zip(lin[1:], near[1:]))


def test_psnr_orders_methods_on_band_limited_scene(still):
    p = {m: still[("zone", m, 1)]["psnr"] for m in ("nearest", "bilinear", "lanczos4")}
    # measured 21.2 / 27.8 / 38.3 dB: sharper kernels reconstruct a band-limited scene better
    assert p["nearest"] + 4 < p["bilinear"] and p["bilinear"] + 6 < p["lanczos4"]
    assert p["lanczos4"] > 35


def test_half_pixel_centre_error_dominates_psnr():
    """The same correction with the principal point off by half a pixel (the w/2 vs (w-1)/2 trap)."""
    case = analytic_case("zone", LENS, ZONE, n_frames=0, flicker_steps=0, oracle=False)
    shifted = LENS.with_params(principal_point=(64.0, 64.0))   # true (63.5, 63.5)
    case.recovered = {"half_pixel": shifted}
    recs = S.run_scale_sweep([case], (1,), ("lanczos4",), progress=False)
    good = next(r for r in recs if r["lens_source"] == "true" and r["method"] == "lanczos4")
    bad = next(r for r in recs if r["lens_source"] == "half_pixel")
    # measured 38.3 dB vs 16.9 dB (the mosaic index, by design, barely moves: 0.957 vs 0.960)
    assert good["psnr"] > 35 and good["psnr"] - bad["psnr"] > 10


@pytest.mark.parametrize("method", ["nearest", "bilinear"])
def test_flicker_grows_as_scale_drops_below_one(motion, method):
    r = [motion[("zone", method, s)]["flicker_excess_ratio"] for s in (1, 0.5, 0.25)]
    # measured nearest 1.108 / 1.140 / 1.385, bilinear 1.001 / 1.003 / 1.157
    assert r[0] < r[1] < r[2]
    assert r[2] - r[0] > 0.1
    assert motion[("zone", S.GT, 0.25)]["flicker_excess_ratio"] == 1.0


def test_nearest_flickers_more_than_bilinear(motion):
    for s in (0.25, 0.5, 1):
        # measured 1.385 vs 1.157, 1.140 vs 1.003, 1.108 vs 1.001
        assert motion[("zone", "nearest", s)]["flicker_excess_ratio"] > motion[("zone", "bilinear", s)]["flicker_excess_ratio"] + 0.05


def test_fixed_point_maps_flicker_more_under_subpixel_pan(pan):
    f = pan[("zone", "bilinear", 1)]["pan_excess_ratio"]
    q = pan[("zone", "bilinear_fixed", 1)]["pan_excess_ratio"]
    # measured float 1.058, fixed (1/32 px) 1.575: the output moves in 1/32-px steps
    assert q > f + 0.3
    assert f < 1.15


def test_fixed_point_maps_do_not_flicker_more_under_camera_motion(motion):
    """With one static map the 1/32-px quantisation is a fixed sampling offset, not a temporal step."""
    for s in (0.25, 0.5, 1):
        f = motion[("zone", "bilinear", s)]["flicker_excess_ratio"]
        q = motion[("zone", "bilinear_fixed", s)]["flicker_excess_ratio"]
        assert abs(q - f) < 0.01      # measured |difference| <= 0.001


def test_excess_formula_charges_static_blur_on_hard_edges_and_the_matched_variant_does_not():
    """The ground truth itself, blurred by half a fisheye pixel (no temporal artefact at all)."""
    import cv2
    import numpy as np

    out = {}
    for name, scene in (("check", CHECK), ("zone", ZONE)):
        case = analytic_case(name, LENS, scene, n_frames=8, step_px=0.1)
        v = view_at_scale(LENS, "perspective", 4, fov_deg=90)
        gt = case.reference_sequence(v)
        blurred = np.stack([cv2.GaussianBlur(f, (0, 0), 2.0) for f in gt])
        out[name] = flicker_index(blurred, gt)["ratio"], flicker_index_matched(blurred, gt)["ratio"]
    # measured: checker 1.673 plain -> 1.003 matched; zone plate 1.002 -> 1.001
    assert out["check"][0] > 1.4 and out["check"][1] < 1.02
    assert out["zone"][0] < 1.02 and out["zone"][1] < 1.02
