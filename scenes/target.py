"""``target``: a hand-held checkerboard in a lit room, at poses like the
OCamCalib sample sets (one board, the camera at several distances, tilts and
off-axis angles: named poses ``tilt0`` .. ``tilt7``).

The room (path traced, as :mod:`scenes.office`) has two-tone floor tiles
without grout (their edges are albedo steps), baseboards, one door, two
ceiling lights and noise-textured walls; nothing in it depends on the
camera centre (no great-circle stripes), so its poses need not share one
centre.  The board's inner corners are in ``extra["boards"]`` (the schema of
:func:`scenes.library.build_checker`; the renderer projects them); its grid
lines (square edges, the squares' outer border) and its outline are the two
families 3 (board x) and 4 (board y).
"""
from __future__ import annotations

import math

import numpy as np

from core.geometry import rotation
from scenes.geometry import Scene, Wall, make_pose, pose_from_angles
from scenes.office import PATH_INTEGRATOR, ROOM_FAMILIES, Room, _line

#: (tilt deg, tilt azimuth deg, off-axis deg, off-axis azimuth deg, roll deg, distance m):
#: the board seen tilted by ``tilt`` and ``off`` from the optical axis, like OCamCalib's samples
TILTS = ((10, 0, 5, 0, 3, 0.55), (30, 90, 25, 200, -10, 0.6), (45, 180, 40, 30, 15, 0.6),
         (35, 270, 55, 120, -20, 0.65), (50, 45, 60, 300, 25, 0.7), (20, 135, 70, 80, -5, 0.7),
         (40, 225, 75, 250, 10, 0.75), (55, 315, 30, 160, -30, 0.65))


def _look(forward, up=(0.0, -1.0, 0.0)):
    """R_world_from_cam with the camera's z along ``forward`` and its -y near ``up``."""
    f = np.asarray(forward, float)
    f = f / np.linalg.norm(f)
    x = np.cross(f, up)         # camera x (right) = y_cam x z_cam with y_cam = -up
    x /= np.linalg.norm(x)
    y = np.cross(f, x)
    return np.stack([x, y, f], 1)


def tilt_pose(board_centre, R_board, tilt, tilt_az, off, off_az, roll, dist):
    """Camera pose seeing the board at ``dist`` along a ray ``tilt`` deg from its normal,
    ``off`` deg from the optical axis; returns ``(pose, measured)`` with the angles as built."""
    a, b, n = (R_board[:, k] for k in range(3))
    front = -n                                    # the board's printed side faces -n
    ta, oa = math.radians(tilt_az), math.radians(off_az)
    v = math.cos(math.radians(tilt)) * front + math.sin(math.radians(tilt)) * (math.cos(ta) * a + math.sin(ta) * b)
    c = np.asarray(board_centre, float) + dist * v
    R0 = _look(-v)
    Q = rotation((math.cos(oa + math.pi / 2), math.sin(oa + math.pi / 2), 0.0), math.radians(off))
    R = R0 @ Q @ rotation("z", math.radians(roll))
    d_cam = R.T @ (-v)
    measured = {"tilt_deg": round(math.degrees(math.acos(abs(float(v @ front)))), 6),
                "off_axis_deg": round(math.degrees(math.acos(float(d_cam[2]))), 6), "dist": float(dist)}
    return make_pose(R, c), measured


