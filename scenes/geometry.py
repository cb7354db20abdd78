"""Scene descriptions: emissive planar walls with line patterns, and their
3D straight lines in machine-readable form.

A :class:`Scene` is pure data (numpy); :meth:`Scene.mitsuba_dict` and
:meth:`Scene.to_xml` turn it into something Mitsuba loads (with
:func:`scenes.plugin.register` called first).  World frame: any right-handed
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
@dataclass
class Wall:
    """An emissive parallelogram ``p = c + s ea + t eb``, ``s, t`` in [-1, 1].

    It emits on the side of ``ea x eb``.  ``layers`` are the
    :mod:`scenes.plugin` ``linepattern`` layers (wall coordinates).
    """

    c: np.ndarray
    ea: np.ndarray
    eb: np.ndarray
    bg: float = 0.1
    layers: list = field(default_factory=list)
    name: str = "wall"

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
        return {"c": list(map(float, self.c)), "ea": list(map(float, self.ea)),
                "eb": list(map(float, self.eb)), "bg": float(self.bg), "layers": self.layers}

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
    """A scene: walls, straight 3D lines, poses and metadata (all JSON-able)."""

    name: str
    walls: list
    lines: list
    families: dict
    pose: dict
    params: dict
    variants: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    description: str = ""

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
    def shapes_dict(self, mi) -> dict:
        d = {}
        for i, w in enumerate(self.walls):
            d[f"wall_{i:03d}_{w.name}"] = {
                "type": "rectangle",
                "to_world": mi.ScalarTransform4f(w.to_world().tolist()),
                "emitter": {"type": "area",
                            "radiance": {"type": "linepattern", "spec": json.dumps(w.texture_spec())}},
            }
        return d

    def mitsuba_dict(self, mi, sensor: dict, integrator: dict | None = None) -> dict:
        d = {"type": "scene", "integrator": integrator or {"type": "path", "max_depth": 1},
             "sensor": sensor}
        d.update(self.shapes_dict(mi))
        return d

    def to_xml(self, sensor_xml: str) -> str:
        """Mitsuba 3 XML of the scene with the given ``<sensor ...>`` element text."""
        out = ['<scene version="3.0.0">',
               '    <integrator type="path"><integer name="max_depth" value="1"/></integrator>',
               sensor_xml]
        for i, w in enumerate(self.walls):
            m = " ".join(f"{v:.17g}" for v in w.to_world().ravel())
            spec = quoteattr(json.dumps(w.texture_spec()))
            out += [f'    <shape type="rectangle" id="wall_{i:03d}_{w.name}">',
                    f'        <transform name="to_world"><matrix value="{m}"/></transform>',
                    '        <emitter type="area">',
                    f'            <texture type="linepattern" name="radiance"><string name="spec" value={spec}/></texture>',
                    '        </emitter>', '    </shape>']
        out.append("</scene>")
        return "\n".join(out) + "\n"

    def describe(self) -> dict:
        return {"name": self.name, "params": self.params, "families": self.families,
                "lines": self.lines, "pose": self.pose, "variants": self.variants,
                "extra": self.extra, "description": self.description}


def grid_positions(half_extent, step, margin=None):
    """Wall coordinates (in [-1, 1]) of lines spaced ``step`` (world) about the wall centre,
    offset by a third of a step so that no two walls' grids are symmetric copies."""
    margin = 0.5 * step if margin is None else margin
    n = int(math.floor((half_extent - margin) / step))
    x = (np.arange(-n, n + 1) + 1.0 / 3.0) * step
    x = x[np.abs(x) <= half_extent - margin]
    return x / half_extent
