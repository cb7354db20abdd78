"""A run that survives its own failures (issue 28): crashes, hangs, NaNs and SystemExit are injected by
the test-only task kinds of ``tests/faults.py`` (``HARNESS_TASK_MODULES``), which the worker processes
load too.  Faked circle tasks (no render) keep each run to seconds."""
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time

import pytest

from harness.runner import executors, store as store_mod, tasks
from harness.runner.store import Store, StoreError, config_hash
from reports.report import write_results

from .conftest import ROOT, TINY, harness, run_tiny



@pytest.fixture
def faults(monkeypatch):
    monkeypatch.setenv("HARNESS_TASK_MODULES", "tests.faults")
    monkeypatch.delenv("HARNESS_FAULTS", raising=False)


def _strict_json(path):
    def no_nan(tok):
        raise ValueError(f"not JSON: {tok}")
    with open(path) as fh:
        return json.load(fh, parse_constant=no_nan)


def db_rows(out):
    db = sqlite3.connect(os.path.join(out, "results.sqlite"))
    try:
        return {json.loads(c)["scene"] + "/" + json.loads(c)["lens"] + "/" + json.loads(c)["method"]: (s, e, a)
                for c, s, e, a in db.execute("SELECT config, status, error, attempts FROM tasks")}
    finally:
        db.close()


def _run(tmp_path, specs, **kw):
    """Run fault tasks ``specs`` (list of actions) through the executor in a fresh store."""
    s = Store(tmp_path)
    cfgs = [{"kind": "fault", "i": i + 1, "do": d} for i, d in enumerate(specs)]
    s.add_tasks("t", cfgs)
    configs = {config_hash(c): c for c in cfgs}
    counts = executors.run(s, configs, progress=False, **kw)
    recs = {r["i"]: r for r in s.records()}
    s.close()
    return counts, recs


# -- item 2: one crashed worker fails its own task only ---------------------------------------
def test_a_crashed_worker_fails_only_its_own_task(tmp_path, faults):
    counts, recs = _run(tmp_path, ["ok", "sleep:1", "exit", "sleep:1", "ok", "ok"], jobs=2)
    assert counts["ok"] == 5 and counts["failed"] == 1, counts
    assert recs[3]["status"] == "failed" and recs[3]["error"] == "worker crashed: exit code 7"
    assert all(recs[i]["status"] == "ok" for i in (1, 2, 4, 5, 6))


# -- item 3: a hung task is stopped at its limit; the run goes on --------------------------------
def test_a_hung_task_times_out_and_the_run_goes_on(tmp_path, faults):
    t0 = time.monotonic()
    counts, recs = _run(tmp_path, ["ok", "hang", "ok"], jobs=1, timeout=3.0)
    assert time.monotonic() - t0 < 60
    assert counts["ok"] == 2 and counts["failed"] == 1
    assert recs[2]["error"].startswith("timeout: the task ran past its limit of 3 s")


# -- item 4: NaN is a failure; the JSON stays JSON ------------------------------------------------
def test_a_nan_metric_is_a_failure_and_results_json_is_strict(tmp_path, faults):
    counts, recs = _run(tmp_path, ["nan", "ok"], jobs=1)
    assert recs[1]["status"] == "failed" and recs[1]["error"] == "non-finite metric: centre_err_px = nan"
    assert recs[2]["status"] == "ok"
    # a diagnostic NaN (not a scored metric) is stored as null, and results.json has no NaN token
    (tmp_path / "b").mkdir()
    s = Store(tmp_path / "b")
    s.add_tasks("t", [{"kind": "fault", "i": 1}])
    h = config_hash({"kind": "fault", "i": 1})
    s.claim([h])
    s.finish(h, {"floor_arcmin": float("nan"), "by_field_angle": [[1.0, float("nan")]], "x": float("inf")}, None, 0)
    recs = s.records()
    s.close()
    assert recs[0]["floor_arcmin"] is None and recs[0]["by_field_angle"] == [[1.0, None]] and recs[0]["x"] == 1e308
    write_results([*recs, {"kind": "fault", "status": "ok", "psnr": float("nan")}], tmp_path / "b")
    back = _strict_json(tmp_path / "b" / "results.json")
    assert back[-1]["psnr"] is None


