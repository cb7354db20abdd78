"""The three kinds of task, each the pipeline end to end for one configuration.

``run_task(config) -> (metrics, error, seconds)`` never raises (only
``KeyboardInterrupt`` passes): a failing task, one that raises
``SystemExit``, and one whose registered metric (:data:`metrics.registry.METRICS`
with a direction) is NaN return their error text and the sweep goes on.
``$HARNESS_TASK_MODULES`` (comma-separated module names, each with a
``KINDS`` dict) adds or replaces task kinds in every process of a run: the
tests inject crashes, hangs and NaNs this way (``tests/faults.py``).

* ``calibration`` — render (cached) -> curves (oracle truth + noise, or
  automatic extraction) -> solver on the fitted curves -> angular error
  against the true lens (raw and rotation-aligned, per field angle), centre
  error, spherical residual on fitted and held-out curves, the approximation
  floor of the solver's model family.
* ``circle`` — image circle / optical centre by one method against the truth.
* ``correction`` — correct the fisheye render with the true or a recovered
  lens, at one scale with one method; PSNR, SSIM and mosaic against the
  ground-truth reference render of the same view and size (with the ground
  truth's own floor), PSNR / SSIM against the oracle resampler, and the
  sub-pixel pan flicker against the oracle's (no render needed); with
  ``frames >= 2`` also the excess diagnostics over a rendered camera-motion
  sequence (:func:`harness.runner.sweep.sweep_step` does the scoring, for the
  task's lens source only: a recovered-lens task does not correct with the
  true lens).  What it keeps is ``metrics.registry.RECORDED["correction"]``.
* ``real`` — a real photograph (or a group of photos of one camera) through
  the one calibration pipeline exactly as ``python -m harness calibrate PHOTO
  --out DIR`` runs it with its defaults, scored against the photo's published
  calibration (:func:`metrics.accuracy.published_score`).  The pipeline's
  verdict is the measurement: ``outcome`` ok / flagged / error (with
  ``exit_status`` 0 / 3 / 2 as the command would exit, and the one-line
  ``reason``), or skipped (a photo or the calibration absent, e.g. the GPL-2
  sets outside the repository); only a crash
  fails the task.  The target-based solver (``opencv_checker``) runs OpenCV's
  calibration on the photos' detected boards instead (:func:`target_record`);
  where the camera's board corners are published (``corners``) the lens is also
  scored against their outlier-rejected refit and on each photo's own corners
  (:func:`corner_scores`).
"""
from __future__ import annotations

import hashlib
import importlib
import json
import math
import os
import secrets
import time
import traceback

import numpy as np

from core import lens
from core.errors import USER_ERRORS, UsageError
from harness.runner.codeversion import code_version
from harness.runner.store import config_hash
from harness.runner.sweep import SweepCase, sweep_step
from metrics import accuracy
from metrics.registry import GATED, METRICS, RECORDED
from scenes import effects as _effects
from scenes import plugin
from scenes.imageio import read_image
from scenes.render import render_fisheye, render_sequence, render_view
from solvers import circle, opencv_baseline, oracle, pipeline, reference
from solvers.circle import to_grey
from solvers.extract import draw_curves, extract_curves
from solvers.floor import best_member
from solvers.rac import rac_centre
from solvers.registry import SOLVERS, family_of

CIRCLE_METHODS = ("tangent", "robust", "rac")


#: corrected images kept for the report's crops: (scales, methods), true lens only
CROP_SCALES = (0.25, 4.0)
CROP_METHODS = ("nearest", "bilinear", "mipmap", "aniso", "supersample")


def cache_dir() -> str | None:
    return os.environ.get("HARNESS_CACHE_DIR") or None


def artifact_path(*parts) -> str | None:
    """A path under ``$HARNESS_OUT_DIR/artifacts`` (None when the run has no output dir)."""
    out = os.environ.get("HARNESS_OUT_DIR")
    if not out:
        return None
    p = os.path.join(out, "artifacts", *parts)
    os.makedirs(os.path.dirname(p), exist_ok=True)
    return p


