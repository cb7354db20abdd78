"""Automatic line extraction and family grouping, measured against exact line truth.

Accuracy is the angular distance of every extracted point's *true* ray to the
great circle of the truth line its curve lies on (arcmin).
"""

import cv2
import numpy as np
import pytest

from core import lens
from solvers.curves import CurveSet
from solvers.extract import draw_curves, extract_curves, group_families, lens_guess, merge_curves, split_curves
from tests.synth import match_truth, self_residual_arcmin, synth_room, truth_poles


def _purity(cs, truth_fam, line):
    out = []
    for f in range(cs.families.max() + 1):
        sel = cs.families == f
        if sel.any():
            out.append(np.bincount(truth_fam[line][sel]).max() / sel.sum())
    return np.array(out)


@pytest.fixture(scope="module")
def room384():
    m = lens.preset("equisolid", (384, 384), principal_point=(194.3, 188.9))
    s = synth_room(m, noise=2.0, line_px=2.0, seed=0)
    return m, s, extract_curves(s.image, seed=0)


def test_synthetic_room_accuracy(room384):
    m, s, cs = room384
    assert cs.meta["mode"] == "ridge"
    line, errs = match_truth(cs, m, s.poles)
    e = np.concatenate(errs)
    assert e.mean() < 2.0                       # measured 0.85 arcmin (1 px = 44 arcmin here)
    assert np.percentile(e, 95) < 6.0           # measured 2.93
    n_vis = sum(len(c) > 0 for c in s.curves)
    assert len(set(line.tolist())) >= 0.8 * n_vis   # measured 53 of 62 lines


def test_synthetic_room_families(room384):
    m, s, cs = room384
    line, _ = match_truth(cs, m, s.poles)
    big = np.bincount(cs.families[cs.families >= 0])
    assert len(big) >= 3 and np.sort(big)[-3:].min() >= 10     # measured 21, 19, 18 curves
    assert _purity(cs, s.families, line).min() >= 0.95         # measured 1.0 for every family


def test_grouping_of_truth_curves_with_the_true_lens():
    m = lens.preset("stereographic", (320, 320))
    s = synth_room(m, noise=0.0)
    keep = [i for i, c in enumerate(s.curves) if len(c) >= 30]
    cs = CurveSet([s.curves[i] for i in keep], None, m.image_size, m.image_circle())
    labels = group_families(cs, m, tol_deg=0.5)
    truth = s.families[keep]
    # exactly the three room directions, each found family one truth family, every curve labelled
    assert labels.max() + 1 == 3 and np.all(labels >= 0)        # measured 24, 19, 19 curves
    for f in range(3):
        assert len(set(truth[labels == f].tolist())) == 1
    assert len({int(truth[labels == f][0]) for f in range(3)}) == 3


def test_split_at_a_corner_and_merge_across_a_gap():
    m = lens.preset("equidistant", (400, 400))
    L = lens_guess(m.image_size, m.image_circle())
    # two 3D lines meeting at a right angle -> one polyline with a corner
    a = np.array([[-0.6, -0.3, 1.0], [0.2, -0.3, 1.0]])
    b = np.array([[0.2, -0.3, 1.0], [0.2, 0.5, 1.0]])
    t = np.linspace(0, 1, 200)[:, None]
    pa = m.project(a[0] * (1 - t) + a[1] * t)[0]
    pb = m.project(b[0] * (1 - t) + b[1] * t)[0]
    pieces = split_curves([np.concatenate([pa, pb[1:]])], L, tol_deg=0.1)
    assert len(pieces) == 2
    # one line with a hole of 6-7 px in the middle -> joined again; the corner pieces are not
    gap = np.linalg.norm(pa[100] - pa[114])
    assert 4 < gap < 10
    merged = merge_curves([pa[:100], pa[114:]], L, gap_px=10)
    assert len(merged) == 1 and len(merged[0]) == 186
    assert len(merge_curves(pieces, L, gap_px=10)) == 2


def test_closed_and_short_curves_are_dropped():
    img = np.zeros((256, 256), np.uint8)
    cv2.circle(img, (128, 128), 120, 200, -1, cv2.LINE_AA)
    cv2.circle(img, (128, 128), 40, 40, 2, cv2.LINE_AA)       # a closed curve: no straight line
    cv2.line(img, (60, 200), (68, 200), 40, 2, cv2.LINE_AA)    # 8 px: too short
    cs = extract_curves(img)
    assert len(cs) == 0


def test_lines_png(room384, tmp_path):
    m, s, cs = room384
    vis = draw_curves(s.image, cs)
    assert vis.shape == s.image.shape + (3,) and vis.dtype == np.uint8
    assert cv2.imwrite(str(tmp_path / "lines.png"), vis)


