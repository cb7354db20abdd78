"""The viewer's server: Starlette on uvicorn, one static page, one WebSocket.

Why this stack: Starlette is a small, maintained ASGI toolkit whose
WebSocket is the whole transport (no build step, no client library: the
page uses the browser's own ``WebSocket``); uvicorn runs it in the command's
process.  A still view's frame travels as raw 8-bit RGB (or grey; the page
adds the alpha and calls ``putImageData``), so what the page paints is byte
for byte what ``correction.correct`` returned.  While the view moves (the
page marks those requests ``draft``) frames are corrected through a draft
map (``correction.draft_map``: exact every 4th pixel, bilinear between, a
quarter of the CPU of the exact map) and travel as JPEG
(``session.draft_jpeg``, a tenth of the bytes), at the size the pane shows
them where that is smaller (``session.shown_size``): the exact map and a
raw 3 MB frame held a drag to 7 updates/s on two cores.  Once the view has stayed still for :data:`MEASURE_DELAY` its
exact frame follows, then its measures.

Safety: the app answers ``/``, its three static files (read once, at start)
and ``/ws``; nothing a request names reaches the file system (frames come
from the INPUT given on the command line).  Requests whose ``Host`` is not
the address served are refused (DNS rebinding), and a WebSocket from a page
of another origin is closed.  Work for a request runs in a thread; a request
that fails sends one readable line to the page and the server goes on.
"""
from __future__ import annotations

import asyncio
import json
import math
import struct
import threading
import time
from pathlib import Path

import cv2

from core.errors import USER_ERRORS, UsageError
from correction import METHODS, build_map, correct, draft_map, magnification
from correction.maps import is_cached
from harness.viewer import session as S

STATIC = Path(__file__).with_name("static")
#: the files the server serves: URL path -> (file under static/, media type)
FILES = {"/": ("index.html", "text/html; charset=utf-8"),
         "/viewer.js": ("viewer.js", "text/javascript; charset=utf-8"),
         "/viewer.css": ("viewer.css", "text/css; charset=utf-8")}
#: seconds a view must stay unchanged before its measures are computed
MEASURE_DELAY = 0.15
#: seconds to wait for the page's paint of the last frame before sending the next one anyway
ACK_TIMEOUT = 5.0


def _imports():
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError as e:
        raise UsageError(f"the viewer needs Starlette and uvicorn ({e.name} is missing): "
                         "pip install -e '.[viewer]'") from None


