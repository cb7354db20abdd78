"""Lit scenes with what photographs have: ``office`` (a corridor office) and the
parts they are built from (also used by :mod:`scenes.target`).

Unlike the line-grid scenes (emissive walls, ``path`` with ``max_depth = 1``)
these are lit by rectangle area lights on the ceiling and path traced
(``path``, ``max_depth = 3``: direct light and one indirect bounce); every
surface is a two-sided diffuse ``rectangle`` whose reflectance is a
``linepattern`` texture (seeded value noise, tiles, grout, ceiling grid) or a
plain value.

Every declared line is a 3D segment ``{"family", "p0", "p1", "kind",
"group"}``: ``kind`` ``"stripe"`` (painted: grout, tile diagonals, ceiling
grid; great-circle stripes of ``line_px`` at the lens centre, as in
:mod:`scenes.library`) or ``"edge"`` (a step edge where two surfaces of
different albedo or orientation meet: room corners, door frames, baseboard
tops and feet, lights, clutter boxes); ``group`` names what it belongs to.
Edges shorter than 0.15 m (baseboard ends, the feet of door jambs) are not
declared.  Curved clutter (spheres) is in ``extra["curved"]``, never in
``lines``.  World frame: x along the corridor, y down, z across it.
"""
from __future__ import annotations

import math

import numpy as np

from core.geometry import euler_rotation
from scenes.geometry import Scene, Wall, make_pose, pose_from_angles

AXES = np.eye(3)
#: the lit scenes' integrator: direct light plus one indirect bounce
PATH_INTEGRATOR = {"type": "path", "max_depth": 3}
ROOM_FAMILIES = {"0": [1.0, 0.0, 0.0], "1": [0.0, 1.0, 0.0], "2": [0.0, 0.0, 1.0]}


def _line(lines, family, p0, p1, kind, group):
    lines.append({"family": int(family), "p0": [float(a) for a in p0], "p1": [float(a) for a in p1],
                  "kind": kind, "group": group})


def noise_layer(seed, amp=0.2, scale=(0.4, 0.08), weight=(1.0, 0.5)) -> dict:
    """A ``linepattern`` ``noise`` layer: albedo times ``1 + amp * n``, ``n`` in [-1, 1]."""
    return {"kind": "noise", "scale": [float(s) for s in scale], "weight": [float(w) for w in weight],
            "amp": float(amp), "seed": int(seed)}


def glines3(origin, along, step, count, angle, eye, value) -> dict:
    """A ``linepattern`` ``glines3`` layer (great-circle stripes along ``along``)."""
    return {"kind": "glines3", "origin": [float(a) for a in origin], "along": [float(a) for a in along],
            "step": [float(a) for a in step], "count": int(count), "angle": float(angle),
            "eye": [float(e) for e in eye], "value": float(value)}


def box_walls(centre, R, half, albedo, name, skip=()):
    """The faces of a box (outward ``ea x eb``), two-sided diffuse.

    ``R`` columns are the box axes, ``half`` its half extents; ``albedo`` a
    float or ``{face: float}`` with faces named ``"+0"``, ``"-0"``, ...,
    ``"-2"`` (box axes); faces in ``skip`` are left out (against a wall or
    the floor, never seen).
    """
    centre, R, half = np.asarray(centre, float), np.asarray(R, float), np.asarray(half, float)
    out = []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        for sign in (+1, -1):
            face = f"{'+' if sign > 0 else '-'}{k}"
            if face in skip:
                continue
            ea, eb = R[:, i] * half[i], R[:, j] * half[j]
            if sign < 0:
                ea, eb = eb, ea
            a = albedo.get(face, albedo.get("*", 0.5)) if isinstance(albedo, dict) else albedo
            out.append(Wall(centre + sign * half[k] * R[:, k], ea, eb, bg=float(a), layers=[],
                            name=f"{name}{face}", material="diffuse"))
    return out


def box_edges(centre, R, half, families, group, lines):
    """All 12 edges of a box as ``"edge"`` lines (edge along box axis k: ``families[k]``)."""
    centre, R, half = np.asarray(centre, float), np.asarray(R, float), np.asarray(half, float)
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        for si in (-1, 1):
            for sj in (-1, 1):
                m = centre + si * half[i] * R[:, i] + sj * half[j] * R[:, j]
                _line(lines, families[k], m - half[k] * R[:, k], m + half[k] * R[:, k], "edge", group)


