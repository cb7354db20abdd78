"""Scene descriptions: emissive planar walls with line patterns, and their
3D straight lines in machine-readable form.

A :class:`Scene` is pure data (numpy); :meth:`Scene.mitsuba_description` is
the one description of it for Mitsuba, which :meth:`Scene.mitsuba_dict`
(``mi.load_dict``) and :meth:`Scene.to_xml` (XML) write in two forms that
Mitsuba loads (with :func:`scenes.plugin.register` called first).  World frame: any right-handed
frame; every scene here uses x right, y down, z forward for its identity
camera (so the identity pose looks along +z with image-up = -y).

Poses are ``{"R_world_from_cam": 3x3, "centre": [x, y, z]}`` with the camera
frame x right, y down, z forward.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

import numpy as np

from core.geometry import euler_rotation


# ---------------------------------------------------------------------------
# poses
# ---------------------------------------------------------------------------
def pose_from_angles(rx_deg=0.0, ry_deg=0.0, rz_deg=0.0, centre=(0.0, 0.0, 0.0)) -> dict:
    """Pose with ``R_world_from_cam = Rx(rx) @ Ry(ry) @ Rz(rz)`` (degrees,
    :func:`core.geometry.euler_rotation` of ``"xyz"``) at ``centre``."""
    R = euler_rotation("xyz", (rx_deg, ry_deg, rz_deg))
    return make_pose(R, centre)


def make_pose(R, centre) -> dict:
    R = np.asarray(R, float)
    return {"R_world_from_cam": R.tolist(), "centre": [float(c) for c in centre]}


def pose_arrays(pose):
    """``(R (3, 3), centre (3,))`` of a pose dict."""
    return np.asarray(pose["R_world_from_cam"], float), np.asarray(pose["centre"], float)


# ---------------------------------------------------------------------------
# walls and lines
# ---------------------------------------------------------------------------
#: what a wall is made of (:attr:`Wall.material`)
MATERIALS = ("emitter", "diffuse", "light")

#: keyword arguments of every ``mi.load_dict`` of a scene (:meth:`Scene.mitsuba_scene`).
#: Mitsuba's default ``optimize=True`` merges identical objects (the lit scenes' equal
#: lights and BSDFs) and leaves the scene's emitters in a different order from load to
#: load, so emitter sampling (``path`` with ``max_depth`` > 1) drew another noise
#: realisation each time (max abs 0.4 - 1.0 at 16 spp on the office); emitter-only
#: scenes render bit-identically either way.
LOAD_OPTIONS = {"optimize": False}


@dataclass
class Wall:
    """A parallelogram ``p = c + s ea + t eb``, ``s, t`` in [-1, 1].

    ``material`` ``"emitter"`` (the line-grid scenes): it emits the
    ``linepattern`` radiance on the side of ``ea x eb``.  ``"diffuse"``: a
    two-sided diffuse surface whose reflectance is the ``linepattern``
    texture (a plain float when it has no layers).  ``"light"``: a
    rectangle area light of constant radiance ``bg`` on the side of
    ``ea x eb``.  ``layers`` are the :mod:`scenes.plugin` ``linepattern``
    layers (wall coordinates).
    """

    c: np.ndarray
    ea: np.ndarray
    eb: np.ndarray
    bg: float = 0.1
    layers: list = field(default_factory=list)
    name: str = "wall"
    material: str = "emitter"

    @property
    def normal(self):
        n = np.cross(self.ea, self.eb)
        return n / np.linalg.norm(n)

    def point(self, s, t):
        return self.c + s * self.ea + t * self.eb

    def to_world(self) -> np.ndarray:
        """4x4 matrix taking Mitsuba's ``rectangle`` ([-1, 1]², +z normal) onto the wall."""
        M = np.eye(4)
        M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = self.ea, self.eb, self.normal, self.c
        return M

    def texture_spec(self) -> dict:
        d = {"c": list(map(float, self.c)), "ea": list(map(float, self.ea)),
             "eb": list(map(float, self.eb)), "bg": float(self.bg), "layers": self.layers}
        if self.material != "emitter":   # today's emitter walls keep their spec (and cache keys)
            d["material"] = self.material
        return d

    @property
    def textured(self) -> bool:
        """True when Mitsuba sees this wall's ``linepattern`` texture (not a plain value)."""
        return self.material == "emitter" or (self.material == "diffuse" and bool(self.layers))

    def mitsuba_shape(self) -> dict:
        """The wall as a Mitsuba ``rectangle`` description."""
        if self.material not in MATERIALS:
            raise ValueError(f"wall {self.name}: unknown material {self.material!r}")
        tex = {"type": "linepattern", "spec": json.dumps(self.texture_spec())} if self.textured \
            else float(self.bg)
        d = {"type": "rectangle", "to_world": self.to_world()}
        if self.material == "emitter":
            d["emitter"] = {"type": "area", "radiance": tex}
        elif self.material == "light":
            d["emitter"] = {"type": "area", "radiance": float(self.bg)}
            d["bsdf"] = {"type": "diffuse", "reflectance": 0.0}
        else:
            d["bsdf"] = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": tex}}
        return d

    def add_lines(self, axis, positions, width, value, lines=None, family=-1, eye=None):
        """Stripes at evenly spaced ``positions`` of wall coordinate ``axis`` ('s' or 't').

        ``width`` is a world width, or with ``eye`` an angular width (rad) seen
        from ``eye`` (``glines``).  Appends their centre lines (3D segments
        across the wall) to ``lines``.
        """
        pos = np.asarray(positions, float)
        if len(pos) == 0:
            return
        step = float(pos[1] - pos[0]) if len(pos) > 1 else 1.0
        if len(pos) > 1 and not np.allclose(np.diff(pos), step):
            raise ValueError("positions must be evenly spaced")
        layer = {"kind": "lines", "axis": axis, "start": float(pos[0]), "step": step,
                 "count": int(len(pos)), "value": float(value)}
        if eye is None:
            layer["width"] = float(width)
        else:
            layer.update(kind="glines", angle=float(width), eye=[float(e) for e in eye])
        self.layers.append(layer)
        if lines is not None:
            for x in pos:
                p0, p1 = (self.point(x, -1.0), self.point(x, 1.0)) if axis == "s" else \
                    (self.point(-1.0, x), self.point(1.0, x))
                lines.append({"family": family, "p0": p0.tolist(), "p1": p1.tolist()})


