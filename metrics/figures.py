"""PNG figures of the scale sweep (matplotlib, Agg backend).

* :func:`plot_metric_vs_scale` — one metric against output scale, one curve
  per method, the ground truth's floor drawn (dashed);
* :func:`crops_figure` — side-by-side crops (ground truth | nearest |
  bilinear | antialiased) of one output;
* :func:`flicker_strip` — frame-difference images ``|f_t - f_{t-1}|`` of the
  ground truth and of each method, one row each;
* :func:`write_sweep_figures` — all of them from the records of
  :func:`harness.runner.sweep.run_scale_sweep` (run with ``keep_images=True``
  for the crops and strips).
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

GT = "ground_truth"
#: metric key -> (axis label, log y axis, key of the GT floor or a constant)
METRICS = {
    "psnr": ("PSNR vs ground truth (dB)", False, None),
    "ssim": ("SSIM vs ground truth", False, 1.0),
    "mosaic": ("mosaic index", True, "mosaic_gt"),
    "mosaic_ratio": ("mosaic index / ground truth's", True, 1.0),
    "flicker": ("flicker excess (mean, [0,1] units)", False, 0.0),
    "flicker_ratio": ("flicker ratio (1 = ground truth)", False, 1.0),
    "flicker_matched_ratio": ("blur-matched flicker ratio (1 = ground truth)", False, 1.0),
    "pan_flicker_ratio": ("pan flicker ratio (1 = ground truth)", False, 1.0),
}


def _finite(v):
    return isinstance(v, (int, float)) and math.isfinite(v)


def _series(records, metric, case=None, lens_source="true"):
    """``{method: (scales, mean values)}`` over cases (or one case)."""
    acc = {}
    for r in records:
        if r.get("error") or r.get("lens_source", "true") != lens_source or r.get("method") == GT:
            continue
        if case is not None and r.get("case") != case:
            continue
        acc.setdefault(r["method"], {}).setdefault(r["scale"], []).append(r.get(metric))
    out = {}
    for m, by in acc.items():
        sc = sorted(by)
        vals = [np.mean([v for v in by[s] if _finite(v)]) if any(_finite(v) for v in by[s]) else np.nan for s in sc]
        out[m] = (np.array(sc, float), np.array(vals, float))
    return out


def _floor(records, key, case=None):
    by = {}
    for r in records:
        if r.get("method") == GT and not r.get("error") and (case is None or r.get("case") == case):
            by.setdefault(r["scale"], []).append(r.get(key))
    sc = sorted(by)
    return np.array(sc, float), np.array([np.mean([v for v in by[s] if _finite(v)]) if any(_finite(v) for v in by[s])
                                          else np.nan for s in sc])


def plot_metric_vs_scale(records, metric, path, case=None, lens_source="true", title=None) -> Path:
    """One metric against output scale (log2 axis), a curve per method, the GT floor dashed."""
    label, logy, floor = METRICS.get(metric, (metric, False, None))
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    series = _series(records, metric, case, lens_source)
    base = sorted({m[:-6] if m.endswith("_fixed") else m for m in series})
    colours = {b: plt.get_cmap("tab10" if len(base) <= 10 else "tab20")(i) for i, b in enumerate(base)}
    for m, (sc, vals) in series.items():
        ok = np.isfinite(vals)
        fixed = m.endswith("_fixed")
        if ok.any():
            ax.plot(sc[ok], vals[ok], marker="x" if fixed else "o", ms=4 if fixed else 3, lw=1.2 if fixed else 1.6,
                    ls="--" if fixed else "-", color=colours[m[:-6] if fixed else m], label=m)
    if isinstance(floor, str):
        sc, vals = _floor(records, floor, case)
        ok = np.isfinite(vals)
        if ok.any():
            ax.plot(sc[ok], vals[ok], "k--", marker="s", ms=4, lw=2, label="ground truth (floor)")
    elif floor is not None:
        ax.axhline(floor, color="k", ls="--", lw=2, label="ground truth")
    if metric.endswith("ratio"):
        ax.axhline(1.1, color="grey", ls=":", lw=1, label="goal 1.1")
    ax.set_xscale("log", base=2)
    ticks = sorted({r["scale"] for r in records if "scale" in r})
    if ticks:
        ax.set_xticks(ticks)
        ax.set_xticklabels([f"{t:g}" for t in ticks])
        ax.minorticks_off()
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel("output scale (output px per fisheye px at the view centre)")
    ax.set_ylabel(label)
    ax.set_title(title or f"{label} vs scale ({lens_source} lens{'' if case is None else ', ' + case})", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def _save(fig, path) -> Path:
    """Lay out, write (creating the folder) and close ``fig``; return the path."""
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


def _pick(methods, antialiased=("mipmap", "ewa", "area", "supersample")):
    picked = [m for m in ("nearest", "bilinear") if m in methods]
    for a in antialiased:
        if a in methods:
            picked.append(a)
            break
    return picked


def write_sweep_figures(records, out_dir, case=None, lens_source="true", crop_scales=(4.0, 0.25),
                        strip_scale=0.25) -> list[Path]:
    """Every figure of the sweep into ``out_dir``; returns the paths written.

    ``metric_<name>.png`` for each metric in :data:`METRICS` (and
    ``<scene>_metric_<name>.png`` per scene when records carry several); with in-memory
    images (``keep_images=True``) also ``crops_x<scale>.png`` (ground truth |
    nearest | bilinear | antialiased) and ``flicker_strip_x<scale>.png`` for
    ``case`` (default: the first case).
    """
    out = Path(out_dir)
    paths = []
    for metric in METRICS:
        if any(_finite(r.get(metric)) for r in records if r.get("method") != GT):
            paths.append(plot_metric_vs_scale(records, metric, out / f"metric_{metric}.png", None, lens_source))
    scenes = sorted({r["scene"] for r in records if r.get("scene")})
    if len(scenes) > 1:
        for sc in scenes:
            sel = [r for r in records if r.get("scene") == sc]
            for metric in ("psnr", "mosaic_ratio", "flicker_ratio", "pan_flicker_ratio"):
                if any(_finite(r.get(metric)) for r in sel if r.get("method") != GT):
                    paths.append(plot_metric_vs_scale(sel, metric, out / f"{sc}_metric_{metric}.png", None,
                                                      lens_source, f"{metric} vs scale ({lens_source} lens, {sc})"))
    cases = [r["case"] for r in records if "case" in r]
    if not cases:
        return paths
    case = case or cases[0]
    sel = [r for r in records if r.get("case") == case and r.get("lens_source", "true") in (lens_source, "true")
           and not r.get("error")]
    methods = _pick({r["method"] for r in sel})

    def get(method, scale, key):
        for r in sel:
            src_ok = method == GT or r.get("lens_source") == lens_source
            if r["method"] == method and r["scale"] == scale and src_ok and r.get(key) is not None:
                return r[key]
        return None

    for s in crop_scales:
        imgs = {"ground truth": get(GT, s, "_image")}
        imgs.update({m: get(m, s, "_image") for m in methods})
        imgs = {k: v for k, v in imgs.items() if v is not None}
        if len(imgs) >= 2:
            frac = 0.25 if s >= 1 else 0.6
            paths.append(crops_figure(imgs, out / f"crops_x{s:g}.png", f"{case}: centre crops at scale {s:g}", frac))
    seqs = {"ground truth": get(GT, strip_scale, "_frames")}
    seqs.update({m: get(m, strip_scale, "_frames") for m in methods})
    seqs = {k: v for k, v in seqs.items() if v is not None}
    if len(seqs) >= 2:
        paths.append(flicker_strip(seqs, out / f"flicker_strip_x{strip_scale:g}.png",
                                   f"{case}: frame differences at scale {strip_scale:g} (camera motion)"))
    return paths


__all__ = ["plot_metric_vs_scale", "crops_figure", "flicker_strip", "write_sweep_figures", "METRICS"]
