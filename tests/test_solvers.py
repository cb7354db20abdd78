"""Great-circle solvers on oracle curves: the ambiguity, the well-posed fit, the registry.

Measured numbers (this machine, seeds as written) sit next to each threshold.
"""
import json
import math

import numpy as np
import pytest

from core import lens
from core.errors import UsageError
from metrics.accuracy import ambiguity_valley, angular_error, approximation_floor, centre_error_px
from solvers import extract, registry
from solvers.curves import CurveSet
from solvers.fit import fit_curves
from solvers.floor import best_member
from solvers.opencv_baseline import synthetic_checker_views
from solvers.oracle import from_truth, line_image, synthetic_room

LENSES_185 = ["equidistant", "equisolid", "stereographic", "kannala_brandt", "ucm", "double_sphere",
              "paper_poly", "ocamcalib"]


def room(name, size=512, **kw):
    m = lens.preset(name, (size, size), 185.0)
    return m, synthetic_room(m, **kw)


# -- oracle -------------------------------------------------------------------

def test_synthetic_room_schema_and_geometry():
    m, t = room("equisolid")
    assert set(t) >= {"lens", "pose", "circle", "families", "lines"}
    assert 50 <= len(t["lines"]) < 84  # measured 59 of 84 wall lines visible at 512 px (61 at 1024 px)
    R = np.array(t["pose"]["R_world_from_cam"])
    c = np.array(t["pose"]["centre"])
    worst_plane, worst_gap = 0.0, 0.0
    for ln in t["lines"]:
        a, b = R.T @ (np.array(ln["p0"]) - c), R.T @ (np.array(ln["p1"]) - c)
        n = np.cross(a, b)
        n /= np.linalg.norm(n)
        for s in ln["segments"]:
            s = np.asarray(s)
            d, ok = m.unproject(s)
            assert ok.all()
            worst_plane = max(worst_plane, float(np.max(np.abs(d @ n))))
            worst_gap = max(worst_gap, float(np.max(np.hypot(*np.diff(s, axis=0).T))))
        fam_dir = np.array(t["families"][str(ln["family"])])
        assert abs(abs((np.array(ln["p1"]) - ln["p0"]) @ fam_dir) - np.linalg.norm(np.subtract(ln["p1"], ln["p0"]))) < 1e-12
    assert worst_plane < 1e-12  # measured 9.5e-15: every truth point lies on its line's great circle
    assert worst_gap <= 1.0     # measured 0.89 px


def test_line_image_splits_at_the_fov():
    m = lens.preset("equidistant", (256, 256), 185.0)
    # a line straight behind the camera: nothing visible
    assert line_image(m, np.eye(3), np.zeros(3), [-1, 0.5, -1], [1, 0.5, -1]) == []
    # a line crossing the rim: one segment ending at the rim
    segs = line_image(m, np.eye(3), np.zeros(3), [-1, 0.3, 2.0], [-1, 0.3, -2.0])
    assert len(segs) == 1
    d, _ = m.unproject(segs[0][-1:])
    assert abs(math.degrees(math.acos(d[0, 2])) - 92.5) < 1e-9  # last visible point on the rim (bisected)


def test_from_truth_noise_outliers_and_path(tmp_path):
    m, t = room("equidistant")
    clean = from_truth(t)
    assert len(clean) == len(t["lines"]) and set(clean.families.tolist()) == {0, 1, 2}
    assert clean.circle == pytest.approx(m.image_circle())
    noisy = from_truth(t, sigma_px=0.5, seed=3)
    diff = np.concatenate(noisy.curves) - np.concatenate(clean.curves)
    assert abs(diff.std() - 0.5) < 0.01  # measured 0.4977 over ~2 x 16k samples
    out = from_truth(t, outlier_frac=0.1, seed=1)
    assert len(out.meta["outliers"]) == round(0.1 * len(clean))
    moved = [np.max(np.hypot(*(out.curves[i] - clean.curves[i]).T)) for i in out.meta["outliers"]]
    assert min(moved) >= 5.0 - 1e-9 and max(moved) <= 20.0 + 1e-9
    p = tmp_path / "truth.json"
    p.write_text(json.dumps(t))
    again = from_truth(tmp_path)
    assert all(np.array_equal(a, b) for a, b in zip(again.curves, clean.curves))
    with pytest.raises(UsageError):
        from_truth(tmp_path / "missing.json")


