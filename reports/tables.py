"""Tables from flat task records: aggregation and Markdown / HTML / text rendering."""
from __future__ import annotations

import html
import math
from collections import defaultdict

import numpy as np


def _num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


#: how the results store writes an infinite value (JSON has no inf: a task writes +-1e308)
STORED_INF = 1e308


def _unstored(v):
    """A stored value with the store's stand-in for infinity (:data:`STORED_INF`) read back as inf."""
    if isinstance(v, float) and abs(v) >= STORED_INF:
        return math.copysign(math.inf, v)
    return v


def fmt(v, digits=3):
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        a = abs(v)
        if a != 0 and (a < 1e-3 or a >= 1e5):
            return f"{v:.2e}"
        return f"{v:.{digits}g}" if a < 1 else f"{v:.{max(digits, len(str(int(a))))}g}"
    return str(v)


def group(records, keys, metrics, agg="mean"):
    """Rows ``keys + metrics`` averaged over the records sharing ``keys``.

    Only records with ``status == 'ok'`` count; ``n`` is how many did and
    ``failed`` how many of the group failed.  Infinite values (a PSNR of
    identical images; stored as :data:`STORED_INF`) count as inf, so a
    group holding one averages to inf.
    """
    groups = defaultdict(list)
    fails = defaultdict(int)
    for r in records:
        k = tuple(r.get(x) for x in keys)
        if r.get("status") == "ok":
            groups[k].append(r)
        elif r.get("status") == "failed":
            fails[k] += 1
        else:
            groups.setdefault(k, [])
    rows = []
    for k in sorted(set(groups) | set(fails), key=lambda t: tuple(_sortkey(x) for x in t)):
        rs = groups.get(k, [])
        row = dict(zip(keys, k))
        row["n"] = len(rs)
        row["failed"] = fails.get(k, 0)
        for m in metrics:
            vals = [_unstored(r[m]) for r in rs
                    if isinstance(r.get(m), (int, float)) and not isinstance(r.get(m), bool)
                    and not math.isnan(r[m])]
            if not vals:
                row[m] = None
            elif agg == "max":
                row[m] = float(np.max(vals))
            else:
                row[m] = float(np.mean(vals))
        rows.append(row)
    return rows


def best_per_scale(rows, ratios=("mosaic_ratio", "flicker_ratio"), goal=1.1):
    """Per (lens source, scale): the method whose worse ratio to the ground truth is lowest.

    Parameters
    ----------
    rows : rows of :func:`group` by ``lens_source, method, scale`` (with the ``ratios``).
    ratios : the ratio metrics compared (finite ones only; a row with none is skipped).
    goal : ``meets_goal`` is True when the worse ratio is at most this.

    Returns
    -------
    list of dict ``lens_source, scale, method, worst, meets_goal`` and the ratios,
    sorted by lens source then scale; the ``ground_truth`` and ``oracle`` rows of a sweep do not compete.
    """
    best = {}
    for r in rows:
        if r.get("method") in ("ground_truth", "oracle"):
            continue
        vals = [r.get(k) for k in ratios if _num(r.get(k))]
        if not vals:
            continue
        worst = max(vals)
        k = (r.get("lens_source"), r.get("scale"))
        if k not in best or worst < best[k]["worst"]:
            best[k] = {"lens_source": k[0], "scale": k[1], "method": r.get("method"), "worst": worst,
                       "meets_goal": worst <= goal, **{x: r.get(x) for x in ratios}}
    return [best[k] for k in sorted(best, key=lambda t: tuple(_sortkey(x) for x in t))]


#: the columns of :func:`real_rows` besides the registry's ``TABLES["real"]`` metrics
REAL_KEYS = ("camera", "photo", "solver", "status")
REAL_EXTRA = ("chosen_solver", "n_curves", "n_families", "residual_rms_arcmin")


def real_status(rec) -> str:
    """The verdict of one ``real`` record: ``ok``, ``flagged: ...``, ``error: ...``, ``skipped: ...``,
    ``task failed: ...`` or ``not run``."""
    if rec.get("status") == "failed":
        return f"task failed: {rec.get('error')}"
    if rec.get("status") != "ok":
        return "not run"
    out, why = rec.get("outcome") or "?", rec.get("reason")
    if out in ("error", "flagged") and rec.get("exit_status") is not None:
        out = f"{out} (exit {rec['exit_status']})"
    return f"{out}: {why}" if why else out


def _photo_rows(records, kind, keys, metrics, extra):
    """One row per ``kind`` record, in suite order: ``keys``, ``status`` (:func:`real_status`), ``metrics``
    and ``extra``; nothing averaged, the metrics only where the task ran."""
    rows = []
    for r in records:
        if r.get("kind") != kind:
            continue
        row = {k: r.get(k) for k in keys}
        row["status"] = real_status(r)
        for m in (*metrics, *extra):
            row[m] = r.get(m) if r.get("status") == "ok" else None
        rows.append(row)
    return rows


