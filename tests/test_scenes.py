"""The scene library: declared 3D lines, poses, boards and clutter against renders."""
import json
import os

import cv2
import numpy as np
import pytest

from core import lens as L

mi = pytest.importorskip("mitsuba")
import scenes  # noqa: E402
from scenes import render as R  # noqa: E402
from scenes.export import HERE
from scenes.library import BASELINE
from scenes.measure import line_centre_errors  # noqa: E402
from scenes.plugin import register  # noqa: E402

register()


def _exr(path):
    return np.array(mi.Bitmap(os.fspath(path)), dtype=np.float32)


def _on_some_wall(sc, p, tol=1e-9):
    for w in sc.walls:
        q = np.asarray(p) - w.c
        if abs(q @ w.normal) > tol:
            continue
        s = q @ w.ea / (w.ea @ w.ea)
        t = q @ w.eb / (w.eb @ w.eb)
        if abs(s) <= 1 + 1e-9 and abs(t) <= 1 + 1e-9:
            return True
    return False


@pytest.mark.parametrize("name", list(scenes.SCENES))
def test_scene_lines_are_declared_on_walls(name):
    sc = scenes.build(name)
    assert len(sc.lines) >= (5 if name == "darkroom" else 10)   # darkroom: "a few" bright lines
    for Ln in sc.lines:
        p0, p1 = np.asarray(Ln["p0"]), np.asarray(Ln["p1"])
        assert np.all(np.isfinite(p0)) and np.linalg.norm(p1 - p0) > 0.1
        # the segment lies on a wall (centre lines of stripes / ribbons, checker edges)
        for a in (0.0, 0.37, 1.0):
            assert _on_some_wall(sc, p0 + a * (p1 - p0), tol=1e-6)
        if Ln["family"] >= 0:
            d = (p1 - p0) / np.linalg.norm(p1 - p0)
            assert abs(abs(d @ np.asarray(sc.families[str(Ln["family"])])) - 1) < 1e-9
    R_ = np.asarray(sc.pose["R_world_from_cam"])
    assert np.allclose(R_ @ R_.T, np.eye(3)) and np.linalg.det(R_) > 0
    eye = any("eye" in lay for w in sc.walls for lay in w.layers)
    for v in sc.variants.values():   # variants share the camera centre (stripes are symmetric from it)
        assert np.allclose(v["centre"], sc.pose["centre"]) or not eye   # target: no stripes, poses move


def test_room_pose_is_rotated_and_off_centre_with_an_axis_variant():
    sc = scenes.build("room")
    R_ = np.asarray(sc.pose["R_world_from_cam"])
    # the optical axis is along no room axis (min angle to an axis, degrees)
    ang = np.degrees(np.arccos(np.max(np.abs(R_[:, 2]))))
    assert ang > 15                                        # 27.3 deg for (17, -23, 11)
    assert np.linalg.norm(sc.pose["centre"]) > 1.0
    assert np.allclose(sc.variants["axis"]["R_world_from_cam"], np.eye(3))
    assert len(sc.lines) > 100 and {L_["family"] for L_ in sc.lines} == {0, 1, 2}


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")
    lens = L.preset("equisolid", image_size=(160, 160))
    out = {}
    for name in BASELINE:   # the lit scenes (path traced): tests/test_scenes_realistic.py
        res = R.render_fisheye(name, lens, spp=16, seed=0, cache_dir=cache,
                               out_dir=tmp_path_factory.mktemp(name))
        out[name] = (res, json.loads(open(res["truth.json"]).read()), _exr(res["image.exr"]))
    return lens, out


@pytest.mark.parametrize("name", BASELINE)
def test_every_scene_renders_with_truth(renders, name):
    lens, out = renders
    res, truth, img = out[name]
    assert truth["scene"] == name and img.shape == (160, 160, 3)
    assert sum(1 for L_ in truth["lines"] if L_["segments"]) >= 5
    # visible truth points lie on bright line pixels (stripe centres / ribbons / checker edges)
    pts = np.concatenate([np.asarray(s) for L_ in truth["lines"] for s in L_["segments"]])
    ui = np.clip(np.round(pts).astype(int), 0, 159)
    vals = img[ui[:, 1], ui[:, 0], 0]
    bg = np.median(img[..., 0][img[..., 0] > 0])
    if name == "checker":   # edges: half-way between the square colours on average
        assert 0.25 < np.median(vals) < 0.7              # measured 0.47
    else:
        assert np.median(vals) > bg + 0.3                # measured 0.49 (room) .. 0.97 above background


