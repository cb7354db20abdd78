"""Suites: TOML files that expand into the tasks of a run.

A suite has up to three sections, each a cartesian product::

    name = "default"
    [render]                       # shared by every task
    size = 256                     # fisheye image side (px)
    spp = 16                       # samples per pixel (power of two)
    seed = 0
    fov = 185.0

    [calibration]                  # render -> curves -> solver -> accuracy
    scenes = ["room"]
    lenses = ["equidistant", "equisolid"]
    noise_px = [0.0, 0.1]
    lines = ["oracle"]             # "oracle" (truth curves + noise) and/or "auto"
    outliers = 0.0
    solvers = ["paper", "paper+manhattan"]

    [circle]                       # image circle / optical centre methods
    scenes = ["room", "darkroom"]
    lenses = ["equidistant"]
    methods = ["tangent", "robust"]

    [correction]                   # correct -> PSNR, SSIM, mosaic, flicker
    scenes = ["room"]
    lenses = ["equidistant"]
    lens_sources = ["true", "paper+manhattan"]   # "true" or a solver name
    views = ["perspective"]
    fov = 90.0
    scales = [0.25, 1, 4]
    methods = ["nearest", "bilinear"]
    frames = 4                     # camera-motion frames for flicker (0: none)

Built-in suites live in ``harness/suites/NAME.toml``; any other value is a
path.  Every name is checked against its registry before anything runs.
"""
from __future__ import annotations

import itertools
import math
import os
import tomllib

from ..errors import UsageError

SUITES_DIR = os.path.join(os.path.dirname(os.path.dirname(__file__)), "suites")

RENDER_KEYS = {"size": int, "spp": int, "seed": int, "fov": float, "cache_dir": str}
SECTION_KEYS = {
    "calibration": {"scenes", "lenses", "noise_px", "lines", "outliers", "solvers", "seed", "holdout"},
    "circle": {"scenes", "lenses", "methods"},
    "correction": {"scenes", "lenses", "lens_sources", "views", "fov", "scales", "methods", "frames",
                   "motion_px", "calib_noise_px"},
}


def builtin_suites() -> list[str]:
    return sorted(f[:-5] for f in os.listdir(SUITES_DIR) if f.endswith(".toml"))


def suite_path(name_or_path: str) -> str:
    if os.path.isfile(name_or_path):
        return name_or_path
    p = os.path.join(SUITES_DIR, f"{name_or_path}.toml")
    if os.path.isfile(p):
        return p
    raise UsageError(f"unknown suite {name_or_path!r}: not a file, and not a built-in suite "
                     f"({', '.join(builtin_suites())})")


def load_suite(name_or_path: str) -> dict:
    """Parse and validate a suite; return the dict with a ``name``."""
    path = suite_path(name_or_path)
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as e:
        raise UsageError(f"{path}: TOML error: {e}") from None
    except OSError as e:
        raise UsageError(f"{path}: cannot read: {e.strerror}") from None
    data.setdefault("name", os.path.splitext(os.path.basename(path))[0])
    data["_path"] = path
    unknown = set(data) - {"name", "description", "render", "_path"} - set(SECTION_KEYS)
    if unknown:
        raise UsageError(f"{path}: unknown section(s) {', '.join(sorted(unknown))}; "
                         f"valid: render, {', '.join(SECTION_KEYS)}")
    render = data.setdefault("render", {})
    for k, v in render.items():
        if k not in RENDER_KEYS:
            raise UsageError(f"{path}: [render] unknown key {k!r}; valid: {', '.join(RENDER_KEYS)}")
    for sec, keys in SECTION_KEYS.items():
        for k in data.get(sec, {}):
            if k not in keys:
                raise UsageError(f"{path}: [{sec}] unknown key {k!r}; valid: {', '.join(sorted(keys))}")
    validate(data, path)
    return data


def _as_list(v):
    return list(v) if isinstance(v, (list, tuple)) else [v]


def _check_names(path, sec, key, values, valid):
    for v in values:
        if v not in valid:
            raise UsageError(f"{path}: [{sec}] {key}: unknown {v!r}; valid: {', '.join(valid)}")


