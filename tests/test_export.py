"""Export to other tools' lens files (``harness lens --export``, ``harness calibrate --export``).

Each exported file is read back as its owner lays it out and evaluated by its owner's
formula (``tests/owners.py``: OpenCV's own ``cv2.fisheye``; COLMAP's own code through
``pycolmap``, skipped where it is not installed; the published Mei, double-sphere,
EUCM, Kannala–Brandt and OCamCalib equations written independently of
``core.lens.formats``).  Where the target family holds the lens, the file agrees with
it to 0.05 px (measured: about 1e-12 px) below 85 deg and over the whole circle;
where it is fitted, the conversion error the command prints is what an independent
measurement finds; every file loads back as the lens it holds.
"""
import contextlib
import io
import math
import re

import cv2
import numpy as np
import pytest

from core import lens as L
from core.lens import formats
from core.lens.formats.colmap import ThinPrismFisheye
from core.lens.formats.ocamcalib import INVPOL_TOL_PX
from core.lens.formats.omnidir import Omnidir
from harness.cli import main
from harness.cli.lens import export_lens
from tests import owners as O
from tests.synth import synth_room

SIZE = (640, 640)
#: the exactness bound of the issue (px); exact conversions measure about 1e-12 px
EXACT_PX = 0.05


def disc(m, n=20000, seed=1):
    """Pixels uniformly at random inside ``m``'s image circle and ``m``'s rays of them."""
    rng = np.random.default_rng(seed)
    cx, cy, R = m.image_circle()
    r, t = R * np.sqrt(rng.uniform(0, 1 - 1e-9, n)), rng.uniform(0, 2 * np.pi, n)
    px = np.stack([cx + r * np.cos(t), cy + r * np.sin(t)], 1)
    a, ok = m.unproject(px)
    return px[ok], a[ok]


def owner(fmt, variant, path):
    """``(project, unproject or None, plane)``: the owner's formula of an exported file, read as
    the owner reads it; ``plane``: the owner's own code stops at 90 deg (checked separately)."""
    if fmt == "opencv":
        K, D = O.read_storage(path, "K", "D")
        k = D.ravel()
        return (lambda a: O.kb_project(K[0, 0], K[1, 1], K[0, 2], K[1, 2], k, a),
                lambda p: O.kb_unproject(K[0, 0], K[1, 1], K[0, 2], K[1, 2], k, p), True)
    if fmt == "omnidir":
        K, D, xi = O.read_storage(path, "camera_matrix", "distortion_coefficients", "xi")
        D, xi = D.ravel(), float(xi.ravel()[0])
        return lambda a: O.mei_project(K, D, xi, a), lambda p: O.mei_unproject(K, D, xi, p), False
    if fmt == "ocamcalib":
        oc = O.read_ocamcalib(path)
        return lambda a: O.world2cam(oc, a), lambda p: O.cam2world(oc, p), False
    if fmt == "kalibr":
        c = O.read_kalibr(path)
        it, dc = c["intrinsics"], c["distortion_coeffs"]
        model = (c["camera_model"], c["distortion_model"])
        if model == ("ds", "none"):
            return lambda a: O.ds_project(*it, a), lambda p: O.ds_unproject(*it, p), False
        if model == ("eucm", "none"):
            return lambda a: O.eucm_project(*it, a), lambda p: O.eucm_unproject(*it, p), False
        if model == ("omni", "radtan"):
            K = np.array([[it[1], 0, it[3]], [0, it[2], it[4]], [0, 0, 1.0]])
            return lambda a: O.mei_project(K, dc, it[0], a), lambda p: O.mei_unproject(K, dc, it[0], p), False
        assert model == ("pinhole", "equidistant")
        return lambda a: O.kb_project(*it, dc, a), lambda p: O.kb_unproject(*it, dc, p), True
    name, _, _, p = O.read_colmap(path)  # COLMAP's pixel centres are at half-integers
    if name == "OPENCV_FISHEYE":
        return lambda a: O.kb_project(p[0], p[1], p[2] - 0.5, p[3] - 0.5, p[4:8], a), None, True
    if name == "SIMPLE_RADIAL_FISHEYE":
        return lambda a: O.kb_project(p[0], p[0], p[1] - 0.5, p[2] - 0.5, [p[3], 0, 0, 0], a), None, True
    if name == "RADIAL_FISHEYE":
        return lambda a: O.kb_project(p[0], p[0], p[1] - 0.5, p[2] - 0.5, [p[3], p[4], 0, 0], a), None, True
    if name == "THIN_PRISM_FISHEYE":
        return lambda a: O.thin_prism_project(p[0], p[1], p[2] - 0.5, p[3] - 0.5, *p[4:], a), None, True
    assert name == "FOV"
    return lambda a: O.fov_project(p[0], p[1], p[2] - 0.5, p[3] - 0.5, p[4], a), None, True


