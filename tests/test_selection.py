"""The lens family chosen by the data (solver ``auto``): the rule on measured rows, and the whole choice
on rooms with exact ground truth."""
import numpy as np
import pytest

from core import lens
from metrics.accuracy import angular_error
from solvers import observability, pipeline, registry
from solvers.curves import CurveSet
from solvers.grid import Board
from solvers.oracle import from_truth, synthetic_room
from solvers.selection import CANDIDATES, choose, heldout_objective, heldout_z, leave_one_out


def _row(solver, k, rms, stat=0.1, valley=0.1, n=10000, inflate=1.0, **kw):
    return {"solver": solver, "family": solver, "k": k, "rms_px": rms, "n_points": n, "inflate": inflate,
            "stat_px_2sigma": stat, "valley_px_2sigma": valley, "valley_open": False, **kw}


def test_the_rule_prefers_the_simpler_family_that_fits_as_well():
    # 1 % more residual variance on 10000 independent points is chi2 100: a real misfit
    rows = [_row("stiff", 3, 0.105), _row("flexible", 9, 0.100)]
    assert choose(rows)["chosen"] == 1
    # 0.05 % more (chi2 10) against six parameters more (6 ln 10000 = 55): the simpler one
    rows = [_row("stiff", 3, 0.100025), _row("flexible", 9, 0.100)]
    pick = choose(rows)
    assert pick["chosen"] == 0 and not pick["assumed"]
    assert pick["alternative"] == 1        # credible: chi2 10 <= 4 + 2 * 6


def test_the_rule_falls_back_to_a_determined_family_and_says_so():
    # the best criterion, but its valley is open: the determined one is reported, as an assumption
    rows = [_row("stiff", 3, 0.105), _row("flexible", 9, 0.100, valley=40.0, structure_open=True)]
    pick = choose(rows)
    assert pick["best"] == 1 and pick["chosen"] == 0 and pick["assumed"]
    assert pick["table"][1]["determined"] is False and pick["table"][0]["determined"] is True
    # where the structure itself closes the valley, the undetermined winner stays (flagged by the pipeline)
    rows[1]["structure_open"] = False
    pick = choose(rows)
    assert pick["chosen"] == 1 and not pick["assumed"]
    # a determined family that misfits by more than the lines' own residual is no fallback
    rows = [_row("stiff", 3, 0.15), _row("flexible", 9, 0.100, valley=40.0, structure_open=True)]
    assert choose(rows)["chosen"] == 1
    # nothing determined: the best fit stays, and is not called an assumption
    rows = [_row("stiff", 3, 0.105, valley=5.0), _row("flexible", 9, 0.100, valley=40.0, structure_open=True)]
    pick = choose(rows)
    assert pick["chosen"] == 1 and not pick["assumed"]


def test_the_families_the_lines_cannot_tell_apart_are_the_model_uncertainty():
    # misfit 0.6 of the residual (sqrt(0.1166^2 - 0.1^2) = 0.06 <= 0.1: within it), chi2 3600 all the same
    stiff, flexible = _row("stiff", 3, 0.1166, valley=1.0), _row("flexible", 9, 0.100)
    # the chosen (flexible) one determined: only a determined family counts (the stiff one is, 2 sigma 1 px)
    assert choose([stiff, flexible])["alternatives"] == [0]
    # the stiff one undetermined beside a determined choice: its lens says nothing the choice must answer
    stiff["valley_px_2sigma"] = 5.0
    assert choose([stiff, flexible])["alternatives"] == []
    # beside an undetermined choice every family the lines cannot tell from it is as good an estimate
    flexible["valley_px_2sigma"] = 5.0
    pick = choose([stiff, flexible])
    assert pick["chosen"] == 1 and pick["alternatives"] == [0] and pick["table"][0]["indistinguishable"]
    # one whose misfit exceeds the lines' residual is told apart (sqrt(0.1415^2 - 0.1^2) = 0.1001)
    stiff["rms_px"] = 0.1415
    assert choose([stiff, flexible])["alternatives"] == []


def test_with_several_photos_the_held_out_photos_decide_not_the_criterion():
    # the flexible family fits the photos' lines far better (chi2 1e4) but predicts a held-out photo worse
    rows = [_row("stiff", 3, 0.110, heldout=180.0), _row("flexible", 9, 0.100, heldout=300.0)]
    pick = choose(rows)
    assert pick["criterion"] == "held-out photos" and pick["best"] == 0 and pick["chosen"] == 0
    # the better-fitting family is then the credible second opinion (its difference is a model uncertainty)
    assert pick["alternative"] == 1
    # a family that cannot map a held-out photo loses; one held-out row alone is no comparison
    rows = [_row("stiff", 3, 0.110, heldout=float("inf")), _row("flexible", 9, 0.100, heldout=300.0)]
    assert choose(rows)["chosen"] == 1
    rows = [_row("stiff", 3, 0.110, heldout=180.0), _row("flexible", 9, 0.100)]
    pick = choose(rows)
    assert pick["criterion"] == "bic" and pick["chosen"] == 1
    # families that predict as well as the best predictor (paired z <= 2) are chosen among by the criterion
    rows = [_row("stiff", 3, 0.100025, heldout=64.2, heldout_z=1.5), _row("flexible", 9, 0.100, heldout=64.0,
                                                                       heldout_z=0.0)]
    pick = choose(rows)
    assert pick["criterion"] == "held-out photos" and pick["chosen"] == 0
    assert all(r["predicts_as_well"] for r in pick["table"])
    rows[0]["heldout_z"] = 2.5
    assert choose(rows)["chosen"] == 1


