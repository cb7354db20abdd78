"""The accuracy-regression gate behind ``python -m harness check``.

A baseline (``reports/baseline/<suite>.json``) lists tracked metrics::

    {"suite": "ci", "metrics": [
      {"key": {"kind": "calibration", "lens": "equisolid", "solver": "paper+manhattan", ...},
       "metric": "mean_arcmin", "value": 0.61, "direction": "lower",
       "tol_abs": 0.2, "tol_rel": 0.25}, ...]}

A metric regresses when it is worse than ``value`` (by ``direction``) by
more than ``max(tol_abs, tol_rel * |value|)``, or when no finished task
matches its key.  Any failed task of the suite is a regression too.
Which metrics are tracked (``GATED``), their direction and tolerances
(``Metric.better``, ``tol_abs``, ``tol_rel``) come from
:mod:`metrics.registry`.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from metrics.registry import tracked

KEY_FIELDS = {
    "calibration": ["kind", "scene", "lens", "lines", "noise_px", "solver"],
    "circle": ["kind", "scene", "lens", "method"],
    "correction": ["kind", "scene", "lens", "lens_source", "view", "scale", "method"],
}


def _matches(rec, key):
    return all(rec.get(k) == v for k, v in key.items())


def _value(records, key, metric):
    vals = [r[metric] for r in records if r.get("status") == "ok" and _matches(r, key)
            and isinstance(r.get(metric), (int, float)) and not isinstance(r.get(metric), bool)]
    return float(np.mean(vals)) if vals else None


def compare(records, baseline: dict) -> list[dict]:
    """One row per tracked metric: key, metric, baseline, current, allowed, status."""
    rows = []
    for m in baseline.get("metrics", []):
        cur = _value(records, m["key"], m["metric"])
        base = float(m["value"])
        allowed = max(float(m.get("tol_abs", 0.0)), float(m.get("tol_rel", 0.0)) * abs(base))
        if cur is None or not math.isfinite(cur):
            status = "missing"
        elif m["direction"] == "lower":
            status = "regressed" if cur > base + allowed else ("improved" if cur < base - allowed else "ok")
        else:
            status = "regressed" if cur < base - allowed else ("improved" if cur > base + allowed else "ok")
        rows.append({"what": " ".join(f"{v}" for k, v in m["key"].items() if k != "kind"),
                     "kind": m["key"].get("kind"), "metric": m["metric"], "direction": m["direction"],
                     "baseline": base, "current": cur, "allowed": allowed, "status": status})
    for r in records:
        if r.get("status") == "failed":
            rows.append({"what": r.get("hash"), "kind": r.get("kind"), "metric": "task", "direction": "",
                         "baseline": None, "current": None, "allowed": None,
                         "status": f"failed: {r.get('error')}"})
    return rows


def make_baseline(records, suite: str) -> dict:
    """A baseline from the current records (every tracked metric of every finished task group)."""
    metrics = []
    seen = set()
    for r in records:
        if r.get("status") != "ok":
            continue
        kind = r["kind"]
        key = {k: r.get(k) for k in KEY_FIELDS.get(kind, ["kind"])}
        for metric, (direction, ta, tr) in tracked(kind).items():
            ident = (json.dumps(key, sort_keys=True), metric)
            if ident in seen:
                continue
            v = _value(records, key, metric)
            if v is None or not math.isfinite(v):
                continue
            seen.add(ident)
            metrics.append({"key": key, "metric": metric, "value": round(v, 6), "direction": direction,
                            "tol_abs": ta, "tol_rel": tr})
    return {"suite": suite, "metrics": metrics}


def load_baseline(path) -> dict:
    with open(path) as fh:
        return json.load(fh)


def save_baseline(baseline, path):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(baseline, fh, indent=1)
        fh.write("\n")
    os.replace(tmp, path)
