"""Output views: the geometry of a corrected (or reference) image.

A view maps each output pixel to a ray in the **fisheye camera frame** (x
right, y down, z forward).  The correction samples the fisheye image at
``lens.project(view.rays_at(u, v))``; the renderer renders the same rays
directly as the ground truth of that view.  One definition serves both, so
correction and reference agree pixel for pixel.

Pixel convention: OpenCV, integer = pixel centre; the view centre is at
``((w - 1) / 2, (h - 1) / 2)``.

Orientation: ``R = Ry(yaw) @ Rx(pitch) @ Rz(roll)``
(:func:`core.geometry.euler_rotation` of ``"yxz"``) maps view-frame rays to the
camera frame.  Positive yaw turns the view to the right (+x), positive pitch
turns it up (-y), roll turns about the view's own axis.

Views (``VIEWS``):

* ``perspective`` — pinhole, horizontal ``fov_deg`` (< 180), square pixels.
* ``equirect`` — the paper's "rectangular" image: longitude ``lambda``
  across (about the view's y axis), latitude ``beta`` down, both linear in
  pixels; ``fov_deg`` x ``vfov_deg`` (defaults 185 x 185 covers the 185 deg
  disc).  Ray ``(cos b sin l, sin b, cos b cos l)``.
* ``cylindrical`` — longitude linear across, ``tan(beta)`` linear down
  (``vfov_deg`` < 180).
* ``cubemap`` — one 90 deg face of a cube (``face`` in front, right, back,
  left, up, down), a perspective view with a fixed orientation.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from core.errors import UsageError
from core.geometry import euler_rotation
from core.lens.base import NumpyOps


@dataclass(frozen=True)
class View:
    """Base class; subclasses implement :meth:`local_rays_xp` (view frame) and its inverse."""

    width: int
    height: int
    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0

    kind = ""

    def __post_init__(self):
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise UsageError(f"{self.kind} view: size must be positive, got {self.width}x{self.height}")

    @property
    def size(self):
        return (int(self.width), int(self.height))

    @property
    def R(self) -> np.ndarray:
        """View frame -> camera frame, ``euler_rotation("yxz", (yaw, pitch, roll))``."""
        return euler_rotation("yxz", (self.yaw, self.pitch, self.roll))

    @property
    def centre(self):
        return ((self.width - 1) / 2.0, (self.height - 1) / 2.0)

    def rays_at(self, u, v):
        """Unit rays ``(..., 3)`` in the camera frame for output pixel coords ``u, v``,
        and a validity mask (False where the view has no ray)."""
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        x, y, z = self.local_rays_xp(NumpyOps, u, v)
        d = np.stack(np.broadcast_arrays(x, y, z), -1)
        d = d @ self.R.T
        return d, np.ones(u.shape, bool)

    def local_rays_xp(self, ops, u, v):  # pragma: no cover - abstract
        """View-frame unit ray components ``(x, y, z)`` of output pixels ``u, v``.

        Written with arithmetic and ``ops`` only (:class:`core.lens.NumpyOps`
        or the Dr.Jit namespace), so the renderer's reference sensors evaluate
        this same formula.
        """
        raise NotImplementedError

    def project(self, d_cam):
        """Output pixels ``(N, 2)`` and ``valid (N,)`` of camera-frame directions:
        the inverse of :meth:`rays_at`."""
        d = np.asarray(d_cam, dtype=np.float64).reshape(-1, 3) @ self.R   # camera -> view frame
        with np.errstate(invalid="ignore", divide="ignore"):
            px, ok = self._local_project(d)
        ok = ok & np.all(np.isfinite(px), axis=1)
        return np.where(ok[:, None], px, np.nan), ok

    def _local_project(self, d):  # pragma: no cover - abstract
        raise NotImplementedError

    def rays(self):
        """Rays of every output pixel centre, ``(h, w, 3)``, and ``ok (h, w)``."""
        u, v = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        return self.rays_at(u, v)

    def to_dict(self) -> dict:
        return {"kind": self.kind, **asdict(self)}

    def resized(self, width: int, height: int) -> "View":
        """The same view (same angular extent) at another size."""
        d = asdict(self)
        d.update(width=int(width), height=int(height))
        return type(self)(**d)


@dataclass(frozen=True)
class PerspectiveView(View):
    fov_deg: float = 90.0
    kind = "perspective"

    def __post_init__(self):
        super().__post_init__()
        if not (0.0 < self.fov_deg < 180.0):
            raise UsageError(f"perspective view: fov must be in (0, 180) deg, got {self.fov_deg:g}")

    @property
    def focal(self) -> float:
        """Focal length in output pixels (horizontal FOV across the full width)."""
        return (self.width / 2.0) / math.tan(math.radians(self.fov_deg) / 2.0)

    @property
    def K(self) -> np.ndarray:
        cx, cy = self.centre
        return np.array([[self.focal, 0, cx], [0, self.focal, cy], [0, 0, 1.0]])

    @property
    def vfov_deg(self) -> float:
        return 2 * math.degrees(math.atan((self.height / 2.0) / self.focal))

    def local_rays_xp(self, ops, u, v):
        cx, cy = self.centre
        f = self.focal
        x, y = (u - cx) / f, (v - cy) / f
        n = ops.sqrt(x * x + y * y + 1.0)
        return x / n, y / n, 1.0 / n

    def _local_project(self, d):
        ok = d[:, 2] > 1e-12
        cx, cy = self.centre
        return np.stack([cx + self.focal * d[:, 0] / d[:, 2], cy + self.focal * d[:, 1] / d[:, 2]], 1), ok


@dataclass(frozen=True)
class EquirectView(View):
    fov_deg: float = 185.0     # longitude span
    vfov_deg: float = 185.0    # latitude span (values > 180 wrap over the poles)
    kind = "equirect"

    def __post_init__(self):
        super().__post_init__()
        if not (0.0 < self.fov_deg <= 360.0 and 0.0 < self.vfov_deg <= 360.0):
            raise UsageError(f"equirect view: spans must be in (0, 360] deg, got {self.fov_deg:g} x {self.vfov_deg:g}")

    def angles(self, u, v):
        lam = math.radians(self.fov_deg) * ((u + 0.5) * (1.0 / self.width) - 0.5)
        beta = math.radians(self.vfov_deg) * ((v + 0.5) * (1.0 / self.height) - 0.5)
        return lam, beta

    def local_rays_xp(self, ops, u, v):
        lam, beta = self.angles(u, v)
        cb = ops.cos(beta)
        return cb * ops.sin(lam), ops.sin(beta), cb * ops.cos(lam)

    def _local_project(self, d):
        lam = np.arctan2(d[:, 0], d[:, 2])
        beta = np.arctan2(d[:, 1], np.hypot(d[:, 0], d[:, 2]))
        u = (lam / math.radians(self.fov_deg) + 0.5) * self.width - 0.5
        v = (beta / math.radians(self.vfov_deg) + 0.5) * self.height - 0.5
        return np.stack([u, v], 1), np.hypot(d[:, 0], d[:, 2]) > 1e-12


@dataclass(frozen=True)
class CylindricalView(View):
    fov_deg: float = 185.0     # longitude span
    vfov_deg: float = 120.0    # latitude span, < 180
    kind = "cylindrical"

    def __post_init__(self):
        super().__post_init__()
        if not (0.0 < self.fov_deg <= 360.0 and 0.0 < self.vfov_deg < 180.0):
            raise UsageError(f"cylindrical view: need fov in (0, 360] and vfov in (0, 180) deg, "
                             f"got {self.fov_deg:g} x {self.vfov_deg:g}")

    def local_rays_xp(self, ops, u, v):
        lam = math.radians(self.fov_deg) * ((u + 0.5) * (1.0 / self.width) - 0.5)
        y = 2.0 * math.tan(math.radians(self.vfov_deg) / 2.0) * ((v + 0.5) * (1.0 / self.height) - 0.5)
        x, z = ops.sin(lam), ops.cos(lam)
        n = ops.sqrt(x * x + y * y + z * z)
        return x / n, y / n, z / n

    def _local_project(self, d):
        lam = np.arctan2(d[:, 0], d[:, 2])
        rho = np.hypot(d[:, 0], d[:, 2])
        u = (lam / math.radians(self.fov_deg) + 0.5) * self.width - 0.5
        v = (d[:, 1] / rho / (2 * math.tan(math.radians(self.vfov_deg) / 2)) + 0.5) * self.height - 0.5
        return np.stack([u, v], 1), rho > 1e-12


CUBE_FACES = {  # (yaw, pitch) of each face's axis
    "front": (0.0, 0.0), "right": (90.0, 0.0), "back": (180.0, 0.0),
    "left": (-90.0, 0.0), "up": (0.0, 90.0), "down": (0.0, -90.0),
}


def cubemap_face(face: str, size: int, yaw: float = 0.0, pitch: float = 0.0) -> PerspectiveView:
    """One 90 deg face of a cube map (square, ``size`` px), as a perspective view.

    ``yaw``/``pitch`` turn the whole cube.  Faces: front, right, back, left,
    up, down.
    """
    if face not in CUBE_FACES:
        raise UsageError(f"unknown cube face {face!r}; valid: {', '.join(CUBE_FACES)}")
    fy, fp = CUBE_FACES[face]
    R = euler_rotation("yxz", (yaw, pitch, 0.0)) @ euler_rotation("yxz", (fy, fp, 0.0))
    y, p, r = _ypr_from_R(R)
    return PerspectiveView(size, size, y, p, r, fov_deg=90.0)


def _ypr_from_R(R):
    """Inverse of :attr:`View.R` (yaw, pitch, roll in degrees)."""
    # R = Ry Rx Rz; column 2 = Ry Rx e_z = (cos p sin y, -sin p, cos p cos y)
    p = math.asin(max(-1.0, min(1.0, -R[1, 2])))
    if abs(math.cos(p)) > 1e-9:
        y = math.atan2(R[0, 2], R[2, 2])
        r = math.atan2(R[1, 0], R[1, 1])
    else:  # gimbal lock (p = +-90 deg): column 0 = (cos(y -+ r), 0, -sin(y -+ r)); fold roll into yaw
        y = math.atan2(-R[2, 0], R[0, 0])
        r = 0.0
    return math.degrees(y), math.degrees(p), math.degrees(r)


VIEWS = {"perspective": PerspectiveView, "equirect": EquirectView, "cylindrical": CylindricalView}


def view_from_dict(d: dict) -> View:
    d = dict(d)
    kind = d.pop("kind", None)
    if kind not in VIEWS:
        raise UsageError(f"unknown view {kind!r}; valid: {', '.join(VIEWS)}, cubemap")
    try:
        return VIEWS[kind](**d)
    except TypeError as e:
        raise UsageError(f"{kind} view: {e}") from None


__all__ = ["View", "PerspectiveView", "EquirectView", "CylindricalView", "cubemap_face",
           "VIEWS", "view_from_dict", "CUBE_FACES"]
