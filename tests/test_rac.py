"""Optical centre by the radial alignment constraint, against the true principal point."""
import numpy as np
import pytest

from core import lens
from core.errors import UsageError
from core.geometry import euler_rotation
from core.lens import load_ocamcalib
from solvers.circle import circle_robust, to_grey
from solvers.rac import rac_centre, rac_linear


def _board(name, pp=(520.3, 505.1), size=(1024, 1024)):
    m = lens.preset(name, size, principal_point=pp)
    X, Y = np.meshgrid(np.arange(9) * 0.1, np.arange(6) * 0.1)
    B = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], 1)
    P = B @ euler_rotation("zxy", (10, -20, 30)).T + np.array([-0.4, -0.25, 0.6])
    px, ok = m.project(P)
    assert ok.all()
    return m, px, B


@pytest.mark.parametrize("name", ["equisolid", "equidistant", "stereographic"])
def test_exact_centre_from_exact_corners(name):
    m, px, B = _board(name)
    c, info = rac_centre(px, B, init=(511.5, 511.5), return_info=True)
    assert np.hypot(*np.subtract(c, m.principal_point)) < 1e-4   # measured < 1e-8 px
    assert info["rms_rad"] < 1e-8


@pytest.mark.parametrize("name", ["equisolid", "equidistant", "stereographic"])
def test_noisy_corners(name):
    m, px, B = _board(name)
    rng = np.random.default_rng(0)
    c, info = rac_centre(px + rng.normal(0, 0.1, px.shape), B, init=(511.5, 511.5), return_info=True)
    err = np.hypot(*np.subtract(c, m.principal_point))
    assert err < 0.6          # measured 0.27 (equisolid), 0.29 (equidistant), 0.37 px (stereographic)
    assert info["centre_std_px"] < 1.0


def test_linear_solution_is_the_pose_at_the_true_centre():
    m, px, B = _board("equidistant")
    mvec, resid = rac_linear(px, B[:, :2], m.principal_point)
    R = euler_rotation("zxy", (10, -20, 30))
    t = np.array([-0.4, -0.25, 0.6])
    expect = np.array([R[0, 0], R[0, 1], t[0], R[1, 0], R[1, 1], t[1]])
    expect /= np.linalg.norm(expect)
    assert resid < 1e-9
    assert min(np.linalg.norm(mvec - expect), np.linalg.norm(mvec + expect)) < 1e-9


def test_bad_input():
    m, px, B = _board("equidistant")
    with pytest.raises(UsageError):
        rac_centre(px[:5], B[:5])
    B3 = B.copy()
    B3[:, 2] = np.random.default_rng(1).uniform(0, 1, len(B3))    # not coplanar
    with pytest.raises(UsageError):
        rac_centre(px, B3)


def test_real_ladybug_corners_vs_ocamcalib(shared_real):
    """RAC on the Ladybug sample set's corners (several views) beside OCamCalib's centre."""

    d = shared_real / "ladybug"
    if not (d / "LadyBugPts_corners.csv").exists():
        pytest.skip("ladybug corners absent")
    # columns: view, corner, x_img_matlab, y_img_matlab, X, Y, Z (mm); MATLAB 1-based; x is the
    # column here (the other order gives a centre 170 px off and inconsistent views)
    a = np.loadtxt(d / "LadyBugPts_corners.csv", delimiter=",", comments="#")
    ims, bds = [], []
    for v in np.unique(a[:, 0]):
        r = a[a[:, 0] == v]
        ims.append(np.stack([r[:, 2] - 1, r[:, 3] - 1], 1))
        bds.append(r[:, 4:6])
    oc = load_ocamcalib(str(d / "calib_results_Ladybug_from_JarnoRalli.txt"))
    c, info = rac_centre(ims, bds, init=(511.5, 383.5), return_info=True)
    err = np.hypot(*np.subtract(c, oc.principal_point))
    # OCamCalib (affine model, its own estimate) says (505.48, 381.78); RAC over the 9 views gives
    # (501.70, 387.65): 7.0 px apart, estimated std of the RAC centre 1.0 px
    assert err < 10.0
    assert info["centre_std_px"] < 2.0


def test_rac_on_a_checker_render_beside_the_circle(tmp_path):
    """The rendered checker scene (boards of known geometry): RAC centre vs the circle centre."""
    import json

    import cv2

    render = pytest.importorskip("scenes.render")

    m = lens.preset("equisolid", (256, 256))
    r = render.render_fisheye("checker", m, spp=16, seed=0, out_dir=str(tmp_path / "c"), use_cache=False)
    truth = json.loads(open(r["truth.json"]).read())
    img = cv2.imread(r["image.png"], cv2.IMREAD_UNCHANGED)
    g = to_grey(img)
    rng = np.random.default_rng(0)
    ims, meas, bds = [], [], []
    for b in truth["boards"]:
        P = np.asarray(b["corners_world"], float)
        B = (P - np.asarray(b["centre"], float)) @ np.asarray(b["R_world_from_board"], float)
        px = np.array([[np.nan if v is None else v for v in p] for p in b["corners_px"]], float)
        ok = np.all(np.isfinite(px), axis=1)
        if ok.sum() < 6:
            continue
        ims.append(px[ok])
        bds.append(B[ok])
        # measured corners: cornerSubPix from seeds up to 1.5 px off the truth
        seed = (px[ok] + rng.uniform(-1.5, 1.5, (ok.sum(), 2))).astype(np.float32).reshape(-1, 1, 2)
        crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)
        meas.append(cv2.cornerSubPix(g, seed, (3, 3), (-1, -1), crit).reshape(-1, 2).astype(float))
    pp = np.asarray(m.principal_point)
    exact = rac_centre(ims, bds, init=(128.0, 126.0))
    assert np.hypot(*(np.asarray(exact) - pp)) < 0.01        # measured < 1e-6 px
    c = rac_centre(meas, bds, init=(128.0, 126.0))
    assert np.hypot(*(np.asarray(c) - pp)) < 5.0              # measured 2.28 px (corners off by 0.20 px)
    circ = circle_robust(img)
    assert np.hypot(circ[0] - pp[0], circ[1] - pp[1]) < 0.1  # measured 0.037 px: the rim beats RAC here


def test_world_coordinates_of_a_tilted_board():
    """Coplanar 3-D points in any plane (a board's world corners) are taken in their own plane."""
    m, px, B = _board("equisolid")
    W = B @ euler_rotation("zxy", (-20, 35, 10)).T + np.array([1.0, 2.0, 3.0])     # the board somewhere in a world
    c = rac_centre(px, W, init=(511.5, 511.5))
    assert np.hypot(*np.subtract(c, m.principal_point)) < 1e-4       # measured < 1e-8 px
