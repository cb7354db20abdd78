"""The live viewer (``python -m harness view``), in a real browser and from its command line.

The browser tests drive Debian's Chromium (``/usr/bin/chromium``, installed
by ``make setup``) through Playwright for Python, against the server started
as a user would start it.  They check that the painted frame is what
``harness correct`` writes for the same view (PSNR >= 40 dB; in fact equal:
a still view's frame travels as raw RGB, the drafts while it moves as JPEG)
and that the measures shown are those
``harness view --measure`` prints.  Small images (160^2), few page loads.
"""
from __future__ import annotations

import json
import math
import os
import re
import shutil
import socket
import subprocess
import sys

import cv2
import numpy as np
import pytest

from core import lens as L
from core.errors import UsageError
from correction import centre_magnification, clear_cache, correct, source_positions, view_at_scale
from correction.synthetic import ProceduralScene, render_fisheye, smooth_texture
from harness.runner.sweep import pan_views
from harness.viewer import session as S
from metrics.image import psnr

from .conftest import ROOT

CHROMIUM = "/usr/bin/chromium"
#: the launch flags for a sandbox-less container (no GPU, no network services of the browser's own)
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--disable-dev-shm-usage"]
#: where the README's screenshot is written when FISHEYE_VIEWER_SCREENSHOT=1
SCREENSHOT = ROOT / "docs" / "viewer.png"
SIZE = 160


