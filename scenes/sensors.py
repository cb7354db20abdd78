"""Mitsuba sensors of the renders, each written once as a plain description.

A description is the dict form of ``mi.load_dict`` with plain values and 4x4
numpy ``to_world`` matrices; :meth:`scenes.geometry.Scene.mitsuba_dict` turns
it into the dict Mitsuba loads and :meth:`scenes.geometry.Scene.to_xml` into
the ``scene.xml`` text, so the render and its XML cannot disagree.
"""
from __future__ import annotations

import json

from core.errors import UsageError
from scenes.geometry import pose_arrays
from scenes.plugin import to_world_matrix


def film(size, filt, crop=None) -> dict:
    """An ``hdrfilm`` of ``size = (w, h)`` with reconstruction filter ``filt`` and an optional
    crop window ``(x, y, w, h)``."""
    f = {"type": "hdrfilm", "width": int(size[0]), "height": int(size[1]),
         "pixel_format": "rgb", "rfilter": {"type": filt}}
    if crop is not None:
        x, y, w, h = crop
        f.update(crop_offset_x=int(x), crop_offset_y=int(y), crop_width=int(w), crop_height=int(h))
    return f


def sampler(settings) -> dict:
    """The sampler of render ``settings`` (:func:`scenes.render.render_settings`)."""
    return {"type": settings["sampler"], "sample_count": settings["spp"]}


def fisheye_sensor(lens, pose, settings, crop=None) -> dict:
    """The harness's ``fisheye`` sensor: ``lens`` (a zoo model) at ``pose``, film of the lens's size."""
    R, c = pose_arrays(pose)
    return {"type": "fisheye", "lens": json.dumps(lens.to_dict()), "to_world": to_world_matrix(R, c),
            "sampler": sampler(settings), "film": film(lens.image_size, settings["filter"], crop)}


def view_sensor(view, pose, settings) -> dict:
    """Mitsuba sensor rendering ``view``'s rays from the fisheye camera (pose) centre.

    perspective: the built-in ``perspective`` sensor (horizontal ``fov``,
    ``fov_axis = x``: film position ``x`` maps to ``(x - W/2) / f``, i.e.
    OpenCV ``u = x - 0.5`` with centre ``(W - 1) / 2``); equirect /
    cylindrical: the harness's own sensors.  ``to_world = R_world_from_cam @
    view.R`` (view frame -> world) with the Mitsuba axis flip.
    """
    R, c = pose_arrays(pose)
    common = {"to_world": to_world_matrix(R @ view.R, c), "sampler": sampler(settings),
              "film": film(view.size, settings["filter"])}
    if view.kind == "perspective":
        return {"type": "perspective", "fov": float(view.fov_deg), "fov_axis": "x", "near_clip": 1e-3,
                "far_clip": 1e4, **common}
    if view.kind in ("equirect", "cylindrical"):
        return {"type": view.kind, "fov_deg": float(view.fov_deg), "vfov_deg": float(view.vfov_deg), **common}
    raise UsageError(f"no reference sensor for view kind {view.kind!r}")
