"""Correction: maps, scale, methods, against exact analytic ground truth.

Fisheye images and reference views come from procedural radiance over ray
directions (correction.synthetic), supersampled through
``lens.unproject`` / ``view.rays_at``: the truth is exact up to the pixel box
filter.  Every threshold has the measured value beside it (this machine,
opencv 5.1, numpy 2.4).
"""
import math

import cv2
import numpy as np
import pytest

from core import lens as L
from core.errors import UsageError
from core.views import EquirectView, PerspectiveView
from correction import (
    INVALID,
    METHODS,
    build_map,
    centre_magnification,
    correct,
    magnification,
    make_view,
    source_positions,
    view_at_scale,
)
from correction import synthetic as S
from correction.methods import _apply_mipmap, _border, mip_plan
from metrics.image import psnr

from .conftest import DATA

ZOO = [n for n in L.MODELS if n != "orthographic"]  # orthographic stops at 180 deg; tested at 170 below


def _lens(name, size=(256, 256)):
    return L.preset(name, size, fov_deg=170.0 if name == "orthographic" else 185.0)


# -- maps ---------------------------------------------------------------------
@pytest.mark.parametrize("name", list(L.MODELS))
@pytest.mark.parametrize("kind", ["perspective", "equirect", "cylindrical", "cubemap"])
def test_map_round_trip_every_model(name, kind):
    """Map entries unproject to the view's own rays (every model, every view kind)."""
    m = _lens(name)
    kw = {"perspective": dict(fov_deg=100, yaw=20.0, pitch=-10.0, roll=5.0), "equirect": {},
          "cylindrical": dict(vfov_deg=100), "cubemap": dict(face="right")}[kind]
    v = make_view(kind, 96, 80, **kw)
    mp = build_map(m, v)
    assert mp.map_x.dtype == np.float32 and mp.map_x.shape == (v.height, v.width)
    assert mp.valid.any()
    d, _ = v.rays()
    px = np.stack([mp.map_x[mp.valid], mp.map_y[mp.valid]], 1).astype(np.float64)
    back, ok = m.unproject(px)
    assert ok.all()
    ang = np.degrees(np.arccos(np.clip(np.sum(back * d[mp.valid], 1), -1, 1))) * 60
    assert ang.max() < 0.01  # arcmin; float32 rounding of the map, measured <= 0.0006
    # invalid pixels are exactly the rays outside the FOV (or projecting off the image)
    theta = np.arccos(np.clip(d[..., 2], -1, 1))
    assert not mp.valid[theta > m.theta_max * (1 + 1e-9)].any()
    assert np.all(mp.map_x[~mp.valid] == INVALID)


def test_map_invalid_outside_fov_and_cache():
    m = _lens("equidistant")
    v = EquirectView(200, 50, fov_deg=220.0, vfov_deg=40.0)  # wider than the 185 deg lens
    mp = build_map(m, v)
    d, _ = v.rays()
    theta = np.degrees(np.arccos(np.clip(d[..., 2], -1, 1)))
    assert np.array_equal(mp.valid, theta <= 92.5 + 1e-9)
    assert build_map(m, v) is mp                       # cached per (lens, view)
    assert build_map(m, v.resized(201, 50)) is not mp
    assert build_map(m.with_params(f=m.params["f"] * 1.01), v) is not mp


# -- scale --------------------------------------------------------------------
def test_magnification_matches_closed_form():
    """Equidistant lens (r = f theta): perspective centre m = focal / f; equirect m = (w / fov) / f."""
    m = _lens("equidistant", (512, 512))
    f = m.params["f"]
    v = PerspectiveView(301, 301, fov_deg=90.0)
    assert centre_magnification(m, v) == pytest.approx(v.focal / f, rel=1e-7)
    mag = magnification(m, v)
    assert mag[150, 150] == pytest.approx(v.focal / f, rel=2e-4)   # map differences: measured 3e-6
    e = EquirectView(401, 401, fov_deg=185.0, vfov_deg=185.0)
    me = magnification(m, e)
    assert me[200, 200] == pytest.approx((401 / math.radians(185.0)) / f, rel=2e-4)  # measured 2e-6
    # off-centre along the horizon (field angle t): radial f, tangential f t / sin(t) source px per rad
    t = math.radians(185.0) * ((300 + 0.5) / 401 - 0.5)
    expect = (401 / math.radians(185.0)) / f / math.sqrt(t / math.sin(t))
    assert me[200, 300] == pytest.approx(expect, rel=1e-3)  # measured 1.5e-5