def _cli(*args, check=True):
    r = subprocess.run([sys.executable, "-m", "harness", *args], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    if check and r.returncode != 0:
        raise AssertionError(f"harness {' '.join(args)}: rc {r.returncode}\n{r.stderr}")
    return r


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A 160^2 equisolid fisheye image of three procedural radiances (one per channel) and its lens file."""
    d = tmp_path_factory.mktemp("viewer")
    lens = L.preset("equisolid", image_size=(SIZE, SIZE))
    chans = [render_fisheye(f, lens, ss=2)[0] for f in
             (ProceduralScene("checker", period=0.25).posed(), smooth_texture(), ProceduralScene("lines").posed())]
    img = np.clip(np.rint(np.stack(chans, -1) * 255), 0, 255).astype(np.uint8)
    cv2.imwrite(str(d / "fish.png"), img)
    L.save(lens, d / "lens.json")
    return d, lens, img


# -- no browser -----------------------------------------------------------------------------------------
def test_bad_input_is_one_line_and_exit_2(scene, tmp_path):
    d, lens, img = scene
    (tmp_path / "bad.json").write_text("{not json")
    cv2.imwrite(str(tmp_path / "wrong.png"), np.zeros((50, 70, 3), np.uint8))
    (tmp_path / "broken.mp4").write_bytes(b"\x00" * 100)
    cases = [(["view", str(d / "fish.png"), "--model", str(tmp_path / "bad.json")], "not valid JSON"),
             (["view", str(d / "fish.png"), "--model", str(tmp_path / "none.json")], "not found"),
             (["view", str(tmp_path / "wrong.png"), "--model", str(d / "lens.json")], "70x50"),
             (["view", str(tmp_path / "broken.mp4"), "--model", str(d / "lens.json")], "cannot open video"),
             (["view", str(tmp_path / "missing.png"), "--model", str(d / "lens.json")], "input not found")]
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen(1)
    cases.append((["view", str(d / "fish.png"), "--model", str(d / "lens.json"), "--port",
                   str(busy.getsockname()[1])], "cannot listen on 127.0.0.1"))
    for args, text in cases:
        r = _cli(*args, check=False)
        assert r.returncode == 2, (args, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and text in lines[0] and "Traceback" not in r.stderr, r.stderr
    busy.close()


def test_sources_folder_glob_and_16_bit(scene, tmp_path):
    """A folder and a glob of frames in natural order; 16-bit frames shown as their top 8 bits."""
    d, lens, img = scene
    for k in (10, 2, 1):
        cv2.imwrite(str(tmp_path / f"f{k}.png"), (np.roll(img, k, axis=0).astype(np.uint16) * 257))
    for spec in (str(tmp_path), str(tmp_path / "f*.png")):
        src = S.Source(spec, lens)
        assert src.kind == "images" and src.n_frames == 3
        f = src.frame(2)
        assert f.dtype == np.uint16 and np.array_equal(f, np.roll(img, 10, axis=0).astype(np.uint16) * 257)
        assert np.array_equal(S.to_wire(f), cv2.cvtColor(np.roll(img, 10, axis=0), cv2.COLOR_BGR2RGB))
    with pytest.raises(UsageError, match="outside 0..2"):
        src.frame(3)


@pytest.mark.slow
def test_scene_name_is_rendered_through_the_lens(tmp_path):
    """A scene name (not a path) is rendered once through the lens (Mitsuba; slow tier)."""
    lens = L.preset("equisolid", image_size=(96, 96))
    L.save(lens, tmp_path / "lens.json")
    r = _cli("view", "room", "--model", str(tmp_path / "lens.json"), "--spp", "4", "--measure", "--scale", "0.5")
    out = json.loads(r.stdout)
    assert out["measures"]["seen"] > 0.9 and abs(out["measures"]["scale_centre"] - 0.5) < 0.03


def test_pan_facing_the_view_is_the_reports_pan_and_an_exact_shift(scene):
    """On the axis the viewer's flicker pan is the report's (``pan_views``); turned anywhere, frame t still
    samples at column u what frame 0 samples at u + t/N (the measure's premise), to float64 accuracy."""
    _, lens, _ = scene
    v0 = S.view_of(lens, {"scale": 0.5})[0]
    assert S.pan_views_facing(lens, v0, 0.5) == pan_views(lens, 0.5)
    v = S.view_of(lens, {"scale": 1.0, "yaw": 25.0, "pitch": 30.0, "roll": 10.0})[0]
    views = S.pan_views_facing(lens, v, 1.0)
    n = len(views)
    base = views[0]
    rows = np.arange(base.height, dtype=np.float64)[::5]
    cols = np.arange(base.width, dtype=np.float64)[5:-5:5]
    u, vv = np.meshgrid(cols, rows)
    for t in (1, 7, n - 1):
        xt, yt, okt = source_positions(lens, views[t], u, vv)
        x0, y0, ok0 = source_positions(lens, base, u + t / n, vv)
        ok = okt & ok0
        assert ok.mean() > 0.9
        assert np.max(np.hypot(xt - x0, yt - y0)[ok]) < 1e-6


def test_wide_views_narrow_at_the_same_scale(scene):
    """Above --max-side a view keeps its output scale and loses field of view (a cube face is refused)."""
    _, lens, _ = scene
    for req in ({"scale": 8.0, "fov": 90.0}, {"kind": "equirect", "scale": 4.0},
                {"kind": "cylindrical", "scale": 6.0, "yaw": 20.0}):
        wide = S.view_of(lens, req, max_side=100000)[0]
        v, kind, kw, scale, narrowed = S.view_of(lens, req, max_side=300)
        assert max(wide.size) > 300 >= max(v.size) > 250 and narrowed, (req, wide.size, v.size)
        assert abs(centre_magnification(lens, v) / scale - 1) < 0.01
        assert kw["fov_deg"] < wide.fov_deg and v == view_at_scale(lens, kind, scale, **kw)
    with pytest.raises(UsageError, match="lower the scale"):
        S.view_of(lens, {"kind": "cubemap", "scale": 8.0}, max_side=300)


def test_aim_at_a_fisheye_pixel(scene):
    """A click on the fisheye frame turns the view's centre onto that pixel (through the lens both ways)."""
    _, lens, _ = scene
    for x, y in ((80.0, 79.5), (120.0, 40.0), (20.0, 100.0), (150.0, 79.5)):
        yaw, pitch = S.aim_at(lens, x, y)
        v = S.view_of(lens, {"yaw": yaw, "pitch": pitch, "scale": 1.0, "fov": 30.0})[0]
        sx, sy, ok = source_positions(lens, v, np.array([v.centre[0]]), np.array([v.centre[1]]))
        assert ok[0] and math.hypot(sx[0] - x, sy[0] - y) < 1e-6, (x, y, sx, sy)
    with pytest.raises(UsageError, match="outside the lens's image circle"):
        S.aim_at(lens, 0.0, 0.0)


def test_cli_measure_matches_the_sweeps_measures(scene):
    """``view --measure`` prints the measures of the functions the page uses; its mosaic index is the metric's
    own on the map's cells (nearest at 4x: well above bilinear's)."""
    d, lens, img = scene
    out = {}
    for m in ("nearest", "bilinear"):
        r = _cli("view", str(d / "fish.png"), "--model", str(d / "lens.json"), "--measure", "--scale", "4",
                 "--fov", "30", "--interp", m)
        out[m] = json.loads(r.stdout)
    v = S.view_of(lens, {"scale": 4.0, "fov": 30.0})[0]
    assert out["nearest"]["measures"] == S.measures(img, lens, v, "nearest")
    assert out["nearest"]["measures"]["mosaic"] > 2.0 > 1.3 > out["bilinear"]["measures"]["mosaic"]
    assert abs(out["bilinear"]["measures"]["scale_centre"] - 4.0) < 0.05


def test_draft_frames_are_the_draft_map_in_jpeg(scene):
    """A request made while the view moves is answered through ``correction.draft_map`` with JPEG panes (every
    method, A/B too): the decoded pane within 28 dB of the draft map's frame on this scene, whose three channels
    are three unrelated patterns, JPEG's worst case (measured 29.8-35 dB at quality 90; the viewer benchmark's
    blurred noise 43 dB); the same request without ``draft``, or with drafts off, is exact byte for byte."""
    from correction import apply_map, draft_map, prepare_image
    from harness.viewer import server as V

    d, lens, img = scene
    src = S.Source(str(d / "fish.png"), lens)
    v = V.Viewer(lens, src)
    for meth in S.METHODS:
        req = {"scale": 2.0, "fov": 40.0, "yaw": 20.0, "pitch": -10.0, "method": meth, "ab": True,
               "methodB": "nearest", "draft": True}
        clear_cache()
        head, bufs, _ = v.render(req, None)
        assert head["draft"] and head["draft_map"] and not head["map_built"]
        view = S.view_of(lens, req)[0]
        dm = draft_map(lens, view)
        for pane, m in zip(head["panes"], (meth, "nearest")):
            coarse = S.to_wire(apply_map(prepare_image(img, lens), dm, m, 0, lens=lens, view=view))
            assert pane["fmt"] == "jpeg" and bufs[pane["buf"]].nbytes < coarse.nbytes / 2
            shown = cv2.cvtColor(cv2.imdecode(bufs[pane["buf"]], cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
            assert psnr(shown / 255.0, coarse / 255.0) >= 28.0, m
        head, bufs, _ = v.render(dict(req, draft=False), 0)
        assert not head["draft"] and all("fmt" not in p for p in head["panes"]) and len(bufs) == 2
        assert np.array_equal(bufs[head["panes"][0]["buf"]], S.to_wire(correct(img, lens, view, meth)[0]))
    head, bufs, _ = V.Viewer(lens, src, draft_quality=0).render({"draft": True, "fov": 60.0}, None)
    assert not head["draft"] and bufs[0].ndim == 3


def test_a_draft_is_sent_at_the_size_the_pane_shows_it(scene):
    """A pane that shows the view reduced (the page's ``stage``, device px) gets the draft at that size, the
    picture the full-size frame reduced (INTER_AREA); a pane that shows it at 90 % or more, or 1:1, full
    size; a stage that is not two positive numbers is one line."""
    from harness.viewer import server as V

    d, lens, img = scene
    v = V.Viewer(lens, S.Source(str(d / "fish.png"), lens))
    req = {"scale": 2.0, "fov": 40.0, "yaw": 20.0, "method": "bilinear", "draft": True}
    view = S.view_of(lens, req)[0]
    w, h = view.size
    head, bufs, _ = v.render(dict(req, stage=[w / 2, 4 * h]), None)
    pane = head["panes"][0]
    assert pane["sent"] == [round(w / 2), round(h / 2)] and (pane["w"], pane["h"]) == (w, h)
    shown = cv2.cvtColor(cv2.imdecode(bufs[pane["buf"]], cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    full = S.to_wire(correct(img, lens, view, "bilinear")[0])
    reduced = cv2.resize(full, tuple(pane["sent"]), interpolation=cv2.INTER_AREA)
    assert shown.shape[:2] == (round(h / 2), round(w / 2)) and psnr(shown / 255.0, reduced / 255.0) >= 28.0
    for stage in ([0.95 * w, 0.95 * h], None):
        assert v.render(dict(req, stage=stage), None)[0]["panes"][0]["sent"] == [w, h]
    for bad in (["a", 3], [0, 10], [10], 5):
        with pytest.raises(UsageError, match="stage must be"):
            S.shown_size(bad, view)


# -- the browser ----------------------------------------------------------------------------------------
def _browser_or_skip():
    missing = []
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("playwright (pip install -e '.[test]')")
    if not os.path.exists(CHROMIUM):
        missing.append(f"{CHROMIUM} (apt-get install chromium)")
    if missing:
        why = "the browser tests need " + " and ".join(missing) + "; make setup installs them"
        if os.geteuid() == 0:     # CI runs as root after make setup: there, missing is a failure
            pytest.fail(why)
        pytest.skip(why)


class Server:
    def __init__(self, *args):
        self.proc = subprocess.Popen([sys.executable, "-m", "harness", "view", *args, "--port", "0"], cwd=ROOT,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"http://\S+", line)
        if not m:
            self.proc.kill()
            raise AssertionError(f"the viewer did not start: {line}{self.proc.stderr.read()}")
        self.url = m.group(0)

    def close(self):
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    _browser_or_skip()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(str(tmp_path_factory.mktemp("chromium")), headless=True,
                                                    executable_path=CHROMIUM, args=CHROMIUM_ARGS,
                                                    viewport={"width": 1280, "height": 860})
        yield ctx
        ctx.close()


def _wait_frame(page, cond="true", timeout=30000):
    """Wait until an exact frame (not a draft) painted after now satisfies ``cond`` (JS on ``h``, its header)."""
    page.wait_for_function(f"(() => {{ const h = window.viewerStats.lastHead; "
                           f"return h && document.body.dataset.painted === String(h.seq) && !h.draft && "
                           f"h.seq === window.viewerState.seq && ({cond}); }})()", timeout=timeout)
    return page.evaluate("window.viewerStats.lastHead")


def _canvas(page, cid):
    w, h, data = page.evaluate(f"""(() => {{ const c = document.getElementById('{cid}');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        return [c.width, c.height, Array.from(d)]; }})()""")
    return np.asarray(data, np.uint8).reshape(h, w, 4)


def _shown(page, ids):
    return {i: page.get_attribute(f"#m_{i}", "data-value") for i in ids}


def test_page_drag_scale_method_equal_the_cli(scene, browser, tmp_path):
    """Open, drag, change scale and method: the painted frame is ``harness correct``'s and the measures shown
    are ``harness view --measure``'s; the pan flicker, computed in the background with progress, too."""
    d, lens, img = scene
    srv = Server(str(d / "fish.png"), "--model", str(d / "lens.json"))
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(srv.url)
        h0 = _wait_frame(page)
        assert h0["view"]["yaw"] == 0 and h0["source"]["w"] == SIZE
        box = page.locator("#outStage").bounding_box()
        cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.mouse.move(cx, cy)
        page.mouse.down()
        for k in range(1, 6):
            page.mouse.move(cx - 12 * k, cy - 6 * k)
        page.mouse.up()
        page.locator("#scale").fill("-1")          # 2^-1 = 0.5x
        page.locator("#method").select_option("nearest")
        h = _wait_frame(page, "h.panes[0].method === 'nearest'")
        v = h["view"]
        # the drag's frames came as drafts, and the view, once still, exact
        assert page.evaluate("window.viewerStats.frames.some(f => f.draft)")
        assert page.evaluate("document.body.dataset.exact") == "1"
        assert v["scale"] == 0.5 and v["yaw"] > 5 and v["pitch"] < -2, v     # dragged left and up: turned right, down
        assert h["footprint"] and len(h["footprint"][0]) > 8
        painted = _canvas(page, "outA")
        assert painted.shape[:2] == (v["height"], v["width"]) and np.all(painted[..., 3] == 255)
        out = tmp_path / "cli.png"
        _cli("correct", str(d / "fish.png"), "--model", str(d / "lens.json"), "--out", str(out), *h["cli"])
        ref = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB)
        assert ref.shape == painted.shape[:2] + (3,)
        p = psnr(painted[..., :3].astype(np.float64) / 255, ref.astype(np.float64) / 255)
        assert p >= 40.0 or not math.isfinite(p), p
        assert np.array_equal(painted[..., :3], ref)       # raw RGB on the wire: equal, not only close

        args = h["cli"][h["cli"].index("--view"):]
        cli = json.loads(_cli("view", str(d / "fish.png"), "--model", str(d / "lens.json"), "--measure",
                              "--flicker", *args).stdout)
        page.wait_for_function("document.getElementById('measures').dataset.seq === "
                               f"String({h['seq']})", timeout=30000)
        ids = ("scale_centre", "scale_min", "scale_max", "shrunk", "mosaic", "mosaic_ceiling")
        shown = _shown(page, ids)
        for i in ids:
            want = cli["measures"][i]
            assert (shown[i] == "" and want is None) or float(shown[i]) == want, (i, shown[i], want)
        assert 0.45 < float(shown["scale_centre"]) < 0.55 and float(shown["shrunk"]) > 0.5

        page.click("#flicker")
        page.wait_for_function("document.getElementById('m_F').dataset.value", timeout=60000)
        seen_progress = page.evaluate("document.getElementById('flickerProgress').value")
        f = _shown(page, ("F", "F_oracle", "ratio"))
        assert float(f["F"]) == cli["flicker"]["F"] and float(f["ratio"]) == cli["flicker"]["ratio"]
        assert seen_progress > 0

        box = page.locator("#srcFrame").bounding_box()        # a click on the fisheye frame aims there
        k = box["width"] / SIZE
        page.mouse.click(box["x"] + 120.5 * k, box["y"] + 60.5 * k)
        h = _wait_frame(page, f"h.seq > {h['seq']} && h.view.yaw > 1")
        c = S.view_of(lens, {"yaw": h["view"]["yaw"], "pitch": h["view"]["pitch"], "fov": 30.0})[0]
        sx, sy, ok = source_positions(lens, c, np.array([c.centre[0]]), np.array([c.centre[1]]))
        assert ok[0] and math.hypot(sx[0] - 120.0, sy[0] - 60.0) < 1.5 / k   # the pixel; clientX, Y whole CSS px
        assert not errors, errors
    finally:
        page.close()
        srv.close()


def test_server_serves_only_its_page(scene):
    """127.0.0.1 by default; its page and files, nothing else (no path reaches the file system); a foreign
    Host is refused (DNS rebinding) and so is a WebSocket from another origin; a same-origin one says hello."""
    import http.client

    from websockets.exceptions import InvalidStatus, WebSocketException
    from websockets.sync.client import connect

    d, _, _ = scene
    srv = Server(str(d / "fish.png"), "--model", str(d / "lens.json"))
    try:
        host, port = srv.url.split("//")[1].rstrip("/").split(":")
        assert host == "127.0.0.1"

        def get(path, hdr=None):
            c = http.client.HTTPConnection(host, int(port), timeout=10)
            c.request("GET", path, headers=hdr or {})
            r = c.getresponse()
            return r.status, r.read()

        assert get("/")[0] == 200 and get("/viewer.js")[0] == 200
        for path in ("/fish.png", str(d / "fish.png"), "/../../etc/passwd", "/static/../session.py",
                     "/%2e%2e/%2e%2e/etc/passwd", "/viewer.js/.."):
            assert get(path)[0] == 404, path
        assert get("/", {"Host": "evil.example"})[0] == 400
        with pytest.raises((InvalidStatus, WebSocketException, OSError)):
            with connect(f"ws://{host}:{port}/ws", origin="http://evil.example", open_timeout=10) as ws:
                ws.recv(timeout=10)
        with connect(f"ws://{host}:{port}/ws", origin=f"http://{host}:{port}", open_timeout=10) as ws:
            hello = json.loads(ws.recv(timeout=10))
        assert hello["type"] == "hello" and hello["source"]["name"] == "fish.png" and "path" not in hello["source"]
    finally:
        srv.close()


#: the observability fields calibrate writes to diagnostics.json (solvers.observability), for the overlay
OBSERVABILITY = {"sigma_px_mean": 0.21, "sigma_px_p95": 0.4, "uncertainty_px_2sigma": 0.5, "valley_px_2sigma": 0.1,
                 "rim_theta_deg": 91.0, "rim_theta_sigma_deg": 0.75,
                 "uncertainty_px_2sigma_by_theta": [[5.0, 0.2], [45.0, 0.6], [85.0, 1.4], [95.0, "bad"]]}


def test_stated_uncertainty_overlay(scene, tmp_path):
    """A calibrate lens's diagnostics.json beside the model: its 2-sigma figures, and the circles at the rim's
    field angle +- 2 sigma drawn by the lens (outside, at and inside the stated rim)."""
    d, lens, _ = scene
    shutil.copy(d / "lens.json", tmp_path / "model.json")
    (tmp_path / "diagnostics.json").write_text(json.dumps({"status": "ok", "observability": OBSERVABILITY}))
    unc = S.uncertainty_overlay(lens, S.load_uncertainty(str(tmp_path / "model.json")))
    assert unc["px_2sigma"] == 0.5 and unc["stat_px_2sigma"] == 0.42
    cx, cy = lens.principal_point
    radii = [np.mean(np.hypot(*(np.asarray(c) - (cx, cy)).T)) for c in unc["rim_circles"]]
    want = [lens.project(np.array([[math.sin(t), 0.0, math.cos(t)]]))[0][0, 0] - cx
            for t in np.radians([89.5, 91.0, 92.5])]
    assert np.allclose(radii, want, rtol=1e-3) and radii[0] < radii[1] < radii[2]
    # the profile: one ring per field-angle bin at that angle through the lens, with its 2-sigma (a row that
    # is not a number is left out)
    rings = unc["theta_rings"]
    assert [(r["theta_deg"], r["px_2sigma"]) for r in rings] == [(5.0, 0.2), (45.0, 0.6), (85.0, 1.4)]
    for r in rings:
        t = math.radians(r["theta_deg"])
        want = lens.project(np.array([[math.sin(t), 0.0, math.cos(t)]]))[0][0, 0] - cx
        assert np.isclose(np.mean(np.hypot(*(np.asarray(r["points"]) - (cx, cy)).T)), want, rtol=1e-3)
    assert S.load_uncertainty(str(d / "lens.json")) is None        # no diagnostics beside it: no overlay
    r = _cli("view", str(d / "fish.png"), "--model", str(d / "lens.json"), "--diagnostics",
             str(tmp_path / "none.json"), check=False)
    assert r.returncode == 2 and "diagnostics file not found" in r.stderr


def test_page_ab_heat_error_and_screenshot(scene, browser, tmp_path):
    """A/B swipe, the local-scale overlay, the stated uncertainty; a view the server refuses shows its message
    on the page and the server goes on; the README's screenshot."""
    d, lens, img = scene
    (tmp_path / "diagnostics.json").write_text(json.dumps({"status": "ok", "observability": OBSERVABILITY}))
    srv = Server(str(d / "fish.png"), "--model", str(d / "lens.json"), "--max-side", "400",
                 "--diagnostics", str(tmp_path / "diagnostics.json"))
    page = browser.new_page()
    try:
        page.goto(srv.url)
        _wait_frame(page)
        assert "2σ 0.500 px" in page.inner_text("#uncText")
        assert "2σ by field angle (rings): 5° 0.200 px, 45° 0.600 px, 85° 1.40 px" in page.inner_text("#uncText")
        page.locator("#kind").select_option("cubemap")
        page.locator("#scale").fill("3")             # 8x: a cube face of ~1000 px, above --max-side 400
        page.wait_for_function("!document.getElementById('error').hidden", timeout=30000)
        msg = page.inner_text("#error")
        assert "cube face at scale 8" in msg and "lower the scale" in msg
        page.locator("#kind").select_option("perspective")
        page.locator("#scale").fill("1.5")          # 2.83x
        page.locator("#method").select_option("nearest")
        page.check("#ab")
        page.locator("#methodB").select_option("prefilter")
        page.check("#heat")
        h = _wait_frame(page, "h.panes.length === 2 && !!h.heat")
        assert page.locator("#error").is_hidden()
        a, b = _canvas(page, "outA"), _canvas(page, "outB")
        assert a.shape == b.shape and not np.array_equal(a, b)
        heat = _canvas(page, "heatCanvas")
        # magnified everywhere at 2.8x: red over blue in the overlay, opaque where seen
        seen = heat[..., 3] > 0
        assert seen.mean() > 0.9 and np.mean(heat[..., 0][seen] > heat[..., 2][seen]) > 0.99
        assert h["view"]["narrowed"] is False
        page.uncheck("#heat")                       # the picture: nearest | prefilter at 2.8x
        h = _wait_frame(page, "!h.heat")
        page.wait_for_function("document.getElementById('measures').dataset.seq === "
                               f"String({h['seq']})", timeout=30000)
        shot = cv2.imdecode(np.frombuffer(page.screenshot(), np.uint8), cv2.IMREAD_COLOR)
        assert shot.shape[:2] == (860, 1280)
        if os.environ.get("FISHEYE_VIEWER_SCREENSHOT") == "1":   # the README's picture, kept small
            SCREENSHOT.parent.mkdir(exist_ok=True)
            small = cv2.resize(shot, (800, 538), interpolation=cv2.INTER_AREA)
            cv2.imwrite(str(SCREENSHOT), small, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    finally:
        page.close()
        srv.close()


def test_video_plays_with_one_map(scene, browser, tmp_path):
    """A video plays, pauses and scrubs with the map built for the first frame of the view only; a frame that
    cannot be decoded (the file cut short) is one line on the page, and the next frame shows again."""
    d, lens, img = scene
    full, cut = str(tmp_path / "full.avi"), str(tmp_path / "cut.avi")
    wr = cv2.VideoWriter(full, cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (SIZE, SIZE))
    for k in range(8):
        wr.write(np.roll(img, 3 * k, axis=1))
    wr.release()
    data = open(full, "rb").read()
    open(cut, "wb").write(data[:int(len(data) * 0.55)])
    cap = cv2.VideoCapture(cut)
    good = 0
    while cap.read()[0]:
        good += 1
    cap.release()
    assert 3 <= good < 8
    srv = Server(cut, "--model", str(d / "lens.json"))
    page = browser.new_page()
    try:
        page.goto(srv.url)
        _wait_frame(page)
        assert page.locator("#video").is_visible()
        page.click("#play")
        page.wait_for_function("window.viewerStats.frames.filter(f => f.frame >= 2).length > 0", timeout=30000)
        page.click("#play")
        frames = page.evaluate("window.viewerStats.frames")
        assert frames[0]["map_built"] and not any(f["map_built"] for f in frames[1:])
        assert len({f["frame"] for f in frames}) >= 3
        page.locator("#scrub").fill("7")
        page.wait_for_function("!document.getElementById('error').hidden", timeout=30000)
        assert "frame 7 of the 8 the file lists cannot be decoded" in page.inner_text("#error")
        n = page.evaluate("window.viewerStats.frames.length")
        page.locator("#scrub").fill("1")
        h = _wait_frame(page, "h.frame === 1")
        # the new frame's fisheye image came with its first answer (a draft: scrubbing moves the picture)
        assert page.evaluate(f"window.viewerStats.frames.slice({n}).some(f => f.frame === 1 && f.source)")
        assert not h["map_built"] and page.locator("#error").is_hidden()
    finally:
        page.close()
        srv.close()
