"""The fisheye sensor and the renderer against exact ground truth.

Sizes are small (<= 256^2) and spp low; the measured value of every
threshold is noted beside it (equidistant 185 deg unless stated).
"""
import json
import os
import subprocess
import sys

import cv2
import numpy as np
import pytest

from core import lens as L
from core import views as V
from core.errors import UsageError

from .conftest import ROOT

mi = pytest.importorskip("mitsuba")
from harness.cli import main
from scenes import render as R  # noqa: E402
from scenes.geometry import Scene, Wall  # noqa: E402
from scenes.library import _box_walls
from scenes.measure import line_centre_errors  # noqa: E402
from scenes.plugin import register  # noqa: E402

register()

OUTPUTS = ("image.png", "image.exr", "truth.json", "truth.npz", "scene.xml")


def _exr(path):
    return np.array(mi.Bitmap(os.fspath(path)), dtype=np.float32)


def _rms(e):
    return float(np.sqrt(np.mean(np.square(e))))


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("render-cache")


@pytest.fixture(scope="module")
def room256(tmp_path_factory):
    lens = L.preset("equidistant", image_size=(256, 256))
    out = tmp_path_factory.mktemp("room256")
    res = R.render_fisheye("room", lens, spp=64, seed=0, out_dir=out, use_cache=False)
    return lens, res, json.loads(open(res["truth.json"]).read())


# ---------------------------------------------------------------------------
# line positions
# ---------------------------------------------------------------------------
def test_line_centres_match_truth_room256(room256):
    lens, res, truth = room256
    img = _exr(res["image.exr"])[..., 0]
    e, ids = line_centre_errors(img, truth, half_window=4, exclusion=7)
    assert len(e) > 400 and len(set(ids)) > 20          # measured 582 samples on 30 lines
    assert _rms(e) < 0.05                                # measured 0.012 px RMS (256^2, 64 spp)
    assert abs(float(np.mean(e))) < 0.01                 # measured 0.0009 px


@pytest.mark.parametrize("name", list(L.MODELS))
def test_line_centres_every_lens(name, tmp_path):
    """Every model of the zoo at 192^2, 16 spp; Kannala-Brandt with an off-centre principal point."""
    fov = 180.0 if name == "orthographic" else 185.0
    lens = L.preset(name, image_size=(192, 192), fov_deg=fov)
    if name == "kannala_brandt":
        lens = lens.with_params(principal_point=(105.3, 89.9))
    res = R.render_fisheye("room", lens, spp=16, seed=0, out_dir=tmp_path, use_cache=False)
    truth = json.loads(open(res["truth.json"]).read())
    e, ids = line_centre_errors(_exr(res["image.exr"])[..., 0], truth, half_window=4, exclusion=7)
    assert len(e) > 50                                   # measured 65 (paper_poly) .. 159 (ucm)
    assert _rms(e) < 0.05                                # measured 0.026 .. 0.030 px RMS


def test_line_centre_measurement_detects_a_shift(room256):
    """The measurement is sensitive: truth curves moved by 0.2 px along x give a larger error."""
    lens, res, truth = room256
    moved = json.loads(json.dumps(truth))
    for Ln in moved["lines"]:
        Ln["segments"] = [[[u + 0.2, v] for u, v in s] for s in Ln["segments"]]
    e, _ = line_centre_errors(_exr(res["image.exr"])[..., 0], moved, half_window=4, exclusion=7)
    assert _rms(e) > 0.1                                 # measured 0.14 px