def colmap_camera(path):
    """The ``pycolmap.Camera`` of a ``cameras.txt`` (skips the test without pycolmap)."""
    pycolmap = pytest.importorskip("pycolmap")
    name, w, h, p = O.read_colmap(path)
    return pycolmap.Camera(model=name, width=w, height=h, params=p)


def owner_code(fmt, path):
    """The owner's own projection code where it runs here (``cv2.fisheye``, ``pycolmap``): rays in
    front of the camera -> pixels in this project's convention; None for the others."""
    if fmt == "opencv":
        K, D = O.read_storage(path, "K", "D")
        return lambda a: O.cv2_fisheye_project(K, D, a)
    if fmt == "colmap":
        cam = colmap_camera(path)
        return lambda a: cam.img_from_cam(np.ascontiguousarray(a)) - 0.5
    return None


def suffix(fmt):
    return {"opencv": ".yml", "omnidir": ".yml", "kalibr": ".yaml", "colmap": ".txt", "ocamcalib": ".txt"}[fmt]


def presets():
    kb = L.preset("kannala_brandt", SIZE, 185.0, principal_point=(322.25, 316.75))
    p = {"kannala_brandt": kb, "radial_kb": kb.with_params(fx=kb.fx, fy=kb.fx, k3=0.0, k4=0.0),
         "simple_radial_kb": kb.with_params(fy=kb.fx, k2=0.0, k3=0.0, k4=0.0)}
    for n in ("double_sphere", "ucm", "equidistant", "stereographic", "equisolid", "ocamcalib"):
        p[n] = L.preset(n, SIZE, 185.0, principal_point=(318.5, 321.25))
    p["orthographic"] = L.preset("orthographic", SIZE, 180.0, principal_point=(318.5, 321.25))
    return p


PRESETS = presets()

#: (source lens, format, variant): the conversions the families hold exactly
EXACT = [
    ("kannala_brandt", "opencv", None), ("equidistant", "opencv", None),
    ("ucm", "omnidir", None), ("stereographic", "omnidir", None),
    ("double_sphere", "kalibr", "ds"), ("equisolid", "kalibr", "ds"), ("ucm", "kalibr", "ds"),
    ("orthographic", "kalibr", "ds"),
    ("ucm", "kalibr", "eucm"), ("stereographic", "kalibr", "eucm"), ("orthographic", "kalibr", "eucm"),
    ("ucm", "kalibr", "omni-radtan"), ("kannala_brandt", "kalibr", "pinhole-equi"),
    ("kannala_brandt", "colmap", "OPENCV_FISHEYE"), ("kannala_brandt", "colmap", "THIN_PRISM_FISHEYE"),
    ("radial_kb", "colmap", "RADIAL_FISHEYE"), ("simple_radial_kb", "colmap", "SIMPLE_RADIAL_FISHEYE"),
    ("equidistant", "colmap", "SIMPLE_RADIAL_FISHEYE"),
    ("ocamcalib", "ocamcalib", None),
]