def _aabb(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


class Room:
    """A lit box room ``lo .. hi`` (y down: ``lo[1]`` the ceiling, ``hi[1]`` the floor).

    Methods add walls and lines to ``self.walls`` / ``self.lines``.
    """

    def __init__(self, lo, hi, eye, angle, seed=0):
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.eye = [float(e) for e in eye]
        self.angle = float(angle)
        self.seed = int(seed)
        self.walls, self.lines = [], []
        #: doors per wall key ``(axis, side)``: list of tangent intervals incl. the frame
        self.openings = {}

    # -- the shell -----------------------------------------------------------
    def shell(self, wall_albedo=0.5, ceiling_albedo=0.8, floor_layers=None, floor_albedo=0.5,
              ceiling_layers=(), end_albedo=None):
        """Floor, ceiling and four walls (the end walls, x = const, painted ``end_albedo``),
        noise-textured, and the room's 12 corners as ``"edge"`` lines."""
        lo, hi = self.lo, self.hi
        c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
        X, Y, Z = (AXES[k] * h[k] for k in range(3))
        specs = [  # (name, centre, ea, eb)
            ("floor", (c[0], hi[1], c[2]), X, Z), ("ceiling", (c[0], lo[1], c[2]), Z, X),
            ("+z", (c[0], c[1], hi[2]), Y, X), ("-z", (c[0], c[1], lo[2]), X, Y),
            ("+x", (hi[0], c[1], c[2]), Z, Y), ("-x", (lo[0], c[1], c[2]), Y, Z)]
        for k, (nm, cc, ea, eb) in enumerate(specs):
            if nm == "floor":
                layers, bg = list(floor_layers or []), floor_albedo
            elif nm == "ceiling":
                layers, bg = [noise_layer(self.seed * 17 + k, amp=0.06)] + list(ceiling_layers), ceiling_albedo
            else:
                end = nm in ("+x", "-x") and end_albedo is not None
                layers, bg = [noise_layer(self.seed * 17 + k)], end_albedo if end else wall_albedo
            self.walls.append(Wall(np.asarray(cc, float), ea, eb, bg=bg, layers=layers, name=nm,
                                   material="diffuse"))
        # the room's 12 corners: concave edges between surfaces of different orientation
        box_edges(c, np.eye(3), h, (0, 1, 2), "corner", self.lines)

    def lights(self, centres, size, radiance):
        """Rectangle area lights 1 cm below the ceiling, emitting down (+y), with their 4 edges."""
        hx, hz = 0.5 * size[0], 0.5 * size[1]
        for i, (x, z) in enumerate(centres):
            c = np.array([x, self.lo[1] + 0.01, z])
            self.walls.append(Wall(c, np.array([0.0, 0.0, hz]), np.array([hx, 0.0, 0.0]), bg=radiance,
                                   layers=[], name=f"light{i}", material="light"))
            for sz in (-1, 1):
                _line(self.lines, 0, c + (-hx, 0, sz * hz), c + (hx, 0, sz * hz), "edge", "light")
            for sx in (-1, 1):
                _line(self.lines, 2, c + (sx * hx, 0, -hz), c + (sx * hx, 0, hz), "edge", "light")

    # -- walls' fixtures -------------------------------------------------------
    def _frame(self, axis, side):
        """(normal axis, tangent axis, wall coordinate, inward sign) of wall ``(axis, side)``."""
        ta = 2 if axis == 0 else 0
        w = self.hi[axis] if side > 0 else self.lo[axis]
        return axis, ta, float(w), -int(side)

    def _pt(self, na, ta, n, t, y):
        p = np.zeros(3)
        p[na], p[ta], p[1] = n, t, y
        return p

    def door(self, axis, side, u0, u1, height=2.1, fw=0.1, fd=0.025, frame_albedo=0.9,
             leaf_albedo=0.2, seed=0):
        """A door on wall ``(axis, side)`` (axis 0 or 2, side +-1) spanning tangent ``[u0, u1]``.

        A leaf 5 mm in front of the wall (wood-like noise) inside an
        architrave of three boxes (``fw`` wide, ``fd`` deep).  Declares the
        frame's outer and inner contours at its front and where it meets the
        wall / the leaf, and the leaf's foot on the floor.
        """
        na, ta, w, sg = self._frame(axis, side)
        yf, top = self.hi[1], self.hi[1] - height
        lo_ = 0.005
        self.openings.setdefault((axis, side), []).append((u0 - fw, u1 + fw))
        nm = f"door{len(self.openings[(axis, side)])}_{axis}{'+' if side > 0 else '-'}"
        # the leaf: a rectangle in the plane n = w + sg * lo_, reaching under the frame
        p0 = self._pt(na, ta, w + sg * lo_, u0 - 0.02, top - 0.02)
        p1 = self._pt(na, ta, w + sg * lo_, u1 + 0.02, yf)
        c = 0.5 * (p0 + p1)
        ea, eb = np.zeros(3), np.zeros(3)
        ea[ta], eb[1] = 0.5 * (p1[ta] - p0[ta]), 0.5 * (p1[1] - p0[1])
        self.walls.append(Wall(c, ea, eb, bg=leaf_albedo, name=f"{nm}_leaf", material="diffuse",
                               layers=[noise_layer(seed, amp=0.25, scale=(0.3, 0.02), weight=(0.5, 1.0))]))
        back = f"{'-' if sg > 0 else '+'}{na}"
        nf = w + sg * fd
        for part, (t0, t1, y0, y1, skip) in {
                "jambL": (u0 - fw, u0, top, yf, (back, "+1", "-1")),
                "jambR": (u1, u1 + fw, top, yf, (back, "+1", "-1")),
                "head": (u0 - fw, u1 + fw, top - fw, top, (back,))}.items():
            c, h = _aabb(self._pt(na, ta, min(w, nf), t0, y0), self._pt(na, ta, max(w, nf), t1, y1))
            self.walls += box_walls(c, np.eye(3), h, frame_albedo, f"{nm}_{part}", skip=skip)
        g = "door"
        for u_out, u_in in ((u0 - fw, u0), (u1 + fw, u1)):
            _line(self.lines, 1, self._pt(na, ta, nf, u_out, top - fw), self._pt(na, ta, nf, u_out, yf), "edge", g)
            _line(self.lines, 1, self._pt(na, ta, w, u_out, top - fw), self._pt(na, ta, w, u_out, yf), "edge", g)
            _line(self.lines, 1, self._pt(na, ta, nf, u_in, top), self._pt(na, ta, nf, u_in, yf), "edge", g)
            _line(self.lines, 1, self._pt(na, ta, w + sg * lo_, u_in, top),
                  self._pt(na, ta, w + sg * lo_, u_in, yf), "edge", g)
        for n_, y_, a, b in ((nf, top - fw, u0 - fw, u1 + fw), (w, top - fw, u0 - fw, u1 + fw),
                             (nf, top, u0, u1), (w + sg * lo_, top, u0, u1), (w + sg * lo_, yf, u0, u1)):
            _line(self.lines, ta, self._pt(na, ta, n_, a, y_), self._pt(na, ta, n_, b, y_), "edge", g)

    def baseboards(self, height=0.12, depth=0.015, albedo=0.9):
        """Baseboards along the four walls, stopped at the door frames.

        Declares each segment's top front edge, top back edge (against the
        wall) and front foot (on the floor).  The long walls' (axis 2)
        baseboards run the full length; the end walls' stop at them.
        """
        yf = self.hi[1]
        for axis, side in ((2, 1), (2, -1), (0, 1), (0, -1)):
            na, ta, w, sg = self._frame(axis, side)
            a0, a1 = self.lo[ta], self.hi[ta]
            if axis == 0:
                a0, a1 = a0 + depth, a1 - depth
            cuts = sorted(self.openings.get((axis, side), []))
            segs, cur = [], a0
            for c0, c1 in cuts:
                if c0 > cur:
                    segs.append((cur, c0))
                cur = max(cur, c1)
            if cur < a1:
                segs.append((cur, a1))
            nf = w + sg * depth
            back = f"{'-' if sg > 0 else '+'}{na}"
            for k, (t0, t1) in enumerate(segs):
                if t1 - t0 < 0.15:
                    continue
                c, h = _aabb(self._pt(na, ta, min(w, nf), t0, yf - height),
                             self._pt(na, ta, max(w, nf), t1, yf))
                self.walls += box_walls(c, np.eye(3), h, albedo, f"base{axis}{side:+d}_{k}", skip=(back, "+1"))
                for n_, y_ in ((nf, yf - height), (w, yf - height), (nf, yf)):
                    _line(self.lines, ta, self._pt(na, ta, n_, t0, y_), self._pt(na, ta, n_, t1, y_),
                          "edge", "baseboard")

    # -- patterns ----------------------------------------------------------------
    def grid_stripes(self, y, step, value, group, family_x=0, family_z=2, x_range=None, z_range=None):
        """Great-circle stripes on the plane ``y`` (floor or ceiling) every ``step`` m along x and z;
        returns the two ``glines3`` layers and declares the lines."""
        x0, x1 = x_range or (self.lo[0], self.hi[0])
        z0, z1 = z_range or (self.lo[2], self.hi[2])
        layers = []
        nz = math.floor((z1 - z0) / step - 1e-9)
        nx = math.floor((x1 - x0) / step - 1e-9)
        if nz > 0:   # lines along x at z = z0 + k step
            layers.append(glines3((x0, y, z0 + step), (1, 0, 0), (0, 0, step), nz, self.angle, self.eye, value))
            for k in range(1, nz + 1):
                _line(self.lines, family_x, (x0, y, z0 + k * step), (x1, y, z0 + k * step), "stripe", group)
        if nx > 0:
            layers.append(glines3((x0 + step, y, z0), (0, 0, 1), (step, 0, 0), nx, self.angle, self.eye, value))
            for k in range(1, nx + 1):
                _line(self.lines, family_z, (x0 + k * step, y, z0), (x0 + k * step, y, z1), "stripe", group)
        return layers

    def floor_diagonals(self, tile, value, family):
        """Stripes along (1, 0, 1) through every floor tile's corners (x - z = const)."""
        x0, x1, z0, z1, y = self.lo[0], self.hi[0], self.lo[2], self.hi[2], self.hi[1]
        cs = np.arange(math.ceil((x0 - z1) / tile + 1e-9), math.floor((x1 - z0) / tile - 1e-9) + 1) * tile
        cs = cs[(cs > x0 - z1 + 1e-9) & (cs < x1 - z0 - 1e-9)]
        c0 = float(cs[0])
        origin = (x0, y, x0 - c0) if x0 - c0 <= z1 else (z0 + c0, y, z0)
        layer = glines3(origin, (1, 0, 1), (0.5 * tile, 0, -0.5 * tile), len(cs), self.angle, self.eye, value)
        for c in cs:
            xa, xb = max(x0, z0 + c), min(x1, z1 + c)
            _line(self.lines, family, (xa, y, xa - c), (xb, y, xb - c), "stripe", "diagonal")
        return layer

    def tile_edges(self, tile, lo_hi, seed, amp=0.1, declare=True):
        """Two-tone floor tiles (a checker, then noise); with ``declare`` their edges (albedo
        steps) are ``"edge"`` lines (without: grout stripes are declared on them instead)."""
        x0, x1, z0, z1, y = self.lo[0], self.hi[0], self.lo[2], self.hi[2], self.hi[1]
        nx, nz = round((x1 - x0) / tile), round((z1 - z0) / tile)
        for k in range(1, nz if declare else 0):
            _line(self.lines, 0, (x0, y, z0 + k * tile), (x1, y, z0 + k * tile), "edge", "tile")
        for k in range(1, nx if declare else 0):
            _line(self.lines, 2, (x0 + k * tile, y, z0), (x0 + k * tile, y, z1), "edge", "tile")
        return [{"kind": "checker", "n": [nx, nz], "box": [-1.0, 1.0, -1.0, 1.0], "lo": lo_hi[0], "hi": lo_hi[1]},
                noise_layer(seed, amp=amp, scale=(0.2, 0.05))]


def sphere_object(name, centre, radius, albedo):
    """A diffuse sphere (Mitsuba ``sphere`` through ``to_world``) and its ``curved`` truth entry."""
    M = np.eye(4)
    M[:3, :3] *= radius
    M[:3, 3] = centre
    desc = {"type": "sphere", "to_world": M,
            "bsdf": {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": float(albedo)}}}
    truth = {"kind": "sphere", "name": name, "centre": [float(c) for c in centre], "radius": float(radius),
             "note": "silhouette seen from the camera: a small circle of the view sphere, not a line"}
    return {"name": name, "desc": desc}, truth


def _rest_on_floor(R, half, x, z, floor_y):
    """Centre of a box of axes ``R`` whose lowest corner touches the floor (y = ``floor_y``)."""
    corners = np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * half
    low = np.max((corners @ np.asarray(R).T)[:, 1])    # y down: the lowest point has the largest y
    return np.array([x, floor_y - low, z])


def build_office(px_per_rad=300.0, line_px=2.0, clutter=True, light=60.0, seed=0):
    """A lit corridor office, 12 x 2.8 x 3 m, path traced.

    Four doors with architraves, baseboards, a 0.5 m tiled floor (two-tone
    tiles, dark grout, a dark diagonal across every tile), a suspended
    ceiling's 0.6 m grid, five area lights, noise-textured walls; with
    ``clutter`` a cabinet turned 25 deg about the vertical, a carton tilted
    on all three axes and two spheres.  Families: 0/1/2 the room's x/y/z,
    3 the tile diagonal (1, 0, 1)/sqrt 2, 4/5 the cabinet's horizontal axes
    (its vertical edges are family 1), 6/7/8 the carton's axes.
    """
    angle = line_px / px_per_rad
    centre = np.array([-3.2, 0.0, -0.5])
    room = Room((-6.0, -1.3, -1.5), (6.0, 1.5, 1.5), centre, angle, seed=seed)
    ceiling = room.grid_stripes(-1.3, 0.6, 0.3, "ceiling")
    # two-tone tiles; their edges are the grout stripes' centres (declared once, as stripes)
    floor = room.tile_edges(0.5, (0.32, 0.5), seed * 31 + 5, declare=False)
    floor += room.grid_stripes(1.5, 0.5, 0.08, "grout")
    floor.append(room.floor_diagonals(0.5, 0.12, 3))
    room.shell(wall_albedo=0.4, ceiling_albedo=0.8, floor_layers=floor, floor_albedo=0.4,
               ceiling_layers=ceiling, end_albedo=0.7)
    room.lights([(x, 0.0) for x in (-5.1, -2.7, -0.3, 2.1, 4.5)], (0.5, 0.5), light)
    room.door(2, +1, -4.4, -3.5, seed=seed + 101)
    room.door(2, +1, 1.2, 2.1, seed=seed + 102)
    room.door(2, -1, -0.9, 0.0, seed=seed + 103)
    room.door(0, +1, -0.45, 0.45, seed=seed + 104)
    room.baseboards()
    families = dict(ROOM_FAMILIES)
    families["3"] = [1 / math.sqrt(2), 0.0, 1 / math.sqrt(2)]
    objects, curved, clutter_fams = [], [], []
    if clutter:
        yf = room.hi[1]
        # a cabinet turned about the vertical: its vertical edges are the room's y family
        Rc = euler_rotation("xyz", (0.0, 25.0, 0.0))
        hc = np.array([0.4, 0.5, 0.22])
        cc = np.array([-1.9, yf - hc[1], 0.95])
        room.walls += box_walls(cc, Rc, hc, {"*": 0.25, "+2": 0.12, "-1": 0.5}, "cabinet", skip=("+1",))
        box_edges(cc, Rc, hc, (4, 1, 5), "cabinet", room.lines)
        families["4"], families["5"] = Rc[:, 0].tolist(), Rc[:, 2].tolist()
        # a carton tilted on all three axes, one corner on the floor
        Rt = euler_rotation("xyz", (14.0, -38.0, 22.0))
        ht = np.array([0.25, 0.17, 0.2])
        ct = _rest_on_floor(Rt, ht, -2.2, -0.9, yf)
        room.walls += box_walls(ct, Rt, ht, {"*": 0.62, "+1": 0.5, "-1": 0.7}, "carton")
        box_edges(ct, Rt, ht, (6, 7, 8), "carton", room.lines)
        for k in range(3):
            families[str(6 + k)] = Rt[:, k].tolist()
        clutter_fams = [4, 5, 6, 7, 8]
        for name, c, r, a in (("ball", (-4.3, yf - 0.18, 0.7), 0.18, 0.75),
                              ("globe", (cc[0], yf - 2 * hc[1] - 0.15, cc[2]), 0.15, 0.8)):
            obj, tr = sphere_object(name, np.asarray(c, float), r, a)
            objects.append(obj)
            curved.append(tr)
    pose = pose_from_angles(-12.0, 55.0, 8.0, centre)
    variants = {"axis": make_pose(np.eye(3), centre),
                "corridor": pose_from_angles(0.0, 90.0, 0.0, centre),
                "handheld": pose_from_angles(15.0, 70.0, -12.0, centre)}
    params = {"px_per_rad": px_per_rad, "line_px": line_px, "clutter": bool(clutter), "light": float(light),
              "seed": int(seed), "line_angle": angle, "centre": centre.tolist(),
              "lo": room.lo.tolist(), "hi": room.hi.tolist()}
    extra = {"curved": curved, "clutter_families": clutter_fams,
             "groups": sorted({ln["group"] for ln in room.lines})}
    return Scene("office", room.walls, room.lines, families, pose, params, variants, extra,
                 description="lit corridor office (path traced): doors, baseboards, tiled floor with grout "
                             "and diagonals, ceiling grid and lights, textured walls; clutter: a turned "
                             "cabinet, a tilted carton, two spheres; poses axis, corridor (level, down "
                             "the length), handheld",
                 objects=objects, integrator=dict(PATH_INTEGRATOR))
