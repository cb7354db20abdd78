"""Structure constraints checked before they are used, the scale-free residual, the multi-start and
several images of one lens (issue 13).

Scenes are exact oracle curves (:mod:`tests.scenes_lines`, sigma 0.1 px, 384 px equisolid 185 deg
unless stated); errors are rotation-aligned mean / p95 arcmin over the whole disc.  Measured numbers
(this machine, seeds as written) sit next to each threshold.
"""
import math

import numpy as np
import pytest

from core import lens
from core.geometry import point_residuals, scatter, smallest_eigvec
from metrics.accuracy import angular_error
from solvers.curves import CurveSet
from solvers.fit import fit_curves, rim_arcs
from solvers.objective import Packed, choose_structures, pixel_scale
from solvers.oracle import from_truth, synthetic_room
from tests.scenes_lines import family_scene

SKEW = math.radians(76.9)


@pytest.fixture(scope="module")
def eqs():
    return lens.preset("equisolid", (384, 384), 185.0)


def _pairs(d):
    return sorted(tuple(sorted((a[1], b[1]))) for a, b in (c["pair"] for c in d["constraints"]))


def _err(m, r):
    return angular_error(m, r.lens, align_rotation=True)


# -- CurveSet groups -------------------------------------------------------------

def test_curveset_groups_round_trip_subset_and_concat(tmp_path):
    a = CurveSet([np.zeros((5, 2)), np.ones((6, 2)), np.full((7, 2), 2.0)], np.array([0, 1, -1]), (64, 48),
                 (30.0, 20.0, 25.0))
    b = CurveSet([np.ones((5, 2)), np.ones((5, 2))], np.array([0, 0]), (64, 48), (31.0, 20.0, 25.0))
    assert a.groups.tolist() == [0, 0, 0] and a.n_groups == 1
    c = CurveSet.concat([a, b])
    assert c.groups.tolist() == [0, 0, 0, 1, 1]
    assert c.families.tolist() == [0, 1, -1, 2, 2]          # b's family 0 is not a's family 0
    assert c.circle == a.circle and c.meta["circles"] == [list(a.circle), list(b.circle)]
    assert c.subset([4, 0]).groups.tolist() == [1, 0]
    p = tmp_path / "c.json"
    c.save(p)
    back = CurveSet.load(p)
    assert back.groups.tolist() == c.groups.tolist() and back.families.tolist() == c.families.tolist()
    old = c.to_dict()
    del old["groups"]                                       # files written before groups existed
    assert CurveSet.from_dict(old).groups.tolist() == [0] * 5
    with pytest.raises(ValueError, match="image size"):
        CurveSet.concat([a, CurveSet([np.zeros((5, 2))], None, (10, 10))])


# -- rim arcs ---------------------------------------------------------------------

@pytest.mark.parametrize("name", ["equidistant", "equisolid", "stereographic", "kannala_brandt", "ucm",
                                  "double_sphere", "paper_poly", "ocamcalib"])
def test_rim_arcs_are_rejected_and_no_line_is(name):
    m = lens.preset(name, (384, 384), 185.0)
    cs = from_truth(synthetic_room(m), sigma_px=0.3, seed=1)
    # no truth line but short pieces that end at the rim nearly tangent to it (measured: one piece of
    # 15 px for five of the lenses, none for the others; shorter than the extraction's 20 px minimum)
    flagged = [i for i, _ in rim_arcs(cs, cs.circle)]
    assert all(np.sum(np.hypot(*np.diff(cs.curves[i], axis=0).T)) < 20.0 for i in flagged)
    cx, cy, R = cs.circle
    rng = np.random.default_rng(0)
    arcs = []
    for a0, r, dc in ((0.3, 0.97 * R, (0, 0)), (2.5, 0.93 * R, (3.0, -2.0))):   # one about a centre 3.6 px off
        t = np.linspace(a0, a0 + 0.9, 200)
        arcs.append(np.stack([cx + dc[0] + r * np.cos(t), cy + dc[1] + r * np.sin(t)], 1)
                    + rng.normal(0, 0.3, (200, 2)))
    both = CurveSet(cs.curves + arcs, np.r_[cs.families, [0, 1]], cs.image_size, cs.circle)
    assert [i for i, _ in rim_arcs(both, both.circle)] == flagged + [len(cs), len(cs) + 1]
    r = fit_curves(both, "paper_poly", manhattan=True, max_points_per_curve=40, start_fovs_deg=())
    assert [x["curve"] for x in r.diagnostics["rejected_rim_curves"]] == flagged + [len(cs), len(cs) + 1]


