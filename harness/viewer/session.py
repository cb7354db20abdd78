"""What the viewer shows, computed with the project's own correction and metrics.

The page sends a *request* (a dict: view kind, yaw / pitch / roll, field of
view, output scale, methods, frame); :class:`Session` answers it with the
corrected frame of each method asked for (``correction.correct``), the
view's footprint on the fisheye frame (the map's own border), and, on
demand, the local-scale heat overlay (``correction.magnification``), the
measures (:func:`measures`: the scale over the view and the mosaic index of
``metrics.mosaic``) and the pan flicker (:func:`pan_flicker`: the report's
sub-pixel pan measure, ``metrics.flicker.subpixel_flicker``, on a pan
turned to face the view).  ``python -m harness view --measure`` prints the
same measures from the same functions, which is what the browser tests hold
the page to.
"""
from __future__ import annotations

import dataclasses
import glob
import json
import math
import os
import threading

import cv2
import numpy as np

from core.errors import UsageError
from core.geometry import euler_rotation
from core.views import CUBE_FACES, CylindricalView, _ypr_from_R
from correction import METHODS, build_map, centre_magnification, correct, magnification, view_at_scale
from correction.oracle import oracle_correct, oracle_factor
from harness.cli.correct import classify_input
from harness.runner.sweep import PAN_MAX_WIDTH, PAN_STEPS, PAN_VIEW
from metrics.flicker import subpixel_flicker
from metrics.mosaic import mosaic_details
from scenes import render as scene_render
from scenes.library import SCENES

#: the view kinds of the page (``harness correct --view``)
KINDS = ("perspective", "equirect", "cylindrical", "cubemap")
#: largest side of a corrected view (px): a view that would be larger at the asked scale is narrowed
#: (its field of view shrinks, the scale stays), so that a drag stays interactive at 8x
MAX_SIDE = 2048
#: the output scales of the page's slider (output px per fisheye px at the view centre)
SCALE_RANGE = (0.125, 8.0)
#: largest side of the fisheye frame as the page draws it (px; overlays are in source pixels)
SOURCE_DISPLAY_SIDE = 1024
#: local scale range of the heat overlay (octaves either side of 1x)
HEAT_OCTAVES = 3.0
#: JPEG quality of a draft frame (sent while a drag, wheel, slider or video moves the view; 0: none)
DRAFT_QUALITY = 90


# -- the input ------------------------------------------------------------------------------------------
class Source:
    """The frames of the viewer's INPUT: one image, a folder / glob of images, a video, or a scene.

    A scene name (``scenes.library.SCENES``) that is not a path is rendered
    once through the lens (``scenes.render.render_fisheye``, ``spp`` samples).
    Frames come back as ``cv2.imread(..., IMREAD_UNCHANGED)`` gives them.
    """

    def __init__(self, spec: str, lens, *, spp: int = 16):
        self.spec, self.lens = spec, lens
        self.fps = None
        self._lock = threading.Lock()
        self._cap, self._next = None, 0
        if not os.path.exists(spec) and not glob.has_magic(spec) and spec in SCENES:
            res = scene_render.render_fisheye(spec, lens, spp=spp)
            self.kind, self.items = "scene", [res["image.png"]]
        else:
            kind, src = classify_input(spec)
            self.kind = kind
            self.items = [src] if kind == "image" else src
        if self.kind == "video":
            os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
            self._cap = cv2.VideoCapture(self.items)
            if not self._cap.isOpened():
                raise UsageError(f"cannot open video {spec} (not a video OpenCV reads, or a damaged file)")
            n = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
            fps = self._cap.get(cv2.CAP_PROP_FPS)
            self.fps = fps if fps > 0 and math.isfinite(fps) else None
            self.n_frames = max(n, 1)
        else:
            self.n_frames = len(self.items)
        self._last = (None, None)
        first = self.frame(0)
        check_frame(first, lens)

    @property
    def name(self):
        return os.path.basename(self.spec.rstrip("/")) or self.spec

    def frame(self, i: int) -> np.ndarray:
        """Frame ``i`` (0-based); UsageError, in one line, when it cannot be read."""
        i = int(i)
        if not 0 <= i < self.n_frames:
            raise UsageError(f"frame {i} is outside 0..{self.n_frames - 1}")
        with self._lock:
            if self._last[0] == i:
                return self._last[1]
            if self.kind == "video":
                if i != self._next:
                    self._cap.set(cv2.CAP_PROP_POS_FRAMES, i)
                ok, img = self._cap.read()
                self._next = i + 1
                if not ok or img is None:
                    self._next = -1
                    raise UsageError(f"{self.spec}: frame {i} of the {self.n_frames} the file lists cannot be "
                                     "decoded (truncated or damaged video)")
            else:
                path = self.items[i if self.kind == "images" else 0]
                img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
                if img is None:
                    raise UsageError(f"cannot read image {path}" + (f" (frame {i})" if self.kind == "images" else ""))
            self._last = (i, img)
            return img

    def describe(self) -> dict:
        return {"kind": self.kind, "name": self.name, "frames": self.n_frames, "fps": self.fps}


