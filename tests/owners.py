"""Each external tool's lens formula and file layout, written here from its owner's
publication and independently of ``core.lens.formats``, to check the exports against.

Where the owner's own code runs here it is used instead (OpenCV's
``cv2.fisheye.projectPoints`` and ``cv2.undistortPoints``; COLMAP through
``pycolmap`` in ``test_export.py``); ``cv2.omnidir`` is only in the contrib build, so
Mei's model is written from the paper.  Rays are ``(N, 3)`` in the camera frame (x
right, y down, z forward), pixels ``(N, 2)`` in OpenCV's convention.

* Kannala & Brandt 2006 (``cv2.fisheye``, Kalibr ``pinhole-equi``, COLMAP's fisheye
  models): ``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``.
* Mei & Rives 2007 (``cv2.omnidir``, Kalibr ``omni``): the unit ray shifted by ``xi``
  along z, projected, then OpenCV's radial-tangential distortion.
* Usenko, Demmel & Cremers 2018, the double sphere: eqs. (40)-(41) and the inverse (46)-(50).
* Khomutenko, Garcia & Martinet 2016, the extended unified model, with its closed-form inverse.
* Scaramuzza's OCamCalib, ``cam2world`` (``ss``) and ``world2cam`` (``invpol``), as
  its C reference code defines them, in its (row, column, z = -forward) frame.
"""
import math

import cv2
import numpy as np
import yaml


def unit(a):
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def angle(a, b):
    """Angle (rad) between the rows of ``a`` and ``b``."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))


def field(a):
    """Field angle (deg) of each ray."""
    return np.degrees(np.arctan2(np.hypot(a[:, 0], a[:, 1]), a[:, 2]))


# -- Kannala-Brandt ------------------------------------------------------------------------


def kb_project(fx, fy, cx, cy, k, a):
    """Kannala-Brandt with theta taken from the ray (so it holds past 90 deg)."""
    x, y, z = unit(a).T
    rho = np.hypot(x, y)
    th = np.arctan2(rho, z)
    t2 = th * th
    td = th * (1 + k[0] * t2 + k[1] * t2 ** 2 + k[2] * t2 ** 3 + k[3] * t2 ** 4)
    s = np.where(rho > 0, td / np.where(rho > 0, rho, 1), 0.0)
    return np.stack([fx * s * x + cx, fy * s * y + cy], 1)


def kb_unproject(fx, fy, cx, cy, k, px, theta_hi=math.pi):
    """The ray of each pixel: Newton's method on ``theta_d(theta) = |m|`` from ``theta = |m|``."""
    mx, my = (px[:, 0] - cx) / fx, (px[:, 1] - cy) / fy
    td = np.hypot(mx, my)
    th = np.minimum(td, theta_hi)
    for _ in range(60):
        t2 = th * th
        f = th * (1 + k[0] * t2 + k[1] * t2 ** 2 + k[2] * t2 ** 3 + k[3] * t2 ** 4) - td
        df = 1 + 3 * k[0] * t2 + 5 * k[1] * t2 ** 2 + 7 * k[2] * t2 ** 3 + 9 * k[3] * t2 ** 4
        th = np.clip(th - f / df, 0.0, theta_hi)
    s = np.where(td > 0, np.sin(th) / np.where(td > 0, td, 1), 1.0)
    return np.stack([s * mx, s * my, np.cos(th)], 1)


def cv2_fisheye_project(K, D, a):
    """OpenCV's own ``cv2.fisheye.projectPoints`` (camera at the origin)."""
    pts, _ = cv2.fisheye.projectPoints(np.ascontiguousarray(a, np.float64).reshape(-1, 1, 3), np.zeros(3),
                                       np.zeros(3), K, np.asarray(D, np.float64).reshape(4, 1))
    return pts.reshape(-1, 2)


# -- Mei (cv2.omnidir, Kalibr omni-radtan) ---------------------------------------------------


def mei_project(K, D, xi, a):
    """Mei's model: ``Xs = X / |X|``, ``(xu, yu) = (Xs, Ys) / (Zs + xi)``, radial-tangential, K."""
    xs = unit(a)
    den = xs[:, 2] + xi
    xu, yu = xs[:, 0] / den, xs[:, 1] / den
    k1, k2, p1, p2 = D
    r2 = xu * xu + yu * yu
    radial = 1 + k1 * r2 + k2 * r2 * r2
    xd = xu * radial + 2 * p1 * xu * yu + p2 * (r2 + 2 * xu * xu)
    yd = yu * radial + p1 * (r2 + 2 * yu * yu) + 2 * p2 * xu * yu
    return np.stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]], 1)


def mei_unproject(K, D, xi, px):
    """OpenCV's own radial-tangential inverse (``cv2.undistortPoints``), then the lift to the sphere."""
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    m = cv2.undistortPoints(np.ascontiguousarray(px, np.float64).reshape(-1, 1, 2), K,
                            np.asarray(D, np.float64), None, np.eye(3), np.eye(3), crit).reshape(-1, 2)
    r2 = np.sum(m * m, 1)
    k = (xi + np.sqrt(1 + (1 - xi * xi) * r2)) / (1 + r2)
    return unit(np.stack([k * m[:, 0], k * m[:, 1], k - xi], 1))


# -- double sphere, EUCM (Kalibr ds / eucm) ------------------------------------------------


def ds_project(xi, alpha, fx, fy, cx, cy, a):
    x, y, z = a.T
    d1 = np.sqrt(x * x + y * y + z * z)
    zz = xi * d1 + z
    d2 = np.sqrt(x * x + y * y + zz * zz)
    den = alpha * d2 + (1 - alpha) * zz
    return np.stack([fx * x / den + cx, fy * y / den + cy], 1)


