"""A gate that cannot be fooled (issue 28 items 1 and 7; issue 26 item 14's check / run / report items):
``check --out`` empties only a folder a check wrote; empty, foreign, misspelt or impossible baselines and
impossible current values fail with one line."""
import json
import os

import pytest

from reports import gate

from .conftest import ROOT, harness, run_tiny
from .conftest import TINY as _TINY

TINY = _TINY.replace('["room", "darkroom", "corridor", "lines"]', '["room"]')   # 4 circle tasks


def _one_line(r, rc=2):
    return r.returncode == rc and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def _rec(**kw):
    base = {"kind": "calibration", "scene": "room", "lens": "equisolid", "lines": "oracle", "noise_px": 0.1,
            "solver": "paper+manhattan", "status": "ok", "hash": "h", "mean_arcmin": 0.6, "p95_arcmin": 1.2,
            "centre_err_px": 0.1}
    base.update(kw)
    return base


def _cor(**kw):
    base = {"kind": "correction", "scene": "room", "lens": "equisolid", "lens_source": "true",
            "view": "perspective", "scale": 1.0, "method": "bilinear", "status": "ok", "hash": "c", "psnr": 30.0,
            "ssim": 0.9, "psnr_oracle": 40.0, "mosaic_ratio": 1.0, "flicker_ratio": 1.2}
    base.update(kw)
    return base


# -- item 1: check --out --------------------------------------------------------------------------------
def test_check_refuses_to_empty_a_folder_it_did_not_write(tmp_path):
    d = tmp_path / "repo"
    d.mkdir()
    (d / "precious.txt").write_text("keep me")
    (d / "src").mkdir()
    r = harness(["check", "--suite", "ci", "--out", str(d), "--update-baseline",
                 "--baseline", str(tmp_path / "b.json")], tmp_path)
    assert _one_line(r) and "not a folder a check wrote" in r.stderr, r.stderr
    assert (d / "precious.txt").read_text() == "keep me" and (d / "src").is_dir()


