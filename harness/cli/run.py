"""``python -m harness run | report | check``."""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import time

from core.errors import UsageError
from harness.runner import codeversion, executors
from harness.runner.store import Store, config_hash
from harness.runner.suite import builtin_suites, expand, load_suite
from reports import gate, tables
from reports.report import summary_text, write_report, write_results

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BASELINE_DIR = os.path.join(ROOT, "reports", "baseline")


def register(sub):
    p = sub.add_parser(
        "run", help="run a suite: render, recover, correct, measure, report",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run every task of a suite (scenes x ground-truth lenses x noise x solvers x views x "
                    "scales x methods), store each result in OUT/results.sqlite as it finishes, then write "
                    "OUT/report.md, OUT/index.html, OUT/results.csv and OUT/results.json and print a summary.\n"
                    "A rerun skips finished tasks; a killed run resumes where it stopped.",
        epilog="examples:\n  python -m harness run                       # the default suite into out/default\n"
               "  python -m harness run --suite ci --jobs 2\n"
               "  python -m harness run --suite my.toml --executor dask --scheduler tcp://host:8786")
    p.add_argument("--suite", default="default",
                   help=f"built-in suite name ({', '.join(builtin_suites())}) or a TOML path (default: default)")
    p.add_argument("--out", help="output directory (default: out/<suite name>)")
    p.add_argument("--jobs", type=int, default=1, help="parallel worker processes (default 1)")
    p.add_argument("--executor", default="local", choices=None, help="local (process pool, default) or dask")
    p.add_argument("--scheduler", help="Dask scheduler address (default: a LocalCluster on this machine)")
    p.add_argument("--retry-failed", action="store_true", help="run failed tasks again")
    p.add_argument("--task-timeout", type=float, metavar="S",
                   help=f"seconds a task may run before it is stopped and recorded as failed (default: the "
                        f"suite's task_timeout, else {executors.DEFAULT_TIMEOUT_S:g}; 0: no limit)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="tables only (faster report)")
    p.set_defaults(func=cmd_run)

    r = sub.add_parser("report", help="regenerate the report of a run from its results store",
                       description="Rebuild report.md, index.html, results.csv/json of DIR from DIR/results.sqlite; "
                                   "--compare DIR2 adds the deltas DIR - DIR2 to every table.")
    r.add_argument("dir")
    r.add_argument("--compare", metavar="DIR2")
    r.add_argument("--no-figures", action="store_true")
    r.set_defaults(func=cmd_report)

    c = sub.add_parser(
        "check", help="CI accuracy-regression gate: run a suite, compare with the committed baseline",
        description="Run the suite (default: ci) into --out, compare every tracked metric with the baseline "
                    "(default reports/baseline/<suite>.json; each metric with its direction and tolerance), "
                    "print the table, and exit 1 on any regression, missing metric or failed task. "
                    "--update-baseline writes the current values as the new baseline instead.")
    c.add_argument("--suite", default="ci", help=f"built-in suite ({', '.join(builtin_suites())}) or a TOML path")
    c.add_argument("--baseline", help="baseline JSON (default reports/baseline/<suite>.json)")
    c.add_argument("--update-baseline", action="store_true")
    c.add_argument("--out", help="output directory (default out/check-<suite>): a new or empty folder, or one "
                                 "a previous check wrote (it holds the marker file .harness-check); what that "
                                 "check wrote is replaced, its render-cache kept")
    c.add_argument("--jobs", type=int, default=1)
    c.add_argument("--task-timeout", type=float, metavar="S", help="per-task time limit (as for run)")
    c.add_argument("--no-progress", action="store_true")
    c.set_defaults(func=cmd_check)


#: written by ``check`` into its output folder: only a folder holding it is emptied by the next check
CHECK_MARKER = ".harness-check"
#: what a check writes into its folder (and so may remove); the render cache is kept
CHECK_OUTPUTS = ("results.sqlite", "results.sqlite-wal", "results.sqlite-shm", "results.sqlite-journal",
                 "results.json", "results.csv", "report.md", "index.html", "cache", "artifacts", "figures")


def _prepare_check_out(path):
    """Make ``path`` ready for a fresh check: create it, or empty what a previous check wrote there.

    Only :data:`CHECK_OUTPUTS` are removed, and only from a folder that holds :data:`CHECK_MARKER` or
    nothing but what a check writes (a check folder of an older version); anything else is refused
    (``--out .`` in a repository must not empty it)."""
    known = set(CHECK_OUTPUTS) | {CHECK_MARKER, "render-cache"}
    if (os.path.isdir(path) and not os.path.isfile(os.path.join(path, CHECK_MARKER))
            and set(os.listdir(path)) - known):
        raise UsageError(f"--out {path}: not a folder a check wrote (no {CHECK_MARKER} in it) and not empty; "
                         f"refusing to clear it: give a new or empty folder")
    _prepare_out(path)
    for name in CHECK_OUTPUTS:
        p = os.path.join(path, name)
        try:
            if os.path.isdir(p) and not os.path.islink(p):
                shutil.rmtree(p)
            elif os.path.lexists(p):
                os.remove(p)
        except OSError as e:
            raise UsageError(f"--out {path}: cannot remove {name}: {e.strerror}") from None
    with open(os.path.join(path, CHECK_MARKER), "w") as fh:
        fh.write("written by python -m harness check: the next check replaces what it wrote here\n")


def _prepare_out(path):
    try:
        os.makedirs(path, exist_ok=True)
        probe = os.path.join(path, f".write-test-{os.getpid()}")
        with open(probe, "w") as fh:
            fh.write("x")
        os.remove(probe)
    except OSError as e:
        raise UsageError(f"output directory {path} is not writable: {e.strerror}") from None


def _timeout(arg, suite):
    """The per-task time limit: ``--task-timeout``, else the suite's ``task_timeout``, else the default."""
    t = arg if arg is not None else suite.get("task_timeout", executors.DEFAULT_TIMEOUT_S)
    if not isinstance(t, (int, float)) or isinstance(t, bool) or not (t >= 0) or t == float("inf"):
        raise UsageError(f"--task-timeout must be a number of seconds >= 0 (0: no limit), got {t!r}")
    return None if t == 0 else float(t)


def _run_suite(suite_arg, out, jobs, executor="local", scheduler=None, progress=True, retry_failed=False,
               task_timeout=None, suite=None):
    if jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {jobs}")
    if executor not in ("local", "dask"):
        raise UsageError(f"unknown executor {executor!r}; valid: local, dask")
    suite = suite or load_suite(suite_arg)
    timeout = _timeout(task_timeout, suite)
    out = out or os.path.join("out", suite["name"])
    _prepare_out(out)
    os.environ["HARNESS_OUT_DIR"] = os.path.abspath(out)   # where tasks keep images for the report
    cfgs = expand(suite)
    if not cfgs:
        raise UsageError(f"suite {suite['name']} has no tasks")
    cache = os.environ.get("HARNESS_CACHE_DIR") or os.path.join(out, "cache")
    # rows and task memos are keyed by the code that computes them; every worker gets the same version
    code = codeversion.code_version()
    os.environ[codeversion.ENV] = code
    for c in cfgs:
        c["suite"] = suite["name"]
        c["code"] = code
    store = Store(out)
    try:
        others = [s for s in store.suites() if s != suite["name"]]
        if others:
            raise UsageError(f"{out} holds the results of suite {', '.join(others)}; run suite {suite['name']} "
                             f"into another folder (--out)")
        run_id = f"{time.time():.6f}"
        store.log_run(run_id, suite["name"], sys.argv, code=codeversion.describe())
        configs = {config_hash(c): c for c in cfgs}
        new = store.add_tasks(suite["name"], list(configs.values()))
        t0 = time.time()
        print(f"suite {suite['name']}: {len(configs)} tasks ({new} new) -> {out}; code {codeversion.describe()}",
              file=sys.stderr)
        counts = executors.run(store, configs, jobs=jobs, executor=executor, scheduler=scheduler,
                               progress=progress, retry_failed=retry_failed, cache_dir=cache, timeout=timeout)
        store.log_run(run_id, suite["name"], sys.argv, finished=time.time())
        wall = time.time() - t0
        recs = [r for r in store.records() if r["hash"] in configs]
    finally:
        store.close()
    return suite, out, recs, counts, wall


def _write(fn, *args, **kw):
    """A report writer, an unwritable target one line (nothing in the store is touched)."""
    try:
        return fn(*args, **kw)
    except OSError as e:
        raise UsageError(f"cannot write the report: {e.strerror or e}: {e.filename or ''}".rstrip(": ")) from None


def _unfinished(recs) -> int:
    """Tasks neither ok nor failed (not run): their count, said on stderr."""
    n = sum(r["status"] not in ("ok", "failed") for r in recs)
    if n:
        print(f"{n} task(s) not run (still pending or held by a run that stopped)", file=sys.stderr)
    return n


def cmd_run(args):
    suite, out, recs, counts, wall = _run_suite(args.suite, args.out, args.jobs, args.executor, args.scheduler,
                                                not args.no_progress, args.retry_failed, args.task_timeout)
    paths = _write(write_report, recs, out, figures=not args.no_figures, title=f"Suite {suite['name']}")
    print(summary_text(recs))
    print(f"\nran {counts['ok'] + counts['failed']} tasks in {wall:.1f} s ({counts['skipped']} already done, "
          f"{counts['elsewhere']} done by another run); report: {paths['md']}, {paths['html']}")
    failed = sum(r["status"] == "failed" for r in recs)
    if failed:
        print(f"{failed} task(s) failed (see the Failures table)", file=sys.stderr)
    return 1 if failed or _unfinished(recs) else 0


def cmd_report(args):
    def load(d):
        if not os.path.isfile(os.path.join(d, Store.FILENAME)):
            raise UsageError(f"{d}: no {Store.FILENAME} (not a run directory)")
        s = Store(d)
        try:
            recs, code = s.records(), s.last_code()
        finally:
            s.close()
        # the rows of the latest run's code (a store may keep rows of older code beside them)
        key = code.split(" ")[0] if code else None
        mine = [r for r in recs if r.get("code") == key] if key else recs
        if key and len(mine) < len(recs):
            print(f"{d}: reporting the {len(mine)} rows of code {code}; {len(recs) - len(mine)} rows of "
                  f"other code left out", file=sys.stderr)
        return mine or recs

    recs = load(args.dir)
    other = load(args.compare) if args.compare else None
    paths = _write(write_report, recs, args.dir, figures=not args.no_figures, compare=other,
                   compare_label=args.compare)
    print(summary_text(recs, compare=other, compare_label=args.compare))
    print(f"\nreport: {paths['md']}, {paths['html']}")
    return 0


def cmd_check(args):
    suite = load_suite(args.suite)   # an unknown suite is said first, whatever the baseline
    baseline_path = args.baseline or os.path.join(BASELINE_DIR, f"{suite['name']}.json")
    baseline = None
    if not args.update_baseline:
        if not os.path.isfile(baseline_path):
            raise UsageError(f"no baseline at {baseline_path}; create one with --update-baseline")
        baseline = gate.load_baseline(baseline_path, suite["name"])   # a bad baseline fails before the run
    out = args.out or os.path.join("out", f"check-{suite['name']}")
    # the gate measures the code as it is now: a fresh store every time; task memos are keyed by the
    # code version, renders by everything that determines the image
    _prepare_check_out(out)
    os.environ.setdefault("HARNESS_RENDER_CACHE", os.path.join(out, "render-cache"))
    suite, out, recs, counts, wall = _run_suite(args.suite, out, args.jobs, progress=not args.no_progress,
                                                task_timeout=args.task_timeout, suite=suite)
    _write(write_results, recs, out)
    if args.update_baseline:
        failed = [r for r in recs if r["status"] == "failed"]
        if failed:
            raise UsageError(f"{len(failed)} task(s) failed; not writing a baseline ({failed[0].get('error')})")
        b = gate.make_baseline(recs, suite["name"])
        gate.save_baseline(b, baseline_path)
        print(f"wrote {len(b['metrics'])} tracked metrics to {baseline_path}")
        return 0
    rows = gate.compare(recs, baseline)
    bad = [r for r in rows if r["status"] not in ("ok", "improved")]
    cols = ["kind", "what", "metric", "direction", "baseline", "current", "allowed", "status"]
    print(tables.text(bad if bad else rows, cols))
    print(f"\ngate: {len(rows) - len(bad)}/{len(rows)} tracked metrics within tolerance "
          f"({sum(r['status'] == 'improved' for r in rows)} improved); suite ran in {wall:.1f} s")
    if bad:
        print(f"REGRESSION: {len(bad)} metric(s) regressed, impossible, missing or failed", file=sys.stderr)
        return 1
    if _unfinished(recs):
        return 1
    return 0
