"""Lens and sensor effects (scenes/effects.py): the pure functions on synthetic arrays, then renders
(room scene, equidistant 185 deg, <= 192 px, 4-16 spp) whose pixels must show each effect.

Every threshold has its measured value beside it.
"""
import json
import math

import cv2
import numpy as np
import pytest

from core import lens as L
from core.errors import UsageError
from scenes import effects as E

# ---------------------------------------------------------------------------
# settings and formats (no Mitsuba)
# ---------------------------------------------------------------------------


def test_every_effect_is_off_by_default():
    assert E.effect_settings() == {}
    assert E.effect_settings(**E.DEFAULTS) == {}
    assert E.effect_settings(blur="0,0", jpeg=None, shot_noise=None) == {}
    assert E.effect_settings(blur="0.5") == {"blur": [0.5, 0.5]}
    assert E.effect_settings(blur="0.5,2", jpeg=80.0) == {"blur": [0.5, 2.0], "jpeg": 80}
    assert E.format_lens("equisolid", 256, 185.0).to_dict() == L.preset("equisolid", (256, 256), 185.0).to_dict()


@pytest.mark.parametrize("kw", [
    {"housing": "blue"}, {"rim_width": -1}, {"rim_width": "wide"}, {"jpeg": 0}, {"jpeg": 101}, {"jpeg": 50.5},
    {"jpeg": True}, {"blur": "1,2,3"}, {"blur": "a"}, {"blur": [-1.0]}, {"blur": []}, {"chromatic": 0.2},
    {"bits": 12}, {"sensor_format": "square"}, {"exposure": 0}, {"full_well": -5}, {"read_noise": -1},
    {"shot_noise": "yes"}, {"reflection": math.nan}, {"sharpen": 1},
])
def test_bad_effect_values_are_usage_errors(kw):
    with pytest.raises(UsageError):
        E.effect_settings(**kw)


def test_sensor_format_rules():
    # cropped: R = 0.6 H; 748 x 480 -> 288 px (the urban photos: ~290), clipped top and bottom only
    crop = E.format_lens("equidistant", (748, 480), 185.0, "cropped")
    cx, cy, R = crop.image_circle()
    assert abs(R - 288.0) < 1e-9 and cy - R < -0.5 and cy + R > 480 - 0.5 and cx - R > 0 and cx + R < 747
    assert E.format_size(192, "cropped") == (192, 123) and E.format_size(192, "fullframe") == (192, 128)
    # fullframe: R = 1.02 hypot(W, H) / 2, the frame's corners inside the circle
    ff = E.format_lens("equisolid", 192, 185.0, "fullframe")
    cx, cy, R = ff.image_circle()
    assert ff.image_size == (192, 128) and math.hypot(cx + 0.5, cy + 0.5) < R
    E.check_format(ff, "fullframe")
    with pytest.raises(UsageError):
        E.check_format(L.preset("equisolid", (192, 128)), "fullframe")


# ---------------------------------------------------------------------------
# the pure effects on synthetic images
# ---------------------------------------------------------------------------
def _edge_sigma(row, x0, half=12):
    """Gaussian sigma of a step edge near x0: the second moment of the profile's derivative."""
    seg = row[x0 - half:x0 + half + 1].astype(np.float64)
    d = np.abs(np.diff(seg))
    x = np.arange(len(d)) + 0.5
    m = np.sum(d * x) / np.sum(d)
    return math.sqrt(np.sum(d * (x - m) ** 2) / np.sum(d))