# -- item 8: SystemExit is a task error --------------------------------------------------------------
def test_systemexit_in_a_task_is_recorded_not_fatal(tmp_path, faults):
    assert tasks.run_task({"kind": "fault", "do": "systemexit"})[1].startswith("SystemExit: 3")
    counts, recs = _run(tmp_path, ["systemexit", "ok"], jobs=1)
    assert recs[1]["status"] == "failed" and recs[1]["error"].startswith("SystemExit: 3")
    assert recs[2]["status"] == "ok"


# -- items 2, 3, 4, 8 through the command line: a report, and a resume that recovers -----------------
def test_run_survives_crash_hang_nan_and_systemexit(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    out = str(tmp_path / "out")
    rules = {"default": "ok", "rules": [
        {"match": {"scene": "room", "lens": "equidistant", "method": "tangent"}, "do": "exit"},
        {"match": {"scene": "room", "lens": "equidistant", "method": "robust"}, "do": "hang"},
        {"match": {"scene": "darkroom", "lens": "equidistant", "method": "tangent"}, "do": "nan"},
        {"match": {"scene": "corridor", "lens": "equidistant", "method": "tangent"}, "do": "systemexit"}]}
    r = harness(["run", "--suite", str(suite), "--out", out, "--no-progress", "--no-figures", "--jobs", "2",
                 "--task-timeout", "4"], tmp_path, rules)
    assert r.returncode == 1, r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    rows = db_rows(out)
    failed = {k: e for k, (s, e, _) in rows.items() if s == "failed"}
    assert failed == {"room/equidistant/tangent": "worker crashed: exit code 7",
                      "room/equidistant/robust": "timeout: the task ran past its limit of 4 s and was stopped",
                      "darkroom/equidistant/tangent": "non-finite metric: centre_err_px = nan",
                      "corridor/equidistant/tangent": failed.get("corridor/equidistant/tangent")}
    assert failed["corridor/equidistant/tangent"].startswith("SystemExit: 3")
    assert sum(s == "ok" for s, _, _ in rows.values()) == 12
    assert len(_strict_json(os.path.join(out, "results.json"))) == 16
    assert os.path.getsize(os.path.join(out, "report.md")) > 0
    # the faults gone, --retry-failed recovers every one; what was ok is not run again
    r = harness(["run", "--suite", str(suite), "--out", out, "--no-progress", "--no-figures", "--retry-failed"],
                tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    rows2 = db_rows(out)
    assert all(s == "ok" for s, _, _ in rows2.values())
    assert all(rows2[k][2] == (2 if k in failed else 1) for k in rows2)


# -- item 5: a claim is a lease -----------------------------------------------------------------------
def _held(tmp_path, owner, lease):
    os.makedirs(tmp_path, exist_ok=True)
    s = Store(tmp_path)
    cfgs = [{"kind": "fault", "i": i} for i in range(2)]
    s.add_tasks("t", cfgs)
    hs = [config_hash(c) for c in cfgs]
    s.db.execute("UPDATE tasks SET status='running', owner=?, lease=?", (owner, lease))
    return s, hs


@pytest.mark.parametrize("owner", [
    f"{socket.gethostname()}:{os.getpid()}:0ld70ken",   # this very process, another token (pids repeat)
    f"{socket.gethostname()}:{os.getpid()}",            # the first schema's owner, pid now this process
], ids=["another-token", "first-schema"])   # not the pid: every collecting process names the tests alike
def test_a_row_of_this_pid_under_another_owner_is_taken_at_once(tmp_path, owner):
    s, hs = _held(tmp_path, owner, time.time() + 3600)
    assert sorted(s.claim(hs)) == sorted(hs)


def test_a_live_pid_or_another_host_waits_for_its_lease(tmp_path):
    live = f"{socket.gethostname()}:{os.getppid()}:abcd"       # a live process: a pid reused, say
    for owner in (live, "elsewhere.example:1234:abcd"):
        s, hs = _held(tmp_path / owner.replace(":", "_"), owner, time.time() + 3600)
        assert s.claim(hs) == []                              # its lease is live
        s.db.execute("UPDATE tasks SET lease=?", (time.time() - 1,))
        assert sorted(s.claim(hs)) == sorted(hs)               # run out: taken
        s, hs = _held(tmp_path / (owner.replace(":", "_") + "-old"), owner, None)
        assert sorted(s.claim(hs)) == sorted(hs)               # no lease at all (the first schema)


def test_the_heartbeat_renews_the_lease(tmp_path):
    s = Store(tmp_path)
    s.add_tasks("t", [{"kind": "fault", "i": 0}])
    h = config_hash({"kind": "fault", "i": 0})
    s.claim([h])
    s.db.execute("UPDATE tasks SET lease=?", (time.time() + 0.2,))
    s.start_heartbeat(every=0.05)
    time.sleep(0.5)
    lease = s.db.execute("SELECT lease FROM tasks").fetchone()[0]
    s.close()
    assert lease > time.time() + store_mod.LEASE_S - 5


def test_resume_takes_a_row_left_running_by_a_live_pid(tmp_path):
    suite = tmp_path / "tiny.toml"
    out = run_tiny(tmp_path)
    db = sqlite3.connect(os.path.join(out, "results.sqlite"))
    # one row as the first schema left it: owner host:pid of a live process (this test), no lease;
    # one held by another host whose lease runs out in 3 s
    hs = [h for (h,) in db.execute("SELECT hash FROM tasks ORDER BY rowid LIMIT 2")]
    db.execute("UPDATE tasks SET status='running', metrics=NULL, owner=?, lease=NULL WHERE hash=?",
               (f"{socket.gethostname()}:{os.getpid()}", hs[0]))
    db.execute("UPDATE tasks SET status='running', metrics=NULL, owner='elsewhere.example:1:ab', lease=? "
               "WHERE hash=?", (time.time() + 3, hs[1]))
    db.commit()
    db.close()
    t0 = time.monotonic()
    r = harness(["run", "--suite", str(suite), "--out", out, "--no-progress", "--no-figures"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert time.monotonic() - t0 >= 3          # it waited for the live lease, then took the row
    rows = db_rows(out)
    assert all(s == "ok" for s, _, _ in rows.values()) and sorted(a for _, _, a in rows.values())[-2:] == [2, 2]


def test_tasks_not_run_make_the_exit_status_non_zero(tmp_path):
    from harness.cli.run import _unfinished
    assert _unfinished([{"status": "ok"}, {"status": "running"}]) == 1
    assert _unfinished([{"status": "ok"}, {"status": "failed"}]) == 0


# -- item 6: the code version keys memos and rows ---------------------------------------------------
def test_memos_are_keyed_by_the_code_version(tmp_path, faults, monkeypatch):
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(tmp_path / "cache"))
    cfg = {"kind": "fault", "i": 1, "do": "memo"}
    monkeypatch.setenv("HARNESS_CODE_VERSION", "0.1.0+src.good")
    monkeypatch.setenv("FAULT_VALUE", "0.5")
    assert tasks.run_task(cfg)[0]["centre_err_px"] == 0.5
    monkeypatch.setenv("FAULT_VALUE", "5.0")        # the same code: the memo answers
    assert tasks.run_task(cfg)[0]["centre_err_px"] == 0.5
    monkeypatch.setenv("HARNESS_CODE_VERSION", "0.1.0+src.regressed")   # other code: computed again
    assert tasks.run_task(cfg)[0]["centre_err_px"] == 5.0


def test_the_gate_measures_the_code_as_it_is_with_a_shared_cache(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY.replace('["room", "darkroom", "corridor", "lines"]', '["room"]'))
    base, out = str(tmp_path / "b.json"), str(tmp_path / "check")
    memo = {"default": "memo"}
    r = harness(["check", "--suite", str(suite), "--baseline", base, "--out", out, "--update-baseline",
                 "--no-progress"], tmp_path, memo, env={"FAULT_VALUE": "0.5", "HARNESS_CODE_VERSION": "v+src.a"})
    assert r.returncode == 0, r.stderr[-2000:]
    r = harness(["check", "--suite", str(suite), "--baseline", base, "--out", out, "--no-progress"], tmp_path,
                memo, env={"FAULT_VALUE": "5.0", "HARNESS_CODE_VERSION": "v+src.b"})
    assert r.returncode == 1 and "regressed" in r.stdout, r.stdout + r.stderr
    recs = _strict_json(os.path.join(out, "results.json"))
    assert {x["code"] for x in recs} == {"v+src.b"}


def test_rows_and_report_name_their_code(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    out = str(tmp_path / "out")
    a = harness(["run", "--suite", str(suite), "--out", out, "--no-progress", "--no-figures"], tmp_path,
                env={"HARNESS_CODE_VERSION": "v+src.a"})
    assert a.returncode == 0 and "Code: every row computed by v+src.a." in a.stdout
    b = harness(["run", "--suite", str(suite), "--out", out, "--no-progress", "--no-figures"], tmp_path,
                env={"HARNESS_CODE_VERSION": "v+src.b"})
    assert b.returncode == 0 and "(16 new)" in b.stderr    # other code: new rows, not the old ones
    assert "Code: every row computed by v+src.b." in b.stdout
    assert "Code: every row computed by v+src.b." in open(os.path.join(out, "report.md")).read()
    r = harness(["report", out, "--no-figures"], tmp_path)
    assert r.returncode == 0 and "16 rows of other code left out" in r.stderr
    assert {x["code"] for x in _strict_json(os.path.join(out, "results.json"))} == {"v+src.b"}


# -- item 9 -------------------------------------------------------------------------------------------
def _one_line(r, rc=2):
    lines = r.stderr.strip().splitlines()
    return r.returncode == rc and len(lines) == 1 and "Traceback" not in r.stderr


def test_a_corrupted_store_is_one_line(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.sqlite").write_bytes(b"this is not a database" * 100)
    for args in (["run", "--suite", str(suite), "--out", str(out), "--no-progress"], ["report", str(out)]):
        r = harness(args, tmp_path)
        assert _one_line(r) and "results database" in r.stderr, r.stderr


def test_a_full_disk_is_a_store_error_and_loses_nothing(tmp_path):
    s = Store(tmp_path)
    cfgs = [{"kind": "fault", "i": i} for i in range(3)]
    s.add_tasks("t", cfgs)
    hs = [config_hash(c) for c in cfgs]
    s.claim(hs)
    s.finish(hs[0], {"centre_err_px": 1.0}, None, 0.1)
    pages = s.db.execute("PRAGMA page_count").fetchone()[0]
    s.db.execute(f"PRAGMA max_page_count={pages}")     # the disk is full now
    with pytest.raises(StoreError, match="database or disk is full"):
        s.finish(hs[1], {"blob": "x" * 200_000}, None, 0.1)
    s.close()
    recs = {r["hash"]: r for r in Store(tmp_path).records()}
    assert recs[hs[0]]["status"] == "ok" and recs[hs[0]]["centre_err_px"] == 1.0


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes read-only files")
def test_a_read_only_store_is_one_line(tmp_path):
    s = Store(tmp_path)
    s.close()
    os.chmod(tmp_path / "results.sqlite", 0o444)
    os.chmod(tmp_path, 0o555)
    try:
        with pytest.raises(StoreError):
            s = Store(tmp_path)
            s.add_tasks("t", [{"kind": "fault"}])
    finally:
        os.chmod(tmp_path, 0o755)


def test_report_into_an_unwritable_target_is_one_line(tmp_path):
    out = run_tiny(tmp_path)
    os.remove(os.path.join(out, "results.json"))
    os.mkdir(os.path.join(out, "results.json"))    # what cannot be replaced
    r = harness(["report", out, "--no-figures"], tmp_path)
    assert _one_line(r) and "cannot write the report" in r.stderr, r.stderr
    assert len(db_rows(out)) == 16


def test_a_cache_entry_that_does_not_load_is_recomputed(tmp_path, monkeypatch):
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(tmp_path))
    calls = []

    def produce():
        calls.append(1)
        return {"v": 1}
    assert tasks._json_cache("k", {"a": 1}, produce) == {"v": 1}
    (path,) = (tmp_path / "k").iterdir()
    path.write_text('{"v": ')                       # truncated (a full disk, a kill mid-write elsewhere)
    assert tasks._json_cache("k", {"a": 1}, produce) == {"v": 1} and len(calls) == 2
    assert json.loads(path.read_text()) == {"v": 1}  # replaced
    assert tasks._json_cache("k", {"a": 1}, produce) == {"v": 1} and len(calls) == 2


def test_a_failed_lens_recovery_is_not_cached(tmp_path, monkeypatch):
    """The correction task's recovered lens: a failure is computed again on the next try (--retry-failed),
    not replayed from the cache.  Render and scoring are stubbed: only the recovery path runs."""
    import numpy as np

    from core import lens as L
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(tmp_path))
    img = tmp_path / "img.png"
    tasks.save_png(str(img), np.zeros((8, 8, 3)))
    monkeypatch.setattr(tasks, "render", lambda cfg: {"image.png": str(img)})
    tries = []

    def recover(cfg, solver, noise, *a, **k):
        tries.append(1)
        if len(tries) == 1:
            raise RuntimeError("solver returned no lens")
        return (L.preset("equidistant", (64, 64), 185.0),)
    monkeypatch.setattr(tasks, "recover", recover)
    monkeypatch.setattr(tasks, "sweep_step", lambda case, *a, **k: [{"method": "ground_truth"},
                                                                    {"psnr": 30.0, "error": None}])
    cfg = {"kind": "correction", "scene": "room", "lens": "equidistant", "size": 64, "spp": 4, "seed": 0,
           "fov": 185.0, "lens_source": "paper", "view": "perspective", "view_fov": 90.0, "scale": 1.0,
           "method": "bilinear", "frames": 0, "motion_px": 0.1, "calib_noise_px": 0.1}
    m, err, _ = tasks.run_task(cfg)
    assert m is None and "solver returned no lens" in err
    m, err, _ = tasks.run_task(cfg)
    assert err is None and m["psnr"] == 30.0 and len(tries) == 2
    m, err, _ = tasks.run_task(cfg)
    assert err is None and len(tries) == 2            # a success is cached


def test_writers_do_not_share_a_temporary_name(tmp_path):
    (tmp_path / "results.json.tmp").mkdir()         # another writer's temporary file, by the old fixed name
    (tmp_path / "results.csv.tmp").mkdir()
    write_results([{"kind": "fault", "status": "ok", "v": 1.0}], tmp_path)
    assert _strict_json(tmp_path / "results.json") == [{"kind": "fault", "status": "ok", "v": 1.0}]


def test_a_second_suite_into_one_folder_is_refused(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    other = tmp_path / "other.toml"
    other.write_text(TINY.replace('name = "tiny"', 'name = "other"'))
    out = str(tmp_path / "out")
    assert harness(["run", "--suite", str(suite), "--out", out, "--no-progress", "--no-figures"],
                   tmp_path).returncode == 0
    before = open(os.path.join(out, "results.json")).read()
    r = harness(["run", "--suite", str(other), "--out", out, "--no-progress", "--no-figures"], tmp_path)
    assert _one_line(r) and "holds the results of suite tiny" in r.stderr, r.stderr
    assert open(os.path.join(out, "results.json")).read() == before


def _gone(pid):
    try:
        with open(f"/proc/{pid}/status") as fh:
            return any(line.startswith("State:") and "Z" in line for line in fh)
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="needs /proc")
def test_workers_exit_when_the_run_is_killed(tmp_path):
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY)
    pids = tmp_path / "pids"
    pids.mkdir()
    env = dict(os.environ, HARNESS_TASK_MODULES="tests.faults", HARNESS_CACHE_DIR=str(tmp_path / "cache"),
               HARNESS_FAULTS=json.dumps({"default": "pidfile"}), FAULT_PID_DIR=str(pids))
    p = subprocess.Popen([sys.executable, "-m", "harness", "run", "--suite", str(suite), "--out",
                          str(tmp_path / "out"), "--no-progress", "--jobs", "2"], cwd=ROOT, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while len(list(pids.glob("*.pid"))) < 2 and time.time() - t0 < 120:
        time.sleep(0.2)
    workers = [int(f.read_text()) for f in pids.glob("*.pid")]
    assert len(workers) == 2
    p.send_signal(signal.SIGKILL)
    p.wait()
    t0 = time.time()
    while not all(_gone(w) for w in workers) and time.time() - t0 < 10:
        time.sleep(0.2)
    alive = [w for w in workers if not _gone(w)]
    for w in alive:
        os.kill(w, signal.SIGKILL)
    assert not alive, "workers outlived their killed run"


@pytest.mark.parametrize("toml,msg", [
    ('[render]\nfov = "wide"\n', "[render] fov must be in [10, 360] (a number), got 'wide'"),
    ('[render]\nsize = 200000\n', "[render] size must be in [16, 8192] (an integer), got 200000"),
    ('[render]\nseed = 1.7\n', "[render] seed must be in [0, 2147483647] (an integer), got 1.7"),
    ('[calibration]\nholdout = "a lot"\n', "[calibration] holdout must be in [0, 0.9] (a number), got 'a lot'"),
    ('[calibration]\nnoise_px = [true]\n', "[calibration] noise_px must be in [0, 1000] (a number), got True"),
    ('[correction]\ncalib_noise_px = "x"\n', "[correction] calib_noise_px must be in [0, 1000] (a number), got 'x'"),
    ('[correction]\nfov = -90\n', "[correction] fov must be in (0, 360] (a number), got -90"),
    ('[[calibration]]\nlens_fov = -90\n', "[calibration] lens_fov must be in [10, 360] (a number), got -90"),
    ('[circle]\nscenes = [1]\n', "[circle] scenes: each entry must be a name (a string), got 1"),
    ('task_timeout = "long"\n', "task_timeout must be in [0, 604800] (a number), got 'long'"),
    ('calibration = 3\n', "[calibration] must be a table"),
])
def test_suite_values_are_validated_when_read(tmp_path, toml, msg):
    from core.errors import UsageError
    from harness.runner.suite import load_suite
    p = tmp_path / "s.toml"
    p.write_text('name = "s"\n' + toml)
    with pytest.raises(UsageError) as e:
        load_suite(str(p))
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_a_non_utf8_suite_is_one_line(tmp_path):
    p = tmp_path / "s.toml"
    p.write_bytes(b'name = "\xff\xfe"\n')
    r = harness(["run", "--suite", str(p), "--out", str(tmp_path / "o")], tmp_path)
    assert _one_line(r) and "not a UTF-8 text file" in r.stderr, r.stderr


def test_dask_isolates_a_crash_and_times_out_a_hang(tmp_path):
    pytest.importorskip("distributed")
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY.replace('["room", "darkroom", "corridor", "lines"]', '["room", "darkroom"]'))
    out = str(tmp_path / "out")
    rules = {"default": "ok", "rules": [
        {"match": {"scene": "room", "lens": "equidistant", "method": "tangent"}, "do": "exit"},
        {"match": {"scene": "room", "lens": "equidistant", "method": "robust"}, "do": "hang"}]}
    r = harness(["run", "--suite", str(suite), "--out", out, "--no-progress", "--no-figures", "--executor", "dask",
                 "--jobs", "2", "--task-timeout", "5"], tmp_path, rules)
    assert r.returncode == 1, r.stderr[-3000:]
    rows = db_rows(out)
    failed = {k: e for k, (s, e, _) in rows.items() if s == "failed"}
    assert set(failed) == {"room/equidistant/tangent", "room/equidistant/robust"}, failed
    # its neighbours, failed with it when its worker died, were run again alone and are ok
    assert "KilledWorker" in failed["room/equidistant/tangent"]
    assert failed["room/equidistant/tangent"].endswith("(also when run alone)")
    assert failed["room/equidistant/robust"].startswith("timeout: the task ran past its limit of 5 s")
    assert sum(s == "ok" for s, _, _ in rows.values()) == 6