@pytest.mark.parametrize("src,fmt,variant", EXACT, ids=[f"{s}-{f}-{v}" for s, f, v in EXACT])
def test_exact_export_agrees_with_its_owner(src, fmt, variant, tmp_path):
    m = PRESETS[src]
    path = tmp_path / f"out{suffix(fmt)}"
    rep = export_lens(m, fmt, str(path), variant)
    assert rep["kind"] == "exact"
    px, a = disc(m)
    th = O.field(a)
    proj, unproj, _ = owner(fmt, variant, path)
    err = np.hypot(*(proj(a) - px).T)
    below = th < 85.0
    assert np.all(np.isfinite(err))
    # the bound, and tighter: exact to rounding (measured 2e-13 px), but for world2cam's
    # inverse polynomial, fitted to INVPOL_TOL_PX (measured 1.2e-3 px)
    tight = INVPOL_TOL_PX if fmt == "ocamcalib" else 1e-9
    assert err[below].max() < EXACT_PX and err.max() < EXACT_PX, (err[below].max(), err.max())
    assert err.max() < tight, err.max()
    if unproj is not None:
        assert np.degrees(O.angle(unproj(px), a)).max() * 60 < 0.01
    code = owner_code(fmt, path)
    if code is not None:  # the owner's own code, where it evaluates (in front of the camera)
        front = th < 89.9
        e2 = np.hypot(*(code(a[front]) - px[front]).T)
        assert e2.max() < 1e-9, e2.max()
    assert rep["error"]["max_px"] < 1e-6 and rep["error"]["max_px_85"] < 1e-6
    back = L.load(path)
    assert back.fov_deg == pytest.approx(m.fov_deg)
    assert np.abs(back.project(a)[0] - px).max() < 1e-6


def test_plane_owners_mirror_rays_past_90_deg_and_the_export_says_so(tmp_path):
    """cv2.fisheye and COLMAP divide by z: a ray 92 deg off axis is imaged as its mirror, which is
    why a 185 deg export to them is written with a warning naming 90 deg."""
    m = PRESETS["kannala_brandt"]
    t = math.radians(92.0)
    a = np.array([[math.sin(t), 0.0, math.cos(t)]])
    rc, _, err = _run(["lens", "kannala_brandt", "--size", "640", "--export", "opencv", "--out",
                       str(tmp_path / "k.yml")])
    err = err.strip().splitlines()
    assert rc == 0 and len(err) == 1 and err[0].startswith("warning: opencv: cv2.fisheye") and "90 deg" in err[0]
    K, D = O.read_storage(tmp_path / "k.yml", "K", "D")
    true = m.with_params(principal_point=(319.5, 319.5)).project(a)[0]
    assert np.hypot(*(O.cv2_fisheye_project(K, D, a) - true).T)[0] > 100  # measured 577 px: the mirror image
    assert np.hypot(*(O.kb_project(K[0, 0], K[1, 1], K[0, 2], K[1, 2], D.ravel(), a) - true).T)[0] < 1e-9


def test_colmap_own_code_stops_at_90_deg(tmp_path):
    pytest.importorskip("pycolmap")
    m = PRESETS["kannala_brandt"]
    path = tmp_path / "cameras.txt"
    export_lens(m, "colmap", str(path), "OPENCV_FISHEYE")
    cam = colmap_camera(path)
    t = math.radians(92.0)
    assert np.all(np.isnan(cam.img_from_cam(np.array([[math.sin(t), 0.0, math.cos(t)]]))))  # behind: refused
    q = cam.img_from_cam(np.array([[math.sin(t), 0.0, math.cos(t)]]), check_cheirality=False) - 0.5
    assert np.hypot(*(q - m.project(np.array([[math.sin(t), 0.0, math.cos(t)]]))[0]).T)[0] > 100


def test_colmap_formulas_with_every_term_against_pycolmap(tmp_path):
    """Members with non-zero tangential / thin-prism terms and a FOV member: our formula of each
    family is COLMAP's, through pycolmap, in front of the camera (measured: 1e-13 px)."""
    pytest.importorskip("pycolmap")
    tp = ThinPrismFisheye(SIZE, (321.3, 317.8), 170.0, fx=200.0, fy=203.0, k1=-0.02, k2=0.003, p1=4e-4,
                          p2=-3e-4, k3=-2e-4, k4=1e-5, sx1=2e-4, sy1=-1e-4)
    fov = formats.FOVCamera(SIZE, (320.2, 318.9), 170.0, fx=250.0, fy=251.0, omega=1.1)
    for member, variant in ((tp, "THIN_PRISM_FISHEYE"), (fov, "FOV")):
        path = tmp_path / f"{variant}.txt"
        formats.target("colmap", variant).write(member, str(path))
        px, a = disc(member)
        cam = colmap_camera(path)
        assert np.abs(cam.img_from_cam(a) - 0.5 - px).max() < 1e-6
        back = cam.cam_from_img(px + 0.5)
        assert np.degrees(O.angle(O.unit(np.column_stack([back, np.ones(len(back))])), a)).max() < 1e-7
        assert np.abs(L.load(path).project(a)[0] - px).max() < 1e-6


