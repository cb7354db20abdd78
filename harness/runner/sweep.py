"""The scale sweep: every method at every output scale, scored against ground truth.

:func:`run_scale_sweep` corrects each case's fisheye image (and its
camera-motion sequence) at each output scale with each interpolation method,
once with the true lens and once with every recovered lens of the case (or
the ``sources`` asked for), and scores each output: PSNR and SSIM
(:mod:`metrics.image`) against the ground-truth render of the same view and
size (end-to-end quality) and against the oracle resampler's output of the
same fisheye image (``psnr_oracle``, ``ssim_oracle``: the resampler's own
error, :mod:`correction.oracle`), the mosaic index (:mod:`metrics.mosaic`,
also as a ratio to the ground truth's own value), and the sub-pixel pan
flicker (:func:`metrics.flicker.subpixel_flicker` over :func:`pan_views`:
``flicker`` = F, ``flicker_oracle`` = the oracle's F on the same pan,
``flicker_ratio`` = their ratio, 1.0 = as steady as resampling can be
without blurring; meaningful below 1x).  The method ``oracle`` (:data:`ORACLE`,
not one of ``correction.METHODS``) is the oracle's own record: its still
against the truth (``psnr``, ``ssim``, mosaic) and its pan F.
Correcting with the true lens isolates resampling error; the recovered
lenses add calibration error.

This module is the loop only.  Correction is ``correction.correct`` (output
scale: ``correction.view_at_scale``), the magnification the mosaic index
needs is ``correction.magnification``; procedural ground truth is
``correction.synthetic`` (the analytic cases of the tests); records are
written, tabulated and drawn by :mod:`reports` (each record carries
``kind = "correction"`` and a ``status``, as a task's does).

A case (:class:`SweepCase`, or a dict of its fields) brings its own ground
truth through callables, ``reference(view) -> image`` and
``reference_sequence(view) -> frames``, so Mitsuba renders and procedural
scenes plug in alike.

The older ground-truth-sequence diagnostics stay where a case brings a
camera-motion sequence (``flicker_excess``, ``flicker_excess_ratio``,
``flicker_matched_ratio``) or a perspective pan (``pan_excess_ratio``):
the excess formula of :func:`metrics.flicker.flicker_index`, which charges
blur (the truth blurred by half a fisheye pixel, with no temporal artefact
at all, scores 1.67 at 4x on hard edges; tests/test_metrics_validation.py).
"""
from __future__ import annotations

import dataclasses
import math
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from correction import METHODS, build_map, correct, magnification, oracle_correct, oracle_factor, view_at_scale
from metrics.flicker import flicker_index, flicker_index_matched, subpixel_flicker, tof
from metrics.image import psnr, ssim
from metrics.mosaic import mosaic_details

SCALES = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
GT = "ground_truth"
#: the oracle resampler's own record (``correction.oracle``; a method of the sweep, not of ``correct``)
ORACLE = "oracle"
ORACLE_KERNEL = "lanczos2"
#: the flicker pan: frames (steps of 1/N output px), view kind and extent (deg), largest width (px)
PAN_STEPS = 15
PAN_VIEW = {"kind": "equirect", "fov_deg": 120.0, "vfov_deg": 60.0}
PAN_MAX_WIDTH = 256