def check_frame(img, lens):
    """Refuse, in one line, a frame the lens is not for (``correction.prepare_image``'s check)."""
    h, w = img.shape[:2]
    if (w, h) != tuple(lens.image_size):
        raise UsageError(f"the input is {w}x{h} but the lens model is for "
                         f"{lens.image_size[0]}x{lens.image_size[1]}")


# -- the view -------------------------------------------------------------------------------------------
def _num(req, key, default, lo=-math.inf, hi=math.inf):
    v = req.get(key, default)
    if v is None:
        return default
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise UsageError(f"{key} must be a number, got {v!r}") from None
    if not math.isfinite(v) or not lo <= v <= hi:
        raise UsageError(f"{key} must be in [{lo:g}, {hi:g}], got {v:g}")
    return v


def view_kwargs(lens, req: dict) -> tuple[str, dict, float]:
    """``(kind, view keyword arguments, scale)`` of a request, with ``harness correct``'s defaults."""
    kind = req.get("kind", "perspective")
    if kind not in KINDS:
        raise UsageError(f"unknown view {kind!r}; valid: {', '.join(KINDS)}")
    scale = _num(req, "scale", 1.0, SCALE_RANGE[0], SCALE_RANGE[1])
    kw = {"yaw": _num(req, "yaw", 0.0, -360.0, 360.0), "pitch": _num(req, "pitch", 0.0, -90.0, 90.0)}
    if kind == "cubemap":
        face = req.get("face", "front")
        if face not in CUBE_FACES:
            raise UsageError(f"unknown cube face {face!r}; valid: {', '.join(CUBE_FACES)}")
        kw["face"] = face
        return kind, kw, scale
    kw["roll"] = _num(req, "roll", 0.0, -360.0, 360.0)
    if kind == "perspective":
        kw["fov_deg"] = _num(req, "fov", 90.0, 1.0, 179.0)
    else:
        kw["fov_deg"] = _num(req, "fov", lens.fov_deg, 1.0, 360.0)
        if kind == "equirect":      # harness correct's defaults: the lens's FOV, and the view's own 120 deg
            kw["vfov_deg"] = _num(req, "vfov", lens.fov_deg, 1.0, 360.0)
        else:
            kw["vfov_deg"] = _num(req, "vfov", CylindricalView.vfov_deg, 1.0, 179.0)
    return kind, kw, scale


def _narrowed(kind, kw, k):
    kw = dict(kw)
    half = lambda a: math.degrees(2 * math.atan(math.tan(math.radians(a) / 2) * k))   # noqa: E731
    if kind == "perspective":
        kw["fov_deg"] = half(kw["fov_deg"])
    else:
        kw["fov_deg"] *= k
        if "vfov_deg" in kw:
            kw["vfov_deg"] = kw["vfov_deg"] * k if kind == "equirect" else half(kw["vfov_deg"])
    return kw


def view_of(lens, req: dict, max_side: int = MAX_SIDE):
    """The view a request names, at its output scale (``correction.view_at_scale``).

    Where that view would have a side above ``max_side`` its field of view is
    narrowed, the scale kept (a cube face cannot narrow: refused).  Returns
    ``(view, kind, kwargs, scale, narrowed)``; ``kwargs`` are the ones the
    view was made with (so ``harness correct`` with them makes the same view).
    """
    kind, kw, scale = view_kwargs(lens, req)
    v = view_at_scale(lens, kind, scale, **kw)
    narrowed = False
    for _ in range(4):
        side = max(v.size)
        if side <= max_side:
            break
        if kind == "cubemap":
            raise UsageError(f"a cube face at scale {scale:g} is {side} px, above the viewer's {max_side} px; "
                             "lower the scale")
        kw = _narrowed(kind, kw, max_side / side * (1 - 1e-3))
        v = view_at_scale(lens, kind, scale, **kw)
        narrowed = True
    return v, kind, kw, scale, narrowed


