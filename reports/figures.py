"""Figures of the report (PNG, matplotlib Agg): the paper's two claims
(mosaic and flicker against output scale), angular error against field
angle, image metrics against output scale (titles, log axes and reference
values from :mod:`metrics.registry`), side-by-side crops of the images tasks
saved, and frame-difference strips of corrected sequences.

Records are task records (``kind``, ``status``, metrics); the records of
:func:`harness.runner.sweep.run_scale_sweep` are of that form too.
"""
from __future__ import annotations

import os
from collections import defaultdict
from pathlib import Path

import numpy as np

from metrics.registry import CLAIMS_FIGURE, SCALE_FIGURES, metric


def _plottable(v) -> bool:
    """A finite number below the store's stand-in for infinity (1e308)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v)) and abs(v) < 1e300


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path) -> Path:
    """Lay out, write (creating the folder) and close ``fig``; return the path."""
    plt = _plt()
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def _crop(img, frac=0.25, centre=None):
    a = np.asarray(img, float)
    h, w = a.shape[:2]
    ch, cw = max(8, int(h * frac)), max(8, int(w * frac))
    cy, cx = centre if centre is not None else (h // 2, w // 2)
    y0 = int(np.clip(cy - ch // 2, 0, max(0, h - ch)))
    x0 = int(np.clip(cx - cw // 2, 0, max(0, w - cw)))
    return a[y0:y0 + ch, x0:x0 + cw]


def _show(ax, img, title, vmin=0.0, vmax=1.0, cmap="gray"):
    a = np.asarray(img, float)
    if a.ndim == 3 and a.shape[2] == 3:
        ax.imshow(np.clip(a[..., ::-1], 0, 1), interpolation="nearest")  # BGR -> RGB
    else:
        ax.imshow(a if a.ndim == 2 else a[..., 0], cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest")
    ax.set_title(title, fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])


def crops_figure(images: dict, path, title="", frac=0.25) -> Path:
    """Side-by-side centre crops (``frac`` of each side) of ``{label: image}``, drawn pixel for pixel."""
    plt = _plt()
    n = len(images)
    fig, axes = plt.subplots(1, n, figsize=(2.6 * n, 2.9), dpi=120, squeeze=False)
    for ax, (lab, img) in zip(axes[0], images.items()):
        _show(ax, _crop(img, frac), lab)
    fig.suptitle(title, fontsize=9)
    return _save(fig, path)


def flicker_strip(sequences: dict, path, title="", n=4, gain=None) -> Path:
    """Rows of ``|f_t - f_{t-1}|`` (first ``n`` pairs) for ``{label: frames}``, one colour scale for all.

    ``gain``: the colour scale's top (default: the 99th percentile of the
    ground truth's differences, or of all, times 2).
    """
    plt = _plt()
    diffs = {k: np.abs(np.diff(np.asarray(v, float), axis=0))[:n] for k, v in sequences.items() if v is not None}
    diffs = {k: (d.mean(axis=3) if d.ndim == 4 else d) for k, d in diffs.items()}
    if gain is None:
        ref = diffs.get("ground truth", np.concatenate([d.ravel() for d in diffs.values()]))
        gain = 2.0 * float(np.percentile(ref, 99)) or 1e-3
    rows, cols = len(diffs), max(len(d) for d in diffs.values())
    fig, axes = plt.subplots(rows, cols, figsize=(2.0 * cols, 2.1 * rows), dpi=110, squeeze=False)
    for i, (lab, d) in enumerate(diffs.items()):
        for j in range(cols):
            ax = axes[i][j]
            if j < len(d):
                _show(ax, d[j], f"{lab} t={j + 1}" if j == 0 else f"t={j + 1}", 0.0, gain, "magma")
            else:
                ax.axis("off")
    fig.suptitle(title or f"|f_t - f_(t-1)|, colour scale 0..{gain:.3g}", fontsize=9)
    return _save(fig, path)


def make_all(records, fig_dir) -> list[dict]:
    os.makedirs(fig_dir, exist_ok=True)
    out = []
    ok = [r for r in records if r.get("status") == "ok"]
    cal = [r for r in ok if r.get("kind") == "calibration" and r.get("by_field_angle")]
    if cal:
        out += field_angle_figures(cal, fig_dir)
    cor = [r for r in ok if r.get("kind") == "correction"]
    if cor:
        out += claims_figure(cor, fig_dir)
        out += scale_figures(cor, fig_dir)
    seen = set()
    crops = defaultdict(dict)
    for r in ok:
        for a in r.get("artifacts") or []:
            if not a.get("path") or not os.path.isfile(a["path"]) or a["path"] in seen:
                continue
            seen.add(a["path"])
            if a.get("section") == "crops":
                crops[a["group"]][a["label"]] = a["path"]
            else:
                out.append({"section": a.get("section", "images"), "path": a["path"], "title": a.get("title", "")})
    out += crop_figures(crops, fig_dir)
    real = [r for r in ok if r.get("kind") == "realistic"]
    if real:
        out += realistic_figures(real, fig_dir)
    return out


def condition_strength(name):
    """``(effect, level)`` of a condition named ``EFFECT-LEVEL`` (``("clean", 0)`` for ``clean``), else None."""
    if name == "clean":
        return "clean", 0
    head, _, tail = str(name).rpartition("-")
    return (head, int(tail)) if head and tail.isdigit() else None


def realistic_figures(records, fig_dir, key="mean_pub_px", clean="clean", everything="all"):
    """The renders scored as photos: (1) each scene / pose clean and with all effects side by side (the
    images the tasks saved), (2) ``metric`` against effect strength per solver, one panel per effect
    (conditions named ``EFFECT-LEVEL``; level 0 is the clean render), flagged results drawn hollow;
    ``key`` is the record's metric (the same as the real photographs' table)."""
    plt = _plt()
    import cv2
    out = []
    imgs = defaultdict(dict)
    for r in records:
        a = r.get("image_artifact")
        if a and os.path.isfile(a) and r.get("condition") in (clean, everything):
            imgs[(r.get("scene"), r.get("pose"), r.get("lens"))][r["condition"]] = a
    for (scene, pose, lname), d in sorted(imgs.items(), key=lambda kv: tuple(map(str, kv[0]))):
        if len(d) < 2:
            continue
        fig, axes = plt.subplots(1, 2, figsize=(7.0, 3.6), dpi=110, squeeze=False)
        for ax, c in zip(axes[0], (clean, everything)):
            im = cv2.imread(d[c], cv2.IMREAD_COLOR)
            _show(ax, im.astype(np.float32) / 255.0, f"{c}")
        fig.suptitle(f"{scene}, pose {pose}, {lname}: clean and with every effect", fontsize=9)
        out.append({"section": "realistic", "path": str(_save(fig, Path(fig_dir) / f"realistic_{scene}_{pose}_{lname}.png")),
                    "title": f"{scene} ({pose}, {lname}): clean and all effects"})
    # effect -> solver -> [(level, value, flagged)], level 0 = the clean render of the same scene, pose, lens
    pts = defaultdict(lambda: defaultdict(list))
    where = defaultdict(set)
    clean_of = defaultdict(list)
    for r in records:
        cs = condition_strength(r.get("condition"))
        v = r.get(key)
        if cs is None or not _plottable(v):
            continue
        at = (r.get("scene"), r.get("pose"), r.get("lens"))
        item = (r.get("solver"), cs[1], float(v), r.get("outcome") == "flagged")
        if cs[0] == "clean":
            clean_of[at].append(item)
        else:
            pts[cs[0]][item[0]].append(item[1:])
            where[cs[0]].add(at)
    for e in pts:
        for at in where[e]:
            for s_, lv, v, f in clean_of.get(at, []):
                pts[e][s_].append((lv, v, f))
    effects = list(pts)
    if effects:
        ncol = min(4, len(effects))
        nrow = -(-len(effects) // ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.0 * ncol, 2.7 * nrow), dpi=110, squeeze=False)
        solvers = sorted({s_ for e in pts.values() for s_ in e}, key=str)
        colours = {s_: f"C{i}" for i, s_ in enumerate(solvers)}
        for k, e in enumerate(effects):
            ax = axes[k // ncol][k % ncol]
            for s_ in solvers:
                data = pts[e].get(s_, [])
                if not data:
                    continue
                lv = sorted({d[0] for d in data})
                med = [float(np.median([d[1] for d in data if d[0] == x])) for x in lv]
                ax.plot(lv, med, "-", color=colours[s_], label=s_, lw=1)
                for x, y, f in data:
                    ax.plot([x], [y], "o", color=colours[s_], mfc="none" if f else colours[s_], ms=4)
            ax.set_title(e, fontsize=9)
            ax.set_xlabel("strength (0 = clean)", fontsize=8)
            ax.set_yscale("log")
            ax.tick_params(labelsize=7)
            if k % ncol == 0:
                ax.set_ylabel(f"mean px error ({metric(key).unit})", fontsize=8)
        for k in range(len(effects), nrow * ncol):
            axes[k // ncol][k % ncol].axis("off")
        axes[0][ncol - 1].legend(fontsize=6)
        fig.suptitle("renders scored as photographs: mean px error against the true lens (rot.-aligned, <= 85 deg) "
                     "against effect strength (hollow: flagged)", fontsize=9)
        out.append({"section": "realistic", "path": str(_save(fig, Path(fig_dir) / "realistic_strength.png")),
                    "title": "error against effect strength, per solver"})
    return out


def crop_figures(groups, fig_dir):
    """Side-by-side centre crops (ground truth first) of each (scene, lens, view, scale) group."""
    import cv2

    out = []
    order = ["ground truth", "nearest", "bilinear", "mipmap", "aniso", "supersample"]
    for i, (group, labels) in enumerate(sorted(groups.items())):
        if len(labels) < 2:
            continue
        imgs = {}
        for lab in sorted(labels, key=lambda x: order.index(x) if x in order else 99):
            im = cv2.imread(labels[lab], cv2.IMREAD_UNCHANGED)
            if im is not None:
                imgs[lab] = im.astype(np.float32) / 255.0
        p = os.path.join(fig_dir, f"crops_{i:02d}.png")
        crops_figure(imgs, p, title=group)
        out.append({"section": "correction", "path": p, "title": f"Centre crops: {group}"})
    return out


#: the methods of the claims figure, in drawing order (the rest of a run's methods are left out)
CLAIMS_METHODS = ("nearest", "bilinear", "bicubic", "lanczos4", "bilinear_fixed", "prefilter", "mipmap", "aniso",
                  "supersample", "oracle")
#: the claims figure's caption: what the reader is looking at, in plain words
CLAIMS_CAPTION = ("The paper's two claims. Left: how blocky the corrected image is, against the ground truth's "
                  "own value (1 = as smooth as the true render): nearest turns blocky when it magnifies. Right: "
                  "how much the picture flickers while the view pans slowly (F: 0 = steady, 1 = all flicker): "
                  "bilinear flickers more the more the output shrinks, the antialiased methods (dashed) cut it, "
                  "and the black line is the oracle, the steadiest a resampler gets without blurring")


def claims_figure(records, fig_dir, source="true", metrics=CLAIMS_FIGURE) -> list[dict]:
    """The paper's two claims at a glance: mosaic and flicker against output scale.

    One panel per metric (default :data:`metrics.registry.CLAIMS_FIGURE`:
    the mosaic ratio and the pan flicker F), a curve per method (mean over
    the run's cases, the ``oracle`` row in black) for the ``source`` lens
    (the resampler alone; the first source when the run has no ``true``),
    log axes, the reference (the ground truth's mosaic; the oracle's F when
    the run has no oracle row) and, for ratios, the goal (1.1).  Mosaic
    should rise for nearest above 1x; bilinear's F rises as the output
    shrinks, the antialiased methods' stays lower.  Caption:
    :data:`CLAIMS_CAPTION`.  Section ``summary``.
    """
    plt = _plt()
    rs = [r for r in records if r.get("method") != "ground_truth"]
    sources = sorted({r.get("lens_source") for r in rs}, key=str)
    if not sources:
        return []
    src = source if source in sources else sources[0]
    rs = [r for r in rs if r.get("lens_source") == src]
    scales = sorted({r["scale"] for r in rs if isinstance(r.get("scale"), (int, float))})
    if not scales:
        return []
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.4 * len(metrics), 4.6), squeeze=False)
    drawn = False
    for ax, m in zip(axes[0], metrics):
        spec = metric(m)
        by = defaultdict(lambda: defaultdict(list))
        ref = defaultdict(list)
        for r in rs:
            v = r.get(m)
            if _plottable(v) and v > 0:
                by[r["method"]][r["scale"]].append(v)
            if isinstance(spec.gt, str) and _plottable(r.get(spec.gt)) and r[spec.gt] > 0:
                ref[r["scale"]].append(r[spec.gt])
        names = [k for k in CLAIMS_METHODS if k in by] + sorted(k for k in by if k not in CLAIMS_METHODS)
        for k in names:
            xs = sorted(by[k])
            if k == "oracle":
                ax.plot(xs, [np.mean(by[k][x]) for x in xs], "k-", marker="s", ms=4, lw=2.4, label="oracle (floor)")
                continue
            style = ("-" if k in ("nearest", "bilinear") else
                     "--" if k in ("prefilter", "mipmap", "aniso", "supersample") else ":")
            ax.plot(xs, [np.mean(by[k][x]) for x in xs], style, marker="o", ms=4, lw=1.6, label=k)
            drawn = True
        if ref and "oracle" not in by:
            xs = sorted(ref)
            ax.plot(xs, [np.mean(ref[x]) for x in xs], "k-", lw=2.2, alpha=0.6, label=spec.reference)
        elif isinstance(spec.gt, (int, float)):
            ax.axhline(spec.gt, color="k", lw=1.0, label=f"{spec.reference} ({spec.gt:g})")
        if m.endswith("_ratio"):
            ax.axhline(1.1, color="grey", ls=":", lw=1.0, label="goal 1.1")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xticks(scales, [f"{x:g}×" for x in scales])
        ax.set_xlim(scales[0] / 1.3, scales[-1] * 1.3)
        ax.legend(fontsize=7, ncol=2)
        ax.set_xlabel("output scale (px per fisheye px at the view centre)")
        ax.set_ylabel(spec.label)
        ax.set_title(spec.title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    if not drawn:
        plt.close(fig)
        return []
    fig.suptitle(f"The paper's claims: blocks when magnifying, flicker when shrinking ({src} lens)", fontsize=11)
    p = os.path.join(fig_dir, "paper_claims.png")
    _save(fig, p)
    return [{"section": "summary", "path": p, "title": f"{CLAIMS_CAPTION} ({src} lens)."}]


def field_angle_figures(records, fig_dir):
    """One panel per (lens, noise, lines): mean angular error per field-angle bin, a line per solver."""
    plt = _plt()
    panels = defaultdict(lambda: defaultdict(list))
    for r in records:
        panels[(r["lens"], r.get("noise_px"), r.get("lines"))][r["solver"]].append(r["by_field_angle"])
    keys = sorted(panels, key=str)
    n = len(keys)
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows), squeeze=False)
    for ax, key in zip(axes.ravel(), keys):
        for solver, runs in sorted(panels[key].items()):
            lo = np.array([b[0] for b in runs[0]])
            hi = np.array([b[1] for b in runs[0]])
            vals = np.nanmean(np.array([[np.nan if b[2] is None else b[2] for b in run] for run in runs], float), 0)
            ax.plot(0.5 * (lo + hi), np.maximum(vals, 1e-4), marker="o", ms=3, label=solver)
        ax.set_yscale("log")
        ax.set_title(f"{key[0]}, σ={key[1]} px, {key[2]} lines", fontsize=10)
        ax.set_xlabel("field angle θ (deg)")
        ax.set_ylabel("mean angular error (arcmin)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    fig.tight_layout()
    p = os.path.join(fig_dir, "angular_error_vs_field_angle.png")
    fig.savefig(p, dpi=90)
    plt.close(fig)
    return [{"section": "calibration", "path": p, "title": "Angular error against field angle"}]


def scale_figures(records, fig_dir, metrics=SCALE_FIGURES):
    """Image metrics against scale, a curve per method, one figure per lens source.

    Titles, log axes and the ground truth's value come from
    :mod:`metrics.registry`: a floor measured per case (a record key, e.g.
    ``mosaic_gt``) is drawn dashed per scale, a constant as a dashed line.
    """
    plt = _plt()
    out = []
    for source in sorted({r.get("lens_source") for r in records}, key=str):
        rs = [r for r in records if r.get("lens_source") == source and r.get("method") != "ground_truth"]
        cols = 3
        rows = int(np.ceil(len(metrics) / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(15, 3.75 * rows), squeeze=False)
        for ax, m in zip(axes.ravel(), metrics):
            spec = metric(m)
            floor = spec.gt
            by = defaultdict(lambda: defaultdict(list))
            fl = defaultdict(list)
            for r in rs:
                if _plottable(r.get(m)):
                    by[r["method"]][r["scale"]].append(r[m])
                if isinstance(floor, str) and _plottable(r.get(floor)):
                    fl[r["scale"]].append(r[floor])
            for method, d in sorted(by.items()):
                s = sorted(d)
                ax.plot(s, [np.mean(d[x]) for x in s], marker="o", ms=3, label=method)
            if fl:
                s = sorted(fl)
                ax.plot(s, [np.mean(fl[x]) for x in s], "k--", lw=1.5, label=spec.reference)
            elif isinstance(floor, (int, float)):
                ax.axhline(floor, color="k", ls="--", lw=1.2, label=f"{spec.reference} ({floor:g})")
            if m.endswith("_ratio"):
                ax.axhline(1.1, color="grey", ls=":", lw=1.0, label="goal 1.1")
            ax.set_xscale("log", base=2)
            if spec.log and by:
                ax.set_yscale("log")
            ax.set_xlabel("output scale (px per fisheye px at the view centre)")
            ax.set_title(spec.title or spec.label, fontsize=10)
            ax.grid(True, alpha=0.3)
        for ax in axes.ravel()[len(metrics):]:
            ax.axis("off")
        axes[0, 0].legend(fontsize=7)
        fig.suptitle(f"correction with the {source} lens", fontsize=11)
        fig.tight_layout()
        p = os.path.join(fig_dir, f"metrics_vs_scale_{str(source).replace('+', '_')}.png")
        fig.savefig(p, dpi=80)
        plt.close(fig)
        out.append({"section": "correction", "path": p, "title": f"Image metrics against scale ({source} lens)"})
    return out


__all__ = ["CLAIMS_CAPTION", "CLAIMS_METHODS", "claims_figure", "crop_figures", "crops_figure", "field_angle_figures", "flicker_strip",
           "make_all", "scale_figures"]