def pan_views(lens, scale, steps=PAN_STEPS, kind=PAN_VIEW["kind"], fov_deg=PAN_VIEW["fov_deg"],
              vfov_deg=PAN_VIEW["vfov_deg"], max_width=PAN_MAX_WIDTH) -> list:
    """The ``steps`` views of the flicker pan at output ``scale`` (for :func:`metrics.flicker.subpixel_flicker`).

    An equirect (or cylindrical) view with pitch = roll = 0 centred on the
    optical axis, ``fov_deg`` x ``vfov_deg`` (inside a 185 deg image circle:
    its corners are 64 deg off the axis), narrowed in proportion where the
    scale would make it wider than ``max_width`` pixels (so that the cost
    stays bounded at large scales), and view ``t`` turned by
    ``t * fov / (width * steps)`` degrees of yaw: exactly ``t / steps``
    output pixel (column ``u`` of view ``t`` sees what view 0 sees at
    ``u + t / steps``).
    """
    if kind not in ("equirect", "cylindrical"):
        raise ValueError(f"a pan is an exact shift only in an equirect or cylindrical view, not {kind!r}")
    v = view_at_scale(lens, kind, scale, fov_deg=fov_deg, vfov_deg=vfov_deg)
    if v.width > max_width:
        k = max_width / v.width
        v = view_at_scale(lens, kind, scale, fov_deg=fov_deg * k, vfov_deg=vfov_deg * k)
    step = v.fov_deg / v.width / steps
    return [dataclasses.replace(v, yaw=v.yaw + t * step) for t in range(int(steps))]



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
        ``extension``); each is swept beside ``true`` (keys starting with
        ``_`` are ignored).
    view_kind, view_kwargs : the output view (``correction.view_at_scale``).
    pan_frames, pan_step_deg : optional view-pan sequence over the still
        ``image``: frame ``t`` has yaw ``+ t * pan_step_deg`` (the reference
        is ``reference`` of each panned view).  0 frames = none.
    pan_sources : lens sources that get the pan sequence (default only ``true``:
        the pan measures the resampler, e.g. fixed-point against float maps).
    flicker_steps : frames of the sub-pixel flicker pan (:func:`pan_views`;
        every lens source, the true lens's views); 0 = no flicker measure.
    oracle : also score against the oracle resampler (``psnr_oracle``, ``ssim_oracle``).
    memo : optional ``memo(kind, key, produce) -> produce()``, remembering the
        oracle's results across calls (a harness task corrects one method:
        the oracle's still and its pan flicker are shared by a case's
        methods).  ``kind`` is ``oracle_still`` (``produce`` returns
        ``(image float32, valid bool)``) or ``oracle_flicker`` (a float);
        ``key`` (JSON-able) names the lens, views and sub-pixel factor, the
        memo must add what names the case's image.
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
    flicker_steps: int = PAN_STEPS
    oracle: bool = True
    memo: Callable | None = None
    meta: dict = field(default_factory=dict)

    def lenses(self, sources=None) -> list:
        """``[(source, lens)]``: ``true`` and every recovered lens, or those named in ``sources``."""
        every = [("true", self.lens), *((k, v) for k, v in self.recovered.items() if not k.startswith("_"))]
        if sources is None:
            return every
        unknown = set(sources) - {k for k, _ in every}
        if unknown:
            raise KeyError(f"case {self.name}: no lens source {', '.join(sorted(unknown))}")
        return [(k, v) for k, v in every if k in sources]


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
    return dataclasses.replace(view, yaw=yaw)


def _map_of(lens, view):
    """``(map_x, map_y, valid, magnification)`` of ``view`` on ``lens`` (``correction``'s, cached)."""
    m = build_map(lens, view)
    return m.map_x, m.map_y, m.valid, magnification(lens, view)


def _gt_floor(ref, ref_ok, seq_gt, map_true):
    """The ground truth's own values: its mosaic index (on the true lens's cells) and mean frame change."""
    mx, my, ok, mag = map_true
    mos = mosaic_details(ref, (mx, my), mag, _and(ok, ref_ok))
    rec = {"mosaic": mos["index"], "boundary_fraction": mos["boundary_fraction"],
           "magnification_median": mos["median_magnification"]}
    if seq_gt is not None:
        rec["flicker_gt_change"] = flicker_index(seq_gt, seq_gt, ok)["gt_change"]
    return rec


def _score(out, out_ok, ref, ref_ok, mapping, floor):
    mx, my, ok, mag = mapping
    valid = _and(_and(out_ok, ok), ref_ok)
    mos = mosaic_details(out, (mx, my), mag, valid)
    r = {"psnr": psnr(out, ref, valid), "ssim": ssim(out, ref, valid), "mosaic": mos["index"],
         "mosaic_ceiling": mos["ceiling"], "n_valid": int(valid.sum())}
    g = floor["mosaic"]
    # not applicable (None, not NaN: NaN in a scored metric fails the task) where the ground truth has no
    # mosaic index of its own (an output that shrinks)
    r["mosaic_ratio"] = r["mosaic"] / g if (g and math.isfinite(g)) else None
    return r


