"""Issue 22's shortcuts give the answer of the long way: the coarse stage, the forked candidates, the valley's
ends by Brent's method (speed itself is measured in benchmarks/bench_calibrate.py, never here)."""
import json
import math

import numpy as np
import pytest

from core import lens
from core.errors import UsageError
from core.geometry import cross
from solvers import observability, pipeline, registry
from solvers.curves import CurveSet
from solvers.fit import fit_curves
from solvers.observability import _crossing, lens_disagreement
from solvers.oracle import from_truth, synthetic_room


def _fail_on_three(k):
    if k == 3:
        raise UsageError("three")
    return k * k


def test_parallel_map_keeps_the_order_and_returns_usage_errors_as_values():
    for jobs in (1, 2):
        got = pipeline.parallel_map(_fail_on_three, list(range(6)), jobs)
        assert [ok for ok, _ in got] == [True, True, True, False, True, True]
        assert [v for ok, v in got if ok] == [0, 1, 4, 16, 25]
        assert str(got[3][1]) == "three"


def test_auto_on_two_photos_gives_the_same_answer_on_one_process_and_on_two():
    m = lens.preset("equisolid", (256, 256), 185.0)
    sets = [from_truth(synthetic_room(m, rotation_deg=r), sigma_px=0.1, seed=k)
            for k, r in enumerate([(17.0, -23.0, 11.0), (-9.0, 31.0, -4.0)])]
    cs = CurveSet.concat(sets)
    a, b = (pipeline.calibrate(curves=cs, solver="auto", max_points_per_curve=60, jobs=j) for j in (1, 2))
    strip = lambda d: json.dumps({k: v for k, v in d.items() if k != "time_s"}, sort_keys=True, default=str)
    assert [strip(r) for r in a.diagnostics["selection"]["candidates"]] == \
        [strip(r) for r in b.diagnostics["selection"]["candidates"]]
    assert a.lens.to_dict() == b.lens.to_dict() and a.flags == b.flags
    assert any(r.get("heldout_folds") for r in a.diagnostics["selection"]["candidates"])  # the folds ran too


@pytest.mark.parametrize("family", ["equisolid", "kannala_brandt", "paper_poly"])
def test_the_coarse_stage_reaches_the_lens_of_every_point(family):
    m = lens.preset("equisolid", (512, 512), 185.0)
    cs = from_truth(synthetic_room(m), sigma_px=0.1, seed=0)
    fine = fit_curves(cs, family, manhattan=True, coarse_points=None)
    coarse = fit_curves(cs, family, manhattan=True)  # the default: 24 points per curve until the last solve
    n = fine.diagnostics["n_points"]
    assert coarse.diagnostics["n_points"] == n > 24 * fine.diagnostics["n_curves"] / 0.7  # the subsample was used
    # the same structures and the same minimum (measured: cost within 1e-14 relative, lens within 4e-9 px;
    # the bounds leave the optimiser's tolerance room)
    assert coarse.diagnostics["structures"] == fine.diagnostics["structures"]
    assert abs(coarse.diagnostics["cost"] - fine.diagnostics["cost"]) <= 1e-6 * fine.diagnostics["cost"]
    assert lens_disagreement(fine.lens, coarse.lens) < 1e-3


def test_the_valley_end_by_brent_is_the_bisection_end():
    f = lambda t: math.expm1(3.0 * t) - 0.2  # increasing, crossing at log(1.2) / 3
    root = math.log(1.2) / 3.0
    lo, hi = 0.0, 0.1
    for _ in range(12):  # the 12 bisections it replaces
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) <= 0 else (lo, mid)
    got = _crossing(f, 0.0, 0.1)
    assert abs(got - root) <= 0.1 * 2.0 ** -12 and abs(got - lo) <= 0.1 * 2.0 ** -11
    got = _crossing(lambda t: f(-t), 0.0, -0.1)  # towards smaller a
    assert abs(got + root) <= 0.1 * 2.0 ** -12


def test_cross_is_numpys_cross_bit_for_bit():
    rng = np.random.default_rng(0)
    for sa, sb in [((50, 3), (50, 3)), ((50, 3), (1, 3)), ((7, 1, 3), (7, 2, 3)), ((3,), (3,)), ((4, 3), (3,))]:
        a, b = rng.normal(size=sa), rng.normal(size=sb)
        assert np.array_equal(cross(a, b), np.cross(a, b))
    a, b = rng.normal(size=(9, 3, 5)), rng.normal(size=(9, 3, 1))  # along axis 1, a trailing tangent axis
    want = np.moveaxis(np.cross(np.moveaxis(a, 1, -1), np.moveaxis(b, 1, -1)), -1, 1)
    assert np.array_equal(cross(a, b, axis=1), want) and np.array_equal(cross(b, a, axis=1), -want)


@pytest.mark.parametrize("rotation", [(0.0, 0.0, 0.0), (17.0, -23.0, 11.0)])
def test_the_structures_own_valley_is_the_probe_without_family_and_prior(rotation):
    """One probe gives both views (it once ran twice): the structure's openness equals that of the probe
    without a family and a prior, and the family's probe is unchanged.  On a grid of a within 8 %: seen
    along its axes the structure alone reaches the grid's edge (measured a in [0.86, 1.46] on the full grid)
    while the one-parameter family closes the valley; rotated, the structure closes it too."""
    m = lens.preset("equisolid", (256, 256), 185.0)
    cs = from_truth(synthetic_room(m, rotation_deg=rotation), sigma_px=0.1, seed=0)
    r = registry.solve("equisolid+manhattan", curves=cs, max_points_per_curve=60)
    grid = np.geomspace(0.92, 1.0 / 0.92, 9)
    kw = {"family": "equisolid", "prior": (92.5, 1.0), "a_values": grid}
    both = observability.valley_probe(r.lens, cs, r.diagnostics, structure=True, **kw)
    alone = observability.valley_probe(r.lens, cs, r.diagnostics, a_values=grid)
    assert both.pop("structure_valley_open") == alone["a_range_open"] == (rotation == (0.0, 0.0, 0.0))
    assert both == observability.valley_probe(r.lens, cs, r.diagnostics, **kw)
    assert not both["a_range_open"]


def test_the_last_structure_round_chooses_for_the_families_as_they_are(monkeypatch):
    """A merge in the last round left the structures of families that no longer exist (all eleven urban
    photos as one group: KeyError in the diagnostics); the last round now always chooses and fits."""
    from solvers import fit as F
    seen = []
    orig = F._merge_coinciding

    def merge(f, v, labels, rnd, log):
        seen.append(rnd)
        return orig(f, v, labels, rnd, log)

    monkeypatch.setattr(F, "_merge_coinciding", merge)
    m = lens.preset("equisolid", (384, 384), 185.0)
    cs = from_truth(synthetic_room(m), sigma_px=0.1, seed=0)
    for rounds in (1, 2):
        seen.clear()
        res = F.fit_curves(cs, "equisolid", manhattan=True, max_structure_rounds=rounds, max_points_per_curve=40)
        assert all(r < rounds for r in seen) and (rounds == 1 or seen)  # checked before, never in the last
        labels = {tuple(p) for c in res.diagnostics["constraints"] for p in c["pair"]}
        fams = {tuple(f) for st in res.diagnostics["structures"] for f in [st["hub"], *st["partners"]]}
        assert labels and labels <= fams
