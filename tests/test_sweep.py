"""The scale sweep: records, failures recorded, outputs and figures; the full sweep (slow)."""
import json
import math

import numpy as np
import pytest

from core import lens as L
from harness.runner import sweep as S
from metrics import figures as F

LENS = L.preset("equisolid", image_size=(96, 96))
ZONE = S.ProceduralScene("zoneplate", k=8).posed()

KEYS = {"case", "lens_source", "method", "scale", "width", "height", "psnr", "ssim", "mosaic", "mosaic_gt",
        "mosaic_ratio", "flicker", "flicker_gt_change", "flicker_ratio", "pan_flicker_ratio", "seconds", "error"}


@pytest.fixture(scope="module")
def small():
    case = S.analytic_case("zone", LENS, ZONE, n_frames=4, step_px=0.2, pan_frames=3, pan_step_px=0.05,
                           recovered={"f+3%": LENS.with_params(f=LENS.params["f"] * 1.03)})
    recs = S.run_scale_sweep([case], (0.25, 4), ("nearest", "bilinear", "mipmap"), progress=False,
                             keep_images=True)
    return recs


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


def test_calibration_error_is_told_apart_from_resampling_error(small):
    """A 3 % focal error costs PSNR, but not mosaic: the resampling artefact stays the method's."""
    by = {(r["lens_source"], r["method"], r["scale"]): r for r in small}
    for m in ("nearest", "bilinear"):
        t, w = by[("true", m, 4.0)], by[("f+3%", m, 4.0)]
        assert w["psnr"] < t["psnr"] - 1.0          # measured: nearest 20.9 -> 13.3, bilinear 26.5 -> 14.1 dB
        assert abs(w["mosaic_ratio"] - t["mosaic_ratio"]) < 0.1 * t["mosaic_ratio"]


def test_a_failing_case_is_recorded_and_the_sweep_goes_on():
    def broken(view):
        raise RuntimeError("renderer exploded")

    bad = S.SweepCase("bad", LENS, np.zeros((96, 96)), broken)
    good = S.analytic_case("zone", LENS, ZONE, n_frames=0)
    recs = S.run_scale_sweep([bad, good], (1,), ("bilinear", "no_such_method"), progress=False)
    errs = {(r["case"], r["method"]): r["error"] for r in recs}
    assert "renderer exploded" in errs[("bad", S.GT)]
    assert errs[("zone", "bilinear")] is None
    assert "no_such_method" in errs[("zone", "no_such_method")]
    ok = next(r for r in recs if r["case"] == "zone" and r["method"] == "bilinear")
    assert ok["psnr"] > 25                             # measured 27.2 dB


def test_outputs_and_figures(small, tmp_path):
    S.write_records(small, tmp_path)
    data = json.loads((tmp_path / "records.json").read_text())
    assert len(data) == len(small) and not any(k.startswith("_") for r in data for k in r)
    table = (tmp_path / "table.md").read_text()
    assert "| nearest | 4 |" in table and "Best method per scale" in table
    assert (tmp_path / "records.csv").read_text().count("\n") == len(small) + 1
    paths = F.write_sweep_figures(small, tmp_path / "fig")
    names = {p.name for p in paths}
    assert {"metric_psnr.png", "metric_mosaic.png", "metric_flicker_ratio.png", "crops_x4.png",
            "crops_x0.25.png", "flicker_strip_x0.25.png"} <= names
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000


def test_best_per_scale_picks_the_lowest_worst_ratio(small):
    best = S.best_per_scale(small)
    assert set(best) == {0.25, 4.0}
    agg = S.aggregate(small)
    for s, b in best.items():
        for (m, s2), a in agg.items():
            if s2 == s and m != S.GT:
                w = max(v for v in (a["mosaic_ratio"], a["flicker_ratio"]) if math.isfinite(v))
                assert b["worst"] <= w + 1e-12


@pytest.mark.slow
def test_full_scale_sweep():
    """The issue's sweep: 6 scales x every method x 2 lenses x 2 scenes, true and recovered lenses.

    Writes records, table and figures under out/metrics_sweep (about 18 min on the shared 2-core machine).
    """
    import pathlib

    out = pathlib.Path(__file__).resolve().parents[1] / "out" / "metrics_sweep"
    cases = S.default_cases()   # 192^2 fisheye; true + paper + paper+manhattan lenses
    fig_case = "equidistant/checker"

    def keep(case, src, method, scale):
        return case == fig_case and src == "true" and scale in (0.25, 4.0) and method in (
            S.GT, "nearest", "bilinear", "mipmap")

    recs = S.run_scale_sweep(cases, S.SCALES, None, out, progress=True, keep_images=keep)
    F.write_sweep_figures(recs, out / "figures", case=fig_case)
    assert len([r for r in recs if r["error"]]) == 0
    best = S.best_per_scale(recs)
    assert set(best) == set(S.SCALES)
    # measured (true lens, 4 cases): nearest's mosaic ratio 5.1 at 4x, 10.2 at 8x; bilinear's <= 1.03
    agg = S.aggregate(recs)
    assert agg[("nearest", 4.0)]["mosaic_ratio"] > 3 and agg[("bilinear", 4.0)]["mosaic_ratio"] < 1.1