@pytest.mark.parametrize("kind,kw", [("perspective", dict(fov_deg=100)), ("equirect", {}),
                                     ("cylindrical", dict(vfov_deg=90)), ("cubemap", dict(face="front")),
                                     ("perspective", dict(fov_deg=60, yaw=40.0, pitch=15.0))])
@pytest.mark.parametrize("scale", [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 1.7])
def test_view_at_scale(kind, kw, scale):
    m = _lens("equisolid", (512, 512))
    v = view_at_scale(m, kind, scale, **kw)
    got = centre_magnification(m, v)
    assert abs(got / scale - 1) <= 0.5 / v.width + 0.5 / v.height  # rounding of the size only


def test_correct_at_a_scale_is_the_view_at_that_scale():
    """The one entry point: ``kind`` / ``scale`` / extent give exactly the view_at_scale correction."""
    m = _lens("equisolid")
    img = np.random.default_rng(0).random((256, 256)).astype(np.float32)
    v = view_at_scale(m, "equirect", 0.5, fov_deg=150.0, vfov_deg=90.0)
    out, ok = correct(img, m, kind="equirect", scale=0.5, method="mipmap", fov_deg=150.0, vfov_deg=90.0)
    ref, ref_ok = correct(img, m, v, "mipmap")
    assert out.shape == (v.height, v.width) and np.array_equal(out, ref) and np.array_equal(ok, ref_ok)
    assert correct(img, m)[0].shape == view_at_scale(m, "perspective", 1.0).size[::-1]   # defaults
    with pytest.raises(UsageError, match="not both"):
        correct(img, m, v, scale=2.0)
    with pytest.raises(UsageError, match="not both"):
        correct(img, m, v, fov_deg=90.0)


def test_procedural_renderer_reproduces_both_old_renderers():
    """One renderer (float64) gives what the two it replaced gave, stored in tests/data before the merge:
    the scale sweep's (float64, bit for bit) and correction.synthetic's (float32, bit for bit once cast)."""
    g = np.load(DATA / "procedural_golden.npz")
    lens = L.preset("equisolid", image_size=(48, 40))
    pv = PerspectiveView(40, 30, fov_deg=80.0, yaw=10.0)
    ev = EquirectView(36, 18, fov_deg=200.0, vfov_deg=100.0)
    P = S.ProceduralScene
    tex = S.smooth_texture(seed=3)
    gc = S.great_circles([[1, 0, 0.2], [0, 1, -0.1], [0.3, 0.3, 1]], 0.05, separate=True)
    sweep_old = {"sweep_fisheye_zone": S.render_fisheye(P("zoneplate", k=8).posed(), lens, 3)[0],
                 "sweep_fisheye_lines": S.render_fisheye(P("lines", period=0.2).posed(), lens, 2)[0],
                 "sweep_view_check": S.render_view(P("checker", period=0.15).posed(), pv, 2),
                 "sweep_view_check_equirect": S.render_view(P("checker", period=0.15).posed(), ev, 2)}
    img, cov = S.render_fisheye(tex, lens, ss=3)
    synth_old = {"synth_fisheye_tex": img, "synth_fisheye_gc": S.render_fisheye(gc, lens, ss=2)[0],
                 "synth_view_tex": S.render_view(tex, pv, ss=3), "synth_view_gc_equirect": S.render_view(gc, ev, ss=2)}
    for k, v in sweep_old.items():
        # bit for bit where only arithmetic is involved; the zone plate's sin/cos differ in the last bits
        # between numpy builds (measured 2.3e-15 with numpy 2.4.6 against the stored file)
        assert v.dtype == np.float64 and np.abs(v - g[k]).max() < 1e-12, k
    for k, v in synth_old.items():
        assert v.dtype == np.float64 and np.array_equal(v.astype(np.float32), g[k]), k
        assert np.abs(v - g[k]).max() < 1e-7, k          # float32 rounding only (measured 3.0e-8)
    assert np.array_equal(cov, g["synth_fisheye_tex_cov"])
    assert cov.min() == 0.0 and cov.max() == 1.0 and ((cov > 0) & (cov < 1)).any()   # black corners, a partial rim


