"""``python -m harness correct INPUT --model lens.json ...``: fisheye -> perspective / panorama.

INPUT is one image, a video (anything ``cv2.VideoCapture`` reads), a folder
of images or a glob of them.  A sequence is corrected with one map, built
once; it is written as a video (``cv2.VideoWriter``, the codec from the
extension: :data:`VIDEO_CODECS`, the input's frame rate kept) or as numbered
images (``--out`` with a printf field such as ``frames/out_%05d.png``, or a
folder), frame numbers those of the input.  A frame that cannot be read
(:func:`scenes.imageio.read_image`: a truncated JPEG or PNG included) ends
the run with one line and exit code 2, after the output has been closed, so
what was written stays valid (a video plays up to that frame, numbered
images are renamed into place whole).  Every output is checked, and its
folder made, before any work; data a format cannot hold (16-bit or float
frames into a video) is converted, said once in a ``note:`` line.
"""
from __future__ import annotations

import argparse
import glob
import math
import os
import re
import sys
import time

import cv2
import numpy as np

from core.errors import UsageError
from core.lens import load
from core.views import CUBE_FACES
from correction import METHODS, VIEW_KINDS, centre_magnification, correct, make_view, view_at_scale
from correction.methods import check_output, prepare_image
from harness.cli import HelpFormatter
from scenes import imageio

#: output extensions written as video, and their codec (FourCC); all in opencv-python's FFmpeg
VIDEO_CODECS = {".mp4": "mp4v", ".m4v": "mp4v", ".mov": "mp4v", ".avi": "MJPG", ".mkv": "FFV1"}
#: extensions read as still images (one image, or the members of a folder / glob): scenes.imageio's
IMAGE_EXTS = set(imageio.READ_EXTS)
#: the method recommended for shrinking outputs (see README: measured against bilinear and mipmap)
RECOMMENDED = "prefilter"
_FRAME_FIELD = re.compile(r"%0?\d*d")


def _size(text):
    try:
        parts = [int(p) for p in text.lower().split("x")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be N or WxH, got {text!r}") from None
    if len(parts) == 1:
        parts = parts * 2
    if len(parts) != 2 or min(parts) <= 0:
        raise argparse.ArgumentTypeError(f"size must be N or WxH with positive values, got {text!r}")
    return tuple(parts)


def _fill(text):
    try:
        vals = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"fill must be a number or comma-separated numbers, got {text!r}") from None
    return vals[0] if len(vals) == 1 else tuple(vals)


