"""Render fisheye images and reference views with their ground truth.

The stages: sensors (:mod:`scenes.sensors`, one description each for the
render and its ``scene.xml``), the render itself and its cache (here), the
ground truth (:mod:`scenes.truth`).

Outputs of :func:`render_fisheye` (in ``out_dir``):

``image.png``   16-bit RGB, linear radiance in [0, 1] scaled to 65535 (8-bit with
                the effects ``bits = 8`` or ``jpeg``: then the decoded JPEG pixels)
``image.exr``   the same float image (before the 16-bit quantisation)
``image.jpg``   only with the ``jpeg`` effect: the encoded file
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

Lens and sensor effects (:mod:`scenes.effects`: housing, rim, blur, chromatic
aberration, shot/read noise, exposure, 8 bit, JPEG) are applied to the image
after the render; all are off by default, and when any is on ``truth.json``'s
``render.effects`` records them (:func:`scenes.effects.describe`) and they
enter the cache key.  The truth never changes with them.

Renders are cached (:mod:`scenes.cache`) under a hash of everything that
determines them.
"""
from __future__ import annotations

import json
import math
import os
import time

import numpy as np

from core import views as V
from core.errors import UsageError
from core.geometry import rotation
from scenes import cache as _cache
from scenes import effects as E
from scenes.geometry import Scene, pose_arrays
from scenes.library import SCENES, build
from scenes.plugin import register, variant_name
from scenes.sensors import fisheye_sensor, view_sensor
from scenes.truth import board_truth, line_truth, project_world, sensor_ray_map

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


def resolve_scene(scene, lens=None, scene_params=None) -> Scene:
    """A :class:`Scene` from a name (built for ``lens``) or a Scene (returned as is)."""
    if isinstance(scene, Scene):
        return scene
    if scene not in SCENES:
        raise UsageError(f"unknown scene {scene!r}; valid: {', '.join(SCENES)}")
    params = dict(scene_params or {})
    if lens is not None:
        params.setdefault("px_per_rad", lens.pixels_per_radian())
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
# rendering
# ---------------------------------------------------------------------------
def _render(mi, mscene, settings):
    import drjit as dr
    img = mi.render(mscene, spp=settings["spp"], seed=settings["seed"])
    arr = np.array(img, dtype=np.float32)
    dr.sync_thread()
    return arr


def _postprocess(img, rays, valid, lens, settings, effects=None):
    """Effects (:mod:`scenes.effects`, in its order), vignetting and seeded Gaussian noise (on a copy).

    Returns ``(image, png_bits, jpeg_bytes or None)``; with no effects the image is that of old.
    """
    out = img.copy()
    if effects:
        out = E.optics(out, rays, lens, effects)
    if settings["vignetting"] > 0:
        th = np.arctan2(np.hypot(rays[..., 0], rays[..., 1]), rays[..., 2])
        fac = np.where(valid, 1.0 - settings["vignetting"] * (th / lens.theta_max) ** 2, 0.0)
        out *= fac[..., None].astype(np.float32)
    if effects:
        out = E.front(out, lens, effects, settings["seed"])
    if settings["noise"] > 0:
        rng = np.random.default_rng(settings["seed"] + 7919)
        out += rng.normal(0.0, settings["noise"], out.shape).astype(np.float32)
        out = np.maximum(out, 0.0)
    if not effects:
        return out, 16, None
    return E.back(out, effects)


def write_images(out_dir, img, bits=16, jpeg=None):
    """``image.exr`` and ``image.png`` (16 bit, or 8 bit: ``img`` then already quantised), and
    ``image.jpg`` when ``jpeg`` (the encoded bytes) is given."""
    import cv2
    mi = register()
    rgb = np.ascontiguousarray(img[..., :3], dtype=np.float32)
    mi.Bitmap(rgb).write(os.path.join(out_dir, "image.exr"))
    scale, dtype = (65535.0, np.uint16) if bits == 16 else (255.0, np.uint8)
    q = np.round(np.clip(rgb, 0.0, 1.0) * scale).astype(dtype)
    if not cv2.imwrite(os.path.join(out_dir, "image.png"), q[..., ::-1]):
        raise OSError(f"cannot write {out_dir}/image.png")
    if jpeg is not None:
        with open(os.path.join(out_dir, "image.jpg"), "wb") as fh:
            fh.write(jpeg)


def _write_json(path, obj):
    text = json.dumps(obj, separators=(",", ":"))   # dumps uses the C encoder, dump does not
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)


