"""``python -m harness lens``: list the models, inspect or convert a lens file."""
from __future__ import annotations

import json
import math

import numpy as np

from core.lens import MODELS, load, save


def register(sub):
    p = sub.add_parser("lens", help="list lens models; show or convert a lens file",
                       description="Without FILE: list every lens model and its parameters. With FILE "
                                   "(project JSON, OCamCalib calib_results.txt, OpenCV fisheye YAML/XML): "
                                   "print the model, its image circle and radius per field angle; "
                                   "--to-json writes it in the project schema.")
    p.add_argument("file", nargs="?", help="lens file to inspect")
    p.add_argument("--to-json", metavar="OUT", help="write the lens as project JSON")
    p.add_argument("--fov", type=float, help="override the field of view (deg) when importing")
    p.set_defaults(func=run)


def run(args):
    if not args.file:
        for name, cls in MODELS.items():
            ps = ", ".join(f"{k} ({cls.param_doc.get(k, '')})" for k in cls.param_names)
            print(f"{name:16s} max fov {cls.max_fov_deg:g} deg; params: {ps}")
        return 0
    m = load(args.file)
    if args.fov is not None:
        m = m.with_params(fov_deg=args.fov)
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
    return 0