# -- structures -----------------------------------------------------------------

def test_choose_structures_triple_atlanta_pair():
    sizes = np.array([10, 9, 8, 7, 6])
    g = np.zeros(5, int)
    tri = choose_structures([(0, 1), (0, 2), (1, 2)], sizes, g)
    assert len(tri) == 1 and tri[0].kind == "manhattan" and tri[0].pairs() == [(0, 1), (0, 2), (1, 2)]
    atl = choose_structures([(0, 1), (0, 2), (0, 3)], sizes, g)
    assert atl[0].kind == "atlanta" and atl[0].hub == 0 and len(atl[0].free) == 2
    two = choose_structures([(0, 1), (3, 4)], sizes, np.array([0, 0, 0, 1, 1]))
    assert [s.kind for s in two] == ["pair", "pair"] and [s.group for s in two] == [0, 1]


def test_skewed_third_family_is_not_forced_orthogonal(eqs):
    """x, y and a third direction 76.9 deg from x (orthogonal to y): an Atlanta world, not a room."""
    cs = family_scene(eqs, [(1, 0, 0), (0, 1, 0), (math.cos(SKEW), 0, math.sin(SKEW))])
    for fam, lim in (("paper_poly", 1.5), ("kannala_brandt", 1.0)):
        r = fit_curves(cs, fam, manhattan=True, max_points_per_curve=60)
        d = r.diagnostics
        assert _pairs(d) == [(0, 1), (1, 2)], d["structure_rounds"]     # the skewed pair (0, 2) is not used
        assert [s["kind"] for s in d["structures"]] == ["atlanta"]
        assert _err(eqs, r)["mean"] < lim      # measured 0.68 (paper_poly) / 0.28 (kannala_brandt) arcmin


def test_atlanta_world(eqs):
    """One vertical and three horizontals at 0, 40 and 75 deg: horizontals only orthogonal to the vertical."""
    dirs = [(0, 1, 0)] + [(math.cos(t), 0, math.sin(t)) for t in np.radians([0, 40, 75])]
    cs = family_scene(eqs, dirs)
    r = fit_curves(cs, "paper_poly", manhattan=True, max_points_per_curve=60)
    d = r.diagnostics
    assert _pairs(d) == [(0, 1), (0, 2), (0, 3)]
    assert d["structures"][0]["kind"] == "atlanta" and d["structures"][0]["hub"] == [0, 0]
    e = _err(eqs, r)
    assert e["mean"] < 1.0 and e["p95"] < 2.0   # measured 0.34 / 0.66 arcmin


def test_one_plane_pair_and_two_images_of_one_lens(eqs):
    """A single board plane gives one pair; two views of it (rotated camera) pin the lens better."""
    kw = dict(directions=[(1, 0, 0), (0, 1, 0)], plane=((0, 0, 1.2), (0, 0, 1)), offsets=(-3, -1.5, 1.5, 3))
    one = family_scene(eqs, rotation_deg=(10, 15, 5), **kw)
    r1 = fit_curves(one, "kannala_brandt", manhattan=True, max_points_per_curve=60)
    assert [s["kind"] for s in r1.diagnostics["structures"]] == ["pair"]
    assert _err(eqs, r1)["mean"] < 5.0          # measured 2.17 arcmin (paper_poly: 5.9, one angle pins little)
    two = CurveSet.concat([one, family_scene(eqs, rotation_deg=(-30, 40, 60), seed=1, **kw)])
    r2 = fit_curves(two, "paper_poly", manhattan=True, max_points_per_curve=60)
    d = r2.diagnostics
    assert d["n_groups"] == 2
    assert [(s["group"], s["kind"]) for s in d["structures"]] == [(0, "pair"), (1, "pair")]
    assert all(a[0] == b[0] for a, b in (c["pair"] for c in d["constraints"]))  # never across images
    assert _err(eqs, r2)["mean"] < 2.0          # measured 0.74 arcmin (paper_poly, from 5.9 with one image)


