"""A checkerboard's grid as a cue (solvers.grid): its detection in a fisheye image and the planar-lattice
term of the fit, against ground truth with stated tolerances; no board = no change."""
import numpy as np

from core import lens
from core.geometry import euler_rotation
from core.lens.base import tangent_basis
from metrics.accuracy import angular_error
from solvers import pipeline
from solvers.grid import Board, board_residuals, detect_boards
from solvers.oracle import from_truth, synthetic_room

from .synth import board_image, synth_room

#: the test board: inner corners (columns, rows), square (m), centre and tilt (deg) in the camera frame
PATTERN, SQUARE, CENTRE, TILT = (8, 6), 0.1, (0.35, 0.1, 0.9), (35.0, -25.0, 10.0)


def _board_frame():
    R = euler_rotation("zxy", TILT[::-1])
    return R, np.asarray(CENTRE, float)


def _lattice():
    cols, rows = PATTERN
    j, i = np.mgrid[0:rows, 0:cols]
    return np.stack([i.ravel(), j.ravel()], 1).astype(float)


def _corners_world(ij):
    R, c = _board_frame()
    xy = (ij - (np.asarray(PATTERN) - 1) / 2.0) * SQUARE
    return np.column_stack([xy, np.zeros(len(xy))]) @ R.T + c


def _board_image(m, ss=3):
    """A fisheye image of the test board on a grey wall (:func:`tests.synth.board_image`)."""
    return board_image(m, *_board_frame(), PATTERN, SQUARE, ss)


def test_a_board_in_a_fisheye_image_is_found_with_its_grid():
    m = lens.preset("equisolid", (384, 384), 185.0)
    boards, log = detect_boards(_board_image(m))
    assert len(boards) == 1, log
    b = boards[0]
    truth, ok = m.project(_corners_world(_lattice()))
    assert np.all(ok)
    # every detected corner is a true corner: nearest true corner within 0.3 px (measured max 0.22, mean 0.07 px)
    dist = np.linalg.norm(b.corners[:, None, :] - truth[None], axis=2)
    k = np.argmin(dist, axis=1)
    assert len(b.corners) >= 30 and len(set(k.tolist())) == len(k)   # measured 48: all of them
    assert np.max(dist[np.arange(len(k)), k]) < 0.3
    # and its grid indices are the true ones up to a symmetry of the lattice (a signed permutation + shift)
    tij = _lattice()[k]
    A = np.linalg.lstsq(np.column_stack([b.ij, np.ones(len(k))]), tij, rcond=None)[0]
    assert np.allclose(np.abs(A[:2]).sum(0), 1.0) and np.allclose(np.column_stack([b.ij, np.ones(len(k))]) @ A, tij)
    # the true lens explains the corners as one planar lattice (measured 0.067 px rms)
    (res, inv), = board_residuals(m, boards)
    assert inv == 0 and np.sqrt(np.mean(np.sum(res ** 2, 1))) < 0.15


def test_boards_found_beside_the_circle_and_lines_are_the_serial_ones():
    """``calibrate`` with more than one job finds the boards on a thread (pipeline._detect_beside): the same
    boards, corners and log as the serial detection, and a progress line only when it is waited for."""
    from solvers import pipeline

    m = lens.preset("equisolid", (384, 384), 185.0)
    imgs = [_board_image(m), _board_image(m)[:, ::-1].copy()]
    notes = []
    serial = pipeline._detect(imgs, notes.append)
    found = pipeline._detect_beside(imgs)
    beside = pipeline._waited(found, notes.append)
    assert found.done() and serial[1] == beside[1] and len(serial[0]) == len(beside[0]) == 2
    for a, b in zip(serial[0], beside[0]):
        assert np.array_equal(a.corners, b.corners) and np.array_equal(a.ij, b.ij) and a.group == b.group
    assert notes.count("checkerboards") in (1, 2)      # the serial one's, and the wait's if it waited


def test_no_board_no_detection():
    m = lens.preset("equisolid", (256, 256), 185.0)
    boards, log = detect_boards(synth_room(m, noise=2.0, seed=0).image)
    assert boards == [] and all(not r.get("accepted") for r in log)


