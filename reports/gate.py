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

The gate cannot be fooled by its inputs: :func:`load_baseline` refuses a
baseline without metrics, of another suite, with a direction other than
exactly ``lower`` / ``higher``, or with a value, tolerance or key that is
not what it should be (:class:`BaselineError`, one line); a current or
baseline value outside what its unit allows (:data:`VALID`: an angular
error of 0 or less, a PSNR of 1e308, an SSIM of 5) is ``impossible``, a
failure, never an improvement.
"""
from __future__ import annotations

import json
import math
import os
import secrets

import numpy as np

from core.errors import UsageError
from metrics.registry import METRICS, tracked

#: the values a gated metric can take, by unit (low, high, low included): anything else is impossible.
#: An angular error is never exactly 0 with noisy curves; PSNR of [0, 1] images against a render is at
#: least 0 and never infinite (1e308 is what an infinite PSNR is stored as; against the oracle resampler
#: it is possible: a method equal to the oracle); SSIM lies in [-1, 1]
VALID = {"arcmin": (0.0, 180.0 * 60.0, False), "px": (0.0, 1e6, True), "dB": (0.0, 200.0, True),
         "ssim": (-1.0, 1.0, True), "ratio": (0.0, 1e6, False)}
DIRECTIONS = ("lower", "higher")


class BaselineError(UsageError):
    """A baseline the gate cannot trust (one line on the command line)."""


def valid_range(metric: str):
    """``(low, high, low included)`` of a gated metric (None: not bounded)."""
    m = METRICS.get(metric)
    if m is None:
        return None
    if metric == "psnr_oracle":   # a method that equals the oracle resampler scores inf, stored as 1e308
        return (0.0, 1e308, True)
    if m.unit in VALID:
        return VALID[m.unit]
    if metric.startswith("ssim"):
        return VALID["ssim"]
    if metric.endswith("_ratio"):
        return VALID["ratio"]
    return None


def possible(metric: str, v) -> bool:
    """Whether ``v`` is a value ``metric`` can take (finite, inside :func:`valid_range`)."""
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        return False
    r = valid_range(metric)
    if r is None:
        return True
    lo, hi, lo_in = r
    return (v >= lo if lo_in else v > lo) and v <= hi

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
    """One row per tracked metric: key, metric, baseline, current, allowed, status
    (``ok``, ``improved``, ``regressed``, ``missing``, ``impossible``; a failed task adds a row)."""
    check_baseline(baseline)
    rows = []
    for m in baseline["metrics"]:
        cur = _value(records, m["key"], m["metric"])
        base = float(m["value"])
        allowed = max(float(m.get("tol_abs", 0.0)), float(m.get("tol_rel", 0.0)) * abs(base))
        if cur is None or (isinstance(cur, float) and math.isnan(cur)):
            status = "missing"
        elif not possible(m["metric"], cur):
            status = "impossible"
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
            if v is None or not possible(metric, v):
                continue
            seen.add(ident)
            metrics.append({"key": key, "metric": metric, "value": round(v, 6), "direction": direction,
                            "tol_abs": ta, "tol_rel": tr})
    return {"suite": suite, "metrics": metrics}


def check_baseline(b, suite: str | None = None, where: str = "baseline"):
    """Raise :class:`BaselineError` unless ``b`` is a baseline the gate can trust (of ``suite`` if given)."""
    if not isinstance(b, dict):
        raise BaselineError(f"{where}: not a baseline (a JSON object with suite and metrics)")
    ms = b.get("metrics")
    if not isinstance(ms, list) or not ms:
        raise BaselineError(f"{where}: no tracked metrics (an empty baseline passes everything); "
                            f"make one with --update-baseline")
    if suite is not None and b.get("suite") != suite:
        raise BaselineError(f"{where}: a baseline of suite {b.get('suite')!r}, not of {suite!r}")
    for i, m in enumerate(ms):
        at = f"{where}: metric {i + 1}"
        if not isinstance(m, dict) or not isinstance(m.get("key"), dict) or not isinstance(m.get("metric"), str):
            raise BaselineError(f"{at}: needs a key (object) and a metric (name)")
        at += f" ({m['metric']})"
        if m.get("direction") not in DIRECTIONS:
            raise BaselineError(f"{at}: direction must be exactly 'lower' or 'higher', got {m.get('direction')!r}")
        reg = METRICS.get(m["metric"])
        if reg is not None and reg.better in DIRECTIONS and reg.better != m["direction"]:
            raise BaselineError(f"{at}: direction {m['direction']!r}, but {m['metric']} is {reg.better} is better")
        for k in ("value", "tol_abs", "tol_rel"):
            v = m.get(k, 0.0 if k != "value" else None)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise BaselineError(f"{at}: {k} must be a finite number, got {v!r}")
            if k != "value" and v < 0:
                raise BaselineError(f"{at}: {k} must be >= 0, got {v!r}")
        if not possible(m["metric"], m["value"]):
            raise BaselineError(f"{at}: value {m['value']!r} is impossible for {m['metric']}")
    return b


def load_baseline(path, suite: str | None = None) -> dict:
    """Read and check a baseline (:func:`check_baseline`); any problem is one :class:`BaselineError` line."""
    try:
        with open(path, encoding="utf-8") as fh:
            b = json.load(fh)
    except OSError as e:
        raise BaselineError(f"{path}: cannot read baseline: {e.strerror}") from None
    except ValueError as e:
        raise BaselineError(f"{path}: not valid JSON: {e}") from None
    return check_baseline(b, suite, str(path))


def save_baseline(baseline, path):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = f"{path}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    with open(tmp, "w") as fh:
        json.dump(baseline, fh, indent=1)
        fh.write("\n")
    os.replace(tmp, path)
