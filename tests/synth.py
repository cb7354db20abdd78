"""Synthetic fisheye images with exact line truth, for testing the extraction.

Beside the Mitsuba renders, tests need images whose line images are known
exactly without a renderer.  :func:`synth_room` projects the grid lines of a
box room (the scenes' grid room, :func:`scenes.library.room_lines`: three
families of parallel 3D lines) through a lens of the zoo and draws them
antialiased: a supersampled canvas drawn with ``cv2.polylines`` and
``LINE_AA``, then area-downsampled, over the disc of valid pixels (the rim is
antialiased the same way).  The returned truth carries each line's pole (the
unit normal of the plane through the camera centre and the line), so the
angular distance of any ray to the line's great circle is exact.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from core.geometry import euler_rotation
from scenes.library import room_lines


@dataclass
class SynthImage:
    """A synthetic fisheye image and its truth.

    Attributes
    ----------
    image : (h, w) uint8
    lens : core.lens.LensModel
        The true lens (its principal point is the image-circle centre).
    poles : (L, 3) float64
        Unit normal of each 3D line's plane through the camera centre.
    directions : (L, 3) float64
        Unit direction of each 3D line in the camera frame.
    families : (L,) int
        Parallel family of each line (0, 1, 2 for the room axes).
    curves : list of (N, 2) float64
        The exact image of each line (visible part; one entry per line, may be
        empty).
    """

    image: np.ndarray
    lens: object
    poles: np.ndarray
    directions: np.ndarray
    families: np.ndarray
    curves: list


#: the drawn room: half extents (x, y, z), line spacing and the eye (camera centre)
HALF = (2.0, 1.5, 2.5)
EYE = (0.15, -0.1, -0.2)


def tick_positions(spacing):
    """Stripe positions of the drawn room: every ``spacing`` (world units) from
    ``-h + spacing`` to below ``h`` across a wall of half extent ``h``."""
    return lambda h, axis: np.arange(-h + spacing, h - 1e-9, spacing) / h


def room_segments(spacing=0.5, half=HALF, eye=EYE):
    """The grid lines of the drawn room (:func:`scenes.library.room_lines`), relative to the eye.

    Returns
    -------
    starts, ends : (L, 3) float64
        Segment end points in world coordinates, eye at the origin.
    families : (L,) int
        Axis (0 = x, 1 = y, 2 = z) each segment is parallel to.
    """
    lines = room_lines(half, tick_positions(spacing))
    e = np.asarray(eye, float)
    fam = np.array([f for f, _, _ in lines], int)
    return np.array([p0 for _, p0, _ in lines]) - e, np.array([p1 for _, _, p1 in lines]) - e, fam


def _project_segment(lens, a, b, n=1500):
    """Visible runs of the image of segment a-b (camera frame) as pixel polylines."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    px, ok = lens.project(a[None] * (1 - t) + b[None] * t)
    d = np.diff(np.concatenate([[0], ok.astype(np.int8), [0]]))
    return [px[i:j] for i, j in zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]) if j - i >= 2]


def synth_room(lens, *, rot=(23.0, -14.0, 8.0), line_px=2.0, ss=4, wall=200, ink=50, noise=0.0,
               seed=0, spacing=0.5, dark_rim_deg=None) -> SynthImage:
    """Draw the room's grid lines as seen through ``lens``.

    Parameters
    ----------
    lens : core.lens.LensModel
    rot : (yaw, pitch, roll) degrees of the camera in the room: world -> camera
        ``Rz(roll) @ Rx(pitch) @ Ry(yaw)`` (:func:`core.geometry.euler_rotation`
        of ``"zxy"``).
    line_px : line width in output pixels.
    ss : supersampling factor of the drawing canvas.
    wall, ink : grey levels of the walls and the lines (outside the disc: 0).
    noise : standard deviation of added Gaussian noise (grey levels).
    seed : seed of the noise.
    dark_rim_deg : if set, the scene fades to black for ray angles beyond
        this (degrees from the axis): a ``darkroom``-like image whose rim has
        no contrast along part of the circle (only the half with x < 0 fades).
    """
    w, h = lens.image_size
    R = euler_rotation("zxy", tuple(rot)[::-1])
    s0, s1, fam = room_segments(spacing)
    a, b = s0 @ R.T, s1 @ R.T
    W, H = w * ss, h * ss
    # pixel centre (i, j) of the canvas -> output coordinates ((i + .5)/ss - .5)
    uu, vv = np.meshgrid((np.arange(W) + 0.5) / ss - 0.5, (np.arange(H) + 0.5) / ss - 0.5)
    rays, valid = lens.unproject(np.stack([uu.ravel(), vv.ravel()], 1))
    canvas = np.where(valid, float(wall), 0.0).reshape(H, W)
    curves, poles, dirs = [], [], []
    shift = 4
    lines_layer = np.zeros((H, W), np.uint8)
    for i in range(len(a)):
        d = b[i] - a[i]
        d /= np.linalg.norm(d)
        n = np.cross(a[i], d)
        poles.append(n / np.linalg.norm(n))
        dirs.append(d)
        runs = _project_segment(lens, a[i], b[i])
        curves.append(np.concatenate(runs) if runs else np.zeros((0, 2)))
        for r in runs:
            q = np.round(((r + 0.5) * ss - 0.5) * (1 << shift)).astype(np.int32)
            cv2.polylines(lines_layer, [q.reshape(-1, 1, 2)], False, 255,
                          thickness=max(1, int(round(line_px * ss))), lineType=cv2.LINE_AA, shift=shift)
    alpha = lines_layer.astype(np.float64) / 255.0
    canvas = np.where(valid.reshape(H, W), canvas * (1 - alpha) + ink * alpha, 0.0)
    if dark_rim_deg is not None:
        theta = np.arccos(np.clip(rays[:, 2], -1, 1)).reshape(H, W)
        left = (rays[:, 0] < 0).reshape(H, W)
        fade = np.clip((np.degrees(theta) - dark_rim_deg) / 5.0, 0, 1)
        canvas = np.where(left, canvas * (1 - fade), canvas)
        canvas = np.nan_to_num(canvas)
    img = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)
    if noise > 0:
        img = img + np.random.default_rng(seed).normal(0, noise, img.shape)
    img = np.clip(np.round(img), 0, 255).astype(np.uint8)
    return SynthImage(img, lens, np.array(poles), np.array(dirs), fam, curves)


