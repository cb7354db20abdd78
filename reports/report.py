"""report.md, index.html, results.csv and results.json from a results store.

Tables (each row averages the tasks that share its keys):

* calibration accuracy per scene x lens x lines x noise x solver;
* a summary first: solver x lens, method x scale (mosaic / flicker ratios,
  PSNR against the truth and the oracle) and the real photographs, with the
  paper-claims figure (:func:`summary_tables`);
* correction quality per lens source x method x scale: PSNR / SSIM against
  the ground truth and against the oracle resampler, the mosaic index with
  the ground truth's own floor, the pan flicker with the oracle's;
* the best method per lens source and scale (lowest worse ratio, against the goal);
* the image-circle / optical-centre methods compared;
* real photographs: one row per photo (or group) with the calibration
  pipeline's verdict and its errors against the published calibration;
* failures, with their error text.

Metric columns and their headers come from :mod:`metrics.registry`
(``TABLES``, ``Metric.label``); so does the metric column order of
results.csv.
"""
from __future__ import annotations

import base64
import csv
import html
import json
import math
import os
import secrets
from collections import Counter

from correction import METHODS
from metrics.registry import METRICS, TABLES, labels
from reports import figures as F
from reports import tables

#: per task kind: the grouping keys of its table and their headers (metric columns: ``metrics.registry.TABLES``)
KEYS = {"calibration": (["scene", "lens", "lines", "noise_px", "solver"], ["scene", "lens", "lines", "σ px", "solver"]),
        "correction": (["lens_source", "method", "scale"], ["lens", "method", "scale"]),
        "circle": (["scene", "lens", "method"], ["scene", "lens", "method"])}


def _section(kind):
    keys, key_headers = KEYS[kind]
    metrics = list(TABLES[kind])
    return keys, metrics, key_headers + ["n", "fail"] + labels(metrics)


SECTIONS = [
    ("Calibration accuracy", "calibration", *_section("calibration"),
     ("Angular error of the recovered lens against the true `unproject` over the true image circle "
     "(arcmin, ′); residuals are spherical distances of curve points to their fitted great circles on "
     "fitted and held-out lines; the floor is the best member of the solver's model family fitted "
     "directly to the true lens.")),
    ("Correction quality", "correction", *_section("correction"),
     ("Scale = output pixels per fisheye pixel at the view centre. PSNR/SSIM against the ground-truth "
     "render of the same view and size (end-to-end quality) and against the oracle resampler's output of "
     "the same fisheye image (the resampler's own error; inf where a method equals the oracle); the mosaic "
     "index beside the ground truth's own (ratio 1.0 = as clean as the true render); the flicker F of a "
     "sub-pixel pan beside the oracle's F; the oracle's own row is the floor. The flicker ratio (F over "
     "the oracle's F) is given below 1x only: there it says how much of the flicker an ideal low-pass "
     "would remove a method leaves in (1.0 = as steady as resampling can be without losing sharpness); "
     "above 1x the fisheye itself limits the detail and the ratio measures bilinear's slope steps.")),
    ("Image circle and optical centre", "circle", *_section("circle"),
     "Centre and radius errors against the rendered lens's true image circle."),
]


REAL_TITLE = "Real photographs"
REAL_BLURB = ("Each photo (or group of one camera's photos) through the calibration pipeline exactly as "
              "`python -m harness calibrate PHOTO` runs it with its defaults; status is its verdict "
              "(ok, flagged or error with the exit code the command gives and its reason; skipped when the "
              "photo is absent, e.g. the GPL-2 sets outside the repository). Errors are against the "
              "camera's published OCamCalib calibration over its disc up to 85° inside the frame, after the "
              "best global rotation: the circle centre against the published principal point, the angle "
              "(′) between recovered and published rays, and the pixel distance between each pixel and "
              "where the recovered lens images its published ray; rim θ is the recovered field angle at "
              "the image circle and σ its standard error, when the pipeline reports them.")


#: the real table's columns that only rows scored on published board corners have (``[real] corners``)
CORNER_METRICS = ("mean_ref_px", "board_rms_px", "board_rms_published_px")


def corner_metrics(records) -> set:
    """The :data:`CORNER_METRICS` some ``real`` record has."""
    return {m for r in records if r.get("kind") == "real" for m in CORNER_METRICS if r.get(m) is not None}