def test_split_family_is_merged(eqs):
    """One room direction labelled as two families: merged at the fitted lens, the room recovered."""
    cs = from_truth(synthetic_room(eqs), sigma_px=0.1, seed=0)
    fam = cs.families.copy()
    idx = np.flatnonzero(fam == 2)
    fam[idx[::2]] = 3
    split = CurveSet(cs.curves, fam, cs.image_size, cs.circle)
    r = fit_curves(split, "paper_poly", manhattan=True, max_points_per_curve=60)
    d = r.diagnostics
    assert [(m["into"][1], m["merged"][1]) for m in d["merged_families"]] in ([(2, 3)], [(3, 2)])
    assert d["merged_families"][0]["angle_deg"] < 0.1        # measured 0.01 deg
    assert [s["kind"] for s in d["structures"]] == ["manhattan"]
    assert _err(eqs, r)["mean"] < 1.0                        # measured 0.4 arcmin


# -- the scale-free residual -------------------------------------------------------

class _Scaled:
    """The true lens with every field angle multiplied by ``s`` (a common scaling)."""

    def __init__(self, m, s):
        self.m, self.s = m, s

    def rays(self, u, v):
        d, ok = self.m.unproject(np.stack([u, v], 1))
        th = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2]) * self.s
        ph = np.arctan2(d[:, 1], d[:, 0])
        return np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], 1), ok


def test_pixel_residual_does_not_reward_shrinking():
    """Near the axis a common scaling keeps lines straight: the radian residual falls with it, the
    pixel residual does not (the curves' parts within 15 deg of the axis, where the scaling is a
    near-symmetry; farther out it bends the lines and both rise)."""
    m = lens.preset("equidistant", (1024, 1024), 185.0)
    cs = from_truth(synthetic_room(m), sigma_px=0.3, seed=2)
    inner = []
    for c in cs.curves:   # the parts of the curves within 15 deg of the axis
        d, _ = m.unproject(c)
        keep = np.degrees(np.arccos(np.clip(d[:, 2], -1, 1))) < 15
        if keep.sum() >= 20:
            inner.append(c[keep])
    assert len(inner) >= 6                                  # measured 9 pieces
    pk = Packed.from_curves(CurveSet(inner, None, cs.image_size, cs.circle))
    rms = {}
    for s in (1.0, 0.5):
        sm = _Scaled(m, s)
        rays, _ = sm.rays(pk.u, pk.v)
        poles = smallest_eigvec(scatter(rays, pk.idx, pk.n_curves))
        res = point_residuals(rays, poles, pk.idx)
        rms[s] = (np.sqrt(np.mean(res ** 2)), np.sqrt(np.mean((res / pixel_scale(sm, pk, rays, poles)[pk.idx]) ** 2)))
    assert rms[0.5][0] < 0.6 * rms[1.0][0]                  # radians: halves with the field (measured 0.52x)
    assert rms[0.5][1] > 0.95 * rms[1.0][1]                 # pixels: not lower (measured 1.04x)
    assert rms[1.0][1] == pytest.approx(0.3, rel=0.25)      # and it is the pixel noise (measured 0.29 px)


def test_pinned_scale_fit_residual():
    """paper_poly with theta(R) pinned at s x 92.5 deg: the radian residual rewards s = 0.25 over 0.5,
    the pixel residual does not (measured 13.5 -> 8.4 arcmin; 1.09 -> 1.34 px; 0.098 px at s = 1)."""
    m = lens.preset("equisolid", (512, 512), 185.0)
    cs = from_truth(synthetic_room(m), sigma_px=0.1, seed=0)
    out = {}
    for s in (1.0, 0.5, 0.25):
        for res in ("angle", "pixel"):
            d = fit_curves(cs, "paper_poly", fov_deg=185.0 * s, fov_weight=100.0, nominal_fov_deg=185.0 * s,
                           residual=res, start_fovs_deg=(), max_points_per_curve=60).diagnostics
            out[s, res] = d["residual_rms_arcmin"] if res == "angle" else d["residual_rms_px"]
    assert out[0.25, "angle"] < out[0.5, "angle"]
    assert out[0.25, "pixel"] > out[0.5, "pixel"] > 5 * out[1.0, "pixel"]


# -- multi-start --------------------------------------------------------------------

