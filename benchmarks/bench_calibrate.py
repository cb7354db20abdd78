"""``harness calibrate`` end to end, this tree against another commit's, side by side, with a profile.

    python benchmarks/bench_calibrate.py [--base /tmp/base] [--cases back1,urban3,render] [--threads 2]

Each case runs the command line (``python -m harness calibrate IMAGES --out DIR``, its defaults:
``auto``, corrected images written) in a fresh process of each tree under :mod:`cProfile` (``--jobs 1``
where the tree has it: the profile sees one process), then once more as a user runs it (no profiler, the
tree's own defaults: ``--jobs`` the machine's cores):

* ``back1``: the real urban photo imgBack1 (748 x 480; ``../shared/data/real/urban_back``),
* ``urban3``: three urban photos as one group (imgBack1, 5, 9: the held-out folds),
* ``render``: a 1024^2 ``room`` render (equisolid preset, 185 deg, spp 16, from the render cache).

The base is another checkout of the project (``git worktree add /tmp/base COMMIT``): the old code is
reached as a git ref, never kept in this tree.  Printed per case: the wall time of each tree and their
ratio, the stages' cumulative time under the profiler (circle, extraction, boards, each family's fit, its parts: finite
differences, the optimiser's linear algebra, board poses, the structure and release rounds, the
observability probes, the held-out folds, writing) and the lens each found (its distance to the
other's, px over the image circle).  Cases whose input is absent are skipped with a line.  Threads:
``OMP_NUM_THREADS`` etc. are set to ``--threads`` in the children.  The machine may be shared: the
load average is printed, and the CPU time of each run (all threads) beside its wall time: on a
loaded machine the CPU time is the fairer measure.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
REAL = HERE.parent.parent / "shared" / "data" / "real" / "urban_back"
REAL = REAL if REAL.is_dir() else Path("/work/shared/data/real/urban_back")

#: stage -> the functions (``file suffix:function name``) whose cumulative time it is
STAGES = [
    ("circle", ["solvers/circle.py:image_circle", "solvers/pipeline.py:find_circle"]),
    ("extraction", ["solvers/extract/pipeline.py:extract_curves"]),
    ("board detection", ["solvers/grid.py:detect_boards"]),
    ("fits (fit_curves)", ["solvers/fit.py:fit_curves"]),
    ("  least_squares", ["scipy/optimize/_lsq/least_squares.py:least_squares"]),
    ("  finite-diff Jacobian", ["scipy/optimize/_numdiff.py:approx_derivative"]),
    ("  exact Jacobian", ["solvers/fit.py:fun_jac"]),
    ("    ray tangents", ["solvers/jacobian.py:ray_tangents"]),
    ("  optimiser SVD", ["scipy/linalg/_decomp_svd.py:svd"]),
    ("  board poses", ["solvers/grid.py:fit_pose"]),
    ("  release test", ["solvers/fit.py:release_pairs"]),
    ("observability probes", ["solvers/observability.py:valley_probe", "solvers/observability.py:observability"]),
    ("  floor member fits", ["solvers/floor.py:fit_member"]),
    ("held-out objective", ["solvers/selection.py:heldout_objective"]),
    ("writing (corrected, json)", ["harness/cli/calibrate.py:write_corrected", "cv2.imwrite", "json/__init__.py:dump"]),
]

CHILD = r"""
import cProfile, json, os, pstats, sys, time
tree, out, prof = sys.argv[1], sys.argv[2], sys.argv[3]
imgs = sys.argv[4:]
sys.path.insert(0, tree)
import solvers.fit as F
fam_t = []
_orig = F.fit_curves
def timed(curves, family="paper_poly", **kw):
    t = time.perf_counter()
    try:
        return _orig(curves, family, **kw)
    finally:
        fam_t.append([family if isinstance(family, str) else family.__name__, time.perf_counter() - t])