def _span(text):
    """``A:B`` (either side may be empty) -> ``(A, B)`` frame indices, B exclusive (None = open)."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        a, b = (int(p) if p.strip() else None for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--frames must be A:B (frame indices from 0, B excluded), "
                                         f"got {text!r}") from None
    if (a is not None and a < 0) or (b is not None and b < 0) or (a is not None and b is not None and b <= a):
        raise argparse.ArgumentTypeError(f"--frames needs 0 <= A < B, got {text!r}")
    return a or 0, b


def _positive(text):
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def register(sub):
    p = sub.add_parser(
        "correct", help="turn a fisheye image or video into a perspective or panorama view at any scale",
        description="Correct a fisheye INPUT taken through the lens in --model (project JSON, OCamCalib "
                    "calib_results.txt or OpenCV fisheye YAML/XML) into a perspective view, the paper's "
                    "'rectangular' image (equirect), a cylindrical panorama or cube-map faces. INPUT is an "
                    "image, a video, a folder of images or a glob ('frames/*.png'); a sequence is corrected "
                    "with one map and written as a video (--out .mp4 .m4v .mov: mp4v, .avi: MJPG, "
                    ".mkv: lossless FFV1; the frame rate kept) or numbered images (--out out/f_%05d.png or "
                    "a folder). --scale is output pixels per source pixel at the view centre (the geometric "
                    "mean of the two directions; see correction.magnification); --size sets the size "
                    f"directly. --interp {RECOMMENDED} is recommended when the output shrinks the image "
                    "(antialiased at about bilinear's cost, bilinear itself where the output magnifies).",
        formatter_class=HelpFormatter)
    p.add_argument("image", metavar="INPUT", help="fisheye image, video, folder of images or glob")
    p.add_argument("--model", required=True, help="lens model file")
    p.add_argument("--view", default="perspective", choices=VIEW_KINDS, help="output view")
    p.add_argument("--fov", type=float, help="horizontal FOV / longitude span in deg (default: perspective 90, "
                                              "equirect and cylindrical the lens's FOV)")
    p.add_argument("--vfov", type=float, help="equirect / cylindrical latitude span in deg (default: equirect the "
                                               "lens's FOV, cylindrical 120)")
    p.add_argument("--yaw", type=float, default=0.0, help="turn right (deg)")
    p.add_argument("--pitch", type=float, default=0.0, help="turn up (deg)")
    p.add_argument("--roll", type=float, default=0.0, help="roll about the view axis (deg; not for cubemap)")
    p.add_argument("--face", default="all", choices=(*CUBE_FACES, "all"),
                   help="cubemap face; 'all' writes six files (OUT with {face}, or NAME_face.EXT)")
    p.add_argument("--scale", type=float, help="output scale (default 1 unless --size)")
    p.add_argument("--size", type=_size, help="output size N or WxH instead of --scale (cubemap: N)")
    p.add_argument("--aspect", type=float, help="perspective height/width for --scale (default 1)")
    p.add_argument("--interp", default="bilinear", choices=METHODS,
                   help=f"resampling method ({RECOMMENDED}: recommended when shrinking)")
    p.add_argument("--lod-bias", type=float, default=0.0,
                   help="prefilter / mipmap / aniso: blur bias in octaves (positive = blurrier)")
    p.add_argument("--supersample", type=int, help="supersample: sub-pixel grid per axis (default from the map)")
    p.add_argument("--taps", type=int, help="aniso: taps along the footprint's major axis (default from the map)")
    p.add_argument("--grey", action="store_true", help="convert to grey first (as the paper does)")
    p.add_argument("--fill", type=_fill, default=0.0, help="value of pixels the lens does not see (N or B,G,R)")
    p.add_argument("--out", required=True, help="output image; for a sequence a video or numbered images")
    p.add_argument("--mask", help="also write the validity mask (255 = seen) to this path")
    p.add_argument("--frames", type=_span, metavar="A:B", help="sequence: only frames A to B-1 (from 0)")
    p.add_argument("--every", type=_positive, default=1, metavar="N", help="sequence: every N-th frame")
    p.add_argument("--fps", type=float, help="video output: frame rate (default: the input video's, else 25)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar for a sequence")
    p.set_defaults(func=run)


def _view_kwargs(args, lens):
    kw = {"yaw": args.yaw, "pitch": args.pitch}
    if args.view != "cubemap":
        kw["roll"] = args.roll
    elif args.roll:
        raise UsageError("cubemap view: --roll is not supported (turn the cube with --yaw/--pitch)")
    if args.view == "perspective":
        if args.fov is not None:
            kw["fov_deg"] = args.fov
        if args.vfov is not None:
            raise UsageError("perspective view: --vfov is not used (give --aspect or --size)")
    elif args.view in ("equirect", "cylindrical"):
        kw["fov_deg"] = args.fov if args.fov is not None else lens.fov_deg
        if args.vfov is not None:
            kw["vfov_deg"] = args.vfov
        elif args.view == "equirect":
            kw["vfov_deg"] = lens.fov_deg
    elif args.fov is not None or args.vfov is not None:
        raise UsageError("cubemap view: faces are 90 deg; --fov/--vfov are not used")
    return kw


def _face_path(out, face):
    if "{face}" in out:
        return out.replace("{face}", face)
    root, ext = os.path.splitext(out)
    return f"{root}_{face}{ext}"


class _Notes:
    """Conversion notes (``imageio.write_image``'s), each said once on stderr."""

    def __init__(self):
        self.said = set()

    def __call__(self, note, where):
        if note and note not in self.said:
            self.said.add(note)
            print(f"note: {where}: {note}", file=sys.stderr)


def _write(path, img, notes=None):
    note = imageio.write_image(path, img)
    if notes is not None:
        notes(note, f"--out {_ext(path)}")


def _ext(path):
    return os.path.splitext(path)[1].lower()


def _natural(path):
    """Sort key over the whole path: digit runs compare as numbers (frame2 before frame10, and a render
    sequence's ``fisheye/0002/image.png`` before ``fisheye/0010/image.png``)."""
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", os.path.normpath(path))]


def classify_input(path):
    """``("image", path)``, ``("images", [paths])`` or ``("video", path)`` for a command-line INPUT.

    A folder gives its image files, a pattern with ``*?[`` the images it
    matches (both in natural order); an existing file with an image
    extension is one image, any other existing file a video.
    """
    if os.path.isdir(path):
        files = sorted((os.path.join(path, f) for f in os.listdir(path) if _ext(f) in IMAGE_EXTS), key=_natural)
        if not files:
            raise UsageError(f"no images in folder {path} (extensions: {', '.join(sorted(IMAGE_EXTS))})")
        return "images", files
    if glob.has_magic(path):
        files = sorted((f for f in glob.glob(path) if os.path.isfile(f) and _ext(f) in IMAGE_EXTS), key=_natural)
        if not files:
            raise UsageError(f"no images match {path}")
        return "images", files
    if not os.path.isfile(path):
        raise UsageError(f"input not found: {path}")
    return ("image", path) if _ext(path) in IMAGE_EXTS else ("video", path)


def _view_of(args, lens, kw, face=None):
    vkw = dict(kw, face=face) if face else kw
    if args.size is not None:
        return make_view(args.view, args.size[0], args.size[1], **vkw)
    return view_at_scale(lens, args.view, args.scale if args.scale is not None else 1.0,
                         aspect=args.aspect if args.view == "perspective" else None, **vkw)


def _scale_text(lens, view):
    try:
        return f"scale {centre_magnification(lens, view):.3f} at the centre"
    except UsageError:
        return "centre not seen by the lens"


def _correct(img, lens, view, args):
    """``(out, valid)`` of one image or frame (as cv2 read it), through ``correction.correct``."""
    return correct(img, lens, view, method=args.interp, fill=args.fill, grey=args.grey, lod_bias=args.lod_bias,
                   supersample=args.supersample, taps=args.taps)


def run(args):
    if args.scale is not None and args.size is not None:
        raise UsageError("give --scale or --size, not both")
    if args.scale is not None and not (args.scale > 0 and math.isfinite(args.scale)):
        raise UsageError(f"--scale must be > 0, got {args.scale:g}")
    if args.supersample is not None and args.supersample < 1:
        raise UsageError(f"--supersample must be >= 1, got {args.supersample}")
    if args.taps is not None and args.taps < 1:
        raise UsageError(f"--taps must be >= 1, got {args.taps}")
    if args.fps is not None and not (args.fps > 0 and math.isfinite(args.fps)):
        raise UsageError(f"--fps must be > 0, got {args.fps:g}")
    lens = load(args.model)
    kind, source = classify_input(args.image)
    kw = _view_kwargs(args, lens)
    if args.view == "cubemap" and args.size is not None and args.size[0] != args.size[1]:
        raise UsageError("cubemap faces are square: give --size N")
    if kind != "image":
        return _run_sequence(args, lens, kw, kind, source)
    if args.frames is not None or args.every != 1:
        raise UsageError("--frames / --every need a video, a folder or a glob of images as INPUT")
    faces = [None]
    if args.view == "cubemap":
        faces = list(CUBE_FACES) if args.face == "all" else [args.face]
    several = len(faces) > 1
    paths = [(_face_path(args.out, f) if several else args.out,
              (_face_path(args.mask, f) if several else args.mask) if args.mask else None) for f in faces]
    outputs = [(p, "--out") for p, _ in paths] + [(m, "--mask") for _, m in paths if m]
    for path, what in outputs:          # every output refused before any work (extension, folder)
        imageio.check_writable(path, what, create=False)
    views = _face_views(args, lens, kw, faces) if several and args.size is None else \
        [_view_of(args, lens, kw, f) for f in faces]
    img = imageio.read_image(source)
    for path, what in outputs:          # then their folders made, once the input is known good
        imageio.check_writable(path, what)
    notes = _Notes()
    for face, view, (path, mask) in zip(faces, views, paths):
        out, valid = _correct(img, lens, view, args)
        _write(path, out, notes)
        if mask:
            _write(mask, np.where(valid, 255, 0).astype(np.uint8))
        print(f"wrote {path}: {view.width}x{view.height} {args.view}{' ' + face if face else ''}, "
              f"{_scale_text(lens, view)}, {args.interp}, {100 * valid.mean():.1f} % seen")
    return 0


def _face_views(args, lens, kw, faces):
    """The cube's faces at one size: the largest that ``--scale`` gives at the centre of a face the lens
    sees (a face whose centre it does not see has no scale of its own), said in one line; refused before
    anything is written when the lens sees no face's centre."""
    scale = args.scale if args.scale is not None else 1.0
    sizes = {}
    for f in faces:
        try:
            centre_magnification(lens, make_view("cubemap", 1000, face=f, **kw))
        except UsageError:
            continue
        sizes[f] = view_at_scale(lens, "cubemap", scale, face=f, **kw).width
    if not sizes:
        raise UsageError("cubemap: the lens sees the centre of no cube face, so no face has a scale; give --size N")
    n = max(sizes.values())
    print(f"cube faces {n}x{n}: the largest size at scale {scale:g} among the faces whose centre the lens sees "
          f"({', '.join(f'{f} {w}' for f, w in sizes.items())}); --size N sets it")
    return [make_view("cubemap", n, face=f, **kw) for f in faces]


# -- sequences ------------------------------------------------------------------
class _Frames:
    """The frames of a video or an image list, with their input indices (``--frames``, ``--every``)."""

    def __init__(self, kind, source, span, every):
        self.kind, self.source, self.every = kind, source, every
        self.start, self.stop = span if span is not None else (0, None)
        self.fps = None
        if kind == "video":
            self.cap = cv2.VideoCapture(source)
            if not self.cap.isOpened():
                raise UsageError(f"cannot open video {source} (not a video OpenCV reads, or a damaged file)")
            fps = self.cap.get(cv2.CAP_PROP_FPS)
            self.fps = fps if fps > 0 and math.isfinite(fps) else None
            n = int(self.cap.get(cv2.CAP_PROP_FRAME_COUNT))
            self.listed = n if n > 0 else None
        else:
            self.cap = None
            self.listed = len(source)
        end = self.listed if self.stop is None else (self.stop if self.listed is None else min(self.stop, self.listed))
        self.total = None if end is None else max(0, -(-(end - self.start) // every))

    def name(self, i):
        return self.source if self.kind == "video" else self.source[i]

    def __iter__(self):
        """Yield ``(index, frame)``; raise UsageError at the first frame that cannot be read."""
        if self.kind != "video":
            stop = self.listed if self.stop is None else min(self.stop, self.listed)
            for i in range(self.start, stop, self.every):
                try:
                    img = imageio.read_image(self.source[i])
                except UsageError as e:
                    raise UsageError(f"frame {i}: {e}") from None
                yield i, img
            return
        i = 0
        frame = None
        while self.stop is None or i < self.stop:
            wanted = i >= self.start and (i - self.start) % self.every == 0
            if wanted:
                ok, frame = self.cap.read(frame)   # decode into the last frame's buffer
            else:
                ok = self.cap.grab()
            if not ok:
                if self.listed is not None and i < self.listed:
                    raise UsageError(f"{self.source}: frame {i} of the {self.listed} the file lists cannot be "
                                     "decoded (truncated or damaged video)")
                return
            if wanted:
                yield i, frame
            i += 1

    def close(self):
        if self.cap is not None:
            self.cap.release()


class _Sink:
    """A video writer (codec from the extension) or numbered images; closed whatever happens."""

    def __init__(self, out, fps, fill=0.0):
        self.out, self.fps, self.fill, self.writer, self.n, self.pad = out, fps, fill, None, 0, (0, 0)
        self.notes = _Notes()
        ext = _ext(out)
        if ext in VIDEO_CODECS:
            self.kind = "video"
            imageio.make_folder(os.path.dirname(out) or ".", "--out", out)
        elif _FRAME_FIELD.search(out):
            self.kind = "images"
            self.pattern = out
            imageio.check_writable(out)             # the extension, and the folder (made if need be)
        elif os.path.isdir(out) or out.endswith(os.sep) or not ext:     # a folder (made if need be)
            self.kind = "images"
            imageio.make_folder(out, "--out")
            self.pattern = os.path.join(out, "frame_%06d.png")
        else:
            raise UsageError(f"--out {out}: a sequence is written as a video ({' '.join(VIDEO_CODECS)}) or as "
                             f"numbered images (a printf field such as out_%05d.png, or a folder; image extensions: "
                             f"{imageio.extensions_text()})")

    def open(self, size, frame):
        """Open the video for frames like ``frame`` at ``size`` (w, h) (before the map is built)."""
        if self.kind != "video":
            return
        if frame.dtype != np.uint8:    # said once; numbered images (out_%05d.png) keep 16 bits
            print(f"note: --out {_ext(self.out)}: {frame.dtype.name} frames written as 8-bit video (the codecs take "
                  "8 bits; numbered .png images keep 16, .tif and .exr float)", file=sys.stderr)
        codec = VIDEO_CODECS[_ext(self.out)]
        w, h = size
        self.pad = (w % 2, h % 2)        # the codecs keep even sides only: pad with the fill, drop nothing
        size = (w + self.pad[0], h + self.pad[1])
        self.writer = cv2.VideoWriter(self.out, cv2.VideoWriter_fourcc(*codec), self.fps, size, frame.ndim == 3)
        if not self.writer.isOpened():
            raise UsageError(f"cannot write video {self.out} (unwritable, or codec {codec} cannot take "
                             f"{size[0]}x{size[1]} frames)")

    def write(self, index, img):
        if self.kind == "images":
            _write(self.pattern % index, img, self.notes)
        else:
            img = imageio.to_depth(img, ("uint8",))[0]
            if img.ndim == 3 and img.shape[2] == 4:
                img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
            if any(self.pad):
                fill = self.fill if isinstance(self.fill, tuple) else (self.fill,) * 3
                img = cv2.copyMakeBorder(img, 0, self.pad[1], 0, self.pad[0], cv2.BORDER_CONSTANT, value=fill)
            self.writer.write(img)
        self.n += 1

    def close(self):
        if self.writer is not None:
            self.writer.release()


def _quiet_video_io():
    """Keep FFmpeg's and OpenCV's own log lines off stderr: a failure is reported in one line of ours."""
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")     # AV_LOG_QUIET, read when FFmpeg starts
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)


def _run_sequence(args, lens, kw, kind, source):
    _quiet_video_io()
    if args.view == "cubemap" and args.face == "all":
        raise UsageError("a sequence is corrected into one view: give one --face for a cubemap")
    if _ext(args.out) in IMAGE_EXTS and not _FRAME_FIELD.search(args.out):
        raise UsageError(f"--out {args.out} is one image; a sequence needs a video or numbered images "
                         "(e.g. out_%05d.png)")
    view = _view_of(args, lens, kw, args.face if args.view == "cubemap" else None)
    if args.mask:
        imageio.check_writable(args.mask, "--mask")
    frames = _Frames(kind, source, args.frames, args.every)
    t0 = time.perf_counter()
    sink = bar = valid = None
    try:
        sink = _Sink(args.out, args.fps or frames.fps or 25.0, args.fill)
        for i, img in frames:
            if valid is None:   # the first frame: refuse what cannot be made before the map is built
                frame = prepare_image(img, lens, args.grey)
                check_output(view, frame.shape, frame.dtype, args.interp)
                sink.open(view.size, frame)
                bar = _progress(frames.total, not args.no_progress)
            out, valid = _correct(img, lens, view, args)     # the map is built once, then cached
            sink.write(i, out)
            bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        frames.close()
        if sink is not None:
            sink.close()
    if valid is None:
        raise UsageError(f"no frames in {args.image} for --frames / --every")
    if args.mask:
        _write(args.mask, np.where(valid, 255, 0).astype(np.uint8))
    dt = time.perf_counter() - t0
    rate = f", {sink.fps:g} fps" if sink.kind == "video" else ""
    if any(sink.pad):
        rate += f" (padded to {view.width + sink.pad[0]}x{view.height + sink.pad[1]}: video sides are even)"
    print(f"wrote {sink.n} frames to {args.out}{rate}: {view.width}x{view.height} {args.view}, "
          f"{_scale_text(lens, view)}, {args.interp}, {100 * valid.mean():.1f} % seen; "
          f"{dt:.1f} s, {sink.n / dt:.1f} frames/s")
    return 0


def _progress(total, enabled):
    """A tqdm bar on stderr with the frame rate (only on a terminal)."""
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc="correct", file=sys.stderr, disable=None if enabled else True,
                dynamic_ncols=True)