class Viewer:
    """What one server shows: the lens, the input, the stated uncertainty (shared by every page)."""

    def __init__(self, lens, source: S.Source, *, uncertainty=None, model_name="", max_side=S.MAX_SIDE,
                 draft_quality=S.DRAFT_QUALITY):
        self.lens, self.source, self.max_side = lens, source, max_side
        self.draft_quality = int(draft_quality)
        self.model_name = model_name
        self.uncertainty = S.uncertainty_overlay(lens, uncertainty)
        self.circle = S.image_circle(lens)

    def hello(self) -> dict:
        """The page's first message: what there is to show and choose from."""
        lens = self.lens
        return {"type": "hello", "source": self.source.describe(), "lens": {
            "name": self.model_name, "model": lens.to_dict().get("model"), "fov_deg": lens.fov_deg,
            "image_size": list(lens.image_size), "principal_point": list(lens.principal_point)},
            "circle": self.circle, "uncertainty": self.uncertainty, "methods": list(METHODS),
            "kinds": list(S.KINDS), "faces": list(S.CUBE_FACES), "scale_range": list(S.SCALE_RANGE),
            "max_side": self.max_side, "heat_octaves": S.HEAT_OCTAVES, "draft_quality": self.draft_quality}

    def render(self, req: dict, sent_frame):
        """The answer to one view request (runs in a worker thread).

        Returns ``(header, buffers, last)``, ``last`` what the measures need.
        A request marked ``draft`` (the view is moving) is answered through
        ``correction.draft_map`` with JPEG panes, unless drafts are off."""
        t0 = time.perf_counter()
        started = time.time()
        lens = self.lens
        view, kind, kw, scale, narrowed = S.view_of(lens, req, self.max_side)
        methods = [req.get("method", "bilinear")]
        if req.get("ab"):
            methods.append(req.get("methodB", "bilinear"))
        for m in methods:
            if m not in METHODS:
                raise UsageError(f"unknown method {m!r}; valid: {', '.join(METHODS)}")
        frame = int(_int(req.get("frame", 0)))
        img = self.source.frame(frame)
        draft = bool(req.get("draft")) and self.draft_quality > 0
        cached = is_cached(lens, view)
        coarse = draft and not cached           # a view seen before has its exact map already
        shown = S.shown_size(req.get("stage"), view) if draft else None
        m = draft_map(lens, view) if coarse else build_map(lens, view)
        t_map = time.perf_counter()
        panes, outs, bufs = [], [], []
        for meth in methods:
            out, _ = correct(img, lens, view, meth, prebuilt=m)
            outs.append(out)
            px = S.to_wire(out)
            if shown is not None:     # a draft at the size the pane shows it (the pane's reduction, here)
                px = cv2.resize(px, shown, interpolation=cv2.INTER_AREA)
            panes.append({"method": meth, "w": int(view.width), "h": int(view.height), "ch": _ch(px),
                          "buf": len(bufs), **({"fmt": "jpeg", "sent": [int(px.shape[1]), int(px.shape[0])]}
                                               if draft else {})})
            bufs.append(S.draft_jpeg(px, self.draft_quality) if draft else px)
        t_corr = time.perf_counter()
        head = {"type": "frame", "seq": req.get("seq"), "t_input": req.get("t_input"), "frame": frame,
                "draft": draft,
                "view": {"kind": kind, **{k: v for k, v in kw.items()}, "scale": scale, "width": int(view.width),
                         "height": int(view.height), "narrowed": narrowed},
                "cli": S.correct_args(kind, kw, scale, methods[0]),
                "map_built": not cached and not coarse, "draft_map": coarse, "panes": panes, "footprint": S.footprint(m),
                "seen": float(m.valid.mean())}
        if req.get("heat"):
            head["heat"] = {"w": int(view.width), "h": int(view.height), "ch": 4, "buf": len(bufs)}
            bufs.append(S.heat_overlay(magnification(lens, view)))
        if frame != sent_frame:
            px, k = S.source_display(img)
            head["source"] = {"w": int(px.shape[1]), "h": int(px.shape[0]), "ch": _ch(px), "factor": k,
                              "buf": len(bufs)}
            bufs.append(px)
        head["ms"] = {"map": 1e3 * (t_map - t0), "correct": 1e3 * (t_corr - t_map),
                      "total": 1e3 * (time.perf_counter() - t0)}
        head["clock"] = {"started": 1e3 * started, "done": 1e3 * time.time()}     # epoch ms, for the benchmark
        return head, bufs, (img, view, scale, methods[0], outs[0])


def _line(e) -> str:
    """One readable line for the page: a user error as it is, anything else with its type."""
    text = str(e).strip().splitlines()[-1] if str(e).strip() else ""
    return text if isinstance(e, USER_ERRORS) else f"{type(e).__name__}: {text}"


def _ch(a):
    return 1 if a.ndim == 2 else int(a.shape[2])


def _int(v):
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise UsageError(f"frame must be a number, got {v!r}") from None
    if not math.isfinite(f):
        raise UsageError("frame must be finite")
    return int(f)


def pack(head: dict, bufs) -> bytes:
    """One binary message: u32 length of the JSON header, the header, then the buffers (offsets in it)."""
    offs, pos = [], 0
    for b in bufs:
        offs.append([pos, int(b.nbytes)])
        pos += int(b.nbytes)
    head = dict(head, buffers=offs)
    h = json.dumps(head, separators=(",", ":")).encode()
    pad = (-(4 + len(h))) % 4
    h += b" " * pad
    return b"".join([struct.pack("<I", len(h)), h, *(memoryview(b).cast("B") for b in bufs)])