def test_leave_one_out_renumbers_the_photos_and_their_boards():
    m = lens.preset("equidistant", (256, 256), 185.0)
    sets = [from_truth(synthetic_room(m, rotation_deg=(10.0 * k, 5.0, 0.0)), sigma_px=0.0, seed=k) for k in range(3)]
    cs = CurveSet.concat(sets)
    boards = [Board(np.zeros((20, 2)) + k, np.zeros((20, 2)), group=k) for k in range(3)]
    train, tb, test, hb = leave_one_out(cs, boards, 1)
    assert len(train) == len(sets[0]) + len(sets[2]) and len(test) == len(sets[1])
    assert train.n_groups == 2 and set(train.groups.tolist()) == {0, 1} and set(test.groups.tolist()) == {0}
    assert [b.group for b in tb] == [0, 1] and [float(b.corners[0, 0]) for b in tb] == [0.0, 2.0]
    assert len(hb) == 1 and hb[0].group == 0 and float(hb[0].corners[0, 0]) == 1.0
    assert np.array_equal(test.curves[0], sets[1].curves[0])


def test_the_held_out_objective_is_the_noise_under_the_true_lens_and_a_misfit_under_another():
    m = lens.preset("equidistant", (512, 512), 185.0)
    cs = from_truth(synthetic_room(m, rotation_deg=(17.0, -23.0, 11.0)), sigma_px=0.1, seed=3)
    true = heldout_objective(m, cs)
    # white noise of 0.1 px: the residual RMS is the noise (measured 0.099 px), no correlation (F = 1)
    assert 0.08 < true["lines_rms_px"] < 0.11 and true["correlation"] < 1.3 and true["boards"] == 0.0
    assert true["total"] == pytest.approx(true["lines"]) and true["n_points"] > 1000
    # the equisolid lens through the same circle bends the lines smoothly (measured rms 0.25 px, F 2.1,
    # total 3.0 x); a 120 deg lens through the same frame much more (rms 2.8 px, total 95 x)
    wrong = heldout_objective(lens.preset("equisolid", (512, 512), 185.0), cs)
    assert wrong["lines_rms_px"] > 0.2 and wrong["correlation"] > 1.5 and wrong["total"] > 2.5 * true["total"]
    narrow = heldout_objective(lens.preset("equidistant", (512, 512), 120.0), cs)
    assert narrow["lines_rms_px"] > 2.0 and narrow["total"] > 50 * true["total"]
    # the paired difference: the wrong lens is many standard errors worse, the true one none against itself
    assert heldout_z([wrong], [true]) > 10.0 and heldout_z([true], [true]) == 0.0
    assert heldout_z([true], [wrong]) < -10.0


def test_the_rule_skips_failed_fits_and_reports_none_when_all_failed():
    rows = [{"solver": "a", "error": "no valid lens"}, _row("b", 3, 0.2)]
    assert choose(rows)["chosen"] == 1
    assert choose([{"solver": "a", "error": "x"}])["chosen"] is None


def _room(rotation, name="equisolid", size=512, sigma=0.1):
    m = lens.preset(name, (size, size), 185.0)
    return m, from_truth(synthetic_room(m, rotation_deg=rotation), sigma_px=sigma, seed=0)


def test_a_one_parameter_family_cannot_follow_the_valley_but_the_polynomial_can():
    _, cs = _room((0.0, 0.0, 0.0))
    out = {}
    for name in ("equisolid+manhattan", "paper+manhattan"):
        r = registry.solve(name, curves=cs, max_points_per_curve=200)
        out[name] = observability.valley_probe(r.lens, cs, r.diagnostics, family=r.diagnostics["family"])
    es, pp = out["equisolid+manhattan"], out["paper+manhattan"]
    # measured: equisolid a in [0.9994, 1.0006] (0.06 px); the polynomial's wider than 0.9 .. 1.1 (> 10 px)
    assert 0.99 < es["a_range"][0] and es["a_range"][1] < 1.01 and es["valley_px_2sigma"] < 0.5
    assert pp["a_range"][0] < 0.95 and pp["a_range"][1] > 1.05 and pp["valley_px_2sigma"] > 5.0


@pytest.mark.parametrize("fov", [None, 185.0])
def test_auto_on_a_room_seen_along_its_axes_assumes_the_family_and_says_so(fov):
    m, cs = _room((0.0, 0.0, 0.0))
    cal = pipeline.calibrate(curves=cs, solver="auto", fov_deg=fov)
    sel = cal.diagnostics["selection"]
    assert [r["solver"] for r in sel["candidates"]] == list(CANDIDATES)
    assert sel["assumed"] and sel["chosen"] == "equisolid+manhattan"
    assert cal.flagged and "does not determine the lens" in cal.flags[0] and "equisolid" in cal.flags[0]
    # the truth is equisolid, so the assumption holds here: within 2 arcmin (measured about 0.3)
    assert angular_error(m, cal.lens)["mean"] < 2.0


def test_auto_on_a_rotated_room_is_determined_not_flagged_and_accurate():
    m, cs = _room((17.0, -23.0, 11.0), name="stereographic")
    cal = pipeline.calibrate(curves=cs, solver="auto")
    sel = cal.diagnostics["selection"]
    assert not sel["assumed"] and not cal.flagged, cal.flags
    assert angular_error(m, cal.lens)["mean"] < 1.0
    # the stereographic truth is fitted by its own family or one that contains it, never by a wrong stiff one
    assert sel["chosen"] in ("stereographic+manhattan", "ucm+manhattan", "kannala_brandt+manhattan",
                             "paper+manhattan")


def test_auto_is_refused_outside_the_pipeline():
    _, cs = _room((17.0, -23.0, 11.0))
    with pytest.raises(Exception, match="pipeline"):
        registry.solve("auto", curves=cs)
