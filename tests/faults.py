"""Test-only task kinds that fail on purpose: crashes, hangs, NaNs, SystemExit.

Loaded in every process of a run by ``HARNESS_TASK_MODULES=tests.faults``
(:func:`harness.runner.tasks.kinds`), so the worker processes see them too:

* kind ``fault``: ``{"kind": "fault", "i": N, "do": ACTION}``, no render;
* kind ``circle`` replaced: a suite's circle tasks do what ``$HARNESS_FAULTS``
  (JSON ``{"default": ACTION, "rules": [{"match": {key: value}, "do": ACTION}]}``)
  says for them, the first matching rule first.

ACTION: ``ok`` (``{"centre_err_px": i or 0.5, "radius_err_px": 0.25}``, no
render), ``real`` (the real circle task), ``exit`` (``os._exit(7)``, as a
segfault or the OOM killer ends a process), ``hang`` (sleeps an hour),
``nan`` (``centre_err_px`` NaN), ``raise``, ``systemexit`` (``SystemExit(3)``),
``sleep:S`` (S seconds, then ok), ``memo`` (``centre_err_px`` =
``$FAULT_VALUE`` through the task memo, as a task's expensive step is), and
``pidfile`` (writes its pid to ``$FAULT_PID_DIR/<pid>.pid``, then hangs).
"""
import json
import os
import time

from harness.runner import tasks


def act(do, cfg):
    i = cfg.get("i", 0)
    if do == "exit":
        os._exit(7)
    if do == "hang":
        time.sleep(3600)
    if do == "raise":
        raise RuntimeError(f"injected failure {i}")
    if do == "systemexit":
        raise SystemExit(3)
    if do == "nan":
        return {"centre_err_px": float("nan"), "radius_err_px": 0.25}
    if do.startswith("sleep:"):
        time.sleep(float(do.split(":", 1)[1]))
    if do == "memo":
        return tasks._json_cache("fault", {k: v for k, v in cfg.items() if k != "code"}, lambda: {"centre_err_px": float(os.environ["FAULT_VALUE"]),
                                                             "radius_err_px": 0.25})
    if do == "pidfile":
        p = os.path.join(os.environ["FAULT_PID_DIR"], f"{os.getpid()}.pid")
        with open(p + ".tmp", "w") as fh:
            fh.write(str(os.getpid()))
        os.replace(p + ".tmp", p)
        time.sleep(3600)
    if do == "real":
        return tasks.task_circle(cfg)
    return {"centre_err_px": float(i) if i else 0.5, "radius_err_px": 0.25, "pid": os.getpid()}


def task_fault(cfg):
    return act(cfg.get("do", "ok"), cfg)


def task_circle(cfg):
    spec = json.loads(os.environ.get("HARNESS_FAULTS") or "{}")
    for rule in spec.get("rules", []):
        if all(cfg.get(k) == v for k, v in rule["match"].items()):
            return act(rule["do"], cfg)
    return act(spec.get("default", "real"), cfg)


KINDS = {"fault": task_fault, "circle": task_circle}
