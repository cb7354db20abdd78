"""``python -m harness correct IMAGE --model lens.json ...``: fisheye -> perspective / panorama."""
from __future__ import annotations

import argparse
import math
import os

from core.errors import UsageError
from core.lens import load
from core.views import CUBE_FACES
from correction import METHODS, VIEW_KINDS, centre_magnification, correct, make_view, view_at_scale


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


def register(sub):
    p = sub.add_parser(
        "correct", help="turn a fisheye image into a perspective or panorama view at any scale",
        description="Correct a fisheye IMAGE taken through the lens in --model (project JSON, OCamCalib "
                    "calib_results.txt or OpenCV fisheye YAML/XML) into a perspective view, the paper's "
                    "'rectangular' image (equirect), a cylindrical panorama or cube-map faces. "
                    "--scale is output pixels per source pixel at the view centre (the geometric mean of the "
                    "two directions; see correction.magnification); --size sets the size directly.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("image", help="fisheye image (any format OpenCV reads)")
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
    p.add_argument("--interp", default="bilinear", choices=METHODS, help="resampling method")
    p.add_argument("--lod-bias", type=float, default=0.0, help="mipmap / aniso: level bias (positive = blurrier)")
    p.add_argument("--supersample", type=int, help="supersample: sub-pixel grid per axis (default from the map)")
    p.add_argument("--taps", type=int, help="aniso: taps along the footprint's major axis (default from the map)")
    p.add_argument("--grey", action="store_true", help="convert to grey first (as the paper does)")
    p.add_argument("--fill", type=_fill, default=0.0, help="value of pixels the lens does not see (N or B,G,R)")
    p.add_argument("--out", required=True, help="output image path")
    p.add_argument("--mask", help="also write the validity mask (255 = seen) to this path")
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


def _write(path, img):
    import cv2

    try:
        ok = cv2.imwrite(path, img)
    except cv2.error as e:
        raise UsageError(f"cannot write {path}: {str(e).strip().splitlines()[-1]}") from None
    if not ok:
        raise UsageError(f"cannot write {path} (unknown extension, unwritable folder or unsupported dtype)")


def run(args):
    import cv2
    import numpy as np

    if args.scale is not None and args.size is not None:
        raise UsageError("give --scale or --size, not both")
    if args.scale is not None and not (args.scale > 0 and math.isfinite(args.scale)):
        raise UsageError(f"--scale must be > 0, got {args.scale:g}")
    if args.supersample is not None and args.supersample < 1:
        raise UsageError(f"--supersample must be >= 1, got {args.supersample}")
    if args.taps is not None and args.taps < 1:
        raise UsageError(f"--taps must be >= 1, got {args.taps}")
    lens = load(args.model)
    if not os.path.isfile(args.image):
        raise UsageError(f"image not found: {args.image}")
    img = cv2.imread(args.image, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise UsageError(f"cannot read image {args.image}")
    kw = _view_kwargs(args, lens)
    faces = [None]
    if args.view == "cubemap":
        faces = list(CUBE_FACES) if args.face == "all" else [args.face]
        if args.size is not None and args.size[0] != args.size[1]:
            raise UsageError("cubemap faces are square: give --size N")
    for face in faces:
        vkw = dict(kw, face=face) if face else kw
        if args.size is not None:
            view = make_view(args.view, args.size[0], args.size[1], **vkw)
        else:
            view = view_at_scale(lens, args.view, args.scale if args.scale is not None else 1.0,
                                 aspect=args.aspect if args.view == "perspective" else None, **vkw)
        out, valid = correct(img, lens, view, method=args.interp, fill=args.fill, grey=args.grey,
                             lod_bias=args.lod_bias, supersample=args.supersample, taps=args.taps)
        path = _face_path(args.out, face) if face and len(faces) > 1 else args.out
        _write(path, out)
        if args.mask:
            _write(_face_path(args.mask, face) if face and len(faces) > 1 else args.mask,
                   np.where(valid, 255, 0).astype(np.uint8))
        try:
            sc = f"scale {centre_magnification(lens, view):.3f} at the centre"
        except UsageError:
            sc = "centre not seen by the lens"
        print(f"wrote {path}: {view.width}x{view.height} {args.view}{' ' + face if face else ''}, {sc}, "
              f"{args.interp}, {100 * valid.mean():.1f} % seen")
    return 0
