"""Suites: TOML files that expand into the tasks of a run.

A suite has up to five sections, each a cartesian product::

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

    [correction]                   # correct -> PSNR, SSIM (vs truth, vs oracle), mosaic, flicker
    scenes = ["room"]
    lenses = ["equidistant"]
    lens_sources = ["true", "paper+manhattan"]   # "true" or a solver name
    views = ["perspective"]
    fov = 90.0
    scales = [0.25, 1, 4]
    methods = ["nearest", "bilinear"]  # each section also gets an "oracle" task per case and scale
    frames = 4                     # camera-motion frames for the excess diagnostics (0: none;
                                   # the flicker ratio needs none: a sub-pixel pan of the still image)

    [real]                         # real photographs vs their published calibration
    dir = "../shared/data/real/urban_back"   # photos and calibration relative to it
    photos = ["imgBack1.jpg", ["imgBack1.jpg", "imgBack5.jpg"]]  # a path: one photo; a list: a group
    calibration = "calib_results_Fisheye2_toolboxdir.txt"          # OCamCalib calib_results.txt (or
                                   # none: the corners' refit is the reference)
    solvers = ["paper+manhattan"]
    camera = "urban_back"          # label (default: the calibration's folder name)
    calibration_fov = 180.0        # FOV the published lens is loaded with (covers 2 max_field_deg)
    max_field_deg = 85.0           # scored up to this field angle
    corners = "imgBack_corners.csv"  # optional: the published board corners (view, corner, x, y, X, Y, Z)
    corner_photos = ["imgBack1.jpg", "imgBack2.jpg"]  # the photo of each view, in view order: the lens
                                   # is also scored against the corners' refit and on each photo's own

    [conditions]                   # named sets of render effects (scenes.effects), for [realistic]
    "blur-2" = {blur = [1.0, 3.0]} # EFFECT-LEVEL: the report's strength axis; "clean" is always defined
    all = {housing = "grey", sensor_format = "cropped", jpeg = 85}

    [realistic]                    # a render treated as a photograph: the command's pipeline, scored
    scenes = ["office"]            # against the true lens as [real] is against the published one
    lenses = ["equisolid"]
    poses = ["default", "axis"]    # the scene's named poses
    conditions = ["clean", "blur-2", "all"]
    solvers = ["auto", "paper+manhattan"]
    max_field_deg = 85.0

A section may be repeated as an array of tables (``[[calibration]]``) and
may override ``size``, ``spp``, ``seed`` and ``lens_fov`` (the ground-truth
lens's FOV) for its own tasks; in ``[correction]``, ``fov`` is the view's.
``[render]`` and every rendering section also take the lens and sensor
effects of :mod:`scenes.effects` (all off by default), the command line's
names with underscores: ``housing``, ``rim_width``, ``reflection``,
``sensor_format`` (``size`` is then the frame's width), ``blur`` (a number
or ``[centre, rim]``), ``chromatic``, ``exposure``, ``shot_noise``,
``full_well``, ``read_noise``, ``bits``, ``jpeg``; a task carries only
those not at their default (so the tasks of a suite without them are those
of old), and they reach the render and its cache key.
``[real]`` renders nothing and takes none of them.  Its paths (``dir``, then
each photo and the calibration) are relative to the repository root unless
absolute, and are resolved when the task runs: a photo or calibration that
is absent then (the GPL-2 sets in ``../shared``) makes its task a recorded
skip, not a failure.
Built-in suites live in ``harness/suites/NAME.toml``; any other value is a
path.  Every name is checked against its registry, and every value against
its type and range, when the suite is read (one line, exit 2: no value is
coerced, none fails later per task).  A top-level ``task_timeout``
(seconds, 0: none) sets the suite's per-task time limit (``run
--task-timeout`` overrides it).
"""
from __future__ import annotations

import itertools
import math
import os
import posixpath

import tomllib

import correction as correct
import scenes
from core import lens as _lens
from core.errors import UsageError
from core.views import VIEWS
from harness.runner import tasks
from harness.runner.sweep import ORACLE as ORACLE_METHOD
from scenes import effects as _effects
from solvers import registry as sreg

SUITES_DIR = os.path.join(os.path.dirname(os.path.dirname(__file__)), "suites")