def save_png(path, img):
    """Write a float RGB / grey image in [0, 1] as 8-bit PNG (atomically)."""
    import cv2
    a = np.clip(np.asarray(img, np.float32), 0, 1)
    if a.ndim == 3:
        a = a[..., ::-1]
    tmp = f"{path}.{os.getpid()}.tmp.png"
    cv2.imwrite(tmp, np.round(a * 255).astype(np.uint8))
    os.replace(tmp, path)


def _setup():
    threads = os.environ.get("HARNESS_THREADS")
    if threads:
        import cv2
        cv2.setNumThreads(int(threads))
        plugin.register()
        import drjit as dr
        # never 1: with a single Dr.Jit thread Mitsuba's EXR writer
        # (Bitmap.write, OpenEXR's thread pool) deadlocks (mitsuba 3.9.1, drjit 1.5.0)
        dr.set_thread_count(max(2, int(threads)))


#: the environment variable naming extra task-kind modules (see the module docstring)
PLUGINS_ENV = "HARNESS_TASK_MODULES"


def kinds() -> dict:
    """The task kinds: :data:`KINDS` with those of the ``$HARNESS_TASK_MODULES`` modules laid over."""
    names = [n.strip() for n in os.environ.get(PLUGINS_ENV, "").split(",") if n.strip()]
    if not names:
        return KINDS
    out = dict(KINDS)
    for n in names:
        out.update(importlib.import_module(n).KINDS)
    return out


def non_finite(metrics) -> list[str]:
    """The registered metrics with a direction (:data:`metrics.registry.METRICS`) that are NaN in ``metrics``."""
    if not isinstance(metrics, dict):
        return []
    return [k for k, v in metrics.items()
            if k in METRICS and METRICS[k].better and isinstance(v, float) and math.isnan(v)]


def run_task(config: dict):
    t0 = time.perf_counter()
    try:
        _setup()
        kind = config["kind"]
        table = kinds()
        if kind not in table:
            raise ValueError(f"unknown task kind {kind!r}; valid: {', '.join(table)}")
        metrics = table[kind](config)
        bad = non_finite(metrics)
        if bad:
            return None, f"non-finite metric: {', '.join(f'{k} = nan' for k in bad)}", time.perf_counter() - t0
        return metrics, None, time.perf_counter() - t0
    except KeyboardInterrupt:
        raise
    except BaseException as e:  # noqa: BLE001 - recorded with the task (SystemExit too: it must not end the run)
        tb = traceback.extract_tb(e.__traceback__)
        where = f" [{os.path.basename(tb[-1].filename)}:{tb[-1].lineno}]" if tb else ""
        msg = " ".join(str(e).split())[:500]
        return None, f"{type(e).__name__}: {msg}{where}", time.perf_counter() - t0


# -- shared pieces -------------------------------------------------------------
def effects_of(cfg) -> dict:
    """The task's lens and sensor effects (:mod:`scenes.effects`; a task carries only those switched on)."""
    return {k: cfg[k] for k in _effects.KEYS if k in cfg}


def image_key(cfg) -> dict:
    """What determines a task's fisheye image: scene, lens, size, spp, seed, fov and its effects
    (the keys of the disk memos of everything made from that image)."""
    return {**{k: cfg[k] for k in ("scene", "lens", "size", "spp", "seed", "fov")}, **effects_of(cfg)}


def true_lens(cfg):
    fmt = cfg.get("sensor_format", "circular")
    if fmt != "circular":   # the format's frame ``size`` wide and its image circle (scenes.effects)
        return _effects.format_lens(cfg["lens"], cfg["size"], cfg["fov"], fmt)
    return lens.preset(cfg["lens"], (cfg["size"], cfg["size"]), cfg["fov"])


def _render_dirs():
    """Render cache: ``$HARNESS_RENDER_CACHE``, else ``<cache dir>/render``, else the renderer's default."""
    if os.environ.get("HARNESS_RENDER_CACHE"):
        return os.environ["HARNESS_RENDER_CACHE"]
    c = cache_dir()
    return os.path.join(c, "render") if c else None