# ---------------------------------------------------------------------------
# truth files
# ---------------------------------------------------------------------------
def test_outputs_and_truth_schema(room256):
    lens, res, truth = room256
    for f in OUTPUTS:
        assert os.path.isfile(res[f])
    png = cv2.imread(res["image.png"], cv2.IMREAD_UNCHANGED)
    assert png.dtype == np.uint16 and png.shape == (256, 256, 3)
    exr = _exr(res["image.exr"])
    assert np.max(np.abs(png[..., ::-1] / 65535.0 - np.clip(exr, 0, 1))) <= 0.5 / 65535 + 1e-7
    assert set(truth) >= {"scene", "lens", "pose", "circle", "render", "families", "lines"}
    assert L.from_dict(truth["lens"]) == lens
    assert truth["circle"] == pytest.approx(list(lens.image_circle()))
    for k in ("size", "spp", "seed", "filter", "sampler", "noise"):
        assert k in truth["render"]
    assert np.allclose(np.asarray(truth["pose"]["R_world_from_cam"]) @ np.asarray(truth["pose"]["R_world_from_cam"]).T, np.eye(3))
    vis = [L_ for L_ in truth["lines"] if L_["segments"]]
    assert len(vis) > 60                                 # measured 86 of 108 lines visible
    for L_ in vis:
        for s in L_["segments"]:
            step = np.hypot(*np.diff(np.asarray(s), axis=0).T)
            assert np.all(step <= 1.0 + 1e-9)            # <= 1 px spacing along the curve


def test_truth_curves_are_projections_of_the_3d_lines(room256):
    lens, res, truth = room256
    Rw = np.asarray(truth["pose"]["R_world_from_cam"])
    c = np.asarray(truth["pose"]["centre"])
    for L_ in truth["lines"][:40]:
        for s in L_["segments"]:
            rays, ok = lens.unproject(np.asarray(s))
            assert ok[1:-1].all()                          # ends may touch the FOV rim
            rays = rays[ok]
            # each pixel's ray lies in the plane through the camera centre and the 3D line
            p0, p1 = ((np.asarray(L_[k]) - c) @ Rw for k in ("p0", "p1"))
            n = np.cross(p0, p1)
            n /= np.linalg.norm(n)
            assert np.max(np.abs(rays @ n)) < 1e-6


def test_ray_map_is_the_lens_unproject(room256):
    lens, res, truth = room256
    z = np.load(res["truth.npz"])
    rays, valid, depth = z["rays"], z["valid"], z["depth"]
    assert rays.shape == (256, 256, 3) and valid.shape == depth.shape == (256, 256)
    ref, ok = lens.unproject(lens.pixel_grid())
    ref = ref.reshape(256, 256, 3)
    ok = ok.reshape(256, 256)
    both = valid & ok
    assert (valid != ok).sum() <= 8                      # measured 0 (float32 rim ties only)
    a = rays[both].astype(np.float64)
    ang = np.arctan2(np.linalg.norm(np.cross(a, ref[both]), axis=-1), np.sum(a * ref[both], -1))
    assert ang.max() < 2e-6                              # rad; measured 2.3e-7 (float32 sensor)
    # depth: the hit point is on the room's box (half extents 5, 4, 6)
    Rw = np.asarray(truth["pose"]["R_world_from_cam"])
    P = np.asarray(truth["pose"]["centre"]) + depth[both][:, None] * (rays[both] @ Rw.T)
    on_box = np.min(np.abs(np.abs(P) - np.array([5.0, 4.0, 6.0])), axis=1)
    assert np.max(on_box) < 1e-3                         # measured 1.2e-6 m


def test_pixels_outside_the_field_of_view_are_black(room256):
    lens, res, truth = room256
    img = _exr(res["image.exr"])
    cx, cy, Rc = truth["circle"]
    u, v = np.meshgrid(np.arange(256), np.arange(256))
    r = np.hypot(u - cx, v - cy)
    assert np.all(img[r > Rc + 1.5] == 0)                # beyond the tent filter's reach
    assert np.all(img[r < Rc - 1.5].max(-1) > 0.05)      # inside: every pixel sees a wall


