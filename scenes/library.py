"""The scenes: ``room``, ``checker``, ``corridor``, ``lines``, ``darkroom`` (the
line-grid baseline, emitter-only) and the lit ``office`` and ``target``
(:mod:`scenes.office`, :mod:`scenes.target`: path traced, with step edges,
clutter and a hand-held board).

Each builder ``build_<name>(px_per_rad=300.0, line_px=2.0, **params)`` returns
a :class:`scenes.geometry.Scene`; the random ones (``checker``, ``lines``,
``darkroom``) also take a ``seed``.  The line-grid rooms (``room``,
``corridor``, the oracle's room, the extraction tests' drawn room) are all
:func:`box_grid`.  Stripes have a constant angular width ``line_px /
px_per_rad`` seen from the scene's camera centre (so they are ``line_px``
pixels wide at the centre of a lens with ``px_per_rad`` pixels per radian;
the renderer passes the lens's value) and are mirror-symmetric about their line's great circle; the 3D lines (stripe
centres) never depend on the lens.  Every named pose of a scene shares its
camera centre (the stripes are symmetric from there).
"""
from __future__ import annotations

import math

import numpy as np

from core.geometry import rotation
from scenes.geometry import Scene, Wall, grid_positions, make_pose, pose_from_angles
from scenes.office import build_office
from scenes.target import build_target

AXES = np.eye(3)
FAMILIES_XYZ = {"0": [1.0, 0.0, 0.0], "1": [0.0, 1.0, 0.0], "2": [0.0, 0.0, 1.0]}


def _box_walls(centre, half, bg, names=("x", "y", "z")):
    """The six inward-facing walls of an axis-aligned box: list of (wall, k, sign)."""
    centre = np.asarray(centre, float)
    half = np.asarray(half, float)
    out = []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        for sign in (+1, -1):
            c = centre.copy()
            c[k] += sign * half[k]
            if sign > 0:   # normal -e_k: e_j x e_i = -e_k
                ea, eb, ia, ib = AXES[j] * half[j], AXES[i] * half[i], j, i
            else:
                ea, eb, ia, ib = AXES[i] * half[i], AXES[j] * half[j], i, j
            nm = f"{'+' if sign > 0 else '-'}{names[k]}"
            out.append((Wall(c, ea, eb, bg=bg, layers=[], name=nm), ia, ib))
    return out


def box_grid(half, positions, angle, *, centre=(0.0, 0.0, 0.0), eye=None, bg=0.15, fg=0.9, lines=None):
    """The six inward walls of a box with a grid of stripes on every wall.

    The one definition of the line-grid rooms: the rendered ``room`` and
    ``corridor``, the oracle's synthetic room (:func:`room_lines`) and the
    extraction tests' drawn room all take their lines from here.

    Parameters
    ----------
    half : 3 floats
        Half extents of the box (world units).
    positions : callable ``(half_extent, axis) -> array``
        Wall coordinates (in ``(-1, 1)``, evenly spaced) of the stripes that
        cross world axis ``axis`` of a wall whose half extent along it is
        ``half_extent``; e.g. ``lambda h, ax: grid_positions(h, 1.0)``.
    angle : float
        Stripe width: angular (rad) seen from ``eye``, or a world width when
        ``eye`` is None.
    centre : 3 floats
        Centre of the box.
    bg, fg : float
        Wall and stripe radiance.
    lines : list or None
        The stripes' centre lines (``{"family", "p0", "p1"}``, family = the
        world axis a line runs along) are appended here, wall by wall
        (walls +x, -x, +y, -y, +z, -z).

    Returns
    -------
    list of :class:`scenes.geometry.Wall`
    """
    walls = []
    for w, ia, ib in _box_walls(centre, half, bg):
        ha, hb = np.linalg.norm(w.ea), np.linalg.norm(w.eb)
        # stripes at positions along ea run parallel to eb: family ib; and vice versa
        w.add_lines("s", positions(ha, ia), angle, fg, lines=lines, family=ib, eye=eye)
        w.add_lines("t", positions(hb, ib), angle, fg, lines=lines, family=ia, eye=eye)
        walls.append(w)
    return walls


