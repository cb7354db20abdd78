"""``python -m harness render``: fisheye renders, reference views and sequences with truth."""
from __future__ import annotations

import argparse
import math

from core import lens as L
from core import views as V
from core.errors import UsageError
from scenes import effects as E
from scenes import render as R
from scenes.library import SCENES
from scenes.plugin import register as reg

EPILOG = """examples:
  python -m harness render --scene room --lens equidistant --fov 185 --size 1024 --spp 64 --seed 0 --out DIR
  python -m harness render --scene checker --lens-file spec.json --out DIR
  python -m harness render --scene room --view perspective --fov 90 --yaw 30 --pitch 0 --size 512 --out DIR
  python -m harness render --scene room --view equirect --fov 185 --vfov 185 --size 1024x1024 --out DIR
  python -m harness render --scene room --frames 8 --motion yaw:0.1 --view perspective --out DIR

  python -m harness render --scene room --sensor-format cropped --size 748x480 --housing grey --rim-width 6 \
      --blur 0.5,2 --chromatic 0.002 --shot-noise --jpeg 85 --out DIR

outputs: DIR/image.png (16-bit; 8-bit with --bits 8 or --jpeg), DIR/image.exr, DIR/truth.json,
DIR/truth.npz, DIR/scene.xml (DIR/image.jpg with --jpeg)
lens and sensor effects (all off by default; recorded in truth.json render.effects; see scenes/effects.py
for their order and formulas) apply to fisheye renders and sequences, not to reference views
(sequences: DIR/fisheye/NNNN/..., DIR/view/NNNN/..., DIR/sequence.json)"""


def register(sub):
    p = sub.add_parser("render", help="render a scene (fisheye, reference view or sequence) with ground truth",
                       description="Render a scene through a lens of the zoo with Mitsuba and write the "
                                   "image and its exact ground truth (lens, pose, image circle, every 3D "
                                   "line's visible image curve, per-pixel rays and depth).",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", default="room", help=f"scene: {', '.join(SCENES)} (default room)")
    p.add_argument("--pose", default=None, help="named camera pose of the scene (default: the "
                   "scene's default; e.g. 'axis' for the axis-aligned camera)")
    p.add_argument("--lens", default="equidistant", help="lens preset (a model of the zoo; see "
                   "'python -m harness lens'), default equidistant")
    p.add_argument("--lens-file", default=None, help="lens spec file (JSON, OCamCalib txt, OpenCV yml); "
                   "overrides --lens/--fov/--size for the fisheye")
    p.add_argument("--fov", type=float, default=None, help="field of view in degrees: the lens's "
                   "(default 185) or, with --view, the view's horizontal FOV (default 90 / 185)")
    p.add_argument("--vfov", type=float, default=None, help="vertical span of an equirect/cylindrical view (deg)")
    p.add_argument("--size", default="1024", help="image size N or WxH (default 1024; views 512)")
    p.add_argument("--spp", type=int, default=64, help="samples per pixel (default 64; square for stratified)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed (default 0)")
    p.add_argument("--filter", default="tent", help="reconstruction filter: tent (default, unbiased "
                   "line centres), box, gaussian")
    p.add_argument("--sampler", default="stratified", help="stratified (default) or independent")
    p.add_argument("--deterministic", action="store_true", help="bit-identical output: box filter, "
                   "power-of-two spp")
    p.add_argument("--noise", type=float, default=0.0, help="std of Gaussian sensor noise (image units)")
    p.add_argument("--vignetting", type=float, default=0.0, help="a in 1 - a (theta/theta_max)^2")
    g = p.add_argument_group("lens and sensor effects (fisheye only; off by default)")
    g.add_argument("--housing", default=None, help="outside the image circle: black (default), grey "
                   "(a lit grey barrel), bright (the barrel brighter than most of the scene), textured (grey with "
                   "seeded noise and knurled rings)")
    g.add_argument("--rim-width", type=float, default=None, help="soft rim: the image falls off into the "
                   "housing over PX pixels centred on the circle (default 0: the render's own edge)")
    g.add_argument("--reflection", type=float, default=None, help="peak of a bright reflection ring just "
                   "outside the circle (default 0: none)")
    g.add_argument("--sensor-format", default=None, help="circular (default; R = 0.96 min(W,H)/2), tight "
                   "(R = 0.985 min(W,H)/2: all but touching the four edges), overfill (R = 1.04 min(W,H)/2: "
                   "crossing all four edges), cropped "
                   "(R = 0.6 H: clipped top and bottom; --size N means N x round(480N/748)), fullframe "
                   "(R = 1.02 hypot(W,H)/2: no rim in frame; --size N means N x round(2N/3))")
    g.add_argument("--blur", default=None, help="Gaussian PSF sigma PX[,PX_AT_RIM] in pixels, linear in the "
                   "field angle from the centre to theta_max")
    g.add_argument("--chromatic", type=float, default=None, help="lateral chromatic aberration: red scaled "
                   "by 1+SCALE, blue by 1-SCALE about the principal point (|SCALE| <= 0.05)")
    g.add_argument("--exposure", type=float, default=None, help="gain on the linear image before the sensor "
                   "(highlights above 1 clip; default 1)")
    g.add_argument("--shot-noise", action="store_true", default=None, help="Poisson shot noise "
                   "(--full-well electrons at value 1)")
    g.add_argument("--full-well", type=float, default=None, help="electrons at value 1 (default 1000)")
    g.add_argument("--read-noise", type=float, default=None, help="Gaussian read noise, std in electrons "
                   "(default 0)")
    g.add_argument("--bits", type=int, default=None, help="8: quantise to 8 bits (8-bit PNG); default 16")
    g.add_argument("--jpeg", type=int, default=None, help="JPEG at QUALITY 1..100 (image.png: the decoded "
                   "8-bit pixels; image.jpg: the file)")
    p.add_argument("--view", default=None, help="render a reference view instead: perspective, "
                   "equirect, cylindrical")
    p.add_argument("--yaw", type=float, default=0.0, help="view yaw (deg, + right)")
    p.add_argument("--pitch", type=float, default=0.0, help="view pitch (deg, + up)")
    p.add_argument("--roll", type=float, default=0.0, help="view roll (deg)")
    p.add_argument("--fisheye-size", default=None, help="with --view: size of the fisheye "
                   "(with --lens) whose scene the view shows; line widths follow that lens "
                   "(default: --size, so views and fisheye renders of one size show one scene)")
    p.add_argument("--frames", type=int, default=None, help="render a sequence of N frames")
    p.add_argument("--motion", default="yaw:0.1", help="sequence motion AXIS:PX, a rotation about "
                   "the camera's yaw/pitch/roll axis of PX pixels at the image centre per frame "
                   "(default yaw:0.1)")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the render cache")
    p.add_argument("--cache-dir", default=None, help="render cache folder (default $HARNESS_RENDER_CACHE "
                   "or ~/.cache/fisheye-harness/render)")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=run)
    return p


