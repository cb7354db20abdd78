"""``python -m harness lens``: list the models, inspect or convert a lens file, export it to another tool.

``--export FORMAT --out FILE`` writes the lens in an OpenCV, Kalibr, COLMAP or
OCamCalib file (:mod:`core.lens.formats`): converted exactly where the target family
holds the lens, else fitted to it over the image circle (the approximation floor's
fit, :func:`solvers.floor.best_member`), and the conversion error measured over the
circle (:mod:`metrics.accuracy`) and printed.  A family that cannot represent the
lens's field of view is refused (one line, exit 2); one whose owner's code, or whose
fitted member, holds less of it is written with a warning naming the largest field
angle it is faithful to.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from core.errors import UsageError
from core.lens import MODELS, LensSpecError, formats, load, preset, save
from metrics.accuracy import angular_error, pixel_error
from solvers.floor import best_member

EPILOG = """examples:
  python -m harness lens                                   # the models
  python -m harness lens out/cal/model.json                # inspect a lens file (any format below)
  python -m harness lens out/cal/model.json --export opencv --out cam.yml
  python -m harness lens out/cal/model.json --export kalibr --kalibr-model eucm --out camchain.yaml
  python -m harness lens out/cal/model.json --export colmap --colmap-model OPENCV_FISHEYE --out cameras.txt
  python -m harness lens out/cal/model.json --export ocamcalib --out calib_results.txt
  python -m harness lens double_sphere --size 1024 --fov 185 --export kalibr --out ds.yaml   # a preset

