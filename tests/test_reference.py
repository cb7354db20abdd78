"""solvers.reference: a lens refitted to published board corners with outliers rejected (issue 23,
item 4's second reference).  Synthetic views of a known lens, then the urban camera's published corners
when ../shared is present.  Every threshold has its measured value beside it."""
import numpy as np
import pytest

from core.lens import MODELS
from metrics import accuracy as acc
from solvers import opencv_baseline as ob
from solvers import reference as ref


def _views(lens, n=8, sigma=0.1, seed=3):
    out = ob.synthetic_checker_views(lens, n_views=n, sigma_px=sigma, seed=seed, max_theta_deg=85.0)
    return [ref.BoardView(k, o, p) for k, (o, p) in enumerate(out)]


def test_refit_recovers_the_lens_and_rejects_the_outliers():
    true = MODELS["ocamcalib"].preset((640, 480), 190.0, (322.0, 238.5), R=230.0)
    views = _views(true)
    rng = np.random.default_rng(0)
    bad = {(k, int(i)) for k in range(len(views)) for i in rng.choice(len(views[k].pixels), 2, replace=False)}
    for k, i in bad:
        views[k].pixels[i] += rng.choice([-1, 1], 2) * rng.uniform(3.0, 6.0, 2)   # 16 corners 4-8 px off
    start = MODELS["ocamcalib"].preset((640, 480), 190.0, (326.0, 235.0), R=238.0)   # 3.5 % and 5 px off
    fit = ref.fit_reference(views, start)
    rejected = {(k, int(i)) for k, m in enumerate(fit.inlier) for i in np.flatnonzero(~m)}
    assert bad <= rejected                                   # every planted outlier rejected
    assert len(rejected - bad) <= 0.01 * fit.n_corners       # measured: 0 good corners of 432 rejected
    # 0.1 px per axis: the 2-D residual's RMS is 0.141 px less the fitted parameters' share (measured 0.137)
    assert 0.12 < fit.rms_px < 0.15
    s = acc.published_score(true, fit.lens)
    assert s["mean_pub_px"] < 0.3 and s["centre_err_px"] < 0.25   # measured 0.19 px, 0.13 px (8 views)


def test_board_residuals_at_the_true_lens_are_the_noise():
    true = MODELS["equisolid"].preset((512, 512), 185.0)
    views = _views(true, n=4, sigma=0.2)
    r = ref.board_residuals(true, views)
    assert len(r) == 4 and all(0.2 < v < 0.33 for v in r)    # 0.2 px a axis: 0.28 px (measured 0.25-0.30)


def test_read_corners_and_bad_input(tmp_path):
    p = tmp_path / "c.csv"
    p.write_text("# view,corner,x,y,X,Y,Z\n0,0,11,21,0,0,0\n0,1,12,22,0,32.5,0\n1,0,5,6,0,0,0\n")
    v = ref.read_corners(p)
    assert [len(x.pixels) for x in v] == [2, 1]
    assert np.allclose(v[0].pixels[0], [10, 20]) and np.allclose(v[0].board[1], [0, 0.0325, 0])   # 1-based -> 0-based, mm -> m
    (tmp_path / "e.csv").write_text("# nothing\n")
    with pytest.raises(ref.UsageError):
        ref.read_corners(tmp_path / "e.csv")
    with pytest.raises(ref.UsageError):
        ref.fit_reference(v[:1], MODELS["equisolid"].preset((64, 64), 185.0))


def test_urban_published_corners(shared_real):
    from core.lens.formats import ocamcalib as F
    d = shared_real / "urban_back"
    if not (d / "imgBack_corners.csv").exists():
        pytest.skip("urban corners absent")
    pub = F.read(d / "calib_results_Fisheye2_toolboxdir.txt", fov_deg=180)
    views = ref.read_corners(d / "imgBack_corners.csv")
    # the published lens explains its own corners as SOURCES.md says (0.387 px over all 528; per view 0.14-0.64)
    per_view = ref.board_residuals(pub, views)
    assert abs(per_view[0] - 0.387) < 0.01 and abs(per_view[4] - 0.640) < 0.01 and abs(per_view[10] - 0.141) < 0.01
    fit = ref.fit_reference(views, pub)
    assert fit.rms_px <= 0.39                                 # measured 0.386, no corner rejected
    s = acc.published_score(pub, fit.lens)
    assert s["mean_pub_px"] < 0.2                             # the refit is the published lens within 0.10 px