# ---------------------------------------------------------------------------
# axes and reference views
# ---------------------------------------------------------------------------
def _marker_scene(pose):
    """Dark box with one bright square up-right of the camera's axis and a dim one to the left."""
    walls = []
    for w, _, _ in _box_walls((0, 0, 0), (6, 6, 6), 0.0):
        walls.append(w)
    R, c = np.asarray(pose["R_world_from_cam"]), np.asarray(pose["centre"])
    marks = {"bright": np.array([0.8, -0.5, 3.0]), "dim": np.array([-0.9, 0.2, 3.0])}
    for name, p in marks.items():
        centre = c + R @ p
        d = p / np.linalg.norm(p)
        # square patch facing the camera: a, b perpendicular to d, b x a = -d (towards the camera)
        a = np.cross([0.0, 1.0, 0.0], d)
        a /= np.linalg.norm(a)
        b = np.cross(d, a)
        size = 0.12
        walls.append(Wall(centre, R @ b * size, R @ a * size, bg=1.0 if name == "bright" else 0.3, name=name))
    return Scene("markers", walls, [], {}, pose, {}), marks


def _centroid(img, thr):
    ys, xs = np.nonzero(img > thr)
    w = img[ys, xs]
    return np.array([np.sum(xs * w), np.sum(ys * w)]) / np.sum(w)


def test_sensor_axes_agree_with_builtin_perspective(tmp_path):
    pose = {"R_world_from_cam": (np.asarray(R.resolve_scene("room").pose["R_world_from_cam"])).tolist(),
            "centre": [0.3, -0.2, 0.1]}
    sc, marks = _marker_scene(pose)
    lens = L.preset("equidistant", image_size=(160, 160))
    f = R.render_fisheye(sc, lens, pose=pose, spp=16, seed=0, out_dir=tmp_path / "f", use_cache=False)
    view = V.PerspectiveView(160, 160, fov_deg=90.0)
    p = R.render_view(sc, view, pose=pose, spp=16, seed=0, out_dir=tmp_path / "p", use_cache=False)
    fimg, pimg = _exr(f["image.exr"])[..., 0], _exr(p["image.exr"])[..., 0]
    want_f, _ = lens.project(marks["bright"][None])
    K = view.K
    want_p = (K @ (marks["bright"] / marks["bright"][2]))[:2]
    got_f, got_p = _centroid(fimg, 0.6), _centroid(pimg, 0.6)
    assert np.hypot(*(got_f - want_f[0])) < 0.3          # measured 0.12 px (fisheye, x right, y down)
    assert np.hypot(*(got_p - want_p)) < 0.3             # measured 0.07 px (built-in perspective)
    assert got_f[0] > 85 and got_f[1] < 75               # bright marker right of and above the centre
    # the dim marker (left, slightly down): the scene is asymmetric, a mirrored sensor would swap them
    u, v = np.meshgrid(np.arange(160), np.arange(160))
    far = np.hypot(u - got_f[0], v - got_f[1]) > 12
    dim = _centroid(np.where(far & (fimg > 0.2) & (fimg < 0.4), fimg, 0), 0.0)
    want_d, _ = lens.project(marks["dim"][None])
    assert np.hypot(*(dim - want_d[0])) < 0.5           # measured 0.14 px


@pytest.fixture(scope="module")
def persp_pair(tmp_path_factory, room256):
    lens, fres, _ = room256
    view = V.PerspectiveView(128, 128, yaw=25.0, pitch=10.0, roll=5.0, fov_deg=90.0)
    out = tmp_path_factory.mktemp("persp")
    pres = R.render_view("room", view, lens=lens, spp=64, seed=0, out_dir=out, use_cache=False)
    return lens, view, _exr(fres["image.exr"])[..., 0], _exr(pres["image.exr"])[..., 0], pres


def _psnr(a, b):
    return 10 * np.log10(1.0 / np.mean((a - b) ** 2))