def real_table(records=()):
    """Columns and headers of the real-photographs table (the corner columns only where a record has them)."""
    has = corner_metrics(records)
    metrics = [m for m in TABLES["real"] if m not in CORNER_METRICS or m in has]
    cols = [*tables.REAL_KEYS, *metrics, *tables.REAL_EXTRA]
    heads = ["camera", "photo", "solver", "status", *labels(metrics), "chosen", "curves", "families", "resid. ′"]
    return metrics, cols, heads


REALISTIC_TITLE = "Renders scored as photographs"
REALISTIC_BLURB = ("Each render with its lens and sensor effects (its condition: the suite's [conditions]) "
                   "through the calibration pipeline exactly as a real photograph goes (the command's "
                   "defaults: automatic circle, lines, families and flags), scored like the real photographs "
                   "but against the true lens: the same columns, the same disc up to 85° inside the frame, "
                   "after the best global rotation. silent = an unflagged result worse than 2 px, the one "
                   "outcome the command must never give.")
VS_TITLE = "Do the renders predict the photographs?"
VS_BLURB = ("Median mean px error against the truth (renders) or the published calibration (real photos) "
            "per condition and solver, with (flagged, errors / ran). The synthetic world is good when a "
            "condition's errors and ranking match the real row: rho is Spearman's rank correlation of the "
            "solvers' medians with the real photos' (— under 3 solvers), ratio the median over solvers of "
            "real / condition (1 = the renders are as hard as the photos; > 1: the photos are harder).")


def realistic_table():
    """Columns and headers of the renders-as-photographs table."""
    metrics = list(TABLES["realistic"])
    cols = [*tables.REALISTIC_KEYS, "status", *metrics, *tables.REAL_EXTRA, "silent_failure"]
    heads = ["condition", "scene", "pose", "lens", "solver", "status", *labels(metrics), "chosen", "curves",
             "families", "resid. ′", "silent"]
    return metrics, cols, heads


def vs_tables(records):
    """The renders-vs-real tables (``[]`` unless the run has both kinds with a solver in common)."""
    rows, solvers, comp = tables.renders_vs_real(records)
    if not rows:
        return []
    return [{"title": f"{VS_TITLE} Median mean px error", "rows": rows, "columns": ["condition", *solvers],
             "headers": ["condition", *solvers]},
            {"title": f"{VS_TITLE} Rank correlation and error ratio per condition", "rows": comp,
             "columns": ["condition", "n_solvers", "rho", "ratio"],
             "headers": ["condition", "solvers", "rho (ranks vs real)", "real / condition"]}]


#: the resampling goal: a method meets it at a scale when both its ratios to the ground truth are at most this
GOAL = 1.1


def section_rows(records, kind, keys, metrics):
    rows = tables.group([r for r in records if r.get("kind") == kind], keys, metrics)
    if kind == "correction":       # the ratio to the oracle means something below 1x only (FLICKER_NOTE)
        for r in rows:
            if isinstance(r.get("scale"), (int, float)) and r["scale"] >= 1 and "flicker_ratio" in r:
                r["flicker_ratio"] = None
    return rows


def public(rec: dict) -> dict:
    """A record without its in-memory entries (keys starting with ``_``: a sweep's kept images)."""
    return {k: v for k, v in rec.items() if not k.startswith("_")}


def flat_records(records):
    """Records with list/dict values JSON-encoded (for CSV), in-memory entries dropped."""
    out = []
    for r in records:
        out.append({k: (json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in public(r).items()})
    return out


def csv_columns(records) -> list[str]:
    """Column order of results.csv: the other keys as first seen, then the registry's metrics in its order."""
    seen = []
    for r in records:
        for k in r:
            if k not in seen:
                seen.append(k)
    return [k for k in seen if k not in METRICS] + [k for k in METRICS if k in seen]


def _json_safe(v):
    """``v`` with NaN as None and +-inf as +-1e308 (the store's convention): strict JSON."""
    if isinstance(v, float):
        return None if math.isnan(v) else (v if math.isfinite(v) else (1e308 if v > 0 else -1e308))
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    return v


def _tmp(path):
    """A temporary name beside ``path`` unique to this writer (two writers never share one)."""
    return f"{path}.{os.getpid()}.{secrets.token_hex(4)}.tmp"


def write_results(records, out_dir):
    """results.json (every record, strict JSON: no NaN tokens) and results.csv (flat, :func:`csv_columns`)
    into ``out_dir``, each written under a unique temporary name and renamed."""
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, "results.json")
    tmp = _tmp(path)
    try:
        with open(tmp, "w") as fh:
            json.dump(_json_safe([public(r) for r in records]), fh, indent=1, default=str, allow_nan=False)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    flat = flat_records(records)
    cols = csv_columns(flat)
    path = os.path.join(out_dir, "results.csv")
    tmp = _tmp(path)
    try:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=cols)
            w.writeheader()
            w.writerows(flat)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _failures(records):
    return [r for r in records if r.get("status") == "failed"]