def test_omnidir_with_distortion_against_mei_and_opencv_radtan(tmp_path):
    """An omnidir member with every distortion term: Mei's published projection, and OpenCV's own
    radial-tangential inverse, give its pixels and rays (cv2.omnidir itself is contrib-only)."""
    m = Omnidir(SIZE, (320.7, 318.2), 200.0, fx=410.0, fy=412.0, xi=1.4, k1=-0.12, k2=0.03, p1=3e-4, p2=-2e-4)
    path = tmp_path / "omni.yml"
    formats.target("omnidir").write(m, str(path))
    px, a = disc(m)
    proj, unproj, _ = owner("omnidir", None, path)
    assert np.abs(proj(a) - px).max() < 1e-9
    assert np.degrees(O.angle(unproj(px), a)).max() * 60 < 1e-4
    back = L.load(path)
    assert isinstance(back, Omnidir) and np.abs(back.project(a)[0] - px).max() < 1e-9


# -- a lens recovered from a 185 deg image: every format fitted, the printed error checked -----


@pytest.fixture(scope="module")
def recovered(tmp_path_factory):
    """``harness calibrate --export`` (all five formats) on a 185 deg synthetic room, by the nine-parameter
    polynomial (``--solver paper+manhattan``: no target family holds it, so every export is fitted; the
    default ``auto`` would choose the equisolid family here): ``(folder, recovered lens, printed stdout, stderr)``."""
    d = tmp_path_factory.mktemp("exp")
    true = L.preset("equisolid", (320, 320), principal_point=(161.2, 158.7))
    cv2.imwrite(str(d / "room.png"), synth_room(true, noise=2.0, seed=0).image)
    rc, out, err = _run(["calibrate", str(d / "room.png"), "--out", str(d / "cal"), "--no-correct",
                         "--solver", "paper+manhattan", "--export", "opencv,omnidir,kalibr,colmap,ocamcalib"])
    return d, rc, out, err


def _run(argv):
    """``main(argv)`` with its output captured: ``(exit code, stdout, stderr)``."""
    o, e = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        try:
            rc = main(argv)
        except SystemExit as x:  # argparse's own errors
            rc = x.code
    return rc, o.getvalue(), e.getvalue()


LINE = re.compile(r"^export (?P<target>.+?): (?P<how>.+?); conversion error mean (?P<mean_arcmin>\S+) / max "
                  r"(?P<max_arcmin>\S+) arcmin, mean (?P<mean_px>\S+) / max (?P<max_px>\S+) px over the circle "
                  r"\(max (?P<max_px_85>\S+) px below 85 deg\).* -> (?P<path>\S+)$")


def printed(text):
    """The export lines of a command's output, parsed: ``{target: {numbers, path, how}}``."""
    out = {}
    for ln in text.splitlines():
        mt = LINE.match(ln)
        if mt:
            g = mt.groupdict()
            out[g["target"]] = {k: (g[k] if k in ("target", "how", "path") else float(g[k])) for k in g}
    return out


def test_calibrate_exports_every_format_beside_the_model(recovered):
    d, rc, out, err = recovered
    assert rc == 0, err
    rep = printed(out)
    assert set(rep) == {"opencv", "omnidir", "kalibr ds", "colmap OPENCV_FISHEYE", "ocamcalib"}, out
    cal = d / "cal"
    est = L.load(cal / "model.json")
    assert est.name == "paper_poly" and est.fov_deg > 180
    for name in ("opencv_fisheye.yml", "omnidir.yml", "camchain.yaml", "cameras.txt", "calib_results.txt"):
        assert (cal / name).is_file(), name
        back = L.load(cal / name)
        assert back.fov_deg > 180
    # the warnings: the plane owners' own code is faithful to 90 deg; nothing else
    warn = [ln for ln in err.splitlines() if ln.startswith("warning:")]
    assert len(warn) == 2 and all("90 deg" in w for w in warn), err
    assert all(r["how"].startswith("fitted") for r in rep.values())


