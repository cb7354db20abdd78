"""The lit scenes (``office``, ``target``): exact line truth on every pose, lines
visible in the path-traced pixels, clutter off the room's axes, curved objects
outside the lines, the board's corners, and the baseline scenes unchanged.

Contrast (per truth sample ``p`` of a visible curve, unit normal ``n`` from
the polyline's tangent; the image is the render's linear grey clipped to
[0, 1], i.e. the PNG's range, sampled bilinearly and averaged over 7 points
from -1.5 to +1.5 px along the tangent to damp the path tracer's noise):

* a painted stripe (``kind == "stripe"``): ``|I(p) - (I(p + 2n) + I(p - 2n)) / 2|``;
* a step edge (``kind == "edge"``): ``|I(p + 2n) - I(p - 2n)|``.

Samples within 3 px of a curve end, 4 px of the image circle, or 3 px of
another line's curve (except a same-family, same-group step edge: the front
and back contours of one door frame are one visible edge) are left out.  The
test asserts the median per family >= 0.05.
"""
import itertools
import json
import os

import numpy as np
import pytest

from core import lens as L

mi = pytest.importorskip("mitsuba")
import scenes
from scenes import render as R
from scenes.library import BASELINE
from scenes.plugin import register

register()

SIZE = 192
SPP = 64
POSES = {"office": ["default", "axis", "corridor", "handheld"],
         "target": ["default", "axis", "corridor", "handheld"] + [f"tilt{i}" for i in range(8)]}


def _json(path):
    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def _lens():
    return L.preset("equidistant", image_size=(SIZE, SIZE), fov_deg=185.0)


def _render(name, pose, cache, spp=SPP, **params):
    res = R.render_fisheye(name, _lens(), pose=pose, spp=spp, seed=0, cache_dir=cache, scene_params=params)
    truth = _json(res["truth.json"])
    img = np.array(mi.Bitmap(os.fspath(res["image.exr"])), dtype=np.float32)
    return truth, img


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


def great_circle_residuals(truth, lens):
    """Max |ray . n| (rad) of each visible segment's unprojected points about its best plane
    through the origin (smallest singular vector)."""
    out = []
    for ln in truth["lines"]:
        for s in ln["segments"]:
            rays, ok = lens.unproject(np.asarray(s, float))
            rays = rays[ok]
            if len(rays) < 3:
                continue
            n = np.linalg.svd(rays, full_matrices=False)[2][-1]
            out.append(float(np.max(np.abs(rays @ n))))
    return np.asarray(out)


def _bilinear(img, x, y):
    import cv2
    return cv2.remap(img, x.astype(np.float32), y.astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


def curve_contrast(truth, img, scene, off=2.0):
    """Contrast samples (see the module doc) keyed by family and by group: two dicts of arrays."""
    from scipy.spatial import cKDTree
    gray = np.clip(img.mean(axis=2), 0.0, 1.0).astype(np.float32)
    kinds = {ln["id"]: (ln.get("kind", "stripe"), ln.get("group", "")) for ln in scene.lines}
    polys = [(ln, np.asarray(s, float)) for ln in truth["lines"] for s in ln["segments"] if len(s) >= 5]
    if not polys:
        return {}, {}
    allp = np.concatenate([p for _, p in polys])
    owner = np.concatenate([np.full(len(p), k) for k, (_, p) in enumerate(polys)])
    tree = cKDTree(allp)
    cx, cy, rc = truth["circle"]
    along = np.linspace(-1.5, 1.5, 7)
    fam, grp = {}, {}
    for k, (ln, P) in enumerate(polys):
        kind, group = kinds[ln["id"]]
        t = np.gradient(P, axis=0)
        t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
        nrm = np.stack([-t[:, 1], t[:, 0]], 1)
        arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(P, axis=0).T))]
        keep = (arc >= 3) & (arc <= arc[-1] - 3)
        keep &= np.hypot(P[:, 0] - cx, P[:, 1] - cy) <= rc - 4
        for i, near in enumerate(tree.query_ball_point(P, 3.0)):
            if not keep[i]:
                continue
            for j in near:
                o = polys[owner[j]][0]
                if owner[j] == k or (kind == "edge" and o["family"] == ln["family"]
                                     and kinds[o["id"]] == (kind, group)):
                    continue
                keep[i] = False
                break
        if not keep.any():
            continue
        Q, N, T = P[keep], nrm[keep], t[keep]

        def sample(d, Q=Q, N=N, T=T):
            X = Q[:, None, 0] + d * N[:, None, 0] + along[None] * T[:, None, 0]
            Y = Q[:, None, 1] + d * N[:, None, 1] + along[None] * T[:, None, 1]
            return _bilinear(gray, X, Y).mean(axis=1)

        ip, i0, im = sample(off), sample(0.0), sample(-off)
        c = np.abs(ip - im) if kind == "edge" else np.abs(i0 - 0.5 * (ip + im))
        fam.setdefault(ln["family"], []).append(c)
        grp.setdefault(group, []).append(c)
    return ({f: np.concatenate(v) for f, v in fam.items()}, {g: np.concatenate(v) for g, v in grp.items()})