def test_multistart_reports_every_start(eqs):
    cs = from_truth(synthetic_room(eqs), sigma_px=0.1, seed=0)
    d = fit_curves(cs, "kannala_brandt", manhattan=True, max_points_per_curve=40).diagnostics
    assert [s["start_fov_deg"] for s in d["multistart"]] == [185.0, 150.0, 220.0]
    assert sum(s["kept"] for s in d["multistart"]) == 1
    assert d["multistart_cost_spread"] >= 0.0
    one = fit_curves(cs, "kannala_brandt", manhattan=True, max_points_per_curve=40, start_fovs_deg=()).diagnostics
    assert len(one["multistart"]) == 1


def test_the_false_pair_is_refused_and_the_release_test_finds_none_left(tmp_path):
    """The board scene at tilt3 (exact curves of its render's truth, 192 px): the room's x axis and the
    board's columns are 93.0 deg apart.  With the directions' standard errors by first-order propagation
    (issue 26 item 1; they were 1.5-4.5x too large and let 3 sigma cover the 3 deg) the structure test
    refuses the pair at the first fitted lens (88.4 deg, tolerance 1.5) and the fit ends without it:
    measured 1.64 arcmin from the truth (with the pair enforced it was 54.5, released 2.60).  The release
    test then finds every enforced pair orthogonal, and the pipeline names no contradicted pair."""
    pytest.importorskip("mitsuba")
    from scenes import render as R
    from scenes.plugin import register
    from solvers import registry
    from solvers.observability import lens_disagreement
    from solvers.pipeline import calibrate

    register()
    m = lens.preset("equisolid", (192, 192), 185.0)
    res = R.render_fisheye("target", m, pose="tilt3", spp=1, seed=0, cache_dir=str(tmp_path))
    cs = from_truth(res["truth.json"], sigma_px=0.1, seed=0)
    # the room's axes x, y, z (truth families 0-2) and the board's rows and columns (3, 4)
    assert set(cs.families.tolist()) == {0, 1, 2, 3, 4}
    kw = {"curves": cs, "nominal_fov_deg": 185.0, "max_points_per_curve": 60}
    off = registry.solve("equisolid+manhattan", **kw)
    on = registry.solve("equisolid+manhattan", release_test=True, **kw)
    assert "release_tests" not in off.diagnostics
    assert _pairs(off.diagnostics) == _pairs(on.diagnostics) and (0, 4) not in _pairs(on.diagnostics)
    assert [[0, 0], [0, 4]] in on.diagnostics["dropped_constraints"]
    assert on.lens.to_dict() == off.lens.to_dict()  # the test reports; the fit is unchanged
    tests = on.diagnostics["release_tests"]
    assert tests and not any(t["contradicted"] for t in tests)
    assert all(t["angle_deg"] > 89.0 for t in tests)
    assert _err(m, off)["mean"] < 2.5  # measured 1.64 arcmin
    cal = calibrate(curves=cs, solver="equisolid+manhattan", circle=None, max_points_per_curve=60)
    assert "contradicted_pair" not in cal.observability
    assert not any("held orthogonal, but released" in f for f in cal.flags)
    assert cal.observability["uncertainty_px_2sigma"] >= lens_disagreement(m, cal.lens)


def test_a_contradicted_pair_counts_in_the_uncertainty_and_flags():
    """judge: a contradicted pair whose release moves the lens 1.6 px is a second estimate (2-sigma
    sqrt 2 x 1.6 = 2.26 px > 2) and flags a result that is otherwise well determined; without it, not."""
    from solvers.observability import MAX_SIGMA2_PX, judge

    base = {"sigma_px_mean": 0.1, "valley_px_2sigma": 0.2, "a_range": (0.99, 1.01), "rim_theta_deg": 92.0}
    assert judge(dict(base), "auto", None, None) == []
    obs = dict(base, contradicted_pair={"pair": [[0, 0], [0, 4]], "angle_deg": 87.1, "tol_deg": 1.7,
                                        "released_px": 1.6, "n_contradicted": 1})
    flags = judge(obs, "auto", None, None)
    assert obs["uncertainty_px_2sigma"] == pytest.approx(math.sqrt(0.2 ** 2 + 0.2 ** 2 + 2 * 1.6 ** 2))
    assert obs["uncertainty_px_2sigma"] > MAX_SIGMA2_PX
    assert len(flags) == 1 and "families 0 and 4 of photo 1" in flags[0] and "87.10 deg" in flags[0]