RENDER_KEYS = {"size": int, "spp": int, "seed": int, "fov": float,
               **{k: object for k in _effects.KEYS}}   # effects: validated by scenes.effects
#: render settings a section may override for its own tasks (``lens_fov`` is the
#: ground-truth lens's FOV; a ``[correction]`` section's ``fov`` is its view's)
SECTION_RENDER_KEYS = {"size": "size", "spp": "spp", "seed": "seed", "lens_fov": "fov",
                       **{k: k for k in _effects.KEYS}}
SECTION_KEYS = {
    "calibration": {"scenes", "lenses", "noise_px", "lines", "outliers", "solvers", "seed", "holdout"},
    "circle": {"scenes", "lenses", "methods"},
    "correction": {"scenes", "lenses", "lens_sources", "views", "fov", "scales", "methods", "frames",
                   "motion_px", "calib_noise_px"},
    "real": {"dir", "photos", "calibration", "solvers", "camera", "calibration_fov", "max_field_deg", "corners",
             "corner_photos"},
    "realistic": {"scenes", "lenses", "poses", "conditions", "solvers", "max_field_deg"},
}
#: the condition every ``[realistic]`` section may name without defining it: no effect
CLEAN = "clean"
#: sections that render nothing (no ``size``/``spp``/``seed``/``lens_fov`` overrides)
NO_RENDER = {"real"}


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
    except UnicodeDecodeError as e:
        raise UsageError(f"{path}: not a UTF-8 text file (TOML is UTF-8): byte {e.start}") from None
    except OSError as e:
        raise UsageError(f"{path}: cannot read: {e.strerror}") from None
    data.setdefault("name", os.path.splitext(os.path.basename(path))[0])
    data["_path"] = path
    unknown = set(data) - {"name", "description", "render", "conditions", "task_timeout", "_path"} - set(SECTION_KEYS)
    if unknown:
        raise UsageError(f"{path}: unknown section(s) {', '.join(sorted(unknown))}; "
                         f"valid: render, conditions, {', '.join(SECTION_KEYS)}")
    render = data.setdefault("render", {})
    for k in render:
        if k not in RENDER_KEYS:
            raise UsageError(f"{path}: [render] unknown key {k!r}; valid: {', '.join(RENDER_KEYS)}")
    if not isinstance(data["name"], str) or not data["name"]:
        raise UsageError(f"{path}: name must be a non-empty string, got {data['name']!r}")
    if "task_timeout" in data:
        _number(path, "suite", "task_timeout", data["task_timeout"], 0.0, 7 * 86400.0)
    if not isinstance(render, dict):
        raise UsageError(f"{path}: [render] must be a table")
    _check_raw_render(path, "render", render)
    for sec, keys in SECTION_KEYS.items():
        allowed = keys if sec in NO_RENDER else keys | set(SECTION_RENDER_KEYS)
        raw = data.get(sec)
        if raw is not None and not (isinstance(raw, dict) or (isinstance(raw, list)
                                                               and all(isinstance(x, dict) for x in raw))):
            raise UsageError(f"{path}: [{sec}] must be a table (or [[{sec}]] tables)")
        for part in sections(data, sec):
            if sec not in NO_RENDER:
                _check_raw_render(path, sec, {k: v for k, v in part.items() if k in ("size", "spp", "seed")},
                                  lens_fov=part.get("lens_fov"))
            for k in part:
                if k not in allowed:
                    raise UsageError(f"{path}: [{sec}] unknown key {k!r}; valid: {', '.join(sorted(allowed))}")
    validate(data, path)
    return data


#: the largest fisheye image a suite may ask for (px a side)
MAX_SIZE = 8192


def _number(path, sec, key, v, lo, hi, integer=False, lo_open=False):
    """``v`` if it is a number (an integer when ``integer``; never a bool, a string or a list) in
    ``[lo, hi]`` (``(lo, hi]`` when ``lo_open``), else a :class:`UsageError` naming it."""
    kind = "an integer" if integer else "a number"
    ok_type = (isinstance(v, int) if integer else isinstance(v, (int, float))) and not isinstance(v, bool)
    if not ok_type or not math.isfinite(v) or (v <= lo if lo_open else v < lo) or v > hi:
        rng = f"{'(' if lo_open else '['}{_g(lo)}, {_g(hi)}]"
        raise UsageError(f"{path}: [{sec}] {key} must be in {rng} ({kind}), got {v!r}")
    return v


