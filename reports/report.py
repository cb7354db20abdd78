"""report.md, index.html, results.csv and results.json from a results store.

Tables (each row averages the tasks that share its keys):

* calibration accuracy per scene x lens x lines x noise x solver;
* correction quality per lens source x method x scale, with the ground
  truth's own floor and the ratios to it (1.0 = as clean as the true render);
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
import os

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
     "Angular error of the recovered lens against the true `unproject` over the true image circle "
     "(arcmin, ′); residuals are spherical distances of curve points to their fitted great circles on "
     "fitted and held-out lines; the floor is the best member of the solver's model family fitted "
     "directly to the true lens."),
    ("Correction quality", "correction", *_section("correction"),
     "Scale = output pixels per fisheye pixel at the view centre. PSNR/SSIM against the ground-truth "
     "render of the same view and size; mosaic and flicker beside the ground truth's own values; "
     "ratios of 1.0 mean as clean as the true render."),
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


def real_table():
    """Columns and headers of the real-photographs table."""
    metrics = list(TABLES["real"])
    cols = [*tables.REAL_KEYS, *metrics, *tables.REAL_EXTRA]
    heads = ["camera", "photo", "solver", "status", *labels(metrics), "curves", "families", "resid. ′"]
    return metrics, cols, heads


#: the resampling goal: a method meets it at a scale when both its ratios to the ground truth are at most this
GOAL = 1.1


def section_rows(records, kind, keys, metrics):
    return tables.group([r for r in records if r.get("kind") == kind], keys, metrics)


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


def write_results(records, out_dir):
    """results.json (every record) and results.csv (flat, :func:`csv_columns`) into ``out_dir``."""
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "results.json.tmp"), "w") as fh:
        json.dump([public(r) for r in records], fh, indent=1, default=str)
    os.replace(os.path.join(out_dir, "results.json.tmp"), os.path.join(out_dir, "results.json"))
    flat = flat_records(records)
    cols = csv_columns(flat)
    with open(os.path.join(out_dir, "results.csv.tmp"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(flat)
    os.replace(os.path.join(out_dir, "results.csv.tmp"), os.path.join(out_dir, "results.csv"))


def _failures(records):
    return [r for r in records if r.get("status") == "failed"]


def summary_text(records) -> str:
    """The terminal summary: the main tables, compact."""
    parts = []
    for title, kind, keys, metrics, headers, _ in SECTIONS:
        rows = section_rows(records, kind, keys, metrics)
        if rows:
            parts.append(f"== {title} ==\n" + tables.text(rows, keys + ["n", "failed"] + metrics,
                                                           headers))
    metrics, cols, heads = real_table()
    rrows = tables.real_rows(records, metrics)
    if rrows:
        short = [{**r, "status": r["status"] if len(r["status"]) <= 80 else r["status"][:77] + "..."}
                 for r in rrows]
        parts.append(f"== {REAL_TITLE} ==\n" + tables.text(short, cols, heads))
    fails = _failures(records)
    ok = sum(r.get("status") == "ok" for r in records)
    parts.append(f"{ok} ok, {len(fails)} failed, {len(records) - ok - len(fails)} not run")
    for r in fails[:10]:
        parts.append(f"  FAILED {r['kind']} {r['hash']}: {r.get('error')}")
    return "\n\n".join(parts)


def write_report(records, out_dir, *, title="Fisheye correction harness report", figures=True,
                 compare=None, compare_label=None) -> dict:
    """Write report.md, index.html, results.csv/json into ``out_dir``; return their paths."""
    os.makedirs(out_dir, exist_ok=True)
    write_results(records, out_dir)
    figs = []
    if figures:
        figs = F.make_all(records, os.path.join(out_dir, "figures"))
    md = [f"# {title}\n"]
    ok = sum(r.get("status") == "ok" for r in records)
    md.append(f"{len(records)} tasks: {ok} ok, {len(_failures(records))} failed.\n")
    hparts = [f"<h1>{html.escape(title)}</h1><p>{len(records)} tasks: {ok} ok, "
              f"{len(_failures(records))} failed.</p>"]
    for sec_title, kind, keys, metrics, headers, blurb in SECTIONS:
        rows = section_rows(records, kind, keys, metrics)
        if not rows:
            continue
        md += [f"## {sec_title}\n", blurb + "\n", tables.markdown(rows, keys + ["n", "failed"] + metrics, headers)]
        hparts += [f"<h2>{html.escape(sec_title)}</h2><p>{html.escape(blurb)}</p>",
                   tables.html_table(rows, keys + ["n", "failed"] + metrics, headers)]
        if kind == "correction":
            best = tables.best_per_scale(rows, goal=GOAL)
            if best:
                cap = f"Best method per lens source and scale: lowest of the worse ratio; goal: both ratios <= {GOAL:g}"
                bcols = ["lens_source", "scale", "method", "mosaic_ratio", "flicker_ratio", "meets_goal"]
                bhead = ["lens", "scale", "method", *labels(["mosaic_ratio", "flicker_ratio"]), "meets goal"]
                md += [f"{cap}.\n", tables.markdown(best, bcols, bhead)]
                hparts += [f"<p>{html.escape(cap)}.</p>", tables.html_table(best, bcols, bhead)]
        if compare is not None:
            crow = section_rows(compare, kind, keys, metrics)
            drows = delta_rows(rows, crow, keys, metrics)
            if drows:
                lab = compare_label or "the other run"
                md += [f"### {sec_title}: this run − {lab}\n",
                       tables.markdown(drows, keys + metrics, keys + [f"Δ {m}" for m in metrics])]
                hparts += [f"<h3>{html.escape(sec_title)}: this run − {html.escape(lab)}</h3>",
                           tables.html_table(drows, keys + metrics, keys + [f"Δ {m}" for m in metrics])]
        for fig in figs:
            if fig["section"] == kind:
                _add_figure(fig, out_dir, md, hparts)
    metrics, cols, heads = real_table()
    rrows = tables.real_rows(records, metrics)
    if rrows:
        md += [f"## {REAL_TITLE}\n", REAL_BLURB + "\n", tables.markdown(rrows, cols, heads)]
        hparts += [f"<h2>{html.escape(REAL_TITLE)}</h2><p>{html.escape(REAL_BLURB)}</p>",
                   tables.html_table(rrows, cols, heads)]
    other = [f for f in figs if f["section"] not in {s[1] for s in SECTIONS}]
    if other:
        md.append("## Images\n")
        hparts.append("<h2>Images</h2>")
        for fig in other:
            _add_figure(fig, out_dir, md, hparts)
    fails = _failures(records)
    if fails:
        md.append("## Failures\n")
        md.append(tables.markdown(fails, ["kind", "hash", "error"]))
        hparts.append("<h2>Failures</h2>" + tables.html_table(fails, ["kind", "hash", "error"]))
    paths = {"md": os.path.join(out_dir, "report.md"), "html": os.path.join(out_dir, "index.html")}
    _atomic_write(paths["md"], "\n".join(md))
    _atomic_write(paths["html"], _HTML_HEAD.format(title=html.escape(title)) + "\n".join(hparts) + "</body></html>\n")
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
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


_HTML_HEAD = """<!doctype html><html><head><meta charset="utf-8"><title>{title}</title>
<style>body{{font-family:sans-serif;max-width:1300px;margin:2em auto;color:#222}}
table{{border-collapse:collapse;margin:1em 0;font-size:13px}}td,th{{border:1px solid #ccc;padding:3px 7px;text-align:right}}
th{{background:#eee}}td:first-child,th:first-child{{text-align:left}}figure{{margin:1em 0}}img{{max-width:100%}}
figcaption{{font-size:13px;color:#555}}</style></head><body>
"""

__all__ = ["write_report", "summary_text", "write_results", "csv_columns", "public", "SECTIONS", "GOAL"]
