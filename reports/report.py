"""report.md, index.html, results.csv and results.json from a results store.

Tables (each row averages the tasks that share its keys):

* calibration accuracy per scene x lens x lines x noise x solver;
* correction quality per lens source x method x scale, with the ground
  truth's own floor and the ratios to it (1.0 = as clean as the true render);
* the image-circle / optical-centre methods compared;
* failures, with their error text.
"""
from __future__ import annotations

import base64
import csv
import html
import json
import os

from reports import figures as F
from reports import tables

CAL_KEYS = ["scene", "lens", "lines", "noise_px", "solver"]
CAL_METRICS = ["centre_err_px", "mean_arcmin", "p95_arcmin", "max_arcmin", "mean_aligned_arcmin",
               "residual_fit_arcmin", "residual_held_arcmin", "floor_arcmin", "solve_time_s"]
CAL_HEADERS = ["scene", "lens", "lines", "σ px", "solver", "n", "fail", "centre err px", "mean ′", "p95 ′",
               "max ′", "mean ′ (rot.-aligned)", "resid. fit ′", "resid. held-out ′", "floor ′", "time s"]

COR_KEYS = ["lens_source", "method", "scale"]
COR_METRICS = ["psnr", "ssim", "mosaic", "mosaic_gt", "mosaic_ratio", "flicker", "flicker_gt_change",
               "flicker_ratio"]
COR_HEADERS = ["lens", "method", "scale", "n", "fail", "PSNR dB", "SSIM", "mosaic", "mosaic GT",
               "mosaic ratio", "flicker", "GT frame change", "flicker ratio"]

CIR_KEYS = ["scene", "lens", "method"]
CIR_METRICS = ["centre_err_px", "radius_err_px", "method_time_s"]
CIR_HEADERS = ["scene", "lens", "method", "n", "fail", "centre err px", "radius err px", "time s"]

SECTIONS = [
    ("Calibration accuracy", "calibration", CAL_KEYS, CAL_METRICS, CAL_HEADERS,
     "Angular error of the recovered lens against the true `unproject` over the true image circle "
     "(arcmin, ′); residuals are spherical distances of curve points to their fitted great circles on "
     "fitted and held-out lines; the floor is the best member of the solver's model family fitted "
     "directly to the true lens."),
    ("Correction quality", "correction", COR_KEYS, COR_METRICS, COR_HEADERS,
     "Scale = output pixels per fisheye pixel at the view centre. PSNR/SSIM against the ground-truth "
     "render of the same view and size; mosaic and flicker beside the ground truth's own values; "
     "ratios of 1.0 mean as clean as the true render."),
    ("Image circle and optical centre", "circle", CIR_KEYS, CIR_METRICS, CIR_HEADERS,
     "Centre and radius errors against the rendered lens's true image circle."),
]


def section_rows(records, kind, keys, metrics):
    return tables.group([r for r in records if r.get("kind") == kind], keys, metrics)


def flat_records(records):
    """Records with list/dict values JSON-encoded (for CSV)."""
    out = []
    for r in records:
        out.append({k: (json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in r.items()})
    return out


def write_results(records, out_dir):
    with open(os.path.join(out_dir, "results.json.tmp"), "w") as fh:
        json.dump(records, fh, indent=1, default=str)
    os.replace(os.path.join(out_dir, "results.json.tmp"), os.path.join(out_dir, "results.json"))
    flat = flat_records(records)
    cols = []
    for r in flat:
        for k in r:
            if k not in cols:
                cols.append(k)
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

__all__ = ["write_report", "summary_text", "write_results", "SECTIONS"]