def test_view_at_scale_rejects():
    m = _lens("equisolid")
    for bad in (0, -1, float("nan")):
        with pytest.raises(UsageError):
            view_at_scale(m, "perspective", bad)
    with pytest.raises(UsageError):
        view_at_scale(m, "perspective", 1.0, yaw=170.0)  # centre outside the lens's FOV
    with pytest.raises(UsageError):
        view_at_scale(m, "fisheye", 1.0)


# -- methods ------------------------------------------------------------------
def _random_image(m, ch=3, seed=1):
    rng = np.random.default_rng(seed)
    w, h = m.image_size
    return rng.integers(0, 256, (h, w, ch), dtype=np.uint8)


def test_bilinear_is_cv2_remap_exactly_and_fill():
    m = _lens("kannala_brandt")
    v = make_view("equirect", 150, 120, fov_deg=200.0, vfov_deg=160.0)
    img = _random_image(m)
    mp = build_map(m, v)
    out, valid = correct(img, m, v, "bilinear", fill=(10, 20, 30))
    ref = cv2.remap(img, mp.map_x, mp.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                    borderValue=(10, 20, 30))
    assert np.array_equal(out, ref)
    assert (~valid).sum() > 100 and np.all(out[~valid] == (10, 20, 30))
    for meth in METHODS:
        o, _ = correct(img, m, v, meth, fill=(10, 20, 30))
        assert o.shape == (120, 150, 3) and o.dtype == np.uint8
        assert np.all(o[~valid] == (10, 20, 30)), meth


def test_fixed_point_methods_quantise():
    """bilinear_fixed = cv2.remap with convertMaps CV_16SC2; it differs from float maps by the 1/32 px grid."""
    m = _lens("equisolid")
    v = make_view("perspective", 120, 120, fov_deg=90)
    yy, xx = np.mgrid[0:256, 0:256].astype(np.float32)
    img = (xx * 0.7 + yy * 0.3).astype(np.float32)     # a ramp: the output is the position itself
    mp = build_map(m, v)
    exact = 0.7 * mp.map_x + 0.3 * mp.map_y
    fl, ok = correct(img, m, v, "bilinear")
    fx, _ = correct(img, m, v, "bilinear_fixed")
    e_float = np.abs(fl - exact)[ok].max()
    e_fixed = np.abs(fx - exact)[ok].max()
    assert e_float < 1e-3           # measured 6e-5
    assert 0.005 < e_fixed < 1 / 32  # a 1/32 px grid in each axis: measured 0.0155
    m1, m2 = cv2.convertMaps(mp.map_x, mp.map_y, cv2.CV_16SC2)
    assert np.array_equal(fx, cv2.remap(img, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT))


def test_grey_and_channels():
    m = _lens("equidistant")
    v = make_view("perspective", 64, 48, fov_deg=80)
    img = _random_image(m)
    g, _ = correct(img, m, v, "bilinear", grey=True)
    assert g.shape == (48, 64)
    gi = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    assert np.array_equal(g, correct(gi, m, v, "bilinear")[0])
    # 5-channel float: each channel as a 1-channel remap (cv2 quantises >4-channel float images)
    f5 = np.random.default_rng(2).random((256, 256, 5)).astype(np.float32)
    o5, _ = correct(f5, m, v, "bilinear")
    o2, _ = correct(np.ascontiguousarray(f5[..., 2]), m, v, "bilinear")
    assert np.array_equal(o5[..., 2], o2)
    with pytest.raises(UsageError):
        correct(img[:100], m, v)         # wrong size for the lens
    with pytest.raises(UsageError):
        correct(img, m, v, "area")