@dataclass
class Scene:
    """A scene: walls, straight 3D lines, poses and metadata (all JSON-able).

    ``objects`` are other Mitsuba shapes (``{"name", "desc"}``, e.g. the
    curved clutter's spheres); ``integrator`` is the Mitsuba integrator
    (None: ``path`` with ``max_depth = 1``, the emitter-only line-grid
    scenes).
    """

    name: str
    walls: list
    lines: list
    families: dict
    pose: dict
    params: dict
    variants: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    description: str = ""
    objects: list = field(default_factory=list)
    integrator: dict | None = None

    def __post_init__(self):
        for i, L in enumerate(self.lines):
            L["id"] = i

    def pose_named(self, name=None) -> dict:
        if name in (None, "default"):
            return self.pose
        if name not in self.variants:
            raise KeyError(name)
        return self.variants[name]

    # -- Mitsuba ------------------------------------------------------------
    def integrator_description(self) -> dict:
        """The scene's Mitsuba integrator (default ``path``, ``max_depth = 1``: emitters only)."""
        return dict(self.integrator) if self.integrator else {"type": "path", "max_depth": 1}

    def integrator_label(self) -> str:
        """The integrator as ``truth.json`` records it."""
        if not self.integrator:
            return "path max_depth=1 (emitters only)"
        d = self.integrator
        return f"{d['type']} max_depth={d.get('max_depth', -1)} (area lights, diffuse surfaces)"

    def mitsuba_description(self, sensor: dict, integrator: dict | None = None) -> dict:
        """The scene as one plain description (see :func:`mitsuba_dict`, :func:`mitsuba_xml`).

        ``sensor`` is a sensor description (:mod:`scenes.sensors`); every wall
        is a ``rectangle`` (:meth:`Wall.mitsuba_shape`), then the ``objects``;
        the integrator is ``integrator`` or the scene's own.
        """
        d = {"type": "scene", "integrator": integrator or self.integrator_description(),
             "sensor": sensor}
        for i, w in enumerate(self.walls):
            d[f"wall_{i:03d}_{w.name}"] = w.mitsuba_shape()
        for o in self.objects:
            d[f"object_{o['name']}"] = o["desc"]
        return d

    def mitsuba_dict(self, mi, sensor: dict, integrator: dict | None = None) -> dict:
        """The scene for ``mi.load_dict``."""
        return mitsuba_dict(mi, self.mitsuba_description(sensor, integrator))

    def mitsuba_scene(self, mi, sensor: dict, integrator: dict | None = None):
        """The loaded Mitsuba scene: ``mi.load_dict`` of :meth:`mitsuba_dict` with
        :data:`LOAD_OPTIONS` (emitters in declaration order: reproducible renders)."""
        return mi.load_dict(self.mitsuba_dict(mi, sensor, integrator), **LOAD_OPTIONS)

    def to_xml(self, sensor: dict, integrator: dict | None = None) -> str:
        """The scene as Mitsuba 3 XML (loads with ``mi.load_file`` after :func:`scenes.plugin.register`;
        ``mi.load_file(path, optimize=False)`` renders the lit scenes reproducibly, see
        :data:`LOAD_OPTIONS`)."""
        return mitsuba_xml(self.mitsuba_description(sensor, integrator))

    def describe(self) -> dict:
        d = {"name": self.name, "params": self.params, "families": self.families,
             "lines": self.lines, "pose": self.pose, "variants": self.variants,
             "extra": self.extra, "description": self.description}
        if self.integrator:            # only the lit scenes: today's scenes keep their cache keys
            d["integrator"] = self.integrator
            d["load"] = dict(LOAD_OPTIONS)   # their renders before it were irreproducible
        if self.objects:
            d["objects"] = [{"name": o["name"], "desc": _plain(o["desc"])} for o in self.objects]
        return d


