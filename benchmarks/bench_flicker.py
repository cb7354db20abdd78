"""Cost of the sub-pixel pan flicker measure per sequence, beside the cost of making the sequence.

    python benchmarks/bench_flicker.py [--size 256] [--reps 5] [--scales 0.25,1,4,8]

For each output scale: the sweep's pan (``harness.runner.sweep.pan_views``:
15 equirect frames, at most 256 px wide) over one RGB float32 fisheye image
of ``SIZE^2`` (random smooth texture, equisolid preset lens).  Timed, median
of ``--reps``: ``subpixel_flicker`` on the 15 frames (the measure itself),
the 15 bilinear corrections (maps built fresh, as the sweep does for a new
view), and the oracle's 15 frames.  Ratio = the measure's time / the time
of the bilinear frames (< 1: scoring costs less than correcting).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import cv2
import numpy as np

from core import lens as L
from correction import clear_cache, correct, oracle_correct, oracle_factor
from harness.runner.sweep import pan_views
from metrics.flicker import subpixel_flicker


def _median(fn, reps):
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--scales", default="0.25,1,4,8")
    a = ap.parse_args(argv)
    lens = L.preset("equisolid", image_size=(a.size, a.size))
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.uniform(0, 1, (a.size, a.size, 3)).astype(np.float32), (0, 0), 1.5)
    print(f"{a.size}^2 RGB float32 fisheye, 15-frame pan, median of {a.reps}; cv2 threads {cv2.getNumThreads()}")
    print(f"{'scale':>6} {'frame WxH':>10} {'measure s':>10} {'bilinear frames s':>18} {'oracle frames s':>16} "
          f"{'measure / bilinear':>19}")
    for s in (float(x) for x in a.scales.split(",")):
        views = pan_views(lens, s)
        frames = np.stack([correct(img, lens, v, "bilinear")[0] for v in views]).astype(np.float64)

        def make_bilinear(views=views):
            clear_cache()
            for v in views:
                correct(img, lens, v, "bilinear")

        n = oracle_factor(s)

        def make_oracle(views=views, n=n):
            clear_cache()
            for v in views:
                oracle_correct(img, lens, v, n)

        t_m = _median(lambda frames=frames: subpixel_flicker(frames), a.reps)
        t_b = _median(make_bilinear, a.reps)
        t_o = _median(make_oracle, max(1, a.reps // 2))
        w, h = views[0].size
        print(f"{s:>6g} {f'{w}x{h}':>10} {t_m:>10.4f} {t_b:>18.4f} {t_o:>16.4f} {t_m / t_b:>19.2f}")


if __name__ == "__main__":
    main()