def _g(x):
    return str(x) if isinstance(x, int) else f"{x:g}"


def _numbers(path, sec, key, v, lo, hi, **kw):
    """Each of a scalar-or-list value checked by :func:`_number`."""
    for x in _as_list(v):
        _number(path, sec, key, x, lo, hi, **kw)


def _strings(path, sec, key, v):
    for x in _as_list(v):
        if not isinstance(x, str):
            raise UsageError(f"{path}: [{sec}] {key}: each entry must be a name (a string), got {x!r}")


def _check_raw_render(path, sec, r, lens_fov=None):
    """The render settings as written (before any conversion): types and ranges."""
    if "size" in r:
        _number(path, sec, "size", r["size"], 16, MAX_SIZE, integer=True)
    if "spp" in r:
        _number(path, sec, "spp", r["spp"], 1, 1 << 20, integer=True)
    if "seed" in r:
        _number(path, sec, "seed", r["seed"], 0, 2 ** 31 - 1, integer=True)
    if "fov" in r:
        _number(path, sec, "fov", r["fov"], 10.0, 360.0)
    if lens_fov is not None:
        _number(path, sec, "lens_fov", lens_fov, 10.0, 360.0)


def sections(data: dict, sec: str) -> list[dict]:
    """A section as a list: ``[sec]`` gives one table, ``[[sec]]`` several."""
    v = data.get(sec)
    if v is None:
        return []
    return [v] if isinstance(v, dict) else list(v)


def render_of(data: dict, part: dict) -> dict:
    """The render settings of one section: the suite's [render], overridden by the section's keys."""
    r = dict(data.get("render", {}))
    r.update({SECTION_RENDER_KEYS[k]: v for k, v in part.items() if k in SECTION_RENDER_KEYS})
    out = {"size": r.get("size", 256), "spp": r.get("spp", 16), "seed": r.get("seed", 0),
           "fov": float(r.get("fov", 185.0))}
    # effects: only those not at their default, canonical (UsageError on a bad value)
    out.update(_effects.effect_settings(**{k: r[k] for k in _effects.KEYS if k in r}))
    return out


def _render_checked(path, sec, data, part):
    """:func:`render_of`, a bad effect's error naming the suite and the section."""
    try:
        return render_of(data, part)
    except UsageError as e:
        raise UsageError(f"{path}: [{sec}] {e}") from None


def _as_list(v):
    return list(v) if isinstance(v, (list, tuple)) else [v]


def _check_names(path, sec, key, values, valid):
    for v in values:
        if v not in valid:
            raise UsageError(f"{path}: [{sec}] {key}: unknown {v!r}; valid: {', '.join(valid)}")


def validate(data: dict, path: str = "suite"):
    """Check names against the registries and values against their ranges."""
    reg = registries()
    conds = conditions_of(data, path)
    _check_render(path, "render", _render_checked(path, "render", data, {}))
    for sec in SECTION_KEYS:
        for s in sections(data, sec):
            _validate_section(path, sec, s, {} if sec in NO_RENDER else _render_checked(path, sec, data, s), reg,
                              conds)


def _check_render(path, sec, r):
    size, spp, fov = r["size"], r["spp"], r["fov"]
    if not isinstance(size, int) or size < 16:
        raise UsageError(f"{path}: [{sec}] size must be an integer >= 16, got {size!r}")
    if not isinstance(spp, int) or spp < 1 or spp & (spp - 1) or math.isqrt(spp) ** 2 != spp:
        raise UsageError(f"{path}: [{sec}] spp must be a power of four (4, 16, 64, 256: a square for the "
                         f"stratified sampler, a power of two for determinism), got {spp!r}")
    if not isinstance(fov, (int, float)) or not (10.0 <= fov <= 360.0):
        raise UsageError(f"{path}: [{sec}] fov must be in [10, 360] deg, got {fov!r}")