def test_check_replaces_only_what_a_check_wrote(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    out, base = tmp_path / "check", str(tmp_path / "b.json")
    r = harness(["check", "--suite", str(suite), "--out", str(out), "--baseline", base, "--update-baseline",
                 "--no-progress"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (out / ".harness-check").is_file()
    (out / "notes.txt").write_text("mine")
    (out / "render-cache").mkdir(exist_ok=True)
    (out / "render-cache" / "r.exr").write_text("render")
    r = harness(["check", "--suite", str(suite), "--out", str(out), "--baseline", base, "--no-progress"], tmp_path)
    assert r.returncode == 0 and "8/8 tracked metrics within tolerance" in r.stdout, r.stdout + r.stderr
    assert (out / "notes.txt").read_text() == "mine" and (out / "render-cache" / "r.exr").is_file()
    # a check folder of an older version (no marker, nothing but what a check writes) is taken
    os.remove(out / ".harness-check")
    os.remove(out / "notes.txt")
    r = harness(["check", "--suite", str(suite), "--out", str(out), "--baseline", base, "--no-progress"], tmp_path)
    assert r.returncode == 0 and (out / ".harness-check").is_file(), r.stderr[-2000:]


# -- item 7: baselines that must not pass ------------------------------------------------------------
@pytest.mark.parametrize("baseline,msg", [
    ({}, "no tracked metrics"),
    ({"suite": "ci", "metrics": []}, "no tracked metrics"),
    ([], "not a baseline"),
    ({"suite": "nightly", "metrics": [{"key": {"kind": "circle"}, "metric": "centre_err_px", "value": 1.0,
                                       "direction": "lower"}]}, "a baseline of suite 'nightly', not of 'ci'"),
    ({"suite": "ci", "metrics": [{"key": {"kind": "circle"}, "metric": "centre_err_px", "value": 1.0,
                                  "direction": "Lower"}]}, "direction must be exactly 'lower' or 'higher', got 'Lower'"),
    ({"suite": "ci", "metrics": [{"key": {"kind": "circle"}, "metric": "centre_err_px", "value": 1.0,
                                  "direction": "higher"}]}, "but centre_err_px is lower is better"),
    ({"suite": "ci", "metrics": [{"key": {"kind": "circle"}, "metric": "centre_err_px", "value": "abc",
                                  "direction": "lower"}]}, "value must be a finite number, got 'abc'"),
    ({"suite": "ci", "metrics": [{"key": {"kind": "circle"}, "metric": "centre_err_px", "value": 1.0,
                                  "direction": "lower", "tol_abs": -1}]}, "tol_abs must be >= 0"),
    ({"suite": "ci", "metrics": [{"key": {"kind": "correction"}, "metric": "ssim", "value": 5.0,
                                  "direction": "higher"}]}, "value 5.0 is impossible for ssim"),
])
def test_a_baseline_the_gate_cannot_trust_is_refused(tmp_path, baseline, msg):
    p = tmp_path / "b.json"
    p.write_text(json.dumps(baseline))
    with pytest.raises(gate.BaselineError) as e:
        gate.load_baseline(str(p), "ci")
    assert msg in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("rec,metric", [
    (_rec(mean_arcmin=0.0), "mean_arcmin"),
    (_rec(mean_arcmin=-0.3), "mean_arcmin"),
    (_rec(centre_err_px=-1.0), "centre_err_px"),
    (_cor(psnr=1e308), "psnr"),
    (_cor(ssim=5.0), "ssim"),
    (_cor(flicker_ratio=0.0), "flicker_ratio"),
])
def test_an_impossible_improvement_fails(rec, metric):
    good = _rec() if rec["kind"] == "calibration" else _cor()
    b = gate.make_baseline([good], "ci")
    rows = {r["metric"]: r["status"] for r in gate.compare([rec], b)}
    assert rows[metric] == "impossible"


def test_a_method_equal_to_the_oracle_is_possible():
    b = gate.make_baseline([_cor()], "ci")
    rows = {r["metric"]: r["status"] for r in gate.compare([_cor(psnr_oracle=1e308)], b)}
    assert rows["psnr_oracle"] == "improved"


def test_check_with_an_empty_baseline_is_one_line_before_running(tmp_path):
    p = tmp_path / "b.json"
    p.write_text("{}")
    r = harness(["check", "--suite", "ci", "--baseline", str(p), "--out", str(tmp_path / "o")], tmp_path)
    assert _one_line(r) and "no tracked metrics" in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()          # refused before anything ran
    p.write_text("{not json")
    r = harness(["check", "--suite", "ci", "--baseline", str(p), "--out", str(tmp_path / "o")], tmp_path)
    assert _one_line(r) and "not valid JSON" in r.stderr, r.stderr


# -- issue 26 item 14 (run / check / report) -----------------------------------------------------------
def test_check_of_an_unknown_suite_says_so_first(tmp_path):
    r = harness(["check", "--suite", "nightly"], tmp_path)
    assert _one_line(r) and "unknown suite 'nightly'" in r.stderr and "--update-baseline" not in r.stderr
    r = harness(["check", "--suite", "nightly", "--update-baseline"], tmp_path)
    assert _one_line(r) and "unknown suite 'nightly'" in r.stderr


def test_run_help_names_every_built_in_suite(tmp_path):
    from harness.runner.suite import builtin_suites
    r = harness(["run", "--help"], tmp_path)
    text = " ".join(r.stdout.split())
    assert len(builtin_suites()) == 4
    for s in builtin_suites():
        assert s in text


def test_report_compare_prints_its_deltas(tmp_path):
    out = run_tiny(tmp_path)
    r = harness(["report", out, "--compare", out, "--no-figures"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"Image circle and optical centre: this run − {out}" in r.stdout and "Δ centre_err_px" in r.stdout
    html = open(os.path.join(out, "index.html"), encoding="utf-8").read()
    assert "Δ centre_err_px" in html