def build_target(px_per_rad=300.0, line_px=2.0, squares=(9, 7), square=0.08, light=45.0, seed=0):
    """A 9 x 7 checkerboard (0.08 m squares, one square of white margin) held in a
    5 x 2.8 x 4 m lit room; poses ``tilt0`` .. ``tilt7`` (``TILTS``), ``axis``,
    ``corridor`` (level, yawed 30 deg), ``handheld``; the default is ``tilt1``."""
    room = Room((-2.5, -1.3, -1.5), (2.5, 1.5, 2.5), (0.0, 0.0, 0.0), line_px / px_per_rad, seed=seed)
    floor = room.tile_edges(0.5, (0.3, 0.55), seed * 31 + 7)
    room.shell(wall_albedo=0.4, ceiling_albedo=0.8, floor_layers=floor, floor_albedo=0.4, end_albedo=0.7)
    room.lights([(-0.8, 0.3), (0.9, 1.2)], (0.6, 0.6), light)
    room.door(2, +1, 0.8, 1.7, seed=seed + 201)
    room.baseboards()
    # the board, held 1.3 m in front of the -z wall's camera side, turned a little
    Rb = rotation("y", math.radians(8.0)) @ rotation("z", math.radians(3.0))
    bc = np.array([-0.2, -0.05, 1.3])
    ns, nt = squares
    margin = 1.0
    ha, hb = (ns / 2 + margin) * square, (nt / 2 + margin) * square
    board = Wall(bc, Rb[:, 0] * ha, Rb[:, 1] * hb, bg=0.85, name="board", material="diffuse")
    sa, sb = ns / 2 * square / ha, nt / 2 * square / hb
    board.layers.append({"kind": "checker", "n": [ns, nt], "box": [-sa, sa, -sb, sb], "lo": 0.05, "hi": 0.85})
    room.walls.append(board)
    fa, fb = 3, 4
    ss, ts = np.linspace(-sa, sa, ns + 1), np.linspace(-sb, sb, nt + 1)
    for s in ss:      # square edges (and the squares' border) along the board's y
        _line(room.lines, fb, board.point(s, -sb), board.point(s, sb), "edge", "board")
    for t in ts:
        _line(room.lines, fa, board.point(-sa, t), board.point(sa, t), "edge", "board")
    for s in (-1.0, 1.0):  # the board's outline against the room
        _line(room.lines, fb, board.point(s, -1.0), board.point(s, 1.0), "edge", "board_outline")
    for t in (-1.0, 1.0):
        _line(room.lines, fa, board.point(-1.0, t), board.point(1.0, t), "edge", "board_outline")
    S, T = np.meshgrid(ss[1:-1], ts[1:-1])
    corners = bc + S.reshape(-1, 1) * board.ea + T.reshape(-1, 1) * board.eb
    local = np.stack([S.ravel() * ha, T.ravel() * hb, np.zeros(S.size)], 1)
    boards = [{"id": 0, "squares": list(squares), "square_size": square, "inner_corners": [ns - 1, nt - 1],
               "R_world_from_board": Rb.tolist(), "centre": bc.tolist(), "corners_world": corners.tolist(),
               "corners_board": local.tolist()}]
    families = dict(ROOM_FAMILIES)
    families[str(fa)], families[str(fb)] = Rb[:, 0].tolist(), Rb[:, 1].tolist()
    variants, tilts = {}, {}
    for i, t in enumerate(TILTS):
        variants[f"tilt{i}"], tilts[f"tilt{i}"] = tilt_pose(bc, Rb, *t)
    c0 = variants["tilt0"]["centre"]
    variants["axis"] = make_pose(np.eye(3), c0)
    variants["corridor"] = pose_from_angles(0.0, 30.0, 0.0, c0)
    variants["handheld"] = pose_from_angles(15.0, 10.0, -12.0, c0)
    params = {"px_per_rad": px_per_rad, "line_px": line_px, "squares": list(squares), "square": square,
              "light": float(light), "seed": int(seed), "lo": room.lo.tolist(), "hi": room.hi.tolist()}
    extra = {"boards": boards, "tilt_poses": tilts, "curved": [], "clutter_families": [],
             "groups": sorted({ln["group"] for ln in room.lines})}
    return Scene("target", room.walls, room.lines, families, variants["tilt1"], params, variants, extra,
                 description="a hand-held 9x7 checkerboard in a lit room (path traced); poses tilt0..tilt7 "
                             "like OCamCalib's sample sets, axis, corridor (level), handheld",
                 integrator=dict(PATH_INTEGRATOR))
