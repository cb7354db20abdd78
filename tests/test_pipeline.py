"""The one calibration pipeline (solvers.pipeline.calibrate) on oracle curves, with stated tolerances."""
import numpy as np
import pytest

from core import lens
from core.errors import UsageError
from metrics.accuracy import angular_error
from solvers import pipeline
from solvers.oracle import from_truth, synthetic_room


def _room(name="equisolid", size=512, sigma=0.1):
    m = lens.preset(name, (size, size), 185.0)
    return m, from_truth(synthetic_room(m), sigma_px=sigma, seed=0)


def test_calibrate_curves_recovers_the_lens_and_holds_out_lines():
    m, cs = _room()
    cal = pipeline.calibrate(curves=cs, holdout=0.2, seed=0)
    assert cal.circle_method == "truth" and cal.circle == tuple(cs.circle)
    assert len(cal.fitted) + len(cal.held) == len(cs) and len(cal.held) >= 5
    e = angular_error(m, cal.lens)
    assert e["mean"] < 1.0  # measured 0.24 arcmin (sigma 0.1 px, 512 px, paper+manhattan)
    assert cal.diagnostics["converged"] and set(cal.timings) >= {"circle_s", "lines_s", "solve_s"}


def test_split_holdout_is_deterministic_and_stratified():
    _, cs = _room()
    a_fit, a_held = pipeline.split_holdout(cs, 0.25, seed=3)
    b_fit, b_held = pipeline.split_holdout(cs, 0.25, seed=3)
    assert a_held.ids == b_held.ids and a_fit.ids == b_fit.ids
    for fam in np.unique(cs.families):
        n = int(np.count_nonzero(cs.families == fam))
        k = int(np.count_nonzero(a_held.families == fam))
        assert k == (round(0.25 * n) if n >= 4 else 0)
    assert pipeline.split_holdout(cs, 0.0, seed=3) == (cs, None)


def test_degenerate_curves_are_one_usage_error():
    m, cs = _room()
    with pytest.raises(UsageError, match="fewer than three"):
        pipeline.calibrate(curves=cs.subset([0, 1]))
    one_family = cs.subset(np.nonzero(cs.families == cs.families[0])[0])
    with pytest.raises(UsageError, match="two parallel-line families"):
        pipeline.calibrate(curves=one_family, solver="paper+manhattan")
    # auto says what it tried and what would settle it, not one candidate's requirement (issue 23, item 2)
    with pytest.raises(UsageError) as e:
        pipeline.calibrate(curves=one_family, solver="auto")
    msg = str(e.value)
    assert msg.startswith("solver auto found no lens: all 6 lens families") and "\n" not in msg
    assert "needs two parallel-line families with >= 2 curves each, found 1" in msg
    assert "solver paper+manhattan" not in msg and "another photo" in msg and "a checkerboard in view" in msg
    assert "--solver paper (the lines alone" in msg and "--fov DEG" in msg
    with pytest.raises(UsageError, match="needs an image or curves"):
        pipeline.calibrate()
    with pytest.raises(UsageError, match="CX,CY,R"):
        pipeline.calibrate(curves=cs, circle="1,2")


def test_given_circle_replaces_the_curves_circle():
    m, cs = _room(sigma=0.0)
    cx, cy, R = cs.circle
    img = np.zeros((m.image_size[1], m.image_size[0]), np.uint8)
    cal = pipeline.calibrate(img, curves=cs, circle=(cx + 0.5, cy, R))
    assert cal.circle_method == "given" and cal.curves.circle == (cx + 0.5, cy, R)