def room_lines(half, positions):
    """The 3D lines of :func:`box_grid` for a box centred on the origin, axis-major.

    Ordered by the wall's normal axis (x, y, z), its side (-, +), the axis a
    line runs along, then position: the order of the oracle's room and of the
    extraction tests' room (whose ids and seeded noise follow it).

    Parameters
    ----------
    half : 3 floats
        Half extents of the box.
    positions : callable
        As for :func:`box_grid`.

    Returns
    -------
    list of ``(family, p0 (3,), p1 (3,))``
    """
    lines = []
    box_grid(half, positions, 0.0, lines=lines)
    fam = np.array([ln["family"] for ln in lines], int)
    P0 = np.array([ln["p0"] for ln in lines], float)
    on_wall = np.abs(P0) == np.asarray(half, float)
    on_wall[np.arange(len(fam)), fam] = False          # the end point's own coordinate
    normal = np.argmax(on_wall, axis=1)
    side = np.sign(P0[np.arange(len(fam)), normal])
    order = np.lexsort((fam, side, normal))              # stable: positions stay ascending
    return [(int(fam[i]), P0[i], np.asarray(lines[i]["p1"], float)) for i in order]


def build_room(px_per_rad=300.0, line_px=2.0, half=(5.0, 4.0, 6.0), step=1.0,
               bg=0.15, fg=0.9, centre=(0.9, -0.6, -1.3)):
    """A closed 10 x 8 x 12 box room with a grid on all six walls.

    Stripes are ``line_px`` wide at the centre of a lens of ``px_per_rad``
    (constant angular width seen from the camera centre).
    """
    angle = line_px / px_per_rad
    lines = []
    walls = box_grid(half, lambda h, ax: grid_positions(h, step), angle, eye=centre, bg=bg, fg=fg, lines=lines)
    pose = pose_from_angles(17.0, -23.0, 11.0, centre)
    variants = {"axis": make_pose(np.eye(3), centre)}
    params = dict(px_per_rad=px_per_rad, line_px=line_px, half=list(half), step=step, bg=bg,
                  fg=fg, centre=list(centre), line_angle=angle)
    return Scene("room", walls, lines, dict(FAMILIES_XYZ), pose, params, variants,
                 description="closed box room, grid on all six walls; camera rotated "
                             "(17, -23, 11) deg and off centre; variant 'axis' is axis-aligned")


def _board(centre, R, squares, square, frame=1.0):
    """A checkerboard wall: ``squares = (ns, nt)`` of ``square`` m, white margin ``frame`` squares."""
    ns, nt = squares
    ha, hb = (ns / 2 + frame) * square, (nt / 2 + frame) * square
    R = np.asarray(R, float)
    w = Wall(np.asarray(centre, float), R[:, 0] * ha, R[:, 1] * hb, bg=0.85, layers=[], name="board")
    sa, sb = ns / 2 * square / ha, nt / 2 * square / hb
    w.layers.append({"kind": "checker", "n": [ns, nt], "box": [-sa, sa, -sb, sb], "lo": 0.08, "hi": 0.85})
    return w, (sa, sb)


def _look_rotation(normal_to_cam, up_hint=(0.0, -1.0, 0.0), roll_deg=0.0):
    """Board frame: columns (a, b, n) right-handed with n = normal_to_cam."""
    n = np.asarray(normal_to_cam, float)
    n = n / np.linalg.norm(n)
    up = np.asarray(up_hint, float)
    if abs(np.dot(up, n)) > 0.95:
        up = np.array([1.0, 0.0, 0.0])
    a = np.cross(up, n)
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    R = np.stack([a, b, n], 1)
    return R @ rotation("z", math.radians(roll_deg))


