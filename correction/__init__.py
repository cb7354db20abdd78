"""Correction: fisheye image + lens model -> perspective / panorama views at any scale.

>>> from core import lens
>>> from correction import view_at_scale, correct
>>> m = lens.preset("equisolid", image_size=(512, 512))
>>> v = view_at_scale(m, "perspective", 1.0, fov_deg=100)       # doctest: +SKIP
>>> out, valid = correct(img, m, v, method="mipmap")             # doctest: +SKIP
>>> out, valid = correct(img, m, kind="equirect", scale=0.5)    # doctest: +SKIP

:func:`correct` is the one correction entry point (the CLI, the scale
sweep and the harness's tasks all call it).

* :mod:`.maps` — :func:`build_map` (float32 remap tables + validity, cached
  per (lens, view), float32 on threads; :func:`exact_map` its float64
  reference), the map Jacobian (:func:`map_jacobian`,
  :func:`jacobian_at`), :func:`magnification` (where the **output scale**
  is defined), :func:`view_at_scale`, :func:`make_view`.
* :mod:`.methods` — :data:`METHODS` and :func:`correct`: cv2.remap's four
  interpolators with float32 maps and with fixed-point maps (``*_fixed``),
  the antialiased ``prefilter`` (one bilinear sample per pixel of a
  Gaussian-prefiltered copy chosen by the map's Jacobian), ``mipmap`` and
  ``aniso``, and the brute-force ``supersample`` reference;
  :func:`check_output` refuses outputs too large for cv2.remap or memory.
* :mod:`.oracle` — :func:`oracle_correct`, the reference resampler
  (bilinear at ``n`` x the output resolution, ``n x n`` area average,
  ``n = clip(4 / scale, 2, 16)``): what the flicker ratio and the PSNR
  against the oracle are measured against; not one of the methods.
* :mod:`.synthetic` — the procedural renderer: exact fisheye images and
  reference views of radiance over ray directions (tests and the analytic
  sweep cases, without Mitsuba).
"""
from correction.maps import (
           INVALID,
           VIEW_KINDS,
           Map,
           build_map,
           centre_magnification,
           clear_cache,
           draft_map,
           exact_map,
           jacobian_at,
           magnification,
           magnification_from_jacobian,
           make_view,
           map_jacobian,
           natural_aspect,
           source_positions,
           view_at_scale,
)
from correction.methods import (
           ANTIALIASED,
           METHODS,
           apply_map,
           check_output,
           correct,
           fixed_maps,
           footprint,
           mip_plan,
           prefilter_plan,
           prepare_image,
)
from correction.oracle import oracle_correct, oracle_factor

__all__ = ["Map", "INVALID", "VIEW_KINDS", "build_map", "draft_map", "map_jacobian", "jacobian_at", "magnification_from_jacobian",
           "magnification", "centre_magnification",
           "view_at_scale", "make_view", "natural_aspect", "source_positions", "clear_cache",
           "METHODS", "ANTIALIASED", "correct", "apply_map", "prepare_image", "fixed_maps", "footprint",
           "mip_plan", "prefilter_plan", "check_output", "exact_map", "oracle_correct", "oracle_factor"]