def render(cfg):
    """The cached fisheye render of the task's scene through its true lens."""
    pose = cfg.get("pose")
    return render_fisheye(cfg["scene"], true_lens(cfg), spp=cfg["spp"], seed=cfg["seed"],
                          pose=None if pose in (None, "default") else pose,
                          cache_dir=_render_dirs(), effects=effects_of(cfg))


def load_image(path):
    img = read_image(path)
    img = img.astype(np.float32) / (np.float32(np.iinfo(img.dtype).max) if img.dtype.kind in "ui" else 1)
    if img.ndim == 3:
        img = img[..., ::-1].copy()  # BGR -> RGB
    return img


def _disk_cache(kind, key: dict, ext, produce, read, write):
    """Memoise ``produce()`` on disk under ``<cache dir>/<kind>/<hash of key and code version><ext>``:
    ``read(path)`` a stored value, ``write(value, path)`` a new one (to a unique temporary name, then
    renamed: a reader never sees half).  The code version (:func:`harness.runner.codeversion.code_version`)
    is part of the key, so a memo of other code is never used; an entry that does not load (truncated,
    corrupted) is computed again and replaced; ``produce()`` raising stores nothing."""
    root = cache_dir()
    if not root:
        return produce()
    d = os.path.join(root, kind)
    os.makedirs(d, exist_ok=True)
    p = os.path.join(d, f"{config_hash({'key': key, 'code': code_version()})}{ext}")
    if os.path.isfile(p):
        try:
            return read(p)
        except Exception:  # noqa: BLE001 - any entry that does not load is made again
            pass
    val = produce()
    tmp = f"{p}.{os.getpid()}.{secrets.token_hex(4)}.tmp{ext}"
    try:
        write(val, tmp)
        os.replace(tmp, p)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return val


def _read_json(path):
    with open(path) as fh:
        return json.load(fh)


def _write_json(val, path):
    with open(path, "w") as fh:
        json.dump(val, fh)


def _json_cache(kind, key: dict, produce):
    """Memoise ``produce()`` (JSON-able) on disk under the cache dir by ``key``."""
    return _disk_cache(kind, key, ".json", produce, _read_json, _write_json)


def _read_arrays(path):
    with np.load(path) as z:
        return tuple(z[f"a{i}"] for i in range(len(z.files)))


def _array_cache(kind, key: dict, produce):
    """Memoise ``produce()`` (a tuple of arrays) on disk under the cache dir by ``key`` (``.npz``)."""
    return _disk_cache(kind, key, ".npz", lambda: tuple(np.asarray(a) for a in produce()), _read_arrays,
                       lambda val, path: np.savez_compressed(path, **{f"a{i}": a for i, a in enumerate(val)}))


def oracle_memo(cfg):
    """The sweep's memo (:attr:`harness.runner.sweep.SweepCase.memo`) for a task's fisheye render: the
    oracle's still (``.npz``) and its pan flicker (JSON) shared by the tasks of every method."""
    image = image_key(cfg)

    def memo(kind, key, produce):
        full = {"image": image, **key}
        if kind == "oracle_still":
            return _array_cache(kind, full, produce)
        return _json_cache(kind, full, produce)

    return memo


def recover(cfg, solver, noise_px, lines="oracle", seed=0):
    """Calibrate the task's render with ``solver`` through :func:`solvers.pipeline.calibrate`;
    return (lens, diagnostics, fitted, held, curves)."""
    r = render(cfg)
    image, curves = None, None
    if lines == "oracle":
        curves = oracle.from_truth(r["truth.json"], sigma_px=noise_px, outlier_frac=cfg.get("outliers", 0.0), seed=seed)
    else:
        image = load_image(r["image.png"])
    # the truth is known here: the accuracy is measured, not estimated (observe=False)
    cal = pipeline.calibrate(image, curves=curves, solver=solver, circle=None, holdout=cfg.get("holdout", 0.2),
                             observe=False, seed=seed)
    return cal.lens, cal.diagnostics, cal.fitted, cal.held, cal.curves


