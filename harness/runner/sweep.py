"""The scale sweep: every method at every output scale, scored against ground truth.

:func:`run_scale_sweep` corrects each case's fisheye image (and its
camera-motion sequence) at each output scale with each interpolation method,
once with the true lens and once with every recovered lens of the case, and
scores each output against the ground-truth render of the same view and
size: PSNR, SSIM (:mod:`.image`), the mosaic index (:mod:`.mosaic`) and the
flicker index (:mod:`.flicker`), each also as a ratio to the ground truth's
own value (1.0 = as clean as the true render).  Correcting with the true lens
isolates resampling error; the recovered lenses add calibration error.

A case (:class:`SweepCase`, or a dict of its fields) brings its own ground
truth through callables, ``reference(view) -> image`` and
``reference_sequence(view) -> frames``, so Mitsuba renders and the analytic
scenes of this module plug in alike.

Analytic ground truth (:class:`ProceduralScene`, :func:`analytic_case`): a
procedural radiance over ray directions, rendered by box-filtered stratified
supersampling — the fisheye through ``lens.unproject`` and a reference view
through ``view.rays_at`` with the same OpenCV pixel-centre convention — so
fisheye and reference are exact images of the same scene.  Camera motion
rotates the scene by a fixed small angle per frame.

Reading the flicker numbers (measured, see tests/test_metrics_validation.py):
on band-limited content (the zone plate) the excess formula isolates
temporal artefacts; on hard edges (the checkered room) it also charges the
correction for being blurrier than the truth (the truth blurred by half a
fisheye pixel, with no temporal artefact at all, scores 1.67 at 4x), which
``flicker_matched_ratio`` removes; that variant is meaningful only for a
registered correction (a badly wrong lens drives it to tens).  The excess
ignores change a correction *loses*: a blurry result can score 1.0 with a
poor PSNR, so read flicker beside PSNR.

Output scale: ``correction.view_at_scale`` (the centre magnification,
output pixels per fisheye pixel).  Correction: ``correction.correct``;
each can be replaced through the ``*_fn`` arguments.
"""
from __future__ import annotations

import csv
import json
import math
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from core import lens as _lens
from correction import METHODS, build_map, correct, view_at_scale
from metrics.flicker import flicker_index, flicker_index_matched, tof
from metrics.image import psnr, ssim
from metrics.mosaic import mosaic_details
from solvers import oracle, registry

SCALES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
GT = "ground_truth"

# ----------------------------------------------------------------------------
# analytic ground truth
# ----------------------------------------------------------------------------