def _plain(desc):
    """A description with its 4x4 arrays as lists (JSON-able)."""
    return {k: (_plain(v) if isinstance(v, dict) else v.tolist() if isinstance(v, np.ndarray) else v)
            for k, v in desc.items()}


def grid_positions(half_extent, step, margin=None):
    """Wall coordinates (in [-1, 1]) of lines spaced ``step`` (world) about the wall centre,
    offset by a third of a step so that no two walls' grids are symmetric copies."""
    margin = 0.5 * step if margin is None else margin
    n = int(math.floor((half_extent - margin) / step))
    x = (np.arange(-n, n + 1) + 1.0 / 3.0) * step
    x = x[np.abs(x) <= half_extent - margin]
    return x / half_extent


# ---------------------------------------------------------------------------
# one description, two forms: mi.load_dict and XML
# ---------------------------------------------------------------------------
#: XML element of each plugin type used by the harness
PLUGIN_TAGS = {"scene": "scene", "path": "integrator", "rectangle": "shape", "area": "emitter",
               "linepattern": "texture", "hdrfilm": "film", "tent": "rfilter", "box": "rfilter",
               "gaussian": "rfilter", "stratified": "sampler", "independent": "sampler",
               "fisheye": "sensor", "equirect": "sensor", "cylindrical": "sensor", "perspective": "sensor",
               "diffuse": "bsdf", "twosided": "bsdf", "sphere": "shape"}


def mitsuba_dict(mi, desc: dict) -> dict:
    """A description for ``mi.load_dict``: every 4x4 array becomes a ``ScalarTransform4f``.

    A description is the dict form of ``mi.load_dict`` with plain values
    (str, bool, int, float, nested plugin dicts) and ``to_world`` transforms
    as 4x4 numpy arrays; :func:`mitsuba_xml` writes the same description as
    XML.
    """
    out = {}
    for k, v in desc.items():
        if isinstance(v, dict):
            out[k] = mitsuba_dict(mi, v)
        elif isinstance(v, np.ndarray):
            out[k] = mi.ScalarTransform4f(np.asarray(v, float).tolist())
        else:
            out[k] = v
    return out


def _xml_leaf(name, v) -> str:
    if isinstance(v, np.ndarray):
        m = " ".join(f"{x:.17g}" for x in np.asarray(v, float).ravel())
        return f'<transform name="{name}"><matrix value="{m}"/></transform>'
    if isinstance(v, bool):
        return f'<boolean name="{name}" value="{str(v).lower()}"/>'
    if isinstance(v, (int, np.integer)):
        return f'<integer name="{name}" value="{int(v)}"/>'
    if isinstance(v, (float, np.floating)):
        return f'<float name="{name}" value="{float(v)!r}"/>'
    if isinstance(v, str):
        return f'<string name="{name}" value={quoteattr(v)}/>'
    raise TypeError(f"no Mitsuba XML for {name} = {type(v).__name__}")


def _xml_object(name, desc, depth) -> list:
    """Lines of one plugin element; on one line when no child has children of its own."""
    tag = PLUGIN_TAGS[desc["type"]]
    attr = f' type="{desc["type"]}"'
    if tag == "shape":
        attr += f' id="{name}"'
    elif tag == "texture":
        attr += f' name="{name}"'
    items = [(k, v) for k, v in desc.items() if k != "type"]
    pad = "    " * depth
    if all(not isinstance(v, dict) or all(k2 == "type" for k2 in v) for _, v in items):
        inner = "".join(_xml_object(k, v, 0)[0] if isinstance(v, dict) else _xml_leaf(k, v) for k, v in items)
        return [f"{pad}<{tag}{attr}>{inner}</{tag}>" if inner else f"{pad}<{tag}{attr}/>"]
    out = [f"{pad}<{tag}{attr}>"]
    for k, v in items:
        out += _xml_object(k, v, depth + 1) if isinstance(v, dict) else [f"{pad}    {_xml_leaf(k, v)}"]
    return out + [f"{pad}</{tag}>"]


def mitsuba_xml(desc: dict) -> str:
    """Mitsuba 3 XML text of a scene description (see :func:`mitsuba_dict`)."""
    body = [ln for k, v in desc.items() if k != "type" for ln in _xml_object(k, v, 1)]
    return "\n".join(['<scene version="3.0.0">', *body, "</scene>"]) + "\n"
