"""Correction throughput as ratios to cv2.remap / plain OpenCV, each measured side by side in one run.

    python benchmarks/bench_correct.py [--size 2048] [--reps 7] [--view equirect|perspective]
                                       [--skip video,cli,methods]

Input: a SIZE^2 RGB uint8 fisheye image (random texture) through the
equisolid preset lens; output: a SIZE^2 view (default the paper's
rectangular image of the full 185 deg disc, equirect 185 x 185).  Every
table interleaves its candidates rep by rep and shows medians; the thread
counts are printed with it.  Sections:

1. **Maps**: ``build_map`` (float32, on threads) and its float64 reference
   ``exact_map`` (the map as built before), the Jacobian, and the plans of
   ``prefilter`` and ``mipmap``, each as a multiple of one ``cv2.remap`` of
   that map (goals: map <= 10, Jacobian + antialiasing plan <= 10).
2. **Methods**: every method's per-frame cost with a fixed map as a ratio
   baseline time / method time (> 1 is faster than cv2.remap bilinear), all
   threads then ``cv2.setNumThreads(1)``; then bilinear, prefilter and mipmap
   on shrinking maps (0.5x and 0.25x perspective views of the same image),
   where an antialiasing filter has to read the source pixels bilinear
   skips.  Goal: an antialiased method >= 0.8 on the issue's map.
3. **Video**: ``python -m harness correct`` (in process) on a 1024^2 MJPG
   video against a plain OpenCV loop (read, cv2.remap, write) on the same
   file with the same codec; frames per second and their ratio (goal >= 0.8).
4. **CLI**: whole-process wall time of ``python -m harness correct`` on one
   1024^2 image (Kannala-Brandt lens, 90 deg perspective, 1024^2) against a
   6-line OpenCV script (``cv2.fisheye.initUndistortRectifyMap`` +
   ``cv2.remap``), paired runs (goal <= 1.5).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from core import lens as L  # noqa: E402
from correction import METHODS, apply_map, build_map, clear_cache, exact_map, make_view, view_at_scale  # noqa: E402
from correction import maps as M  # noqa: E402
from correction.methods import aniso_plan, ellipse, fixed_maps, mip_plan, prefilter_plan, supersample_n  # noqa: E402


def _t(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def _interleaved(fns, reps):
    """Medians (s) of each callable, timed in turn within every repetition (after one warm-up each)."""
    for f in fns.values():
        f()
    times = {k: [] for k in fns}
    for _ in range(reps):
        for k, f in fns.items():
            times[k].append(_t(f))
    return {k: statistics.median(t) for k, t in times.items()}


def _threads():
    return f"cv2 threads = {cv2.getNumThreads()}, map threads = {M.THREADS}, {os.cpu_count()} CPUs"


# -- 1. maps --------------------------------------------------------------------
def bench_maps(m, v, img, reps):
    mp = build_map(m, v)

    def fresh():     # the map without its cached Jacobian and plans
        return M.Map(mp.map_x, mp.map_y, mp.valid, mp.lens_size, mp.key)

    def build():
        clear_cache()
        build_map(m, v)

    def jac_plan(plan):
        def f():
            q = fresh()
            q.jacobian()
            plan(q)
        return f

    def remap():
        cv2.remap(img, mp.map_x, mp.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)

    fns = {"cv2.remap bilinear (the unit)": remap, "build_map (float32)": build,
           "Jacobian (map_jacobian)": lambda: fresh().jacobian(),
           "Jacobian + prefilter plan": jac_plan(prefilter_plan),
           "Jacobian + mipmap plan": jac_plan(mip_plan)}
    med = _interleaved(fns, reps)
    t_old = statistics.median(_t(lambda: exact_map(m, v)) for _ in range(max(1, reps // 3)))
    unit = med["cv2.remap bilinear (the unit)"]
    print(f"\n[maps] {v.width}x{v.height} {v.kind}; {_threads()}; {reps} interleaved reps, medians")
    print(f"{'step':34s} {'ms':>9s} {'x remap':>8s}")
    for k, t in med.items():
        print(f"{k:34s} {1e3 * t:9.1f} {t / unit:8.1f}")
    print(f"{'exact_map (float64, as before)':34s} {1e3 * t_old:9.1f} {t_old / unit:8.1f}   (median of "
          f"{max(1, reps // 3)}, same run)")
    print("goals: build_map <= 10 x remap; Jacobian + antialiasing plan <= 10 x remap")
    return med


# -- 2. methods -------------------------------------------------------------------
def bench_methods(img, m, v, mp, reps, label):
    methods = [k for k in METHODS if k != "supersample"]

    def base():
        return cv2.remap(img, mp.map_x, mp.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)

    fns = {"cv2.remap bilinear (baseline)": base}
    for k in methods:
        fns[k] = (lambda k=k: apply_map(img, mp, k))
    med = _interleaved(fns, reps)
    b = med["cv2.remap bilinear (baseline)"]
    npx = v.width * v.height
    print(f"\n[methods, {label}] {_threads()}, {reps} interleaved reps, medians")
    print(f"{'method':32s} {'ms':>9s} {'Mpix/s':>9s} {'ratio':>7s}")
    for k, t in med.items():
        print(f"{k:32s} {1e3 * t:9.2f} {npx / t / 1e6:9.1f} {b / t:7.3f}")
    n = 2
    t_ss = _t(lambda: apply_map(img, mp, "supersample", lens=m, view=v, supersample=n))
    print(f"{'supersample n=' + str(n) + ' (1 run)':32s} {1e3 * t_ss:9.1f} {npx / t_ss / 1e6:9.2f} {b / t_ss:7.4f}"
          f"   (default n for this map: {supersample_n(mp)})")
    return med


def bench_shrinking(img, m, reps):
    print(f"\n[methods on shrinking maps] {_threads()}, {reps} interleaved reps, medians; ratio = bilinear / method")
    print(f"{'map':34s} {'bilinear ms':>11s} {'prefilter':>16s} {'mipmap':>16s} {'copied':>7s}")
    for scale in (0.5, 0.25):
        v = view_at_scale(m, "perspective", scale, fov_deg=120.0)
        mp = build_map(m, v)
        share = prefilter_plan(mp)["share"]
        med = _interleaved({
            "bilinear": lambda mp=mp: cv2.remap(img, mp.map_x, mp.map_y, cv2.INTER_LINEAR,
                                                borderMode=cv2.BORDER_CONSTANT),
            "prefilter": lambda mp=mp: apply_map(img, mp, "prefilter"),
            "mipmap": lambda mp=mp: apply_map(img, mp, "mipmap")}, reps)
        b = med["bilinear"]
        print(f"{f'{scale}x perspective 120 deg {v.width}^2':34s} {1e3 * b:11.2f} "
              f"{1e3 * med['prefilter']:8.2f} ({b / med['prefilter']:.2f}) {1e3 * med['mipmap']:8.2f} "
              f"({b / med['mipmap']:.2f}) {100 * share:6.0f}%")
    print("('copied': pixels prefilter samples from a blurred copy; the copies cost what reading that much "
          "of the source costs)")


# -- 3. video ---------------------------------------------------------------------
def bench_video(tmp, reps, n_frames=60, size=1024):
    from harness.cli import main

    m = L.preset("equisolid", (size, size))
    L.save(m, tmp / "lens.json")
    rng = np.random.default_rng(1)
    src = cv2.resize(rng.integers(0, 256, (size // 8, size // 8, 3), dtype=np.uint8), (size, size),
                     interpolation=cv2.INTER_CUBIC)
    wr = cv2.VideoWriter(str(tmp / "in.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (size, size))
    for t in range(n_frames):
        wr.write(np.roll(src, 3 * t, axis=1))
    wr.release()
    v = view_at_scale(m, "equirect", 1.0)
    mp = build_map(m, v)
    argv = ["correct", str(tmp / "in.avi"), "--model", str(tmp / "lens.json"), "--view", "equirect", "--scale", "1",
            "--no-progress"]

    def plain():
        cap = cv2.VideoCapture(str(tmp / "in.avi"))
        out = cv2.VideoWriter(str(tmp / "plain.avi"), cv2.VideoWriter_fourcc(*"MJPG"), cap.get(cv2.CAP_PROP_FPS),
                              (v.width, v.height))
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            out.write(cv2.remap(frame, mp.map_x, mp.map_y, cv2.INTER_LINEAR))
        out.release()
        cap.release()

    def harness(interp):
        def f():
            with open(os.devnull, "w") as null:
                old, sys.stdout = sys.stdout, null
                try:
                    assert main([*argv, "--interp", interp, "--out", str(tmp / f"h_{interp}.avi")]) == 0
                finally:
                    sys.stdout = old
        return f

    med = _interleaved({"plain OpenCV loop": plain, "harness correct (bilinear)": harness("bilinear"),
                        "harness correct (prefilter)": harness("prefilter")}, reps)
    b = med["plain OpenCV loop"]
    print(f"\n[video] {n_frames} frames {size}^2 MJPG .avi -> {v.width}x{v.height} equirect MJPG .avi; {_threads()}; "
          f"{reps} interleaved reps, medians (the harness run includes its map and plan)")
    print(f"{'loop':32s} {'s':>7s} {'frames/s':>9s} {'ratio':>7s}")
    for k, t in med.items():
        print(f"{k:32s} {t:7.2f} {n_frames / t:9.1f} {b / t:7.3f}")
    print("goal: harness frames/s >= 0.8 x the plain loop's")
    return med


# -- 4. CLI -----------------------------------------------------------------------
OPENCV_SCRIPT = '''import sys, json, cv2, numpy as np
d = json.load(open(sys.argv[2])); p = d["params"]; (cx, cy), n = d["principal_point"], 1024
K = np.array([[p["fx"], 0, cx], [0, p["fy"], cy], [0, 0, 1.0]]); D = np.array([p["k1"], p["k2"], p["k3"], p["k4"]])
P = np.array([[n / 2, 0, (n - 1) / 2], [0, n / 2, (n - 1) / 2], [0, 0, 1.0]])   # 90 deg perspective, n x n
mx, my = cv2.fisheye.initUndistortRectifyMap(K, D, np.eye(3), P, (n, n), cv2.CV_32FC1)
cv2.imwrite(sys.argv[3], cv2.remap(cv2.imread(sys.argv[1], cv2.IMREAD_UNCHANGED), mx, my, cv2.INTER_LINEAR))
'''


def bench_cli(tmp, pairs, root=ROOT):
    m = L.preset("kannala_brandt", (1024, 1024), fov_deg=170.0)
    L.save(m, tmp / "kb.json")
    rng = np.random.default_rng(2)
    cv2.imwrite(str(tmp / "fish.png"), cv2.resize(rng.integers(0, 256, (128, 128, 3), dtype=np.uint8), (1024, 1024),
                                                  interpolation=cv2.INTER_CUBIC))
    (tmp / "ocv.py").write_text(OPENCV_SCRIPT)
    env = dict(os.environ, PYTHONPATH=str(root))
    ocv = [sys.executable, str(tmp / "ocv.py"), str(tmp / "fish.png"), str(tmp / "kb.json"), str(tmp / "o_ocv.png")]
    har = [sys.executable, "-m", "harness", "correct", str(tmp / "fish.png"), "--model", str(tmp / "kb.json"),
           "--view", "perspective", "--fov", "90", "--size", "1024", "--out", str(tmp / "o_h.png")]
    imp = [sys.executable, "-c", "import harness.cli.correct"]
    t = {"opencv script": [], "harness correct": [], "(import harness.cli.correct)": []}
    for cmd in (ocv, har):      # warm the file cache
        subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=root)
    for _ in range(pairs):
        for k, cmd in (("opencv script", ocv), ("harness correct", har), ("(import harness.cli.correct)", imp)):
            t[k].append(_t(lambda cmd=cmd: subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=root)))
    a, b = (cv2.imread(str(tmp / f)).astype(int) for f in ("o_ocv.png", "o_h.png"))
    med = {k: statistics.median(x) for k, x in t.items()}
    ratios = [h / o for h, o in zip(t["harness correct"], t["opencv script"])]
    print(f"\n[cli] one 1024^2 image -> 1024^2 90 deg perspective (Kannala-Brandt), harness from {root}; "
          f"{pairs} paired runs, medians; "
          f"outputs differ by at most {np.abs(a - b).max()} grey level ({np.mean(a != b) * 100:.3f} % of values)")
    for k, x in med.items():
        print(f"{k:32s} {x:7.3f} s")
    print(f"{'ratio harness / opencv':32s} {statistics.median(ratios):7.2f}   (goal <= 1.5)")
    return med


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=2048, help="input and output size (square)")
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--view", default="equirect", choices=("equirect", "perspective"))
    ap.add_argument("--skip", default="", help="comma-separated sections to skip: maps, methods, video, cli")
    ap.add_argument("--cli-root", default=str(ROOT), help="checkout whose harness the cli section runs (a baseline)")
    a = ap.parse_args(argv)
    skip = set(filter(None, a.skip.split(",")))
    m = L.preset("equisolid", (a.size, a.size))
    v = (make_view("equirect", a.size, a.size, fov_deg=185.0, vfov_deg=185.0) if a.view == "equirect"
         else make_view("perspective", a.size, a.size, fov_deg=120.0))
    rng = np.random.default_rng(0)
    small = rng.integers(0, 256, (a.size // 8, a.size // 8, 3), dtype=np.uint8)
    img = cv2.resize(small, (a.size, a.size), interpolation=cv2.INTER_CUBIC)
    print(f"bench_correct: {a.size}x{a.size} RGB uint8 -> {v.width}x{v.height} {a.view} "
          f"(equisolid 185 deg), opencv {cv2.__version__}, numpy {np.__version__}")
    if "maps" not in skip:
        bench_maps(m, v, img, a.reps)
    mp = build_map(m, v)
    for f in (mp.jacobian, lambda: mip_plan(mp), lambda: fixed_maps(mp), lambda: ellipse(mp), lambda: aniso_plan(mp),
              lambda: prefilter_plan(mp)):
        f()
    if "methods" not in skip:
        pf = prefilter_plan(mp)
        mpl = mip_plan(mp)
        blend = mpl["idx"].size / mp.valid.size if "idx" in mpl else np.mean(mpl.get("w1", np.zeros(1)) > 0)
        print(f"\nprefilter: {100 * pf['share']:.1f} % of pixels sample a blurred copy; mipmap: {mpl['K']} levels, "
              f"{100 * blend:.0f} % of pixels blend two")
        default_threads = cv2.getNumThreads()
        bench_methods(img, m, v, mp, a.reps, "all threads")
        cv2.setNumThreads(1)
        M.set_threads(1)
        bench_methods(img, m, v, mp, a.reps, "1 thread")
        cv2.setNumThreads(default_threads)
        M.set_threads()
        bench_shrinking(img, m, a.reps)
        print("\ngoals: bilinear >= 0.95; an antialiased method >= 0.8 on the issue's map (ratios above)")
    with tempfile.TemporaryDirectory() as tmp:
        if "video" not in skip:
            bench_video(Path(tmp), max(3, a.reps // 2))
        if "cli" not in skip:
            bench_cli(Path(tmp), max(5, a.reps), Path(a.cli_root))
    return 0


if __name__ == "__main__":
    sys.exit(main())