def test_remap_with_true_lens_matches_direct_perspective(persp_pair):
    lens, view, fimg, pimg, _ = persp_pair
    rays, _ = view.rays()
    px, ok = lens.project(rays.reshape(-1, 3))
    assert ok.all()
    mx = px[:, 0].reshape(128, 128).astype(np.float32)
    my = px[:, 1].reshape(128, 128).astype(np.float32)

    def remap(dx=0.0, dy=0.0):
        return cv2.remap(fimg, mx + np.float32(dx), my + np.float32(dy), cv2.INTER_LINEAR)

    def blur(a):
        return cv2.GaussianBlur(a, (0, 0), 1.0)

    assert _psnr(remap(), pimg) > 23.0                   # measured 24.7 dB (256^2 fisheye -> 128^2, 90 deg)
    assert _psnr(blur(remap()), blur(pimg)) > 31.0       # measured 33.3 dB after a 1 px Gaussian
    # pixel-centre conventions: the best sub-pixel shift of the remap is zero
    shifts = [(dx, dy) for dx in (-0.1, -0.05, 0.0, 0.05, 0.1) for dy in (-0.1, -0.05, 0.0, 0.05, 0.1)]
    scores = [_psnr(blur(remap(dx, dy)), blur(pimg)) for dx, dy in shifts]
    assert shifts[int(np.argmax(scores))] == (0.0, 0.0)  # measured best at (0, 0)
    assert _psnr(remap(0.5, 0), pimg) < _psnr(remap(), pimg) - 3.0   # measured -5.9 dB at 0.5 px


def test_view_ray_map_equals_views_rays(persp_pair):
    lens, view, _, _, pres = persp_pair
    rays, _ = view.rays()
    got = np.load(pres["truth.npz"])["rays"]
    assert np.max(np.abs(got - rays)) < 1e-6             # measured 2.0e-7


@pytest.mark.parametrize("view", [V.EquirectView(96, 48, yaw=10.0, pitch=-5.0, fov_deg=200.0, vfov_deg=120.0),
                                  V.CylindricalView(80, 40, yaw=-20.0, fov_deg=185.0, vfov_deg=100.0)])
def test_panorama_sensors_equal_views_rays(view, tmp_path):
    res = R.render_view("room", view, spp=4, seed=0, out_dir=tmp_path, use_cache=False)
    rays, _ = view.rays()
    got = np.load(res["truth.npz"])["rays"]
    assert np.max(np.abs(got - rays)) < 2e-6             # measured 2.4e-7 (float32 sensor)
    img = _exr(res["image.exr"])
    assert img.shape[:2] == (view.height, view.width) and img.min() > 0.05


def test_equirect_matches_remapped_fisheye(tmp_path, room256):
    lens, fres, _ = room256
    view = V.EquirectView(128, 128, fov_deg=120.0, vfov_deg=120.0)
    res = R.render_view("room", view, lens=lens, spp=64, seed=0, out_dir=tmp_path, use_cache=False)
    rays, _ = view.rays()
    px, ok = lens.project(rays.reshape(-1, 3))
    rem = cv2.remap(_exr(fres["image.exr"])[..., 0], px[:, 0].reshape(128, 128).astype(np.float32),
                    px[:, 1].reshape(128, 128).astype(np.float32), cv2.INTER_LINEAR)
    eq = _exr(res["image.exr"])[..., 0]
    blur = lambda a: cv2.GaussianBlur(a, (0, 0), 1.0)  # noqa: E731
    assert _psnr(blur(rem), blur(eq)) > 34.0            # measured 38.6 dB (30.8 dB unblurred)


# ---------------------------------------------------------------------------
# determinism, cache, crop, XML, noise
# ---------------------------------------------------------------------------
def test_same_seed_gives_identical_bytes(tmp_path):
    lens = L.preset("equisolid", image_size=(128, 128))
    kw = dict(spp=16, seed=3, filter="box", sampler="independent", deterministic=True, use_cache=False)
    a = R.render_fisheye("room", lens, out_dir=tmp_path / "a", **kw)
    b = R.render_fisheye("room", lens, out_dir=tmp_path / "b", **kw)
    for f in ("image.png", "image.exr"):
        assert open(a[f], "rb").read() == open(b[f], "rb").read()
    kw["seed"] = 4
    c = R.render_fisheye("room", lens, out_dir=tmp_path / "c", **kw)
    assert open(a["image.png"], "rb").read() != open(c["image.png"], "rb").read()