# -- calibration ---------------------------------------------------------------
def task_calibration(cfg):
    truth = true_lens(cfg)
    t0 = time.perf_counter()
    est, diag, fit, held, curves = recover(cfg, cfg["solver"], cfg["noise_px"], cfg["lines"], cfg["curve_seed"])
    solve_time = diag.get("time_s", time.perf_counter() - t0)
    out = {"n_curves": len(curves), "n_fitted": len(fit), "n_held": 0 if held is None else len(held),
           "converged": bool(diag.get("converged", est is not None)), "reason": diag.get("reason"),
           "iterations": diag.get("iterations"), "solve_time_s": float(solve_time)}
    if est is None:
        raise RuntimeError(f"solver returned no lens: {diag.get('reason')}")
    e = accuracy.angular_error(truth, est)
    ea = accuracy.angular_error(truth, est, align_rotation=True)
    fam = family_of(cfg["solver"])
    if fam == "auto":  # the family the data chose
        fam = diag.get("family")
    floor = _json_cache("floor", {"lens": truth.to_dict(), "family": fam},
                        lambda: {k: v for k, v in accuracy.approximation_floor(truth, *best_member(truth, fam)).items() if k != "lens"})
    out.update({
        "centre_err_px": float(accuracy.centre_error_px(truth, est)),
        "mean_arcmin": e["mean"], "p95_arcmin": e["p95"], "max_arcmin": e["max"], "coverage": e["coverage"],
        "mean_aligned_arcmin": ea["mean"], "p95_aligned_arcmin": ea["p95"], "max_aligned_arcmin": ea["max"],
        "by_field_angle": e["by_field_angle"],
        "residual_fit_arcmin": accuracy.spherical_residual(est, fit),
        "residual_held_arcmin": accuracy.spherical_residual(est, held) if held is not None else None,
        "floor_arcmin": floor.get("mean"), "floor_p95_arcmin": floor.get("p95"),
        "recovered_lens": est.to_dict(),
    })
    return out


# -- circle --------------------------------------------------------------------
def task_circle(cfg):
    truth = true_lens(cfg)
    r = render(cfg)
    img = load_image(r["image.png"])
    cx, cy, R = truth.image_circle()
    t0 = time.perf_counter()
    m = cfg["method"]
    if m == "tangent":
        ecx, ecy, eR = circle.circle_tangent(img)
    elif m == "robust":
        ecx, ecy, eR = circle.circle_robust(img)[:3]
    elif m == "rac":
        ecx, ecy = _rac_from_render(r, img, cfg)
        eR = float("nan")
    else:
        raise ValueError(f"unknown circle method {m!r}; valid: {', '.join(CIRCLE_METHODS)}")
    secs = time.perf_counter() - t0
    artifacts = []
    if m == "robust":
        artifacts = _curves_artifact(cfg, img, (ecx, ecy, eR))
    return {"artifacts": artifacts, "centre_err_px": float(math.hypot(ecx - cx, ecy - cy)),
            "radius_err_px": float(abs(eR - R)) if math.isfinite(eR) else None,
            "est_cx": float(ecx), "est_cy": float(ecy), "est_r": float(eR) if math.isfinite(eR) else None,
            "true_cx": cx, "true_cy": cy, "true_r": R, "method_time_s": secs}


def _curves_artifact(cfg, img, circle_est):
    """The scene with its automatically extracted curves drawn, one colour per family."""
    import cv2

    p = artifact_path("curves", f"{cfg['scene']}_{cfg['lens']}_{cfg['size']}.png")
    if p is None:
        return []
    try:
        curves = extract_curves(img, circle=tuple(circle_est))
    except Exception as e:  # noqa: BLE001 - a picture is not worth failing the task
        return [{"section": "scenes", "path": None, "title": f"{cfg['scene']}: extraction failed: {e}"}]
    cv2.imwrite(p, draw_curves(img, curves))
    fams = len({int(f) for f in curves.families if f >= 0})
    return [{"section": "scenes", "path": p,
             "title": f"{cfg['scene']} ({cfg['lens']}, {cfg['size']} px): {len(curves)} extracted curves, "
                      f"{fams} families"}]


