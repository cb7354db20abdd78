"""OpenCV's target-based calibration, ``cv2.fisheye.calibrate`` (Kannala–Brandt).

Not a line-based solver: it takes views of a planar checkerboard, each a pair
``(object_points (N, 3), image_points (N, 2))`` in the board's frame (metres)
and in pixels.  The points come from rendered ``checker`` views via
:func:`corners_from_images` (``cv2.findChessboardCornersSB``), or from the
truth via :func:`synthetic_checker_views` (the true lens, board poses spread
over the field, corners + Gaussian noise); on photographs, :func:`calibrate_photos`
takes the boards the line pipeline's own detector finds.

``cv2.fisheye`` works on ``x/z`` and so only with rays in front of the camera
(theta < 90 deg); views with any corner beyond ``max_theta_deg`` (default
88) are left out.  The result is returned as a zoo ``kannala_brandt`` lens
whose polynomial is extended to the requested field of view as far as it
stays monotonic (``core.lens.KannalaBrandt`` takes theta from the ray, so
the extension beyond 90 deg is the fitted polynomial's extrapolation).
"""
from __future__ import annotations

import math
import time

import cv2
import numpy as np

from core.errors import UsageError
from core.geometry import euler_rotation
from solvers.circle import image_circle
from solvers.fit import build_lens
from solvers.grid import detect_boards


def board_points(board=(9, 6), square=0.08):
    """Inner-corner coordinates ``(cols * rows, 3)`` of a board, row-major, z = 0."""
    cols, rows = board
    gx, gy = np.meshgrid(np.arange(cols) * square, np.arange(rows) * square)
    return np.stack([gx.ravel(), gy.ravel(), np.zeros(cols * rows)], 1)


def synthetic_checker_views(lens, n_views=20, board=(9, 6), square=0.08, sigma_px=0.1, seed=0,
                            max_theta_deg=88.0, max_tries=2000):
    """Checkerboard views of the true lens with exact corners plus noise.

    Board centres are spread over the field (theta uniform in
    ``[0, max_theta_deg - 20]``, azimuth uniform), 0.45–0.9 m away, facing the
    camera with up to 35 deg of random tilt; a view is kept when every corner
    lies inside ``max_theta_deg``.

    Returns
    -------
    list of (object_points (N, 3), image_points (N, 2))
    """
    rng = np.random.default_rng(seed)
    obj = board_points(board, square)
    obj_c = obj - obj.mean(0)
    views, tries = [], 0
    while len(views) < n_views and tries < max_tries:
        tries += 1
        th = math.radians(rng.uniform(0.0, max_theta_deg - 20.0))
        ph = rng.uniform(0, 2 * math.pi)
        d = np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
        centre = d * rng.uniform(0.45, 0.9)
        # board frame: z along -d (facing the camera), then a random tilt
        z = d
        x = np.cross([0.0, 1.0, 0.0], z)
        if np.linalg.norm(x) < 1e-6:
            x = np.array([1.0, 0.0, 0.0])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        Rb = np.stack([x, y, z], 1) @ euler_rotation("zyx", rng.uniform(-35, 35, 3)[::-1])
        pts = obj_c @ Rb.T + centre
        theta = np.degrees(np.arctan2(np.hypot(pts[:, 0], pts[:, 1]), pts[:, 2]))
        if np.any(theta > max_theta_deg):
            continue
        px, ok = lens.project(pts)
        if not np.all(ok):
            continue
        views.append((obj.copy(), px + rng.normal(0.0, sigma_px, px.shape)))
    if len(views) < 3:
        raise UsageError(f"could only place {len(views)} checkerboard views inside {max_theta_deg} deg")
    return views


def corners_from_images(images, board=(9, 6), square=0.08):
    """Views from checkerboard images by ``cv2.findChessboardCornersSB``.

    Images where the board is not found are skipped.  Returns a list of
    ``(object_points, image_points)``.
    """
    obj = board_points(board, square)
    views = []
    for img in images:
        g = img if img.ndim == 2 else cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2GRAY)
        if g.dtype != np.uint8:
            g = np.clip(np.asarray(g, float) * (255.0 if g.max() <= 1.0 else 1.0), 0, 255).astype(np.uint8)
        found, c = cv2.findChessboardCornersSB(g, tuple(board), flags=cv2.CALIB_CB_ACCURACY)
        if found:
            views.append((obj.copy(), c.reshape(-1, 2).astype(np.float64)))
    return views


