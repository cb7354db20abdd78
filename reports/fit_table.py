"""The accuracy table: every ground-truth lens x every solver on oracle curves.

    python -m reports.fit_table --sigma 0.1 --size 1024 --out out/fit_table

For each 185 deg preset lens a synthetic room (``solvers.oracle``) gives the
oracle curves (Gaussian noise ``sigma`` px); every registered solver fits
them (``opencv_checker`` gets 20 synthetic checkerboard views of the same
lens with the same noise instead); the scores are those of
``metrics.accuracy``: centre error, mean / p95 / max angular error
over the true disc (raw, and the mean after the best rotation), the
approximation floor of the solver's family, the spherical residual on the
fitted curves and on held-out curves (every 4th curve is not fitted).
Writes ``table_sigma<s>.md`` and ``.json``; ``--valley`` also writes the
ambiguity valley numbers and plot.  Slow (minutes): a script, not a test.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from core import lens as zoo
from metrics.accuracy import (
    ambiguity_valley,
    angular_error,
    approximation_floor,
    centre_error_px,
    plot_valley,
    spherical_residual,
)
from solvers import registry
from solvers.floor import best_member
from solvers.opencv_baseline import synthetic_checker_views
from solvers.oracle import from_truth, synthetic_room

LENSES = ["equidistant", "equisolid", "stereographic", "kannala_brandt", "ucm", "double_sphere", "paper_poly",
          "ocamcalib"]


def split_heldout(curves, every=4):
    """``(fit, held_out)`` curve sets: every ``every``-th curve is held out."""
    idx = np.arange(len(curves))
    return curves.subset(idx[idx % every != every - 1]), curves.subset(idx[idx % every == every - 1])


def score(true_lens, res, fitted, held):
    """One table row from a solve result."""
    row = {"converged": bool(res.diagnostics.get("converged")), "reason": res.diagnostics.get("reason", ""),
           "time_s": res.diagnostics.get("time_s"), "iterations": res.diagnostics.get("iterations")}
    if res.lens is None:
        return row
    e = angular_error(true_lens, res.lens)
    ea = angular_error(true_lens, res.lens, align_rotation=True)
    row.update({"centre_px": centre_error_px(true_lens, res.lens), "mean": e["mean"], "p95": e["p95"],
                "max": e["max"], "coverage": e["coverage"], "aligned_mean": ea["mean"], "aligned_p95": ea["p95"],
                "by_field_angle": e["by_field_angle"],
                "rms_fit": spherical_residual(res.lens, fitted) if fitted is not None else None,
                "rms_heldout": spherical_residual(res.lens, held) if held is not None else None})
    if "params" in res.diagnostics:
        row["params"] = res.diagnostics["params"]
    return row


def run_table(sigma=0.1, size=1024, lenses=LENSES, solvers=None, seed=0, log=print):
    """Rows ``{lens, solver, floor, ...scores}`` for every lens x solver."""
    solvers = solvers or registry.solver_names()
    rows, floors = [], {}
    for ln in lenses:
        true = zoo.preset(ln, (size, size), 185.0)
        cs = from_truth(synthetic_room(true), sigma_px=sigma, seed=seed)
        fit_cs, held = split_heldout(cs)
        for s in solvers:
            fam = registry.family_of(s)
            if (ln, fam) not in floors:
                f = approximation_floor(true, *best_member(true, fam))
                floors[(ln, fam)] = {k: f[k] for k in ("mean", "p95", "max")}
            t0 = time.perf_counter()
            try:
                if s == "opencv_checker":
                    views = synthetic_checker_views(true, 20, sigma_px=sigma, seed=seed)
                    res = registry.solve(s, views=views, image_size=true.image_size)
                    row = score(true, res, None, None)
                else:
                    res = registry.solve(s, curves=fit_cs)
                    row = score(true, res, fit_cs, held)
            except Exception as e:  # a row that failed is reported, not hidden
                row = {"converged": False, "reason": f"{type(e).__name__}: {e}"}
            row.update({"lens": ln, "solver": s, "floor": floors[(ln, fam)], "wall_s": time.perf_counter() - t0})
            rows.append(row)
            log(fmt_row(row))
    return rows


def _f(v, nd=2):
    return "—" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.{nd}f}"


HEADER = ("| lens | solver | centre px | mean | p95 | max | mean (rot.-aligned) | floor mean | rms fit | "
          "rms held-out | conv. | time s |\n|---|---|---|---|---|---|---|---|---|---|---|---|")


def fmt_row(r):
    """One markdown table row (angles in arcmin)."""
    conv = "yes" if r.get("converged") else ("no: " + str(r.get("reason", ""))[:50])
    return (f"| {r['lens']} | {r['solver']} | {_f(r.get('centre_px'))} | {_f(r.get('mean'))} | {_f(r.get('p95'))} | "
            f"{_f(r.get('max'))} | {_f(r.get('aligned_mean'))} | {_f(r['floor']['mean'], 3)} | "
            f"{_f(r.get('rms_fit'), 3)} | {_f(r.get('rms_heldout'), 3)} | {conv} | {_f(r.get('time_s'))} |")


def valley(size=1024, out=None, name="equisolid"):
    """Valley records (rotated and axis-aligned camera) and the plot."""
    true = zoo.preset(name, (size, size), 185.0)
    a = np.geomspace(0.5, 2.0, 13)
    rec = ambiguity_valley(true, from_truth(synthetic_room(true)), a)
    rec0 = ambiguity_valley(true, from_truth(synthetic_room(true, rotation_deg=(0, 0, 0))), a)
    noisy = ambiguity_valley(true, from_truth(synthetic_room(true), sigma_px=0.1, seed=0), a)
    for r, rn in zip(rec, noisy):
        r["residual_rms_arcmin_sigma0.1"] = rn["residual_rms_arcmin"]
        r["orthogonality_max_arcmin_sigma0.1"] = rn["orthogonality_max_arcmin"]
    if out:
        plot_valley(rec, os.path.join(out, "valley.png"), f"{name} 185 deg, camera rotated (17, -23, 11) deg")
        plot_valley(rec0, os.path.join(out, "valley_axis_aligned.png"), f"{name} 185 deg, camera along a room axis")
    return rec, rec0


def extras(size=1024, lenses=("equidistant", "equisolid", "stereographic"), seed=0, log=print):
    """Options off by default, reported separately (sigma = 0.1 px unless said).

    * robust loss: 10 % outlier curves (bent 5-20 px), ``robust`` off / on;
    * joint centre refinement: the circle's centre given 2.5 px off
      (as a biased tangent-based circle would be), ``refine_centre`` off / on;
    * the Manhattan term as a penalty on free vanishing directions instead of the constraint;
    * sigma = 0.5 px: ``paper``, ``paper+manhattan``, ``paper+manhattan+fov``.
    """
    rows = []
    for ln in lenses:
        true = zoo.preset(ln, (size, size), 185.0)
        t = synthetic_room(true)
        cases = []
        out = from_truth(t, sigma_px=0.1, outlier_frac=0.1, seed=seed)
        cases += [("10% outliers", "paper+manhattan", out, {}), ("10% outliers", "paper+manhattan robust", out,
                                                                 {"robust": True})]
        off = from_truth(t, sigma_px=0.1, seed=seed)
        cx, cy, R = off.circle
        off.circle = (cx + 2.0, cy - 1.5, R)
        cases += [("circle centre 2.5 px off", "paper+manhattan", off, {}),
                  ("circle centre 2.5 px off", "paper+manhattan refine_centre", off, {"refine_centre": True})]
        cases += [("sigma 0.1 px", "paper+manhattan manhattan_mode=penalty", from_truth(t, sigma_px=0.1, seed=seed),
                   {"manhattan_mode": "penalty"})]
        s5 = from_truth(t, sigma_px=0.5, seed=seed)
        cases += [("sigma 0.5 px", "paper", s5, {}), ("sigma 0.5 px", "paper+manhattan", s5, {}),
                  ("sigma 0.5 px", "paper+manhattan+fov", s5, {})]
        for case, label, cs, opt in cases:
            res = registry.solve(label.split()[0], curves=cs, **opt)
            row = score(true, res, cs, None)
            row.update({"lens": ln, "case": case, "solver": label})
            if opt.get("robust"):
                row["rejected_ok"] = sorted(res.diagnostics["rejected_curves"]) == sorted(cs.meta["outliers"])
            rows.append(row)
            log(f"| {ln} | {case} | {label} | {_f(row.get('centre_px'))} | {_f(row.get('mean'))} | "
                f"{_f(row.get('p95'))} | {_f(row.get('max'))} | {_f(row.get('aligned_mean'))} | "
                f"{'yes' if row['converged'] else 'no'} |" + (f" rejected = outliers: {row['rejected_ok']}"
                                                             if 'rejected_ok' in row else ""))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sigma", type=float, default=0.1, help="oracle noise (px)")
    ap.add_argument("--size", type=int, default=1024, help="image side (px)")
    ap.add_argument("--lenses", default=",".join(LENSES))
    ap.add_argument("--solvers", default="", help="comma list (default: all registered)")
    ap.add_argument("--out", default="out/fit_table")
    ap.add_argument("--valley", action="store_true", help="also the ambiguity valley numbers and plot")
    ap.add_argument("--valley-only", action="store_true", help="only the valley (implies --valley)")
    ap.add_argument("--extras", action="store_true", help="only the off-by-default options (robust, centre, sigma 0.5)")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    if a.extras:
        print("| lens | case | solver | centre px | mean | p95 | max | mean (rot.-aligned) | conv. |\n"
              "|---|---|---|---|---|---|---|---|---|")
        rows = extras(a.size, log=lambda s: (print(s), sys.stdout.flush()))
        with open(os.path.join(a.out, "extras.json"), "w") as fh:
            json.dump(rows, fh, indent=1, default=float)
        return 0
    if a.valley or a.valley_only:
        rec, rec0 = valley(a.size, a.out)
        with open(os.path.join(a.out, "valley.json"), "w") as fh:
            json.dump({"rotated": rec, "axis_aligned": rec0}, fh, indent=1)
        print("| a | residual RMS arcmin | (sigma 0.1 px) | orthogonality max arcmin (rotated) | (axis-aligned) | "
              "error mean | error max | 45 deg -> | rim -> |\n|---|---|---|---|---|---|---|---|---|")
        for r, r0 in zip(rec, rec0):
            print(f"| {r['a']:.3f} | {r['residual_rms_arcmin']:.2e} | {r['residual_rms_arcmin_sigma0.1']:.4f} | "
                  f"{r['orthogonality_max_arcmin']:.1f} | "
                  f"{r0['orthogonality_max_arcmin']:.1e} | {r['error_mean_arcmin']:.1f} | {r['error_max_arcmin']:.1f} | "
                  f"{r['theta45_deg']:.2f} | {r['rim_deg']:.2f} |")
        sys.stdout.flush()
        if a.valley_only:
            return 0
    print(f"\nsigma = {a.sigma} px, {a.size} px image, 185 deg lenses, angles in arcmin\n\n{HEADER}")
    sys.stdout.flush()
    rows = run_table(a.sigma, a.size, a.lenses.split(","), a.solvers.split(",") if a.solvers else None,
                     log=lambda s: (print(s), sys.stdout.flush()))
    stem = os.path.join(a.out, f"table_sigma{a.sigma:g}")
    with open(stem + ".json", "w") as fh:
        json.dump(rows, fh, indent=1, default=float)
    with open(stem + ".md", "w") as fh:
        fh.write(HEADER + "\n" + "\n".join(fmt_row(r) for r in rows) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
