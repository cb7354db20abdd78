"""``python -m harness view INPUT --model LENS``: the correction live, in the browser.

Starts a local server (127.0.0.1 only unless ``--host``) and prints its URL;
the page shows the fisheye frame and the corrected view side by side, with
the measures of the view (see :mod:`harness.viewer`).  ``--measure`` prints,
instead, the measures the page shows for one view (the same functions), as
JSON: what the browser tests compare the page with.
"""
from __future__ import annotations

import json
import os
import socket
import sys
import threading
import webbrowser

from core.errors import UsageError
from core.lens import load
from correction import METHODS
from harness.viewer import server as srv
from harness.viewer import session as S

LOCAL = ("127.0.0.1", "localhost", "::1")


def register(sub):
    p = sub.add_parser(
        "view", help="look at the correction live in the browser (two panes, every method, the measures)",
        description="Serve a local page showing the fisheye INPUT (an image, a video, a folder or glob of "
                    "frames, or a scene name, rendered once through the lens) and its corrected view: drag to "
                    "aim (shift-drag: roll), wheel for the field of view, the output scale from 0.125x to 8x, "
                    "the view kind, the method, an A/B swipe between two methods; the local scale as a heat "
                    "overlay, the mosaic index and, on demand, the pan flicker F of the report. "
                    "With --measure, print those measures for one view as JSON instead of serving.")
    p.add_argument("image", metavar="INPUT", help="fisheye image, video, folder or glob of images, or a scene name")
    p.add_argument("--model", required=True, help="lens model file (as harness correct)")
    p.add_argument("--diagnostics", help="calibrate's diagnostics.json for the stated uncertainty "
                                         "(default: the one beside --model, if any)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (anything but 127.0.0.1 exposes the "
                                                      "input to the network)")
    p.add_argument("--port", type=int, default=8765, help="port (0: any free port)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    p.add_argument("--max-side", type=int, default=S.MAX_SIDE,
                   help="largest side of the corrected view (px); wider views are narrowed at the same scale")
    p.add_argument("--spp", type=int, default=16, help="samples per pixel when INPUT is a scene name")
    p.add_argument("--draft-quality", type=int, default=S.DRAFT_QUALITY, metavar="Q",
                   help="JPEG quality (1-100) of the frames sent while the view moves; a still view is always sent "
                        f"exact (default {S.DRAFT_QUALITY}; 0: every frame exact)")
    m = p.add_argument_group("--measure: the page's measures for one view, printed as JSON")
    m.add_argument("--measure", action="store_true", help="print the measures of one view and exit")
    m.add_argument("--view", default="perspective", choices=S.KINDS)
    m.add_argument("--fov", type=float)
    m.add_argument("--vfov", type=float)
    m.add_argument("--yaw", type=float, default=0.0)
    m.add_argument("--pitch", type=float, default=0.0)
    m.add_argument("--roll", type=float, default=0.0)
    m.add_argument("--face", default="front", choices=tuple(S.CUBE_FACES))
    m.add_argument("--scale", type=float, default=1.0)
    m.add_argument("--interp", default="bilinear", choices=METHODS)
    m.add_argument("--frame", type=int, default=0, help="frame of a video or sequence (from 0)")
    m.add_argument("--flicker", action="store_true", help="also the pan flicker F (seconds)")
    p.set_defaults(func=run)


def _bind(host, port):
    fam = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(fam, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as e:
        sock.close()
        raise UsageError(f"cannot listen on {host}:{port}: {e.strerror or e}") from None
    sock.listen(16)
    sock.set_inheritable(True)
    return sock


def run(args):
    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port must be in 0..65535, got {args.port}")
    if args.max_side < 16:
        raise UsageError(f"--max-side must be >= 16, got {args.max_side}")
    if not 0 <= args.draft_quality <= 100:
        raise UsageError(f"--draft-quality must be in 0..100, got {args.draft_quality}")
    lens = load(args.model)
    unc = S.load_uncertainty(args.model, args.diagnostics)
    source = S.Source(args.image, lens, spp=args.spp)
    if args.measure:
        return _measure(args, lens, source)
    srv._imports()
    sock = _bind(args.host, args.port)
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{port}/"
    local = args.host in LOCAL
    if not local:
        print(f"warning: serving on {args.host}: anyone who can reach this address sees {args.image}",
              file=sys.stderr)
    viewer = srv.Viewer(lens, source, uncertainty=unc, model_name=os.path.basename(args.model), max_side=args.max_side,
                        draft_quality=args.draft_quality)
    print(f"viewer: {url}  ({source.kind} {source.name}, {source.n_frames} frame(s); Ctrl-C to stop)", flush=True)
    if args.open:
        threading.Timer(0.5, webbrowser.open, (url,)).start()
    srv.serve(viewer, sock, hosts=("127.0.0.1", "localhost", "[::1]") if local else None)
    return 0


def _measure(args, lens, source):
    req = {"kind": args.view, "fov": args.fov, "vfov": args.vfov, "yaw": args.yaw, "pitch": args.pitch,
           "roll": args.roll, "face": args.face, "scale": args.scale}
    view, kind, kw, scale, narrowed = S.view_of(lens, req, args.max_side)
    img = source.frame(args.frame)
    out = {"view": {"kind": kind, **kw, "scale": scale, "width": int(view.width), "height": int(view.height),
                    "narrowed": narrowed}, "measures": S.measures(img, lens, view, args.interp)}
    if args.flicker:
        out["flicker"] = S.pan_flicker(img, lens, view, scale, args.interp)
    print(json.dumps(out, indent=1))
    return 0
