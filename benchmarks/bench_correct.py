"""Correction throughput: every method as a ratio to cv2.remap bilinear (float32 maps), same run.

    python benchmarks/bench_correct.py [--size 2048] [--reps 7] [--view equirect|perspective]

Input: a SIZE^2 RGB uint8 fisheye image (random texture) through the
equisolid preset lens; output: a SIZE^2 view (default the paper's
rectangular image of the full 185 deg disc, equirect 185 x 185).  Each
repetition times every method once, in turn (interleaved); the table shows
medians.  Ratio = baseline time / method time (> 1 is faster than
cv2.remap bilinear).  Maps, Jacobian, mip plan and fixed-point maps are
built before timing and reported separately.  Run with all the threads cv2
uses by default, then with ``cv2.setNumThreads(1)``.  ``supersample`` maps
every sub-pixel through the lens on each call; it is timed once.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from core import lens as L  # noqa: E402
from correction import METHODS, apply_map, build_map, clear_cache, make_view  # noqa: E402
from correction.methods import aniso_plan, aniso_taps, ellipse, fixed_maps, mip_plan, supersample_n  # noqa: E402


def _t(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def build_times(m, v):
    clear_cache()
    out = {"build_map": _t(lambda: build_map(m, v))}
    mp = build_map(m, v)
    out["jacobian"] = _t(mp.jacobian)
    out["mip_plan (after jacobian)"] = _t(lambda: mip_plan(mp))
    out["fixed maps (convertMaps)"] = _t(lambda: fixed_maps(mp))
    out["ellipse (aniso)"] = _t(lambda: ellipse(mp))
    out["aniso plan"] = _t(lambda: aniso_plan(mp))
    return mp, out


def run(img, m, v, mp, reps, label):
    methods = [k for k in METHODS if k != "supersample"]

    def base():
        return cv2.remap(img, mp.map_x, mp.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)

    fns = {"cv2.remap bilinear (baseline)": base}
    for k in methods:
        fns[k] = (lambda k=k: apply_map(img, mp, k))
    for f in fns.values():   # warm-up
        f()
    times = {k: [] for k in fns}
    for _ in range(reps):
        for k, f in fns.items():
            times[k].append(_t(f))
    med = {k: statistics.median(t) for k, t in times.items()}
    b = med["cv2.remap bilinear (baseline)"]
    npx = v.width * v.height
    print(f"\n[{label}] cv2 threads = {cv2.getNumThreads()}, {reps} interleaved reps, medians")
    print(f"{'method':32s} {'ms':>9s} {'Mpix/s':>9s} {'ratio':>7s}")
    for k, t in med.items():
        print(f"{k:32s} {1e3 * t:9.2f} {npx / t / 1e6:9.1f} {b / t:7.3f}")
    n = 2
    t_ss = _t(lambda: apply_map(img, mp, "supersample", lens=m, view=v, supersample=n))
    print(f"{'supersample n=' + str(n) + ' (1 run)':32s} {1e3 * t_ss:9.1f} {npx / t_ss / 1e6:9.2f} {b / t_ss:7.4f}"
          f"   (default n for this map: {supersample_n(mp)})")
    return med


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=2048, help="input and output size (square)")
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--view", default="equirect", choices=("equirect", "perspective"))
    a = ap.parse_args(argv)
    m = L.preset("equisolid", (a.size, a.size))
    v = (make_view("equirect", a.size, a.size, fov_deg=185.0, vfov_deg=185.0) if a.view == "equirect"
         else make_view("perspective", a.size, a.size, fov_deg=120.0))
    rng = np.random.default_rng(0)
    small = rng.integers(0, 256, (a.size // 8, a.size // 8, 3), dtype=np.uint8)
    img = cv2.resize(small, (a.size, a.size), interpolation=cv2.INTER_CUBIC)
    print(f"bench_correct: {a.size}x{a.size} RGB uint8 -> {v.width}x{v.height} {a.view} "
          f"(equisolid 185 deg), opencv {cv2.__version__}")
    mp, bt = build_times(m, v)
    print("map building (s): " + ", ".join(f"{k} {t:.3f}" for k, t in bt.items()))
    mp_plan = mip_plan(mp)
    blend = mp_plan["idx"].size / mp.valid.size if "idx" in mp_plan else np.mean(mp_plan.get("w1", np.zeros(1)) > 0)
    print(f"mipmap: {mp_plan['K']} pyramid levels used; {100 * blend:.0f} % "
          f"of pixels blend two levels ({'sparse' if 'idx' in mp_plan else 'dense'} second level); "
          f"aniso: {aniso_taps(mp)} taps (2 remaps each)")
    default_threads = cv2.getNumThreads()
    run(img, m, v, mp, a.reps, "all threads")
    cv2.setNumThreads(1)
    run(img, m, v, mp, a.reps, "1 thread")
    cv2.setNumThreads(default_threads)
    print("\ngoals: bilinear >= 0.95, antialiased (mipmap) >= 0.5 (ratios above)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
