"""The results store and the regression gate, on synthetic records."""
import json
import os
import subprocess
import sys

from harness.runner.store import Store, config_hash
from reports import gate


def _cfgs(n):
    return [{"kind": "circle", "scene": "room", "i": i} for i in range(n)]


def test_claim_finish_resume(tmp_path):
    s = Store(tmp_path)
    cfgs = _cfgs(5)
    assert s.add_tasks("t", cfgs) == 5
    assert s.add_tasks("t", cfgs) == 0  # idempotent
    hs = [config_hash(c) for c in cfgs]
    got = s.claim(hs)
    assert got == hs or sorted(got) == sorted(hs)
    assert s.claim(hs) == []  # all running, owned by this (live) process
    s.finish(hs[0], {"centre_err_px": 0.5}, None, 1.0)
    s.finish(hs[1], None, "ValueError: boom", 0.1)
    s.close()
    s2 = Store(tmp_path)  # reopen: finished results persist
    recs = {r["hash"]: r for r in s2.records()}
    assert recs[hs[0]]["status"] == "ok" and recs[hs[0]]["centre_err_px"] == 0.5
    assert recs[hs[1]]["status"] == "failed" and "boom" in recs[hs[1]]["error"]
    assert s2.count("running") == 3


def test_orphaned_running_tasks_are_retaken(tmp_path):
    s = Store(tmp_path)
    cfgs = _cfgs(3)
    s.add_tasks("t", cfgs)
    hs = [config_hash(c) for c in cfgs]
    # a process that claimed them and died (kill -9): its pid no longer exists
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    dead = f"{s.owner.rpartition(':')[0]}:{p.pid}"
    s.db.execute("UPDATE tasks SET status='running', owner=?", (dead,))
    assert sorted(s.claim(hs)) == sorted(hs)


def test_two_stores_never_share_a_task(tmp_path):
    a, b = Store(tmp_path), Store(tmp_path)
    b.owner = a.owner.rpartition(":")[0] + f":{os.getppid()}"  # another live process
    cfgs = _cfgs(10)
    a.add_tasks("t", cfgs)
    hs = [config_hash(c) for c in cfgs]
    ga = a.claim(hs[:6])
    gb = b.claim(hs)
    assert set(ga).isdisjoint(gb) and len(ga) + len(gb) == 10


def _rec(**kw):
    base = {"kind": "calibration", "scene": "room", "lens": "equisolid", "lines": "oracle", "noise_px": 0.1,
            "solver": "paper+manhattan", "status": "ok", "hash": "h"}
    base.update(kw)
    return base


def test_gate_flags_a_worsened_metric():
    recs = [_rec(mean_arcmin=0.6, p95_arcmin=1.2, centre_err_px=0.0)]
    b = gate.make_baseline(recs, "ci")
    assert {m["metric"] for m in b["metrics"]} == {"mean_arcmin", "p95_arcmin", "centre_err_px"}
    assert all(r["status"] == "ok" for r in gate.compare(recs, b))
    # tolerance for mean_arcmin: max(0.25, 0.3 * 0.6) = 0.25 -> 0.84 passes, 0.86 regresses
    assert {r["metric"]: r["status"] for r in gate.compare([_rec(mean_arcmin=0.84, p95_arcmin=1.2, centre_err_px=0.0)], b)}["mean_arcmin"] == "ok"
    rows = {r["metric"]: r["status"] for r in gate.compare([_rec(mean_arcmin=0.86, p95_arcmin=1.2, centre_err_px=0.0)], b)}
    assert rows["mean_arcmin"] == "regressed"
    # a higher-is-better metric
    crec = {"kind": "correction", "scene": "room", "lens": "equisolid", "lens_source": "true", "view": "perspective",
            "scale": 1.0, "method": "bilinear", "status": "ok", "psnr": 30.0, "hash": "c"}
    cb = gate.make_baseline([crec], "ci")
    worse = dict(crec, psnr=29.4)
    assert {r["metric"]: r["status"] for r in gate.compare([worse], cb)}["psnr"] == "regressed"
    assert {r["metric"]: r["status"] for r in gate.compare([dict(crec, psnr=29.6)], cb)}["psnr"] == "ok"


def test_gate_missing_and_failed():
    b = gate.make_baseline([_rec(mean_arcmin=0.6)], "ci")
    rows = gate.compare([], b)
    assert rows and all(r["status"] == "missing" for r in rows)
    rows = gate.compare([_rec(mean_arcmin=0.6), _rec(status="failed", error="boom", hash="x")], b)
    assert any(r["status"].startswith("failed") for r in rows)


def test_baseline_round_trip(tmp_path):
    b = gate.make_baseline([_rec(mean_arcmin=0.6)], "ci")
    p = tmp_path / "b" / "ci.json"
    gate.save_baseline(b, str(p))
    assert gate.load_baseline(str(p)) == json.loads(p.read_text())


def test_the_longest_tasks_start_first_else_suite_order():
    from harness.runner.executors import task_weight
    group = {"kind": "real", "group": True, "photos": ["a"] * 11}
    assert task_weight(group) == 121
    assert task_weight({"kind": "real", "group": False, "photos": ["a"]}) == 1
    assert task_weight({"kind": "calibration"}) == 1
    cfgs = {"a": {"kind": "calibration"}, "b": {**group, "photos": ["a"] * 3}, "c": {"kind": "circle"}, "d": group}
    assert sorted(cfgs, key=lambda h: -task_weight(cfgs[h])) == ["d", "b", "a", "c"]