def test_field_blur_edge_width_grows_with_field_angle():
    w = 257
    c = (w - 1) / 2
    xs = np.arange(w)
    img = np.repeat(((xs // 32) % 2).astype(np.float32)[None, :], w, 0)  # vertical edges every 32 px
    r, _ = E.radius_azimuth(img.shape, (c, c))
    theta_max = math.radians(92.5)
    theta = np.clip(r / 120.0, 0, 1) * theta_max
    out = E.field_blur(img, theta, theta_max, 0.5, 2.0)
    row = out[128]
    s_c, s_r = _edge_sigma(row, 128), _edge_sigma(row, 224)   # edges at x = 128 (r = 0.5) and 224 (r = 95.5)
    # wanted: 0.5 px at the centre, 0.5 + 1.5 * 95.5 / 120 = 1.69 px at x = 224 (+ pixel quantisation)
    assert abs(s_c - 0.5) < 0.1      # measured 0.48
    assert abs(s_r - 1.69) < 0.15    # measured 1.70
    assert s_r > 2.5 * s_c


def test_chromatic_aberration_scales_red_and_blue_about_the_centre():
    w, c, r0, s = 257, 128.0, 90.0, 0.01
    r, _ = E.radius_azimuth((w, w), (c, c))
    disc = np.clip(r0 - r + 0.5, 0, 1).astype(np.float32)      # area-antialiased disc of radius r0
    img = np.repeat(disc[..., None], 3, 2)
    out = E.chromatic_aberration(img, (c, c), s)
    radii = np.sqrt(out.reshape(-1, 3).sum(0) / np.pi)           # each channel's disc radius from its area
    assert abs(radii[1] - r0) < 0.01                              # green untouched
    assert abs((radii[0] - radii[1]) - s * r0) < 0.02            # red out by s r0 = 0.9 px (measured 0.900)
    assert abs((radii[1] - radii[2]) - s * r0) < 0.02            # blue in by 0.9 px


def test_housing_functions():
    shape, c, R = (200, 200, 3), (99.5, 99.5), 80.0
    r, _ = E.radius_azimuth(shape, c)
    out = r > R + 3
    assert np.all(E.housing_image(shape, c, R, "black", 0) == 0)
    grey = E.housing_image(shape, c, R, "grey", 0)
    tex = E.housing_image(shape, c, R, "textured", 0)
    assert 0.15 < grey[out].mean() < 0.35 and grey[out].std() > 0.03    # measured 0.23, 0.075
    assert tex[out].std() > grey[out].std()                             # measured 0.085 vs 0.075
    assert not np.array_equal(tex, E.housing_image(shape, c, R, "textured", 1))   # seeded
    m = E.rim_mask(r, R, 10)
    assert np.all(m[r < R - 5] == 1) and np.all(m[r > R + 5] == 0)
    img = np.ones(shape, np.float32) * (r < R)[..., None]
    h = E.housing(img, c, R, "grey", 10.0, 0.0, 0)
    assert np.array_equal(h[r < R - 5], img[r < R - 5])      # the scene is untouched inside the rim
    ring = E.reflection_ring(shape[:2], c, R, 10.0, 1.0, 0)
    assert R + 5 < r.ravel()[np.argmax(ring)] < R + 10 and ring.max() > 0.9


def test_sensor_noise_variance_is_poisson_plus_read():
    fw, read = 500.0, 5.0
    levels = np.array([0.05, 0.2, 0.8], np.float32)
    img = np.repeat(levels[:, None, None], 200 * 200, 1).reshape(3, 200, 200)
    out = E.sensor_noise(img, fw, True, read, seed=3)
    var = out.reshape(3, -1).var(1)
    want = levels / fw + (read / fw) ** 2
    assert np.all(np.abs(var / want - 1) < 0.03)                 # measured within 1 %
    assert np.all(np.abs(out.reshape(3, -1).mean(1) - levels) < 1e-3)


def test_quantise_and_jpeg_give_8_bit_levels():
    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.uniform(0, 1, (64, 64, 3)).astype(np.float32), (0, 0), 2)
    q = E.quantise(img, 8)
    assert np.all(np.abs(q * 255 - np.round(q * 255)) < 1e-4) and np.abs(q - img).max() <= 0.5 / 255 + 1e-6
    dec, buf = E.jpeg_roundtrip(img, 90)
    assert buf[:2] == b"\xff\xd8" and np.all(np.abs(dec * 255 - np.round(dec * 255)) < 1e-4)
    assert 0 < np.abs(dec - img).mean() < 0.02     # measured 0.0105 (random colours: chroma subsampled)


# ---------------------------------------------------------------------------
# renders
# ---------------------------------------------------------------------------
mi = pytest.importorskip("mitsuba")
from harness.cli import main
from harness.runner import suite as S
from harness.runner import tasks as T
from scenes import render as R
from scenes.plugin import register

register()

KW = {"spp": 16, "seed": 0, "use_cache": False}


def _load(path):
    a = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    return a[..., ::-1].astype(np.float32) / (65535.0 if a.dtype == np.uint16 else 255.0), a.dtype


def _truth(d):
    with open(d / "truth.json") as fh:
        return json.load(fh), np.load(d / "truth.npz")


@pytest.fixture(scope="module")
def lens192():
    return L.preset("equidistant", (192, 192))


@pytest.fixture(scope="module")
def clean192(lens192, tmp_path_factory):
    d = tmp_path_factory.mktemp("clean")
    R.render_fisheye("room", lens192, out_dir=d, **KW)
    return d


@pytest.fixture(scope="module")
def grey192(lens192, tmp_path_factory):
    d = tmp_path_factory.mktemp("grey")
    R.render_fisheye("room", lens192, out_dir=d, effects={"housing": "grey", "rim_width": 4}, **KW)
    return d


def test_cropped_circle_render_extends_past_top_and_bottom(tmp_path, capsys):
    out = tmp_path / "crop"
    assert main(["render", "--scene", "room", "--sensor-format", "cropped", "--size", "192", "--spp", "4",
                 "--no-cache", "--out", str(out)]) == 0
    img, _ = _load(out / "image.png")
    tj, z = _truth(out)
    cx, cy, R_ = tj["circle"]
    assert img.shape[:2] == (123, 192) and tj["lens"]["image_size"] == [192, 123]
    assert abs(R_ - 0.6 * 123) < 1e-6 and cy - R_ < -0.5 and cy + R_ > 123 - 0.5     # R = 73.8, cy = 61
    assert tj["render"]["effects"]["sensor_format"]["name"] == "cropped"
    mid = slice(int(cx) - 5, int(cx) + 6)
    for row in (0, 122):   # the top and bottom centre: inside the circle, scene content, not rim
        assert z["valid"][row, mid].all()
        assert img[row, mid].mean() > 0.2        # measured 0.34 (top), 0.38 (bottom): wall and lines
    assert not z["valid"][:, 0].any() and img[:, :2].max() == 0      # left/right of the circle: black
    # the truth lens is the rendered one: a line's truth curve lies on bright pixels
    pts = np.concatenate([np.asarray(s, float) for ln in tj["lines"] for s in ln["segments"] if len(s)])
    g = cv2.remap(img[..., 1], *pts.astype(np.float32).T, cv2.INTER_LINEAR)
    assert np.median(g) > 0.7                     # measured 0.87 (white lines on 0.15-0.34 walls)


def test_fullframe_render_has_no_rim_in_frame(tmp_path):
    lens = E.format_lens("equidistant", 192, 185.0, "fullframe")
    res = R.render_fisheye("room", lens, out_dir=tmp_path, effects={"sensor_format": "fullframe"}, spp=4, seed=0,
                           use_cache=False)
    img, _ = _load(res["image.png"])
    _, z = _truth(tmp_path)
    assert img.shape[:2] == (128, 192) and z["valid"].all()
    for corner in (img[:4, :4], img[:4, -4:], img[-4:, :4], img[-4:, -4:]):
        assert corner.min() > 0.1                # measured min 0.150 (the dimmest wall), means 0.15-0.57: no black rim
    with pytest.raises(UsageError):              # the format must be the lens's
        R.render_fisheye("room", L.preset("equidistant", (192, 128)), out_dir=tmp_path / "x",
                         effects={"sensor_format": "fullframe"}, spp=4, use_cache=False)


def test_grey_housing_is_lit_and_not_uniform(grey192, clean192, lens192, tmp_path):
    img, _ = _load(grey192 / "image.png")
    tj, z = _truth(grey192)
    tc, zc = _truth(clean192)
    cx, cy, R_ = lens192.image_circle()
    r, _ = E.radius_azimuth(img.shape, (cx, cy))
    outside = ~z["valid"] & (r > R_ + 3)
    assert outside.sum() > 8000                               # 8420 px
    assert img[outside].mean() >= 0.1                         # measured 0.256
    assert img[outside][:, 1].std() > 0.03                    # measured 0.077 (lit from one side, falling off)
    # the housing does not change the truth
    assert np.array_equal(z["valid"], zc["valid"]) and tj["lines"] == tc["lines"]
    assert tj["render"]["effects"]["params"]["housing"] == "grey" and tj["render"]["effects"]["housing_level"] == 0.3
    tex = R.render_fisheye("room", lens192, out_dir=tmp_path, spp=4, seed=0, use_cache=False,
                           effects={"housing": "textured", "rim_width": 4, "reflection": 0.8})
    ti, _ = _load(tex["image.png"])
    assert ti[outside][:, 1].std() > img[outside][:, 1].std()   # measured 0.166 vs 0.077


def test_jpeg_and_shot_noise_recorded_and_visible(grey192, lens192, tmp_path):
    eff = {"housing": "grey", "rim_width": 4, "shot_noise": True, "full_well": 200, "jpeg": 95}
    res = R.render_fisheye("room", lens192, out_dir=tmp_path, effects=eff, **KW)
    img, dtype = _load(res["image.png"])
    tj, _ = _truth(tmp_path)
    e = tj["render"]["effects"]
    assert e["params"]["jpeg"] == 95 and e["params"]["shot_noise"] is True and e["params"]["full_well"] == 200
    assert e["png_bits"] == 8 and "JPEG" in e["image_png"] and e["order"][-3:] == ["clip", "quantise", "jpeg"]
    assert dtype == np.uint8 and (tmp_path / "image.jpg").is_file()
    dec = cv2.imread(str(tmp_path / "image.jpg"))[..., ::-1].astype(np.float32) / 255
    assert np.array_equal(dec, img)                          # image.png holds the decoded JPEG pixels
    clean, _ = _load(grey192 / "image.png")
    cx, cy, R_ = lens192.image_circle()
    r, _ = E.radius_azimuth(img.shape, (cx, cy))
    g = clean[..., 1]
    var = []
    for lo, hi in ((0.1, 0.2), (0.3, 0.45)):                 # the smooth housing: two brightness bands
        m = (r > R_ + 4) & (g >= lo) & (g < hi)
        var.append(float((img - clean)[m].var()))
    # Poisson: var = mean / full well = 0.00086, 0.0017 (without JPEG measured 0.00086, 0.00169);
    # JPEG 95 smooths some of it: measured 0.00050, 0.00095
    assert 0.0003 < var[0] < 0.0009 and var[1] > 1.5 * var[0]


def test_blur_is_wider_at_the_rim(clean192, lens192, tmp_path):
    res = R.render_fisheye("room", lens192, out_dir=tmp_path, effects={"blur": "0.3,2.5"}, **KW)
    img, _ = _load(res["image.png"])
    clean, _ = _load(clean192 / "image.png")
    cx, cy, R_ = lens192.image_circle()
    r, _ = E.radius_azimuth(img.shape, (cx, cy))

    def grad(a):
        return np.hypot(np.diff(a[..., 1], axis=1)[:-1], np.diff(a[..., 1], axis=0)[:, :-1])

    rr = r[:-1, :-1]
    ratio = []
    for lo, hi in ((0.0, 0.3), (0.7, 0.9)):
        m = (rr >= lo * R_) & (rr < hi * R_)
        ratio.append(grad(img)[m].sum() / grad(clean)[m].sum())
    assert ratio[0] > 0.55 and ratio[1] < 0.35                  # measured 0.66 (sigma ~0.5) and 0.26 (~2.2 px)


def test_chromatic_offset_at_the_rim(lens192, tmp_path):
    s = 0.01
    res = R.render_fisheye("room", lens192, out_dir=tmp_path, effects={"chromatic": s}, **KW)
    img, _ = _load(res["image.png"])
    cx, cy, R_ = lens192.image_circle()
    h, w = img.shape[:2]
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    inside = np.hypot(x - cx, y - cy) < 0.95 * R_

    def err(ch, k):   # channel ch against green scaled by k about the principal point
        mx, my = (cx + (x - cx) / k).astype(np.float32), (cy + (y - cy) / k).astype(np.float32)
        g = cv2.remap(img[..., 1], mx, my, cv2.INTER_LINEAR)
        return float(np.mean((img[..., ch][inside] - g[inside]) ** 2))

    grid = np.linspace(0.97, 1.03, 121)
    for ch, sign in ((0, 1), (2, -1)):
        e = [err(ch, k) for k in grid]
        i = int(np.argmin(e))
        k = grid[i] + 0.5 * (e[i - 1] - e[i + 1]) / (e[i - 1] - 2 * e[i] + e[i + 1]) * (grid[1] - grid[0])
        # offset at the rim (R = 92.2 px): s R = 0.922 px; measured 0.9216 (red), -0.9216 (blue)
        assert abs((k - 1) * R_ - sign * s * R_) < 0.05


def test_effects_off_is_bit_identical_to_the_render_of_old(tmp_path):
    lens = L.preset("equisolid", (128, 128))
    kw = {"spp": 4, "seed": 1, "filter": "box", "deterministic": True, "noise": 0.01, "vignetting": 0.3}
    old = R.render_fisheye("room", lens, out_dir=tmp_path / "a", cache_dir=tmp_path / "c1", **kw)
    new = R.render_fisheye("room", lens, out_dir=tmp_path / "b", cache_dir=tmp_path / "c2", effects=dict(E.DEFAULTS),
                           **kw)
    assert old["key"] == new["key"]                          # same cache key: no "effects" in it
    for f in ("image.png", "image.exr", "truth.npz"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    ta, tb = _truth(tmp_path / "a")[0], _truth(tmp_path / "b")[0]
    ta["render"].pop("render_seconds"), tb["render"].pop("render_seconds")
    assert ta == tb and "effects" not in ta["render"]
    assert not (tmp_path / "b" / "image.jpg").exists()
    on = R.render_fisheye("room", lens, out_dir=tmp_path / "d", cache_dir=tmp_path / "c2", effects={"bits": 8}, **kw)
    assert on["key"] != old["key"]


@pytest.mark.parametrize("argv", [
    ["--housing", "blue"], ["--rim-width", "-1"], ["--jpeg", "0"], ["--jpeg", "101"], ["--blur", "1,2,3"],
    ["--blur", "x"], ["--sensor-format", "square"], ["--chromatic", "0.5"], ["--bits", "12"],
    ["--housing", "grey", "--view", "perspective"], ["--sensor-format", "cropped", "--lens-file", "x.json"],
])
def test_cli_bad_effect_is_one_line_and_exit_2(argv, tmp_path, capsys):
    rc = main(["render", "--size", "32", "--spp", "4", "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1 and err.startswith("error:"), err


def test_suite_keys_reach_the_task_and_its_render(tmp_path, monkeypatch):
    p = tmp_path / "s.toml"
    p.write_text('[render]\nsize = 64\nspp = 4\nhousing = "grey"\n'
                 '[[calibration]]\nscenes = ["room"]\nlenses = ["equidistant"]\nsolvers = ["paper"]\n'
                 'blur = [0.5, 2.0]\nsensor_format = "cropped"\njpeg = 90\n'
                 '[[calibration]]\nscenes = ["room"]\nlenses = ["equidistant"]\nsolvers = ["paper"]\n')
    tasks = S.expand(S.load_suite(str(p)))
    assert tasks[0]["housing"] == "grey" and tasks[0]["blur"] == [0.5, 2.0] and tasks[0]["jpeg"] == 90
    assert tasks[1]["housing"] == "grey" and "blur" not in tasks[1]
    for name in ("ci", "default"):           # built-in suites carry no effect keys: their tasks are those of old
        # (the default suite's realistic slice carries its conditions' effects by design)
        assert not any(set(t) & set(E.KEYS) for t in S.expand(S.load_suite(name)) if t["kind"] != "realistic")
    assert T.true_lens(tasks[0]).image_size == (64, 41)                # cropped: 64 x round(64 * 480 / 748)
    monkeypatch.setenv("HARNESS_RENDER_CACHE", str(tmp_path / "cache"))
    res = T.render(tasks[0])
    with open(res["truth.json"]) as fh:
        e = json.load(fh)["render"]["effects"]
    assert e["params"]["blur"] == [0.5, 2.0] and e["params"]["sensor_format"] == "cropped"
    assert T.image_key(tasks[0]) != T.image_key(tasks[1])
    bad = tmp_path / "bad.toml"
    bad.write_text('[render]\nrim_width = -2\n')
    with pytest.raises(UsageError, match=r"bad\.toml: \[render\] rim width"):
        S.load_suite(str(bad))
    bad.write_text('[[calibration]]\nscenes = ["room"]\njpeg = 500\n')
    with pytest.raises(UsageError, match=r"\[calibration\] jpeg"):
        S.load_suite(str(bad))


def test_exposure_clips_highlights_and_8_bit_quantises(clean192, lens192, tmp_path):
    res = R.render_fisheye("room", lens192, out_dir=tmp_path, effects={"exposure": 2.5, "bits": 8}, **KW)
    img, dtype = _load(res["image.png"])
    clean, _ = _load(clean192 / "image.png")
    assert dtype == np.uint8 and img.max() == 1.0
    sat, sat0 = float(np.mean(img[..., 1] >= 1.0)), float(np.mean(clean[..., 1] >= 1.0))
    assert sat > sat0 + 0.1                                # measured 0.34 vs 0.00: lines and their shoulders clip
    m = clean[..., 1] < 0.3                                # below the clip: the gain, to 8-bit precision
    assert np.abs(img[..., 1][m] - np.round(2.5 * clean[..., 1][m] * 255) / 255).max() < 1.01 / 255