def build_checker(px_per_rad=300.0, line_px=2.0, seed=0, squares=(9, 6), square=0.25):
    """Planar checkerboards with known poses inside a dim plain room."""
    lines, walls, boards, families = [], [], [], {}
    for w, _, _ in _box_walls((0, 0, 2.0), (6.0, 5.0, 8.0), 0.05):
        walls.append(w)
    cam = np.zeros(3)
    rng = np.random.default_rng(seed)
    # (direction from the camera as (yaw, pitch) deg, distance, tilt deg, roll deg)
    placements = [((0, 0), 3.0, 20, 5), ((-55, 10), 2.8, -25, -10), ((60, -15), 3.2, 30, 15),
                  ((5, -50), 2.6, 15, 40), ((-20, 55), 2.7, -20, -30), ((80, 25), 2.5, 35, 0)]
    for bi, ((yaw, pitch), dist, tilt, roll) in enumerate(placements):
        yr, pr = math.radians(yaw), math.radians(pitch)
        d = np.array([math.sin(yr) * math.cos(pr), -math.sin(pr), math.cos(yr) * math.cos(pr)])
        centre = cam + dist * d
        # face the camera, then tilt about the board's vertical axis
        R = _look_rotation(-d, roll_deg=roll + rng.uniform(-3, 3))
        R = R @ rotation("y", math.radians(tilt))
        w, (sa, sb) = _board(centre, R, squares, square)
        walls.append(w)
        ns, nt = squares
        fa, fb = 2 * bi, 2 * bi + 1
        families[str(fa)], families[str(fb)] = R[:, 0].tolist(), R[:, 1].tolist()
        ss = np.linspace(-sa, sa, ns + 1)[1:-1]
        ts = np.linspace(-sb, sb, nt + 1)[1:-1]
        for s in ss:   # edges parallel to b
            lines.append({"family": fb, "p0": w.point(s, -sb).tolist(), "p1": w.point(s, sb).tolist()})
        for t in ts:
            lines.append({"family": fa, "p0": w.point(-sa, t).tolist(), "p1": w.point(sa, t).tolist()})
        S, T = np.meshgrid(ss, ts)
        corners = w.c + S.reshape(-1, 1) * w.ea + T.reshape(-1, 1) * w.eb
        local = np.stack([S.ravel() * np.linalg.norm(w.ea), T.ravel() * np.linalg.norm(w.eb),
                          np.zeros(S.size)], 1)
        boards.append({"id": bi, "squares": list(squares), "square_size": square,
                       "inner_corners": [ns - 1, nt - 1],
                       "R_world_from_board": R.tolist(), "centre": centre.tolist(),
                       "corners_world": corners.tolist(),
                       # board frame: origin at the board centre, axes = columns of R_world_from_board
                       "corners_board": local.tolist()})
    pose = pose_from_angles(4.0, -6.0, 3.0, (0.05, -0.03, 0.0))
    params = dict(px_per_rad=px_per_rad, line_px=line_px, squares=list(squares), square=square, seed=seed)
    return Scene("checker", walls, lines, families, pose, params,
                 {"axis": make_pose(np.eye(3), (0.05, -0.03, 0.0))}, {"boards": boards},
                 description="six 9x6 checkerboards with known poses around the camera, dim room")


def build_corridor(px_per_rad=300.0, line_px=2.0, half=(1.5, 1.25, 20.0), step=0.5,
                   ring_step=1.5, bg=0.12, fg=0.9):
    """A long corridor: stripes along it converge to one vanishing point, rings across it."""
    angle = line_px / px_per_rad
    lines = []
    centre = np.array([0.0, 0.0, 18.0])
    c = (0.3, -0.2, 0.0)
    walls = box_grid(half, lambda h, ax: grid_positions(h, ring_step if ax == 2 else step), angle,
                     centre=centre, eye=c, bg=bg, fg=fg, lines=lines)
    pose = pose_from_angles(5.0, -8.0, 3.0, c)
    params = dict(px_per_rad=px_per_rad, line_px=line_px, half=list(half), step=step,
                  ring_step=ring_step, bg=bg, fg=fg, line_angle=angle)
    return Scene("corridor", walls, lines, dict(FAMILIES_XYZ), pose, params,
                 {"axis": make_pose(np.eye(3), c)},
                 description="3 x 2.5 x 40 m corridor; long lines converge to vanishing points")