def calibrate(views, image_size, fov_deg=185.0, flags=None, max_iter=200, circle=None):
    """``cv2.fisheye.calibrate`` on the views, as a zoo Kannala–Brandt lens.

    Parameters
    ----------
    views : list of (object_points (N, 3), image_points (N, 2))
    image_size : (w, h)
    fov_deg : float
        Field of view the returned lens is extended to (shrunk while the
        fitted polynomial is not monotonic there).
    flags : int or None
        Default ``CALIB_RECOMPUTE_EXTRINSIC | CALIB_FIX_SKEW |
        CALIB_USE_INTRINSIC_GUESS`` (OpenCV 5.1's own start fails on 185 deg
        data: "too few image points can be undistorted").
    circle : (cx, cy, R) or None
        Start: centre there and ``f = R / (pi / 2)``; default the image
        centre and half the shorter side.

    Returns
    -------
    (KannalaBrandt or None, diagnostics dict)
    """
    if len(views) < 3:
        raise UsageError(f"cv2.fisheye.calibrate needs at least 3 checkerboard views, got {len(views)}")
    obj = [np.asarray(o, np.float64).reshape(-1, 1, 3) for o, _ in views]
    img = [np.asarray(i, np.float64).reshape(-1, 1, 2) for _, i in views]
    w, h = (int(v) for v in image_size)
    if flags is None:
        flags = (cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
                 | cv2.fisheye.CALIB_USE_INTRINSIC_GUESS)
    cx0, cy0, R0 = circle if circle is not None else ((w - 1) / 2.0, (h - 1) / 2.0, min(w, h) / 2.0)
    f0 = R0 / (math.pi / 2)
    K0 = np.array([[f0, 0, cx0], [0, f0, cy0], [0, 0, 1]])
    t0 = time.perf_counter()
    try:
        rms, K, D, _, _ = cv2.fisheye.calibrate(obj, img, (w, h), K0.copy(), np.zeros((4, 1)), flags=flags,
                                                criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS,
                                                          max_iter, 1e-12))
    except cv2.error as e:
        return None, {"converged": False, "reason": f"cv2.fisheye.calibrate failed: {str(e).splitlines()[-1]}",
                      "time_s": time.perf_counter() - t0, "n_views": len(views), "iterations": None}
    dt = time.perf_counter() - t0
    d = [float(v) for v in np.ravel(D)]
    params = {"fx": float(K[0, 0]), "fy": float(K[1, 1]), "k1": d[0], "k2": d[1], "k3": d[2], "k4": d[3]}
    lens, reason = build_lens("kannala_brandt", (w, h), (float(K[0, 2]), float(K[1, 2])), params,
                              math.radians(fov_deg) / 2 / (1 + 1e-9))
    diag = {"reprojection_rms_px": float(rms), "time_s": dt, "n_views": len(views), "iterations": None,
            "n_points": int(sum(len(o) for o in obj)), "converged": lens is not None and not reason,
            "reason": reason, "params": params, "principal_point": [float(K[0, 2]), float(K[1, 2])],
            "fov_deg": None if lens is None else lens.fov_deg, "target_based": True}
    return lens, diag


def calibrate_photos(images, fov_deg=185.0):
    """OpenCV's target-based calibration of one camera from its photos: what a user of the camera would run.

    Every photo's checkerboards are found by :func:`solvers.grid.detect_boards` (the detection the line
    pipeline uses; a board's square is the object's unit, which the intrinsics do not depend on), and
    ``cv2.fisheye.calibrate`` starts at the image circle (:func:`solvers.circle.image_circle`, the confident
    ones averaged; OpenCV's start from the frame fails on 180 deg fields).

    Returns
    -------
    (KannalaBrandt or None, diagnostics dict)
        As :func:`calibrate`, with ``boards_per_photo`` and ``start_circle``.  UsageError for photos of
        different sizes or fewer than three boards in all (OpenCV needs three views).
    """
    sizes = {im.shape[:2] for im in images}
    if len(sizes) != 1:
        raise UsageError(f"opencv_checker: the photos of one camera have one size, got {sorted(sizes)}")
    views, per_photo = [], []
    for g, im in enumerate(images):
        boards, _ = detect_boards(im, group=g)
        per_photo.append(len(boards))
        views += [(np.column_stack([b.ij, np.zeros(len(b.ij))]).astype(float), np.asarray(b.corners, float))
                  for b in boards]
    if len(views) < 3:
        raise UsageError(f"opencv_checker needs at least 3 checkerboard views; {len(images)} photo(s) show "
                         f"{len(views)}; would settle it: more photos of a board")
    found = [c for c in (image_circle(im) for im in images) if c.confident]
    circle = tuple(float(v) for v in np.mean([[c.cx, c.cy, c.R] for c in found], axis=0)) if found else None
    h, w = next(iter(sizes))
    lens, diag = calibrate(views, (w, h), fov_deg=fov_deg, circle=circle)
    diag.update(boards_per_photo=per_photo, start_circle=None if circle is None else list(circle))
    return lens, diag