# -- the ambiguity ------------------------------------------------------------

def test_valley_leaves_the_objective_unchanged_and_manhattan_breaks_it():
    m, t = room("equisolid")
    rec = ambiguity_valley(m, from_truth(t), [0.5, 1.0, 2.0])
    for r in rec:
        assert r["residual_rms_arcmin"] < 1e-9  # measured 1.4e-12 / 1.4e-12 / 1.3e-12 arcmin at a = 0.5, 1, 2
    assert rec[2]["error_mean_arcmin"] > 600  # measured 691.9 arcmin mean at a = 2
    assert rec[2]["theta45_deg"] == pytest.approx(63.435, abs=1e-3)
    assert rec[2]["rim_deg"] == pytest.approx(91.2506, abs=1e-3)
    assert rec[2]["orthogonality_max_arcmin"] > 1000  # measured 1356.8 arcmin: the constraint sees it
    # camera axis along a room axis: diag(a, a, 1) keeps the vanishing directions orthogonal
    _, t0 = room("equisolid", rotation_deg=(0, 0, 0))
    rec0 = ambiguity_valley(m, from_truth(t0), [0.5, 2.0])
    assert max(r["orthogonality_max_arcmin"] for r in rec0) < 1e-6  # measured 1.1e-12


# -- the solvers --------------------------------------------------------------

@pytest.mark.parametrize("name", LENSES_185)
def test_well_posed_noise_free_within_floor(name):
    """paper+manhattan, oracle, noise-free: within the poly5 floor + 0.05 arcmin."""
    m, t = room(name)
    floor = approximation_floor(m, *best_member(m, "paper_poly"))
    r = registry.solve("paper+manhattan", curves=from_truth(t))
    assert r.diagnostics["converged"], r.diagnostics["reason"]
    e = angular_error(m, r.lens)
    # measured mean - floor (arcmin): equidistant 0, equisolid 0.011, stereographic 0.021,
    # kannala_brandt 0.004, ucm 0.024, double_sphere 0.033, paper_poly 0, ocamcalib 0.031
    # (all points; keeping 100 points per curve double_sphere gives +0.083: it needs them)
    assert e["mean"] <= floor["mean"] + 0.05, (e["mean"], floor["mean"])


@pytest.mark.parametrize("name", ["equidistant", "equisolid", "stereographic"])
def test_well_posed_sigma_01_below_one_arcmin(name):
    """paper+manhattan, oracle sigma = 0.1 px, 1024 px: mean <= 1 arcmin over the whole disc."""
    m, t = room(name, size=1024)
    r = registry.solve("paper+manhattan", curves=from_truth(t, sigma_px=0.1, seed=0))
    e = angular_error(m, r.lens)
    assert e["mean"] <= 1.0  # measured 0.300 / 0.173 / 0.201 arcmin (equidistant / equisolid / stereographic)
    assert e["p95"] <= 3.0   # measured 0.389 / 0.318 / 0.325


def test_paper_exact_slides_down_the_valley():
    """The paper's own fit: it reaches a lower objective than the true lens yet misses it.

    Its error is recorded in the report table, not thresholded; asserted here
    is only what makes it a valley: objective <= the truth's, error >> floor.
    """
    m, t = room("equisolid")
    cs = from_truth(t)
    r = registry.solve("paper", curves=cs, max_points_per_curve=100)
    # measured residual 0.013 arcmin (truth 1.5e-12) while well-posed fits of the same curves leave
    # 0.10: the exact method buys its low residual by sliding along the valley
    assert r.diagnostics["residual_rms_arcmin"] < 0.05
    e = angular_error(m, r.lens)
    assert e["mean"] > 20  # measured 140.9 arcmin mean (poly5 floor 0.14)
    p = r.diagnostics["params"]
    assert set(p) >= {f"k{i}" for i in range(1, 6)} | {f"c{i}" for i in range(1, 6)}
    R = cs.circle[2]
    assert p["kt1"] == pytest.approx(p["k1"] * R) and p["ct2"] == pytest.approx(p["c2"] * 2 * math.pi)
    c = [p[f"c{i}"] for i in range(1, 6)]
    assert sum(ci * (2 * math.pi) ** i for i, ci in enumerate(c, 1)) == pytest.approx(2 * math.pi)  # eq. 11


