"""The lens zoo against its own inverse, closed forms, OpenCV and OCamCalib."""
import json
import math
import os

import cv2
import numpy as np
import pytest

from core import lens
from core.lens import LensSpecError
from scenes import llvm

from .conftest import DATA

SIZE = (640, 480)


def zoo():
    """Every preset (185 deg, 180 for orthographic) plus harder variants."""
    out = {}
    for name in lens.MODELS:
        fov = 180.0 if name == "orthographic" else 185.0
        out[name] = lens.preset(name, SIZE, fov, principal_point=(322.25, 236.75))
    out["kannala_brandt_fxfy"] = lens.KannalaBrandt(SIZE, (318.0, 241.0), 190.0,
                                                    fx=150.0, fy=153.0, k1=-0.03, k2=0.004, k3=-0.0004, k4=0.00002)
    out["paper_poly_asym"] = lens.PaperPoly(SIZE, (320.3, 239.1), 185.0,
                                            k1=1 / 145, k2=2e-6, k3=3e-8, k4=-1e-11, k5=1e-14,
                                            c1=1.02, c2=-0.004, c3=0.0003, c4=-0.00001)
    out["ucm_xi_gt1"] = lens.UnifiedCamera(SIZE, (319.5, 239.5), 200.0, fx=330.0, fy=332.0, xi=1.6)
    out["double_sphere_fxfy"] = lens.DoubleSphere(SIZE, (319.5, 239.5), 195.0, fx=120.0, fy=121.0, xi=-0.15, alpha=0.58)
    out["ocam_affine"] = lens.OCamCalib(SIZE, (321.0, 238.0), 185.0,
                                        ss=[-150.0, 0.0, 1.2e-3, -1e-7], c=0.9989, d=-0.042, e=0.045)
    return out


ZOO = zoo()


