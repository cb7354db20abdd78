"""Mei's omnidirectional model with radial-tangential distortion: ``cv2.omnidir``'s ``K``,
``D``, ``xi`` (and Kalibr's ``omni-radtan``).

The formula (Mei & Rives 2007, the form of ``cv2.omnidir``) for a unit ray
``(x, y, z)``::

    (xu, yu) = (x, y) / (z + xi)
    r2 = xu^2 + yu^2;  L = 1 + k1 r2 + k2 r2^2
    xd = xu L + 2 p1 xu yu + p2 (r2 + 2 xu^2)
    yd = yu L + p1 (r2 + 2 yu^2) + 2 p2 xu yu
    u = fx xd + cx,  v = fy yd + cy          (no skew)

``D = 0`` is the unified camera model (:class:`~core.lens.ucm.UnifiedCamera`).  Rays
project while ``z + xi > 0``; the image radius grows while ``cos(theta) > -1/xi``
(without distortion), so the model holds past 180 deg for ``xi > 0``.  The inverse
undoes the distortion by Newton's method (2x2, a fixed number of steps written with
the ops namespace) and lifts ``(xu, yu)`` to the sphere in closed form.

The file (as OpenCV's omnidirectional calibration sample writes it):
``camera_matrix`` (3x3), ``distortion_coefficients`` (1x4: k1 k2 p1 p2), ``xi``
(1x1), ``image_width``, ``image_height`` and ``fov_deg`` (this project's; OpenCV
ignores it).  ``cv2.omnidir`` is only in the contrib build of OpenCV.
"""
from __future__ import annotations

import math

import numpy as np

from core.lens.base import LensModel, LensSpecError, Param, focal
from core.lens.formats.common import Target, imported, ucm_of
from core.lens.formats.opencv import SUFFIXES, first, image_size_of, read_storage, write_storage
from core.lens.ucm import UnifiedCamera

#: fixed Newton steps of the undistortion (shared by numpy and any other ops namespace)
NEWTON_ITERS = 30
#: the undistortion has converged when its residual is below this (normalised units)
NEWTON_TOL = 1e-9
#: the xi of the fit's start are chosen from these
START_XI = np.linspace(0.25, 4.0, 76)


def radtan(k1, k2, p1, p2, x, y):
    """OpenCV's radial-tangential distortion of ``(x, y)`` and its 2x2 derivative ``(a, b, c, d)``."""
    r2 = x * x + y * y
    L = 1.0 + r2 * (k1 + k2 * r2)
    dL = 2.0 * k1 + 4.0 * k2 * r2  # dL/dx = dL * x, dL/dy = dL * y
    xd = x * L + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * L + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    a = L + x * x * dL + 2.0 * p1 * y + 6.0 * p2 * x
    b = x * y * dL + 2.0 * p1 * x + 2.0 * p2 * y
    d = L + y * y * dL + 6.0 * p1 * y + 2.0 * p2 * x
    return xd, yd, a, b, b, d


def undistort(ops, dist, mx, my, iters=NEWTON_ITERS):
    """``(x, y)`` with ``radtan(x, y) = (mx, my)`` by Newton's method, and its converged mask."""
    k1, k2, p1, p2 = dist
    x, y = mx, my
    for _ in range(iters):
        xd, yd, a, b, c, d = radtan(k1, k2, p1, p2, x, y)
        ex, ey = xd - mx, yd - my
        det = a * d - b * c
        x = x - (d * ex - b * ey) / det
        y = y - (a * ey - c * ex) / det
    xd, yd, *_ = radtan(k1, k2, p1, p2, x, y)
    return x, y, (ops.abs(xd - mx) + ops.abs(yd - my)) <= NEWTON_TOL * (1.0 + ops.abs(mx) + ops.abs(my))


