"""Render fisheye images and reference views with their ground truth.

Outputs of :func:`render_fisheye` (in ``out_dir``):

``image.png``   16-bit RGB, linear radiance in [0, 1] scaled to 65535
``image.exr``   the same float image (before quantisation)
``truth.json``  scene, lens (foundation schema), pose, image circle, render
                settings, line families and every 3D line with its visible
                image curve(s) (``segments``: polylines at <= 1 px spacing of
                ``lens.project`` of points on the segment, occlusion tested
                by ray casting)
``truth.npz``   ``rays`` (H, W, 3) float32 unit rays in the camera frame from
                the sensor's own ray function at pixel centres, ``valid``
                (H, W) bool, ``depth`` (H, W) float32 distance along the ray
                to the first hit (NaN outside the field of view)
``scene.xml``   the scene as Mitsuba XML (loads outside the harness once
                :func:`scenes.plugin.register` has run)

Renders are cached (:mod:`scenes.cache`) under a hash of everything that
determines them.
"""
from __future__ import annotations

import json
import math
import os
import time
from xml.sax.saxutils import quoteattr

import numpy as np

from core import views as V
from core.errors import UsageError
from core.geometry import rotation
from scenes import cache as _cache
from scenes.geometry import Scene, pose_arrays
from scenes.library import SCENES, build
from scenes.plugin import register, to_world_matrix, variant_name

#: bumped whenever a change alters rendered pixels or truth (part of the cache key)
RENDER_VERSION = 2

FILTERS = ("tent", "box", "gaussian")
SAMPLERS = ("stratified", "independent")
OUTPUTS = ("image.png", "image.exr", "truth.json", "truth.npz", "scene.xml")


# ---------------------------------------------------------------------------
# settings
# ---------------------------------------------------------------------------
def is_pow2(n: int) -> bool:
    return n > 0 and (n & (n - 1)) == 0


def render_settings(spp=64, seed=0, filter="tent", sampler="stratified", noise=0.0,
                    vignetting=0.0, deterministic=False) -> dict:
    """Validated render settings (UsageError on bad input).

    ``tent`` + ``stratified`` (the default) gives unbiased line positions;
    ``deterministic=True`` requires the ``box`` filter and a power-of-two spp
    (bit-identical bytes across runs).  ``stratified`` needs a square spp.
    ``noise`` is the std of additive Gaussian sensor noise (image units,
    seeded by ``seed``); ``vignetting`` ``a`` multiplies the image by
    ``1 - a (theta / theta_max)^2``.
    """
    try:
        spp, seed = int(spp), int(seed)
    except (TypeError, ValueError):
        raise UsageError("spp and seed must be integers") from None
    if spp <= 0:
        raise UsageError(f"spp must be positive, got {spp}")
    if seed < 0:
        raise UsageError(f"seed must be >= 0, got {seed}")
    if filter not in FILTERS:
        raise UsageError(f"unknown filter {filter!r}; valid: {', '.join(FILTERS)}")
    if sampler not in SAMPLERS:
        raise UsageError(f"unknown sampler {sampler!r}; valid: {', '.join(SAMPLERS)}")
    if deterministic and not is_pow2(spp):
        raise UsageError(f"deterministic renders need a power-of-two spp, got {spp}")
    if deterministic and filter != "box":
        raise UsageError("deterministic renders need the box filter (tent/gaussian splats are "
                         "order-dependent at ~1e-6)")
    if sampler == "stratified" and math.isqrt(spp) ** 2 != spp:
        raise UsageError(f"the stratified sampler needs a square spp (4, 16, 64, 256, ...), got {spp}")
    if not (0.0 <= float(noise) < 1.0):
        raise UsageError(f"noise must be in [0, 1), got {noise}")
    if not (0.0 <= float(vignetting) < 1.0):
        raise UsageError(f"vignetting must be in [0, 1), got {vignetting}")
    return {"spp": spp, "seed": seed, "filter": filter, "sampler": sampler,
            "noise": float(noise), "vignetting": float(vignetting),
            "deterministic": bool(deterministic)}