def cap_rays(theta_max, n=20000, seed=0):
    """Rays uniformly over the cap theta <= theta_max, plus the axis and the rim."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(math.cos(theta_max), 1.0, n)
    phi = rng.uniform(0, 2 * math.pi, n)
    s = np.sqrt(1 - z * z)
    d = np.stack([s * np.cos(phi), s * np.sin(phi), z], 1)
    ph = np.linspace(0, 2 * math.pi, 73)
    rim = np.stack([math.sin(theta_max) * np.cos(ph), math.sin(theta_max) * np.sin(ph), np.full_like(ph, math.cos(theta_max))], 1)
    return np.concatenate([d, [[0.0, 0.0, 1.0]], rim])


def angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))


@pytest.mark.parametrize("key", list(ZOO))
def test_round_trip_over_full_fov(key):
    m = ZOO[key]
    d = cap_rays(m.theta_max)
    px, ok = m.project(d)
    assert ok.all(), f"{key}: {np.count_nonzero(~ok)} rays inside the FOV not projected"
    d2, ok2 = m.unproject(px)
    assert ok2.all()
    ang = angle(d, d2)
    tol = np.full(len(d), 1e-12)
    if m.name == "orthographic":
        # r = f sin(theta) has dr/dtheta -> 0 at 90 deg: a pixel rounded to
        # float64 only fixes theta to ~sqrt(2 eps) there.  Exact to 1e-12 rad
        # up to 89.9 deg; the last 0.1 deg is held to the conditioning bound.
        theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
        tol[theta > math.radians(89.9)] = 1e-7
    assert np.all(ang < tol), f"{key}: unproject(project(d)) error {ang.max():.3g} rad"
    px2, ok3 = m.project(d2)
    assert ok3.all()
    err = np.abs(px2 - px).max()
    assert err < 1e-9, f"{key}: project(unproject(p)) error {err:.3g} px"


@pytest.mark.parametrize("key", list(ZOO))
def test_outside_fov_is_invalid(key):
    m = ZOO[key]
    t = m.theta_max + math.radians(1.0)
    d = np.array([[math.sin(t), 0.0, math.cos(t)], [0.0, -math.sin(t), math.cos(t)]])
    px, ok = m.project(d)
    assert not ok.any() and np.isnan(px).all()
    # a pixel beyond the image circle does not unproject
    cx, cy, R = m.image_circle()
    ray, ok = m.unproject([[cx + 1.05 * R, cy]])
    assert not ok[0] and np.isnan(ray).all()


@pytest.mark.parametrize("name,formula", [
    ("equidistant", lambda f, t: f * t),
    ("equisolid", lambda f, t: 2 * f * math.sin(t / 2)),
    ("stereographic", lambda f, t: 2 * f * math.tan(t / 2)),
    ("orthographic", lambda f, t: f * math.sin(t)),
])
def test_classical_closed_forms(name, formula):
    f = 173.0
    m = lens.get_model(name)((800, 800), (400.0, 390.0), 180.0 if name == "orthographic" else 185.0, {"f": f})
    for deg in (0.0, 10.0, 30.0, 45.0, 60.0, 89.0, 90.0, 92.5):
        if math.radians(deg) > m.theta_max + 1e-12:
            continue
        t = math.radians(deg)
        for phi in (0.0, 1.0, 2.5, -2.0):
            d = np.array([[math.sin(t) * math.cos(phi), math.sin(t) * math.sin(phi), math.cos(t)]])
            px, ok = m.project(d)
            r = formula(f, t)
            exp = [400.0 + r * math.cos(phi), 390.0 + r * math.sin(phi)]
            assert ok[0]
            np.testing.assert_allclose(px[0], exp, atol=1e-10)


def test_kannala_brandt_zero_is_equidistant():
    eq = lens.Equidistant(SIZE, (320.0, 240.0), 185.0, f=150.0)
    kb = lens.KannalaBrandt(SIZE, (320.0, 240.0), 185.0, fx=150.0, fy=150.0)
    d = cap_rays(eq.theta_max)
    np.testing.assert_allclose(kb.project(d)[0], eq.project(d)[0], atol=1e-10)
    p = eq.project(d)[0]
    assert angle(kb.unproject(p)[0], eq.unproject(p)[0]).max() < 1e-13


def test_paper_poly_linear_is_equidistant():
    f = 150.0
    eq = lens.Equidistant(SIZE, (320.0, 240.0), 185.0, f=f)
    pp = lens.PaperPoly(SIZE, (320.0, 240.0), 185.0, k1=1 / f, c1=1.0)
    assert pp.c5 == 0.0
    d = cap_rays(eq.theta_max)
    np.testing.assert_allclose(pp.project(d)[0], eq.project(d)[0], atol=1e-9)
    p = eq.project(d)[0]
    assert angle(pp.unproject(p)[0], eq.unproject(p)[0]).max() < 1e-13


def test_paper_poly_c5_periodicity():
    m = ZOO["paper_poly_asym"]
    cc = m.c_coeffs
    val = sum(c * (2 * math.pi) ** i for i, c in enumerate(cc))
    assert abs(val - 2 * math.pi) < 1e-12


def test_kannala_brandt_matches_cv2_fisheye_below_90():
    m = ZOO["kannala_brandt_fxfy"]
    rng = np.random.default_rng(1)
    t = rng.uniform(0, math.radians(89.0), 2000)
    ph = rng.uniform(0, 2 * math.pi, 2000)
    d = np.stack([np.sin(t) * np.cos(ph), np.sin(t) * np.sin(ph), np.cos(t)], 1)
    K = np.array([[m.fx, 0, m.principal_point[0]], [0, m.fy, m.principal_point[1]], [0, 0, 1.0]])
    D = np.array([m.k1, m.k2, m.k3, m.k4])
    cvp, _ = cv2.fisheye.projectPoints(d.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D)
    ours, ok = m.project(d)
    assert ok.all()
    err = np.abs(cvp.reshape(-1, 2) - ours).max()
    assert err < 1e-6, f"differs from cv2.fisheye.projectPoints by {err:.3g} px"


def test_ucm_xi1_is_stereographic():
    f = 120.0
    st = lens.Stereographic(SIZE, (320.0, 240.0), 185.0, f=f)
    u = lens.UnifiedCamera(SIZE, (320.0, 240.0), 185.0, fx=2 * f, fy=2 * f, xi=1.0)
    d = cap_rays(st.theta_max)
    np.testing.assert_allclose(u.project(d)[0], st.project(d)[0], atol=1e-9)


def test_double_sphere_xi0_is_ucm():
    # with xi = 0 the double sphere is UCM with xi_ucm = alpha / (1 - alpha), f_ucm = f / (1 - alpha)
    a, f = 0.4, 200.0
    ds = lens.DoubleSphere(SIZE, (320.0, 240.0), 170.0, fx=f, fy=f, xi=0.0, alpha=a)
    u = lens.UnifiedCamera(SIZE, (320.0, 240.0), 170.0, fx=f / (1 - a), fy=f / (1 - a), xi=a / (1 - a))
    d = cap_rays(ds.theta_max)
    np.testing.assert_allclose(ds.project(d)[0], u.project(d)[0], atol=1e-9)


def _invpol(path):
    rows = [ln.split() for ln in open(path) if ln.strip() and not ln.startswith("#")]
    return [float(x) for x in rows[1][1:1 + int(float(rows[1][0]))]]


def _ocam_world2cam(m, invpol, d):
    """OCamCalib's own world2cam (with its fitted inverse polynomial), in its (row, col) frame."""
    xo, yo, zo = d[:, 1], d[:, 0], -d[:, 2]
    n = np.hypot(xo, yo)
    th = np.arctan(zo / n)
    rho = sum(c * th ** i for i, c in enumerate(invpol))
    u, v = xo / n * rho, yo / n * rho
    row = u * m.c + v * m.d + m.principal_point[1]
    col = u * m.e + v + m.principal_point[0]
    return np.stack([col, row], 1)