VARIANTS = [("opencv", None), ("omnidir", None), ("kalibr", "ds"), ("kalibr", "eucm"), ("kalibr", "omni-radtan"),
            ("kalibr", "pinhole-equi"), ("colmap", "OPENCV_FISHEYE"), ("colmap", "SIMPLE_RADIAL_FISHEYE"),
            ("colmap", "RADIAL_FISHEYE"), ("colmap", "THIN_PRISM_FISHEYE"), ("ocamcalib", None)]


@pytest.mark.parametrize("fmt,variant", VARIANTS, ids=[f"{f}-{v}" for f, v in VARIANTS])
def test_printed_conversion_error_is_what_the_owner_formula_measures(recovered, fmt, variant, tmp_path):
    model_json = recovered[0] / "cal" / "model.json"
    est = L.load(model_json)
    path = tmp_path / f"x{suffix(fmt)}"
    argv = ["lens", str(model_json), "--export", fmt, "--out", str(path)]
    if variant:
        argv += [f"--{fmt}-model", variant]
    rc, out, err = _run(argv)
    assert rc == 0, err
    (r,) = printed(out).values()
    assert r["how"] == "fitted to the paper_poly lens over its image circle"
    # independently: other pixels (random, not the command's grid), the file read as its owner reads
    # it, the owner's formula; the error of each pixel against the recovered lens's own ray
    px, a = disc(est, 40000, seed=7)
    proj, unproj, _ = owner(fmt, variant, path)
    e = np.hypot(*(proj(a) - px).T)
    assert np.all(np.isfinite(e))
    # the printed mean within 2 %, the printed max within 5 % of this sample's (the two grids'
    # maxima are two samples of the sup; measured: means within 0.5 %, maxima within 2.5 %)
    assert r["mean_px"] == pytest.approx(e.mean(), rel=0.02, abs=2e-4)
    assert r["max_px"] == pytest.approx(e.max(), rel=0.05)
    below = O.field(a) < 85.0
    assert r["max_px_85"] == pytest.approx(e[below].max(), rel=0.05)
    if unproj is not None:
        ang = np.degrees(O.angle(unproj(px), a)) * 60
        assert r["mean_arcmin"] == pytest.approx(ang.mean(), rel=0.02, abs=0.01)
        assert r["max_arcmin"] == pytest.approx(ang.max(), rel=0.05)
    code = owner_code(fmt, path)
    if code is not None:  # below 85 deg by the owner's own code too
        e2 = np.hypot(*(code(a[below]) - px[below]).T)
        assert r["max_px_85"] == pytest.approx(e2.max(), rel=0.05)
    # the file holds what the command fitted: it loads back as the same lens (OCamCalib's world2cam
    # differs from the exact inverse of ss by its inverse polynomial's error, <= 0.005 px)
    back = L.load(path)
    assert np.abs(back.project(a)[0] - proj(a)).max() < (0.01 if fmt == "ocamcalib" else 1e-6)


def test_fov_model_fitted_below_180_deg_and_refused_above(tmp_path):
    m = L.preset("equidistant", SIZE, 170.0)
    path = tmp_path / "cameras.txt"
    rc, out, err = _run(["lens", "equidistant", "--size", "640", "--fov", "170", "--export", "colmap",
                         "--colmap-model", "FOV", "--out", str(path)])
    assert rc == 0, err
    (r,) = printed(out).values()
    px, a = disc(m, 40000, seed=3)
    proj, _, _ = owner("colmap", "FOV", path)
    e = np.hypot(*(proj(a) - px).T)
    assert r["mean_px"] == pytest.approx(e.mean(), rel=0.02, abs=2e-4)
    assert r["max_px"] == pytest.approx(e.max(), rel=0.05)
    rc, _, err = _run(["lens", "equidistant", "--size", "640", "--export", "colmap", "--colmap-model", "FOV",
                       "--out", str(tmp_path / "c185.txt")])
    err = err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "cannot represent" in err[0] and "185" in err[0], err
    assert not (tmp_path / "c185.txt").exists()