def aim_at(lens, x: float, y: float) -> tuple[float, float]:
    """``(yaw, pitch)`` in degrees that turn a view's centre onto fisheye pixel ``(x, y)`` (the lens's ray there).

    A view's axis is ``R e_z = (cos p sin y, -sin p, cos p cos y)`` (``core.views``); UsageError where the
    pixel has no ray (outside the image circle)."""
    d, ok = lens.unproject(np.array([[float(x), float(y)]]))
    if not bool(np.asarray(ok).ravel()[0]) or not np.all(np.isfinite(d)):
        raise UsageError(f"pixel ({x:.0f}, {y:.0f}) is outside the lens's image circle")
    d = np.asarray(d, np.float64).reshape(3)
    d = d / np.linalg.norm(d)
    return math.degrees(math.atan2(d[0], d[2])), math.degrees(math.asin(max(-1.0, min(1.0, -d[1]))))


def correct_args(kind, kw, scale, method) -> list[str]:
    """``python -m harness correct`` arguments that make the same view with the same method."""
    a = ["--view", kind, "--scale", repr(float(scale)), "--interp", method,
         "--yaw", repr(float(kw["yaw"])), "--pitch", repr(float(kw["pitch"]))]
    if kind == "cubemap":
        return a + ["--face", kw["face"]]
    a += ["--roll", repr(float(kw["roll"])), "--fov", repr(float(kw["fov_deg"]))]
    if "vfov_deg" in kw:
        a += ["--vfov", repr(float(kw["vfov_deg"]))]
    return a


# -- drawing helpers ------------------------------------------------------------------------------------
def to_wire(img) -> np.ndarray:
    """An image as the page receives it: 8-bit RGB, or one channel for grey (the page adds the alpha).

    uint16 keeps its top 8 bits, float is clipped to [0, 1] and rounded; the alpha of BGRA is dropped."""
    a = np.asarray(img)
    if a.dtype == np.uint16:
        a = (a >> 8).astype(np.uint8)
    elif a.dtype != np.uint8:
        a = np.clip(np.rint(np.asarray(a, np.float32) * 255.0), 0, 255).astype(np.uint8)
    if a.ndim == 2:
        return np.ascontiguousarray(a)
    if a.shape[2] in (3, 4):
        return cv2.cvtColor(a, cv2.COLOR_BGR2RGB if a.shape[2] == 3 else cv2.COLOR_BGRA2RGB)
    return np.ascontiguousarray(a[..., 0])