def _check_ocam_file(path, max_invpol_px):
    m = lens.load(path)
    assert m.name == "ocamcalib"
    d = cap_rays(m.theta_max, 5000)[:-74]  # no axis ray: world2cam divides by |(x, y)|
    px, ok = m.project(d)
    assert ok.all()
    d2, ok2 = m.unproject(px)
    assert ok2.all() and angle(d, d2).max() < 1e-12
    assert np.abs(m.project(d2)[0] - px).max() < 1e-9
    # our exact inverse agrees with OCamCalib's own approximate world2cam
    ref = _ocam_world2cam(m, _invpol(path), d)
    err = np.abs(ref - px).max()
    assert err < max_invpol_px, f"{path}: exact projection vs invpol {err:.3f} px"
    return m


def test_ocamcalib_file_round_trip():
    m = _check_ocam_file(DATA / "real" / "ladybug" / "calib_results_Ladybug_from_JarnoRalli.txt", 0.05)
    assert m.image_size == (1024, 768)
    assert m.principal_point == pytest.approx((505.480427, 381.777786))
    # saved as project JSON and read back: identical model
    assert lens.from_dict(json.loads(json.dumps(m.to_dict()))) == m


def test_ocamcalib_shared_files(shared_real):
    _check_ocam_file(shared_real / "urban_back" / "calib_results_Fisheye2_toolboxdir.txt", 0.05)


def test_json_save_load(tmp_path):
    for key, m in ZOO.items():
        p = tmp_path / f"{key}.json"
        lens.save(m, p)
        m2 = lens.load(p)
        assert m2 == m
        px = m.project(cap_rays(m.theta_max, 100))[0]
        np.testing.assert_array_equal(m2.project(cap_rays(m.theta_max, 100))[0], px)


def test_hand_written_json(tmp_path):
    p = tmp_path / "lens.json"
    p.write_text('{"model": "equidistant", "image_size": [640, 640], "principal_point": [319.5, 319.5],'
                 ' "fov_deg": 185.0, "params": {"f": 200.0}}')
    m = lens.load(p)
    px, ok = m.project([[1.0, 0.0, 0.0]])
    assert ok[0] and px[0] == pytest.approx([319.5 + 200.0 * math.pi / 2, 319.5])


@pytest.mark.parametrize("ext", ["yml", "json", "xml"])
def test_opencv_fisheye_save_load(tmp_path, ext):
    m = ZOO["kannala_brandt_fxfy"]
    p = tmp_path / f"cam.{ext}"
    lens.save_opencv_fisheye(m, p)
    m2 = lens.load_opencv_fisheye(p)
    assert m2.image_size == m.image_size and m2.fov_deg == m.fov_deg
    for k, v in m.params.items():
        assert m2.params[k] == pytest.approx(v, rel=1e-12)
    if ext != "json":
        assert lens.load(p).params["fx"] == pytest.approx(m.fx)


@pytest.mark.parametrize("spec,msg", [
    ({"model": "fisheye9000", "image_size": [10, 10], "params": {}}, "valid: equidistant"),
    ({"model": "equidistant", "image_size": [10, 10], "params": {}}, "missing parameter(s) f"),
    ({"model": "equidistant", "image_size": [10, 10], "params": {"f": 3, "g": 1}}, "unknown parameter(s) g"),
    ({"model": "orthographic", "image_size": [10, 10], "fov_deg": 185, "params": {"f": 3}}, "(0, 180]"),
    ({"model": "equidistant", "image_size": [10, 10], "params": {"f": -3}}, "must be positive"),
    ({"model": "ucm", "image_size": [10, 10], "fov_deg": 185, "params": {"fx": 3, "fy": 3, "xi": 0.0}}, "not monotonic"),
    ({"model": "paper_poly", "image_size": [100, 100], "fov_deg": 185,
      "params": {"k1": 0.02, "k2": -0.0003}}, "not monotonic"),
    ({"model": "kannala_brandt", "image_size": [100, 100], "fov_deg": 185,
      "params": {"fx": 30, "fy": 30, "k1": -0.5}}, "not monotonic"),
    ({"model": "equidistant", "image_size": [0, 10], "params": {"f": 3}}, "positive"),
])
def test_invalid_specs(spec, msg):
    with pytest.raises(LensSpecError) as e:
        lens.from_dict(spec)
    assert msg in str(e.value) and "\n" not in str(e.value)


def test_bad_json_file(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{"model": "equidistant",\n "image_size": [1, 2],,}')
    with pytest.raises(LensSpecError, match="line 2"):
        lens.load(p)
    with pytest.raises(LensSpecError, match="not found"):
        lens.load(tmp_path / "nope.json")


def test_llvm_found_and_configured():
    path = llvm.configure()
    assert llvm.library_version(path) >= 19
    assert os.environ["DRJIT_LIBLLVM_PATH"] == path
    assert llvm.library_version("libLLVM-15.so.1") == 15
    assert llvm.library_version("libLLVM.so.19.1") == 19