def _rac_from_render(r, img, cfg):
    """RAC centre from every board of a checker render, with *measured* corners:
    ``cv2.cornerSubPix`` started 1.5 px (uniform, seeded) off each true corner."""
    import cv2

    with open(r["truth.json"]) as fh:
        tj = json.load(fh)
    if not tj.get("boards"):
        raise RuntimeError(f"rac needs a checkerboard scene (truth has no boards); scene is {cfg['scene']}")
    g = to_grey(img)
    rng = np.random.default_rng(cfg.get("seed", 0))
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
    meas, bds = [], []
    for b in tj["boards"]:
        P = np.asarray(b["corners_world"], float)
        px = np.array([[np.nan if v is None else v for v in p] for p in b["corners_px"]], float)
        ok = np.all(np.isfinite(px), axis=1)
        if ok.sum() < 6:
            continue
        start = (px[ok] + rng.uniform(-1.5, 1.5, (ok.sum(), 2))).astype(np.float32).reshape(-1, 1, 2)
        meas.append(cv2.cornerSubPix(g, start, (3, 3), (-1, -1), crit).reshape(-1, 2).astype(float))
        bds.append(P[ok])
    if not meas:
        raise RuntimeError("no board has 6 visible corners")
    return rac_centre(meas, bds, init=(img.shape[1] / 2.0, img.shape[0] / 2.0))


# -- correction ----------------------------------------------------------------
def task_correction(cfg):
    truth = true_lens(cfg)
    r = render(cfg)
    image = load_image(r["image.png"])
    rd = _render_dirs()
    spp, seed = cfg["spp"], cfg["seed"]

    def reference(view):
        return load_image(render_view(cfg["scene"], view, lens=truth, spp=spp, seed=seed, cache_dir=rd)["image.png"])

    seq = ref_seq = None
    if cfg.get("frames", 0) >= 2:
        s = render_sequence(cfg["scene"], truth, frames=cfg["frames"], px_per_frame=cfg["motion_px"],
                            spp=spp, seed=seed, cache_dir=rd, out_dir=_seq_dir(cfg, None),
                            effects=effects_of(cfg))
        seq = np.stack([load_image(p) for p in _frame_paths(s, "fisheye")])

        def ref_seq(view):
            s2 = render_sequence(cfg["scene"], truth, frames=cfg["frames"], px_per_frame=cfg["motion_px"],
                                 view=view, spp=spp, seed=seed, cache_dir=rd, out_dir=_seq_dir(cfg, view))
            return np.stack([load_image(p) for p in _frame_paths(s2, "view")])

    recovered = {}
    src = cfg["lens_source"]
    if src != "true":
        key = image_key(cfg)
        key.update(solver=src, noise=cfg["calib_noise_px"])
        # a failed recovery raises and is not cached: --retry-failed computes it again
        spec = _json_cache("recovered", key, lambda: recover(cfg, src, cfg["calib_noise_px"])[0].to_dict())
        recovered[src] = lens.from_dict(spec)
    case = SweepCase(name=f"{cfg['scene']}/{cfg['lens']}", lens=truth, image=image, reference=reference,
                     sequence=seq, reference_sequence=ref_seq, recovered=recovered, view_kind=cfg["view"],
                     view_kwargs={"fov_deg": cfg["view_fov"]}, memo=oracle_memo(cfg))
    keep = src == "true" and cfg["scale"] in CROP_SCALES and cfg["method"] in CROP_METHODS
    # the ground truth's record, then this task's (lens source, method) only
    recs = sweep_step(case, cfg["scale"], [cfg["method"]], sources=[src], keep_images=keep)
    gt, mine = recs[0], recs[1:]
    if not mine:
        raise RuntimeError(gt.get("error") or "the sweep produced no record")
    rec = mine[0]
    if rec.get("error"):
        raise RuntimeError(rec["error"])
    artifacts = []
    if keep:
        group = f"{cfg['scene']}, {cfg['lens']}, {cfg['view']} {cfg['view_fov']:g} deg at {cfg['scale']:g}x"
        tag = f"{cfg['scene']}_{cfg['lens']}_{cfg['view']}_{cfg['scale']:g}"
        for label, im in (("ground truth", gt.get("_image")), (cfg["method"], rec.get("_image"))):
            p = artifact_path("crops", f"{tag}_{label.replace(' ', '_')}.png")
            if p is not None and im is not None:
                save_png(p, im)
                artifacts.append({"section": "crops", "group": group, "label": label, "path": p,
                                  "title": f"{group}: {label}"})
    fields = ("width", "height", *RECORDED["correction"], "seconds")
    # NaN is "not measured" for the diagnostics, but a failure for a gated metric (run_task says so)
    out = {k: rec.get(k) if k in GATED["correction"] and _is_nan(rec.get(k)) else _finite_or_none(rec.get(k))
           for k in fields if k in rec}
    out["artifacts"] = artifacts
    return out