def test_deterministic_needs_power_of_two_spp_and_box():
    with pytest.raises(UsageError):
        R.render_settings(spp=12, filter="box", sampler="independent", deterministic=True)
    with pytest.raises(UsageError):
        R.render_settings(spp=16, filter="tent", deterministic=True)
    with pytest.raises(UsageError):
        R.render_settings(spp=8, sampler="stratified")   # not a square


def test_cache_is_hit_on_the_second_call(tmp_path, cache):
    lens = L.preset("stereographic", image_size=(96, 96))
    a = R.render_fisheye("room", lens, spp=4, seed=0, cache_dir=cache, out_dir=tmp_path / "a")
    b = R.render_fisheye("room", lens, spp=4, seed=0, cache_dir=cache, out_dir=tmp_path / "b")
    assert a["cached"] is False and b["cached"] is True and a["key"] == b["key"]
    assert open(a["image.png"], "rb").read() == open(b["image.png"], "rb").read()
    assert json.load(open(a["truth.json"])) == json.load(open(b["truth.json"]))
    c = R.render_fisheye("room", lens, spp=4, seed=1, cache_dir=cache, out_dir=tmp_path / "c")
    assert c["cached"] is False and c["key"] != a["key"]
    assert not [f for f in os.listdir(cache) if f.startswith(".")]   # no temporary left behind


def test_crop_window_renders_the_same_pixels(tmp_path):
    lens = L.preset("equidistant", image_size=(128, 128))
    a = R.render_fisheye("room", lens, spp=64, seed=0, out_dir=tmp_path / "a", use_cache=False)
    b = R.render_fisheye("room", lens, spp=64, seed=0, out_dir=tmp_path / "b", use_cache=False,
                         crop=(30, 20, 50, 60))
    A, B = _exr(a["image.exr"]), _exr(b["image.exr"])
    assert np.all(B[:20] == 0) and np.all(B[:, 80:] == 0)
    inner = (slice(22, 78), slice(32, 78))
    assert np.mean(np.abs(A[inner] - B[inner])) < 0.015     # measured 0.0053 (sampling noise; mean 0.57)
    assert np.allclose(np.load(a["truth.npz"])["rays"], np.load(b["truth.npz"])["rays"], equal_nan=True)


def test_scene_xml_loads_and_renders_the_same(tmp_path):
    lens = L.preset("double_sphere", image_size=(96, 96))
    kw = dict(spp=16, seed=0, filter="box", sampler="independent", deterministic=True, use_cache=False)
    res = R.render_fisheye("room", lens, out_dir=tmp_path, **kw)
    scene = mi.load_file(res["scene.xml"])
    img = np.array(mi.render(scene, spp=16, seed=0))[..., :3]
    assert np.array_equal(img, _exr(res["image.exr"]))


def test_crop_scene_xml_renders_the_crop(tmp_path):
    """A crop render's scene.xml carries the crop window (one sensor description for both)."""
    lens = L.preset("equisolid", image_size=(96, 96))
    res = R.render_fisheye("checker", lens, spp=16, seed=0, filter="box", sampler="independent",
                           out_dir=tmp_path, use_cache=False, crop=(10, 20, 40, 30))
    img = np.array(mi.render(mi.load_file(res["scene.xml"]), spp=16, seed=0))[..., :3]
    assert img.shape == (30, 40, 3)
    assert np.array_equal(img, _exr(res["image.exr"])[20:50, 10:50])


@pytest.mark.parametrize("view", [V.PerspectiveView(48, 40, 10.0, -5.0, 3.0, fov_deg=100.0),
                                  V.EquirectView(64, 48, 0.0, 10.0, 0.0, fov_deg=185.0, vfov_deg=120.0)])
def test_view_scene_xml_loads_and_renders_the_same(view, tmp_path):
    """The reference view's scene.xml is written from the same sensor description as the render."""
    lens = L.preset("equidistant", image_size=(96, 96))
    res = R.render_view("room", view, lens=lens, spp=16, seed=0, filter="box", sampler="independent",
                        out_dir=tmp_path, use_cache=False)
    scene = mi.load_file(res["scene.xml"])
    img = np.array(mi.render(scene, spp=16, seed=0))[..., :3]
    assert np.array_equal(img, _exr(res["image.exr"]))


