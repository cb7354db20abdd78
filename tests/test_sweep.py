"""The scale sweep: records, failures recorded, only the sources asked for, outputs and figures
through the reports; the full sweep (slow)."""
import csv
import json
import math

import numpy as np
import pytest

from core import lens as L
from correction.synthetic import ProceduralScene
from harness.runner import sweep as S
from metrics.registry import METRICS
from reports import figures as F
from reports import tables
from reports.report import write_report

from .sweep_cases import analytic_case, default_cases

LENS = L.preset("equisolid", image_size=(96, 96))
ZONE = ProceduralScene("zoneplate", k=8).posed()

KEYS = {"kind", "status", "case", "lens_source", "method", "scale", "width", "height", "psnr", "ssim", "psnr_oracle",
        "ssim_oracle", "mosaic", "mosaic_gt", "mosaic_ratio", "flicker", "flicker_oracle", "flicker_ratio",
        "flicker_excess", "flicker_gt_change", "flicker_excess_ratio", "pan_excess_ratio", "seconds", "error"}
COR_KEYS = ["lens_source", "method", "scale"]


@pytest.fixture(scope="module")
def case():
    return analytic_case("zone", LENS, ZONE, n_frames=4, step_px=0.2, pan_frames=3, pan_step_px=0.05,
                         recovered={"f+3%": LENS.with_params(f=LENS.params["f"] * 1.03)})


@pytest.fixture(scope="module")
def small(case):
    return S.run_scale_sweep([case], (0.25, 4), ("nearest", "bilinear", "mipmap"), progress=False, keep_images=True)


def test_one_record_per_case_source_method_scale(small):
    assert not [r for r in small if r["error"]]
    got = sorted((r["lens_source"], r["method"], r["scale"]) for r in small)
    want = sorted([("true", S.GT, s) for s in (0.25, 4.0)]
                  + [(src, m, s) for src in ("true", "f+3%") for m in ("nearest", "bilinear", "mipmap")
                     for s in (0.25, 4.0)])
    assert got == want
    for r in small:
        assert KEYS <= set(r), KEYS - set(r)
        assert r["width"] == r["height"] and r["width"] > 0
        assert r["kind"] == "correction" and r["status"] == "ok"


def test_calibration_error_is_told_apart_from_resampling_error(small):
    """A 3 % focal error costs PSNR, but not mosaic: the resampling artefact stays the method's."""
    by = {(r["lens_source"], r["method"], r["scale"]): r for r in small}
    for m in ("nearest", "bilinear"):
        t, w = by[("true", m, 4.0)], by[("f+3%", m, 4.0)]
        assert w["psnr"] < t["psnr"] - 1.0          # measured: nearest 20.9 -> 13.3, bilinear 26.5 -> 14.1 dB
        assert abs(w["mosaic_ratio"] - t["mosaic_ratio"]) < 0.1 * t["mosaic_ratio"]


def _na(v):
    """Not available: None (not applicable) or NaN (not measured)."""
    return v is None or math.isnan(v)


def test_one_source_step_scores_as_the_whole_sweep(case, small):
    """A recovered-lens step corrects with that lens only, and its record is the whole sweep's (same floor)."""
    recs = S.sweep_step(case, 4.0, ["bilinear"], sources=["f+3%"])
    assert [(r["lens_source"], r["method"]) for r in recs] == [("true", S.GT), ("f+3%", "bilinear")]
    whole = {(r["lens_source"], r["method"]): r for r in small if r["scale"] == 4.0}
    for r in recs:
        w = whole[(r["lens_source"], r["method"])]
        for k in ("psnr", "ssim", "psnr_oracle", "ssim_oracle", "mosaic", "mosaic_gt", "mosaic_ratio", "flicker",
                  "flicker_oracle", "flicker_ratio", "flicker_excess", "flicker_excess_ratio", "flicker_gt_change",
                  "magnification_median"):
            if r["method"] == S.GT and k in ("psnr_oracle", "ssim_oracle"):
                assert r[k] is None           # the truth against the true lens's oracle: only when it is swept
                continue
            assert r[k] == w[k] or (_na(r[k]) and _na(w[k])), (r["method"], k)
    with pytest.raises(KeyError, match="no lens source"):
        case.lenses(["no_such_source"])