export formats: opencv (cv2.fisheye K/D), omnidir (cv2.omnidir K/D/xi), kalibr (--kalibr-model
ds|eucm|omni-radtan|pinhole-equi), colmap (--colmap-model OPENCV_FISHEYE|SIMPLE_RADIAL_FISHEYE|
RADIAL_FISHEYE|THIN_PRISM_FISHEYE|FOV), ocamcalib (calib_results.txt with world2cam's invpol)."""


def register(sub):
    p = sub.add_parser("lens", help="list lens models; show, convert or export a lens file",
                       description="Without FILE: list every lens model and its parameters. With FILE "
                                   "(project JSON, OCamCalib calib_results.txt, OpenCV fisheye / omnidir "
                                   "YAML/XML/JSON, a Kalibr camchain, a COLMAP cameras.txt) or a model name "
                                   "(its preset): print the model, its image circle and radius per field "
                                   "angle; --to-json writes it in the project schema, --export in another "
                                   "tool's.", epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", nargs="?", help="lens file to inspect, or a model name for its preset")
    p.add_argument("--to-json", metavar="OUT", help="write the lens as project JSON")
    p.add_argument("--fov", type=float, help="override the field of view (deg) when importing; a preset's "
                                             "field of view (default 185)")
    p.add_argument("--size", default="1024", help="a preset's image size, W or W,H (default 1024)")
    p.add_argument("--export", choices=formats.FORMATS, metavar="FORMAT",
                   help=f"write the lens for another tool: {', '.join(formats.FORMATS)} (with --out)")
    p.add_argument("--out", help="the exported file")
    p.add_argument("--kalibr-model", choices=formats.VARIANTS["kalibr"],
                   help="Kalibr model of --export kalibr (default ds)")
    p.add_argument("--colmap-model", choices=formats.VARIANTS["colmap"],
                   help="COLMAP model of --export colmap (default OPENCV_FISHEYE)")
    p.set_defaults(func=run)


# -- export ------------------------------------------------------------------------------


def conversion_error(model, member, n=256) -> dict:
    """How far the exported ``member`` is from ``model`` over ``model``'s image circle.

    The angle between the two lenses' rays of each pixel of an ``n``-across grid
    (arcmin) and the distance from each pixel to where ``member`` images its true
    ray (px), over the whole circle and below 85 deg; ``coverage``: the fraction of
    the grid ``member`` maps.
    """
    ang = angular_error(model, member, n=n)
    px = pixel_error(model, member, n=n, align_rotation=False, max_field_deg=None)
    px85 = pixel_error(model, member, n=n, align_rotation=False, max_field_deg=85.0)
    return {"mean_arcmin": ang["mean"], "max_arcmin": ang["max"], "mean_px": px["mean"], "max_px": px["max"],
            "max_px_85": px85["max"], "coverage": min(ang["coverage"], px["coverage"])}


def export_lens(model, fmt, out, variant=None, n=256) -> dict:
    """Write ``model`` for another tool and say how faithful the file is.

    Parameters
    ----------
    model : LensModel
    fmt : str
        A format of :data:`core.lens.formats.FORMATS`.
    out : str
        The file to write (its ending must suit the format).
    variant : str or None
        The Kalibr / COLMAP model (default ``ds`` / ``OPENCV_FISHEYE``).
    n : int
        Grid across the image circle of the conversion error.

    Returns
    -------
    dict
        ``target`` (its label), ``kind`` (``exact`` or ``fitted``), ``member`` (the
        lens the file holds), ``error`` (:func:`conversion_error`),
        ``faithful_deg`` (the largest field angle the file is faithful to with its
        owner's code), ``warnings`` and ``notes`` (lines), ``path``.

    Raises
    ------
    UsageError
        Where the family cannot represent the lens's field of view, or no member
        of it fits the lens.
    """
    t = formats.target(fmt, variant)
    t.check_path(out)
    fam = t.family
    if model.fov_deg > fam.max_fov_deg:
        raise UsageError(f"{t.label} cannot represent this lens's {model.fov_deg:g} deg field of view: its "
                         f"formula is defined on the normalised plane, at most {fam.max_fov_deg:g} deg "
                         f"(choose another model, or --fov {fam.max_fov_deg:g} to export the central part)")
    try:
        member = t.exact(model)
    except LensSpecError:
        member = None
    kind, reason = "exact", ""
    if member is None:
        kind = "fitted"
        member, reason = best_member(model, fam)
        if member is None:
            raise UsageError(f"{t.label}: no valid member of the family fits this {model.name} lens ({reason})")
        # the member's field of view: the fit's (what the circle's rim sees through it), widened to the
        # lens's where the member holds that (so it maps every pixel and ray of the lens)
        for fov in (max(member.fov_deg, model.fov_deg), model.fov_deg):
            try:
                member = member.with_params(fov_deg=fov)
                break
            except LensSpecError:
                pass
    err = conversion_error(model, member, n)
    warnings = []
    half = model.fov_deg / 2
    faithful = min(half, member.fov_deg / 2)
    if member.fov_deg < model.fov_deg * (1 - 1e-9):
        warnings.append(f"the fitted {t.label} member is valid only to {member.fov_deg / 2:.2f} deg off axis "
                        f"(a {member.fov_deg:.2f} deg field), not this lens's {half:.2f} deg: {reason}")
    if t.plane and faithful > 90.0:
        faithful = 90.0
        warnings.append(f"{t.owner} works on the normalised plane (x/z, y/z): its own code is faithful to "
                        f"90 deg off axis (a 180 deg field), not this lens's {half:.2f} deg; the file's parameters "
                        f"hold the whole circle where theta is taken from the ray (python -m harness lens FILE)")
    t.write(member, out)
    return {"target": t.label, "kind": kind, "member": member, "error": err, "faithful_deg": faithful,
            "warnings": warnings, "notes": t.notes(member), "path": os.fspath(out)}


def report_line(model, rep) -> str:
    """One line on an export: what was done and the conversion error."""
    e = rep["error"]
    how = "exact conversion" if rep["kind"] == "exact" else f"fitted to the {model.name} lens over its image circle"
    cov = "" if e["coverage"] >= 1.0 else f", {100 * e['coverage']:.2f} % of the circle mapped"
    return (f"export {rep['target']}: {how}; conversion error mean {e['mean_arcmin']:.3g} / max "
            f"{e['max_arcmin']:.3g} arcmin, mean {e['mean_px']:.3g} / max {e['max_px']:.3g} px over the circle "
            f"(max {e['max_px_85']:.3g} px below 85 deg){cov} -> {rep['path']}")


def print_export(model, rep) -> None:
    """:func:`report_line` and the notes on stdout, each warning as one ``warning:`` line on stderr."""
    print(report_line(model, rep))
    for note in rep["notes"]:
        print(f"  {note}")
    for w in rep["warnings"]:
        print(f"warning: {rep['target']}: {w}", file=sys.stderr)


def parse_exports(spec: str) -> list:
    """``FORMAT[:VARIANT][,FORMAT[:VARIANT]...]`` as ``[(format, variant or None), ...]``
    (each format once; the targets checked); UsageError otherwise."""
    out = []
    for item in (s.strip() for s in str(spec).split(",")):
        if not item:
            continue
        fmt, _, variant = item.partition(":")
        try:
            formats.target(fmt, variant or None)
        except LensSpecError as e:
            raise UsageError(f"--export {item}: {e}") from None
        if fmt in (f for f, _ in out):
            raise UsageError(f"--export names {fmt} twice (one file of each format is written)")
        out.append((fmt, variant or None))
    if not out:
        raise UsageError("--export needs at least one format")
    return out


def export_beside(model_path, exports) -> list:
    """Export the lens file ``model_path`` in each ``(format, variant)`` into its folder, under the
    format's usual name (``opencv_fisheye.yml``, ``camchain.yaml``, ``cameras.txt``, ...), and print each."""
    m = load(model_path)
    reps = []
    for fmt, variant in exports:
        out = os.path.join(os.path.dirname(os.fspath(model_path)), formats.target(fmt, variant).file_name)
        rep = export_lens(m, fmt, out, variant)
        print_export(m, rep)
        reps.append(rep)
    return reps


# -- the command ------------------------------------------------------------------------


def _size(text):
    try:
        vals = [int(v) for v in str(text).split(",")]
    except ValueError:
        raise UsageError(f"--size must be W or W,H in pixels, got {text!r}") from None
    if len(vals) not in (1, 2) or min(vals) <= 0:
        raise UsageError(f"--size must be W or W,H in pixels, got {text!r}")
    return (vals[0], vals[-1])


def _lens_of(args):
    if not os.path.exists(args.file) and args.file in MODELS:
        return preset(args.file, _size(args.size), 185.0 if args.fov is None else args.fov)
    m = load(args.file)
    return m if args.fov is None else m.with_params(fov_deg=args.fov)


def run(args):
    if not args.file:
        for name, cls in MODELS.items():
            ps = ", ".join(f"{k} ({cls.param_doc.get(k, '')})" for k in cls.param_names)
            print(f"{name:16s} max fov {cls.max_fov_deg:g} deg; params: {ps}")
        return 0
    if args.export and not args.out:
        raise UsageError("--export needs --out FILE")
    if args.out and not args.export:
        raise UsageError("--out is the file of --export FORMAT")
    if args.kalibr_model and args.export != "kalibr":
        raise UsageError("--kalibr-model goes with --export kalibr")
    if args.colmap_model and args.export != "colmap":
        raise UsageError("--colmap-model goes with --export colmap")
    if args.export:  # before anything is printed
        formats.target(args.export, args.kalibr_model or args.colmap_model).check_path(args.out)
    m = _lens_of(args)
    print(json.dumps(m.to_dict(), indent=2))
    cx, cy, R = m.image_circle()
    print(f"image circle: centre ({cx:.3f}, {cy:.3f}) px, radius {R:.3f} px at theta = {m.fov_deg / 2:g} deg")
    print("theta_deg  radius_px (along +x)")
    for deg in np.linspace(0, m.fov_deg / 2, 7):
        t = math.radians(deg)
        px, ok = m.project([[math.sin(t), 0.0, math.cos(t)]])
        print(f"{deg:9.2f}  {math.hypot(px[0, 0] - cx, px[0, 1] - cy) if ok[0] else float('nan'):9.3f}")
    if args.to_json:
        save(m, args.to_json)
        print(f"wrote {args.to_json}")
    if args.export:
        print_export(m, export_lens(m, args.export, args.out, args.kalibr_model or args.colmap_model))
    return 0