def px_per_rad(lens) -> float:
    """Pixels per radian of ``lens`` at its principal point (mean over azimuths)."""
    t = 1e-3
    phi = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    d = np.stack([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.full(8, np.cos(t))], 1)
    px, ok = lens.project(d)
    cx, cy = lens.principal_point
    return float(np.mean(np.hypot(px[:, 0] - cx, px[:, 1] - cy)) / t)


def resolve_scene(scene, lens=None, scene_params=None) -> Scene:
    """A :class:`Scene` from a name (built for ``lens``) or a Scene (returned as is)."""
    if isinstance(scene, Scene):
        return scene
    if scene not in SCENES:
        raise UsageError(f"unknown scene {scene!r}; valid: {', '.join(SCENES)}")
    params = dict(scene_params or {})
    if lens is not None:
        params.setdefault("px_per_rad", px_per_rad(lens))
    return build(scene, **params)


def resolve_pose(scene: Scene, pose):
    if pose is None or isinstance(pose, str):
        try:
            return scene.pose_named(pose)
        except KeyError:
            raise UsageError(f"scene {scene.name} has no pose {pose!r}; valid: "
                             f"{', '.join(['default', *scene.variants])}") from None
    R, c = pose_arrays(pose)
    if R.shape != (3, 3) or c.shape != (3,) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) \
            or np.linalg.det(R) < 0:
        raise UsageError("pose needs a 3x3 rotation R_world_from_cam and a 3-vector centre")
    return {"R_world_from_cam": R.tolist(), "centre": c.tolist()}


# ---------------------------------------------------------------------------
# sensors
# ---------------------------------------------------------------------------
def _film(mi, size, filt, crop=None):
    f = {"type": "hdrfilm", "width": int(size[0]), "height": int(size[1]),
         "pixel_format": "rgb", "rfilter": {"type": filt}}
    if crop is not None:
        x, y, w, h = crop
        f.update(crop_offset_x=int(x), crop_offset_y=int(y), crop_width=int(w), crop_height=int(h))
    return f


def fisheye_sensor_dict(mi, lens, pose, settings, crop=None) -> dict:
    R, c = pose_arrays(pose)
    return {"type": "fisheye", "lens": json.dumps(lens.to_dict()),
            "to_world": mi.ScalarTransform4f(to_world_matrix(R, c).tolist()),
            "film": _film(mi, lens.image_size, settings["filter"], crop),
            "sampler": {"type": settings["sampler"], "sample_count": settings["spp"]}}


def fisheye_sensor_xml(lens, pose, settings) -> str:
    R, c = pose_arrays(pose)
    m = " ".join(f"{v:.17g}" for v in to_world_matrix(R, c).ravel())
    w, h = lens.image_size
    return "\n".join([
        '    <sensor type="fisheye">',
        f'        <string name="lens" value={quoteattr(json.dumps(lens.to_dict()))}/>',
        f'        <transform name="to_world"><matrix value="{m}"/></transform>',
        f'        <sampler type="{settings["sampler"]}"><integer name="sample_count" value="{settings["spp"]}"/></sampler>',
        f'        <film type="hdrfilm"><integer name="width" value="{w}"/><integer name="height" value="{h}"/>'
        f'<string name="pixel_format" value="rgb"/><rfilter type="{settings["filter"]}"/></film>',
        '    </sensor>'])


def _render(mi, mscene, settings):
    import drjit as dr
    img = mi.render(mscene, spp=settings["spp"], seed=settings["seed"])
    arr = np.array(img, dtype=np.float32)
    dr.sync_thread()
    return arr


