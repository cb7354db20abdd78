"""index.html as a reader gets it: a summary first, then collapsible details, sortable tables, every
figure inlined and decodable, one script; in headless Chromium when it is installed."""
import base64
import html.parser
import re
import shutil
import subprocess

import cv2
import numpy as np
import pytest

from core import lens as L
from correction.synthetic import ProceduralScene
from harness.runner import sweep as S
from reports.report import SORT_SCRIPT, write_report

from .sweep_cases import analytic_case

LENS = L.preset("equisolid", image_size=(64, 64))


def _calibration(solver, lens, mean):
    bins = [[0.0, 30.0, mean * 0.5], [30.0, 60.0, mean], [60.0, 92.5, mean * 2.0]]
    return {"kind": "calibration", "status": "ok", "hash": f"c-{solver}-{lens}", "scene": "room", "lens": lens,
            "lines": "oracle", "noise_px": 0.1, "solver": solver, "mean_arcmin": mean, "p95_arcmin": 2 * mean,
            "centre_err_px": 0.0, "by_field_angle": bins}


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    case = analytic_case("zone", LENS, ProceduralScene("zoneplate", k=6).posed(), n_frames=0)
    recs = [r for r in S.run_scale_sweep([case], (0.25, 4), ("nearest", "bilinear", "mipmap"), progress=False)
            if r["method"] != S.GT]
    for i, r in enumerate(recs):
        r["hash"] = f"k{i}"
    recs += [_calibration(s, ln, m) for s, ln, m in (("paper", "equidistant", 250.0),
                                                     ("paper+manhattan", "equidistant", 0.75),
                                                     ("paper", "equisolid", 470.0),
                                                     ("paper+manhattan", "equisolid", 0.9))]
    recs.append({"kind": "real", "status": "ok", "hash": "r0", "camera": "ladybug", "photo": "Ladybug1",
                 "solver": "paper+manhattan", "outcome": "flagged", "exit_status": 3, "reason": "weak structure",
                 "circle_centre_err_px": None, "mean_pub_arcmin": 10.9, "p95_pub_arcmin": 33.5, "mean_pub_px": 1.49,
                 "p95_pub_px": 4.04})
    recs.append({"kind": "circle", "status": "failed", "hash": "f0", "error": "RuntimeError: a failure"})
    paths = write_report(recs, str(out), title="report under test")
    with open(paths["html"], encoding="utf-8") as fh:
        return paths, fh.read()


class _Tags(html.parser.HTMLParser):
    """Start tags in order (name, attrs) and the text of h2 / h3 / summary / script elements."""

    def __init__(self):
        super().__init__()
        self.tags, self.texts, self._open = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag in ("h2", "h3", "summary", "script"):
            self._open.append([tag, ""])

    def handle_data(self, data):
        if self._open:
            self._open[-1][1] += data

    def handle_endtag(self, tag):
        if self._open and self._open[-1][0] == tag:
            t, text = self._open.pop()
            self.texts.append((t, text.strip(), len(self.tags)))


def _parse(text):
    p = _Tags()
    p.feed(text)
    p.close()
    return p


def test_summary_comes_first_then_collapsible_details(page):
    _, text = page
    p = _parse(text)
    heads = [(t, s) for t, s, _ in p.texts if t in ("h2", "summary")]
    assert heads[0] == ("h2", "Summary")
    titles = [s for t, s, _ in p.texts if t == "h3"]
    assert titles[0].startswith("Calibration (room, oracle lines, σ = 0.1 px)")
    assert any(t.startswith("Correction with the true lens: mosaic ratio / pan flicker F") for t in titles)
    assert any(t.startswith("The real photographs") for t in titles)
    first_details = next(i for i, (tag, _) in enumerate(p.tags) if tag == "details")
    claims = [i for i, (tag, a) in enumerate(p.tags) if tag == "img" and "paper's two claims" in a.get("alt", "")]
    assert len(claims) == 1 and claims[0] < first_details          # the claims figure is in the summary
    summaries = [s for t, s, _ in p.texts if t == "summary"]
    # the failed circle task makes a circle section of its own (n = 0, one failure)
    assert summaries == ["Calibration accuracy", "Correction quality", "Image circle and optical centre",
                         "Real photographs", "Failures"]
    opened = [a for tag, a in p.tags if tag == "details"]
    assert [("open" in a) for a in opened] == [False] * 4 + [True]   # failures open, the rest collapsed