# ---------------------------------------------------------------------------
# line truth: great circles, visible (every pose of both scenes)
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name,pose", [(n, p) for n, ps in POSES.items() for p in ps])
def test_truth_curves_are_great_circles_and_visible(name, pose, cache):
    lens = _lens()
    truth, img = _render(name, pose, cache)
    sc = scenes.build(name, px_per_rad=lens.pixels_per_radian())
    assert truth["render"]["integrator"] == "path max_depth=3 (area lights, diffuse surfaces)"
    res = great_circle_residuals(truth, lens)
    assert len(res) >= 50                          # measured 55..185 visible segments per pose
    assert res.max() <= 1e-6                       # measured max 1.33e-7 rad (truth rounded to 1e-5 px)
    fam, grp = curve_contrast(truth, img, sc)
    med = {f: float(np.median(v)) for f, v in fam.items() if len(v) >= 30}
    # measurable families (>= 30 clean samples): office 8 of 9 (5 at pose axis: the carton is
    # behind it; family 5, the cabinet's 0.44 m depth, never has 30 at 192^2), target all 5
    assert len(med) >= 5, med
    # measured at 192^2, 64 spp, equidistant 185 deg: office min 0.108 (family 2; families 0-8
    # 0.11-0.54), target min 0.072 (family 1 at tilt2; boards 0.58-0.79); the same statistic
    # on the noise alone (two seeds' difference) is 0.004-0.016
    assert min(med.values()) >= 0.05, med
    gmed = {g: float(np.median(v)) for g, v in grp.items() if len(v) >= 30}
    # per group (corner, door, baseboard, ceiling, grout, diagonal, light, tile, board, cabinet,
    # carton): measured min 0.045 (the room corners, lit by shading alone; baseboards far away
    # are 2 px tall)
    assert min(gmed.values()) >= 0.03, gmed


# ---------------------------------------------------------------------------
# office: path traced, clutter, curved objects
# ---------------------------------------------------------------------------
def _world_hits(res, truth):
    z = np.load(res["truth.npz"])
    Rw, c = np.asarray(truth["pose"]["R_world_from_cam"]), np.asarray(truth["pose"]["centre"])
    d = z["rays"].reshape(-1, 3).astype(float) @ Rw.T
    return c + d * z["depth"].reshape(-1, 1), z["valid"].ravel() & np.isfinite(z["depth"].ravel())