def test_antialiased_equal_bilinear_when_magnifying():
    m = _lens("equidistant")
    v = view_at_scale(m, "perspective", 2.0, fov_deg=90)   # magnified everywhere
    img = _random_image(m)
    bl = correct(img, m, v, "bilinear")[0]
    assert np.array_equal(correct(img, m, v, "mipmap")[0], bl)
    assert np.array_equal(correct(img, m, v, "aniso")[0], bl)


def test_antialiased_keep_a_ramp():
    """On a linear ramp every (normalised, symmetric) filter returns the ramp at the map position."""
    m = _lens("equisolid")
    v = view_at_scale(m, "equirect", 0.3)
    yy, xx = np.mgrid[0:256, 0:256].astype(np.float32)
    img = 0.5 * xx + 0.2 * yy
    mp = build_map(m, v)
    # away from the source border (past it the frame's edge pixels repeat: not the ramp)
    inner = mp.valid & (mp.map_x > 20) & (mp.map_x < 235) & (mp.map_y > 20) & (mp.map_y < 235)
    exact = (0.5 * mp.map_x + 0.2 * mp.map_y)[inner]
    for meth, tol in (("mipmap", 0.02), ("aniso", 0.02), ("supersample", 0.02)):
        out, _ = correct(img, m, v, meth)
        assert np.abs(out[inner] - exact).max() < tol, meth   # measured: mipmap 0.0015, aniso 3e-5, supersample 0.005


# -- ground truth: PSNR and straightness ----------------------------------------
@pytest.fixture(scope="module")
def texture_case():
    m = L.preset("equisolid", (384, 384))
    fn = S.smooth_texture(seed=3)
    fish, _ = S.render_fisheye(fn, m, ss=4)
    v = view_at_scale(m, "perspective", 1.0, fov_deg=100, yaw=25.0, pitch=10.0)
    ref = S.render_view(fn, v, ss=4)
    return m, fish, v, ref


def test_psnr_against_direct_view_at_1x(texture_case):
    """True lens, 1x: correction of the fisheye image vs the direct (analytic) perspective render."""
    m, fish, v, ref = texture_case
    got = {}
    for meth in ("nearest", "bilinear", "bicubic", "lanczos4", "mipmap", "bilinear_fixed"):
        out, ok = correct(fish, m, v, meth)
        assert ok.all()
        got[meth] = psnr(out, ref)
    # measured (304x304 view): nearest 30.9, bilinear 38.9, bicubic 47.7, lanczos4 48.7, mipmap 38.9,
    # bilinear_fixed 38.9 dB (supersample 38.4; uint8 fisheye + bilinear 38.9)
    assert got["bilinear"] > 37.5
    assert got["bicubic"] > 46.0 and got["lanczos4"] > 46.0
    assert got["nearest"] > 29.5 and got["nearest"] < got["bilinear"] - 5
    assert got["mipmap"] > 37.5 and got["bilinear_fixed"] > 37.5
    # the wrong lens (another family with the same image circle) is far worse
    wrong = L.preset("equidistant", (384, 384))
    assert psnr(correct(fish, wrong, v, "bilinear")[0], ref) < got["bilinear"] - 10  # measured 13.7 dB