def match_truth(curves, lens, poles):
    """Match each extracted curve to the truth line it lies on, and measure it.

    Parameters
    ----------
    curves : list of (N, 2) arrays (or a CurveSet)
    lens : the true lens
    poles : (L, 3) unit normals of the truth lines' planes

    Returns
    -------
    line : (n,) int  index of the matched truth line
    err_arcmin : list of (N_i,) arrays  angular distance of each point's true
        ray to that line's great circle
    """
    cl = curves.curves if hasattr(curves, "curves") else curves
    line, errs = [], []
    for c in cl:
        d, ok = lens.unproject(c)
        d = d[ok]
        e = np.abs(d @ np.asarray(poles).T)              # (N, L) sin of the distance
        k = int(np.argmin(np.median(e, axis=0)))
        line.append(k)
        errs.append(np.degrees(np.arcsin(np.clip(e[:, k], 0, 1))) * 60.0)
    return np.array(line, int), errs


def truth_poles(truth):
    """Camera-frame poles (plane normals) of the renderer's truth lines.

    Parameters
    ----------
    truth : dict (the renderer's ``truth.json``: ``pose`` and ``lines`` with
        world end points ``p0``/``p1``)

    Returns
    -------
    poles : (L, 3), families : (L,) int, visible : (L,) bool (the line has a
        visible image segment)
    """
    Rwc = np.asarray(truth["pose"]["R_world_from_cam"], float)
    c = np.asarray(truth["pose"]["centre"], float)
    poles, fam, vis = [], [], []
    for ln in truth["lines"]:
        a = np.asarray(ln["p0"], float) - c
        b = np.asarray(ln["p1"], float) - c
        n = Rwc.T @ np.cross(a, b)
        poles.append(n / np.linalg.norm(n))
        fam.append(int(ln.get("family", -1)))
        vis.append(bool(ln.get("segments")))
    return np.array(poles), np.array(fam), np.array(vis)


def self_residual_arcmin(curves, lens):
    """Angular distance of each point's true ray to its own curve's best great circle (arcmin).

    Measures straightness alone (not which 3D line a curve is): the metric for
    edge curves, which are the images of a stripe's borders rather than of its
    centre line.
    """
    cl = curves.curves if hasattr(curves, "curves") else curves
    out = []
    for c in cl:
        d, ok = lens.unproject(c)
        d = d[ok]
        n = np.linalg.eigh(d.T @ d)[1][:, 0]
        out.append(np.degrees(np.arcsin(np.clip(np.abs(d @ n), 0, 1))) * 60.0)
    return out


def board_image(lens, R, centre, pattern=(8, 6), square=0.1, ss=3):
    """A fisheye image of a checkerboard on a grey wall, exactly: each (supersampled) pixel's ray met with
    the board's plane (``R`` its rotation, ``centre`` its centre in the camera frame, ``pattern`` its inner
    corners (columns, rows), ``square`` metres), white margin one square wide, black outside the circle."""
    w, h = lens.image_size
    uu, vv = np.meshgrid((np.arange(w * ss) + 0.5) / ss - 0.5, (np.arange(h * ss) + 0.5) / ss - 0.5)
    d, ok = lens.unproject(np.stack([uu.ravel(), vv.ravel()], 1))
    c = np.asarray(centre, float)
    n = R[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (c @ n) / (d @ n)
        q = (d * s[:, None] - c) @ R  # board coordinates (m)
    a, b = q[:, 0] / square + pattern[0] / 2.0 + 0.5, q[:, 1] / square + pattern[1] / 2.0 + 0.5
    inside = ok & (s > 0) & (a >= 0) & (a < pattern[0] + 1) & (b >= 0) & (b < pattern[1] + 1)
    margin = ok & (s > 0) & (a >= -1) & (a < pattern[0] + 2) & (b >= -1) & (b < pattern[1] + 2)
    black = (np.floor(a) + np.floor(b)) % 2 == 0
    g = np.where(ok, 110.0, 0.0)
    g = np.where(margin, 230.0, g)
    g = np.where(inside & black, 25.0, g)
    g = np.where(inside & ~black, 230.0, g)
    img = g.reshape(h * ss, w * ss).reshape(h, ss, w, ss).mean(axis=(1, 3))
    return np.clip(np.round(img), 0, 255).astype(np.uint8)
