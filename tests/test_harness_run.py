"""`python -m harness run / report / check` end to end on tiny suites:
resume after kill -9, two runs into one directory, Dask against local, bad input."""
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from harness.runner.suite import expand, load_suite

from .conftest import ROOT, TINY



@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return str(tmp_path_factory.mktemp("cache"))


def harness(args, cache, **kw):
    env = dict(os.environ, HARNESS_CACHE_DIR=cache, HARNESS_RENDER_CACHE=os.path.join(cache, "render"))
    return subprocess.run([sys.executable, "-m", "harness", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=600, **kw)


def rows(out):
    db = sqlite3.connect(os.path.join(out, "results.sqlite"))
    try:
        return db.execute("SELECT hash, status, attempts, metrics FROM tasks").fetchall()
    finally:
        db.close()


def test_run_report_and_resume_after_kill(tmp_path, cache):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    out = str(tmp_path / "out")
    env = dict(os.environ, HARNESS_CACHE_DIR=cache, HARNESS_RENDER_CACHE=os.path.join(cache, "render"))
    p = subprocess.Popen([sys.executable, "-m", "harness", "run", "--suite", str(suite), "--out", out,
                          "--no-progress"], cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    done = 0
    while time.time() - t0 < 300 and p.poll() is None:
        time.sleep(0.2)
        if os.path.exists(os.path.join(out, "results.sqlite")):
            try:
                done = sum(s == "ok" for _, s, _, _ in rows(out))
            except sqlite3.OperationalError:
                continue
            if done >= 3:
                break
    if p.poll() is None:
        p.send_signal(signal.SIGKILL)
    p.wait()
    before = {h: (s, a) for h, s, a, _ in rows(out)}
    finished = [h for h, (s, _) in before.items() if s == "ok"]
    assert len(finished) >= 3
    r = harness(["run", "--suite", str(suite), "--out", out, "--no-progress"], cache)
    assert r.returncode == 0, r.stderr[-2000:]
    after = rows(out)
    assert len(after) == 16  # 4 scenes x 2 lenses x 2 methods, no duplicates
    for h, s, a, _ in after:
        assert s == "ok"
        if h in finished:
            assert a == 1  # finished before the kill: not run again
    for f in ("report.md", "index.html", "results.csv", "results.json"):
        assert os.path.getsize(os.path.join(out, f)) > 0
    recs = json.load(open(os.path.join(out, "results.json")))
    assert len(recs) == 16 and all(isinstance(x["centre_err_px"], float) for x in recs)
    # tangent vs robust on the dark room: the paper's tangent method is expected to be far off
    dark = {x["method"]: x["centre_err_px"] for x in recs if x["scene"] == "darkroom" and x["lens"] == "equidistant"}
    assert dark["robust"] < dark["tangent"]
    # a rerun does nothing and says so
    r = harness(["run", "--suite", str(suite), "--out", out, "--no-progress"], cache)
    assert r.returncode == 0 and "16 already done" in r.stdout
    # report regenerates; --compare with itself gives zero deltas
    r = harness(["report", out, "--compare", out, "--no-figures"], cache)
    assert r.returncode == 0, r.stderr
    md = open(os.path.join(out, "report.md")).read()
    assert "this run −" in md and "Image circle" in md


def test_two_runs_into_one_directory(tmp_path, cache):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    out = str(tmp_path / "out")
    env = dict(os.environ, HARNESS_CACHE_DIR=cache, HARNESS_RENDER_CACHE=os.path.join(cache, "render"))
    cmd = [sys.executable, "-m", "harness", "run", "--suite", str(suite), "--out", out, "--no-progress",
           "--no-figures"]
    ps = [subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
          for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in ps]
    assert all(p.returncode == 0 for p in ps), [o[1][-1500:] for o in outs]
    rs = rows(out)
    assert len(rs) == 16 and all(s == "ok" and a == 1 for _, s, a, _ in rs)


def test_dask_local_cluster_matches_local(tmp_path, cache):
    pytest.importorskip("distributed")
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY.replace('["room", "darkroom", "corridor", "lines"]', '["room", "darkroom"]'))
    a, b = str(tmp_path / "local"), str(tmp_path / "dask")
    r1 = harness(["run", "--suite", str(suite), "--out", a, "--no-progress", "--no-figures"], cache)
    r2 = harness(["run", "--suite", str(suite), "--out", b, "--no-progress", "--no-figures",
                  "--executor", "dask", "--jobs", "2"], cache)
    assert r1.returncode == 0 and r2.returncode == 0, r2.stderr[-2000:]
    ma = {h: json.loads(m) for h, _, _, m in rows(a)}
    mb = {h: json.loads(m) for h, _, _, m in rows(b)}
    assert ma.keys() == mb.keys() and len(ma) == 8
    for h in ma:
        for k in ("centre_err_px", "radius_err_px"):
            assert ma[h][k] == pytest.approx(mb[h][k], abs=1e-9)


@pytest.mark.parametrize("toml,msg", [
    ('name = "x"\n[render]\nsize = 64\n[circle]\nscenes = ["attic"]\n', "unknown 'attic'; valid: room"),
    ('name = "x"\n[circle]\nlenses = ["fisheye9"]\n', "valid: equidistant"),
    ('name = "x"\n[calibration]\nsolvers = ["magic"]\n', "valid: paper"),
    ('name = "x"\n[correction]\nmethods = ["blur"]\n', "valid: nearest"),
    ('name = "x"\n[render]\nspp = 12\n', "power of four"),
    ('name = "x"\n[render]\nsize = 64\n[correction]\nscales = [0]\n', "scales must be in (0, 64]"),
    ('name = "x"\n[render\nsize = 64\n', "line 2"),
])
def test_bad_suite_is_one_line_exit_2(tmp_path, cache, toml, msg):
    p = tmp_path / "bad.toml"
    p.write_text(toml)
    r = harness(["run", "--suite", str(p), "--out", str(tmp_path / "o")], cache)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and msg in lines[0], r.stderr


def test_bad_command_line(tmp_path, cache):
    r = harness(["run", "--suite", "nosuchsuite"], cache)
    assert r.returncode == 2 and "built-in suite" in r.stderr and "Traceback" not in r.stderr
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "f").write_text("")
    r = harness(["run", "--suite", "ci", "--out", str(ro / "f" / "sub")], cache)
    assert r.returncode == 2 and "not writable" in r.stderr
    r = harness(["report", str(tmp_path)], cache)
    assert r.returncode == 2 and "not a run directory" in r.stderr
    r = harness(["run", "--executor", "slurm"], cache)
    assert r.returncode == 2 and "valid: local, dask" in r.stderr