def validate(data: dict, path: str = "suite"):
    """Check names against the registries and values against their ranges."""
    from .. import lens as _lens

    r = data["render"]
    size = r.get("size", 256)
    spp = r.get("spp", 16)
    fov = r.get("fov", 185.0)
    if not isinstance(size, int) or size < 16:
        raise UsageError(f"{path}: [render] size must be an integer >= 16, got {size!r}")
    if not isinstance(spp, int) or spp < 1 or spp & (spp - 1) or math.isqrt(spp) ** 2 != spp:
        raise UsageError(f"{path}: [render] spp must be a power of four (4, 16, 64, 256: a square for the "
                         f"stratified sampler, a power of two for determinism), got {spp!r}")
    if not isinstance(fov, (int, float)) or not (10.0 <= fov <= 360.0):
        raise UsageError(f"{path}: [render] fov must be in [10, 360] deg, got {fov!r}")
    reg = registries()
    for sec in SECTION_KEYS:
        s = data.get(sec)
        if not s:
            continue
        _check_names(path, sec, "scenes", _as_list(s.get("scenes", [])), reg["scenes"])
        _check_names(path, sec, "lenses", _as_list(s.get("lenses", [])), list(_lens.MODELS))
        for lname in _as_list(s.get("lenses", [])):
            lim = _lens.MODELS[lname].max_fov_deg
            if fov > lim:
                raise UsageError(f"{path}: [{sec}] lens {lname} allows at most {lim:g} deg, render fov is {fov:g}")
    c = data.get("calibration")
    if c:
        _check_names(path, "calibration", "solvers", _as_list(c.get("solvers", [])), reg["solvers"])
        _check_names(path, "calibration", "lines", _as_list(c.get("lines", ["oracle"])), ["oracle", "auto"])
        for n in _as_list(c.get("noise_px", [0.0])):
            if not isinstance(n, (int, float)) or n < 0 or not math.isfinite(n):
                raise UsageError(f"{path}: [calibration] noise_px must be >= 0, got {n!r}")
        o = c.get("outliers", 0.0)
        if not isinstance(o, (int, float)) or not (0.0 <= o < 1.0):
            raise UsageError(f"{path}: [calibration] outliers must be a fraction in [0, 1), got {o!r}")
    ci = data.get("circle")
    if ci:
        _check_names(path, "circle", "methods", _as_list(ci.get("methods", [])), reg["circle_methods"])
    co = data.get("correction")
    if co:
        _check_names(path, "correction", "methods", _as_list(co.get("methods", [])), reg["methods"])
        _check_names(path, "correction", "views", _as_list(co.get("views", ["perspective"])), reg["views"])
        _check_names(path, "correction", "lens_sources", _as_list(co.get("lens_sources", ["true"])),
                     ["true"] + reg["solvers"])
        for sc in _as_list(co.get("scales", [1.0])):
            if not isinstance(sc, (int, float)) or not (0.0 < sc <= 64.0):
                raise UsageError(f"{path}: [correction] scales must be in (0, 64], got {sc!r}")
        fr = co.get("frames", 0)
        if not isinstance(fr, int) or fr < 0 or fr == 1:
            raise UsageError(f"{path}: [correction] frames must be 0 or >= 2, got {fr!r}")


def registries() -> dict:
    """Valid names of every registry the suites refer to (imported lazily)."""
    import scenes
    from solvers import registry as sreg

    from .. import correct
    from ..views import VIEWS
    from . import tasks

    return {"scenes": list(scenes.SCENES), "solvers": list(sreg.SOLVERS), "methods": list(correct.METHODS),
            "views": list(VIEWS), "circle_methods": list(tasks.CIRCLE_METHODS)}


def expand(data: dict) -> list[dict]:
    """All task configurations of a suite (plain JSON-able dicts)."""
    r = data["render"]
    render = {"size": r.get("size", 256), "spp": r.get("spp", 16), "seed": r.get("seed", 0),
              "fov": float(r.get("fov", 185.0))}
    tasks: list[dict] = []
    c = data.get("calibration")
    if c:
        for scene, lname, noise, lines, solver in itertools.product(
                _as_list(c.get("scenes", ["room"])), _as_list(c.get("lenses", ["equidistant"])),
                _as_list(c.get("noise_px", [0.0])), _as_list(c.get("lines", ["oracle"])),
                _as_list(c.get("solvers", ["paper+manhattan"]))):
            if lines == "auto" and noise:
                continue  # noise applies to oracle curves only
            tasks.append({"kind": "calibration", "scene": scene, "lens": lname, **render,
                          "noise_px": float(noise), "lines": lines, "outliers": float(c.get("outliers", 0.0)),
                          "solver": solver, "curve_seed": int(c.get("seed", 0)),
                          "holdout": float(c.get("holdout", 0.2))})
    ci = data.get("circle")
    if ci:
        for scene, lname, method in itertools.product(
                _as_list(ci.get("scenes", ["room"])), _as_list(ci.get("lenses", ["equidistant"])),
                _as_list(ci.get("methods", ["tangent", "robust"]))):
            tasks.append({"kind": "circle", "scene": scene, "lens": lname, **render, "method": method})
    co = data.get("correction")
    if co:
        for scene, lname, source, view, scale, method in itertools.product(
                _as_list(co.get("scenes", ["room"])), _as_list(co.get("lenses", ["equidistant"])),
                _as_list(co.get("lens_sources", ["true"])), _as_list(co.get("views", ["perspective"])),
                _as_list(co.get("scales", [1.0])), _as_list(co.get("methods", ["bilinear"]))):
            tasks.append({"kind": "correction", "scene": scene, "lens": lname, **render, "lens_source": source,
                          "view": view, "view_fov": float(co.get("fov", 90.0)), "scale": float(scale),
                          "method": method, "frames": int(co.get("frames", 0)),
                          "motion_px": float(co.get("motion_px", 0.1)),
                          "calib_noise_px": float(co.get("calib_noise_px", 0.1))})
    return tasks