def test_fitted_lens_is_the_model_that_was_optimised():
    m, t = room("stereographic")
    cs = from_truth(t, sigma_px=0.2, seed=4)
    for fam in ("paper_poly", "kannala_brandt", "double_sphere"):
        r = fit_curves(cs, fam, manhattan=True, refine_centre=fam != "paper_poly", max_points_per_curve=50)
        # the optimiser's own (unchecked) member, built from its final vector
        x = np.asarray(r.diagnostics["x"])[:len(r.lens.to_vector(1.0))]
        raw = lens.get_model(fam).from_vector(x, r.lens.image_size, r.lens.principal_point, r.diagnostics["circle"][2])
        assert not raw.checked and raw.params == pytest.approx(r.lens.params, rel=0, abs=0)
        px = np.concatenate(cs.curves)[::7]
        a, ok = r.lens.unproject(px)
        b, _ = raw.rays(px[:, 0], px[:, 1])
        assert np.max(np.abs(a[ok] - b[ok])) < 1e-12


def test_fov_pin_against_manhattan():
    """Noise-free the rim pin already breaks the exact valley; Manhattan does far better.

    (With noise the pin helps much less: see the report table.)
    """
    m, t = room("equisolid")
    cs = from_truth(t)
    err = {n: angular_error(m, registry.solve(n, curves=cs, max_points_per_curve=100).lens)["mean"]
           for n in ("paper", "paper+fov", "paper+manhattan")}
    # measured 140.9 / 2.10 / 0.159 arcmin
    assert err["paper"] > 20 * err["paper+fov"]
    assert err["paper+fov"] > 5 * err["paper+manhattan"]


def test_robust_option_against_outlier_curves():
    m, t = room("equidistant")
    cs = from_truth(t, sigma_px=0.1, outlier_frac=0.1, seed=2)
    plain = registry.solve("paper+manhattan", curves=cs, max_points_per_curve=150)
    rob = registry.solve("paper+manhattan", curves=cs, robust=True, max_points_per_curve=150)
    ep, er = angular_error(m, plain.lens)["mean"], angular_error(m, rob.lens)["mean"]
    assert er < 0.1 * ep  # measured 78.1 -> 0.79 arcmin (6 bent curves of 59)
    assert er < 1.5
    assert set(rob.diagnostics["rejected_curves"]) == set(cs.meta["outliers"])


def test_parametric_baseline_recovers_its_own_family_with_centre():
    m = lens.preset("equisolid", (512, 512), 185.0, principal_point=(258.3, 252.1))
    cs = from_truth(synthetic_room(m), sigma_px=0.1, seed=5)
    cs.circle = (255.5, 255.5, cs.circle[2])  # a circle centre 3.5 px off: the fit must move it
    r = registry.solve("equisolid", curves=cs)
    assert centre_error_px(m, r.lens) < 0.2   # measured 0.044 px (from 3.5 px off)
    # measured 1.03 arcmin raw, 0.65 after the best rotation: a centre shift is nearly a camera
    # rotation for great circles, so 0.044 px (0.9 arcmin at the axis) is what sigma leaves
    assert angular_error(m, r.lens)["mean"] < 2.0
    assert angular_error(m, r.lens, align_rotation=True)["mean"] < 1.0


# -- degenerate input ---------------------------------------------------------

def test_degenerate_inputs_raise_usage_errors():
    m, t = room("equidistant", size=256)
    cs = from_truth(t)
    with pytest.raises(UsageError, match="at least 3 curves"):
        registry.solve("paper", curves=cs.subset([0, 1]))
    cx, cy, R = cs.circle
    s = np.linspace(-0.9 * R, 0.9 * R, 50)
    radial = CurveSet([np.stack([cx + s * math.cos(a), cy + s * math.sin(a)], 1) for a in (0.1, 0.9, 2.0, 2.7)],
                      np.array([0, 1, 2, 0]), cs.image_size, cs.circle)
    with pytest.raises(UsageError, match="centre"):
        registry.solve("paper", curves=radial)
    # two orthogonal families are one plane's pair (a structure of their own); one family is not
    one = cs.subset(np.nonzero(cs.families == 0)[0])
    with pytest.raises(UsageError, match="2 line families"):
        registry.solve("paper+manhattan", curves=one)
    with pytest.raises(UsageError, match="unknown solver"):
        registry.solve("nope", curves=cs)
    with pytest.raises(UsageError, match="target-based"):
        registry.solve("opencv_checker", curves=cs)