def test_check_gate_passes_then_fails_on_a_worsened_metric(tmp_path, cache):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY.replace('["room", "darkroom", "corridor", "lines"]', '["room", "darkroom"]'))
    base = str(tmp_path / "baseline.json")
    out = str(tmp_path / "check")
    r = harness(["check", "--suite", str(suite), "--baseline", base, "--out", out, "--update-baseline",
                 "--no-progress"], cache)
    assert r.returncode == 0, r.stderr[-2000:]
    b = json.load(open(base))
    assert len(b["metrics"]) == 16  # 8 tasks x (centre, radius)
    r = harness(["check", "--suite", str(suite), "--baseline", base, "--out", out, "--no-progress"], cache)
    assert r.returncode == 0 and "16/16 tracked metrics within tolerance" in r.stdout, r.stdout + r.stderr
    # make the baseline claim a better robust centre than the code reaches: the gate must fail
    for m in b["metrics"]:
        if m["key"]["method"] == "robust" and m["metric"] == "centre_err_px":
            m["value"], m["tol_abs"], m["tol_rel"] = m["value"] / 10.0, 0.0, 0.0
    json.dump(b, open(base, "w"))
    r = harness(["check", "--suite", str(suite), "--baseline", base, "--out", out, "--no-progress"], cache)
    assert r.returncode == 1
    assert "regressed" in r.stdout and "REGRESSION" in r.stderr
    r = harness(["check", "--suite", str(suite), "--baseline", str(tmp_path / "none.json"), "--out", out], cache)
    assert r.returncode == 2 and "--update-baseline" in r.stderr


def test_a_correction_sections_fov_is_the_views_not_the_lenses(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('name = "s"\n[render]\nsize = 64\nfov = 185.0\n[correction]\nfov = 60.0\nscales = [1]\n'
                 '[[calibration]]\nlens_fov = 170.0\nsolvers = ["paper"]\n')
    tasks = expand(load_suite(str(p)))
    cor = [t for t in tasks if t["kind"] == "correction"]
    cal = [t for t in tasks if t["kind"] == "calibration"]
    assert cor and all(t["fov"] == 185.0 and t["view_fov"] == 60.0 for t in cor)
    assert cal and all(t["fov"] == 170.0 for t in cal)