def run_scale_sweep(cases, scales=SCALES, methods=None, progress=True, *, sources=None, keep_images=False,
                    with_tof=False) -> list[dict]:
    """Sweep cases x lens sources x scales x methods; one flat record each.

    Parameters
    ----------
    cases : iterable of :class:`SweepCase` (or dicts of its fields).
    scales : output scales (centre magnification, ``correction`` definition).
    methods : interpolation method names (default: every ``correction.METHODS``).
    progress : a tqdm bar over the (case, scale) steps.
    sources : lens sources to correct with (default: ``true`` and every
        recovered lens of each case).  The ground truth's own record is made
        whatever the sources.
    keep_images : bool or callable ``(case, lens_source, method, scale) -> bool``:
        keep the images the figures use in the (selected) records, as
        ``_image`` (the output, or the reference for ``ground_truth``),
        ``_frames``, ``_pan_frames`` and ``_flicker_frames`` (sequences); ``reports`` leaves them
        out of what it writes.  Large sweeps should select (a whole sweep's
        frames do not fit in memory).
    with_tof : also compute tOF (:func:`metrics.flicker.tof`) per record.

    Returns
    -------
    list of dict.  Per (case, lens source, method, scale): ``kind``
    (``correction``), ``case``, ``lens_source`` (``true`` or a recovered
    name), ``method``, ``scale``, ``width``, ``height``, ``psnr``, ``ssim``,
    ``psnr_oracle``, ``ssim_oracle`` (against the oracle resampler; the
    ground truth's record: the truth against the oracle), ``mosaic``,
    ``mosaic_gt``, ``mosaic_ratio``, ``flicker`` (the pan's F),
    ``flicker_oracle``, ``flicker_ratio`` (F / the oracle's F), the
    diagnostics ``flicker_excess``, ``flicker_gt_change``,
    ``flicker_excess_ratio``, ``flicker_matched_ratio`` (blur-matched
    variant), ``pan_excess_ratio``, ``seconds``, ``error``
    (None or the error text: a failing step is recorded and the sweep goes
    on), ``status`` (``ok`` or ``failed``), plus the case's ``meta``.  One
    ``method = ground_truth`` record per (case, scale) holds the floors.
    """
    methods = tuple(methods) if methods is not None else tuple(METHODS)
    cases = [_as_case(c) for c in cases]
    records = []
    steps = [(c, s) for c in cases for s in scales]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(steps), desc="scale sweep", unit="step")
    for case, scale in steps:
        records.extend(sweep_step(case, scale, methods, sources=sources, keep_images=keep_images,
                                  with_tof=with_tof))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return records


def sweep_step(case, scale, methods, *, sources=None, keep_images=False, with_tof=False) -> list[dict]:
    """The records of one case at one scale: the ground truth's, then each (lens source, method).

    Arguments as :func:`run_scale_sweep`; a correction task is one call with
    one method and one source (the true lens is then corrected only when it
    is the source asked for).
    """
    keep = keep_images if callable(keep_images) else (lambda *a, _k=bool(keep_images): _k)
    recs = _sweep_step(_as_case(case), scale, tuple(methods), sources, keep, with_tof)
    for r in recs:
        r["status"] = "failed" if r.get("error") else "ok"
    return recs


def _base(case, scale, view=None):
    r = {"kind": "correction", "case": case.name, **case.meta, "scale": float(scale)}
    if view is not None:
        r.update(width=int(view.width), height=int(view.height))
    return r


def _sweep_step(case, scale, methods, sources, keep, with_tof):
    t0 = time.perf_counter()
    try:
        lenses = case.lenses(sources)
        view = view_at_scale(case.lens, case.view_kind, scale, **case.view_kwargs)
        ref, ref_ok = _ref(case.reference(view))
        map_true = _map_of(case.lens, view)
        seq_gt = None
        if case.sequence is not None and case.reference_sequence is not None:
            seq_gt = np.asarray(case.reference_sequence(view), np.float64)
        persp_pan, pan_gt = [], None
        if case.pan_frames >= 2 and case.pan_step_deg:
            persp_pan = [_with_yaw(view, view.yaw + t * case.pan_step_deg) for t in range(case.pan_frames)]
            pan_gt = np.stack([_ref(case.reference(v))[0] for v in persp_pan])
        flicker_pan = pan_views(case.lens, scale, case.flicker_steps) if case.flicker_steps >= 2 else []
        floor = _gt_floor(ref, ref_ok, seq_gt, map_true)
    except Exception as e:  # noqa: BLE001 - recorded, the sweep goes on
        return [{**_base(case, scale), "lens_source": "true", "method": GT, "error": _err(e),
                 "seconds": time.perf_counter() - t0}]
    nan = float("nan")
    gt = {**_base(case, scale, view), "lens_source": "true", "method": GT, "psnr": float("inf"), "ssim": 1.0,
          "psnr_oracle": None, "ssim_oracle": None,
          "mosaic": floor["mosaic"], "mosaic_gt": floor["mosaic"], "mosaic_ratio": 1.0,
          "magnification_median": floor["magnification_median"],
          "flicker": nan, "flicker_oracle": nan, "flicker_ratio": nan,
          "flicker_excess": 0.0 if seq_gt is not None else nan,
          "flicker_gt_change": floor.get("flicker_gt_change", nan),
          "flicker_excess_ratio": 1.0 if seq_gt is not None else nan,
          "flicker_matched_ratio": 1.0 if seq_gt is not None else nan,
          "pan_excess_ratio": 1.0 if pan_gt is not None else nan,
          "seconds": time.perf_counter() - t0, "error": None}
    if keep(case.name, "true", GT, scale):
        gt.update(_image=ref, _frames=seq_gt, _pan_frames=pan_gt)
    out = [gt]
    for src, lens in lenses:
        recs, oracle = _sweep_source(case, scale, view, src, lens, methods, ref, ref_ok, seq_gt, persp_pan,
                                     pan_gt, flicker_pan, floor, map_true if src == "true" else None, keep, with_tof)
        out.extend(recs)
        if src == "true" and oracle is not None:
            # the ground truth against the oracle: what resampling the fisheye cannot bring back
            valid = _and(_and(oracle[1], map_true[2]), ref_ok)
            gt.update(psnr_oracle=psnr(ref, oracle[0], valid), ssim_oracle=ssim(ref, oracle[0], valid))
    return out