class Connection:
    """One page: the latest request wins; frames, measures and the flicker job in worker threads.

    A frame is sent once the page has painted the one before (its ``ack``): frames never queue in the
    socket, so what the page paints is never older than one frame in flight and the one being computed."""

    def __init__(self, ws, viewer: Viewer):
        self.ws, self.v = ws, viewer
        self.latest = None
        self.wake = asyncio.Event()
        self.send_lock = asyncio.Lock()
        self.sent_frame = None
        self.last = None            # (img, view, scale, method, out, frame) of the last frame sent
        self.render_count = 0
        self.measure_task = None
        self.flicker_cancel = None
        self.loop = asyncio.get_running_loop()
        self.acked = asyncio.Event()    # the page painted the last frame sent: one frame in flight at most
        self.acked.set()

    async def send_json(self, d):
        async with self.send_lock:
            await self.ws.send_text(json.dumps(d))

    async def send_bytes(self, b):
        async with self.send_lock:
            await self.ws.send_bytes(b)

    async def run(self):
        await self.send_json(self.v.hello())
        worker = asyncio.create_task(self.render_loop())
        try:
            while True:
                msg = await self.ws.receive_text()
                try:
                    d = json.loads(msg)
                except ValueError:
                    await self.send_json({"type": "error", "message": "not a JSON message"})
                    continue
                t = d.get("type") if isinstance(d, dict) else None
                if t == "view":
                    self.latest = d
                    self.wake.set()
                elif t == "aim_at":       # a click on the fisheye frame: the lens gives the direction
                    try:
                        yaw, pitch = S.aim_at(self.v.lens, d.get("x"), d.get("y"))
                    except (USER_ERRORS + (TypeError, ValueError)) as e:
                        await self.send_json({"type": "error", "message": _line(e)})
                    else:
                        await self.send_json({"type": "aim", "yaw": yaw, "pitch": pitch})
                elif t == "ack":
                    self.acked.set()
                elif t == "flicker":
                    self.start_flicker()
                elif t == "cancel_flicker":
                    self._cancel_flicker()
                else:
                    await self.send_json({"type": "error", "message": f"unknown message type {t!r}"})
        finally:
            worker.cancel()
            self._cancel_flicker()

    async def render_loop(self):
        while True:
            await self.wake.wait()
            self.wake.clear()
            req = self.latest
            try:
                head, bufs, last = await asyncio.to_thread(self.v.render, req, self.sent_frame)
            except USER_ERRORS as e:
                await self.send_json({"type": "error", "seq": req.get("seq"), "message": str(e)})
                continue
            except Exception as e:  # noqa: BLE001 - whatever fails, the page is told and the server goes on
                await self.send_json({"type": "error", "seq": req.get("seq"), "message": _line(e)})
                continue
            self._sent(head, last)
            self.render_count += 1
            try:            # the next frame is computed while this one travels, sent once the last is painted
                await asyncio.wait_for(self.acked.wait(), ACK_TIMEOUT)
            except asyncio.TimeoutError:
                pass
            self.acked.clear()
            head["clock"]["sent"] = 1e3 * time.time()
            await self.send_bytes(pack(head, bufs))
            if self.measure_task is not None:
                self.measure_task.cancel()
                self.measure_task = None
            if req.get("measures", True) or head["draft"]:
                self.measure_task = asyncio.create_task(self.settle(self.render_count, req, head["draft"]))

    def _sent(self, head, last):
        if "source" in head:
            self.sent_frame = head["frame"]
        key = (last[1], last[3], head["frame"])
        if self.last is None or (self.last[1], self.last[3], self.last[5]) != key:
            self._cancel_flicker()
        self.last = (*last[:4], last[4], head["frame"])

    def _moved(self, count):
        return count != self.render_count or self.wake.is_set()

    async def settle(self, count, req, draft):
        """Once the view has stayed still for MEASURE_DELAY: a draft's exact frame (sent after the page
        painted the draft), then the measures."""
        await asyncio.sleep(MEASURE_DELAY)
        if self._moved(count):
            return
        if draft:
            try:
                head, bufs, last = await asyncio.to_thread(self.v.render, dict(req, draft=False), self.sent_frame)
            except Exception as e:  # noqa: BLE001 - the draft showed; the page is told why the exact one did not
                await self.send_json({"type": "error", "seq": req.get("seq"), "message": _line(e)})
                return
            try:
                await asyncio.wait_for(self.acked.wait(), ACK_TIMEOUT)
            except asyncio.TimeoutError:
                pass
            if self._moved(count):
                return
            self.acked.clear()
            self._sent(head, last)
            head["clock"]["sent"] = 1e3 * time.time()
            await self.send_bytes(pack(head, bufs))
        if req.get("measures", True):
            await self.measure(count, req.get("seq"))

    async def measure(self, count, seq):
        if self._moved(count):
            return
        img, view, scale, method, out, frame = self.last
        try:
            d = await asyncio.to_thread(S.measures, img, self.v.lens, view, method, out)
        except Exception as e:  # noqa: BLE001
            await self.send_json({"type": "error", "message": f"measures: {_line(e)}"})
            return
        await self.send_json({"type": "measures", "seq": seq, "frame": frame, **d})

    def _cancel_flicker(self):
        if self.flicker_cancel is not None:
            self.flicker_cancel.set()
            self.flicker_cancel = None

    def start_flicker(self):
        self._cancel_flicker()
        if self.last is None:
            return
        img, view, scale, method, out, frame = self.last
        stop = threading.Event()
        self.flicker_cancel = stop
        loop = self.loop

        def progress(done, total):
            if not stop.is_set():
                asyncio.run_coroutine_threadsafe(
                    self.send_json({"type": "flicker", "state": "running", "done": done, "total": total}), loop)

        async def job():
            try:
                r = await asyncio.to_thread(S.pan_flicker, img, self.v.lens, view, scale, method, progress,
                                            stop.is_set)
            except Exception as e:  # noqa: BLE001
                await self.send_json({"type": "flicker", "state": "error", "message": _line(e)})
                return
            if r is None or stop.is_set():
                await self.send_json({"type": "flicker", "state": "cancelled"})
                return
            await self.send_json({"type": "flicker", "state": "done", "frame": frame, **r})

        asyncio.create_task(job())