def _clip_status(rows, n):
    """``rows`` with each ``status`` cut to ``n`` characters (an ellipsis marks the cut)."""
    return [{**r, "status": r["status"] if len(r["status"]) <= n else r["status"][:n - 3] + "..."} for r in rows]


def code_keys(records) -> list[str]:
    """``["code"]`` when the records come from more than one code version (their tables then keep them
    apart), else ``[]``."""
    return ["code"] if len({r.get("code") for r in records}) > 1 else []


def code_line(records) -> str:
    """Which code produced the rows: one version, or each with its count."""
    codes = Counter(r.get("code") or "unrecorded" for r in records)
    if len(codes) == 1:
        return f"Code: every row computed by {next(iter(codes))}."
    return "Code: rows from several versions (tables keep them apart): " + ", ".join(
        f"{c} ({n} rows)" for c, n in codes.most_common()) + "."


def summary_text(records, compare=None, compare_label=None) -> str:
    """The terminal summary: the main tables, compact (with the deltas against ``compare``'s records)."""
    parts = []
    ck = code_keys(records)
    for title, kind, keys, metrics, headers, _ in SECTIONS:
        rows = section_rows(records, kind, ck + keys, metrics)
        if rows:
            parts.append(f"== {title} ==\n" + tables.text(rows, ck + keys + ["n", "failed"] + metrics,
                                                           ck + headers))
        if rows and compare is not None:
            drows = delta_rows(section_rows(records, kind, keys, metrics),
                               section_rows(compare, kind, keys, metrics), keys, metrics)
            if drows:
                parts.append(f"== {title}: this run − {compare_label or 'the other run'} ==\n" + tables.text(
                    drows, keys + metrics, keys + [f"Δ {m}" for m in metrics]))
    metrics, cols, heads = real_table(records)
    rrows = tables.real_rows(records, metrics)
    if rrows:
        short = _clip_status(rrows, 80)
        parts.append(f"== {REAL_TITLE} ==\n" + tables.text(short, cols, heads)
                     + "\n" + (tables.coverage_line(records, "real") or ""))
    metrics, cols, heads = realistic_table()
    zrows = tables.realistic_rows(records, metrics)
    if zrows:
        short = _clip_status(zrows, 40)
        parts.append(f"== {REALISTIC_TITLE} ==\n" + tables.text(short, cols, heads)
                     + "\n" + (tables.coverage_line(records, "realistic") or ""))
    for t in vs_tables(records):
        parts.append(f"== {t['title']} ==\n" + tables.text(t["rows"], t["columns"], t["headers"]))
    fails = _failures(records)
    ok = sum(r.get("status") == "ok" for r in records)
    parts.append(code_line(records))
    parts.append(f"{ok} ok, {len(fails)} failed, {len(records) - ok - len(fails)} not run")
    for r in fails[:10]:
        parts.append(f"  FAILED {r['kind']} {r['hash']}: {r.get('error')}")
    return "\n\n".join(parts)


#: the lens source of the summary's method x scale tables (the resampler alone), when the run has it
SUMMARY_SOURCE = "true"


def _scale_label(x):
    return f"{tables.fmt(x)}×"