def _memo(case, kind, key, produce):
    """``produce()``, or the case's memo of it (:attr:`SweepCase.memo`) under ``kind`` and ``key``."""
    return produce() if case.memo is None else case.memo(kind, key, produce)


def _oracle_image(case, lens, view, scale):
    """The oracle resampler's output of the case's still image in ``view`` and its validity (float64)."""
    n = oracle_factor(scale, view.size)

    def produce():
        img, ok = oracle_correct(case.image, lens, view, n)
        return np.asarray(img, np.float32), np.asarray(ok, bool)

    img, ok = _memo(case, "oracle_still", {"lens": lens.to_dict(), "view": view.to_dict(), "n": n,
                                           "kernel": ORACLE_KERNEL}, produce)
    return np.asarray(img, np.float64), np.asarray(ok, bool)


def _oracle_flicker(case, lens, views, scale, valid):
    """The oracle's F on the pan ``views`` (memoised per lens, views and sub-pixel factor)."""
    n = oracle_factor(scale)

    def produce():
        frames = np.stack([np.asarray(oracle_correct(case.image, lens, v, n)[0], np.float64) for v in views])
        return float(subpixel_flicker(frames, valid)["F"])

    key = {"lens": lens.to_dict(), "views": [v.to_dict() for v in views], "n": n, "kernel": ORACLE_KERNEL}
    return float(_memo(case, "oracle_flicker", key, produce))