def _rot(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    if axis == "z":
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    raise ValueError(f"axis must be x, y or z, got {axis!r}")


@dataclass(frozen=True)
class ProceduralScene:
    """A radiance over ray directions (camera frame), in ``[lo, hi]``.

    kinds:

    * ``checker`` — a room: each face of the unit cube around the camera
      carries a checkerboard of cell ``period`` (face coordinates
      ``(p, q) = (other two components) / |dominant component|``, so its
      edges are straight lines in space, as the renderer's line-grid walls);
    * ``lines`` — the same room with dark lines of width
      ``line_width * period`` on a bright ground (a line grid);
    * ``zoneplate`` — ``0.5 + 0.5 cos(pi k theta^2)`` in the angle ``theta``
      from the optical axis: local frequency ``k theta`` cycles per radian,
      every frequency up to the fisheye's Nyquist limit.

    ``rotation`` (3x3) turns the scene: the radiance of ray ``d`` is that of
    ``rotation.T @ d`` in the unrotated scene.
    """

    kind: str = "checker"
    period: float = 0.1
    line_width: float = 0.2
    k: float = 20.0
    lo: float = 0.1
    hi: float = 0.9
    rotation: tuple | None = None

    def __post_init__(self):
        if self.kind not in ("checker", "lines", "zoneplate"):
            raise ValueError(f"unknown procedural scene {self.kind!r}; valid: checker, lines, zoneplate")

    def posed(self, yaw=0.11, pitch=0.07, roll=0.05) -> "ProceduralScene":
        """This scene in a generic pose (radians about y, x, z), so that no scene
        edge lines up with the image axes or the pixel grid of a centred lens."""
        return self.rotated("z", roll).rotated("x", pitch).rotated("y", yaw)

    def rotated(self, axis: str, angle_rad: float) -> "ProceduralScene":
        """This scene turned by ``angle_rad`` about camera ``axis`` (after its own rotation)."""
        R = _rot(axis, angle_rad) @ (np.eye(3) if self.rotation is None else np.asarray(self.rotation))
        d = dict(self.__dict__)
        d["rotation"] = tuple(map(tuple, R))
        return ProceduralScene(**d)

    def radiance(self, d) -> np.ndarray:
        """Radiance ``(N,)`` of unit rays ``d (N, 3)`` (NaN rays give ``lo``)."""
        d = np.asarray(d, np.float64)
        if self.rotation is not None:
            d = d @ np.asarray(self.rotation)  # = (R.T @ d.T).T
        if self.kind == "zoneplate":
            th = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
            t = 0.5 + 0.5 * np.cos(math.pi * self.k * th * th)
        else:
            d = np.where(np.isfinite(d), d, 0.0)
            x, y, z = d[:, 0], d[:, 1], d[:, 2]
            ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
            on_x = (ax >= ay) & (ax >= az)
            on_y = ~on_x & (ay >= az)
            n = np.maximum(np.maximum(ax, ay), np.maximum(az, 1e-300))
            # face coordinates: the two other components (cyclic order) over the dominant one
            p = np.where(on_x, y, np.where(on_y, z, x)) / n
            q = np.where(on_x, z, np.where(on_y, x, y)) / n
            a = np.where(on_x, 0, np.where(on_y, 1, 2))
            if self.kind == "checker":
                sgn = np.where(on_x, x, np.where(on_y, y, z)) > 0
                par = (np.floor(p / self.period) + np.floor(q / self.period) + a + sgn) % 2
                t = par.astype(np.float64)
            else:
                fp = (p / self.period) % 1.0
                fq = (q / self.period) % 1.0
                t = 1.0 - ((fp < self.line_width) | (fq < self.line_width)).astype(np.float64)
        out = self.lo + (self.hi - self.lo) * t
        return np.where(np.isfinite(out), out, self.lo)


def supersample(radiance, rays_at, width, height, spp_side) -> np.ndarray:
    """Box-filtered render ``(h, w)``: the mean of ``spp_side^2`` stratified samples per pixel.

    ``rays_at(u, v) -> (rays (..., 3), ok (...))`` for float pixel coords;
    sample ``(i, j)`` of pixel ``(u, v)`` is at ``u + (i + 0.5) / s - 0.5``
    (OpenCV centres, the pixel spans ``[u - 0.5, u + 0.5]``).  Samples
    without a valid ray contribute 0 (black outside a fisheye's circle).
    """
    s = int(spp_side)
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    acc = np.zeros(u.size)
    offs = (np.arange(s) + 0.5) / s - 0.5
    for oy in offs:
        for ox in offs:
            d, ok = rays_at((u + ox).ravel(), (v + oy).ravel())
            d = np.asarray(d).reshape(-1, 3)
            ok = np.asarray(ok, bool).ravel()
            acc += np.where(ok, radiance(np.where(ok[:, None], d, 0.0)), 0.0)
    return (acc / (s * s)).reshape(height, width)


def centre_focal(lens) -> float:
    """Fisheye pixels per radian at the principal point (mean of x and y)."""
    h = 1e-5
    px, ok = lens.project(np.array([[math.sin(h), 0, math.cos(h)], [0, math.sin(h), math.cos(h)],
                                    [0, 0, 1.0]]))
    return float(0.5 * (abs(px[0, 0] - px[2, 0]) + abs(px[1, 1] - px[2, 1])) / h)


def render_fisheye(scene: ProceduralScene, lens, spp_side=4) -> np.ndarray:
    """The fisheye image of ``scene`` through ``lens`` (``lens.image_size``)."""
    w, h = lens.image_size

    def rays_at(u, v):
        return lens.unproject(np.stack([u, v], 1))

    return supersample(scene.radiance, rays_at, w, h, spp_side)


def view_scale(lens, view) -> float:
    """Output pixels per fisheye pixel at the view centre (angular pixel sizes compared)."""
    cx, cy = view.centre
    d, _ = view.rays_at(np.array([cx - 0.5, cx + 0.5, cx]), np.array([cy, cy, cy]))
    ang = math.acos(max(-1.0, min(1.0, float(np.dot(d[0], d[1])))))
    return (1.0 / centre_focal(lens)) / ang


def render_view(scene: ProceduralScene, view, spp_side=4) -> np.ndarray:
    """The ground-truth render of ``view`` (``view.rays_at``) of ``scene``."""
    return supersample(scene.radiance, view.rays_at, view.width, view.height, spp_side)


def auto_spp_side(scale, fine=4, lo=2, hi=16) -> int:
    """Samples per side for a reference at ``scale``: ``fine`` per fisheye pixel, clipped."""
    return int(min(hi, max(lo, math.ceil(fine / max(scale, 1e-6)))))


# ----------------------------------------------------------------------------
# cases
# ----------------------------------------------------------------------------


@dataclass
class SweepCase:
    """One scene seen by one true lens, with its ground truth.

    Attributes
    ----------
    name : case label in the records.
    lens : the true lens (``core.lens`` model).
    image : fisheye image ``(h, w[, c])`` float in [0, 1].
    reference : ``reference(view) -> image`` (or ``(image, valid)``), the
        ground-truth render of ``view`` at its size.
    sequence : optional fisheye frames ``(T, h, w[, c])`` of a camera motion.
    reference_sequence : ``reference_sequence(view) -> frames`` of the same
        motion seen through ``view`` (needed with ``sequence``).
    recovered : ``{source name: lens}`` recovered lenses (e.g. ``paper``,
        ``extension``); each is swept beside ``true``.
    view_kind, view_kwargs : the output view (``correction.view_at_scale``).
    pan_frames, pan_step_deg : optional view-pan sequence over the still
        ``image``: frame ``t`` has yaw ``+ t * pan_step_deg`` (the reference
        is ``reference`` of each panned view).  0 frames = none.
    pan_sources : lens sources that get the pan sequence (default only ``true``:
        the pan measures the resampler, e.g. fixed-point against float maps).
    meta : free-form labels copied into every record (scene, lens model).
    """

    name: str
    lens: object
    image: np.ndarray
    reference: Callable
    sequence: np.ndarray | None = None
    reference_sequence: Callable | None = None
    recovered: dict = field(default_factory=dict)
    view_kind: str = "perspective"
    view_kwargs: dict = field(default_factory=lambda: {"fov_deg": 90.0})
    pan_frames: int = 0
    pan_step_deg: float = 0.0
    pan_sources: tuple = ("true",)
    meta: dict = field(default_factory=dict)


def analytic_case(name, lens, scene: ProceduralScene, *, spp_fisheye=4, n_frames=6, step_px=0.1,
                  axis="y", pan_frames=0, pan_step_px=0.01, recovered=None, view_kind="perspective",
                  view_kwargs=None, ref_fine=4) -> SweepCase:
    """A :class:`SweepCase` with exact procedural ground truth.

    The camera motion turns the scene about ``axis`` by ``step_px / f`` rad
    per frame (``f`` = fisheye px per radian at the centre: ``step_px``
    fisheye pixels at the centre); the pan turns the view by ``pan_step_px``
    fisheye pixels per frame.  References are supersampled with
    :func:`auto_spp_side` (``ref_fine`` samples per fisheye pixel).
    """
    f = centre_focal(lens)
    step = step_px / f
    frames = [scene.rotated(axis, t * step) for t in range(n_frames)] if n_frames >= 2 else []

    def spp(view):
        return auto_spp_side(view_scale(lens, view), fine=ref_fine)

    def reference(view):
        return render_view(scene, view, spp(view))

    def reference_sequence(view):
        s = spp(view)
        return np.stack([render_view(sc, view, s) for sc in frames])

    seq = np.stack([render_fisheye(sc, lens, spp_fisheye) for sc in frames]) if frames else None
    return SweepCase(name=name, lens=lens, image=render_fisheye(scene, lens, spp_fisheye), reference=reference,
                     sequence=seq, reference_sequence=reference_sequence if frames else None,
                     recovered=dict(recovered or {}), view_kind=view_kind,
                     view_kwargs=dict(view_kwargs or {"fov_deg": 90.0}), pan_frames=int(pan_frames),
                     pan_step_deg=math.degrees(pan_step_px / f),
                     meta={"scene": scene.kind, "lens_model": lens.name})


def recover_lenses(lens, solvers=("paper", "paper+manhattan"), sigma_px=0.1, seed=0) -> dict:
    """``{solver: recovered lens}`` from oracle line images of a synthetic room seen by ``lens``.

    The curves are ``solvers.oracle.synthetic_room(lens)`` with Gaussian
    noise ``sigma_px`` (``from_truth``); each solver runs through
    ``solvers.registry.solve``.  A solver that yields no lens is left out;
    its diagnostics reason is returned under ``"_failed"``.
    """

    curves = oracle.from_truth(oracle.synthetic_room(lens), sigma_px=sigma_px, seed=seed)
    out, failed = {}, {}
    for name in solvers:
        res = registry.solve(name, curves=curves)
        if res.lens is None:
            failed[name] = str(res.diagnostics.get("reason", "no lens"))
        else:
            out[name] = res.lens
    if failed:
        out["_failed"] = failed
    return out


def default_cases(models=("equidistant", "equisolid"), size=192, n_frames=6, pan_frames=6, recover=True,
                  solvers=("paper", "paper+manhattan"), sigma_px=0.1, seed=0) -> list[SweepCase]:
    """The issue's analytic sweep cases: each lens model x (zone plate, checkered room).

    ``size`` x ``size`` fisheye (185 deg presets), camera motion of 0.1
    fisheye px per frame, a view pan of 0.01 px per frame, and (``recover``)
    the lenses recovered by ``solvers`` (:func:`recover_lenses`: the paper's
    exact solver and the well-posed extension) for each true lens.
    """

    cases = []
    for model in models:
        lens = _lens.preset(model, image_size=(size, size))
        rec = recover_lenses(lens, solvers, sigma_px, seed) if recover else {}
        for scene in (ProceduralScene("zoneplate", k=20).posed(), ProceduralScene("checker", period=0.1).posed()):
            cases.append(analytic_case(f"{model}/{scene.kind}", lens, scene, n_frames=n_frames, step_px=0.1,
                                       pan_frames=pan_frames, pan_step_px=0.01, recovered=rec))
    return cases


# ----------------------------------------------------------------------------
# correction backend
# ----------------------------------------------------------------------------

def get_map(lens, view):
    """``(map_x, map_y, valid)`` float32/bool of ``view`` on ``lens`` (``correction.build_map``)."""

    m = build_map(lens, view)
    return m.map_x, m.map_y, m.valid


def get_view(lens, kind, scale, **kw):
    """The output view of ``kind`` at output ``scale`` (``correction.view_at_scale``)."""

    return view_at_scale(lens, kind, scale, **kw)


def correct_image(image, lens, view, method):
    """``correction.correct(image, lens, view, method)`` as float64 ``(out, valid)``."""

    out, ok = correct(image, lens, view, method)
    return np.asarray(out, np.float64), np.asarray(ok, bool)


def default_methods() -> tuple:
    """Every method of ``correction.METHODS``."""

    return tuple(METHODS)


# ----------------------------------------------------------------------------
# the sweep
# ----------------------------------------------------------------------------


def _as_case(c) -> SweepCase:
    return c if isinstance(c, SweepCase) else SweepCase(**c)


def _ref(out):
    if isinstance(out, tuple):
        return np.asarray(out[0], np.float64), np.asarray(out[1], bool)
    a = np.asarray(out, np.float64)
    return a, None


def _and(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return a & b


def _with_yaw(view, yaw):
    import dataclasses

    return dataclasses.replace(view, yaw=yaw)


def _gt_floor(ref, ref_ok, seq_gt, map_true):
    """The ground truth's own values: its mosaic index (on the true lens's cells) and mean frame change."""
    mx, my, ok = map_true
    mos = mosaic_details(ref, (mx, my), _and(ok, ref_ok))
    rec = {"mosaic": mos["index"], "boundary_fraction": mos["boundary_fraction"],
           "magnification_median": mos["median_magnification"]}
    if seq_gt is not None:
        rec["flicker_gt_change"] = flicker_index(seq_gt, seq_gt, ok)["gt_change"]
    return rec


def _score(out, out_ok, ref, ref_ok, mapping, floor):
    mx, my, ok = mapping
    valid = _and(_and(out_ok, ok), ref_ok)
    mos = mosaic_details(out, (mx, my), valid)
    r = {"psnr": psnr(out, ref, valid), "ssim": ssim(out, ref, valid), "mosaic": mos["index"],
         "mosaic_ceiling": mos["ceiling"], "n_valid": int(valid.sum())}
    g = floor["mosaic"]
    r["mosaic_ratio"] = r["mosaic"] / g if (g and math.isfinite(g)) else float("nan")
    return r


def run_scale_sweep(cases, scales=SCALES, methods=None, out_dir=None, progress=True, *,
                    correct_fn=None, view_fn=None, map_fn=None, keep_images=False, with_tof=False) -> list[dict]:
    """Sweep cases x lens sources x scales x methods; one flat record each.

    Parameters
    ----------
    cases : iterable of :class:`SweepCase` (or dicts of its fields).
    scales : output scales (centre magnification, ``correction`` definition).
    methods : interpolation method names (default: every ``correction.METHODS``).
    out_dir : if given, ``records.json``, ``records.csv`` and ``table.md`` are
        written there.
    progress : a tqdm bar over the (case, scale) steps.
    correct_fn, view_fn, map_fn : overrides of :func:`correct_image`
        ``(image, lens, view, method) -> (out, valid)``, :func:`get_view`
        ``(lens, kind, scale, **kw) -> View`` and :func:`get_map`
        ``(lens, view) -> (map_x, map_y, valid)``.
    keep_images : bool or callable ``(case, lens_source, method, scale) -> bool``:
        keep the images the figures use in the (selected) records, as
        ``_image`` (the output, or the reference for ``ground_truth``),
        ``_frames`` and ``_pan_frames`` (sequences); not written to disk.
        Large sweeps should select (a whole sweep's frames do not fit in memory).
    with_tof : also compute tOF (:func:`metrics.flicker.tof`) per record.

    Returns
    -------
    list of dict.  Per (case, lens source, method, scale): ``case``,
    ``lens_source`` (``true`` or a recovered name), ``method``, ``scale``,
    ``width``, ``height``, ``psnr``, ``ssim``, ``mosaic``, ``mosaic_gt``,
    ``mosaic_ratio``, ``flicker`` (excess), ``flicker_gt_change``,
    ``flicker_ratio``, ``flicker_matched_ratio`` (blur-matched variant),
    ``pan_flicker_ratio``, ``seconds``, ``error`` (None or
    the error text: a failing step is recorded and the sweep goes on), plus
    the case's ``meta``.  One ``method = ground_truth`` record per (case,
    scale) holds the floors.
    """
    methods = tuple(methods) if methods is not None else default_methods()
    correct_fn = correct_fn or correct_image
    view_fn = view_fn or get_view
    map_fn = map_fn or get_map
    cases = [_as_case(c) for c in cases]
    if not callable(keep_images):
        keep_images = (lambda *a, _k=bool(keep_images): _k)
    records = []
    steps = [(c, s) for c in cases for s in scales]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(steps), desc="scale sweep", unit="step")
    for case, scale in steps:
        records.extend(_sweep_step(case, scale, methods, correct_fn, view_fn, map_fn, keep_images, with_tof))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    if out_dir is not None:
        write_records(records, out_dir)
    return records


def _base(case, scale, view=None):
    r = {"case": case.name, **case.meta, "scale": float(scale)}
    if view is not None:
        r.update(width=int(view.width), height=int(view.height))
    return r


def _sweep_step(case, scale, methods, correct_fn, view_fn, map_fn, keep, with_tof):
    t0 = time.perf_counter()
    try:
        view = view_fn(case.lens, case.view_kind, scale, **case.view_kwargs)
        ref, ref_ok = _ref(case.reference(view))
        map_true = map_fn(case.lens, view)
        seq_gt = None
        if case.sequence is not None and case.reference_sequence is not None:
            seq_gt = np.asarray(case.reference_sequence(view), np.float64)
        pan_views, pan_gt = [], None
        if case.pan_frames >= 2 and case.pan_step_deg:
            pan_views = [_with_yaw(view, view.yaw + t * case.pan_step_deg) for t in range(case.pan_frames)]
            pan_gt = np.stack([_ref(case.reference(v))[0] for v in pan_views])
        floor = _gt_floor(ref, ref_ok, seq_gt, map_true)
    except Exception as e:  # noqa: BLE001 - recorded, the sweep goes on
        return [{**_base(case, scale), "lens_source": "true", "method": GT, "error": _err(e),
                 "seconds": time.perf_counter() - t0}]
    nan = float("nan")
    gt = {**_base(case, scale, view), "lens_source": "true", "method": GT, "psnr": float("inf"), "ssim": 1.0,
          "mosaic": floor["mosaic"], "mosaic_gt": floor["mosaic"], "mosaic_ratio": 1.0,
          "magnification_median": floor["magnification_median"],
          "flicker": 0.0 if seq_gt is not None else nan,
          "flicker_gt_change": floor.get("flicker_gt_change", nan),
          "flicker_ratio": 1.0 if seq_gt is not None else nan,
          "flicker_matched_ratio": 1.0 if seq_gt is not None else nan,
          "pan_flicker_ratio": 1.0 if pan_gt is not None else nan,
          "seconds": time.perf_counter() - t0, "error": None}
    if keep(case.name, "true", GT, scale):
        gt.update(_image=ref, _frames=seq_gt, _pan_frames=pan_gt)
    out = [gt]
    for src, lens in [("true", case.lens), *((k, v) for k, v in case.recovered.items() if not k.startswith("_"))]:
        out.extend(_sweep_source(case, scale, view, src, lens, methods, ref, ref_ok, seq_gt, pan_views, pan_gt,
                                 floor, map_true if src == "true" else None, correct_fn, map_fn, keep, with_tof))
    return out


def _sweep_source(case, scale, view, src, lens, methods, ref, ref_ok, seq_gt, pan_views, pan_gt, floor,
                  mapping, correct_fn, map_fn, keep, with_tof):
    """The records of one lens source at one scale (every method)."""
    nan = float("nan")
    recs = {m: {**_base(case, scale, view), "lens_source": src, "method": m, "mosaic_gt": floor["mosaic"],
                "flicker_gt_change": floor.get("flicker_gt_change", nan),
                "magnification_median": floor["magnification_median"], "flicker": nan, "flicker_ratio": nan,
                "flicker_matched_ratio": nan, "pan_flicker_ratio": nan, "error": None, "seconds": 0.0} for m in methods}
    try:
        if mapping is None:
            mapping = map_fn(lens, view)
    except Exception as e:  # noqa: BLE001
        for r in recs.values():
            r["error"] = _err(e)
        return list(recs.values())
    keep_m = {m: bool(keep(case.name, src, m, scale)) for m in methods}
    blur_cache = {}  # blurred GT first frames, shared by the methods of this lens source (same mask)
    for m, rec in recs.items():
        t1 = time.perf_counter()
        try:
            img, ok = correct_fn(case.image, lens, view, m)
            rec.update(_score(img, ok, ref, ref_ok, mapping, floor))
            if seq_gt is not None:
                frames = np.stack([correct_fn(f, lens, view, m)[0] for f in case.sequence])
                fl = flicker_index(frames, seq_gt, mapping[2])
                fm = flicker_index_matched(frames, seq_gt, mapping[2], cache=blur_cache)
                rec.update(flicker=fl["excess"], flicker_change=fl["hat_change"], flicker_ratio=fl["ratio"],
                           flicker_change_ratio=fl["hat_change"] / fl["gt_change"] if fl["gt_change"] else nan,
                           flicker_matched_ratio=fm["ratio"], flicker_matched_sigma=fm["sigma"])
                if with_tof:
                    rec.update(tof=tof(frames, seq_gt, mapping[2])["tof"])
                if keep_m[m]:
                    rec["_frames"] = frames
            if keep_m[m]:
                rec["_image"] = img
        except Exception as e:  # noqa: BLE001 - recorded, the sweep goes on
            rec["error"] = _err(e)
        rec["seconds"] += time.perf_counter() - t1
    if pan_gt is not None and src in case.pan_sources:
        _pan(case, lens, pan_views, pan_gt, recs, correct_fn, map_fn, keep_m)
    return list(recs.values())


def _pan(case, lens, views, pan_gt, recs, correct_fn, map_fn, keep):
    """Pan flicker: the still image corrected through each panned view (views outer, so maps are reused)."""
    live = [m for m, r in recs.items() if r["error"] is None]
    frames = {m: [] for m in live}
    t1 = time.perf_counter()
    try:
        valid = []
        for v in views:
            valid.append(map_fn(lens, v)[2])
            for m in list(live):
                try:
                    frames[m].append(correct_fn(case.image, lens, v, m)[0])
                except Exception as e:  # noqa: BLE001
                    recs[m]["error"] = _err(e)
                    live.remove(m)
        valid = np.stack(valid)
    except Exception as e:  # noqa: BLE001
        for m in live:
            recs[m]["error"] = _err(e)
        return
    for m in live:
        pf = np.stack(frames[m])
        fl = flicker_index(pf, pan_gt, valid)
        recs[m].update(pan_flicker=fl["excess"], pan_flicker_gt_change=fl["gt_change"], pan_flicker_ratio=fl["ratio"])
        if keep[m]:
            recs[m]["_pan_frames"] = pf
    dt = (time.perf_counter() - t1) / max(1, len(live))
    for m in live:
        recs[m]["seconds"] += dt


def _err(e) -> str:
    tb = traceback.extract_tb(e.__traceback__)
    where = f" ({Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
    return f"{type(e).__name__}: {e}{where}"


# ----------------------------------------------------------------------------
# output
# ----------------------------------------------------------------------------

TABLE_COLUMNS = ("psnr", "ssim", "mosaic", "mosaic_ratio", "flicker", "flicker_ratio", "flicker_matched_ratio",
                 "pan_flicker_ratio")


def public(rec: dict) -> dict:
    """A record without its in-memory image entries (keys starting with ``_``)."""
    return {k: v for k, v in rec.items() if not k.startswith("_")}


def write_records(records, out_dir) -> Path:
    """Write ``records.json``, ``records.csv`` and ``table.md`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    recs = [public(r) for r in records]

    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return str(v)
        if isinstance(v, (np.floating, np.integer)):
            return clean(v.item())
        return v

    (out / "records.json").write_text(json.dumps([{k: clean(v) for k, v in r.items()} for r in recs], indent=1))
    keys = []
    for r in recs:
        keys.extend(k for k in r if k not in keys)
    with open(out / "records.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in recs:
            w.writerow({k: clean(r.get(k, "")) for k in keys})
    (out / "table.md").write_text(format_report(recs))
    return out


def load_records(path) -> list[dict]:
    """Records from a ``records.json`` written by :func:`write_records` (``"inf"``/``"nan"`` back to floats)."""
    p = Path(path)
    if p.is_dir():
        p = p / "records.json"

    def num(v):
        return float(v) if v in ("inf", "-inf", "nan") else v

    return [{k: num(v) for k, v in r.items()} for r in json.loads(p.read_text())]


def format_report(records, goal=1.1) -> str:
    """Markdown: per lens source, the table and best-method summary over all cases, then per scene."""
    parts = []
    sources = []
    for r in records:
        if r.get("lens_source") and r["lens_source"] not in sources:
            sources.append(r["lens_source"])
    scenes = sorted({r["scene"] for r in records if r.get("scene")})
    for src in sources:
        groups = [("all cases", records)]
        if len(scenes) > 1:
            groups += [(f"scene {sc}", [r for r in records if r.get("scene") == sc]) for sc in scenes]
        for label, recs in groups:
            recs = [r for r in recs if r.get("lens_source") == src or r.get("method") == GT]
            if src != "true":
                recs = [r for r in recs if r.get("method") != GT] + [
                    {**r, "lens_source": src} for r in recs if r.get("method") == GT]
            parts.append(f"## {src} lens, {label}\n\n" + format_table(recs, src) + "\n\n"
                         + format_best(recs, src, goal))
    return "\n\n".join(parts) + "\n"


def _fmt(v, nd=3):
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return "—"
        if math.isinf(v):
            return "∞"
        return f"{v:.{nd}f}"
    return str(v)


def _mean(vals):
    vals = [v for v in vals if isinstance(v, (int, float)) and math.isfinite(v)]
    return float(np.mean(vals)) if vals else float("nan")


def aggregate(records, lens_source="true", keys=TABLE_COLUMNS) -> dict:
    """``{(method, scale): {key: mean over cases}}`` for successful records of ``lens_source``."""
    groups = {}
    for r in records:
        if r.get("error") or r.get("lens_source") != lens_source:
            continue
        groups.setdefault((r["method"], r["scale"]), []).append(r)
    return {k: {c: _mean([r.get(c) for r in g]) for c in keys} | {"n": len(g)} for k, g in groups.items()}


def format_table(records, lens_source="true") -> str:
    """Markdown table, method x scale, of the metric means over cases (and their ratios to GT)."""
    agg = aggregate(records, lens_source)
    methods = []
    for (m, _s) in agg:
        if m not in methods:
            methods.append(m)
    scales = sorted({s for (_m, s) in agg})
    lines = [f"lens source: {lens_source} (mean over {max((v['n'] for v in agg.values()), default=0)} case(s))", "",
             "| method | scale | PSNR dB | SSIM | mosaic | mosaic/GT | flicker | flicker ratio | blur-matched | "
             "pan flicker ratio |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for m in methods:
        for s in scales:
            a = agg.get((m, s))
            if a is None:
                continue
            lines.append(f"| {m} | {s:g} | {_fmt(a['psnr'], 2)} | {_fmt(a['ssim'])} | {_fmt(a['mosaic'])} | "
                         f"{_fmt(a['mosaic_ratio'])} | {_fmt(a['flicker'], 4)} | {_fmt(a['flicker_ratio'])} | "
                         f"{_fmt(a['flicker_matched_ratio'])} | {_fmt(a['pan_flicker_ratio'])} |")
    errs = [r for r in records if r.get("error")]
    if errs:
        lines += ["", f"{len(errs)} failed step(s):"]
        lines += [f"- {r['case']} {r.get('lens_source')} {r.get('method')} x{r['scale']:g}: {r['error']}"
                  for r in errs[:20]]
    return "\n".join(lines)


def best_per_scale(records, lens_source="true") -> dict:
    """Per scale: the method with the lowest max(mosaic ratio, flicker ratio), and both ratios."""
    agg = aggregate(records, lens_source)
    out = {}
    for (m, s), a in agg.items():
        if m == GT:
            continue
        worst = max((v for v in (a["mosaic_ratio"], a["flicker_ratio"]) if math.isfinite(v)), default=float("nan"))
        if not math.isfinite(worst):
            continue
        if s not in out or worst < out[s]["worst"]:
            out[s] = {"method": m, "worst": worst, "mosaic_ratio": a["mosaic_ratio"],
                      "flicker_ratio": a["flicker_ratio"], "psnr": a["psnr"], "ssim": a["ssim"]}
    return dict(sorted(out.items()))


def format_best(records, lens_source="true", goal=1.1) -> str:
    """Markdown: the best method per scale against the goal (both ratios <= ``goal``)."""
    lines = [f"Best method per scale ({lens_source} lens), goal: both ratios <= {goal:g}", "",
             "| scale | method | mosaic/GT | flicker ratio | meets goal |", "|---:|---|---:|---:|---|"]
    for s, b in best_per_scale(records, lens_source).items():
        meets = "yes" if b["worst"] <= goal else "no"
        lines.append(f"| {s:g} | {b['method']} | {_fmt(b['mosaic_ratio'])} | {_fmt(b['flicker_ratio'])} | {meets} |")
    return "\n".join(lines)


__all__ = ["SweepCase", "ProceduralScene", "analytic_case", "run_scale_sweep", "render_fisheye", "render_view",
           "supersample", "centre_focal", "view_scale", "auto_spp_side", "correct_image", "default_methods",
           "get_map", "get_view", "write_records", "load_records", "format_report", "format_table", "format_best", "best_per_scale", "aggregate",
           "public", "recover_lenses", "default_cases", "SCALES", "GT"]