def _band_lines(view, segs, sigma_px):
    """Radiance of straight 3D lines whose images in the perspective ``view`` are Gaussian bands of
    constant width ``sigma_px`` (one channel per line) and the lines' (a, b, c) with a u + b v + c = 0."""
    R, K = view.R, view.K
    lines = []
    for u1, v1, u2, v2 in segs:
        a = np.array([v2 - v1, -(u2 - u1)], float)
        a /= np.linalg.norm(a)
        lines.append((a[0], a[1], -(a[0] * u1 + a[1] * v1)))
    lines = np.array(lines)

    def fn(rays):
        q = rays @ R   # camera frame -> view frame
        z = q[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = K[0, 0] * q[:, 0] / z + K[0, 2]
            vv = K[1, 1] * q[:, 1] / z + K[1, 2]
            dist = u[:, None] * lines[:, 0] + vv[:, None] * lines[:, 1] + lines[:, 2]
            val = np.exp(-0.5 * (dist / sigma_px) ** 2)
        return np.where((z > 1e-6)[:, None], val, 0.0)

    return fn, lines


def _centroids(img, line, valid, half):
    """Sub-pixel centre of a band per column (mostly horizontal) or per row (mostly vertical)."""
    a, b, c = line
    h, w = img.shape
    horiz = abs(b) >= abs(a)
    n_out, n_in = (w, h) if horiz else (h, w)
    t = np.arange(n_out, dtype=float)
    centre = -(a * t + c) / b if horiz else -(b * t + c) / a
    lo = np.floor(centre - half).astype(int)
    k = np.arange(int(2 * half) + 3)
    idx = lo[:, None] + k[None, :]
    inside = (lo >= 0) & (idx[:, -1] < n_in)
    t, idx = t[inside].astype(int), idx[inside]
    prof = img[idx, t[:, None]] if horiz else img[t[:, None], idx]
    ok = valid[idx, t[:, None]].all(1) if horiz else valid[t[:, None], idx].all(1)
    cen = (prof * idx).sum(1) / prof.sum(1)
    pts = np.stack([t, cen], 1) if horiz else np.stack([cen, t], 1)
    return pts[ok]


def _line_residual(pts):
    c = pts.mean(0)
    _, _, vt = np.linalg.svd(pts - c)
    return (pts - c) @ vt[1]


@pytest.mark.parametrize("name", ["equisolid", pytest.param("kannala_brandt", marks=pytest.mark.slow),
                                  pytest.param("double_sphere", marks=pytest.mark.slow),
                                  pytest.param("ocamcalib", marks=pytest.mark.slow),
                                  pytest.param("paper_poly", marks=pytest.mark.slow)])
def test_straight_lines_come_out_straight(name):
    m = L.preset(name, (512, 512))
    v = view_at_scale(m, "perspective", 1.0, fov_deg=100, yaw=30.0)   # reaches ~75 deg off axis
    w, h = v.size
    segs = [(5, .2 * h, w - 5, .1 * h), (5, .55 * h, w - 5, .6 * h), (5, .95 * h, w - 5, .8 * h),
            (.1 * w, 5, .15 * w, h - 5), (.5 * w, 5, .45 * w, h - 5), (.9 * w, 5, .97 * w, h - 5)]
    sigma = 1.5
    fn, lines = _band_lines(v, segs, sigma)
    fish, _ = S.render_fisheye(fn, m, ss=4)
    out, ok = correct(fish, m, v, "bilinear")
    rms, mx, bias = [], [], []
    for i, ln in enumerate(lines):
        pts = _centroids(out[..., i], ln, ok, 4 * sigma)
        assert len(pts) > 0.8 * max(w, h)
        r = _line_residual(pts)
        rms.append(np.sqrt(np.mean(r ** 2)))
        mx.append(np.abs(r).max())
        bias.append(abs(np.mean(pts @ ln[:2] + ln[2])))
    # equisolid measured: rms <= 0.018, max <= 0.065, |mean offset from the true line| <= 0.018 px
    assert max(mx) <= 0.1
    assert max(rms) <= 0.03
    assert max(bias) <= 0.04
    # the same measurement on a correction whose principal point is 2 px off sees bent lines
    cx, cy = m.principal_point
    wrong = m.with_params(principal_point=(cx + 2.0, cy + 1.0))
    out_w, ok_w = correct(fish, wrong, v, "bilinear")
    r_w = [np.abs(_line_residual(_centroids(out_w[..., i], ln, ok_w, 4 * sigma))).max() for i, ln in enumerate(lines)]
    print(name, "rms", np.round(rms, 4), "max", np.round(mx, 4), "bias", np.round(bias, 4), "wrong", np.round(r_w, 3))
    assert max(r_w) > 0.4   # equisolid measured 0.56 px


# -- aliasing at 0.25x ----------------------------------------------------------
def test_antialiased_method_aliases_less_at_quarter_scale():
    """Rings of constant angular frequency 0.3 cycles per fisheye pixel (1.2 cycles per output pixel
    at 0.25x): entirely above the output Nyquist, so the ideal output is flat 0.5; any deviation is
    aliasing.  A 0.05 cycles/px grating (0.2 cycles per output pixel) checks the pass band."""
    m = L.preset("equidistant", (512, 512))
    f = m.params["f"]
    v = view_at_scale(m, "equirect", 0.25)
    d, _ = v.rays()
    region = build_map(m, v).valid & (np.arccos(np.clip(d[..., 2], -1, 1)) < m.theta_max - 0.05)
    fish, _ = S.render_fisheye(S.rings(0.3 * f), m, ss=4)
    dev = {}
    for meth in ("bilinear", "bicubic", "mipmap", "aniso", "supersample"):
        out, _ = correct(fish, m, v, meth)
        dev[meth] = float(np.sqrt(np.mean((out[region] - 0.5) ** 2)))
    # measured RMS alias: bilinear 0.223, bicubic 0.292, mipmap 0.005, aniso 0.049, supersample (box
    # filter) 0.059; the analytic box-filtered view itself 0.091 (box side lobes)
    assert dev["bilinear"] > 0.15
    assert dev["mipmap"] < 0.1 * dev["bilinear"]
    assert dev["aniso"] < 0.35 * dev["bilinear"]
    assert dev["supersample"] < 0.35 * dev["bilinear"]
    # pass band: contrast (RMS about 0.5) kept of a grating below the output Nyquist
    fn = S.rings(0.05 * f)
    fish, _ = S.render_fisheye(fn, m, ss=4)
    ref = S.render_view(fn, v, ss=8)
    c_ref = np.sqrt(np.mean((ref[region] - 0.5) ** 2))
    keep = {meth: np.sqrt(np.mean((correct(fish, m, v, meth)[0][region] - 0.5) ** 2)) / c_ref
            for meth in ("bilinear", "mipmap", "aniso", "supersample")}
    # measured: bilinear 1.04, mipmap 0.61 (trilinear over-blurs anisotropic footprints), aniso 0.85,
    # supersample 0.99
    assert keep["mipmap"] > 0.5
    assert keep["aniso"] > keep["mipmap"] + 0.15
    assert abs(keep["supersample"] - 1) < 0.05


# -- against a real Mitsuba render (scenes/) -------------------------------------
def test_psnr_against_mitsuba_reference_view(tmp_path):
    """Room scene, equisolid 256^2 fisheye and the direct 170^2 perspective render (64 spp, tent)."""
    render = pytest.importorskip("scenes.render")
    m = L.preset("equisolid", (256, 256))
    v = view_at_scale(m, "perspective", 1.0, fov_deg=90, yaw=20.0)
    rf = render.render_fisheye("room", m, spp=64, seed=0, out_dir=tmp_path / "f", use_cache=False)
    rv = render.render_view("room", v, lens=m, spp=64, seed=0, out_dir=tmp_path / "v", use_cache=False)
    fish = cv2.imread(str(rf["image.png"]), cv2.IMREAD_UNCHANGED).astype(np.float32) / 65535
    ref = cv2.imread(str(rv["image.png"]), cv2.IMREAD_UNCHANGED).astype(np.float32) / 65535
    got = {k: psnr(correct(fish, m, v, k)[0], ref) for k in ("nearest", "bilinear", "bicubic", "mipmap")}
    # measured: nearest 19.3, bilinear 22.5, bicubic 25.7, mipmap 22.5 dB (sharp 2 px lines at 256^2: the
    # fisheye's own pixel filter plus the interpolator's blur dominate)
    assert got["bilinear"] > 21.5 and got["mipmap"] > 21.5
    assert got["bicubic"] > got["bilinear"] + 2 and got["nearest"] < got["bilinear"]
    # pixel-for-pixel agreement: the same resampling shifted by a quarter pixel scores worse
    for du, dv in ((0.25, 0), (-0.25, 0), (0, 0.25), (0, -0.25)):
        u, vv = np.meshgrid(np.arange(v.width) + du, np.arange(v.height) + dv)
        x, y, ok = source_positions(m, v, u, vv)
        sh = cv2.remap(fish, np.where(ok, x, INVALID).astype(np.float32),
                       np.where(ok, y, INVALID).astype(np.float32), cv2.INTER_CUBIC)
        assert psnr(sh, ref) < got["bicubic"] - 1.5   # measured 23.3-23.6 vs 25.7 dB
    assert psnr(correct(fish, L.preset("equidistant", (256, 256)), v)[0], ref) < 10  # wrong lens: 7.3 dB


# -- every model, every view kind, against the analytic reference ----------------
_KINDS = (("perspective", dict(fov_deg=100, yaw=40.0)), ("equirect", {}), ("cylindrical", dict(vfov_deg=100)),
          ("cubemap", dict(face="front")))


@pytest.mark.parametrize("name", [n if n == "kannala_brandt" else pytest.param(n, marks=pytest.mark.slow)
                                  for n in L.MODELS])
def test_every_model_every_view_psnr(name):
    """256^2 fisheye of a smooth texture, 1x views, bilinear.  PSNR over pixels >= 1.7 deg inside the rim
    whose local magnification is <= 2: beyond that the fisheye itself has not resolved the texture (the
    orthographic lens compresses its rim 11x), which no resampling can undo."""
    m = L.preset(name, (256, 256), fov_deg=170.0 if name == "orthographic" else 185.0)
    fn = S.smooth_texture(seed=5)
    fish, _ = S.render_fisheye(fn, m, ss=4)
    got = {}
    for kind, kw in _KINDS:
        v = view_at_scale(m, kind, 1.0, **kw)
        ref = S.render_view(fn, v, ss=4)
        out, ok = correct(fish, m, v, "bilinear")
        d, _ = v.rays()
        inner = ok & (np.arccos(np.clip(d[..., 2], -1, 1)) < m.theta_max - 0.03) & (magnification(m, v) <= 2)
        assert inner.mean() > 0.3
        got[kind] = psnr(out, ref, inner)
    print(name, {k: round(float(p), 1) for k, p in got.items()})
    # measured: equisolid 32.0 / 32.6 / 33.3 / 34.8 dB (perspective / equirect / cylindrical / cubemap),
    # orthographic 35.3 / 31.8 / 33.6 / 38.4; every model's minimum >= 30.5
    assert min(got.values()) > 29.5


def test_mipmap_sparse_second_level_is_exact():
    """The sparse plan (second level sampled only where it is blended) gives the dense plan's output."""

    m = _lens("equisolid", (768, 768))
    v = view_at_scale(m, "perspective", 0.6, fov_deg=120)      # minified centre, magnified rim
    mp = build_map(m, v)
    img = _random_image(m)
    dense = _apply_mipmap(img, mp, _border(0, 3), sparse=False)
    sparse = _apply_mipmap(img, mp, _border(0, 3), sparse=True)
    n = mip_plan(mp, sparse=True)["idx"].size
    assert 32767 < n < 0.9 * mp.valid.size      # more than cv2.remap's 32767 rows: compact maps are 2-D
    assert np.array_equal(dense, sparse)
    assert np.array_equal(correct(img, m, v, "mipmap")[0], dense)
