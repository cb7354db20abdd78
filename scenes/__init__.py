"""Scenes with exact ground truth, rendered by Mitsuba through any lens of the zoo.

Python API
----------
``scenes.SCENES``
    name -> builder: ``room``, ``checker``, ``corridor``, ``lines``,
    ``darkroom`` (:mod:`scenes.library`, the line-grid baseline
    ``scenes.library.BASELINE``), ``office`` and ``target`` (lit, path
    traced: :mod:`scenes.office`, :mod:`scenes.target`); ``scenes.build(name, **params)``
    gives a :class:`scenes.geometry.Scene` (walls, 3D lines with endpoints
    in world coordinates, line families, default pose and named pose
    variants such as ``"axis"``).

``scenes.plugin.register(variant=None) -> mitsuba``
    Idempotent: sets the variant (``HARNESS_VARIANT`` or ``llvm_ad_rgb``)
    and registers the ``fisheye``, ``equirect`` and ``cylindrical`` sensors
    and the ``linepattern`` texture, so that the scenes' XML files load with
    plain ``mi.load_file``.

``scenes.render.render_fisheye(scene, lens, *, pose=None, spp=64, seed=0, out_dir=None,
filter="tent", sampler="stratified", noise=0.0, vignetting=0.0, deterministic=False,
scene_params=None, use_cache=True, cache_dir=None, crop=None) -> dict``
    ``image.png`` (16 bit), ``image.exr``, ``truth.json``, ``truth.npz``,
    ``scene.xml`` in ``out_dir``; returns their paths plus ``dir``,
    ``cached``, ``key``, ``seconds``.

``scenes.render.render_view(scene, view, *, lens=None, pose=None, spp=64, seed=0,
out_dir=None, ...) -> dict``
    Reference view (a :class:`core.views.View`: perspective (cube faces
    too) through Mitsuba's built-in ``perspective`` sensor, equirect and
    cylindrical through the harness's sensors) from the fisheye camera's
    centre, pixel for pixel the rays of ``view.rays()``.

``scenes.render.render_sequence(scene, lens, *, frames, axis="yaw", px_per_frame=0.1,
pose=None, view=None, spp=64, seed=0, out_dir, ...) -> dict``
    Camera-motion sequence: frame k rotated by ``k * px_per_frame`` pixels at
    the image centre about the camera's yaw / pitch / roll axis; fisheye and
    (optionally) matching reference views; ``sequence.json`` holds the poses.

``scenes.measure.line_centre_errors(gray, truth) -> (errors, line_ids)``
    Sub-pixel line centres of a render against the truth curves.

``harness.cli.render.register(sub)``
    The ``python -m harness render`` subcommand.

truth.json schema
-----------------
``{"scene", "lens": lens.to_dict(), "pose": {"R_world_from_cam", "centre"},
"circle": [cx, cy, R], "render": {size, spp, seed, filter, sampler, noise,
vignetting, ...}, "scene_params", "families": {"<id>": [dx, dy, dz]},
"lines": [{"id", "family", "p0", "p1", "segments": [[[u, v], ...], ...]}]}``,
plus ``boards`` (checker, target: pose, inner corners in world and pixels) and
``curves`` (darkroom clutter); the lit scenes' lines also carry ``kind``
(``stripe`` / ``edge``) and ``group``, and their truth has ``curved`` (spheres:
centre, radius; not lines), ``clutter_families``, ``groups`` and (target)
``tilt_poses``.  Camera frame: x right, y down, z forward;
pixels in OpenCV convention.
"""
from scenes.library import SCENES, build

__all__ = ["SCENES", "build"]