def test_tables_are_sortable_with_numbers_for_numbers(page):
    _, text = page
    p = _parse(text)
    tabs = [a for tag, a in p.tags if tag == "table"]
    assert tabs and all(a.get("class") == "sortable" for a in tabs)
    vals = [a["data-v"] for tag, a in p.tags if tag == "td" and "data-v" in a]
    assert len(vals) > 50 and all(np.isfinite(float(v)) for v in vals)
    # the solver x lens pivot: the first number of "250 / 500" sorts the cell
    assert re.search(r'<td data-v="250.0">250 / 500</td>', text)


def test_one_self_contained_page_whose_figures_decode(page):
    _, text = page
    p = _parse(text)
    imgs = [a["src"] for tag, a in p.tags if tag == "img"]
    assert len(imgs) >= 3                      # claims, metrics against scale, angular error against field angle
    for src in imgs:
        assert src.startswith("data:image/png;base64,")
        png = cv2.imdecode(np.frombuffer(base64.b64decode(src.split(",", 1)[1]), np.uint8), cv2.IMREAD_COLOR)
        assert png is not None and png.shape[0] > 100 and png.shape[1] > 100
    assert not re.search(r"""(src|href)=["']?(https?:|//|file:)""", text)   # nothing fetched from elsewhere
    scripts = [s for t, s, _ in p.texts if t == "script"]
    assert scripts == [SORT_SCRIPT.strip()]
    assert text.rstrip().endswith("</script></body></html>")


def test_the_script_is_valid_javascript(page, tmp_path):
    node = shutil.which("node") or shutil.which("nodejs")
    if node is None:
        pytest.skip("no node to check the script's syntax")
    js = tmp_path / "sort.js"
    js.write_text(SORT_SCRIPT)
    r = subprocess.run([node, "--check", str(js)], capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 0, r.stderr


_PROBE_HEAD = ("<script>window.__errors = []; window.addEventListener('error', "
               "function (e) { window.__errors.push(String(e.message)); });</script>")
_PROBE_TAIL = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); }).length;
  var table = document.querySelector('table.sortable'), th = table.tHead.rows[0].cells[1];
  function col() { return Array.prototype.map.call(table.tBodies[0].rows, function (r) { return r.cells[1].textContent; }); }
  th.click(); var up = col().join('|'); th.click(); var down = col().join('|');
  var out = document.createElement('pre'); out.id = 'probe';
  out.textContent = JSON.stringify({errors: window.__errors, images: imgs.length, broken: bad,
    ready: document.body.dataset.sortable || '', sorted: up !== down, dir: th.dataset.dir || ''});
  document.body.appendChild(out);
});
</script>"""


def test_index_html_in_headless_chromium(page, tmp_path):
    """Loaded as a user would: no script error, every figure decoded, a header click sorts (both ways)."""
    import json

    exe = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    if exe is None:
        pytest.skip("no chromium binary")
    _, text = page
    probe = tmp_path / "index.html"
    probe.write_text(text.replace("<body>", "<body>" + _PROBE_HEAD, 1).replace("</body>", _PROBE_TAIL + "</body>"),
                     encoding="utf-8")
    r = subprocess.run([exe, "--headless", "--disable-gpu", "--no-sandbox", "--virtual-time-budget=10000",
                        "--dump-dom", probe.as_uri()], capture_output=True, text=True, timeout=120,
                       check=False)
    m = re.search(r'<pre id="probe">(.*?)</pre>', r.stdout, re.DOTALL)
    assert m, (r.returncode, r.stderr[-2000:])
    got = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert got["errors"] == [] and got["ready"] == "ready"
    assert got["images"] >= 3 and got["broken"] == 0
    assert got["sorted"] and got["dir"] == "desc"