def test_office_is_path_traced_and_the_floor_is_lit_by_the_lights(cache):
    res = R.render_fisheye("office", _lens(), pose="corridor", spp=SPP, seed=0, cache_dir=cache)
    truth = _json(res["truth.json"])
    assert truth["render"]["integrator"].startswith("path max_depth=3")
    sc = scenes.build("office", px_per_rad=_lens().pixels_per_radian())
    assert sc.mitsuba_description({"type": "fisheye"})["integrator"] == {"type": "path", "max_depth": 3}
    img = np.array(mi.Bitmap(os.fspath(res["image.exr"])), dtype=np.float32).mean(axis=2).ravel()
    P, ok = _world_hits(res, truth)
    floor = ok & (np.abs(P[:, 1] - 1.5) < 1e-3)
    assert floor.sum() > 2000                      # measured 5618 floor pixels
    # no wall emits: an emitter-only render would leave the floor black
    lights = np.array([[w.c[0], w.c[2]] for w in sc.walls if w.material == "light"])
    dist = np.min(np.hypot(P[floor, 0, None] - lights[None, :, 0], P[floor, 2, None] - lights[None, :, 1]), 1)
    v = img[floor]
    bins = [np.median(v[(dist >= a) & (dist < a + 0.4)]) for a in (0.0, 0.4, 0.8, 1.2)]
    # floor radiance falls off with the distance to the nearest light (medians over the tiles'
    # pattern), bins of 0.4 m: measured 0.337, 0.303, 0.189, 0.178
    assert min(bins) > 0.05
    assert all(a > b for a, b in itertools.pairwise(bins))
    assert bins[0] > 1.4 * bins[-1]                # measured ratio 1.89


def test_clutter_families_are_off_the_room_axes(cache):
    truth, _ = _render("office", None, cache)
    sc = scenes.build("office")
    fams = sc.extra["clutter_families"]
    assert fams == truth["clutter_families"] == [4, 5, 6, 7, 8]
    for f in fams:
        d = np.asarray(truth["families"][str(f)])
        ang = np.degrees(np.arccos(np.clip(np.abs(np.eye(3) @ d), 0, 1)))
        # angle to the room's x, y, z (deg): cabinet 4: (25, 90, 65), 5: (65, 90, 25); carton
        # (14, -38, 22 deg) 6: (43.1, 77.0, 49.9), 7: (72.8, 17.2, 90.0), 8: (52.0, 79.0, 40.1)
        assert ang.min() >= 15.0, (f, ang)
        for ln in [L_ for L_ in truth["lines"] if L_["family"] == f]:
            u = np.subtract(ln["p1"], ln["p0"])
            assert abs(abs(u @ d) / np.linalg.norm(u) - 1) < 1e-9
    seen = {L_["family"] for L_ in truth["lines"] if L_["segments"]}
    assert {4, 6, 7, 8} <= seen                    # visible in the default view
    # without clutter: no clutter lines, no spheres
    bare = scenes.build("office", clutter=False)
    assert not bare.objects and not bare.extra["curved"]
    assert {ln["family"] for ln in bare.lines} == {0, 1, 2, 3}