# ---------------------------------------------------------------------------
# truth
# ---------------------------------------------------------------------------
def sensor_ray_map(mi, mscene, size, R_world_from_cam, crop=None):
    """Rays at all pixel centres from the scene's sensor (camera frame, float32) and depth."""
    import drjit as dr
    w, h = size
    x0, y0, cw, ch = crop if crop is not None else (0, 0, w, h)
    # every film pixel, expressed as the crop-relative position sample the sensor expects
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pos = mi.Point2f(((uu.ravel() + 0.5 - x0) / cw).astype(np.float32),
                     ((vv.ravel() + 0.5 - y0) / ch).astype(np.float32))
    sensor = mscene.sensors()[0]
    n = w * h
    ray, weight = sensor.sample_ray(mi.Float(np.zeros(n, np.float32)), mi.Float(np.full(n, 0.5, np.float32)),
                                    pos, mi.Point2f(0.5, 0.5))
    si = mscene.ray_intersect(ray)
    d = np.stack([np.array(ray.d.x), np.array(ray.d.y), np.array(ray.d.z)], 1).astype(np.float64)
    wv = np.array(weight.x if hasattr(weight, "x") else weight).ravel()
    valid = np.broadcast_to(wv > 0, (n,)).copy()
    t = np.array(si.t, dtype=np.float64)
    dr.sync_thread()
    dcam = d @ np.asarray(R_world_from_cam, float)          # R^T d
    dcam[~valid] = np.nan
    depth = np.where(valid & np.isfinite(t), t, np.nan)
    return (dcam.reshape(h, w, 3).astype(np.float32), valid.reshape(h, w),
            depth.reshape(h, w).astype(np.float32))


def occluded(mi, mscene, centre, points, rel_eps=1e-4):
    """True where the segment from ``centre`` to a world point hits something first."""
    import drjit as dr
    v = np.asarray(points, float) - np.asarray(centre, float)
    dist = np.linalg.norm(v, axis=1)
    d = v / dist[:, None]
    o = np.broadcast_to(np.asarray(centre, np.float32), d.shape)
    ray = mi.Ray3f(mi.Point3f(*[o[:, i].astype(np.float32) for i in range(3)]),
                   mi.Vector3f(*[d[:, i].astype(np.float32) for i in range(3)]))
    ray.maxt = mi.Float((dist * (1 - rel_eps) - rel_eps).astype(np.float32))
    hit = np.array(mscene.ray_intersect_preliminary(ray).is_valid())
    dr.sync_thread()
    return hit


def _project_world(lens, R, c, P):
    """Project world points through a posed lens: (pixels (N, 2), valid)."""
    return lens.project((np.asarray(P, float) - c) @ R)