def real_rows(records, metrics=()):
    """One row per ``real`` record, in suite order: :data:`REAL_KEYS`, ``metrics``, :data:`REAL_EXTRA`.

    Unlike :func:`group` nothing is averaged: each row is one photo (or group)
    with the pipeline's verdict, and the metrics only where it produced a lens.
    """
    return _photo_rows(records, "real", ("camera", "photo", "solver"), metrics, REAL_EXTRA)


#: the keys of :func:`realistic_rows` (besides ``status``, the metrics and :data:`REAL_EXTRA`)
REALISTIC_KEYS = ("condition", "scene", "pose", "lens", "solver")


def realistic_rows(records, metrics=()):
    """One row per ``realistic`` record (a render scored as a photo), in suite order, as :func:`real_rows`,
    with ``silent_failure`` last."""
    return _photo_rows(records, "realistic", REALISTIC_KEYS, metrics, (*REAL_EXTRA, "silent_failure"))


#: the share of photo rows whose stated 2-sigma must cover the measured error (issue 23, item 5)
COVERAGE_GOAL = 0.9


def stated_2sigma(rec):
    """The stated 2-sigma (disc mean px) of a ``real`` or ``realistic`` record (None without a lens)."""
    v = rec.get("stated_2sigma_px")
    if v is None:  # records written before the column: the pipeline's observability holds it
        v = (rec.get("observability") or {}).get("uncertainty_px_2sigma")
    return float(v) if _num(v) else None


def coverage(records, kind):
    """How often the stated 2-sigma covers the measured mean px error, over the ``kind`` records that gave
    a lens with a stated uncertainty: ``{"covered", "n", "share", "missed": [(label, error, 2 sigma)],
    "no_lens"}`` (``no_lens``: the records that ran without a lens or a stated uncertainty: an exit 2)."""
    covered, n, missed, no_lens = 0, 0, [], 0
    keys = ("camera", "photo", "solver") if kind == "real" else REALISTIC_KEYS
    for r in records:
        if (r.get("kind") != kind or r.get("status") != "ok" or r.get("outcome") in (None, "skipped")
                or r.get("target_based")):  # a target-based baseline states no uncertainty by design
            continue
        err, s2 = r.get("mean_pub_px"), stated_2sigma(r)
        if not _num(err) or s2 is None:
            no_lens += 1
            continue
        n += 1
        if float(err) <= s2:
            covered += 1
        else:
            missed.append((" ".join(str(r.get(k)) for k in keys if r.get(k) is not None), float(err), s2))
    return {"covered": covered, "n": n, "share": covered / n if n else None, "missed": missed, "no_lens": no_lens}


def coverage_line(records, kind):
    """One sentence of :func:`coverage` for the report (None without such records)."""
    c = coverage(records, kind)
    if not c["n"] and not c["no_lens"]:
        return None
    what = "real photos" if kind == "real" else "renders scored as photos"
    if not c["n"]:
        return f"Coverage: no {what} with a stated uncertainty ({c['no_lens']} without a lens)."
    goal = "meets" if c["share"] >= COVERAGE_GOAL else "below"
    txt = (f"Coverage: the stated 2σ covers the mean px error on {c['covered']} of {c['n']} {what} "
           f"({100 * c['share']:.0f} %; {goal} the goal of {100 * COVERAGE_GOAL:.0f} %)")
    if c["missed"]:
        txt += "; not covered: " + ", ".join(f"{lab} ({e:.3g} px > {s:.3g})" for lab, e, s in c["missed"][:8])
        if len(c["missed"]) > 8:
            txt += f" and {len(c['missed']) - 8} more"
    if c["no_lens"]:
        txt += f"; {c['no_lens']} without a lens (not counted)"
    return txt + "."


#: the row of :func:`renders_vs_real` holding the real photographs
REAL_ROW = "real photos"


def _scored(recs, metric):
    """``(values, n_flagged, n_error, n)`` of the records that ran: the metric where a lens came out."""
    ran = [r for r in recs if r.get("status") == "ok" and r.get("outcome") not in (None, "skipped")]
    vals = [float(r[metric]) for r in ran if _num(r.get(metric))]
    return (vals, sum(r.get("outcome") == "flagged" for r in ran), sum(r.get("outcome") == "error" for r in ran),
            len(ran))