def draft_jpeg(rgb, quality: int = DRAFT_QUALITY) -> np.ndarray:
    """A frame as :func:`to_wire` gives it, as JPEG bytes at ``quality`` with full-resolution chroma (4:4:4).

    The page paints these while the view moves; a view that stays still is
    sent again exact.  Full chroma: with half-resolution chroma (4:2:0) the
    test scene lost its colour edges (16-26 dB; docs/decisions.md).
    """
    a = rgb if rgb.ndim == 2 else cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".jpg", a, [cv2.IMWRITE_JPEG_QUALITY, int(quality),
                                       cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return buf.reshape(-1)


def shown_size(stage, view):
    """The size (px) a draft of ``view`` is sent at: the page's ``stage`` ``[width, height]`` (device px
    the pane offers) where it shows the view reduced by more than 10 %, as the pane would show it; None
    (full size) otherwise.  The frame is still computed at full size: only the picture sent is smaller.
    """
    if stage is None:
        return None
    try:
        sw, sh = (float(v) for v in stage)
    except (TypeError, ValueError):
        raise UsageError(f"stage must be [width, height] in pixels, got {stage!r}") from None
    if not (math.isfinite(sw) and math.isfinite(sh) and sw > 0 and sh > 0):
        raise UsageError(f"stage must be [width, height] in pixels, got {stage!r}")
    w, h = view.size
    k = min(sw / w, sh / h)
    return None if k >= 0.9 else (max(1, round(w * k)), max(1, round(h * k)))


def source_display(img, side: int = SOURCE_DISPLAY_SIDE):
    """``(rgb, factor)``: the fisheye frame for the page (:func:`to_wire`), at most ``side`` px
    (factor = display / source)."""
    h, w = img.shape[:2]
    k = min(1.0, side / max(w, h))
    rgb = to_wire(img)
    if k < 1.0:
        rgb = cv2.resize(rgb, (max(1, round(w * k)), max(1, round(h * k))), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(rgb), rgb.shape[1] / w


def footprint(m, step: int = 8) -> list:
    """The view's outline on the fisheye frame: the map along its border, split where it is not seen.

    Polylines of source pixels ``[[x, y], ...]`` (the map itself: no ray is traced again)."""
    h, w = m.shape
    us = np.r_[np.arange(0, w - 1, step), w - 1]
    vs = np.r_[np.arange(0, h - 1, step), h - 1]
    r = np.concatenate([np.zeros(len(us), int), vs, np.full(len(us), h - 1), vs[::-1]])
    c = np.concatenate([us, np.full(len(vs), w - 1), us[::-1], np.zeros(len(vs), int)])
    ok = m.valid[r, c]
    xs, ys = m.map_x[r, c], m.map_y[r, c]
    lines, cur = [], []
    for x, y, o in zip(xs.tolist(), ys.tolist(), ok.tolist()):
        if o:
            cur.append([round(x, 2), round(y, 2)])
        elif cur:
            lines.append(cur)
            cur = []
    if cur:
        if lines and ok[0]:     # the run through the start of the ring is one line
            lines[0] = cur + lines[0]
        else:
            lines.append(cur)
    return [ln for ln in lines if len(ln) >= 2]


def image_circle(lens, n: int = 180) -> list:
    """The image circle (rays at the lens's half field of view), projected by the lens: ``[[x, y], ...]``."""
    t = min(lens.theta_max, math.pi * (1 - 1e-9))
    a = np.linspace(0, 2 * np.pi, n + 1)
    d = np.stack([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.full_like(a, np.cos(t))], 1)
    px, ok = lens.project(d * (1 - 1e-9))
    return [[round(float(x), 2), round(float(y), 2)] for (x, y), o in zip(px, ok) if o]


def field_circle(lens, theta_deg: float, n: int = 180) -> list:
    """The pixels at field angle ``theta_deg`` (the lens's projection), ``[[x, y], ...]``."""
    t = math.radians(theta_deg)
    a = np.linspace(0, 2 * np.pi, n + 1)
    d = np.stack([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.full_like(a, np.cos(t))], 1)
    px, ok = lens.project(d)
    return [[round(float(x), 2), round(float(y), 2)] for (x, y), o in zip(px, ok) if o]


_HEAT_STOPS = np.array([[0.0, 40, 70, 200], [0.5, 245, 245, 245], [1.0, 210, 30, 30]], np.float32)


def heat_overlay(mag, octaves: float = HEAT_OCTAVES, alpha: int = 150) -> np.ndarray:
    """RGBA of the local scale: blue where the view shrinks the fisheye image, red where it magnifies.

    ``log2(mag)`` over ``[-octaves, octaves]`` on a blue-white-red ramp;
    transparent where the map has no scale (not seen)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip(np.log2(mag) / (2 * octaves) + 0.5, 0.0, 1.0)
    ok = np.isfinite(t)
    t = np.where(ok, t, 0.5).astype(np.float32)
    out = np.empty(mag.shape + (4,), np.uint8)
    for c in range(3):
        out[..., c] = np.rint(np.interp(t, _HEAT_STOPS[:, 0], _HEAT_STOPS[:, c + 1]))
    out[..., 3] = np.where(ok, alpha, 0)
    return out


# -- the measures ---------------------------------------------------------------------------------------
def as_float(img) -> np.ndarray:
    """An image as float32 in [0, 1] (what the report's scale sweep corrects and scores)."""
    a = np.asarray(img)
    if np.issubdtype(a.dtype, np.integer):
        return (a.astype(np.float32) / np.float32(np.iinfo(a.dtype).max))
    return a.astype(np.float32)


def _finite(x):
    x = float(x)
    return x if math.isfinite(x) else None


def measures(img, lens, view, method: str, out=None) -> dict:
    """The measures of one view and method: output scale (centre, spread) and the mosaic index.

    ``mosaic`` is ``metrics.mosaic.mosaic_details`` of the corrected frame as
    shown (8 bits / 255) on the map's own cells and ``correction.magnification``
    (NaN, shown as "-", where nothing in the view is magnified).  ``out`` is
    that frame when the caller has it already.
    """
    m = build_map(lens, view)
    mag = magnification(lens, view)
    if out is None:
        out, _ = correct(img, lens, view, method)
    shown = to_wire(out).astype(np.float64) / 255.0
    mos = mosaic_details(shown, (m.map_x, m.map_y), mag, m.valid)
    ok = m.valid & np.isfinite(mag)
    mv = mag[ok]
    try:
        centre = centre_magnification(lens, view)
    except UsageError:
        centre = float("nan")
    return {"method": method, "width": int(view.width), "height": int(view.height),
            "seen": float(m.valid.mean()),
            "scale_centre": _finite(centre),
            "scale_min": _finite(mv.min()) if mv.size else None,
            "scale_max": _finite(mv.max()) if mv.size else None,
            "shrunk": float(np.mean(mv < 1.0)) if mv.size else None,
            "mosaic": _finite(mos["index"]), "mosaic_ceiling": _finite(mos["ceiling"]),
            "mosaic_pairs": int(mos["n_pairs"])}


def pan_views_facing(lens, view, scale: float, steps: int = PAN_STEPS, max_width: int = PAN_MAX_WIDTH) -> list:
    """The report's flicker pan (``harness.runner.sweep.pan_views``), turned to face ``view``.

    An equirect view ``PAN_VIEW`` (120 x 60 deg, narrowed in proportion to at
    most ``max_width`` px) at output ``scale`` centred on the view's axis and
    roll; frame ``t`` turned by ``t / steps`` output pixel about the view's own
    vertical axis, so that it is an exact sub-pixel shift (the measure's
    premise) wherever the view looks.  Facing the optical axis (yaw = pitch =
    roll = 0) these are ``pan_views(lens, scale)`` exactly.
    """
    R0 = view.R
    y0, p0, r0 = float(view.yaw), float(view.pitch), float(view.roll)
    base = view_at_scale(lens, PAN_VIEW["kind"], scale, fov_deg=PAN_VIEW["fov_deg"], vfov_deg=PAN_VIEW["vfov_deg"],
                         yaw=y0, pitch=p0, roll=r0)
    if base.width > max_width:
        k = max_width / base.width
        base = view_at_scale(lens, PAN_VIEW["kind"], scale, fov_deg=PAN_VIEW["fov_deg"] * k,
                             vfov_deg=PAN_VIEW["vfov_deg"] * k, yaw=y0, pitch=p0, roll=r0)
    step = base.fov_deg / base.width / steps
    out = []
    for t in range(int(steps)):
        if p0 == 0.0 and r0 == 0.0:
            out.append(dataclasses.replace(base, yaw=base.yaw + t * step))
        else:
            y, p, r = _ypr_from_R(R0 @ euler_rotation("yxz", (t * step, 0.0, 0.0)))
            out.append(dataclasses.replace(base, yaw=y, pitch=p, roll=r))
    return out


def pan_flicker(img, lens, view, scale: float, method: str, progress=None, cancelled=None) -> dict | None:
    """Sub-pixel pan flicker F of ``method`` and of the oracle on :func:`pan_views_facing` (the report's measure).

    The frames are the still ``img`` (as float in [0, 1], as the sweep
    corrects it) through each panned view; ``F`` is
    ``metrics.flicker.subpixel_flicker``, ``ratio`` = F / the oracle's F
    (1.0 = as steady as resampling can be).  ``progress(done, total)`` is
    called after each frame; ``cancelled()`` true stops the work (returns None).
    """
    views = pan_views_facing(lens, view, scale)
    n_or = oracle_factor(scale)
    src = as_float(img)
    total = 2 * len(views)
    frames, oracle, valid = [], [], []
    done = 0
    for v in views:
        if cancelled is not None and cancelled():
            return None
        o, ok = correct(src, lens, v, method)
        frames.append(np.asarray(o, np.float64))
        valid.append(ok)
        done += 1
        if progress:
            progress(done, total)
    for v in views:
        if cancelled is not None and cancelled():
            return None
        oracle.append(np.asarray(oracle_correct(src, lens, v, n_or)[0], np.float64))
        done += 1
        if progress:
            progress(done, total)
    valid = np.stack(valid)
    f = float(subpixel_flicker(np.stack(frames), valid)["F"])
    fo = float(subpixel_flicker(np.stack(oracle), valid)["F"])
    return {"method": method, "F": f, "F_oracle": fo, "ratio": f / fo if fo > 0 else None,
            "steps": len(views), "width": int(views[0].width), "height": int(views[0].height),
            "oracle_factor": n_or}


# -- a calibrate lens's stated uncertainty ----------------------------------------------------------------
def load_uncertainty(model_path: str, diagnostics: str | None = None) -> dict | None:
    """The stated uncertainty of a lens ``calibrate`` wrote: from its ``diagnostics.json``.

    Looks for ``diagnostics`` or, when not given, ``diagnostics.json`` beside
    the model file; None when there is none (a lens not from ``calibrate``).
    Returns the observability fields the page draws: the 2-sigma disc mean
    (px), its statistical part, the 95th percentile of the statistical sigma,
    the 2-sigma per field angle (``[[deg, px], ...]``, empty for an older
    file), and the field angle at the image circle with its standard error.
    """
    path = diagnostics or os.path.join(os.path.dirname(os.path.abspath(model_path)), "diagnostics.json")
    if not os.path.isfile(path):
        if diagnostics:
            raise UsageError(f"diagnostics file not found: {diagnostics}")
        return None
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except (OSError, ValueError) as e:
        raise UsageError(f"{path}: cannot read calibrate's diagnostics: {e}") from None
    obs = d.get("observability") if isinstance(d, dict) else None
    if not isinstance(obs, dict):
        if diagnostics:
            raise UsageError(f"{path}: no 'observability' section (not written by harness calibrate)")
        return None

    def f(k):
        v = obs.get(k)
        try:
            v = float(v)
        except (TypeError, ValueError):
            return None
        return v if math.isfinite(v) else None

    sig = f("sigma_px_mean")
    profile = []
    for row in obs.get("uncertainty_px_2sigma_by_theta") or []:
        try:
            t, v = float(row[0]), float(row[1])
        except (TypeError, ValueError, IndexError):
            continue
        if math.isfinite(t) and math.isfinite(v):
            profile.append([t, v])
    return {"path": path, "status": d.get("status"), "px_2sigma_by_theta": profile,
            "px_2sigma": f("uncertainty_px_2sigma"),
            "stat_px_2sigma": None if sig is None else 2.0 * sig,
            "sigma_px_p95": f("sigma_px_p95"), "valley_px_2sigma": f("valley_px_2sigma"),
            "rim_theta_deg": f("rim_theta_deg"), "rim_theta_sigma_deg": f("rim_theta_sigma_deg"),
            "flags": [str(x) for x in (d.get("flags") or [])]}


def uncertainty_overlay(lens, unc: dict | None) -> dict | None:
    """What the page draws for the stated uncertainty: the circles at the rim's field angle +- 2 sigma, and
    one ring per field-angle bin of the 2-sigma profile (drawn through the lens, with its px)."""
    if not unc:
        return None
    out = dict(unc)
    top = math.degrees(lens.theta_max)
    out["theta_rings"] = [{"theta_deg": t, "px_2sigma": v, "points": field_circle(lens, t)}
                          for t, v in unc.get("px_2sigma_by_theta") or [] if 0 < t <= top]
    th, s = unc.get("rim_theta_deg"), unc.get("rim_theta_sigma_deg")
    if th is not None and s is not None:
        out["rim_circles"] = [field_circle(lens, min(th + k * 2 * s, math.degrees(lens.theta_max)))
                              for k in (-1, 0, 1)]
    return out


__all__ = ["Source", "view_of", "aim_at", "view_kwargs", "correct_args", "measures", "pan_flicker", "pan_views_facing",
           "heat_overlay", "draft_jpeg", "shown_size", "footprint", "image_circle", "load_uncertainty", "uncertainty_overlay", "METHODS",
           "KINDS", "MAX_SIDE", "SCALE_RANGE"]
