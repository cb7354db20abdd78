"""Throughput of the ``fisheye`` sensor against Mitsuba's built-in ``perspective``.

Same scene (``room``), same film size, spp, filter and sampler, measured side
by side in one run: each sensor is rendered once to compile its kernel, then
``--repeat`` times alternately.  Reported: samples per second (film pixels x
spp / s) of the best run of each, and the fisheye/perspective ratio as the
median over the repeats of the ratio of back-to-back runs (robust to a load
that changes during the run), beside the ratio of the best times.  Goal >= 0.95.

Two fisheye numbers are printed: the full 185 deg lens (about 27 % of a
square film lies outside the image circle: zero-weight samples with an empty
ray, so cheaper), and a narrow lens (120 deg, image circle covering the whole
film: every sample traces a ray, like the perspective sensor).

    python benchmarks/bench_render.py [--size 512] [--spp 64] [--repeat 5]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import numpy as np  # noqa: E402

from core import lens as L  # noqa: E402
from core import views as V  # noqa: E402
from scenes import render as R  # noqa: E402
from scenes.plugin import register  # noqa: E402
from scenes.sensors import fisheye_sensor, view_sensor  # noqa: E402


def _timed(mi, scene, spp, seed):
    import drjit as dr
    t0 = time.perf_counter()
    img = mi.render(scene, spp=spp, seed=seed)
    np.array(img)          # mi.render is lazy: the work happens here
    dr.sync_thread()
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--lens", default="equidistant")
    ap.add_argument("--threads", type=int, default=0, help="Dr.Jit worker threads (0: all cores)")
    args = ap.parse_args(argv)
    mi = register()
    if args.threads > 0:
        import drjit as dr
        dr.set_thread_count(args.threads)
    size, spp = args.size, args.spp
    settings = R.render_settings(spp, 0)
    fish = L.preset(args.lens, image_size=(size, size), fov_deg=185.0)
    # narrow: a lens whose image circle circumscribes the film (every pixel inside the FOV)
    narrow = L.preset(args.lens, image_size=(size, size), fov_deg=120.0)
    narrow = narrow.with_params(**_scale_to_corners(narrow))
    sc = R.resolve_scene("room", fish)
    pose = sc.pose
    view = V.PerspectiveView(size, size, fov_deg=100.0)
    scenes = {
        "perspective (built-in, 100 deg)": mi.load_dict(sc.mitsuba_dict(mi, view_sensor(view, pose, settings))),
        f"fisheye {args.lens} 185 deg": mi.load_dict(sc.mitsuba_dict(mi, fisheye_sensor(fish, pose, settings))),
        f"fisheye {args.lens} 120 deg, full film": mi.load_dict(sc.mitsuba_dict(mi, fisheye_sensor(narrow, pose, settings))),
    }
    times = {k: [] for k in scenes}
    for k, s in scenes.items():      # compile
        _timed(mi, s, spp, 0)
    for r in range(args.repeat):
        for k, s in scenes.items():  # alternate, so that load changes hit all sensors alike
            times[k].append(_timed(mi, s, spp, r + 1))
    n = size * size * spp
    print(f"render throughput, room scene, {size}x{size}, {spp} spp, tent + stratified, "
          f"variant {mi.variant()}, {args.repeat} alternating repeats"
          + (f", {args.threads} thread(s)" if args.threads > 0 else ""))
    base = list(scenes)[0]
    tb = np.asarray(times[base])
    for k in scenes:
        t = np.asarray(times[k])
        print(f"  {k:42s} best {t.min() * 1e3:8.1f} ms  {n / t.min() / 1e6:8.2f} Msamples/s  "
              f"ratio of bests {tb.min() / t.min():.3f}  median of paired ratios {np.median(tb / t):.3f}")
    for k in list(scenes)[1:]:
        t = np.asarray(times[k])
        print(f"fisheye/perspective samples-per-second ratio ({k}): {np.median(tb / t):.3f} "
              f"(median of paired runs; best/best {tb.min() / t.min():.3f}; goal >= 0.95)")
    return 0


def _scale_to_corners(lens):
    """Focal parameters scaled so that the FOV circle passes through the film corners."""
    w, h = lens.image_size
    cx, cy, R0 = lens.image_circle()
    k = math.hypot(w / 2.0, h / 2.0) / R0
    out = {}
    for key in ("f", "fx", "fy"):
        if key in lens.params:
            out[key] = lens.params[key] * k
    if not out:
        raise SystemExit(f"bench_render: no focal parameter to scale for {lens.name}")
    return out


if __name__ == "__main__":
    sys.exit(main())