def summary_tables(records) -> list[dict]:
    """The report's headline tables, each ``{"title", "rows", "columns", "headers"}``, in reading order.

    * calibration: one solver x ground-truth lens pivot (mean / p95 arcmin)
      per scene, line source and noise level;
    * correction: method x output scale pivots for :data:`SUMMARY_SOURCE`
      (else the first lens source), of the paper's two artefacts (mosaic
      ratio / pan flicker F, the oracle's own row beside the methods) and
      of PSNR against the truth / the oracle;
    * real photographs: one row per photo with the pipeline's verdict.
    """
    out = []
    cal = [r for r in records if r.get("kind") == "calibration"]
    keys = ["scene", "lines", "noise_px", "solver", "lens"]
    rows = tables.group(cal, keys, ["mean_arcmin", "p95_arcmin"])
    parts = {}
    for r in rows:
        parts.setdefault((r["scene"], r["lines"], r["noise_px"]), []).append(r)
    for (scene, lines, noise), part in parts.items():
        cells, cols = tables.pivot(part, "solver", "lens", ["mean_arcmin", "p95_arcmin"])
        noise_txt = f", σ = {tables.fmt(noise)} px" if lines == "oracle" else ""
        out.append({"title": f"Calibration ({scene}, {lines} lines{noise_txt}): mean / p95 angular error, arcmin",
                    "rows": cells, "columns": ["solver", *cols], "headers": ["solver", *map(str, cols)]})
    cor = [r for r in records if r.get("kind") == "correction"]
    sources = sorted({r.get("lens_source") for r in cor}, key=str)
    if sources:
        src = SUMMARY_SOURCE if SUMMARY_SOURCE in sources else sources[0]
        mine = [r for r in cor if r.get("lens_source") == src]
        order = {m: i for i, m in enumerate(METHODS)}
        rows = tables.group(mine, ["method", "scale"], ["mosaic_ratio", "flicker", "psnr", "psnr_oracle"])
        rows.sort(key=lambda r: (order.get(r["method"], len(order)), r["scale"]))
        for what, ms in (("mosaic ratio / pan flicker F (mosaic 1.0 = the ground truth's; F 0 = steady, "
                          "1 = all flicker; the oracle row is the floor)", ["mosaic_ratio", "flicker"]),
                         ("PSNR against the ground truth / against the oracle resampler, dB", ["psnr", "psnr_oracle"])):
            cells, cols = tables.pivot(rows, "method", "scale", ms)
            out.append({"title": f"Correction with the {src} lens: {what}", "rows": cells,
                        "columns": ["method", *cols], "headers": ["method", *map(_scale_label, cols)]})
    metrics = ["circle_centre_err_px", "mean_pub_arcmin", "p95_pub_arcmin", "mean_pub_px", "p95_pub_px",
               "stated_2sigma_px", *(["mean_ref_px"] if "mean_ref_px" in corner_metrics(records) else [])]
    rrows = tables.real_rows(records, metrics)
    if rrows:
        rrows = _clip_status(rrows, 60)
        c = tables.coverage(records, "real")
        cov = f" (the stated 2σ covers {c['covered']} of {c['n']})" if c["n"] else ""
        out.append({"title": f"The real photographs, against the published calibration{cov}", "rows": rrows,
                    "columns": ["camera", "photo", "solver", "status", *metrics],
                    "headers": ["camera", "photo", "solver", "status", *labels(metrics)]})
    out += vs_tables(records)[:1]
    return out


class _Doc:
    """report.md and index.html built side by side."""

    def __init__(self, out_dir):
        self.out_dir, self.md, self.html = out_dir, [], []

    def heading(self, level, text):
        self.md.append(f"{'#' * level} {text}\n")
        self.html.append(f"<h{level}>{html.escape(text)}</h{level}>")

    def para(self, text):
        self.md.append(text + "\n")
        self.html.append(f"<p>{html.escape(text)}</p>")

    def table(self, rows, columns, headers):
        self.md.append(tables.markdown(rows, columns, headers))
        self.html.append(tables.html_table(rows, columns, headers))

    def figure(self, fig):
        _add_figure(fig, self.out_dir, self.md, self.html)

    def open_details(self, title, open_=False):
        """A collapsible section (``<details>``) in index.html, a plain heading in report.md."""
        self.md.append(f"## {title}\n")
        self.html.append(f"<details{' open' if open_ else ''}><summary>{html.escape(title)}</summary>")

    def close_details(self):
        self.html.append("</details>")