def test_curved_objects_are_in_truth_but_not_lines(cache):
    lens = _lens()
    res = R.render_fisheye("office", lens, spp=SPP, seed=0, cache_dir=cache)
    truth = _json(res["truth.json"])
    img = np.clip(np.array(mi.Bitmap(os.fspath(res["image.exr"])), dtype=np.float32).mean(axis=2), 0, 1)
    curved = truth["curved"]
    assert [c["kind"] for c in curved] == ["sphere", "sphere"]
    Rw, C = np.asarray(truth["pose"]["R_world_from_cam"]), np.asarray(truth["pose"]["centre"])
    P0 = np.array([ln["p0"] for ln in truth["lines"]])
    P1 = np.array([ln["p1"] for ln in truth["lines"]])
    for cv in curved:
        c, r = np.asarray(cv["centre"]), cv["radius"]
        # no declared line enters a sphere (distance from the segment to its centre; the floor's
        # grout under the ball touches it: distance = r)
        u = P1 - P0
        t = np.clip(np.einsum("ij,ij->i", c - P0, u) / np.einsum("ij,ij->i", u, u), 0, 1)
        assert np.min(np.linalg.norm(P0 + t[:, None] * u - c, axis=1)) >= r * (1 - 1e-9)
        # its silhouette seen from the camera: a small circle of the view sphere, far from any
        # great circle (plane fit through the origin), and an edge in the image
        d = (c - C) @ Rw
        dist = np.linalg.norm(d)
        d /= dist
        a = np.arcsin(r / dist)
        e1 = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(d, e1)
        ph = np.linspace(0, 2 * np.pi, 180, endpoint=False)
        rays = np.cos(a) * d + np.sin(a) * (np.cos(ph)[:, None] * e1 + np.sin(ph)[:, None] * e2)
        n = np.linalg.svd(rays, full_matrices=False)[2][-1]
        assert np.max(np.abs(rays @ n)) > 0.02     # measured 0.086 (ball), 0.076 (globe) rad
        # contrast across the silhouette: outside minus inside, 2 px along the image radius from
        # the projected centre
        px, ok = lens.project(rays)
        cpx, _ = lens.project(d[None])
        rad = px - cpx
        rad /= np.linalg.norm(rad, axis=1, keepdims=True)
        ins, outs = px - 2 * rad, px + 2 * rad
        vi = _bilinear(img, ins[ok, 0][None], ins[ok, 1][None])[0]
        vo = _bilinear(img, outs[ok, 0][None], outs[ok, 1][None])[0]
        assert np.median(np.abs(vo - vi)) >= 0.05  # measured 0.45 (ball), 0.49 (globe)


# ---------------------------------------------------------------------------
# target: the board at OCamCalib-like poses
# ---------------------------------------------------------------------------
def test_target_board_corners_project_inside_where_visible(cache):
    lens = _lens()
    sc = scenes.build("target")
    tilts = sc.extra["tilt_poses"]
    t = np.array([v["tilt_deg"] for v in tilts.values()])
    o = np.array([v["off_axis_deg"] for v in tilts.values()])
    assert np.allclose(t, [10, 30, 45, 35, 50, 20, 40, 55], atol=1e-6)   # as built
    assert np.allclose(o, [5, 25, 40, 55, 60, 70, 75, 30], atol=1e-6)
    cx, cy, rc = lens.image_circle()
    n_vis = []
    for i in range(8):
        truth, img = _render("target", f"tilt{i}", cache)
        b = truth["boards"][0]
        vis = np.asarray(b["corners_visible"])
        px = np.array([[np.nan, np.nan] if p[0] is None else p for p in b["corners_px"]], float)
        Rw, C = np.asarray(truth["pose"]["R_world_from_cam"]), np.asarray(truth["pose"]["centre"])
        want, _ = lens.project((np.asarray(b["corners_world"]) - C) @ Rw)
        assert np.allclose(px[vis], want[vis], atol=1e-9)
        assert np.all(np.hypot(px[vis, 0] - cx, px[vis, 1] - cy) <= rc + 1e-6)
        assert np.all((px[vis] >= -0.5) & (px[vis] <= SIZE - 0.5))
        n_vis.append(int(vis.sum()))
        # light squares brighter than dark ones at the projected square centres
        g = np.clip(img.mean(axis=2), 0, 1)
        ns, nt = b["squares"]
        sq = b["square_size"]
        ii, jj = np.meshgrid(np.arange(ns), np.arange(nt))
        Rb = np.asarray(b["R_world_from_board"])
        P = np.asarray(b["centre"]) + np.stack([(ii.ravel() + 0.5 - ns / 2) * sq,
                                                (jj.ravel() + 0.5 - nt / 2) * sq], 1) @ Rb[:, :2].T
        q, okq = lens.project((P - C) @ Rw)
        okq &= np.hypot(q[:, 0] - cx, q[:, 1] - cy) < rc - 3
        v = _bilinear(g, q[okq, 0][None], q[okq, 1][None])[0]
        odd = ((ii.ravel() + jj.ravel()) % 2 == 1)[okq]
        assert v[odd].min() > v[~odd].max()
    # 48 inner corners; measured 48 visible at every pose (tilt6's board reaches 93 deg off axis,
    # its corners stay inside the 92.5 deg circle)
    assert min(n_vis) >= 40, n_vis