def test_flicker_is_the_pan_measure_against_the_oracle(case, small):
    """``flicker`` is subpixel_flicker over the sweep's pan (true lens's views, each source's map), the ratio
    is to the oracle on the same pan, and the PSNR against the oracle is the resampler's own error."""
    from correction import correct, oracle_correct, oracle_factor
    from metrics.flicker import subpixel_flicker

    by = {(r["lens_source"], r["method"], r["scale"]): r for r in small}
    views = S.pan_views(LENS, 4.0)
    assert len(views) == S.PAN_STEPS and views[0].kind == "equirect" and views[0].width <= S.PAN_MAX_WIDTH
    wrong = case.recovered["f+3%"]
    for src, lens in (("true", LENS), ("f+3%", wrong)):
        frames = np.stack([correct(case.image, lens, v, "bilinear")[0] for v in views])
        orc = np.stack([oracle_correct(case.image, lens, v, oracle_factor(4.0))[0] for v in views])
        r = by[(src, "bilinear", 4.0)]
        assert r["flicker"] == pytest.approx(subpixel_flicker(frames)["F"], rel=1e-9)
        assert r["flicker_oracle"] == pytest.approx(subpixel_flicker(orc)["F"], rel=1e-9)
    for r in small:
        if r["method"] != S.GT:
            assert r["flicker_ratio"] == pytest.approx(r["flicker"] / r["flicker_oracle"], rel=1e-12)
    # at 4x bilinear is the oracle but for its 2 x 2 box; nearest's blocks are not: measured 61.8 vs 21.7 dB
    assert by[("true", "bilinear", 4.0)]["psnr_oracle"] > 40 > by[("true", "nearest", 4.0)]["psnr_oracle"]
    g = by[("true", S.GT, 4.0)]
    assert 15 < g["psnr_oracle"] < 60 and math.isnan(g["flicker_ratio"])   # the truth against the oracle: 26.5 dB
    off = S.sweep_step(S.SweepCase("plain", LENS, case.image, case.reference, flicker_steps=0, oracle=False),
                       4.0, ["bilinear"])
    assert all(math.isnan(r["flicker_ratio"]) and r["psnr_oracle"] is None for r in off)


def test_a_memo_shares_the_oracle_between_steps(case, small):
    """A harness task corrects one method: with a memo the oracle's still and pan are computed once a scale."""
    import dataclasses

    store, calls = {}, []

    def memo(kind, key, produce):
        k = (kind, json.dumps(key, sort_keys=True))
        if k not in store:
            calls.append(kind)
            store[k] = produce()
        return store[k]

    c = dataclasses.replace(case, memo=memo)
    got = [S.sweep_step(c, 4.0, [m], sources=["true"])[1] for m in ("nearest", "bilinear", "mipmap")]
    assert calls == ["oracle_still", "oracle_flicker"]
    whole = {r["method"]: r for r in small if r["scale"] == 4.0 and r["lens_source"] == "true"}
    for r in got:
        for k in ("psnr_oracle", "ssim_oracle", "flicker", "flicker_oracle", "flicker_ratio"):
            assert r[k] == whole[r["method"]][k], (r["method"], k)


def test_a_failing_case_is_recorded_and_the_sweep_goes_on():
    def broken(view):
        raise RuntimeError("renderer exploded")

    bad = S.SweepCase("bad", LENS, np.zeros((96, 96)), broken)
    good = analytic_case("zone", LENS, ZONE, n_frames=0)
    recs = S.run_scale_sweep([bad, good], (1,), ("bilinear", "no_such_method"), progress=False)
    errs = {(r["case"], r["method"]): r["error"] for r in recs}
    assert "renderer exploded" in errs[("bad", S.GT)]
    assert errs[("zone", "bilinear")] is None
    assert "no_such_method" in errs[("zone", "no_such_method")]
    assert {r["status"] for r in recs if r["error"]} == {"failed"}
    ok = next(r for r in recs if r["case"] == "zone" and r["method"] == "bilinear")
    assert ok["psnr"] > 25                             # measured 27.2 dB