def write_report(records, out_dir, *, title="Fisheye correction harness report", figures=True,
                 compare=None, compare_label=None) -> dict:
    """Write report.md, index.html, results.csv/json into ``out_dir``; return their paths.

    Both open with a summary (the headline tables of :func:`summary_tables`
    and the paper-claims figure), then the details, one section per task
    kind (in index.html each a collapsed ``<details>``, every table
    sortable by a click on its header: a few lines of inline script; the
    figures inlined, so the page is one self-contained file).
    """
    os.makedirs(out_dir, exist_ok=True)
    write_results(records, out_dir)
    figs = []
    if figures:
        figs = F.make_all(records, os.path.join(out_dir, "figures"))
    doc = _Doc(out_dir)
    ok = sum(r.get("status") == "ok" for r in records)
    doc.heading(1, title)
    doc.para(f"{len(records)} tasks: {ok} ok, {len(_failures(records))} failed, "
             f"{len(records) - ok - len(_failures(records))} not run. {code_line(records)}")
    ck = code_keys(records)
    heads = summary_tables(records)
    claims = [f for f in figs if f["section"] == "summary"]
    if heads or claims:
        doc.heading(2, "Summary")
        for t in heads:
            doc.heading(3, t["title"])
            doc.table(t["rows"], t["columns"], t["headers"])
        for fig in claims:
            doc.figure(fig)
        if any(r.get("kind") == "correction" for r in records):
            doc.para(FLICKER_NOTE)
    for sec_title, kind, keys, metrics, headers, blurb in SECTIONS:
        rows = section_rows(records, kind, ck + keys, metrics)
        if not rows:
            continue
        doc.open_details(sec_title)
        doc.para(blurb)
        doc.table(rows, ck + keys + ["n", "failed"] + metrics, ck + headers)
        if ck:
            rows = section_rows(records, kind, keys, metrics)
        if kind == "correction":
            best = tables.best_per_scale(rows, goal=GOAL)
            if best:
                cap = f"Best method per lens source and scale: lowest of the worse ratio; goal: both ratios <= {GOAL:g}"
                bcols = ["lens_source", "scale", "method", "mosaic_ratio", "flicker_ratio", "meets_goal"]
                bhead = ["lens", "scale", "method", *labels(["mosaic_ratio", "flicker_ratio"]), "meets goal"]
                doc.para(f"{cap}.")
                doc.table(best, bcols, bhead)
        if compare is not None:
            drows = delta_rows(rows, section_rows(compare, kind, keys, metrics), keys, metrics)
            if drows:
                doc.heading(3, f"{sec_title}: this run − {compare_label or 'the other run'}")
                doc.table(drows, keys + metrics, keys + [f"Δ {m}" for m in metrics])
        for fig in figs:
            if fig["section"] == kind:
                doc.figure(fig)
        doc.close_details()
    metrics, cols, rheads = real_table(records)
    rrows = tables.real_rows(records, metrics)
    if rrows:
        doc.open_details(REAL_TITLE)
        doc.para(REAL_BLURB)
        doc.table(rrows, cols, rheads)
        if line := tables.coverage_line(records, "real"):
            doc.para(line)
        doc.close_details()
    metrics, cols, zheads = realistic_table()
    zrows = tables.realistic_rows(records, metrics)
    if zrows:
        doc.open_details(REALISTIC_TITLE)
        doc.para(REALISTIC_BLURB)
        doc.table(zrows, cols, zheads)
        if line := tables.coverage_line(records, "realistic"):
            doc.para(line)
        vs = vs_tables(records)
        if vs:
            doc.heading(3, VS_TITLE)
            doc.para(VS_BLURB)
            for t in vs:
                doc.table(t["rows"], t["columns"], t["headers"])
        for fig in figs:
            if fig["section"] == "realistic":
                doc.figure(fig)
        doc.close_details()
    other = [f for f in figs if f["section"] not in {s[1] for s in SECTIONS} | {"summary", "realistic"}]
    if other:
        doc.open_details("Images")
        for fig in other:
            doc.figure(fig)
        doc.close_details()
    fails = _failures(records)
    if fails:
        doc.open_details("Failures", open_=True)
        doc.table(fails, ["kind", "hash", "code", "error"], ["kind", "hash", "code", "error"])
        doc.close_details()
    paths = {"md": os.path.join(out_dir, "report.md"), "html": os.path.join(out_dir, "index.html")}
    _atomic_write(paths["md"], "\n".join(doc.md))
    _atomic_write(paths["html"], _HTML_HEAD.format(title=html.escape(title)) + "\n".join(doc.html) + _HTML_TAIL)
    return paths