def conditions_of(data: dict, path: str = "suite") -> dict:
    """The suite's named conditions (``[conditions]``: name -> effects), canonical, with ``clean`` = none.

    A condition is a table of :mod:`scenes.effects` keys, e.g.
    ``blur-2 = {blur = [1.0, 3.0]}``; it is laid over the section's own
    render settings.  Names ``EFFECT-LEVEL`` (a trailing integer strength)
    give the report's error-against-strength figure its x axis.
    """
    raw = data.get("conditions", {})
    if not isinstance(raw, dict):
        raise UsageError(f"{path}: [conditions] must be a table of name = {{effect = value, ...}}")
    out = {CLEAN: {}}
    for name, eff in raw.items():
        if not isinstance(eff, dict):
            raise UsageError(f"{path}: [conditions] {name} must be a table of effects, got {eff!r}")
        try:
            out[name] = _effects.effect_settings(**eff)
        except UsageError as e:
            raise UsageError(f"{path}: [conditions] {name}: {e}") from None
    return out


def _validate_realistic(path, s, render, reg, conds):
    sec = "realistic"
    _check_names(path, sec, "solvers", _as_list(s.get("solvers", ["auto"])), reg["solvers"])
    _check_names(path, sec, "conditions", _as_list(s.get("conditions", [CLEAN])), list(conds))
    for scene in _as_list(s.get("scenes", ["room"])):
        poses = ["default", *scenes.build(scene).variants]
        _check_names(path, sec, f"poses (scene {scene})", _as_list(s.get("poses", ["default"])), poses)
    for c in _as_list(s.get("conditions", [CLEAN])):
        try:
            render_of({"render": render}, conds[c])
        except UsageError as e:
            raise UsageError(f"{path}: [{sec}] condition {c}: {e}") from None
    mf = s.get("max_field_deg", 85.0)
    if not isinstance(mf, (int, float)) or isinstance(mf, bool) or not (0.0 < mf < 180.0):
        raise UsageError(f"{path}: [{sec}] max_field_deg must be in (0, 180) deg, got {mf!r}")


def _validate_types(path, sec, s):
    """Every key of a section: its type and range (names are checked against registries after)."""
    for k in ("scenes", "lenses", "solvers", "methods", "views", "lens_sources", "lines", "poses", "conditions"):
        if k in s:
            _strings(path, sec, k, s[k])
    if sec == "calibration":
        _numbers(path, sec, "noise_px", s.get("noise_px", 0.0), 0.0, 1e3)
        _number(path, sec, "outliers", s.get("outliers", 0.0), 0.0, 0.999)
        _number(path, sec, "holdout", s.get("holdout", 0.2), 0.0, 0.9)
        _number(path, sec, "seed", s.get("seed", 0), 0, 2 ** 31 - 1, integer=True)
    elif sec == "correction":
        _number(path, sec, "fov", s.get("fov", 90.0), 0.0, 360.0, lo_open=True)
        _numbers(path, sec, "scales", s.get("scales", [1.0]), 0.0, 64.0, lo_open=True)
        _number(path, sec, "frames", s.get("frames", 0), 0, 10000, integer=True)
        _number(path, sec, "motion_px", s.get("motion_px", 0.1), 0.0, 1e4, lo_open=True)
        _number(path, sec, "calib_noise_px", s.get("calib_noise_px", 0.1), 0.0, 1e3)
    elif sec in ("real", "realistic"):
        if "max_field_deg" in s:
            _number(path, sec, "max_field_deg", s["max_field_deg"], 0.0, 179.999, lo_open=True)
        if "calibration_fov" in s:
            _number(path, sec, "calibration_fov", s["calibration_fov"], 0.0, 360.0, lo_open=True)


