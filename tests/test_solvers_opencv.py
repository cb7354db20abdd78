"""The target-based baseline's corner path on an analytically rendered checkerboard view."""
import numpy as np

from core import lens
from solvers.opencv_baseline import board_points, corners_from_images


def render_board(m, R_cb, t_cb, board=(9, 6), square=0.08, ss=4):
    """Grey image of a checkerboard (board frame: inner corners at (i, j) * square, z = 0)
    seen through lens ``m``: per pixel ``ss x ss`` rays intersected with the board plane."""
    w, h = m.image_size
    off = (np.arange(ss) + 0.5) / ss - 0.5
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    acc = np.zeros(h * w)
    for dy in off:
        for dx in off:
            px = np.stack([u.ravel() + dx, v.ravel() + dy], 1)
            d, ok = m.unproject(px)
            d = np.where(ok[:, None], d, 0.0)
            n = R_cb[:, 2]
            den = d @ n
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (t_cb @ n) / den
                P = t[:, None] * d - t_cb
            x, y = P @ R_cb[:, 0], P @ R_cb[:, 1]
            cols, rows = board
            inside = ok & (t > 0) & (x > -square) & (x < cols * square) & (y > -square) & (y < rows * square)
            white = (np.floor(x / square) + np.floor(y / square)) % 2 == 0
            acc += np.where(inside, np.where(white, 230.0, 25.0), 128.0)
    return (acc / ss ** 2).reshape(h, w).astype(np.uint8)


def test_findchessboardcornerssb_on_a_rendered_view():
    m = lens.preset("equidistant", (384, 384), 185.0)
    obj = board_points()
    R = np.eye(3)
    t = np.array([-0.32, -0.2, 0.8])  # board centred near the axis, 0.8 m away, facing the camera
    img = render_board(m, R, t, ss=3)
    views = corners_from_images([img])
    assert len(views) == 1
    truth, ok = m.project(obj @ R.T + t)
    assert ok.all()
    found = views[0][1]
    d = np.linalg.norm(found[:, None, :] - truth[None, :, :], axis=2).min(axis=1)
    # measured mean 0.063 px, max 0.113 px (384 px, 3x3-supersampled render, 9x6 board);
    # at 512 px the same board at 0.45 m (curved edges, ~20 px squares) gave mean 0.17, max 0.42 px
    assert d.mean() < 0.1
    assert d.max() < 0.2