def create_app(viewer: Viewer, *, hosts=("127.0.0.1", "localhost")):
    """The ASGI app: ``/``, the static files, ``/ws``; ``hosts`` the Host names accepted (None: any)."""
    _imports()
    from starlette.applications import Starlette
    from starlette.middleware import Middleware
    from starlette.middleware.trustedhost import TrustedHostMiddleware
    from starlette.responses import Response
    from starlette.routing import Route, WebSocketRoute
    from starlette.websockets import WebSocketDisconnect

    files = {url: ((STATIC / name).read_bytes(), media) for url, (name, media) in FILES.items()}

    def static(url):
        body, media = files[url]

        async def endpoint(request):
            return Response(body, media_type=media, headers={"Cache-Control": "no-store",
                                                              "X-Content-Type-Options": "nosniff"})
        return endpoint

    async def ws_endpoint(ws):
        origin = ws.headers.get("origin")
        host = ws.headers.get("host", "")
        if origin is not None and origin not in (f"http://{host}", f"https://{host}"):
            await ws.close(code=1008)
            return
        await ws.accept()
        try:
            await Connection(ws, viewer).run()
        except WebSocketDisconnect:
            pass

    routes = [Route(url, static(url)) for url in files] + [WebSocketRoute("/ws", ws_endpoint)]
    mw = [] if hosts is None else [Middleware(TrustedHostMiddleware, allowed_hosts=list(hosts))]
    return Starlette(routes=routes, middleware=mw)


def serve(viewer: Viewer, sock, *, hosts=("127.0.0.1", "localhost")):
    """Run the app on an already bound socket until interrupted."""
    _imports()
    import uvicorn

    config = uvicorn.Config(create_app(viewer, hosts=hosts), log_level="warning", ws="websockets-sansio",
                            ws_per_message_deflate=False, ws_max_size=1 << 16, lifespan="off")
    uvicorn.Server(config).run(sockets=[sock])