def test_lines_scene_has_occlusion_and_it_is_honoured(renders):
    lens, out = renders
    res, truth, img = out["lines"]
    split = [L_ for L_ in truth["lines"] if len(L_["segments"]) > 1]
    assert len(split) >= 3                                # bars cut by nearer ones: measured 17
    e, _ = line_centre_errors(img[..., 0], truth, half_window=3, exclusion=6, min_contrast=0.2)
    assert len(e) > 300                                  # measured 599 samples
    assert np.sqrt(np.mean(e ** 2)) < 0.05               # measured 0.026 px RMS (160^2, 16 spp)


def test_checker_boards_truth_matches_the_render(renders):
    lens, out = renders
    res, truth, img = out["checker"]
    g = img[..., 0]
    seen = 0
    for b in truth["boards"]:
        Rb = np.asarray(b["R_world_from_board"])
        ns, nt = b["squares"]
        sq = b["square_size"]
        # square centres in the board frame, checker parity, projected with the truth pose
        i, j = np.meshgrid(np.arange(ns), np.arange(nt))
        local = np.stack([(i.ravel() + 0.5 - ns / 2) * sq, (j.ravel() + 0.5 - nt / 2) * sq], 1)
        P = np.asarray(b["centre"]) + local @ Rb[:, :2].T
        Rw = np.asarray(truth["pose"]["R_world_from_cam"])
        px, ok = lens.project((P - np.asarray(truth["pose"]["centre"])) @ Rw)
        ok &= np.all((px > 2) & (px < 157), axis=1)
        if ok.sum() < 10:
            continue
        seen += 1
        v = cv2.remap(g, px[ok, 0].astype(np.float32)[None], px[ok, 1].astype(np.float32)[None],
                      cv2.INTER_LINEAR)[0]
        odd = ((i.ravel() + j.ravel()) % 2 == 1)[ok]
        assert v[odd].min() > v[~odd].max()              # every light square brighter than every dark one
        cw, cb = np.asarray(b["corners_world"]), np.asarray(b["corners_board"])
        assert np.allclose(np.asarray(b["centre"]) + cb @ Rb.T, cw) and np.all(cb[:, 2] == 0)
        vis = np.asarray(b["corners_visible"])
        assert len(b["corners_px"]) == (ns - 1) * (nt - 1) and vis.any()
    assert seen >= 4                                      # measured 6 boards in view


def test_darkroom_is_dark_with_a_dim_rim(renders):
    lens, out = renders
    res, truth, img = out["darkroom"]
    g = img[..., 0]
    cx, cy, Rc = truth["circle"]
    u, v = np.meshgrid(np.arange(160), np.arange(160))
    r = np.hypot(u - cx, v - cy)
    rim = g[(r > Rc - 4) & (r < Rc - 2)]
    assert 0.0 < np.median(rim) < 0.05                    # dim rim: measured 0.03
    assert np.median(g[r < Rc]) < 0.05                    # mostly dark: measured 0.03
    assert np.mean(g[r < Rc] > 0.3) < 0.2                 # measured 11 % of the disc above 0.3
    assert np.percentile(g[r < Rc], 99.5) > 0.7           # a few bright features: measured 1.0
    assert len(truth["curves"]) >= 10


def test_scene_xml_is_valid_for_every_scene(renders):
    lens, out = renders
    for name, (res, truth, img) in out.items():
        scene = mi.load_file(res["scene.xml"])
        assert len(scene.shapes()) == len(scenes.build(name).walls)


@pytest.mark.parametrize("name", list(scenes.SCENES))
def test_shipped_xml_files_load_and_are_current(name):
    """scenes/<name>.xml (python -m scenes.export) loads with plain mi.load_file and matches the builder."""
    import xml.etree.ElementTree as ET
    path = os.path.join(HERE, f"{name}.xml")
    scene = mi.load_file(path)
    sc = R.resolve_scene(name, L.preset("equidistant", image_size=(1024, 1024)))
    if name in BASELINE:   # Mitsuba merges the lit scenes' plain diffuse rectangles into meshes
        assert len(scene.shapes()) == len(sc.walls)
    assert type(scene.sensors()[0]).__name__ == "FisheyeSensor"
    specs = [json.loads(e.get("value")) for e in ET.parse(path).iter("string") if e.get("name") == "spec"]
    textured = [w for w in sc.walls if w.textured]   # plain walls have a float, not a linepattern
    assert len(specs) == len(textured)
    for got, w in zip(specs, textured):
        want = w.texture_spec()
        assert np.allclose(got["c"] + got["ea"] + got["eb"], want["c"] + want["ea"] + want["eb"])
        assert len(got["layers"]) == len(want["layers"])
        for a, b in zip(got["layers"], want["layers"]):
            assert a["kind"] == b["kind"]
            for k in ("start", "step", "angle", "width", "value"):
                if k in b:
                    assert a[k] == pytest.approx(b[k], rel=1e-9)
