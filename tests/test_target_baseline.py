"""What a user of a camera would otherwise run, beside the line pipeline in the ``[real]`` rows: OpenCV's
target-based calibration on the photos' detected boards (:func:`solvers.opencv_baseline.calibrate_photos`,
the task's :func:`harness.runner.tasks.target_record`), and a lens scored on the camera's published board
corners (:func:`harness.runner.tasks.corner_scores`); against the exact lens of analytic board images."""
import numpy as np
import pytest

from core import lens
from core.errors import UsageError
from core.geometry import euler_rotation
from harness.runner import tasks
from metrics.accuracy import published_score
from reports.tables import coverage
from solvers.opencv_baseline import calibrate_photos

from .synth import board_image

PATTERN, SQUARE = (8, 6), 0.1
#: four hand-held poses: board centre (m) and tilt (deg, zxy), spread over the field
POSES = [((0.35, 0.1, 0.9), (10.0, -25.0, 35.0)), ((-0.4, -0.1, 0.8), (-5.0, 30.0, -30.0)),
         ((0.05, 0.4, 0.8), (0.0, 35.0, 10.0)), ((0.0, -0.35, 0.9), (15.0, -30.0, -5.0))]


@pytest.fixture(scope="module")
def camera():
    m = lens.preset("equisolid", (384, 384), 185.0)
    images = [board_image(m, euler_rotation("zxy", tilt), c, PATTERN, SQUARE) for c, tilt in POSES]
    return m, images


def _corners_csv(path, m, seed=0, sigma=0.1):
    """The boards' corners as published (MATLAB 1-based pixels, mm), with ``sigma`` px of noise."""
    rng = np.random.default_rng(seed)
    j, i = np.mgrid[0:PATTERN[1], 0:PATTERN[0]]
    ij = np.stack([i.ravel(), j.ravel()], 1).astype(float)
    xy = (ij - (np.asarray(PATTERN) - 1) / 2.0) * SQUARE
    rows = ["# view_index,corner_index,x_img_matlab,y_img_matlab,X_world_mm,Y_world_mm,Z_world_mm"]
    for v, (c, tilt) in enumerate(POSES):
        R = euler_rotation("zxy", tilt)
        px, ok = m.project(np.column_stack([xy, np.zeros(len(xy))]) @ R.T + np.asarray(c))
        assert ok.all()
        px = px + rng.normal(0.0, sigma, px.shape)
        rows += [f"{v},{k},{px[k, 0] + 1:.5f},{px[k, 1] + 1:.5f},{1e3 * xy[k, 0]:.3f},{1e3 * xy[k, 1]:.3f},0"
                 for k in range(len(xy))]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_opencv_on_the_detected_boards_recovers_the_lens(camera):
    m, images = camera
    est, diag = calibrate_photos(images)
    assert diag["boards_per_photo"] == [1, 1, 1, 1] and diag["n_views"] == 4
    assert diag["reprojection_rms_px"] < 0.2                 # the detector's corners on exact images
    s = published_score(m, est, max_field_deg=70.0)
    assert s["mean_pub_px"] < 0.5                            # measured 0.1-0.2 px over the boards' field
    # the start is the image circle: OpenCV's own start from the frame fails on 185 deg fields
    cx, cy, R = m.image_circle()[:3]
    assert np.hypot(diag["start_circle"][0] - cx, diag["start_circle"][1] - cy) < 2.0


def test_the_target_row_is_scored_as_a_photo_and_too_few_boards_is_exit_2(camera):
    m, images = camera
    base = {"n_photos": 4, "outcome": None, "exit_status": None, "reason": None, "flags": []}
    rec = tasks.target_record(images, m, 85.0, base)
    assert rec["outcome"] == "ok" and rec["exit_status"] == 0 and rec["target_based"]
    assert rec["mean_pub_px"] == pytest.approx(published_score(m, lens.from_dict(rec["recovered_lens"]))["mean_pub_px"])
    one = tasks.target_record(images[:1], m, 85.0, {**base, "n_photos": 1})
    assert one["outcome"] == "error" and one["exit_status"] == 2
    assert "needs at least 3 checkerboard views; 1 photo(s) show 1" in one["reason"]
    with pytest.raises(UsageError, match="one size"):
        calibrate_photos([images[0], images[1][:200]])
    # a target-based row states no uncertainty by design: it is not a coverage miss, nor "without a lens"
    recs = [{"kind": "real", "status": "ok", **rec}, {"kind": "real", "status": "ok", **one}]
    assert coverage(recs, "real") == {"covered": 0, "n": 0, "share": None, "missed": [], "no_lens": 0}


def test_a_lens_is_scored_on_the_published_corners(camera, tmp_path, monkeypatch):
    m, _ = camera
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(tmp_path / "cache"))
    cfg = {"corners": str(_corners_csv(tmp_path / "c.csv", m)), "corner_views": [1, None, 3],
           "max_field_deg": 85.0}
    ref = tasks.reference_lens(cfg, m)
    good = tasks.corner_scores(cfg, m, m, ref)
    # the refit of four boards' corners with 0.1 px noise is the lens within a fraction of a pixel (measured
    # 0.21 px, extrapolated from the boards' field to 85 deg); the corners' own residual is their noise
    # (0.1 px per axis: 0.14 px rms, less the pose's six parameters; measured 0.133)
    assert good["mean_ref_px"] < 0.4 and good["n_board_views"] == 2
    assert 0.08 < good["board_rms_px"] < 0.16 and good["board_rms_px"] == good["board_rms_published_px"]
    assert tasks.reference_lens(cfg, m).to_dict() == ref.to_dict()      # memoised: the same reference
    # a lens 3 % too long in focal length is far from the refit (measured 2.57 px), but each board's own
    # corners hardly see it: the board's distance absorbs the scale (0.146 against 0.133 px rms), which is
    # why the row's reference is the refit of all views and the board residual only a consistency check
    wrong = lens.preset("equisolid", (384, 384), 185.0 / 1.03)
    bad = tasks.corner_scores(cfg, wrong, m, ref)
    assert bad["mean_ref_px"] > 2.0 and good["board_rms_px"] < bad["board_rms_px"] < 1.5 * good["board_rms_px"]
    # a lens with no ray for a corner (an equisolid image ends at r = 2 f: a corner 10^4 px off) has none
    from solvers import reference
    views = reference.read_corners(cfg["corners"])
    views[1].pixels[0] = (1e4, 1e4)
    r = reference.board_residuals(m, views[:2])
    assert r[0] == pytest.approx(good["board_rms_px"], rel=0.3) and r[1] == float("inf")


def test_a_baseline_lens_cut_short_is_flagged_with_the_share_it_was_scored_on(camera, monkeypatch):
    m, images = camera
    narrow = lens.preset("equisolid", (384, 384), 185.0).__class__((384, 384), m.principal_point, 100.0,
                                                                    {"f": m.params["f"]})
    monkeypatch.setattr(tasks.opencv_baseline, "calibrate_photos",
                        lambda ims: (narrow, {"converged": False, "reason": "valid only to fov 100 deg"}))
    rec = tasks.target_record(images, m, 85.0, {})
    assert rec["outcome"] == "flagged" and rec["exit_status"] == 3 and rec["mean_pub_px"] < 1e-6
    share = round(100 * rec["coverage_pub"])
    assert 0 < share < 100 and rec["reason"] == f"valid only to fov 100 deg; scored on {share} % of the disc"
