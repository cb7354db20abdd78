"""``python -m harness calibrate IMAGE --out DIR``: recover the lens of one fisheye image.

Steps: read the image; find the image circle (``--circle``); get the line
curves (``--lines auto``: automatic extraction with family grouping, or the
truth curves of a render's ``truth.json``); check that they can constrain a
lens; run the solver (``--solver``, default the best well-posed one,
``paper+manhattan``; ``paper`` is the paper's exact method); optionally
re-split the curves with the fitted lens and fit again (``--refine``); write

* ``DIR/model.json``: the recovered lens (the lens-file schema),
* ``DIR/lines.png``: the curves over the image, one colour per family,
* ``DIR/curves.json``: the curves used (``solvers.curves.CurveSet``),
* ``DIR/diagnostics.json``: circle, extraction and solver diagnostics, timings,
* ``DIR/corrected_perspective.png`` / ``DIR/corrected_equirect.png`` (unless
  ``--no-correct``): the image corrected with the recovered lens.
* with ``--export FORMAT[,FORMAT]``: the lens in other tools' files beside
  ``model.json`` (``python -m harness lens --export``; ``cameras.txt``, ``camchain.yaml``, ...).

Degenerate input is one line on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time

import cv2
import numpy as np

from core import lens as L
from core.errors import UsageError
from correction import correct
from harness.cli import lens as lens_cli
from scenes import imageio
from solvers import pipeline
from solvers.curves import CurveSet
from solvers.extract import draw_curves
from solvers.oracle import from_truth, load_truth
from solvers.pipeline import COMMAND_DEFAULTS as D
from solvers.pipeline import COMMAND_SOLVER, read_image

EPILOG = """examples:
  python -m harness calibrate render/image.png --out out/cal
  python -m harness calibrate render/image.png --solver paper --out out/cal_paper
  python -m harness calibrate render/image.png --lines render/truth.json --out out/cal_truth
  python -m harness calibrate photo.jpg --circle 512,384,600 --solver equidistant --out out/photo

  python -m harness calibrate photo.jpg --fov 185+-3 --out out/photo   # the data sheet's field of view as a prior