def _validate_section(path, sec, s, render, reg, conds=None):
    _validate_types(path, sec, s)
    if sec == "real":
        _validate_real(path, s, reg)
        return
    _check_render(path, sec, render)
    if sec == "realistic":
        _validate_realistic(path, s, render, reg, conds if conds is not None else {CLEAN: {}})
    fov = render["fov"]
    _check_names(path, sec, "scenes", _as_list(s.get("scenes", [])), reg["scenes"])
    _check_names(path, sec, "lenses", _as_list(s.get("lenses", [])), list(_lens.MODELS))
    for lname in _as_list(s.get("lenses", [])):
        lim = _lens.MODELS[lname].max_fov_deg
        if fov > lim:
            raise UsageError(f"{path}: [{sec}] lens {lname} allows at most {lim:g} deg, render fov is {fov:g}")
    if sec == "calibration":
        _check_names(path, sec, "solvers", _as_list(s.get("solvers", [])), reg["solvers"])
        _check_names(path, sec, "lines", _as_list(s.get("lines", ["oracle"])), ["oracle", "auto"])
        for n in _as_list(s.get("noise_px", [0.0])):
            if not isinstance(n, (int, float)) or n < 0 or not math.isfinite(n):
                raise UsageError(f"{path}: [{sec}] noise_px must be >= 0, got {n!r}")
        o = s.get("outliers", 0.0)
        if not isinstance(o, (int, float)) or not (0.0 <= o < 1.0):
            raise UsageError(f"{path}: [{sec}] outliers must be a fraction in [0, 1), got {o!r}")
    elif sec == "circle":
        _check_names(path, sec, "methods", _as_list(s.get("methods", [])), reg["circle_methods"])
    elif sec == "correction":
        _check_names(path, sec, "methods", _as_list(s.get("methods", [])), reg["methods"])
        _check_names(path, sec, "views", _as_list(s.get("views", ["perspective"])), reg["views"])
        _check_names(path, sec, "lens_sources", _as_list(s.get("lens_sources", ["true"])),
                     ["true"] + reg["solvers"])
        for sc in _as_list(s.get("scales", [1.0])):
            if not isinstance(sc, (int, float)) or not (0.0 < sc <= 64.0):
                raise UsageError(f"{path}: [{sec}] scales must be in (0, 64], got {sc!r}")
        fr = s.get("frames", 0)
        if not isinstance(fr, int) or fr < 0 or fr == 1:
            raise UsageError(f"{path}: [{sec}] frames must be 0 or >= 2, got {fr!r}")


def _validate_real(path, s, reg):
    """A ``[real]`` section: photo entries, the calibration path, solvers, the scoring angles."""
    sec = "real"
    for k in ("dir", "calibration", "camera"):
        if k in s and (not isinstance(s[k], str) or not s[k]):
            raise UsageError(f"{path}: [{sec}] {k} must be a non-empty string, got {s[k]!r}")
    if "calibration" not in s and "corners" not in s:
        raise UsageError(f"{path}: [{sec}] needs a calibration (the published calib_results.txt) or the "
                         f"published board corners (corners, refitted as the reference)")
    photos = s.get("photos")
    if not isinstance(photos, list) or not photos:
        raise UsageError(f"{path}: [{sec}] photos must be a non-empty list (a path: one photo; a list of "
                         f"paths: a group of photos of one camera), got {photos!r}")
    for p in photos:
        group = p if isinstance(p, list) else [p]
        if not group or not all(isinstance(x, str) and x for x in group):
            raise UsageError(f"{path}: [{sec}] photos: each entry is a path or a non-empty list of paths, "
                             f"got {p!r}")
    _check_names(path, sec, "solvers", _as_list(s.get("solvers", ["paper+manhattan"])), reg["solvers"])
    if "corners" in s or "corner_photos" in s:
        cp = s.get("corner_photos")
        if not isinstance(s.get("corners"), str) or not s["corners"]:
            raise UsageError(f"{path}: [{sec}] corners must be the path of the published board corners (CSV), "
                             f"got {s.get('corners')!r}")
        if not isinstance(cp, list) or not cp or not all(isinstance(x, str) and x for x in cp):
            raise UsageError(f"{path}: [{sec}] corner_photos must list the photo of each view of {s['corners']} "
                             f"in view order, got {cp!r}")
    mf = s.get("max_field_deg", 85.0)
    if not isinstance(mf, (int, float)) or isinstance(mf, bool) or not (0.0 < mf < 180.0):
        raise UsageError(f"{path}: [{sec}] max_field_deg must be in (0, 180) deg, got {mf!r}")
    fov = s.get("calibration_fov", 180.0)
    if not isinstance(fov, (int, float)) or isinstance(fov, bool) or not (2 * mf <= fov <= 360.0):
        raise UsageError(f"{path}: [{sec}] calibration_fov must be in [2 max_field_deg, 360] = "
                         f"[{2 * mf:g}, 360] deg, got {fov!r}")


def _real_path(root, p):
    """``p`` joined to the section's ``dir`` (both as written: resolved against the repository at run time)."""
    return p if posixpath.isabs(p) else posixpath.normpath(posixpath.join(root, p))