# ---------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------
def render_fisheye(scene, lens, *, pose=None, spp=64, seed=0, out_dir=None, filter="tent",
                   sampler="stratified", noise=0.0, vignetting=0.0, deterministic=False,
                   scene_params=None, use_cache=True, cache_dir=None, crop=None, effects=None) -> dict:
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
    effects : dict or None
        Lens and sensor effects (:func:`scenes.effects.effect_settings` keys); None or ``{}``: none,
        the render of old.  A ``sensor_format`` other than circular must be the lens's
        (:func:`scenes.effects.format_lens`); it is recorded, the lens realises it.

    Returns
    -------
    dict
        ``{"image.png": path, ..., "dir": folder, "cached": bool, "seconds": float}``.
    """
    settings = render_settings(spp, seed, filter, sampler, noise, vignetting, deterministic)
    eff = E.effect_settings(**(effects or {}))
    E.check_format(lens, E.full(eff)["sensor_format"])
    sc = resolve_scene(scene, lens, scene_params)
    pose = resolve_pose(sc, pose)
    variant = variant_name()
    key_obj = {"kind": "fisheye", "v": RENDER_VERSION, "variant": variant, "scene": sc.describe(),
               "walls": [w.texture_spec() for w in sc.walls], "lens": lens.to_dict(), "pose": pose,
               "settings": settings, "crop": list(crop) if crop else None}
    if eff:  # absent when off: the key (and so the cache) of every render of old is unchanged
        key_obj["effects"] = eff
    return _cached(key_obj, out_dir, use_cache, cache_dir,
                   lambda d: _do_render_fisheye(d, sc, lens, pose, settings, crop, eff))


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


def _do_render_fisheye(out, sc, lens, pose, settings, crop, effects=None):
    mi = register()
    R, c = pose_arrays(pose)
    sensor = fisheye_sensor(lens, pose, settings, crop)
    try:
        mscene = sc.mitsuba_scene(mi, sensor)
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
    write_images(out, *_postprocess(img, rays, valid, lens, settings, effects))
    lines = line_truth(mi, mscene, sc, lambda P: project_world(lens, R, c, P), c, lens.image_size)
    truth = {"scene": sc.name, "lens": lens.to_dict(), "pose": pose,
             "circle": [float(v) for v in lens.image_circle()],
             "render": {"size": list(lens.image_size), **settings, "variant": variant_name(),
                        "integrator": sc.integrator_label(), "crop": list(crop) if crop else None,
                        "render_seconds": round(t_render, 4), "pixel_convention": "opencv"},
             "scene_params": sc.params, "families": sc.families, "lines": lines}
    if effects:
        truth["render"]["effects"] = E.describe(effects, lens, settings)
    if "boards" in sc.extra:
        truth["boards"] = board_truth(sc.extra["boards"], lambda P: project_world(lens, R, c, P),
                                       mi, mscene, c, lens.image_size)
    for k, v in sc.extra.items():
        truth.setdefault(k, v)
    _write_json(os.path.join(out, "truth.json"), truth)
    np.savez_compressed(os.path.join(out, "truth.npz"), rays=rays, valid=valid, depth=depth)
    with open(os.path.join(out, "scene.xml"), "w", encoding="utf-8") as fh:
        fh.write(sc.to_xml(sensor))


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
    sensor = view_sensor(view, pose, settings)
    mscene = sc.mitsuba_scene(mi, sensor)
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
        fh.write(sc.to_xml(sensor))


# ---------------------------------------------------------------------------
# camera-motion sequences
# ---------------------------------------------------------------------------
MOTION_AXES = {"yaw": (0.0, 1.0, 0.0), "pitch": (1.0, 0.0, 0.0), "roll": (0.0, 0.0, 1.0)}


def motion_poses(pose, lens, frames, axis="yaw", px_per_frame=0.1):
    """``frames`` poses rotating about a camera axis by ``px_per_frame`` pixels at the
    image centre per frame (angle = px / lens.pixels_per_radian()).  Frame 0 is ``pose``."""
    if frames <= 0:
        raise UsageError(f"frames must be positive, got {frames}")
    if axis not in MOTION_AXES:
        raise UsageError(f"unknown motion axis {axis!r}; valid: {', '.join(MOTION_AXES)}")
    R, c = pose_arrays(pose)
    step = px_per_frame / lens.pixels_per_radian()
    out = []
    for k in range(frames):
        Rk = R @ rotation(MOTION_AXES[axis], k * step)
        out.append({"R_world_from_cam": Rk.tolist(), "centre": c.tolist()})
    return out, step


def render_sequence(scene, lens, *, frames, axis="yaw", px_per_frame=0.1, pose=None, view=None,
                    spp=64, seed=0, out_dir, filter="tent", sampler="stratified",
                    scene_params=None, use_cache=True, cache_dir=None, effects=None) -> dict:
    """``frames`` fisheye renders (``out_dir/fisheye/NNNN/``) under a small known rotation per
    frame and, when ``view`` is given, the matching reference views (``out_dir/view/NNNN/``).

    Writes ``out_dir/sequence.json`` with the per-frame poses and the angle step.
    ``effects`` (:mod:`scenes.effects`) apply to the fisheye frames only.
    """
    sc = resolve_scene(scene, lens, scene_params)
    base = resolve_pose(sc, pose)
    poses, step = motion_poses(base, lens, int(frames), axis, float(px_per_frame))
    res = {"fisheye": [], "view": []}
    for k, pk in enumerate(poses):
        res["fisheye"].append(render_fisheye(sc, lens, pose=pk, spp=spp, seed=seed, filter=filter,
                                             sampler=sampler, out_dir=os.path.join(out_dir, "fisheye", f"{k:04d}"),
                                             use_cache=use_cache, cache_dir=cache_dir, effects=effects))
        if view is not None:
            res["view"].append(render_view(sc, view, pose=pk, spp=spp, seed=seed, filter=filter,
                                           sampler=sampler, out_dir=os.path.join(out_dir, "view", f"{k:04d}"),
                                           use_cache=use_cache, cache_dir=cache_dir))
    meta = {"scene": sc.name, "frames": int(frames), "axis": axis, "px_per_frame": float(px_per_frame),
            "angle_step_rad": step, "poses": poses, "lens": lens.to_dict(),
            "view": as_view(view).to_dict() if view is not None else None}
    if effects:
        meta["effects"] = E.effect_settings(**effects)
    os.makedirs(out_dir, exist_ok=True)
    _write_json(os.path.join(out_dir, "sequence.json"), meta)
    res["sequence.json"] = os.path.join(out_dir, "sequence.json")
    return res
