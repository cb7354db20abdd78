"""What the data cannot determine is flagged: the image circle as a measurement, the valley probe,
the propagated uncertainty and the flags, against ground truth with stated tolerances."""
import cv2
import numpy as np
import pytest

from core import lens
from metrics.accuracy import angular_error
from solvers import observability, pipeline
from solvers.circle import image_circle
from solvers.curves import CurveSet
from solvers.oracle import from_truth, synthetic_room

from .conftest import DATA


def _room(rotation, name="equisolid", size=512, sigma=0.1):
    m = lens.preset(name, (size, size), 185.0)
    return m, from_truth(synthetic_room(m, rotation_deg=rotation), sigma_px=sigma, seed=0)


def test_a_rotated_room_is_determined_and_not_flagged():
    m, cs = _room((17.0, -23.0, 11.0))
    cal = pipeline.calibrate(curves=cs)
    o = cal.observability
    assert angular_error(m, cal.lens)["mean"] < 1.0      # measured 0.29 arcmin
    assert not cal.flagged, cal.flags
    assert o["a_range"][0] > 0.97 and o["a_range"][1] < 1.03 and not o["a_range_open"]
    assert o["uncertainty_px_2sigma"] < 1.0              # measured 0.06 px
    assert 92.0 < o["rim_theta_deg"] < 93.0 and o["rim_theta_sigma_deg"] < 0.05


@pytest.fixture(scope="module")
def axes_room():
    """A room seen along its axes and its calibration (the valley open), shared by two tests."""
    m, cs = _room((0.0, 0.0, 0.0))
    return m, pipeline.calibrate(curves=cs)


def test_a_room_seen_along_its_axes_is_flagged_with_what_would_settle_it(axes_room):
    m, cal = axes_room
    assert cal.flagged and "valley" in cal.flags[0] and "--fov" in cal.flags[0]
    # the valley stays open: a scale along it the lines cannot see
    assert cal.observability["a_range_open"] and cal.observability["valley_px_2sigma"] > 10.0
    # and the result is indeed not determined (measured 419 arcmin; valley 2-sigma 36 px)
    assert angular_error(m, cal.lens)["mean"] > 10.0


def test_the_stated_uncertainty_per_field_angle(axes_room):
    """The profiles by field angle (what the viewer draws as rings): their count-weighted means are the disc
    means the flags use, the combined 2-sigma is at least each part in every bin, and the valley, open here,
    leaves the rim where the measured image circle pins it (measured: 52.7 px at 65 deg, 0.9 px at 95)."""
    o = axes_room[1].observability
    sp, vp = o["sigma_px_by_theta"], o["valley_px_by_theta"]
    for prof, mean in ((sp, o["sigma_px_mean"]), (vp, o["valley_px_2sigma"])):
        t, v, n = np.asarray(prof, float).T
        assert np.all(np.diff(t) > 0) and np.all(n >= 1)
        assert np.isclose(np.sum(v * n) / np.sum(n), mean, rtol=1e-9)
    stat, valley = {r[0]: 2 * r[1] for r in sp}, {r[0]: r[1] for r in vp}
    for t, u in o["uncertainty_px_2sigma_by_theta"]:
        assert u >= max(stat.get(t, 0.0), valley.get(t, 0.0)) - 1e-12
    v = np.asarray(vp, float)[:, 1]
    assert v[-1] < 0.1 * v.max() and v.argmax() not in (0, len(v) - 1)


def test_the_prior_weight_is_a_gaussian_of_the_stated_tolerance():
    w = observability.prior_weight({"residual_rms_arcmin": 60.0 * 180 / np.pi * 1e-3, "n_points": 400}, 1.0)
    # s = 1e-3 rad, sigma_p = 1 deg, N = 400: s / (sigma_p sqrt N)
    assert w == pytest.approx(1e-3 / (np.radians(1.0) * 20.0), rel=1e-9)