# ---------------------------------------------------------------------------
# the line-grid scenes are unchanged; the new scenes are registered
# ---------------------------------------------------------------------------
def _split_floats(text):
    """(the text with every float replaced by "#", the floats)."""
    import re
    pat = r"-?\d+\.\d+(?:e-?\d+)?"
    return re.sub(pat, "#", text), np.array([float(x) for x in re.findall(pat, text)])


@pytest.mark.parametrize("name", BASELINE)
def test_baseline_scenes_are_unchanged(name):
    """The shipped XML (written before the lit scenes) is what the builder writes now: same
    walls, textures, emitter-only integrator and sensor, character for character but for floats,
    which agree to 1e-12 (the shipped room/corridor/lines/darkroom files differ from a fresh
    export in the 17th digit of the stripe angle, on main too)."""
    from scenes.export import HERE, scene_xml
    sc = scenes.build(name)
    assert sc.integrator is None and not sc.objects
    assert sc.integrator_label() == "path max_depth=1 (emitters only)"
    assert all(w.material == "emitter" and "material" not in w.texture_spec() for w in sc.walls)
    with open(os.path.join(HERE, f"{name}.xml"), encoding="utf-8") as fh:
        shipped = fh.read()
    (a, fa), (b, fb) = _split_floats(scene_xml(name)), _split_floats(shipped)
    assert a == b
    assert np.allclose(fa, fb, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("argv", [["--scene", "office"], ["--scene", "target", "--pose", "tilt3"]])
def test_cli_renders_the_lit_scenes(argv, tmp_path):
    from harness.cli import main
    out = tmp_path / "out"
    assert main(["render", *argv, "--size", "96", "--spp", "4", "--no-cache", "--out", str(out)]) == 0
    truth = _json(out / "truth.json")
    assert truth["scene"] == argv[1] and truth["render"]["integrator"].startswith("path max_depth=3")
    assert any(L_["segments"] for L_ in truth["lines"]) and all("kind" in L_ for L_ in truth["lines"])
    assert mi.load_file(str(out / "scene.xml")) is not None


@pytest.mark.parametrize("name", ["office", "target"])
def test_lit_scenes_render_bit_identically(name, tmp_path):
    """The same lit scene, lens, pose, seed and settings give the same bytes: the emitters
    keep their declared order (``LOAD_OPTIONS``: no ``optimize`` merging, which reordered
    them from load to load), and two renders through the harness (fresh ``load_dict``
    each, no cache) are equal.  Before: max abs 0.4 - 1.0 at 16 spp, 64^2, box filter."""
    from scenes.geometry import LOAD_OPTIONS
    from scenes.sensors import fisheye_sensor
    assert LOAD_OPTIONS == {"optimize": False}
    lens = L.preset("equisolid", image_size=(64, 64), fov_deg=185.0)
    sc = R.resolve_scene(name, lens)
    sensor = fisheye_sensor(lens, R.resolve_pose(sc, None), R.render_settings(16, 0, "box"), None)
    lights = [f"wall_{i:03d}_{w.name}" for i, w in enumerate(sc.walls) if w.material == "light"]
    assert len(lights) >= 1
    for _ in range(3):
        scene = sc.mitsuba_scene(mi, sensor)   # held: its emitters die with it
        order = [str(e.get_shape().id()) for e in scene.emitters()]
        assert order == lights
    imgs = []
    for k in range(2):
        res = R.render_fisheye(name, lens, spp=16, seed=0, filter="box", deterministic=True,
                               use_cache=False, out_dir=str(tmp_path / f"r{k}"))
        imgs.append(np.array(mi.Bitmap(os.fspath(res["image.exr"])), dtype=np.float32))
    assert imgs[0].mean() > 0.05
    assert np.array_equal(imgs[0], imgs[1])
