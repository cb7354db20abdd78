"""Figures of the report (PNG, matplotlib Agg): angular error against field
angle, image metrics against output scale, and the images tasks saved."""
from __future__ import annotations

import os
from collections import defaultdict

import numpy as np

from metrics.figures import crops_figure


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def make_all(records, fig_dir) -> list[dict]:
    os.makedirs(fig_dir, exist_ok=True)
    out = []
    ok = [r for r in records if r.get("status") == "ok"]
    cal = [r for r in ok if r.get("kind") == "calibration" and r.get("by_field_angle")]
    if cal:
        out += field_angle_figures(cal, fig_dir)
    cor = [r for r in ok if r.get("kind") == "correction"]
    if cor:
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


def scale_figures(records, fig_dir):
    """PSNR, SSIM, mosaic and flicker against scale, a curve per method; GT floor drawn."""
    plt = _plt()
    specs = [("psnr", None, "PSNR (dB)"), ("ssim", None, "SSIM"), ("mosaic", "mosaic_gt", "mosaic index"),
             ("flicker", None, "flicker (excess)"), ("mosaic_ratio", None, "mosaic / GT"),
             ("flicker_ratio", None, "flicker ratio (÷ GT change)")]
    out = []
    for source in sorted({r.get("lens_source") for r in records}, key=str):
        rs = [r for r in records if r.get("lens_source") == source]
        fig, axes = plt.subplots(2, 3, figsize=(15, 7.5), squeeze=False)
        for ax, (m, floor, label) in zip(axes.ravel(), specs):
            by = defaultdict(lambda: defaultdict(list))
            fl = defaultdict(list)
            for r in rs:
                if isinstance(r.get(m), (int, float)):
                    by[r["method"]][r["scale"]].append(r[m])
                if floor and isinstance(r.get(floor), (int, float)):
                    fl[r["scale"]].append(r[floor])
            for method, d in sorted(by.items()):
                s = sorted(d)
                ax.plot(s, [np.mean(d[x]) for x in s], marker="o", ms=3, label=method)
            if fl:
                s = sorted(fl)
                ax.plot(s, [np.mean(fl[x]) for x in s], "k--", lw=1.5, label="ground truth")
            if m.endswith("_ratio"):
                ax.axhline(1.0, color="k", ls="--", lw=1.2, label="ground truth (1.0)")
                ax.axhline(1.1, color="grey", ls=":", lw=1.0, label="goal 1.1")
            ax.set_xscale("log", base=2)
            ax.set_xlabel("output scale (px per fisheye px at the view centre)")
            ax.set_title(label, fontsize=10)
            ax.grid(True, alpha=0.3)
        axes[0, 0].legend(fontsize=7)
        fig.suptitle(f"correction with the {source} lens", fontsize=11)
        fig.tight_layout()
        p = os.path.join(fig_dir, f"metrics_vs_scale_{str(source).replace('+', '_')}.png")
        fig.savefig(p, dpi=80)
        plt.close(fig)
        out.append({"section": "correction", "path": p, "title": f"Image metrics against scale ({source} lens)"})
    return out