F.fit_curves = timed
from harness.cli import main
for mod in list(sys.modules.values()):  # every module that imported fit_curves by name
    if getattr(mod, "fit_curves", None) is _orig:
        mod.fit_curves = timed
pr = cProfile.Profile()
t, c = time.perf_counter(), time.process_time()
pr.enable()
rc = main(["calibrate", *imgs, "--out", out, *json.loads(os.environ.get("BENCH_EXTRA", "[]"))])
pr.disable()
wall, cpu = time.perf_counter() - t, time.process_time() - c
pr.dump_stats(prof)
st = pstats.Stats(prof).stats
cum = {}
for (f, line, name), (cc, nc, tt, ct, callers) in st.items():
    key = f.replace(chr(92), "/") + ":" + name
    cum[key] = cum.get(key, 0.0) + ct
json.dump({"rc": rc, "wall": wall, "cpu": cpu, "cum": cum, "families": fam_t}, open(prof + ".json", "w"))
"""


def _render_1024():
    sys.path.insert(0, str(HERE))
    from core import lens as L
    from scenes.render import render_fisheye
    r = render_fisheye("room", L.preset("equisolid", (1024, 1024)), spp=16, seed=0)
    return r["image.png"]


def _cases(names):
    out = {}
    if "back1" in names or "urban3" in names:
        if not (REAL / "imgBack1.jpg").exists():
            print(f"(skipped back1, urban3: {REAL} absent)")
        else:
            if "back1" in names:
                out["back1"] = [str(REAL / "imgBack1.jpg")]
            if "urban3" in names:
                out["urban3"] = [str(REAL / f"imgBack{k}.jpg") for k in (1, 5, 9)]
    if "render" in names:
        try:
            out["render"] = [_render_1024()]
        except Exception as e:  # the renderer is optional
            print(f"(skipped render: {e})")
    return out


def _supports_jobs(tree):
    return "--jobs" in (Path(tree) / "harness" / "cli" / "calibrate.py").read_text()


def _plain(tree, imgs, tmp, tag):
    """Wall seconds of the command as a user runs it (no profiler; its own defaults, ``--jobs`` included)."""
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    env["PYTHONPATH"] = str(tree)
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "harness", "calibrate", *imgs, "--out", str(Path(tmp) / f"{tag}_plain"),
                        "--no-progress"], cwd=str(tree), env=env, capture_output=True, text=True)
    return time.perf_counter() - t, p.returncode


def _run(tree, imgs, tmp, tag, threads):
    env = dict(os.environ, PYTHONPATH=str(tree))
    env["BENCH_EXTRA"] = json.dumps(["--jobs", "1"] if _supports_jobs(tree) else [])  # the profile sees one process
    for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env[k] = str(threads)
    prof = str(Path(tmp) / f"{tag}.prof")
    out = str(Path(tmp) / f"{tag}_out")
    p = subprocess.run([sys.executable, "-c", CHILD, str(tree), out, prof, *imgs], cwd=str(tree), env=env,
                       capture_output=True, text=True)
    if not Path(prof + ".json").exists():
        raise RuntimeError(f"{tag}: {p.stderr.strip().splitlines()[-1:] or p.returncode}")
    r = json.load(open(prof + ".json"))
    r["model"] = str(Path(out) / "model.json")
    try:
        d = json.load(open(Path(out) / "diagnostics.json"))
        sel = (d.get("fit") or {}).get("selection") or {}
        r["result"] = {"chosen": (d.get("fit") or {}).get("chosen_solver"),
                       "residual_arcmin": (d.get("fit") or {}).get("residual_rms_arcmin"),
                       "2sigma_px": (d.get("observability") or {}).get("uncertainty_px_2sigma"),
                       "flags": len(d.get("flags") or []),
                       "heldout": [round(c["heldout"], 3) for c in sel.get("candidates", []) if "heldout" in c]}
    except (OSError, ValueError, KeyError, TypeError):
        r["result"] = None
    r["stderr_tail"] = p.stderr.strip().splitlines()[-2:]
    return r


def _stage(cum, keys):
    return sum(v for k, v in cum.items() if any(k.endswith(s) for s in keys))


def _lens_gap(a, b):
    """Largest distance (px) between the two lenses' pixels of the same rays, inside the smaller circle."""
    sys.path.insert(0, str(HERE))
    import numpy as np

    from core import lens as L
    la, lb = L.load(a), L.load(b)
    cx, cy, R = la.image_circle()
    rr, aa = np.meshgrid(np.linspace(0, 0.97 * R, 24), np.linspace(0, 2 * np.pi, 48, endpoint=False))
    px = np.column_stack([cx + (rr * np.cos(aa)).ravel(), cy + (rr * np.sin(aa)).ravel()])
    d, ok = la.unproject(px)
    q, ok2 = lb.project(d[ok])
    e = np.hypot(*(q[ok2] - px[ok][ok2]).T)
    return float(np.mean(e)), float(np.max(e))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default=None, help="the other checkout (a git worktree of today's commit)")
    ap.add_argument("--cases", default="back1,render,urban3")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    cases = _cases(args.cases.split(","))
    trees = [("new", HERE)] + ([("base", Path(args.base).resolve())] if args.base else [])
    print(f"bench_calibrate: load average {os.getloadavg()[0]:.1f}, {args.threads} threads; trees: "
          + ", ".join(f"{t}={p}" for t, p in trees))
    with tempfile.TemporaryDirectory() as tmp:
        for case, imgs in cases.items():
            res = {}
            for tag, tree in trees:
                t = time.perf_counter()
                try:
                    res[tag] = _run(tree, imgs, tmp, f"{case}_{tag}", args.threads)
                except RuntimeError as e:
                    print(f"{case} {tag}: failed ({e}) after {time.perf_counter() - t:.1f} s")
            if not res:
                continue
            print(f"\n== {case} ({len(imgs)} image{'s' if len(imgs) > 1 else ''}) ==")
            cols = list(res)
            print(f"{'stage':<26}" + "".join(f"{c + ' s':>10}" for c in cols))
            print(f"{'end to end (wall)':<26}" + "".join(f"{res[c]['wall']:10.2f}" for c in cols))
            print(f"{'end to end (CPU)':<26}" + "".join(f"{res[c]['cpu']:10.2f}" for c in cols))
            for name, keys in STAGES:
                vals = [_stage(res[c]["cum"], keys) for c in cols]
                if max(vals) > 0.005:
                    print(f"{name:<26}" + "".join(f"{v:10.2f}" for v in vals))
            for c in cols:
                fams = {}
                for f, s in res[c]["families"]:
                    fams[f] = fams.get(f, 0.0) + s
                print(f"fits by family ({c}): " + ", ".join(f"{f} {s:.2f}" for f, s in fams.items()))
                print(f"exit ({c}): {res[c]['rc']}; result: {res[c].get('result')}")
            plain = {c: _plain(dict(trees)[c], imgs, tmp, f"{case}_{c}") for c in cols}
            print("as run (no profiler, the command's defaults): "
                  + ", ".join(f"{c} {w:.2f} s (exit {rc})" for c, (w, rc) in plain.items()))
            if len(cols) == 2:
                print(f"ratio base / new: {res['base']['wall'] / res['new']['wall']:.2f}x wall, "
                      f"{res['base']['cpu'] / res['new']['cpu']:.2f}x CPU (profiled, one process each); "
                      f"{plain['base'][0] / plain['new'][0]:.2f}x as run")
                try:
                    mean, mx = _lens_gap(res["new"]["model"], res["base"]["model"])
                    print(f"lens new vs base: mean {mean:.4f} px, max {mx:.4f} px over the image circle")
                except Exception as e:
                    print(f"(lens comparison unavailable: {e})")


if __name__ == "__main__":
    main()