@pytest.mark.parametrize("argv,msg", [
    (["--export", "opencv"], "--export needs --out"),
    (["--out", "x.yml"], "--out is the file of --export"),
    (["--export", "opencv", "--out", "x.txt"], "must end in .yml"),
    (["--export", "opencv", "--kalibr-model", "ds", "--out", "x.yml"], "--kalibr-model goes with --export kalibr"),
    (["--export", "kalibr", "--kalibr-model", "pinhole-radtan", "--out", "x.yaml"], "invalid choice"),
    (["--export", "nope", "--out", "x.yml"], "invalid choice"),
])
def test_bad_export_options_are_one_line_exit_2(argv, msg, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _, err = _run(["lens", "equidistant", "--size", "64", *argv])
    err = err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and msg in err[0], err


def test_calibrate_export_names_checked_first(tmp_path):
    rc, _, err = _run(["calibrate", str(tmp_path / "none.png"), "--out", str(tmp_path / "o"), "--export",
                       "kalibr:xyz"])
    err = err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "kalibr:xyz" in err[0] and "valid: ds" in err[0], err


@pytest.mark.parametrize("fmt,src,ext", [("opencv", "kannala_brandt", ".xml"), ("opencv", "kannala_brandt", ".json"),
                                         ("omnidir", "ucm", ".xml"), ("omnidir", "ucm", ".json")])
def test_filestorage_formats_by_the_file_name(fmt, src, ext, tmp_path):
    m = PRESETS[src]
    path = tmp_path / f"cam{ext}"
    export_lens(m, fmt, str(path))
    px, a = disc(m, 2000)
    proj, _, _ = owner(fmt, None, path)
    assert np.abs(proj(a) - px).max() < 1e-9
    back = L.load(path)
    assert back.name == m.name and np.abs(back.project(a)[0] - px).max() < 1e-9


CAMCHAIN_DS = """cam0:
  T_cam_imu:
  - [1.0, 0.0, 0.0, 0.0]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: []
  camera_model: ds
  distortion_coeffs: []
  distortion_model: none
  intrinsics: [-0.2, 0.6, 190.0, 191.0, 320.5, 318.25]
  resolution: [640, 640]
  rostopic: /cam0/image_raw
"""


def test_a_kalibr_camchain_not_written_here(tmp_path):
    """Kalibr's own layout (keys sorted, a T_cam_imu, no field of view): read as its double sphere; the
    field of view is what the corners see, capped where the model stops being valid."""
    p = tmp_path / "camchain-imucam.yaml"
    p.write_text(CAMCHAIN_DS)
    m = L.load(p)
    assert m.name == "double_sphere" and m.principal_point == (320.5, 318.25)
    assert (m.xi, m.alpha, m.fx, m.fy) == (-0.2, 0.6, 190.0, 191.0)
    it = [-0.2, 0.6, 190.0, 191.0, 320.5, 318.25]
    px, a = disc(m, 2000)
    assert np.abs(O.ds_project(*it, a) - px).max() < 1e-9
    assert 180.0 < m.fov_deg <= 360.0
    p.write_text(CAMCHAIN_DS.replace("camera_model: ds", "camera_model: pinhole").replace(
        "distortion_model: none", "distortion_model: radtan").replace("[]\n  distortion_model", "[0.1, 0.0, 0.0, 0.0]\n"
                                                                      "  distortion_model", 1))
    rc, _, err = _run(["lens", str(p)])
    err = err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "pinhole with distortion_model radtan is not read" in err[0], err


def test_a_colmap_cameras_txt_not_written_here(tmp_path):
    p = tmp_path / "cameras.txt"
    p.write_text("# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
                 "# Number of cameras: 2\n3 SIMPLE_RADIAL_FISHEYE 640 480 200.0 320.5 240.5 -0.01\n"
                 "4 PINHOLE 640 480 500 500 320 240\n")
    m = L.load(p)  # the first camera; COLMAP's (320.5, 240.5) is this project's (320, 240)
    assert m.name == "kannala_brandt" and m.principal_point == (320.0, 240.0) and m.fov_deg == 180.0
    assert (m.fx, m.fy, m.k1, m.k2) == (200.0, 200.0, -0.01, 0.0)
    p.write_text("1 PINHOLE 640 480 500 500 320 240\n")
    rc, _, err = _run(["lens", str(p)])
    err = err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "COLMAP model PINHOLE is not read" in err[0], err