def test_noise_and_vignetting(tmp_path):
    lens = L.preset("equidistant", image_size=(128, 128))
    kw = dict(spp=16, seed=0, use_cache=False)
    clean = _exr(R.render_fisheye("room", lens, out_dir=tmp_path / "c", **kw)["image.exr"])
    noisy = _exr(R.render_fisheye("room", lens, out_dir=tmp_path / "n", noise=0.02, **kw)["image.exr"])
    vign = _exr(R.render_fisheye("room", lens, out_dir=tmp_path / "v", vignetting=0.5, **kw)["image.exr"])
    z = np.load(tmp_path / "c" / "truth.npz")
    inside = z["valid"]
    d = (noisy - clean)[inside & (clean.min(-1) > 0.1)]
    assert abs(float(d.std()) - 0.02) < 0.002              # measured 0.0200
    th = np.arctan2(np.hypot(z["rays"][..., 0], z["rays"][..., 1]), z["rays"][..., 2])
    ratio = vign[inside][:, 0] / np.maximum(clean[inside][:, 0], 1e-6)
    want = 1 - 0.5 * (th[inside] / lens.theta_max) ** 2
    assert np.max(np.abs(ratio - want)[clean[inside][:, 0] > 0.1]) < 1e-5


# ---------------------------------------------------------------------------
# sequences
# ---------------------------------------------------------------------------
def test_motion_sequence_moves_by_the_requested_pixels(tmp_path):
    lens = L.preset("equidistant", image_size=(96, 96))
    view = V.PerspectiveView(48, 48, fov_deg=80.0)
    res = R.render_sequence("room", lens, frames=3, axis="yaw", px_per_frame=0.1, view=view, spp=4,
                            seed=0, out_dir=tmp_path, use_cache=False)
    assert len(res["fisheye"]) == 3 and len(res["view"]) == 3
    seq = json.load(open(res["sequence.json"]))
    R0, R2 = (np.asarray(seq["poses"][k]["R_world_from_cam"]) for k in (0, 2))
    ang = np.arccos((np.trace(R0.T @ R2) - 1) / 2)
    assert ang * lens.pixels_per_radian() == pytest.approx(0.2, rel=1e-6)
    # the centre pixel's ray in frame 2 is where the image point 0.2 px to the right of centre was in frame 0
    t0, t2 = (json.load(open(os.path.join(r["dir"], "truth.json"))) for r in (res["fisheye"][0], res["fisheye"][2]))
    c = np.asarray(t0["pose"]["centre"])
    P = c + R2 @ np.array([0, 0, 5.0])
    u0, _ = lens.project(((P - c) @ R0)[None])
    cx, cy = lens.principal_point
    assert u0[0, 0] - cx == pytest.approx(0.2, abs=1e-3) and abs(u0[0, 1] - cy) < 1e-3
    for r in res["view"]:
        assert os.path.isfile(r["image.png"])


# ---------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------
def test_cli_render_writes_image_and_truth(tmp_path):
    env = dict(os.environ, HARNESS_RENDER_CACHE=str(tmp_path / "cache"))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "harness", "render", "--scene", "room", "--lens", "equisolid",
                        "--fov", "185", "--size", "96", "--spp", "4", "--seed", "0", "--out", str(out)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for f in ("image.png", "image.exr", "truth.json", "truth.npz"):
        assert (out / f).is_file()
    assert json.load(open(out / "truth.json"))["lens"]["model"] == "equisolid"


