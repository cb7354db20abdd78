"""The field-of-view prior (issue 23, item 3): ``--fov DEG[+-TOL]`` parsed, and a prior the lines
contradict reported, flagged and not used; a right one used and not flagged."""
import argparse

import pytest

from core import lens
from core.errors import UsageError
from harness.cli import main
from harness.cli.calibrate import fov_prior, fov_spec
from solvers import pipeline
from solvers.observability import lens_disagreement
from solvers.oracle import from_truth, synthetic_room


@pytest.mark.parametrize("text,want", [("185", (185.0, None)), ("185+-3", (185.0, 3.0)), ("185±3", (185.0, 3.0)),
                                       ("178.5 +/- 2.5", (178.5, 2.5))])
def test_fov_spec_reads_the_forms_a_data_sheet_is_written_in(text, want):
    assert fov_spec(text) == want


@pytest.mark.parametrize("text", ["abc", "185+-0", "0", "400", "185+-3+-1", "nan", "185+-"])
def test_fov_spec_refuses_what_is_no_field_of_view(text):
    with pytest.raises(argparse.ArgumentTypeError, match="--fov must be DEG or DEG"):
        fov_spec(text)


def test_the_tolerance_comes_from_one_place():
    assert fov_prior((185.0, 3.0), None) == (185.0, 3.0)
    assert fov_prior((185.0, None), 2.0) == (185.0, 2.0)
    assert fov_prior((185.0, None), None) == (185.0, 1.0)  # the command's default tolerance
    with pytest.raises(UsageError, match="given twice"):
        fov_prior((185.0, 3.0), 2.0)


def test_bad_fov_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    argv = ["calibrate", str(tmp_path / "x.png"), "--out", str(tmp_path / "o")]
    with pytest.raises(SystemExit) as e:  # the parser's type check
        main([*argv, "--fov", "wide"])
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and "--fov must be DEG or DEG+-TOL" in err[0], err
    assert main([*argv, "--fov", "185+-3", "--fov-tol", "2"]) == 2  # before any work: no image read
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tolerance of --fov given twice" in err[0], err


@pytest.fixture(scope="module")
def room():
    m = lens.preset("equisolid", (512, 512), 185.0)
    cs = from_truth(synthetic_room(m, rotation_deg=(17.0, -23.0, 11.0)), sigma_px=0.3, seed=0)
    free = pipeline.calibrate(curves=cs, solver="paper+manhattan", max_points_per_curve=60)
    return m, cs, free


def test_a_right_prior_is_used_and_not_flagged(room):
    m, cs, free = room
    c = pipeline.calibrate(curves=cs, solver="paper+manhattan", fov_deg=185.0, fov_tol_deg=3.0, max_points_per_curve=60)
    p = c.observability["fov_prior"]
    # the lines alone: 185.04 +- 0.10 deg measured (1 sigma); z 0.013
    assert abs(p["lines_fov_deg"] - 185.0) < 0.5 and p["lines_sigma_deg"] < 0.5 and p["z"] < 1.0
    assert not p["contradicted"] and not c.flags
    assert c.observability["fov_prior_deg"] == [185.0, 3.0]  # the result is the prior's
    assert lens_disagreement(c.lens, m) < 0.2  # measured 0.038 px


@pytest.mark.parametrize("fov", [195.0, 220.0])
def test_a_prior_the_lines_contradict_is_flagged_and_not_obeyed(room, fov):
    m, cs, free = room
    c = pipeline.calibrate(curves=cs, solver="paper+manhattan", fov_deg=fov, fov_tol_deg=3.0, max_points_per_curve=60)
    p = c.observability["fov_prior"]
    # 195 +- 3 is 3.3 standard deviations from the lines' 185.04 +- 0.10 (the prior's 3 dominates), 220 +- 3 11.6
    assert p["contradicted"] and p["z"] > pipeline.PRIOR_CONTRADICTED_Z and not p["lines_open"]
    assert len(c.flags) == 1 and "contradicted by the lines" in c.flags[0] and f"{fov:.4g} +- 3" in c.flags[0]
    assert "fov_prior_deg" not in c.observability  # the result is the lines' alone ...
    assert lens_disagreement(c.lens, free.lens) < 1e-6  # ... the lens of no prior (measured 1e-13 px)
    assert lens_disagreement(c.lens, m) < 0.2