def _frame_paths(seq, which):
    """Frame image paths of a render_sequence result (``fisheye`` or ``view``)."""
    frames = seq.get(which) if isinstance(seq, dict) else None
    if not frames:
        raise RuntimeError(f"render_sequence returned no {which} frames (keys: {sorted(seq)})")
    return [f["image.png"] for f in frames]


def _seq_dir(cfg, view):
    """Where a sequence's frames are laid out (under the cache, or a temporary folder)."""
    import tempfile

    key = {**image_key(cfg), "frames": cfg["frames"], "motion_px": cfg["motion_px"]}
    key["view"] = None if view is None else view.to_dict()
    root = cache_dir() or tempfile.gettempdir()
    return os.path.join(root, "sequences", config_hash(key))


# -- real photographs ----------------------------------------------------------
#: ``python -m harness calibrate PHOTO --out DIR``'s defaults (tests/test_real_photos.py holds them to the CLI's)
CALIBRATE_DEFAULTS = pipeline.COMMAND_DEFAULTS

#: the repository root: a ``[real]`` task's relative paths are resolved against it
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def repo_path(p: str) -> str:
    """``p`` resolved against :data:`REPO_ROOT` (absolute paths unchanged)."""
    return p if os.path.isabs(p) else os.path.normpath(os.path.join(REPO_ROOT, p))


def calibrate_photos(images, solver):
    """One lens from the photos of one camera, by the pipeline with the command line's defaults."""
    return pipeline.calibrate(images=images, solver=solver, **CALIBRATE_DEFAULTS)


def _one_line(e) -> str:
    return " ".join(str(e).split())[:500]


def task_real(cfg):
    base = {"n_photos": len(cfg["photos"]), "outcome": None, "exit_status": None, "reason": None, "flags": []}
    files = [*cfg["photos"], *[cfg[k] for k in ("calibration", "corners", "reference_photo") if cfg.get(k)]]
    missing = [p for p in files if not os.path.isfile(repo_path(p))]
    if missing:
        return {**base, "outcome": "skipped", "reason": f"absent: {', '.join(missing)}"}
    if cfg.get("calibration"):
        published = lens.load_ocamcalib(repo_path(cfg["calibration"]), fov_deg=cfg["calibration_fov"])
    else:  # no calibration published: the corners' refit is the reference
        published = reference_lens(cfg, reference_start(cfg))
    images = [pipeline.read_image(repo_path(p)) for p in cfg["photos"]]
    if SOLVERS[cfg["solver"]].input == "checkerboard views":
        rec = target_record(images, published, cfg["max_field_deg"], base)
    else:
        rec = photo_record(images, cfg["solver"], published, cfg["max_field_deg"], base)
    rec["reference"] = "published calibration" if cfg.get("calibration") else "the published corners' refit"
    if cfg.get("corners") and rec.get("recovered_lens"):
        ref = reference_lens(cfg, published) if cfg.get("calibration") else published
        rec.update(corner_scores(cfg, lens.from_dict(rec["recovered_lens"]), published, ref))
    return rec


