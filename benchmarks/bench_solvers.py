"""Benchmark: the great-circle fit alone against cv2.fisheye.calibrate, side by side.

Same true lens (equidistant 185 deg, 1024 px), same noise (sigma = 0.1 px):
the oracle curves of the synthetic room for the line-based fits, 20
synthetic checkerboard views (9 x 6 inner corners) for OpenCV.  Each timing
is the median of ``--repeat`` runs in this process; printed as ratios
(fit time / cv2 time), once with every curve point and once with the curves
thinned to about as many points as the checkerboard corners.

    python benchmarks/bench_solvers.py [--repeat 3] [--size 1024]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time

from core import lens
from metrics.accuracy import angular_error
from solvers import registry
from solvers.opencv_baseline import calibrate, synthetic_checker_views
from solvers.oracle import from_truth, synthetic_room


def timed(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--size", type=int, default=1024)
    a = ap.parse_args(argv)
    m = lens.preset("equidistant", (a.size, a.size), 185.0)
    cs = from_truth(synthetic_room(m), sigma_px=0.1, seed=0)
    views = synthetic_checker_views(m, 20, sigma_px=0.1, seed=0)
    n_corners = sum(len(v[1]) for v in views)
    thin = max(2, round(n_corners / len(cs)))
    t_cv, (cv_lens, cv_diag) = timed(lambda: calibrate(views, m.image_size), a.repeat)
    e_cv = angular_error(m, cv_lens, max_field_deg=85.0)["mean"]
    print(f"cv2.fisheye.calibrate: {len(views)} views, {n_corners} corners: {t_cv * 1e3:.1f} ms "
          f"(mean error below 85 deg {e_cv:.2f} arcmin)")
    for name in ("paper", "paper+manhattan", "kannala_brandt+manhattan"):
        for mp, label in ((None, f"all {cs.n_points} points"), (thin, f"{thin} points/curve = {thin * len(cs)}")):
            t, r = timed(lambda: registry.solve(name, curves=cs, max_points_per_curve=mp), a.repeat)
            e = angular_error(m, r.lens)["mean"]
            print(f"{name:26s} {label:28s} {t * 1e3:8.1f} ms  ratio to cv2 {t / t_cv:6.2f}  "
                  f"(mean error {e:.2f} arcmin, {r.diagnostics['iterations']} iterations)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