def test_the_grid_closes_the_valley_of_a_room_seen_along_its_axes():
    # the room seen along its axes leaves the valley open (tests/test_observability.py); one tilted
    # board's corners (0.1 px noise), fitted as a planar lattice with the lines, settle the scale
    m = lens.preset("equisolid", (384, 384), 185.0)
    cs = from_truth(synthetic_room(m, rotation_deg=(0.0, 0.0, 0.0)), sigma_px=0.1, seed=0)
    truth, ok = m.project(_corners_world(_lattice()))
    assert np.all(ok)
    noisy = truth + np.random.default_rng(3).normal(0.0, 0.1, truth.shape)
    board = Board(noisy, _lattice(), 0, PATTERN)
    kw = {"solver": "kannala_brandt+manhattan", "max_points_per_curve": 30}
    lines = pipeline.calibrate(curves=cs, **kw)
    both = pipeline.calibrate(curves=cs, boards=[board], **kw)
    e_lines, e_both = angular_error(m, lines.lens)["mean"], angular_error(m, both.lens)["mean"]
    o1, o2 = lines.observability, both.observability
    # lines alone: the valley open, flagged, the error large (measured 291 arcmin, 2-sigma 23 px)
    assert o1["a_range_open"] and lines.flagged and e_lines > 50.0 and o1["uncertainty_px_2sigma"] > 5.0
    # with the board: the valley closed (measured a in [0.9945, 1.0054]), the uncertainty and the error
    # small (measured 2-sigma 0.36 px, 4.4 arcmin = 0.15 px at this lens), not flagged
    assert not o2["a_range_open"] and o2["a_range"][0] > 0.985 and o2["a_range"][1] < 1.015
    assert e_both < 8.0 and o2["uncertainty_px_2sigma"] < 1.0 and not both.flagged
    # the corners' residual at the result: their noise, sqrt(2) x 0.1 px (measured 0.149 px)
    assert both.diagnostics["boards"]["n_boards"] == 1
    assert both.diagnostics["boards"]["boards"][0]["rms_px"] < 0.2


def test_the_grid_leaves_a_photo_without_a_board_unchanged():
    m = lens.preset("equisolid", (256, 256), 185.0)
    img = synth_room(m, noise=2.0, seed=0).image
    kw = {"solver": "equisolid+manhattan", "max_points_per_curve": 60, "observe": False}
    a = pipeline.calibrate(img, grid=False, **kw)
    b = pipeline.calibrate(img, grid=True, **kw)
    assert a.diagnostics["x"] == b.diagnostics["x"] and "grid" not in b.diagnostics
    assert b.diagnostics["boards"]["n_boards"] == 0


def test_corner_asymmetry_tells_x_junctions_from_border_corners_and_points_off_them():
    """The point asymmetry of a rendered board: its inner corners are X-junctions (point-symmetric); the
    lattice points on the board's border are L-junctions (one dark square of four, about 0.5); a true
    corner moved off its junction scores about (4 / pi) d / r on a circle of radius r."""
    from solvers.grid import ASYMMETRY_MAX, ASYMMETRY_RADII, corner_asymmetry

    m = lens.preset("equisolid", (384, 384), 185.0)
    img = _board_image(m)
    cols, rows = PATTERN
    b, a = np.mgrid[-1:rows + 1, -1:cols + 1]  # the inner corners are 0..cols-1, the border one square out
    ij = np.stack([a.ravel(), b.ravel()], 1).astype(float)
    px, ok = m.project(_corners_world(ij))
    assert np.all(ok)
    inner = (ij[:, 0] >= 0) & (ij[:, 0] < cols) & (ij[:, 1] >= 0) & (ij[:, 1] < rows)
    extreme = np.isin(ij[:, 0], (-1, cols)) & np.isin(ij[:, 1], (-1, rows))
    e = corner_asymmetry(img, px, ij)
    # measured: inner at most 0.04; border (L-junctions) 0.49-0.63
    assert np.max(e[inner]) < 0.5 * ASYMMETRY_MAX
    assert np.min(e[~inner & ~extreme]) > ASYMMETRY_MAX
    # inner corners moved by a tenth of their smallest spacing (1.0-1.4 px) along a diagonal: beyond the
    # bound (measured median 0.40)
    d = np.min(np.linalg.norm(px[inner][:, None] - px[inner][None], axis=2) + 1e9 * np.eye(inner.sum()), axis=1)
    moved = px[inner] + (0.1 * d)[:, None] * np.array([np.sqrt(0.5), np.sqrt(0.5)])
    em = corner_asymmetry(img, moved, ij[inner])
    assert np.median(em) > ASYMMETRY_MAX
    # the prediction (4 / pi) d / r at the smaller radius (0.51): within a factor 1.6 (blur, perspective)
    pred = 4.0 / np.pi * 0.1 / min(ASYMMETRY_RADII)
    assert pred / 1.6 < np.median(em) < 1.6 * pred