def _sweep_source(case, scale, view, src, lens, methods, ref, ref_ok, seq_gt, persp_pan, pan_gt, flicker_pan,
                  floor, mapping, keep, with_tof):
    """The records of one lens source at one scale (every method), and the oracle's still ``(image, valid)``."""
    nan = float("nan")
    recs = {m: {**_base(case, scale, view), "lens_source": src, "method": m, "mosaic_gt": floor["mosaic"],
                "flicker_gt_change": floor.get("flicker_gt_change", nan),
                "magnification_median": floor["magnification_median"], "psnr_oracle": None, "ssim_oracle": None,
                "flicker": nan, "flicker_oracle": nan, "flicker_ratio": nan, "flicker_excess": nan,
                "flicker_excess_ratio": nan, "flicker_matched_ratio": nan, "pan_excess_ratio": nan, "error": None,
                "seconds": 0.0} for m in methods}
    oracle = None
    try:
        if mapping is None:
            mapping = _map_of(lens, view)
        if case.oracle or ORACLE in recs:
            oracle = _oracle_image(case, lens, view, scale)
    except Exception as e:  # noqa: BLE001
        for r in recs.values():
            r["error"] = _err(e)
        return list(recs.values()), None
    keep_m = {m: bool(keep(case.name, src, m, scale)) for m in methods}
    blur_cache = {}  # blurred GT first frames, shared by the methods of this lens source (same mask)
    for m, rec in recs.items():
        t1 = time.perf_counter()
        try:
            if m == ORACLE:            # the oracle's own row: its still against the truth
                img, ok = oracle
                rec.update(_score(img, ok, ref, ref_ok, mapping, floor))
                if keep_m[m]:
                    rec["_image"] = img
                continue
            img, ok = correct(case.image, lens, view, m)
            img = np.asarray(img, np.float64)
            rec.update(_score(img, ok, ref, ref_ok, mapping, floor))
            if oracle is not None:
                valid = _and(_and(ok, mapping[2]), oracle[1])
                rec.update(psnr_oracle=psnr(img, oracle[0], valid), ssim_oracle=ssim(img, oracle[0], valid))
            if seq_gt is not None:
                frames = np.stack([correct(f, lens, view, m)[0] for f in case.sequence]).astype(np.float64)
                fl = flicker_index(frames, seq_gt, mapping[2])
                fm = flicker_index_matched(frames, seq_gt, mapping[2], cache=blur_cache)
                rec.update(flicker_excess=fl["excess"], flicker_change=fl["hat_change"],
                           flicker_excess_ratio=fl["ratio"],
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
        finally:
            rec["seconds"] += time.perf_counter() - t1
    if flicker_pan:
        _flicker(case, lens, flicker_pan, scale, recs, keep_m)
    if pan_gt is not None and src in case.pan_sources:
        _pan(case, lens, persp_pan, pan_gt, {m: r for m, r in recs.items() if m != ORACLE}, keep_m)
    return list(recs.values()), oracle


def _pan_frames(case, lens, views, recs):
    """The still image corrected through each of ``views`` by every method without an error so far (views
    outer, so each view's map is reused): ``(methods, {method: frames (T, H, W[, C])}, valid (T, H, W))``,
    or None when none is left.  A method that fails is recorded as failed and dropped; a failure of the
    views themselves fails them all."""
    live = [m for m, r in recs.items() if r["error"] is None]
    if not live:
        return None
    frames = {m: [] for m in live}
    try:
        valid = []
        for v in views:
            valid.append(build_map(lens, v).valid)
            for m in list(live):
                try:
                    frames[m].append(np.asarray(correct(case.image, lens, v, m)[0], np.float64))
                except Exception as e:  # noqa: BLE001
                    recs[m]["error"] = _err(e)
                    live.remove(m)
        valid = np.stack(valid)
    except Exception as e:  # noqa: BLE001
        for m in live:
            recs[m]["error"] = _err(e)
        return None
    return live, {m: np.stack(frames[m]) for m in live}, valid


def _charge(recs, live, t1):
    """Share the seconds since ``t1`` among the ``live`` methods' records."""
    dt = (time.perf_counter() - t1) / max(1, len(live))
    for m in live:
        recs[m]["seconds"] += dt


def _flicker(case, lens, views, scale, recs, keep):
    """Sub-pixel pan flicker of every method and of the oracle."""
    t1 = time.perf_counter()
    orc = recs.get(ORACLE)
    got = _pan_frames(case, lens, views, {m: r for m, r in recs.items() if m != ORACLE})
    if got is None and (orc is None or orc["error"] is not None):
        return
    try:
        if got is None:
            live, frames, valid = [], {}, np.stack([build_map(lens, v).valid for v in views])
        else:
            live, frames, valid = got
        f_oracle = _oracle_flicker(case, lens, views, scale, valid)
    except Exception as e:  # noqa: BLE001
        for m in live + ([ORACLE] if orc is not None else []):
            recs[m]["error"] = _err(e)
        return
    if orc is not None and orc["error"] is None:
        orc.update(flicker=f_oracle, flicker_oracle=f_oracle, flicker_ratio=1.0 if f_oracle > 0 else float("nan"),
                   flicker_steps=len(views), flicker_width=int(views[0].width))
    for m in live:
        pf = frames[m]
        f = subpixel_flicker(pf, valid)["F"]
        recs[m].update(flicker=f, flicker_oracle=f_oracle,
                       flicker_ratio=f / f_oracle if f_oracle > 0 else float("nan"),
                       flicker_steps=len(views), flicker_width=int(views[0].width))
        if keep[m]:
            recs[m]["_flicker_frames"] = pf
    _charge(recs, live, t1)


def _pan(case, lens, views, pan_gt, recs, keep):
    """Pan excess (the old formula): the still image corrected through each panned perspective view."""
    t1 = time.perf_counter()
    got = _pan_frames(case, lens, views, recs)
    if got is None:
        return
    live, frames, valid = got
    for m in live:
        pf = frames[m]
        fl = flicker_index(pf, pan_gt, valid)
        recs[m].update(pan_excess=fl["excess"], pan_excess_gt_change=fl["gt_change"], pan_excess_ratio=fl["ratio"])
        if keep[m]:
            recs[m]["_pan_frames"] = pf
    _charge(recs, live, t1)


def _err(e) -> str:
    tb = traceback.extract_tb(e.__traceback__)
    where = f" ({Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
    return f"{type(e).__name__}: {e}{where}"


__all__ = [
    "GT",
    "PAN_MAX_WIDTH",
    "PAN_STEPS",
    "PAN_VIEW",
    "SCALES",
    "SweepCase",
    "pan_views",
    "run_scale_sweep",
    "sweep_step",
]