def reference_start(cfg):
    """Where the refit of a camera without a published calibration starts: the OCamCalib member (the family
    OCamCalib fits) whose ``calibration_fov`` cone fills the image circle of ``reference_photo``."""
    im = pipeline.read_image(repo_path(cfg["reference_photo"]))
    c = circle.image_circle(im)
    h, w = im.shape[:2]
    if not c.confident:
        raise UsageError(f"{cfg['reference_photo']}: no image circle to start the corners' refit at ({c.reason})")
    return lens.MODELS["ocamcalib"].preset((w, h), cfg["calibration_fov"], (c.cx, c.cy), R=c.R)


def _file_digest(path) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha1(fh.read()).hexdigest()


def reference_lens(cfg, published):
    """The camera's published board corners refitted with outliers rejected
    (:func:`solvers.reference.fit_reference`, from the published lens), memoised by the corners file's
    contents and the published lens."""
    path = repo_path(cfg["corners"])
    key = {"corners": _file_digest(path), "published": published.to_dict()}
    fit = _json_cache("reference", key, lambda: reference.fit_reference(reference.read_corners(path),
                                                                          published).to_dict())
    return lens.from_dict(fit["lens"])


def corner_scores(cfg, est, published, ref):
    """A lens scored on the camera's published corners: against their refit ``ref`` (``mean_ref_px``,
    ``p95_ref_px``, :func:`metrics.accuracy.published_score`) and as the RMS reprojection error of the
    photos' own corners, each board's pose fitted (``board_rms_px``; the published lens's beside it)."""
    s = accuracy.published_score(ref, est, max_field_deg=cfg["max_field_deg"])
    views = reference.read_corners(repo_path(cfg["corners"]))
    mine = [views[i] for i in cfg.get("corner_views") or [] if i is not None and i < len(views)]

    def rms(lens_):
        if not mine:
            return None
        v = float(np.sqrt(np.mean(np.square(reference.board_residuals(lens_, mine)))))
        return v if math.isfinite(v) else None
    return {"mean_ref_px": s["mean_pub_px"], "p95_ref_px": s["p95_pub_px"], "board_rms_px": rms(est),
            "board_rms_published_px": rms(published), "n_board_views": len(mine)}


def target_record(images, published, max_field_deg, base):
    """OpenCV's target-based calibration on the photos' detected boards
    (:func:`solvers.opencv_baseline.calibrate_photos`), scored as :func:`photo_record` scores the line
    pipeline's lens: the figure a user of the camera would otherwise get.  It states no uncertainty
    (``target_based``: not counted in the coverage); too few boards is an exit 2, a lens valid over less
    than the field (its polynomial turns back) is flagged with the share of the disc it was scored on."""
    base = {**base, "target_based": True}
    t0 = time.perf_counter()
    try:
        est, diag = opencv_baseline.calibrate_photos(images)
    except USER_ERRORS as e:
        return {**base, "outcome": "error", "exit_status": 2, "reason": _one_line(e),
                "calibrate_s": time.perf_counter() - t0}
    secs = time.perf_counter() - t0
    if est is None:
        return {**base, "outcome": "error", "exit_status": 2, "reason": _one_line(diag.get("reason") or "no lens"),
                "calibrate_s": secs}
    score = accuracy.published_score(published, est, max_field_deg=max_field_deg)
    # a polynomial that turns back inside the field is cut there (build_lens): scored where it maps
    short = None if diag.get("converged") else (f"{diag.get('reason') or 'not converged'}; scored on "
                                                f"{100 * score['coverage_pub']:.0f} % of the disc")
    return {**base, "outcome": "flagged" if short else "ok", "exit_status": 3 if short else 0, "reason": short,
            "flags": [short] if short else [], "chosen_solver": "opencv_checker",
            "reprojection_rms_px": diag.get("reprojection_rms_px"), "n_views": diag.get("n_views"),
            "boards_per_photo": diag.get("boards_per_photo"), "calibrate_s": secs,
            "published_principal_point": list(published.principal_point), **score,
            "recovered_lens": est.to_dict()}