@pytest.mark.parametrize("argv", [
    ["--scene", "nope"], ["--lens", "nope"], ["--lens", "orthographic", "--fov", "190"],
    ["--size", "0"], ["--size", "-4"], ["--spp", "12", "--deterministic", "--filter", "box", "--sampler", "independent"],
    ["--spp", "0"], ["--view", "nope"], ["--view", "perspective", "--fov", "180"], ["--lens-file", "/nonexistent.json"],
    ["--frames", "0"], ["--frames", "2", "--motion", "spin:0.1"],
])
def test_cli_bad_input_is_one_line_and_exit_2(argv, tmp_path, capsys):
    # later options override the small defaults given first
    rc = main(["render", "--size", "32", "--spp", "4", "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("error:")


def test_cli_no_usable_llvm_or_variant(tmp_path):
    env = dict(os.environ, HARNESS_VARIANT="cuda_ad_rgb", CUDA_VISIBLE_DEVICES="")
    r = subprocess.run([sys.executable, "-m", "harness", "render", "--size", "32", "--spp", "4",
                        "--out", str(tmp_path)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    if r.returncode == 0:
        pytest.skip("cuda_ad_rgb works here")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    env = {k: v for k, v in os.environ.items() if k != "DRJIT_LIBLLVM_PATH"}
    env["HARNESS_LLVM_SEARCH_PATH"] = str(tmp_path)
    r = subprocess.run([sys.executable, "-m", "harness", "render", "--out", str(tmp_path)], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr


# ---------------------------------------------------------------------------
# slow tier (make test-slow)
# ---------------------------------------------------------------------------
@pytest.mark.slow
def test_line_centres_room512_tent_beats_box(tmp_path):
    lens = L.preset("equidistant", image_size=(512, 512))
    rms = {}
    for filt in ("tent", "box"):
        res = R.render_fisheye("room", lens, spp=64, seed=0, filter=filt, out_dir=tmp_path / filt, use_cache=False)
        truth = json.loads(open(res["truth.json"]).read())
        e, _ = line_centre_errors(_exr(res["image.exr"])[..., 0], truth, half_window=4, exclusion=7)
        assert len(e) > 5000                             # measured 7855 samples on 84 lines
        rms[filt] = _rms(e)
    assert rms["tent"] < 0.02                            # measured 0.0106 px RMS
    assert rms["box"] > 1.5 * rms["tent"]                # measured 0.0220 px (box pixel-locks)


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["room", "checker", "corridor", "lines", "darkroom"])
def test_cli_every_scene_and_every_lens(scene, tmp_path, capsys):
    for name in L.MODELS:
        fov = "180" if name == "orthographic" else "185"
        out = tmp_path / name
        rc = main(["render", "--scene", scene, "--lens", name, "--fov", fov, "--size", "128", "--spp", "4",
                   "--no-cache", "--out", str(out)])
        assert rc == 0
        truth = json.load(open(out / "truth.json"))
        assert truth["lens"]["model"] == name and any(L_["segments"] for L_ in truth["lines"])
        assert cv2.imread(str(out / "image.png"), cv2.IMREAD_UNCHANGED).max() > 10000


@pytest.mark.parametrize("view", [V.PerspectiveView(64, 48, yaw=20.0, pitch=-10.0, roll=7.0, fov_deg=100.0),
                                  V.EquirectView(90, 60, yaw=-15.0, pitch=5.0, fov_deg=360.0, vfov_deg=150.0),
                                  V.CylindricalView(70, 50, roll=4.0, fov_deg=200.0, vfov_deg=110.0)])
def test_view_project_inverts_view_rays(view):
    rays, _ = view.rays()
    px, ok = R.view_project(view, rays.reshape(-1, 3))
    u, v = np.meshgrid(np.arange(view.width), np.arange(view.height))
    assert ok.all()
    assert np.max(np.abs(px - np.stack([u.ravel(), v.ravel()], 1))) < 1e-9


def test_line_centres_in_the_perspective_reference_view(persp_pair):
    lens, view, _, pimg, pres = persp_pair
    truth = json.loads(open(pres["truth.json"]).read())
    e, ids = line_centre_errors(pimg, truth, half_window=4, exclusion=7)
    assert len(e) > 60                                   # measured 108 samples on 12 lines (128^2, 90 deg)
    assert _rms(e) < 0.05                                # measured 0.018 px RMS (equirect 360x180, 256x128: 0.025)