# -- the registry ---------------------------------------------------------------

def test_every_registered_solver_runs():
    expected = {"paper", "paper+manhattan", "paper+manhattan+fov", "opencv_checker"}
    for b in ("equidistant", "equisolid", "stereographic", "orthographic", "kannala_brandt", "ucm", "double_sphere"):
        expected |= {b, f"{b}+manhattan"}
    assert expected <= set(registry.SOLVERS)
    m, t = room("equidistant", size=256)
    cs = from_truth(t, sigma_px=0.1, seed=0)
    views = synthetic_checker_views(m, 12, sigma_px=0.1, seed=0)
    for name, entry in registry.SOLVERS.items():
        assert entry.description
        if entry.input == "pipeline":  # auto: only through solvers.pipeline.calibrate (tests/test_selection.py)
            with pytest.raises(UsageError, match="pipeline"):
                registry.solve(name, curves=cs)
            continue
        if entry.input == "curves":
            r = registry.solve(name, curves=cs, max_points_per_curve=60, max_nfev=30)  # plumbing, not accuracy
        else:
            r = registry.solve(name, views=views, image_size=m.image_size)
        d = r.diagnostics
        for k in ("iterations", "time_s", "converged", "reason"):
            assert k in d, (name, k)
        assert r.lens is not None, (name, d["reason"])
        if entry.input == "curves":
            assert np.isfinite(d["residual_rms_arcmin"])


def test_image_input_goes_through_extraction(monkeypatch):
    """image= runs solvers.extract.extract_curves (replaced here by the oracle) and then the solver."""
    m, t = room("equidistant", size=256)
    seen = {}

    def fake(image, circle=None, **kw):
        seen.update(shape=image.shape, circle=circle, kw=kw)
        return from_truth(t)

    monkeypatch.setattr(extract, "extract_curves", fake)
    r = registry.solve("paper+manhattan", image=np.zeros((256, 256)), circle=(1.0, 2.0, 3.0),
                       extract_options={"seed": 3}, max_points_per_curve=40)
    assert seen == {"shape": (256, 256), "circle": (1.0, 2.0, 3.0), "kw": {"seed": 3}}
    assert r.diagnostics["converged"] and angular_error(m, r.lens)["mean"] < 1.0  # measured 0.0 (noise-free)


def test_opencv_checker_on_truth_corners():
    m = lens.preset("equidistant", (1024, 1024), 185.0)
    views = synthetic_checker_views(m, 20, sigma_px=0.1, seed=0)
    r = registry.solve("opencv_checker", views=views, image_size=m.image_size)
    assert r.diagnostics["converged"], r.diagnostics["reason"]
    e85 = angular_error(m, r.lens, max_field_deg=85.0)
    assert e85["mean"] < 5.0  # measured 2.5 arcmin below 85 deg (field notes: 3.0)
    assert r.diagnostics["reprojection_rms_px"] < 0.2  # measured 0.14 px for sigma 0.1 px


def test_registry_entries_carry_their_family():
    assert registry.family_of("paper+manhattan+fov") == "paper_poly"
    assert registry.family_of("kannala_brandt+manhattan") == "kannala_brandt"
    assert registry.family_of("opencv_checker") == "kannala_brandt"
    assert registry.family_of("auto") == "auto"   # the family the data choose (solvers.selection)
    assert all(e.family in lens.MODELS for e in registry.SOLVERS.values() if e.input != "pipeline")
    # the baselines are the models that declare a baseline line
    assert {e.family for n, e in registry.SOLVERS.items() if not n.startswith(("paper", "opencv", "auto"))} == \
        {n for n, c in lens.MODELS.items() if c.baseline}
    with pytest.raises(UsageError, match="unknown solver"):
        registry.family_of("fisheye9000")