def _soft_clipped_disc(size=(640, 400), c=(322.0, 203.5), R=260.0, ramp=14.0, outside=0.3, seed=0):
    """A photo-like fisheye frame: a textured disc, a vignetted rim ramp of ``ramp`` px into a grey
    housing, clipped at the top and bottom of the frame."""
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    r = np.hypot(xx - c[0], yy - c[1])
    rng = np.random.default_rng(seed)
    tex = 0.55 + 0.35 * np.sign(np.sin(xx / 23.0) * np.sin(yy / 31.0))
    inside = np.clip((R - r) / ramp, 0.0, 1.0)          # 1 inside, a linear ramp of width `ramp` at the rim
    img = outside + inside * (tex * (1 - 0.4 * (r / R) ** 2) - outside)
    img += rng.normal(0, 0.01, img.shape)
    return (np.clip(img, 0, 1) * 255).astype(np.uint8), c, R, ramp


def test_image_circle_of_a_soft_clipped_rim_in_a_grey_housing():
    img, (cx, cy), R, ramp = _soft_clipped_disc()
    ic = image_circle(img)
    assert ic.confident and ic.status == "clipped" and 0.4 < ic.arc_in_frame < 0.8
    assert np.hypot(ic.cx - cx, ic.cy - cy) < 1.5        # measured 0.3 px
    assert R - ramp - 2 < ic.R < R + 2                     # the rim lies somewhere on its ramp
    assert ic.sigma_centre_px < 3.0 and ic.rim_width_px > 5.0


def test_image_circle_of_a_render_is_exact_and_a_full_frame_photo_is_said_to_be_one():
    m = lens.preset("equidistant", (256, 256), 185.0)
    cx, cy, R = m.image_circle()
    yy, xx = np.mgrid[0:256, 0:256]
    img = np.where(np.hypot(xx - cx, yy - cy) < R, 200, 0).astype(np.uint8)
    img = cv2.GaussianBlur(img, (0, 0), 0.7)
    ic = image_circle(img)
    assert ic.confident and ic.status == "full" and np.hypot(ic.cx - cx, ic.cy - cy) < 0.1 and abs(ic.R - R) < 0.5
    lady = cv2.imread(str(DATA / "real" / "ladybug" / "Ladybug1.jpg"))
    ic = image_circle(lady)
    assert not ic.confident and ic.status == "full-frame" and ic.reason


def test_several_images_of_one_lens_fit_one_lens():
    m = lens.preset("equidistant", (512, 512), 185.0)
    sets = [from_truth(synthetic_room(m, rotation_deg=r), sigma_px=0.1, seed=k)
            for k, r in enumerate([(17.0, -23.0, 11.0), (-9.0, 31.0, -4.0)])]
    cs = CurveSet.concat(sets)
    cal = pipeline.calibrate(curves=cs)
    assert cal.diagnostics["n_groups"] == 2 and len(cal.curves) == sum(len(s) for s in sets)
    assert angular_error(m, cal.lens)["mean"] < 1.0      # measured 0.17 arcmin
    assert not cal.flagged, cal.flags


def test_auto_on_several_photos_chooses_the_family_by_the_photos_it_was_not_fitted_to():
    m = lens.preset("equisolid", (256, 256), 185.0)
    sets = [from_truth(synthetic_room(m, rotation_deg=r), sigma_px=0.1, seed=k)
            for k, r in enumerate([(17.0, -23.0, 11.0), (-9.0, 31.0, -4.0)])]
    cal = pipeline.calibrate(curves=CurveSet.concat(sets), solver="auto", max_points_per_curve=60)
    sel = cal.diagnostics["selection"]
    assert sel["criterion"] == "held-out photos"
    scored = [r for r in sel["candidates"] if r.get("heldout") is not None]
    assert len(scored) >= 2 and all(len(r["heldout_folds"]) == 2 for r in scored)
    lead = min(scored, key=lambda r: r["heldout"])
    # every family the lines allow predicts the held-out photo to its noise (0.1 px white; measured
    # 0.096-0.098 px), the paired differences within 1 standard error (measured z 0.89, 0.93): a tie,
    # which the criterion breaks towards the true, one-parameter family (the lead, KB, by 0.26 %)
    assert all(0.08 < f["lines_rms_px"] < 0.12 for r in scored for f in r["heldout_folds"])
    assert lead["heldout_z"] == 0.0 and all(r["predicts_as_well"] for r in scored)
    assert sel["chosen"] == "equisolid+manhattan" and not cal.flagged, cal.flags
    assert angular_error(m, cal.lens)["mean"] < 1.5      # measured 0.73 arcmin (0.017 px at 256^2)