def task_realistic(cfg):
    """A render with lens and sensor effects treated as a photograph: the pipeline with the command line's
    defaults on its ``image.png`` (automatic circle, lines, families, flags), scored against the true lens
    exactly as a real photo is scored against its published calibration (:func:`photo_record`)."""
    r = render(cfg)
    truth = true_lens(cfg)
    rec = photo_record([pipeline.read_image(r["image.png"])], cfg["solver"], truth, cfg["max_field_deg"],
                       {"n_photos": 1, "outcome": None, "exit_status": None, "reason": None, "flags": []})
    cx, cy, R = truth.image_circle()[:3]
    if rec.get("circle_cx") is not None:
        rec["circle_radius_err_px"] = abs(rec["circle_r"] - float(R))
    rec["true_circle"] = [float(cx), float(cy), float(R)]
    rec["silent_failure"] = rec["outcome"] == "ok" and (rec.get("mean_pub_px") or 0.0) > SILENT_FAILURE_PX
    path = artifact_path("realistic", f"{cfg['scene']}-{cfg.get('pose', 'default')}-{cfg['lens']}-{cfg['size']}-{cfg['condition']}.png")
    if path and not os.path.exists(path):
        save_png(path, load_image(r["image.png"]))
    if path:
        rec["image_artifact"] = path
    return rec


#: an unflagged result worse than this (mean px against the truth) is a silent failure: the one outcome
#: the command must never give (issue 13's done-when: "never an unflagged result worse than 2 px")
SILENT_FAILURE_PX = 2.0


def photo_record(images, solver, published, max_field_deg, base):
    """One lens from ``images`` by the pipeline with the command line's defaults, scored against the
    ``published`` lens (a published calibration, or a render's truth) by
    :func:`metrics.accuracy.published_score`; a user error is recorded as the command's exit 2."""
    t0 = time.perf_counter()
    try:
        cal = calibrate_photos(images, solver)
    except USER_ERRORS as e:  # the command line's "error: ..." and exit code 2
        return {**base, "outcome": "error", "exit_status": 2, "reason": _one_line(e),
                "calibrate_s": time.perf_counter() - t0}
    secs = time.perf_counter() - t0
    # filled by the pipeline's checks (empty until they land): read defensively
    flags = [_one_line(f) for f in (getattr(cal, "flags", None) or [])]
    flagged = bool(getattr(cal, "flagged", bool(flags)))
    obs = dict(getattr(cal, "observability", None) or {})
    fam = np.asarray(cal.curves.families)
    cx, cy, R = (float(v) for v in cal.circle[:3]) if cal.circle is not None else (None, None, None)
    score = accuracy.published_score(published, cal.lens, circle=cal.circle, max_field_deg=max_field_deg)
    return {**base, "outcome": "flagged" if flagged else "ok", "exit_status": 3 if flagged else 0,
            "reason": "; ".join(flags) if flagged else None, "flags": flags,
            "circle_cx": cx, "circle_cy": cy, "circle_r": R, "circle_method": cal.circle_method,
            "n_curves": len(cal.curves), "n_families": len(set(fam[fam >= 0].tolist())),
            "families": {str(k): int(np.count_nonzero(fam == k)) for k in sorted(set(fam.tolist()))},
            "residual_rms_arcmin": cal.diagnostics.get("residual_rms_arcmin"),
            "chosen_solver": cal.diagnostics.get("chosen_solver", solver),
            "converged": cal.diagnostics.get("converged"),
            "rim_theta_deg": obs.get("rim_theta_deg"), "rim_theta_sigma_deg": obs.get("rim_theta_sigma_deg"),
            "stated_2sigma_px": obs.get("uncertainty_px_2sigma"),
            "observability": obs, "timings": dict(cal.timings), "calibrate_s": secs,
            "published_principal_point": list(published.principal_point),
            **score, "recovered_lens": cal.lens.to_dict()}


def _is_nan(v):
    return isinstance(v, float) and math.isnan(v)


def _finite_or_none(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else (1e308 if v > 0 else -1e308)
    return v


KINDS = {"calibration": task_calibration, "circle": task_circle, "correction": task_correction,
         "real": task_real, "realistic": task_realistic}