def _noisy_board_rays(sigma_rad=3e-3, seed=5):
    """The test board's corner rays with noise (large, so that the residuals' second-order term matters)."""
    X = _corners_world(_lattice())
    d = X / np.linalg.norm(X, axis=1, keepdims=True) + np.random.default_rng(seed).normal(0.0, sigma_rad, X.shape)
    return d / np.linalg.norm(d, axis=1, keepdims=True), _lattice(), np.full(len(X), 2e-3)


def test_the_pose_hessian_is_the_sum_of_squares_second_derivative():
    """grid._pose_hessian against central differences of the sum of squares under the step
    ``R <- exp(omega) R, t <- t + tau`` (relative 1e-6), at a pose off the optimum."""
    from solvers import grid as G
    rays, ij, scale = _noisy_board_rays()
    R, t, _ = G.fit_pose(rays, ij, scale)
    R, t = G._rotvec(np.array([0.02, -0.01, 0.03])) @ R, t + np.array([0.01, -0.02, 0.05])
    X, w = np.column_stack([ij, np.zeros(len(ij))]), 1.0 / scale
    E = np.swapaxes(tangent_basis(rays), 1, 2)   # (n, 2, 3): the rows the fit projects on

    def half_cost(step):
        p = X @ (G._rotvec(step[:3]) @ R).T + t + step[3:]
        res = np.einsum("nki,ni->nk", E, p) / np.einsum("ni,ni->n", rays, p)[:, None] * w[:, None]
        return 0.5 * float(np.sum(res ** 2))

    p = X @ R.T + t
    rp, ep = np.einsum("ni,ni->n", rays, p), np.einsum("nki,ni->nk", E, p)
    res = ep / rp[:, None] * w[:, None]
    D = (E - (ep / rp[:, None])[:, :, None] * rays[:, None, :]) / rp[:, None, None] * w[:, None, None]
    J = np.concatenate([np.cross((p - t)[:, None, :], D), D], 2).reshape(-1, 6)
    H = G._pose_hessian(rays, E, w, p - t, rp, ep, res, D, J)
    h, num = 1e-4, np.zeros((6, 6))
    for i in range(6):
        for j in range(6):
            a, b = np.eye(6)[i] * h, np.eye(6)[j] * h
            num[i, j] = (half_cost(a + b) - half_cost(a - b) - half_cost(b - a) + half_cost(-a - b)) / (4 * h * h)
    assert np.abs(H - num).max() <= 1e-6 * np.abs(num).max()
    assert np.abs(J.T @ J - num).max() > 1e-3 * np.abs(num).max()  # Gauss-Newton's alone is not it here


def test_the_pose_fit_reaches_the_minimum_from_the_dlt_and_from_a_near_pose():
    """fit_pose gives the same pose and sum of squares from the DLT's start and from a pose near it."""
    from solvers import grid as G
    rays, ij, scale = _noisy_board_rays()
    R0, t0, r0 = G.fit_pose(rays, ij, scale)
    near = (G._rotvec(np.array([0.01, 0.0, -0.01])) @ R0, t0 + np.array([0.0, 0.01, -0.02]))
    R1, t1, r1 = G.fit_pose(rays, ij, scale, start=near)
    assert np.allclose(R0, R1, atol=1e-9) and np.allclose(t0, t1, atol=1e-9)
    assert abs(np.sum(r0 ** 2) - np.sum(r1 ** 2)) <= 1e-12 * np.sum(r0 ** 2)