def build_lines(px_per_rad=300.0, line_px=2.0, seed=0, count=40, bg=0.04):
    """Seeded random straight bars (flat ribbons facing the camera) at random depths."""
    rng = np.random.default_rng(seed)
    walls = [w for w, _, _ in _box_walls((0, 0, 0), (10.0, 8.0, 12.0), bg)]
    cam = np.array([0.2, -0.1, -0.4])
    lines = []
    ang = line_px / px_per_rad
    for i in range(count):
        # midpoint direction within 95 deg of the default optical axis (+z)
        th = math.acos(rng.uniform(math.cos(math.radians(95)), 1.0))
        ph = rng.uniform(0, 2 * math.pi)
        dirc = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
        dist = rng.uniform(2.0, 7.0)
        mid = cam + dist * dirc
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        length = rng.uniform(1.5, 5.0)
        wdir = np.cross(u, mid - cam)
        if np.linalg.norm(wdir) < 1e-3 * dist:
            continue
        wdir /= np.linalg.norm(wdir)
        ea = u * length / 2
        eb = wdir * ang * dist / 2
        if np.dot(np.cross(ea, eb), cam - mid) < 0:
            eb = -eb
        value = float(rng.uniform(0.6, 1.0))
        walls.append(Wall(mid, ea, eb, bg=value, layers=[], name=f"bar{i}"))
        lines.append({"family": -1, "p0": (mid - ea).tolist(), "p1": (mid + ea).tolist()})
    pose = pose_from_angles(0.0, 0.0, 0.0, cam)
    params = dict(px_per_rad=px_per_rad, line_px=line_px, seed=seed, count=count, bg=bg)
    return Scene("lines", walls, lines, {}, pose, params,
                 description="seeded random straight bars (ribbons facing the camera centre) "
                             "at 2-7 m, any orientation; they occlude each other")


def build_darkroom(px_per_rad=300.0, line_px=2.0, seed=0, rim=0.03, n_curves=14, n_edges=5):
    """Mostly dark room: dim walls (dim image-circle rim), a few bright straight
    stripes and thin bright curved clutter (plant-root-like sine curves)."""
    rng = np.random.default_rng(seed)
    half = (4.0, 3.0, 5.0)
    lines, walls = [], []
    ref = 4.0
    eye = (0.4, -0.3, -0.8)
    bright_a = 2.0 * line_px / px_per_rad
    thin_w = 0.5 * line_px / px_per_rad * ref
    boxed = _box_walls((0, 0, 0), half, rim)
    for w, _, _ in boxed:
        walls.append(w)
    # bright straight stripes on the far walls (those the default camera sees)
    visible = [w for w in walls if w.name in ("+z", "+x", "-x", "+y", "-y")]
    for k in range(n_edges):
        w = visible[k % len(visible)]
        axis = "s" if k % 2 == 0 else "t"
        pos = float(rng.uniform(-0.6, 0.6))
        w.layers.append({"kind": "glines", "axis": axis, "start": pos, "step": 1.0, "count": 1,
                         "angle": bright_a, "eye": list(eye), "value": 1.0})
        p0, p1 = (w.point(pos, -1.0), w.point(pos, 1.0)) if axis == "s" else \
            (w.point(-1.0, pos), w.point(1.0, pos))
        lines.append({"family": -1, "p0": p0.tolist(), "p1": p1.tolist()})
    curves = []
    for k in range(n_curves):
        w = visible[int(rng.integers(len(visible)))]
        L = {"kind": "sine", "offset": float(rng.uniform(-0.7, 0.7)), "amp": float(rng.uniform(0.05, 0.3)),
             "freq": float(rng.uniform(2.0, 9.0)), "phase": float(rng.uniform(0, 2 * math.pi)),
             "width": thin_w, "value": float(rng.uniform(0.5, 0.9)),
             "s_min": float(rng.uniform(-1.0, -0.2)), "s_max": float(rng.uniform(0.2, 1.0))}
        w.layers.append(L)
        curves.append({"wall": w.name, **L})
    pose = pose_from_angles(8.0, -12.0, 6.0, eye)
    params = dict(px_per_rad=px_per_rad, line_px=line_px, seed=seed, rim=rim, n_curves=n_curves,
                  n_edges=n_edges, bright_angle=bright_a, thin_width=thin_w)
    return Scene("darkroom", walls, lines, {}, pose, params,
                 {"axis": make_pose(np.eye(3), eye)}, {"curves": curves},
                 description="dark room, dim rim, a few bright straight stripes, thin bright "
                             "curved clutter (circle-by-tangents is expected to fail)")


#: the clean line-grid scenes (emitter-only renders, the paper's setting)
BASELINE = ("room", "checker", "corridor", "lines", "darkroom")

SCENES = {
    "room": build_room,
    "checker": build_checker,
    "corridor": build_corridor,
    "lines": build_lines,
    "darkroom": build_darkroom,
    "office": build_office,
    "target": build_target,
}


def build(name, **params) -> Scene:
    """Build the scene registered as ``name`` (KeyError if unknown)."""
    return SCENES[name](**params)