def registries() -> dict:
    """Valid names of every registry the suites refer to (imported lazily)."""

    return {"scenes": list(scenes.SCENES), "solvers": list(sreg.SOLVERS),
            "methods": [*correct.METHODS, ORACLE_METHOD],
            "views": list(VIEWS), "circle_methods": list(tasks.CIRCLE_METHODS)}


def expand(data: dict) -> list[dict]:
    """All task configurations of a suite (plain JSON-able dicts), in suite order."""
    tasks: list[dict] = []
    for c in sections(data, "calibration"):
        render = render_of(data, c)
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
    for ci in sections(data, "circle"):
        render = render_of(data, ci)
        for scene, lname, method in itertools.product(
                _as_list(ci.get("scenes", ["room"])), _as_list(ci.get("lenses", ["equidistant"])),
                _as_list(ci.get("methods", ["tangent", "robust"]))):
            tasks.append({"kind": "circle", "scene": scene, "lens": lname, **render, "method": method})
    for co in sections(data, "correction"):
        render = render_of(data, co)
        # every section's oracle as a row of its own (its F and its PSNR against the truth), once
        methods = [*_as_list(co.get("methods", ["bilinear"])), ORACLE_METHOD]
        for scene, lname, source, view, scale, method in itertools.product(
                _as_list(co.get("scenes", ["room"])), _as_list(co.get("lenses", ["equidistant"])),
                _as_list(co.get("lens_sources", ["true"])), _as_list(co.get("views", ["perspective"])),
                _as_list(co.get("scales", [1.0])), dict.fromkeys(methods)):
            tasks.append({"kind": "correction", "scene": scene, "lens": lname, **render, "lens_source": source,
                          "view": view, "view_fov": float(co.get("fov", 90.0)), "scale": float(scale),
                          "method": method, "frames": int(co.get("frames", 0)),
                          "motion_px": float(co.get("motion_px", 0.1)),
                          "calib_noise_px": float(co.get("calib_noise_px", 0.1))})
    for re_ in sections(data, "real"):
        root = re_.get("dir", ".")
        calib = _real_path(root, re_["calibration"]) if re_.get("calibration") else None
        first = calib or _real_path(root, re_["corners"])
        camera = re_.get("camera") or posixpath.basename(posixpath.dirname(first)) or first
        for entry, solver in itertools.product(re_["photos"], _as_list(re_.get("solvers", ["paper+manhattan"]))):
            photos = [_real_path(root, p) for p in (entry if isinstance(entry, list) else [entry])]
            corners = {}
            if re_.get("corners"):
                views = {_real_path(root, p): k for k, p in enumerate(re_["corner_photos"])}
                corners = {"corners": _real_path(root, re_["corners"]),
                           "corner_views": [views.get(p) for p in photos]}
                if calib is None:  # the refit is the reference, started at the first view's photo's circle
                    corners["reference_photo"] = _real_path(root, re_["corner_photos"][0])
            tasks.append({"kind": "real", "camera": camera,
                          "photo": "+".join(posixpath.splitext(posixpath.basename(p))[0] for p in photos),
                          "photos": photos, "group": isinstance(entry, list), "calibration": calib,
                          "calibration_fov": float(re_.get("calibration_fov", 180.0)),
                          "max_field_deg": float(re_.get("max_field_deg", 85.0)), "solver": solver, **corners})
    conds = conditions_of(data)
    for rs in sections(data, "realistic"):
        base = render_of(data, rs)
        for scene, lname, pose, cond, solver in itertools.product(
                _as_list(rs.get("scenes", ["room"])), _as_list(rs.get("lenses", ["equidistant"])),
                _as_list(rs.get("poses", ["default"])), _as_list(rs.get("conditions", [CLEAN])),
                _as_list(rs.get("solvers", ["auto"]))):
            render = render_of({"render": base}, conds[cond])
            tasks.append({"kind": "realistic", "scene": scene, "lens": lname, "pose": pose, "condition": cond,
                          **render, "solver": solver, "max_field_deg": float(rs.get("max_field_deg", 85.0))})
    seen, out = set(), []
    for t in tasks:  # the same task listed by two sections runs once
        k = repr(sorted(t.items()))
        if k not in seen:
            seen.add(k)
            out.append(t)
    return out