class Omnidir(LensModel):
    """Mei's unified model with radial-tangential distortion (``fx fy xi k1 k2 p1 p2``)."""

    name = "omnidir"
    params_spec = (
        focal("fx", "focal length x (px)"), focal("fy", "focal length y (px)"),
        Param("xi", "distortion", "mirror parameter (the projection centre's distance from the sphere's)",
              lower=0.0),
        Param("k1", "distortion", "radial r^2 coefficient", default=0.0),
        Param("k2", "distortion", "radial r^4 coefficient", default=0.0),
        Param("p1", "distortion", "tangential p1", default=0.0),
        Param("p2", "distortion", "tangential p2", default=0.0),
    )
    max_fov_deg = 360.0

    @classmethod
    def initial(cls, image_size, circle, theta):
        """The unified camera (no distortion) through the circle nearest to the equidistant one.

        ``xi`` from a grid (:data:`START_XI`), the least-squares distance of
        ``r = f sin t / (cos t + xi)`` from ``R t / theta`` over ``t`` in ``[0, theta]``;
        the focal length puts the rim on the circle.  (Measured on the 185 deg Kannala–Brandt
        preset: started from stereographic, ``xi = 1``, the fit ends in a fold of the
        distortion, 139 arcmin mean error; from here at 0.17 arcmin.)
        """
        cx, cy, R = circle
        t = np.linspace(0.0, theta, 64)[None, :]
        xi = START_XI[:, None]
        f = R * (math.cos(theta) + xi) / math.sin(theta)
        cost = np.sum((f * np.sin(t) / (np.cos(t) + xi) - R * t / theta) ** 2, axis=1)
        cost[(math.cos(theta) + START_XI) <= 0] = np.inf
        x = float(START_XI[int(np.argmin(cost))])
        fx = R * (math.cos(theta) + x) / math.sin(theta)
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"fx": fx, "fy": fx, "xi": x}, check=False)

    def _validate(self):
        super()._validate()
        if self.xi < 0:
            raise LensSpecError(f"{self.name}: xi must be >= 0, got {self.xi:g}")

    @property
    def distortion(self):
        return self.k1, self.k2, self.p1, self.p2

    def _project(self, d):
        den = d[:, 2] + self.xi  # |d| = 1
        with np.errstate(divide="ignore", invalid="ignore"):
            xd, yd, *_ = radtan(*self.distortion, d[:, 0] / den, d[:, 1] / den)
        cx, cy = self.principal_point
        return np.stack([cx + self.fx * xd, cy + self.fy * yd], 1), den > 0

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        x, y, ok = undistort(ops, self.distortion, (u - cx) / self.fx, (v - cy) / self.fy)
        r2 = x * x + y * y
        disc = 1.0 + (1.0 - self.xi * self.xi) * r2
        k = (self.xi + ops.sqrt(ops.maximum(disc, 0.0))) / (r2 + 1.0)
        return k * x, k * y, k - self.xi, ok & (disc >= 0)


def omnidir_of(lens: LensModel):
    """The member equal to ``lens``: itself, or a unified camera (:func:`ucm_of`) with ``D = 0``."""
    if isinstance(lens, Omnidir):
        return Omnidir(lens.image_size, lens.principal_point, lens.fov_deg, lens.params)
    u = ucm_of(lens)
    return None if u is None else Omnidir(lens.image_size, lens.principal_point, lens.fov_deg, u.params)


def as_zoo(m: Omnidir) -> LensModel:
    """The unified camera where ``D = 0`` (a zoo model), else ``m``."""
    if m.distortion == (0.0, 0.0, 0.0, 0.0):
        return UnifiedCamera(m.image_size, m.principal_point, m.fov_deg, {"fx": m.fx, "fy": m.fy, "xi": m.xi})
    return m


def read(path, fov_deg: float | None = None) -> LensModel:
    """Read ``camera_matrix``, ``distortion_coefficients``, ``xi`` (``K``/``D`` accepted):
    a :class:`~core.lens.ucm.UnifiedCamera` when ``D = 0``, else an :class:`Omnidir`.

    Without ``fov_deg`` in the file the field of view is what the image corners see
    (capped where the model stops being valid).
    """
    nodes = read_storage(path, ("camera_matrix", "K", "distortion_coefficients", "D", "xi", "image_width",
                                "image_height", "fov_deg"))
    K = np.asarray(first(nodes, path, "camera_matrix", "K"))
    D = np.asarray(first(nodes, path, "distortion_coefficients", "D")).ravel()
    xi = float(np.asarray(first(nodes, path, "xi")).ravel()[0])
    if K.shape != (3, 3) or D.size != 4:
        raise LensSpecError(f"{path}: camera_matrix must be 3x3 and distortion_coefficients have 4 values "
                            f"(k1 k2 p1 p2), got {K.shape} and {D.size}")
    if K[0, 1] != 0.0:
        raise LensSpecError(f"{path}: the camera matrix has skew {K[0, 1]:g}; only zero skew is supported")
    params = {"fx": K[0, 0], "fy": K[1, 1], "xi": xi, "k1": D[0], "k2": D[1], "p1": D[2], "p2": D[3]}
    m = imported(Omnidir, image_size_of(nodes, K), (K[0, 2], K[1, 2]), params,
                 fov_deg if fov_deg is not None else nodes.get("fov_deg"), path)
    return as_zoo(m)


def write(model: LensModel, path) -> None:
    """Write an :class:`Omnidir` member as ``camera_matrix``, ``distortion_coefficients``, ``xi``."""
    if not isinstance(model, Omnidir):
        raise LensSpecError(f"omnidir: a file holds an omnidir member, not {model.name}")
    K = np.array([[model.fx, 0.0, model.principal_point[0]], [0.0, model.fy, model.principal_point[1]],
                  [0.0, 0.0, 1.0]])
    write_storage(path, model.image_size, model.fov_deg,
                  [("camera_matrix", K), ("distortion_coefficients", np.array([list(model.distortion)])),
                   ("xi", np.array([[model.xi]]))])


TARGET = Target("omnidir", "", Omnidir, "cv2.omnidir (opencv-contrib)", omnidir_of, write, SUFFIXES,
                "omnidir.yml")