def sample_line_curves(project, P0, P1, max_step=1.0, n0=129, max_iter=30, bounds=None,
                       max_points=4_000_000):
    """Points on 3D segments ``(P0[i], P1[i])`` whose projections are <= ``max_step``
    px apart wherever both neighbours are valid, refined at visibility changes.

    ``project(P (N, 3)) -> (px (N, 2), valid (N,))``; all segments are refined
    together (one projection per iteration).  With ``bounds = (w, h)`` only
    intervals whose chord's bounding box meets the image (2 px margin) are
    refined (a perspective projection runs off to infinity).  Returns a list
    of ``(lam (n,), px (n, 2), valid (n,))`` per segment, sorted along it.
    """
    P0, P1 = np.asarray(P0, float).reshape(-1, 3), np.asarray(P1, float).reshape(-1, 3)
    m = len(P0)
    lid = np.repeat(np.arange(m), n0)
    lam = np.tile(np.linspace(0.0, 1.0, n0), m)
    for _ in range(max_iter + 1):
        order = np.lexsort((lam, lid))
        lid, lam = lid[order], lam[order]
        px, ok = project(P0[lid] + lam[:, None] * (P1 - P0)[lid])
        same = lid[:-1] == lid[1:]
        step = np.hypot(*np.diff(px, axis=0).T)
        both = ok[:-1] & ok[1:]
        long_ = both & ~(step <= max_step)
        if bounds is not None:
            w, h = bounds
            lo, hi = np.minimum(px[:-1], px[1:]), np.maximum(px[:-1], px[1:])
            long_ &= (hi[:, 0] >= -2.5) & (lo[:, 0] <= w + 1.5) & (hi[:, 1] >= -2.5) & (lo[:, 1] <= h + 1.5)
        bad = same & (long_ | ((ok[:-1] != ok[1:]) & (np.diff(lam) > 1e-7)))
        if not np.any(bad) or _ == max_iter:
            break
        if len(lam) + int(bad.sum()) > max_points:
            raise RuntimeError(f"line sampling needs more than {max_points} points")
        lam = np.concatenate([lam, 0.5 * (lam[:-1][bad] + lam[1:][bad])])
        lid = np.concatenate([lid, lid[:-1][bad]])
    cuts = np.searchsorted(lid, np.arange(m + 1))
    return [(lam[a:b], px[a:b], ok[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]


def _runs(mask):
    """(start, stop) index pairs of the runs of True in a 1-D mask."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    dm = np.diff(m)
    return list(zip(np.nonzero(dm == 1)[0], np.nonzero(dm == -1)[0]))


def line_truth(mi, mscene, scene: Scene, project, centre, image_size, max_step=1.0):
    """Every line of the scene with its visible image polylines (``segments``).

    A sample is visible when it projects inside the image (and the field of
    view) and the segment from the camera centre to its 3D point hits
    nothing first (one batched ray cast for all lines).
    """
    w, h = image_size
    samples = []
    if not scene.lines:
        return []
    P0 = np.array([Ln["p0"] for Ln in scene.lines], float)
    P1 = np.array([Ln["p1"] for Ln in scene.lines], float)
    for p0, p1, (lam, px, ok) in zip(P0, P1, sample_line_curves(project, P0, P1, max_step,
                                                                  bounds=image_size)):
        inside = ok & (px[:, 0] >= -0.5) & (px[:, 0] <= w - 0.5) & (px[:, 1] >= -0.5) & (px[:, 1] <= h - 0.5)
        samples.append((p0, p1, lam, px, inside))
    pts = [p0 + lam[m][:, None] * (p1 - p0) for p0, p1, lam, _, m in samples]
    allp = np.concatenate(pts) if pts else np.zeros((0, 3))
    hidden = occluded(mi, mscene, centre, allp) if len(allp) else np.zeros(0, bool)
    out, k = [], 0
    for Ln, (p0, p1, lam, px, inside) in zip(scene.lines, samples):
        vis = inside.copy()
        n = int(inside.sum())
        vis[inside] = ~hidden[k:k + n]
        k += n
        # a jump longer than the sampling allows is a seam of a panorama: split there
        if len(px) > 1:
            jump = np.r_[np.hypot(*np.diff(px, axis=0).T) > 4 * max_step, False]
            vis_split = vis & ~np.r_[False, jump[:-1]]
        else:
            vis_split = vis
        segs = [px[a:b].round(5).tolist() for a, b in _runs(vis_split) if b - a >= 2]
        out.append({"id": Ln["id"], "family": Ln["family"], "p0": p0.tolist(),
                    "p1": p1.tolist(), "segments": segs})
    return out


def _postprocess(img, rays, valid, lens, settings):
    """Vignetting and seeded Gaussian noise (in place on a copy)."""
    out = img.copy()
    if settings["vignetting"] > 0:
        th = np.arctan2(np.hypot(rays[..., 0], rays[..., 1]), rays[..., 2])
        fac = np.where(valid, 1.0 - settings["vignetting"] * (th / lens.theta_max) ** 2, 0.0)
        out *= fac[..., None].astype(np.float32)
    if settings["noise"] > 0:
        rng = np.random.default_rng(settings["seed"] + 7919)
        out += rng.normal(0.0, settings["noise"], out.shape).astype(np.float32)
        out = np.maximum(out, 0.0)
    return out


def write_images(out_dir, img):
    import cv2
    mi = register()
    rgb = np.ascontiguousarray(img[..., :3], dtype=np.float32)
    mi.Bitmap(rgb).write(os.path.join(out_dir, "image.exr"))
    q = np.round(np.clip(rgb, 0.0, 1.0) * 65535.0).astype(np.uint16)
    if not cv2.imwrite(os.path.join(out_dir, "image.png"), q[..., ::-1]):
        raise OSError(f"cannot write {out_dir}/image.png")


def _write_json(path, obj):
    text = json.dumps(obj, separators=(",", ":"))   # dumps uses the C encoder, dump does not
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------
def render_fisheye(scene, lens, *, pose=None, spp=64, seed=0, out_dir=None, filter="tent",
                   sampler="stratified", noise=0.0, vignetting=0.0, deterministic=False,
                   scene_params=None, use_cache=True, cache_dir=None, crop=None) -> dict:
    """Render ``scene`` through ``lens`` (a zoo model) and write image + truth.

    Parameters
    ----------
    scene : str or Scene
        A name of :data:`scenes.SCENES` (built for this lens) or a Scene.
    lens : LensModel
        The ground-truth lens; its ``image_size`` is the film size.
    pose : dict, str or None
        ``{"R_world_from_cam", "centre"}``, a variant name (``"axis"``), or
        None for the scene's default camera.
    spp, seed, filter, sampler, noise, vignetting, deterministic
        See :func:`render_settings`.
    out_dir : path or None
        Where to put the outputs (copied from the cache); None: the cache
        entry's own folder.
    crop : (x, y, w, h) or None
        Render only a crop window of the film (the other pixels stay 0).

    Returns
    -------
    dict
        ``{"image.png": path, ..., "dir": folder, "cached": bool, "seconds": float}``.
    """
    settings = render_settings(spp, seed, filter, sampler, noise, vignetting, deterministic)
    sc = resolve_scene(scene, lens, scene_params)
    pose = resolve_pose(sc, pose)
    variant = variant_name()
    key_obj = {"kind": "fisheye", "v": RENDER_VERSION, "variant": variant, "scene": sc.describe(),
               "walls": [w.texture_spec() for w in sc.walls], "lens": lens.to_dict(), "pose": pose,
               "settings": settings, "crop": list(crop) if crop else None}
    return _cached(key_obj, out_dir, use_cache, cache_dir,
                   lambda d: _do_render_fisheye(d, sc, lens, pose, settings, crop))


def _cached(key_obj, out_dir, use_cache, cache_dir, produce):
    t0 = time.perf_counter()
    key = _cache.key_of(key_obj)
    hit = _cache.lookup(key, OUTPUTS, cache_dir) if use_cache else None
    if hit is None:
        if use_cache:
            hit = _cache.store(key, produce, cache_dir)
        else:
            hit = out_dir if out_dir is not None else _cache.scratch_dir()
            os.makedirs(hit, exist_ok=True)
            produce(hit)
        cached = False
    else:
        cached = True
    target = hit
    if out_dir is not None and os.path.abspath(out_dir) != os.path.abspath(hit):
        os.makedirs(out_dir, exist_ok=True)
        for f in os.listdir(hit):
            _cache.atomic_copy(os.path.join(hit, f), os.path.join(out_dir, f))
        target = out_dir
    res = {f: os.path.join(target, f) for f in os.listdir(target)}
    res.update(dir=target, cached=cached, key=key, seconds=time.perf_counter() - t0)
    return res


def _do_render_fisheye(out, sc, lens, pose, settings, crop):
    mi = register()
    R, c = pose_arrays(pose)
    sensor = fisheye_sensor_dict(mi, lens, pose, settings, crop)
    try:
        mscene = mi.load_dict(sc.mitsuba_dict(mi, sensor))
    except Exception as e:  # Mitsuba wraps plugin errors in RuntimeError
        raise UsageError(f"cannot build the Mitsuba scene: {str(e).splitlines()[-1]}") from None
    t0 = time.perf_counter()
    img = _render(mi, mscene, settings)
    t_render = time.perf_counter() - t0
    rays, valid, depth = sensor_ray_map(mi, mscene, lens.image_size, R, crop)
    if crop is not None:
        full = np.zeros((lens.image_size[1], lens.image_size[0], 3), np.float32)
        x0, y0, cw, ch = crop
        full[y0:y0 + ch, x0:x0 + cw] = img[..., :3]
        img = full
    else:
        img = img[..., :3]
    write_images(out, _postprocess(img, rays, valid, lens, settings))
    lines = line_truth(mi, mscene, sc, lambda P: _project_world(lens, R, c, P), c, lens.image_size)
    truth = {"scene": sc.name, "lens": lens.to_dict(), "pose": pose,
             "circle": [float(v) for v in lens.image_circle()],
             "render": {"size": list(lens.image_size), **settings, "variant": variant_name(),
                        "integrator": "path max_depth=1 (emitters only)", "crop": list(crop) if crop else None,
                        "render_seconds": round(t_render, 4), "pixel_convention": "opencv"},
             "scene_params": sc.params, "families": sc.families, "lines": lines}
    if "boards" in sc.extra:
        truth["boards"] = _board_truth(sc.extra["boards"], lambda P: _project_world(lens, R, c, P),
                                       mi, mscene, c, lens.image_size)
    for k, v in sc.extra.items():
        truth.setdefault(k, v)
    _write_json(os.path.join(out, "truth.json"), truth)
    np.savez_compressed(os.path.join(out, "truth.npz"), rays=rays, valid=valid, depth=depth)
    with open(os.path.join(out, "scene.xml"), "w", encoding="utf-8") as fh:
        fh.write(sc.to_xml(fisheye_sensor_xml(lens, pose, settings)))


def _board_truth(boards, project, mi, mscene, centre, size):
    out = []
    w, h = size
    for b in boards:
        P = np.asarray(b["corners_world"], float)
        px, ok = project(P)
        ok = ok & (px[:, 0] >= -0.5) & (px[:, 0] <= w - 0.5) & (px[:, 1] >= -0.5) & (px[:, 1] <= h - 0.5)
        if np.any(ok):
            ok[ok] = ~occluded(mi, mscene, centre, P[ok])
        px = np.where(ok[:, None], px, np.nan)
        out.append({**b, "corners_px": [[None if not np.isfinite(x) else float(x) for x in p] for p in px],
                    "corners_visible": ok.tolist()})
    return out


# ---------------------------------------------------------------------------
# reference views
# ---------------------------------------------------------------------------
def as_view(view):
    """A :class:`core.views.View` from a View or its dict form (``view.to_dict()``)."""
    if isinstance(view, V.View):
        return view
    if isinstance(view, dict):
        return V.view_from_dict(view)
    raise UsageError(f"not a view: {type(view).__name__}")


def view_project(view, d_cam):
    """Output pixels ``(N, 2)`` and ``valid`` of camera-frame directions in ``view``
    (:meth:`core.views.View.project`, the inverse of ``view.rays_at``)."""
    return as_view(view).project(d_cam)


def view_sensor_dict(mi, view, pose, settings) -> dict:
    """Mitsuba sensor rendering ``view``'s rays from the fisheye camera (pose) centre.

    perspective: the built-in ``perspective`` sensor (horizontal ``fov``,
    ``fov_axis = x``: film position ``x`` maps to ``(x - W/2) / f``, i.e.
    OpenCV ``u = x - 0.5`` with centre ``(W - 1) / 2``); equirect /
    cylindrical: the harness's own sensors.  ``to_world = R_world_from_cam @
    view.R`` (view frame -> world) with the Mitsuba axis flip.
    """
    R, c = pose_arrays(pose)
    Rv = R @ view.R
    film = _film(mi, view.size, settings["filter"])
    sampler = {"type": settings["sampler"], "sample_count": settings["spp"]}
    tw = mi.ScalarTransform4f(to_world_matrix(Rv, c).tolist())
    if view.kind == "perspective":
        return {"type": "perspective", "fov": float(view.fov_deg), "fov_axis": "x", "to_world": tw,
                "near_clip": 1e-3, "far_clip": 1e4, "film": film, "sampler": sampler}
    if view.kind in ("equirect", "cylindrical"):
        return {"type": view.kind, "fov_deg": float(view.fov_deg), "vfov_deg": float(view.vfov_deg),
                "to_world": tw, "film": film, "sampler": sampler}
    raise UsageError(f"no reference sensor for view kind {view.kind!r}")


def render_view(scene, view, *, lens=None, pose=None, spp=64, seed=0, out_dir=None, filter="tent",
                sampler="stratified", scene_params=None, use_cache=True, cache_dir=None) -> dict:
    """Render a reference view of ``scene`` from the fisheye camera's centre.

    Parameters
    ----------
    view : core.views.View or dict
        perspective (cube faces included), equirect or cylindrical; its rays
        are in the fisheye camera frame of ``pose``.
    lens : LensModel or None
        Only sets the scene's line widths when ``scene`` is a name: pass the
        fisheye render's lens so both renders show the same scene.

    Writes ``image.png``, ``image.exr``, ``truth.json`` (view, pose of the
    fisheye camera, settings, ``K`` for perspective views, and ``lines`` with
    their visible curves in the view, as for the fisheye, except for equirect
    views with ``vfov_deg > 180`` which wrap over the poles) and ``truth.npz``
    (``rays`` (H, W, 3) in the fisheye camera frame from the sensor, ``valid``,
    ``depth``).  Returns the same dict as :func:`render_fisheye`.
    """
    settings = render_settings(spp, seed, filter, sampler)
    sc = resolve_scene(scene, lens, scene_params)
    pose = resolve_pose(sc, pose)
    v = as_view(view)
    key_obj = {"kind": "view", "v": RENDER_VERSION, "variant": variant_name(), "scene": sc.describe(),
               "walls": [w.texture_spec() for w in sc.walls], "view": v.to_dict(), "pose": pose,
               "settings": settings}
    return _cached(key_obj, out_dir, use_cache, cache_dir,
                   lambda d: _do_render_view(d, sc, v, pose, settings))


def _do_render_view(out, sc, view, pose, settings):
    mi = register()
    R, c = pose_arrays(pose)
    sensor = view_sensor_dict(mi, view, pose, settings)
    mscene = mi.load_dict(sc.mitsuba_dict(mi, sensor))
    t0 = time.perf_counter()
    img = _render(mi, mscene, settings)[..., :3]
    t_render = time.perf_counter() - t0
    write_images(out, img)
    # sensor rays in the fisheye camera frame: world -> cam = R^T
    rays, valid, depth = sensor_ray_map(mi, mscene, view.size, R)
    truth = {"scene": sc.name, "view": view.to_dict(), "pose": pose,
             "render": {"size": list(view.size), **settings, "variant": variant_name(),
                        "render_seconds": round(t_render, 4), "pixel_convention": "opencv"},
             "scene_params": sc.params, "families": sc.families}
    if view.kind == "perspective":
        truth["K"] = view.K.tolist()
    if not (view.kind == "equirect" and view.vfov_deg > 180.0):   # wraps over the poles: no inverse
        truth["lines"] = line_truth(mi, mscene, sc, lambda P: view_project(view, (P - c) @ R), c, view.size)
    _write_json(os.path.join(out, "truth.json"), truth)
    np.savez_compressed(os.path.join(out, "truth.npz"), rays=rays, valid=valid, depth=depth)
    with open(os.path.join(out, "scene.xml"), "w", encoding="utf-8") as fh:
        fh.write(sc.to_xml(_view_sensor_xml(view, pose, settings)))


def _view_sensor_xml(view, pose, settings) -> str:
    R, c = pose_arrays(pose)
    m = " ".join(f"{v:.17g}" for v in to_world_matrix(R @ view.R, c).ravel())
    W, H = view.size
    if view.kind == "perspective":
        head = (f'    <sensor type="perspective"><float name="fov" value="{float(view.fov_deg)!r}"/>'
                '<string name="fov_axis" value="x"/><float name="near_clip" value="0.001"/>')
    else:
        head = (f'    <sensor type="{view.kind}"><float name="fov_deg" value="{float(view.fov_deg)!r}"/>'
                f'<float name="vfov_deg" value="{float(view.vfov_deg)!r}"/>')
    return "\n".join([
        head,
        f'        <transform name="to_world"><matrix value="{m}"/></transform>',
        f'        <sampler type="{settings["sampler"]}"><integer name="sample_count" value="{settings["spp"]}"/></sampler>',
        f'        <film type="hdrfilm"><integer name="width" value="{W}"/><integer name="height" value="{H}"/>'
        f'<string name="pixel_format" value="rgb"/><rfilter type="{settings["filter"]}"/></film>',
        '    </sensor>'])


# ---------------------------------------------------------------------------
# camera-motion sequences
# ---------------------------------------------------------------------------
MOTION_AXES = {"yaw": (0.0, 1.0, 0.0), "pitch": (1.0, 0.0, 0.0), "roll": (0.0, 0.0, 1.0)}


def motion_poses(pose, lens, frames, axis="yaw", px_per_frame=0.1):
    """``frames`` poses rotating about a camera axis by ``px_per_frame`` pixels at the
    image centre per frame (angle = px / px_per_rad(lens)).  Frame 0 is ``pose``."""
    if frames <= 0:
        raise UsageError(f"frames must be positive, got {frames}")
    if axis not in MOTION_AXES:
        raise UsageError(f"unknown motion axis {axis!r}; valid: {', '.join(MOTION_AXES)}")
    R, c = pose_arrays(pose)
    step = px_per_frame / px_per_rad(lens)
    out = []
    for k in range(frames):
        Rk = R @ rotation(MOTION_AXES[axis], k * step)
        out.append({"R_world_from_cam": Rk.tolist(), "centre": c.tolist()})
    return out, step


def render_sequence(scene, lens, *, frames, axis="yaw", px_per_frame=0.1, pose=None, view=None,
                    spp=64, seed=0, out_dir, filter="tent", sampler="stratified",
                    scene_params=None, use_cache=True, cache_dir=None) -> dict:
    """``frames`` fisheye renders (``out_dir/fisheye/NNNN/``) under a small known rotation per
    frame and, when ``view`` is given, the matching reference views (``out_dir/view/NNNN/``).

    Writes ``out_dir/sequence.json`` with the per-frame poses and the angle step.
    """
    sc = resolve_scene(scene, lens, scene_params)
    base = resolve_pose(sc, pose)
    poses, step = motion_poses(base, lens, int(frames), axis, float(px_per_frame))
    res = {"fisheye": [], "view": []}
    for k, pk in enumerate(poses):
        res["fisheye"].append(render_fisheye(sc, lens, pose=pk, spp=spp, seed=seed, filter=filter,
                                             sampler=sampler, out_dir=os.path.join(out_dir, "fisheye", f"{k:04d}"),
                                             use_cache=use_cache, cache_dir=cache_dir))
        if view is not None:
            res["view"].append(render_view(sc, view, pose=pk, spp=spp, seed=seed, filter=filter,
                                           sampler=sampler, out_dir=os.path.join(out_dir, "view", f"{k:04d}"),
                                           use_cache=use_cache, cache_dir=cache_dir))
    meta = {"scene": sc.name, "frames": int(frames), "axis": axis, "px_per_frame": float(px_per_frame),
            "angle_step_rad": step, "poses": poses, "lens": lens.to_dict(),
            "view": as_view(view).to_dict() if view is not None else None}
    os.makedirs(out_dir, exist_ok=True)
    _write_json(os.path.join(out_dir, "sequence.json"), meta)
    res["sequence.json"] = os.path.join(out_dir, "sequence.json")
    return res