def delta_rows(rows, other_rows, keys, metrics):
    idx = {tuple(r.get(k) for k in keys): r for r in other_rows}
    out = []
    for r in rows:
        o = idx.get(tuple(r.get(k) for k in keys))
        if o is None:
            continue
        d = {k: r.get(k) for k in keys}
        for m in metrics:
            a, b = r.get(m), o.get(m)
            d[m] = (a - b) if isinstance(a, float) and isinstance(b, float) else None
        out.append(d)
    return out


def _add_figure(fig, out_dir, md, hparts):
    """One figure: a relative link in report.md, the PNG inlined (base64) in index.html."""
    rel = os.path.relpath(fig["path"], out_dir)
    md.append(f"![{fig['title']}]({rel})\n")
    hparts.append(f"<figure><img alt='{html.escape(fig['title'])}' src='data:image/png;base64,"
                  f"{_b64(fig['path'])}'/><figcaption>{html.escape(fig['title'])}</figcaption></figure>")


def _b64(path):
    with open(path, "rb") as fh:
        return base64.b64encode(fh.read()).decode()


def _atomic_write(path, text):
    tmp = _tmp(path)
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


_HTML_HEAD = """<!doctype html><html><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;max-width:1300px;margin:2em auto;color:#222}}
table{{border-collapse:collapse;margin:1em 0;font-size:13px}}td,th{{border:1px solid #ccc;padding:3px 7px;text-align:right}}
th{{background:#eee}}td:first-child,th:first-child{{text-align:left}}figure{{margin:1em 0}}img{{max-width:100%}}
table.sortable th{{cursor:pointer}}table.sortable th[data-dir=asc]::after{{content:" ▲"}}
table.sortable th[data-dir=desc]::after{{content:" ▼"}}
details{{margin:1em 0;border-top:1px solid #ccc}}summary{{font-size:1.4em;font-weight:bold;padding:.4em 0;cursor:pointer}}
figcaption{{font-size:13px;color:#555}}</style></head><body>
"""

#: the page's one script: a click on a header of a sortable table sorts its rows by that column
#: (numbers by their ``data-v``, text otherwise; a second click reverses); it marks the page when done
SORT_SCRIPT = """
document.querySelectorAll("table.sortable th").forEach(function (th) {
  th.addEventListener("click", function () {
    var body = th.closest("table").tBodies[0];
    var col = Array.prototype.indexOf.call(th.parentNode.children, th);
    var asc = th.dataset.dir !== "asc";
    th.parentNode.querySelectorAll("th").forEach(function (h) { delete h.dataset.dir; });
    th.dataset.dir = asc ? "asc" : "desc";
    function key(row) {
      var c = row.children[col];
      return c && c.dataset.v !== undefined ? parseFloat(c.dataset.v) : (c ? c.textContent : "");
    }
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = key(a), y = key(b), nx = typeof x === "number", ny = typeof y === "number";
      var d = nx && ny ? x - y : nx ? -1 : ny ? 1 : String(x).localeCompare(String(y));
      return asc ? d : -d;
    });
    rows.forEach(function (r) { body.appendChild(r); });
  });
});
document.body.dataset.sortable = "ready";
"""

_HTML_TAIL = f"<script>{SORT_SCRIPT}</script></body></html>\n"

#: what the flicker columns measure (the summary's note)
FLICKER_NOTE = ("Flicker: the still fisheye image is corrected through a view that pans by 1/15 of an "
                "output pixel per frame. F is the share of the frame-to-frame change that no properly "
                "sampled picture moving smoothly could show (the part above 0.5 cycles per output pixel): "
                "0 is perfectly steady, 1 is all flicker. The oracle row is the reference resampler: the "
                "fisheye read on a grid 8 to 16 times finer than the output, then low-passed at the "
                "output's resolution limit (a Lanczos-2 windowed sinc); a method below its F is blurrier, "
                "not steadier (its PSNR against the ground truth is lower). The paper's claim, checked as F: "
                "bilinear flickers more as the output shrinks, and the antialiased methods cut it. The "
                "older excess ratio against ground-truth sequences, which charges blur, is kept in "
                "results.csv as flicker_excess_ratio.")

__all__ = ["GOAL", "SECTIONS", "SORT_SCRIPT", "csv_columns", "public", "summary_tables", "summary_text",
           "write_report", "write_results"]