exit codes: 0 ok; 2 bad or degenerate input (unreadable image, fewer than three usable curves,
all curves through the centre, too few families for the solver, no valid lens); 3 flagged: the
model and diagnostics are written, but the data cannot determine the lens (a full-frame image
without a field of view, a camera looking along the scene's axes, a single frontal target, two
line families held orthogonal that are not when the fit is run without assuming it, a --fov prior
the lines contradict):
the one line printed says what would settle it (another photo, --fov, a tilted target)."""


def register(sub):
    p = sub.add_parser("calibrate", help="recover the lens of a fisheye image from its straight lines",
                       description="Find the image circle, extract the images of straight lines "
                                   "(or read them from a render's truth.json), group them into "
                                   "parallel families and fit a lens; write model.json, lines.png, "
                                   "curves.json, diagnostics.json and corrected images.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("image", nargs="+",
                   help=f"fisheye image ({imageio.FORMATS_TEXT}), rendered or real; several photos of one "
                        "camera give one lens fitted to all of them")
    p.add_argument("--out", required=True, help="output folder (created; checked before any work)")
    p.add_argument("--solver", default=COMMAND_SOLVER,
                   help=f"solver name (default {COMMAND_SOLVER}: every lens family of solvers.selection fitted "
                        "with the structure constraints and the one the data choose, by an information "
                        "criterion among those the lines determine (with several photos, among those that "
                        "predict each photo left out of the fit as well as the best); the table is in "
                        "diagnostics.json under "
                        "fit.selection; 'paper+manhattan' is one family alone, 'paper' the paper's exact "
                        "method; see solvers.registry)")
    p.add_argument("--lines", default="auto",
                   help="'auto' (extract from the image, default) or a render's truth.json (or its folder)")
    p.add_argument("--circle", default=D["circle"],
                   help="image circle: 'auto' (robust rim fit, default), 'tangent' (the paper's "
                        "tangent method) or CX,CY,R in pixels")
    p.add_argument("--mode", default=D["mode"], choices=("auto", "ridge", "edge"),
                   help="extraction: thin-line centres (ridge), step edges (edge) or chosen (auto)")
    p.add_argument("--fov", type=fov_spec, default=None, metavar="DEG[+-TOL]",
                   help="the lens's nominal field of view from its data sheet (deg, across the image circle; "
                        "the frame diagonal for a full-frame image), a prior on the scale of 1-sigma tolerance "
                        "TOL (e.g. 185+-3 or 185±3; without TOL: --fov-tol); a prior the lines contradict "
                        "beyond its tolerance is flagged and not used")
    p.add_argument("--fov-tol", type=float, default=None,
                   help=f"1-sigma tolerance of --fov DEG (deg, default {D['fov_tol_deg']:g})")
    p.add_argument("--start-fov", type=float, default=D["nominal_fov_deg"],
                   help="nominal field of view of the initial lens guess, for the extraction and the "
                        "solver's start (deg, default 185)")
    p.add_argument("--min-length", type=float, default=D["min_length_px"],
                   help="drop extracted curves shorter than this (px; default max(20, 0.05 R))")
    p.add_argument("--max-points-per-curve", type=int, default=D["max_points_per_curve"],
                   help="thin each curve to at most this many points for the fit (default 200; 0: all)")
    p.add_argument("--refine", action="store_true",
                   help="after the fit, re-split/merge/group the curves with the fitted lens and fit again")
    p.add_argument("--no-correct", action="store_true", help="do not write corrected images")
    p.add_argument("--jobs", type=_jobs, default=os.cpu_count() or 1,
                   help="processes for auto's independent fits (its families and held-out folds); the lens does "
                        "not depend on it (default: the machine's cores, %(default)s)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress line on stderr (shown only on a terminal: the step running and the time)")
    p.add_argument("--seed", type=int, default=D["seed"], help="seed of the RANSAC steps (default 0)")
    p.add_argument("--export", metavar="FORMAT[,FORMAT]",
                   help="also write the lens for other tools beside model.json (python -m harness lens --export): "
                        "opencv, omnidir, kalibr[:ds|eucm|omni-radtan|pinhole-equi], colmap[:MODEL], ocamcalib")
    p.set_defaults(func=run)


# -- steps ---------------------------------------------------------------------------------------


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, (str, int, bool)) or x is None:
        return x
    return str(x)


def write_corrected(img, lens_model, out):
    """Perspective (100 deg) and equirectangular (the lens FOV, at most 360 x 180 deg) corrections at scale 1."""
    written = {}
    views = {"perspective": dict(fov_deg=100.0),
             "equirect": dict(fov_deg=min(360.0, lens_model.fov_deg), vfov_deg=min(180.0, lens_model.fov_deg))}
    src = img if img.dtype == np.uint8 else (np.clip(img.astype(np.float64) / np.iinfo(img.dtype).max, 0, 1) * 255
                                             if img.dtype.kind in "ui" else np.clip(img * 255, 0, 255)).astype(np.uint8)
    for kind, kw in views.items():
        o, _ = correct(src, lens_model, kind=kind, scale=1.0, method="bilinear", **kw)
        path = os.path.join(out, f"corrected_{kind}.png")
        cv2.imwrite(path, np.asarray(o))
        written[kind] = {"path": os.path.basename(path), "size": [int(o.shape[1]), int(o.shape[0])]}
    return written


def truth_curves(path):
    """The curves of a render's ``truth.json`` (``--lines``), refusing in one line a file that is not one
    (a lens file, another JSON)."""
    t = load_truth(path)
    where = os.path.join(path, "truth.json") if os.path.isdir(path) else path
    if not isinstance(t, dict) or not isinstance(t.get("lines"), list):
        what = ("a lens file" if isinstance(t, dict) and "model" in t else
                "a curves file (curves.json)" if isinstance(t, dict) and "curves" in t else "not a render's truth")
        raise UsageError(f"--lines {where}: {what}, not a render's truth.json (no 'lines' list); "
                         "give 'auto' or the truth.json that python -m harness render wrote beside the image")
    try:
        return from_truth(t)
    except (KeyError, TypeError, ValueError, IndexError) as e:
        raise UsageError(f"--lines {where}: a damaged truth.json ({type(e).__name__}: {e})") from None


def calibrate(image_paths, out, *, solver=COMMAND_SOLVER, lines="auto", circle="auto", mode="auto",
              fov_deg=None, fov_tol_deg=1.0, start_fov_deg=185.0, min_length_px=None, max_points_per_curve=200,
              refine=False, correct=True, seed=0, progress=None, jobs=1) -> dict:
    """The whole command as a function: :func:`solvers.pipeline.calibrate` on the image, then the files.

    ``image_paths``: one path, or the paths of several photos of one camera
    (one lens; ``lines.png`` shows the first, ``lines_<k>.png`` the others).
    ``progress``: called with each step's name (:func:`solvers.pipeline.calibrate`).
    Returns the diagnostics dict (also written to ``out``)."""
    paths = [image_paths] if isinstance(image_paths, (str, os.PathLike)) else list(image_paths)
    imageio.make_folder(out, "--out", create=False)   # before the work: a file in the way, no permission
    curves = None
    if lines != "auto" and len(paths) > 1:
        raise UsageError("--lines (a render's truth) is for one image")
    if lines != "auto":
        curves = truth_curves(lines)
    t0 = time.perf_counter()
    imgs = [read_image(p) for p in paths]
    img = imgs[0]
    h, w = img.shape[:2]
    read_s = time.perf_counter() - t0
    if curves is not None:
        if tuple(curves.image_size) != (w, h):
            raise UsageError(f"--lines {lines} is for a {curves.image_size[0]}x{curves.image_size[1]} image, "
                             f"the image is {w}x{h}")
    cal = pipeline.calibrate(images=None if curves is not None else imgs, image=img if curves is not None else None,
                             curves=curves, solver=solver, circle=circle, mode=mode, fov_deg=fov_deg,
                             fov_tol_deg=fov_tol_deg, nominal_fov_deg=start_fov_deg, min_length_px=min_length_px,
                             max_points_per_curve=max_points_per_curve, refine=refine, seed=seed, progress=progress,
                             jobs=jobs)
    t = {"read_s": read_s, **cal.timings}
    curves, circ = cal.curves, cal.circle
    imageio.make_folder(out, "--out")

    L.save(cal.lens, os.path.join(out, "model.json"))
    if len(imgs) == 1:
        cv2.imwrite(os.path.join(out, "lines.png"), draw_curves(img, curves))
    else:
        for k, im in enumerate(imgs):
            cs = curves.subset(np.nonzero(curves.groups == k)[0])
            cv2.imwrite(os.path.join(out, "lines.png" if k == 0 else f"lines_{k}.png"), draw_curves(im, cs))
    CurveSet.save(curves, os.path.join(out, "curves.json"))
    fam = curves.families
    diag = {"image": os.path.abspath(paths[0]), "images": [os.path.abspath(p) for p in paths],
            "image_size": [w, h], "solver": solver,
            "circle": {"method": cal.circle_method, "cx": circ[0], "cy": circ[1], "R": circ[2],
                       "measurement": cal.circle_measurement},
            "lines": {"source": lines, "n_curves": len(curves), "n_points": curves.n_points,
                      "families": {str(k): int(np.count_nonzero(fam == k)) for k in sorted(set(fam.tolist()))},
                      "meta": {k: v for k, v in curves.meta.items() if k not in ("lens_guess",)}},
            "fit": {k: v for k, v in cal.diagnostics.items() if k != "x_cov"}, "first_fit": cal.first_fit,
            "lens": cal.lens.to_dict(), "observability": cal.observability, "flags": cal.flags,
            "status": "flagged" if cal.flagged else "ok"}
    if correct:
        if progress:
            progress("corrected images")
        t0 = time.perf_counter()
        try:
            diag["corrected"] = write_corrected(img, cal.lens, out)
        except (UsageError, ImportError, ValueError) as e:
            diag["corrected"] = {"error": str(e)}
        t["correct_s"] = time.perf_counter() - t0
    diag["timings"] = t
    with open(os.path.join(out, "diagnostics.json"), "w") as fh:
        json.dump(_jsonable(diag), fh, indent=1)
    return diag


def fov_spec(text):
    """``--fov DEG[+-TOL]`` (``±``, ``+-`` or ``+/-``): ``(deg, tol or None)``; an argparse error otherwise."""
    parts = re.split(r"\s*(?:±|\+/-|\+-)\s*", str(text).strip())
    try:
        vals = [float(v) for v in parts]
    except ValueError:
        vals = []
    if len(vals) not in (1, 2) or not all(math.isfinite(v) for v in vals) or not 0 < vals[0] <= 360 \
            or (len(vals) == 2 and vals[1] <= 0):
        raise argparse.ArgumentTypeError(f"--fov must be DEG or DEG+-TOL with 0 < DEG <= 360 and TOL > 0 "
                                         f"(e.g. 185 or 185+-3), got {text!r}")
    return vals[0], (vals[1] if len(vals) == 2 else None)


def fov_prior(fov, fov_tol):
    """The prior ``(deg, tol)`` of ``--fov`` and ``--fov-tol`` (None, tol without --fov); UsageError when
    both give a tolerance."""
    if fov is None:
        return None, D["fov_tol_deg"] if fov_tol is None else fov_tol
    deg, tol = fov
    if tol is not None and fov_tol is not None:
        raise UsageError(f"the tolerance of --fov given twice ({tol:g} in --fov, {fov_tol:g} in --fov-tol)")
    return deg, tol if tol is not None else (fov_tol if fov_tol is not None else D["fov_tol_deg"])


def _jobs(text):
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"--jobs must be an integer >= 1, got {text!r}")
    return n


def progress_line(enabled=True):
    """``(note, close)``: a one-line display on stderr of the step running, the steps done and the time
    (a tqdm bar, as ``run`` shows; only on a terminal, so that logs and tests see no extra line)."""
    if not enabled or not sys.stderr.isatty():
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(total=None, desc="calibrate", unit="step", file=sys.stderr, dynamic_ncols=True, leave=False,
               bar_format="{desc} [{n_fmt} steps, {elapsed}]")

    def note(step):
        bar.set_description_str(f"calibrate: {step}", refresh=False)
        bar.update(1)

    return note, bar.close


def run(args) -> int:
    exports = lens_cli.parse_exports(args.export) if args.export else []
    note, close = progress_line(not args.no_progress)
    fov_deg, fov_tol_deg = fov_prior(args.fov, args.fov_tol)
    try:
        d = calibrate(args.image, args.out, solver=args.solver, lines=args.lines, circle=args.circle, mode=args.mode,
                      fov_deg=fov_deg, fov_tol_deg=fov_tol_deg, start_fov_deg=args.start_fov,
                      min_length_px=args.min_length, max_points_per_curve=args.max_points_per_curve,
                      refine=args.refine, correct=not args.no_correct, seed=args.seed, progress=note,
                      jobs=args.jobs)
    finally:
        close()
    f = d["fit"]
    rms = f.get("residual_rms_arcmin")
    print(f"calibrate: {d['lines']['n_curves']} curves in {len(d['lines']['families']) - (1 if '-1' in d['lines']['families'] else 0)}"
          f" families, circle ({d['circle']['method']}) {d['circle']['cx']:.2f},{d['circle']['cy']:.2f},"
          f"{d['circle']['R']:.2f}; {d['solver']}"
          f"{' (chose ' + f['chosen_solver'] + ')' if f.get('chosen_solver') else ''}: residual "
          f"{'n/a' if rms is None else f'{rms:.3f}'} arcmin -> {os.path.join(args.out, 'model.json')}")
    lens_cli.export_beside(os.path.join(args.out, "model.json"), exports)
    if d["flags"]:  # one line: what the data cannot determine and what would settle it
        print("flagged: " + " | ".join(d["flags"]), file=sys.stderr)
        return 3
    return 0