def parse_size(text):
    t = str(text).lower()
    try:
        if "x" in t:
            w, h = (int(a) for a in t.split("x"))
        else:
            w = h = int(t)
    except ValueError:
        raise UsageError(f"--size must be N or WxH, got {text!r}") from None
    if w <= 0 or h <= 0:
        raise UsageError(f"--size must be positive, got {text!r}")
    return w, h


def parse_motion(text):
    try:
        axis, amount = text.split(":")
        amount = float(amount)
    except ValueError:
        raise UsageError(f"--motion must be AXIS:PX (e.g. yaw:0.1), got {text!r}") from None
    if not math.isfinite(amount):
        raise UsageError("--motion amount must be finite")
    return axis, amount


def effects_of(args) -> dict:
    """The validated effects of the command line (only those not at their default)."""
    return E.effect_settings(**{k: getattr(args, k) for k in E.KEYS})


def _lens(args, size, sensor_format="circular"):
    if args.lens_file:
        if sensor_format != "circular":
            raise UsageError("--sensor-format sets the lens's focal length: give --lens, not --lens-file")
        return L.load(args.lens_file)
    if args.lens not in L.MODELS:
        raise UsageError(f"unknown lens {args.lens!r}; valid: {', '.join(L.MODELS)}")
    cls = L.MODELS[args.lens]
    fov = min(185.0, cls.max_fov_deg) if (args.fov is None or args.view) else args.fov
    if not (0.0 < fov <= cls.max_fov_deg):
        raise UsageError(f"--fov {fov:g} is outside the {args.lens} model's range (0, {cls.max_fov_deg:g}]")
    if sensor_format != "circular":
        return E.format_lens(args.lens, size, fov, sensor_format)
    return L.preset(args.lens, image_size=size, fov_deg=fov)


def run(args) -> int:
    if args.scene not in SCENES:
        raise UsageError(f"unknown scene {args.scene!r}; valid: {', '.join(SCENES)}")
    size = parse_size(args.size)
    settings = R.render_settings(args.spp, args.seed, args.filter, args.sampler, args.noise,
                                 args.vignetting, args.deterministic)
    effects = effects_of(args)
    fmt = E.full(effects)["sensor_format"]
    if effects and args.view:
        raise UsageError("lens and sensor effects apply to fisheye renders, not to --view")
    if "x" not in str(args.size).lower():   # a single N: the format's frame N wide
        size = E.format_size(size[0], fmt)
    reg()   # variant / LLVM problems: one line, exit 2
    view = None
    if args.view:
        kinds = ("perspective", "equirect", "cylindrical")
        if args.view not in kinds:
            raise UsageError(f"unknown view {args.view!r}; valid: {', '.join(kinds)}")
        d = {"kind": args.view, "width": size[0], "height": size[1], "yaw": args.yaw,
             "pitch": args.pitch, "roll": args.roll}
        if args.fov is not None:
            d["fov_deg"] = args.fov
        if args.vfov is not None and args.view != "perspective":
            d["vfov_deg"] = args.vfov
        view = V.view_from_dict(d)
    # the fisheye lens also sets the scene's line widths for a view, so that
    # views and fisheye renders of the same scene agree
    fsize = size if (view is None or args.fisheye_size is None) else parse_size(args.fisheye_size)
    lens = _lens(args, fsize, fmt)
    common = dict(pose=args.pose, spp=settings["spp"], seed=settings["seed"], filter=settings["filter"],
                  sampler=settings["sampler"], use_cache=not args.no_cache, cache_dir=args.cache_dir)
    if args.frames is not None:
        axis, amount = parse_motion(args.motion)
        res = R.render_sequence(args.scene, lens, frames=args.frames, axis=axis, px_per_frame=amount,
                                view=view, out_dir=args.out, effects=effects, **common)
        n = len(res["fisheye"])
        print(f"wrote {n} fisheye frames" + (f" and {len(res['view'])} {view.kind} views" if view else "")
              + f" to {args.out}")
        return 0
    if view is not None:
        res = R.render_view(args.scene, view, lens=lens, out_dir=args.out, **common)
    else:
        res = R.render_fisheye(args.scene, lens, out_dir=args.out, noise=settings["noise"],
                               vignetting=settings["vignetting"], deterministic=settings["deterministic"],
                               effects=effects, **common)
    how = "cache hit" if res["cached"] else f"rendered in {res['seconds']:.1f} s"
    print(f"wrote {args.out} ({how})")
    return 0
