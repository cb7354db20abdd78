"""End-to-end calibration of one fisheye image: circle + lines + fit, against the 2 s goal.

    python benchmarks/bench_calibrate.py [--size 1024] [--reps 3] [--threads 2] [--synthetic]

Input: a SIZE^2 ``room`` render (equisolid preset, 185 deg, spp 16, from the
render cache) or, with ``--synthetic`` or when the renderer is unavailable,
the synthetic room of ``tests.synth``.  Each repetition times, in
turn: the robust circle, the paper's tangent circle, the automatic extraction
(``mode='auto'``, which first judges ridges vs edges at half resolution) and
with the mode given (``mode='ridge'``), and the default solver
(``paper+manhattan``, at most 200 points per curve, as the CLI).  Medians are
shown with the ratio to the goal (total / 2 s; < 1 meets it) and the share of
each stage.  Threads: ``OMP_NUM_THREADS`` etc. and ``cv2.setNumThreads`` are
set to ``--threads`` before numpy loads.  The machine may be shared: the
table says what the load average was.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--size", type=int, default=1024)
ap.add_argument("--reps", type=int, default=3)
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--synthetic", action="store_true")
args = ap.parse_args()
for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[k] = str(args.threads)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import statistics  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402

from core import lens as L  # noqa: E402
from scenes.render import render_fisheye
from solvers import registry
from solvers.circle import circle_robust, circle_tangent  # noqa: E402
from solvers.extract import extract_curves  # noqa: E402
from tests.synth import synth_room

GOAL_S = 2.0


def _image(size, synthetic):
    m = L.preset("equisolid", (size, size))
    if not synthetic:
        try:
            r = render_fisheye("room", m, spp=16, seed=0)
            return cv2.imread(r["image.png"], cv2.IMREAD_UNCHANGED), "room render (spp 16)"
        except Exception as e:  # the renderer is optional for this benchmark
            print(f"(renderer unavailable: {e}; using the synthetic room)")
    return synth_room(m, noise=2.0, ss=2).image, "synthetic room"


CPU = {}


def _t(fn, key=None):
    """Wall time (and, under ``key``, process CPU time) of one call."""
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    if key is not None:
        CPU.setdefault(key, []).append(time.process_time() - c)
    return time.perf_counter() - t, out


def main():
    cv2.setNumThreads(args.threads)
    img, what = _image(args.size, args.synthetic)

    rows = {k: [] for k in ("circle robust", "circle tangent", "extract auto", "extract ridge", "fit")}
    n_curves = None
    for _ in range(args.reps):
        t, circ = _t(lambda: circle_robust(img), "circle robust")
        rows["circle robust"].append(t)
        rows["circle tangent"].append(_t(lambda: circle_tangent(img), "circle tangent")[0])
        t, cs = _t(lambda: extract_curves(img, circ, seed=0), "extract auto")
        rows["extract auto"].append(t)
        rows["extract ridge"].append(_t(lambda: extract_curves(img, circ, seed=0, mode="ridge"), "extract ridge")[0])
        t, res = _t(lambda: registry.solve("paper+manhattan", curves=cs, max_points_per_curve=200), "fit")
        rows["fit"].append(t)
        n_curves = len(cs)
    med = {k: statistics.median(v) for k, v in rows.items()}
    total = med["circle robust"] + med["extract auto"] + med["fit"]
    print(f"bench_calibrate: {what}, {args.size}x{args.size}, {n_curves} curves, {args.threads} threads, "
          f"{args.reps} reps, load average {os.getloadavg()[0]:.1f}")
    cpu = {k: statistics.median(v) for k, v in CPU.items()}
    cpu_total = cpu["circle robust"] + cpu["extract auto"] + cpu["fit"]
    print(f"{'stage':<16} {'wall s':>8} {'share':>7} {'cpu s':>8}")
    for k, v in med.items():
        share = f"{v / total:6.1%}" if k in ("circle robust", "extract auto", "fit") else "   -  "
        print(f"{k:<16} {v:8.3f} {share:>7} {cpu[k]:8.3f}")
    print(f"end to end (robust circle + auto extraction + fit): {total:.3f} s wall, {cpu_total:.3f} s CPU "
          f"(all threads); ratio to the {GOAL_S:g} s goal: {total / GOAL_S:.2f} wall (< 1 meets it)")
    print("(on an oversubscribed machine wall time overstates the cost; CPU time summed over "
          f"{args.threads} threads is an upper bound of the unloaded wall time)")
    print(f"ratios: tangent / robust circle {med['circle tangent'] / med['circle robust']:.2f}; "
          f"auto / ridge extraction {med['extract auto'] / med['extract ridge']:.2f}")


if __name__ == "__main__":
    main()