def ds_unproject(xi, alpha, fx, fy, cx, cy, px):
    mx, my = (px[:, 0] - cx) / fx, (px[:, 1] - cy) / fy
    r2 = mx * mx + my * my
    mz = (1 - alpha * alpha * r2) / (alpha * np.sqrt(1 - (2 * alpha - 1) * r2) + 1 - alpha)
    k = (mz * xi + np.sqrt(mz * mz + (1 - xi * xi) * r2)) / (mz * mz + r2)
    return unit(np.stack([k * mx, k * my, k * mz - xi], 1))


def eucm_project(alpha, beta, fx, fy, cx, cy, a):
    x, y, z = a.T
    d = np.sqrt(beta * (x * x + y * y) + z * z)
    den = alpha * d + (1 - alpha) * z
    return np.stack([fx * x / den + cx, fy * y / den + cy], 1)


def eucm_unproject(alpha, beta, fx, fy, cx, cy, px):
    mx, my = (px[:, 0] - cx) / fx, (px[:, 1] - cy) / fy
    r2 = mx * mx + my * my
    mz = (1 - beta * alpha * alpha * r2) / (alpha * np.sqrt(1 - (2 * alpha - 1) * beta * r2) + 1 - alpha)
    return unit(np.stack([mx, my, mz], 1))


# -- OCamCalib ------------------------------------------------------------------------------


def world2cam(oc, a):
    """OCamCalib's ``world2cam`` with its inverse polynomial (``oc`` from :func:`read_ocamcalib`)."""
    xo, yo, zo = a[:, 1], a[:, 0], -a[:, 2]  # OCamCalib's frame: x = row, y = column
    norm = np.hypot(xo, yo)
    t = np.arctan(zo / norm)
    rho = np.zeros_like(t)
    ti = np.ones_like(t)
    for c in oc["invpol"]:
        rho += c * ti
        ti = ti * t
    x, y = xo / norm * rho, yo / norm * rho
    row = x * oc["c"] + y * oc["d"] + oc["xc"]
    col = x * oc["e"] + y + oc["yc"]
    return np.stack([col, row], 1)


def cam2world(oc, px):
    """OCamCalib's ``cam2world`` with its direct polynomial ``ss``, as rays of this frame."""
    A = np.array([[oc["c"], oc["d"]], [oc["e"], 1.0]])
    xp, yp = np.linalg.solve(A, np.stack([px[:, 1] - oc["xc"], px[:, 0] - oc["yc"]])).reshape(2, -1)
    rho = np.hypot(xp, yp)
    z = sum(c * rho ** i for i, c in enumerate(oc["ss"]))
    return unit(np.stack([yp, xp, -z], 1))


# -- the files, read as their owners lay them out ------------------------------------------


def read_ocamcalib(path):
    """``calib_results.txt`` as OCamCalib's C reader takes it: five numeric lines after comments."""
    with open(path) as fh:
        rows = [ln.split() for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    ss = [float(v) for v in rows[0][1:1 + int(rows[0][0])]]
    inv = [float(v) for v in rows[1][1:1 + int(rows[1][0])]]
    xc, yc = (float(v) for v in rows[2][:2])
    c, d, e = (float(v) for v in rows[3][:3])
    h, w = (int(v) for v in rows[4][:2])
    return {"ss": ss, "invpol": inv, "xc": xc, "yc": yc, "c": c, "d": d, "e": e, "size": (w, h)}


def read_kalibr(path):
    """``cam0`` of a camchain, as Kalibr's YAML reader gets it."""
    with open(path) as fh:
        return yaml.safe_load(fh)["cam0"]


def read_storage(path, *names):
    """Nodes of a ``cv2.FileStorage`` file (matrices as arrays)."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    out = [fs.getNode(n).mat() for n in names]
    fs.release()
    return out


def read_colmap(path):
    """``(model, width, height, params)`` of the first camera of a ``cameras.txt``."""
    with open(path) as fh:
        row = next(ln.split() for ln in fh if ln.strip() and not ln.startswith("#"))
    return row[1], int(row[2]), int(row[3]), [float(v) for v in row[4:]]


# -- COLMAP's fisheye models in the field angle (its own code, pycolmap, stops at 90 deg) ----


def thin_prism_project(fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, sx1, sy1, a):
    """Weng et al.'s radial, tangential and thin-prism terms on the equidistant point
    ``(uu, vv) = theta (cos phi, sin phi)``, as COLMAP's THIN_PRISM_FISHEYE applies them."""
    x, y, z = unit(a).T
    rho = np.hypot(x, y)
    th = np.arctan2(rho, z)
    s = np.where(rho > 0, th / np.where(rho > 0, rho, 1), 0.0)
    uu, vv = s * x, s * y
    r2 = uu * uu + vv * vv
    rad = k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3 + k4 * r2 ** 4
    du = uu * rad + 2 * p1 * uu * vv + p2 * (r2 + 2 * uu * uu) + sx1 * r2
    dv = vv * rad + 2 * p2 * uu * vv + p1 * (r2 + 2 * vv * vv) + sy1 * r2
    return np.stack([fx * (uu + du) + cx, fy * (vv + dv) + cy], 1)


def fov_project(fx, fy, cx, cy, omega, a):
    """Devernay & Faugeras's FOV model on the normalised plane (rays in front of the camera)."""
    x, y, z = a.T
    ru = np.hypot(x, y) / z
    rd = np.arctan(2 * ru * math.tan(omega / 2)) / omega
    s = np.where(ru > 0, rd / np.where(ru > 0, ru, 1), 2 * math.tan(omega / 2) / omega)
    return np.stack([fx * s * x / z + cx, fy * s * y / z + cy], 1)