@pytest.mark.parametrize("name,min_curves,min_fams", [("ladybug/Ladybug1.jpg", 30, 3),
                                                      ("urban_back/imgBack1.jpg", 30, 3)])
def test_real_photographs(shared_real, name, min_curves, min_fams, tmp_path):
    """Real images: edges of the checkerboards and the room (looked at by eye in lines.png)."""
    p = shared_real / name
    if not p.exists():
        pytest.skip(f"{name} absent")
    img = cv2.imread(str(p))
    cs = extract_curves(img, seed=0)
    assert cs.meta["mode"] == "edge"
    counts = np.bincount(cs.families[cs.families >= 0])
    assert len(cs) >= min_curves               # measured 40 (ladybug), 45 (imgBack1)
    assert np.count_nonzero(counts >= 3) >= min_fams   # measured 4 and 4 families of >= 3 curves
    cv2.imwrite(str(tmp_path / "lines.png"), draw_curves(img, cs))


# -- renders ------------------------------------------------------------------------------------


def _render(scene, size, tmp, spp=16, **kw):
    render = pytest.importorskip("scenes.render")
    m = lens.preset("equisolid", (size, size))
    r = render.render_fisheye(scene, m, spp=spp, seed=0, out_dir=str(tmp / scene), use_cache=False, **kw)
    import json
    with open(r["truth.json"]) as fh:
        truth = json.load(fh)
    return cv2.imread(r["image.png"], cv2.IMREAD_UNCHANGED), truth


def _render_accuracy(img, truth):
    m = lens.from_dict(truth["lens"])
    cs = extract_curves(img, seed=0)
    poles, fam, vis = truth_poles(truth)
    line, errs = match_truth(cs, m, poles)
    return cs, np.concatenate(errs), line, fam, vis


def test_render_room_256(tmp_path):
    """Dense wide lines at 256 px: 'auto' takes their edges (stripe borders, straight lines
    too, but not the truth centre lines), so straightness is measured under the true lens."""

    img, truth = _render("room", 256, tmp_path)
    cs, e, line, fam, vis = _render_accuracy(img, truth)
    m = lens.from_dict(truth["lens"])
    r = np.concatenate(self_residual_arcmin(cs, m))
    assert r.mean() < 6.0                  # measured 4.0 arcmin (1 px = 65 arcmin here)
    assert np.percentile(r, 95) < 20.0     # measured 13.0
    assert len(cs) >= 50                   # measured 103 curves on 65 of the 86 lines
    assert _purity(cs, fam, line).min() >= 0.85    # measured 0.90, 0.95, 0.96


@pytest.mark.slow
def test_render_room_1024(tmp_path):
    """The issue's number: automatic extraction on a 1024^2 room render, mean <= 2 arcmin."""
    img, truth = _render("room", 1024, tmp_path, spp=16)
    cs, e, line, fam, vis = _render_accuracy(img, truth)
    assert e.mean() < 0.6                  # measured 0.23 arcmin (team goal 1; 1 px = 16 arcmin)
    assert np.percentile(e, 95) < 1.5      # measured 0.60 (team goal 3)
    assert len(set(line.tolist())) >= 76   # measured 81 of 86
    big = [f for f in range(cs.families.max() + 1) if np.sum(cs.families == f) >= 10]
    assert len(big) >= 3
    assert _purity(cs.subset(np.flatnonzero(np.isin(cs.families, big))), fam,
                   line[np.isin(cs.families, big)]).min() >= 0.9     # measured 1.0, 1.0, 1.0


@pytest.mark.parametrize("scene,min_curves,max_mean,max_p95", [
    ("corridor", 18, 3.0, 10.0),     # measured 26 curves, 1.2 / 4.3 arcmin (ridge)
    ("lines", 14, 5.0, 15.0),        # measured 21 curves, 2.0 / 7.3 arcmin (ridge; bars occlude)
    ("checker", 12, 4.0, 10.0),      # measured 18 curves, 2.1 / 5.1 arcmin (edge; tiny squares)
])
def test_render_scenes_256_straightness(tmp_path, scene, min_curves, max_mean, max_p95):
    """Every extracted curve must be straight under the true lens (arcmin; 1 px = 65 arcmin)."""

    img, truth = _render(scene, 256, tmp_path)
    cs = extract_curves(img, seed=0)
    r = np.concatenate(self_residual_arcmin(cs, lens.from_dict(truth["lens"])))
    assert len(cs) >= min_curves
    assert r.mean() < max_mean and np.percentile(r, 95) < max_p95