def test_outputs_and_figures(small, tmp_path):
    """The reports write a sweep's records (CSV columns in registry order), tables and figures."""
    paths = write_report(small, tmp_path, title="sweep")
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data) == len(small) and not any(k.startswith("_") for r in data for k in r)
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) == len(small) + 1
    cols = [c for c in rows[0] if c in METRICS]
    assert cols == [k for k in METRICS if k in cols] and {"psnr", "mosaic_ratio", "flicker_ratio"} <= set(cols)
    with open(paths["md"]) as fh:
        md = fh.read()
    assert "| true | nearest | 4 |" in md and "Best method per lens source and scale" in md
    assert "| PSNR dB | SSIM | PSNR vs oracle dB | SSIM vs oracle | mosaic | mosaic GT | mosaic ratio |" in md
    names = {p.rsplit("/", 1)[-1] for p in (f["path"] for f in F.scale_figures(small, str(tmp_path)))}
    assert names == {"metrics_vs_scale_true.png", "metrics_vs_scale_f_3%.png"}

    def img(method, scale, key="_image"):
        return next(r[key] for r in small if r["lens_source"] == "true" and r["method"] == method
                    and r["scale"] == scale)

    figs = [F.crops_figure({"ground truth": img(S.GT, s), **{m: img(m, s) for m in ("nearest", "bilinear", "mipmap")}},
                           tmp_path / f"crops_x{s:g}.png", f"centre crops at scale {s:g}") for s in (4.0, 0.25)]
    figs.append(F.flicker_strip({"ground truth": img(S.GT, 0.25, "_frames"),
                                 **{m: img(m, 0.25, "_frames") for m in ("nearest", "bilinear")}},
                                tmp_path / "flicker_strip_x0.25.png"))
    for p in figs + [tmp_path / n for n in names]:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000


def test_best_per_scale_picks_the_lowest_worst_ratio(small):
    rows = tables.group(small, COR_KEYS, ["mosaic_ratio", "flicker_ratio"])
    best = tables.best_per_scale(rows)
    assert {(b["lens_source"], b["scale"]) for b in best} == {(s, x) for s in ("true", "f+3%") for x in (0.25, 4.0)}
    for b in best:
        assert b["method"] != S.GT and b["meets_goal"] == (b["worst"] <= 1.1)
        for a in rows:
            if (a["lens_source"], a["scale"]) == (b["lens_source"], b["scale"]) and a["method"] != S.GT:
                w = max(v for v in (a["mosaic_ratio"], a["flicker_ratio"]) if v is not None and np.isfinite(v))
                assert b["worst"] <= w + 1e-12


@pytest.mark.slow
def test_full_scale_sweep():
    """The issue's sweep: 6 scales x every method x 2 lenses x 2 scenes, true and recovered lenses.

    Writes the report (records, tables, figures) under out/metrics_sweep (about 18 min on the shared
    2-core machine).
    """
    import pathlib

    out = pathlib.Path(__file__).resolve().parents[1] / "out" / "metrics_sweep"
    cases = default_cases()   # 192^2 fisheye; true + paper + paper+manhattan lenses
    recs = S.run_scale_sweep(cases, S.SCALES, None, progress=True)
    write_report(recs, out, title="scale sweep")
    assert len([r for r in recs if r["error"]]) == 0
    rows = tables.group(recs, COR_KEYS, ["mosaic_ratio", "flicker_ratio"])
    best = tables.best_per_scale(rows)
    assert {b["scale"] for b in best if b["lens_source"] == "true"} == set(S.SCALES)
    # measured (true lens, 4 cases): nearest's mosaic ratio 5.1 at 4x, 10.2 at 8x; bilinear's <= 1.03
    agg = {(r["method"], r["scale"]): r for r in rows if r["lens_source"] == "true"}
    assert agg[("nearest", 4.0)]["mosaic_ratio"] > 3 and agg[("bilinear", 4.0)]["mosaic_ratio"] < 1.1