def _median(vals):
    v = sorted(vals)
    if not v:
        return None
    return float(v[len(v) // 2]) if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])


def _cell(vals, flagged, errors, n, digits=3):
    """``median (Ff Ee /n)``: F flagged and E errors among the n that ran (None when none ran)."""
    if not n:
        return None
    return f"{fmt(_median(vals), digits)} ({flagged}f {errors}e /{n})"


def spearman(a, b) -> float | None:
    """Spearman's rank correlation of two equal-length sequences (None below 3 pairs or without spread)."""
    import numpy as np
    if len(a) < 3:
        return None
    ra = np.argsort(np.argsort(a)).astype(float)
    rb = np.argsort(np.argsort(b)).astype(float)
    if ra.std() == 0 or rb.std() == 0:
        return None
    return float(np.corrcoef(ra, rb)[0, 1])


def renders_vs_real(records, metric="mean_pub_px"):
    """Do the renders predict the photos?  Rows: each condition of the ``realistic`` records, then
    :data:`REAL_ROW`; columns: the solvers both kinds ran.  A cell is the median ``metric`` over the
    scenes / poses / lenses (photos) with ``(flagged, errors / ran)``.

    Returns ``(rows, solvers, comparison)``: ``comparison`` has, per condition, Spearman's rank
    correlation of the solvers' medians with the real photos' (``rho``, None under 3 solvers) and the
    median over solvers of ``real / condition`` (``ratio``: 1 = the renders are as hard as the photos).
    """
    real = [r for r in records if r.get("kind") == "real"]
    ren = [r for r in records if r.get("kind") == "realistic"]
    solvers = [s for s in dict.fromkeys(r.get("solver") for r in ren) if any(x.get("solver") == s for x in real)]
    if not solvers:
        return [], [], []
    conds = list(dict.fromkeys(r.get("condition") for r in ren))
    real_med = {s: _median(_scored([r for r in real if r.get("solver") == s], metric)[0]) for s in solvers}
    rows, comp = [], []
    for c in [*conds, REAL_ROW]:
        row, meds = {"condition": c}, {}
        for s in solvers:
            pool = real if c == REAL_ROW else [r for r in ren if r.get("condition") == c]
            sc = _scored([r for r in pool if r.get("solver") == s], metric)
            row[s] = _cell(*sc)
            meds[s] = _median(sc[0])
        rows.append(row)
        if c == REAL_ROW:
            continue
        both = [s for s in solvers if meds[s] is not None and real_med[s] is not None]
        ratios = [real_med[s] / meds[s] for s in both if meds[s] > 0]
        comp.append({"condition": c, "n_solvers": len(both),
                     "rho": spearman([meds[s] for s in both], [real_med[s] for s in both]),
                     "ratio": _median(ratios)})
    return rows, solvers, comp


def pivot(rows, row_key, col_key, metrics, digits=3, sep=" / "):
    """A pivot of :func:`group` rows: one row per ``row_key`` value, one column per ``col_key`` value.

    Each cell joins the ``metrics`` of the matching row with ``sep``
    (formatted by :func:`fmt`, "—" where absent).  Returns ``(cells, columns)``: ``cells`` a list of dicts
    keyed by ``row_key`` and by each column value, plus ``_v`` (for each
    column the first metric's number, for sorting); ``columns`` the column
    values in sorted order ("—" where a combination is missing).  Rows keep the order in which their ``row_key``
    first appears.
    """
    cols = sorted({r.get(col_key) for r in rows}, key=_sortkey)
    order, cells = [], {}
    for r in rows:
        k = r.get(row_key)
        if k not in cells:
            order.append(k)
            cells[k] = {row_key: k, "_v": {}}
        cells[k][r.get(col_key)] = sep.join(fmt(r.get(m), digits) for m in metrics)
        v = r.get(metrics[0]) if metrics else None
        if _num(v):
            cells[k]["_v"][r.get(col_key)] = v
    return [cells[k] for k in order], cols


def _sortkey(x):
    if isinstance(x, (int, float)):
        return (0, x, "")
    return (1, 0, str(x))


def markdown(rows, columns, headers=None):
    if not rows:
        return "_no results_\n"
    headers = headers or columns
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for r in rows:
        out.append("| " + " | ".join(fmt(r.get(c)).replace("|", "\\|") for c in columns) + " |")
    return "\n".join(out) + "\n"


def html_table(rows, columns, headers=None, sortable=True):
    """An HTML table; ``sortable`` marks it for the report's column sorting (a click on a header).

    A cell whose value is a finite number carries it in ``data-v`` (so that
    numbers sort as numbers); so does a pivot cell (:func:`pivot`'s ``_v``).
    """
    if not rows:
        return "<p><em>no results</em></p>"
    headers = headers or columns

    def cell(r, c):
        v = r.get(c)
        num = v if _num(v) else (r.get("_v") or {}).get(c)
        attr = f' data-v="{float(num)!r}"' if _num(num) else ""
        return f"<td{attr}>{html.escape(fmt(v))}</td>"

    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in headers)
    body = "".join("<tr>" + "".join(cell(r, c) for c in columns) + "</tr>" for r in rows)
    cls = ' class="sortable"' if sortable else ""
    return f"<table{cls}><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def text(rows, columns, headers=None):
    if not rows:
        return "(no results)"
    headers = headers or columns
    cells = [[fmt(r.get(c)) for c in columns] for r in rows]
    w = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(headers)]
    line = "  ".join(h.ljust(w[i]) for i, h in enumerate(headers))
    return "\n".join([line, "  ".join("-" * x for x in w)] +
                     ["  ".join(c[i].rjust(w[i]) if i >= 1 else c[i].ljust(w[i]) for i in range(len(c))) for c in cells])
