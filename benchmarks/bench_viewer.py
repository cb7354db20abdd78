"""The viewer's drag rate: input event to painted frame, per method, in a real browser.

A 1024^2 equisolid fisheye image, a 1024^2 perspective view (90 deg, the
scale that gives 1024 px); ``python -m harness view`` serves it and headless
Chromium (Debian's, driven by Playwright) drags across the corrected pane
for ``SECONDS`` per method, three times: as the page does by default
(drafts while the view moves: the draft map, JPEG, at the size the pane
shows the view), with "1:1 pixels" (drafts at full size) and with drafts
off (every frame exact: the exact map, raw RGB).  Every drag step turns the view, so
every update needs a new map.  Printed per method and mode: painted
updates per second from the first drag step to the paint of the last view
asked for, the ratio to bilinear with drafts, the time from the pointer
event to the frame that shows it (median, 90th percentile), the server's
time per update, the message's time from the server's send to the page
(both clocks are this machine's), the page's (all of it, and decoding and
drawing the panes), the wait from drawing to the paint, the page's
requests per second, the same server's rate to a Python WebSocket client
(no browser), the same answer (``Viewer.render`` and packing) in this
process without socket or browser, and a full-size draft's PSNR against
the exact frame.  The target: bilinear >= 20 updates/s.

    python benchmarks/bench_viewer.py [--seconds 4] [--methods bilinear,nearest]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core import lens as L  # noqa: E402
from correction import METHODS, correct, view_at_scale  # noqa: E402
from harness.viewer import server, session  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage"]
SIZE = 1024
#: the page's three ways: drafts at the size the pane shows them (its default), drafts at full size ("1:1
#: pixels"), every frame exact (drafts off)
MODES = ("drafts", "drafts 1:1", "exact")
#: the drag: pointer events dispatched in the page every 8 ms (125 Hz, a mouse's rate) on the corrected pane;
#: Playwright's own mouse waits for the browser to acknowledge each event, which under load paces the drag
#: instead of the viewer
DRAG_START = """(() => { const el = document.getElementById('outStage'); const r = el.getBoundingClientRect();
  const cx = r.left + r.width / 2, cy = r.top + r.height / 2; let k = 0;
  el.dispatchEvent(new PointerEvent('pointerdown', {clientX: cx, clientY: cy, pointerId: 1, bubbles: true}));
  window.__drag = setInterval(() => { k += 1; el.dispatchEvent(new PointerEvent('pointermove',
    {clientX: cx + 60 * Math.sin(k / 15), clientY: cy + 20 * Math.cos(k / 23), pointerId: 1, bubbles: true})); },
    8); })()"""
DRAG_STOP = """(() => { clearInterval(window.__drag);
  document.getElementById('outStage').dispatchEvent(new PointerEvent('pointerup', {pointerId: 1, bubbles: true}));
  })()"""


def source(d):
    """A 1024^2 textured BGR image (blurred noise and lines) and its equisolid lens file."""
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur((rng.random((SIZE, SIZE, 3)) * 255).astype(np.uint8), (0, 0), 1.5)
    for k in range(0, SIZE, 32):
        cv2.line(img, (k, 0), (SIZE - 1 - k, SIZE - 1), (255, 255, 255), 1, cv2.LINE_AA)
    cv2.imwrite(str(d / "fish.png"), img)
    lens = L.preset("equisolid", image_size=(SIZE, SIZE))
    L.save(lens, d / "lens.json")
    return img, lens


def scale_for_width(lens, width, fov=90.0):
    s = width / view_at_scale(lens, "perspective", 1.0, fov_deg=fov).width
    for _ in range(5):
        w = view_at_scale(lens, "perspective", s, fov_deg=fov).width
        if w == width:
            break
        s *= width / w
    return s


def in_process(viewer, scale, method, seconds, draft, stage=None):
    """Updates per second of the server's own answer (``Viewer.render`` and packing) for a new yaw each time,
    in this process (no socket, no browser)."""
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds or n < 2:
        req = {"scale": scale, "fov": 90.0, "yaw": 40.0 + 0.0137 * n, "method": method, "draft": draft,
               "stage": stage}
        server.pack(*viewer.render(req, 0)[:2])
        n += 1
    return n / (time.perf_counter() - t0)


def draft_psnr(viewer, scale, method):
    """PSNR (dB) of a draft frame (draft map, JPEG) against the exact frame of the same view."""
    req = {"scale": scale, "fov": 90.0, "yaw": 33.0, "pitch": -7.0, "method": method, "draft": True}
    head, bufs, _ = viewer.render(req, 0)
    shown = cv2.cvtColor(cv2.imdecode(bufs[head["panes"][0]["buf"]], cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    view = session.view_of(viewer.lens, req)[0]
    exact = session.to_wire(correct(viewer.source.frame(0), viewer.lens, view, method)[0])
    return float(cv2.PSNR(shown, exact))


def client_rate(url, scale, method, seconds, draft, stage=None):
    """Updates per second of the same server driven by a Python WebSocket client (no browser): each view
    turned, its frame received, acked."""
    from websockets.sync.client import connect

    host = url.split("//")[1].rstrip("/")
    with connect(f"ws://{host}/ws", max_size=None, compression=None, origin=f"http://{host}") as ws:
        ws.recv()
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds or n < 2:
            ws.send(json.dumps({"type": "view", "scale": scale, "fov": 90.0, "yaw": -30.0 + 0.0137 * n,
                                "method": method, "seq": n, "measures": False, "draft": draft,
                                "stage": stage}))
            while not isinstance(ws.recv(), bytes):
                pass
            ws.send(json.dumps({"type": "ack"}))
            n += 1
        return n / (time.perf_counter() - t0)


def browser_rate(page, method, seconds, draft, native=False):
    page.evaluate(f"window.viewerState.drafts = {str(draft).lower()}; window.viewerState.method = {method!r}; "
                  f"document.getElementById('native').checked = {str(native).lower()}; "
                  "document.getElementById('native').onchange(); window.viewerSend();")
    page.wait_for_function(f"window.viewerStats.lastHead && window.viewerStats.lastHead.panes[0].method === "
                           f"{method!r} && document.body.dataset.painted === String(window.viewerState.seq)",
                           timeout=120000)
    start = page.evaluate("window.viewerStats.latencies.length")
    painted0 = page.evaluate("window.viewerStats.painted")
    seq0 = page.evaluate("window.viewerState.seq")
    t0 = time.perf_counter()
    page.evaluate(DRAG_START)
    time.sleep(seconds)
    page.evaluate(DRAG_STOP)
    # the last view asked for is painted too (a slow method may not have painted within the drag)
    page.wait_for_function("document.body.dataset.painted === String(window.viewerState.seq)", timeout=300000)
    dt = time.perf_counter() - t0
    painted = page.evaluate("window.viewerStats.painted") - painted0
    sends = page.evaluate("window.viewerState.seq") - seq0
    lat = np.asarray(page.evaluate(f"window.viewerStats.latencies.slice({start})"), float)
    fr = page.evaluate(f"window.viewerStats.frames.slice({start})")
    srv = [f["ms"]["total"] for f in fr]
    pms = [f["page_ms"] for f in fr]
    panes = [f["panes_ms"] for f in fr]
    pw = [f["paint_wait"] for f in fr]
    transit = [f["transit"] for f in fr]
    page.wait_for_timeout(300)
    return {"rate": painted / dt, "lat_med": float(np.median(lat)) if lat.size else float("nan"),
            "lat_p90": float(np.percentile(lat, 90)) if lat.size else float("nan"),
            "server_ms": float(np.median(srv)) if srv else float("nan"),
            "page_ms": float(np.median(pms)) if pms else float("nan"),
            "panes_ms": float(np.median(panes)) if panes else float("nan"),
            "paint_ms": float(np.median(pw)) if pw else float("nan"), "n": painted, "sends": sends,
            "transit_ms": float(np.median(transit)) if transit else float("nan")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=4.0)
    ap.add_argument("--methods", default=",".join(METHODS))
    a = ap.parse_args()
    methods = [m for m in a.methods.split(",") if m]
    from playwright.sync_api import sync_playwright

    d = Path(tempfile.mkdtemp(prefix="bench-viewer-"))
    img, lens = source(d)
    scale = scale_for_width(lens, SIZE)
    view = view_at_scale(lens, "perspective", scale, fov_deg=90.0)
    print(f"source {SIZE}x{SIZE} equisolid 185 deg; view perspective 90 deg {view.width}x{view.height} "
          f"(scale {scale:.4f}); {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
    srv = subprocess.Popen([sys.executable, "-m", "harness", "view", str(d / "fish.png"), "--model",
                            str(d / "lens.json"), "--port", "0"], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    url = re.search(r"http://\S+", srv.stdout.readline()).group(0)
    rows = []
    try:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(tempfile.mkdtemp(), headless=True, executable_path=CHROMIUM,
                                                        args=ARGS, viewport={"width": 1600, "height": 1000})
            page = ctx.new_page()
            page.goto(url)
            page.wait_for_function("window.viewerStats && window.viewerStats.painted > 0", timeout=60000)
            page.evaluate(f"window.viewerState.scale = {scale!r}; window.viewerSend();")
            viewer = server.Viewer(lens, session.Source(str(d / "fish.png"), lens))
            stage = page.evaluate("(() => { const s = document.getElementById('outStage'), k = "
                                  "window.devicePixelRatio || 1; return [s.clientWidth * k, s.clientHeight * k]; })()")
            print(f"the pane shows the view in {stage[0]:.0f} x {stage[1]:.0f} device px: drafts are sent at "
                  f"{session.shown_size(stage, view) or view.size}, with '1:1 pixels' at {view.size}")
            for m in methods:
                for mode in MODES:
                    draft, native = mode != "exact", mode == "drafts 1:1"
                    r = browser_rate(page, m, a.seconds, draft, native)
                    st = stage if mode == "drafts" else None
                    r["client"] = client_rate(url, scale, m, min(a.seconds, 2.0), draft, st)
                    r["inproc"] = in_process(viewer, scale, m, min(a.seconds, 2.0), draft, st)
                    r["jpeg_psnr"] = draft_psnr(viewer, scale, m) if draft else float("inf")
                    rows.append((m, mode, r))
                    print(f"  {m:16s} {mode:10s} {r['rate']:6.1f} updates/s", flush=True)
            head = page.evaluate("window.viewerStats.lastHead")
            assert head["view"]["width"] == SIZE, head["view"]
            ctx.close()
    finally:
        srv.terminate()
    base = {(m, k): r["rate"] for m, k, r in rows}.get(("bilinear", "drafts"))
    print(f"\n{'method':16s} {'frames':10s} {'updates/s':>9s} {'x bilinear':>10s} {'in->paint med':>13s} {'p90':>6s} "
          f"{'server ms':>9s} {'transit ms':>10s} {'page ms':>7s} {'panes ms':>8s} {'to paint':>8s} {'events/s':>8s} "
          f"{'py-client/s':>11s} {'in-process/s':>12s} {'page/in-proc':>12s} {'draft dB':>8s}")
    for m, k, r in rows:
        rel = r["rate"] / base if base else float("nan")
        print(f"{m:16s} {k:10s} {r['rate']:9.1f} {rel:10.2f} {r['lat_med']:11.0f}ms {r['lat_p90']:4.0f}ms "
              f"{r['server_ms']:9.1f} {r['transit_ms']:10.1f} {r['page_ms']:7.1f} {r['panes_ms']:8.1f} "
              f"{r['paint_ms']:8.1f} {r['sends'] / a.seconds:8.0f} "
              f"{r['client']:11.1f} {r['inproc']:12.1f} {r['rate'] / r['inproc']:12.2f} {r['jpeg_psnr']:8.1f}")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
