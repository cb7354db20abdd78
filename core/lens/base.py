"""The lens-model interface shared by every model of the zoo.

Conventions (everywhere in the project):

* pixels: OpenCV coordinates, ``(u, v)`` = (x right, y down), integer values
  at pixel *centres*; the image spans ``[-0.5, w - 0.5] x [-0.5, h - 0.5]``.
* camera frame: x right, y down, z forward (the optical axis).
* ``theta`` is the angle of a ray from +z, ``phi`` its azimuth
  ``atan2(y, x)``; ``fov_deg`` is the full field of view, so the model is
  defined for ``theta <= radians(fov_deg) / 2``.

Every model implements one formula for each direction.  The image-to-ray
formula, :meth:`LensModel._unproject_xp`, is written against a tiny array
namespace (:class:`NumpyOps` here, a Dr.Jit one in the renderer), so the
Mitsuba sensor evaluates exactly the same definition as the solvers and the
correction code.
"""
from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np


class LensSpecError(ValueError):
    """An invalid lens specification (the message is one line)."""


class NumpyOps:
    """Array namespace used by :meth:`LensModel._unproject_xp` for numpy."""

    sqrt = staticmethod(np.sqrt)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)
    atan2 = staticmethod(np.arctan2)
    abs = staticmethod(np.abs)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)

    @staticmethod
    def asin(x):
        return np.arcsin(np.clip(x, -1.0, 1.0))

    @staticmethod
    def select(cond, a, b):
        return np.where(cond, a, b)


def horner(coeffs, x):
    """Evaluate ``sum(coeffs[i] * x**i)`` with Horner's scheme (any array type)."""
    acc = 0.0 * x + coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = acc * x + c
    return acc


def poly_derivative(coeffs):
    """Coefficients of the derivative of ``sum(c_i x**i)``."""
    return [i * c for i, c in enumerate(coeffs)][1:] or [0.0]


def invert_monotonic(fn, target, lo, hi, *, dfn=None, iters=100, tol=0.0):
    """Solve ``fn(x) = target`` for x in ``[lo, hi]`` where fn increases.

    Vectorised safeguarded Newton (bisection whenever Newton leaves the
    bracket); converges to float64 precision.  ``lo``/``hi`` broadcast
    against ``target``.
    """
    target = np.asarray(target, dtype=np.float64)
    lo = np.broadcast_to(np.asarray(lo, dtype=np.float64), target.shape).copy()
    hi = np.broadcast_to(np.asarray(hi, dtype=np.float64), target.shape).copy()
    x = 0.5 * (lo + hi)
    for _ in range(iters):
        fx = fn(x) - target
        lo = np.where(fx < 0, x, lo)
        hi = np.where(fx > 0, x, hi)
        if dfn is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                xn = x - fx / dfn(x)
            bad = ~np.isfinite(xn) | (xn <= lo) | (xn >= hi)
            xn = np.where(bad, 0.5 * (lo + hi), xn)
        else:
            xn = 0.5 * (lo + hi)
        done = np.all((np.abs(xn - x) <= tol + 4e-16 * np.abs(x)) | (hi - lo <= 4e-16 * np.abs(hi)))
        x = xn
        if done:
            break
    return x


def _as_points(a, name, dim):
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1 and arr.shape[0] == dim:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}), got {np.shape(a)}")
    return arr


class LensModel:
    """Base class: a central camera with a known image-to-ray function.

    Subclasses declare ``name``, ``param_names`` (and ``param_doc``), the
    model's own ``max_fov_deg``, and implement ``_unproject_xp`` and
    ``_project``.  Parameters live in ``self.params`` (a dict, in the
    declared order) and, for convenience, as attributes.
    """

    name: ClassVar[str] = ""
    param_names: ClassVar[tuple[str, ...]] = ()
    param_doc: ClassVar[dict[str, str]] = {}
    #: parameters that may be omitted, with their default
    param_defaults: ClassVar[dict[str, Any]] = {}
    max_fov_deg: ClassVar[float] = 360.0
    #: True when ``fx``/``fy`` exist (elliptic); radial models use one ``f``
    description: ClassVar[str] = ""

    def __init__(self, image_size, principal_point=None, fov_deg=185.0, params=None, **kw):
        params = dict(params or {})
        params.update(kw)
        try:
            w, h = (int(v) for v in image_size)
        except (TypeError, ValueError):
            raise LensSpecError(f"{self.name}: image_size must be [width, height], got {image_size!r}")
        if w <= 0 or h <= 0:
            raise LensSpecError(f"{self.name}: image_size must be positive, got {[w, h]}")
        self.image_size = (w, h)
        if principal_point is None:
            principal_point = ((w - 1) / 2.0, (h - 1) / 2.0)
        try:
            cx, cy = (float(v) for v in principal_point)
        except (TypeError, ValueError):
            raise LensSpecError(f"{self.name}: principal_point must be [cx, cy], got {principal_point!r}")
        if not (math.isfinite(cx) and math.isfinite(cy)):
            raise LensSpecError(f"{self.name}: principal_point must be finite")
        self.principal_point = (cx, cy)
        try:
            fov = float(fov_deg)
        except (TypeError, ValueError):
            raise LensSpecError(f"{self.name}: fov_deg must be a number, got {fov_deg!r}")
        if not (0.0 < fov <= self.max_fov_deg):
            raise LensSpecError(
                f"{self.name}: fov_deg must be in (0, {self.max_fov_deg:g}], got {fov:g}")
        self.fov_deg = fov
        unknown = [k for k in params if k not in self.param_names]
        if unknown:
            raise LensSpecError(
                f"{self.name}: unknown parameter(s) {', '.join(sorted(unknown))}; "
                f"expected {', '.join(self.param_names)}")
        for k, v in self.param_defaults.items():
            params.setdefault(k, v)
        missing = [k for k in self.param_names if k not in params]
        if missing:
            raise LensSpecError(
                f"{self.name}: missing parameter(s) {', '.join(missing)}; "
                f"expected {', '.join(self.param_names)}")
        self.params = {k: self._coerce(k, params[k]) for k in self.param_names}
        for k, v in self.params.items():
            setattr(self, k, v)
        self._validate()

    # -- parameters --------------------------------------------------------
    def _coerce(self, key, value):
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise LensSpecError(f"{self.name}: parameter {key} must be a number, got {value!r}")
        if not math.isfinite(v):
            raise LensSpecError(f"{self.name}: parameter {key} must be finite, got {v}")
        return v

    def _validate(self):
        """Check the parameters; raise LensSpecError.  Subclasses extend."""
        for k in ("f", "fx", "fy"):
            if k in self.params and self.params[k] <= 0:
                raise LensSpecError(f"{self.name}: focal length {k} must be positive, got {self.params[k]:g}")

    def _check_monotonic(self, n=4097):
        """Require the image radius to grow strictly with theta up to fov/2.

        Projects rays at increasing theta along eight azimuths and checks the
        distance from the principal point; raises LensSpecError otherwise.
        """
        th = np.linspace(0.0, self.theta_max, n)
        cx, cy = self.principal_point
        for phi in np.linspace(0, 2 * np.pi, 8, endpoint=False):
            d = np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)], 1)
            px, ok = self._project(d)
            rr = np.hypot(px[:, 0] - cx, px[:, 1] - cy)
            if not np.all(ok) or not np.all(np.isfinite(rr)) or np.any(np.diff(rr) <= 0):
                bad = th[1:][np.diff(rr) <= 0] if np.all(np.isfinite(rr)) else th
                at = math.degrees(bad[0]) if len(bad) else math.degrees(self.theta_max)
                raise LensSpecError(
                    f"{self.name}: projection is not monotonic in theta inside the requested "
                    f"field of view (fails near theta = {at:.2f} deg of {self.fov_deg / 2:g})")

    def with_params(self, **changes) -> "LensModel":
        """A copy with some parameters (or image_size/principal_point/fov_deg) changed."""
        d = self.to_dict()
        for k in ("image_size", "principal_point", "fov_deg"):
            if k in changes:
                d[k] = changes.pop(k)
        d["params"].update(changes)
        return type(self).from_dict(d)

    # -- geometry ----------------------------------------------------------
    @property
    def theta_max(self) -> float:
        """Half field of view in radians."""
        return math.radians(self.fov_deg) / 2.0

    def project(self, rays):
        """Rays ``(N, 3)`` (any length) to pixels ``(N, 2)`` and ``valid (N,)``.

        ``valid`` is False for rays outside the field of view (``theta >
        fov/2``) or the model's domain; their pixels are NaN.  Pixels outside
        the image rectangle are still returned (and valid).
        """
        d = _as_points(rays, "rays", 3)
        n = np.linalg.norm(d, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            d = d / n
        theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
        inside = np.isfinite(theta) & (theta <= self.theta_max * (1 + 1e-12))
        px = np.full((d.shape[0], 2), np.nan)
        if np.any(inside):
            p, ok = self._project(d[inside])
            sub = np.zeros(d.shape[0], bool)
            sub[inside] = ok
            px[inside] = np.where(ok[:, None], p, np.nan)
            inside = sub
        return px, inside & np.all(np.isfinite(px), axis=1)

    def unproject(self, pixels):
        """Pixels ``(N, 2)`` to unit rays ``(N, 3)`` and ``valid (N,)``.

        ``valid`` is False where the pixel lies outside the field of view or
        the model's domain; those rays are NaN.
        """
        p = _as_points(pixels, "pixels", 2)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            x, y, z, ok = self._unproject_xp(NumpyOps, p[:, 0], p[:, 1])
            d = np.stack([x, y, z], axis=1)
            d = d / np.linalg.norm(d, axis=1, keepdims=True)
            theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
        ok = np.asarray(ok, bool) & np.all(np.isfinite(d), axis=1) & (theta <= self.theta_max * (1 + 1e-12))
        d[~ok] = np.nan
        return d, ok

    def _project(self, d):  # pragma: no cover - abstract
        """Unit rays (M, 3), all inside the FOV -> (pixels (M, 2), ok (M,))."""
        raise NotImplementedError

    def _unproject_xp(self, ops, u, v):  # pragma: no cover - abstract
        """Pixel arrays -> ray components ``(x, y, z, valid)`` (not necessarily unit).

        Written only with arithmetic and ``ops`` functions so that numpy and
        Dr.Jit evaluate the same formula.  ``valid`` covers the model's domain;
        the FOV limit is applied by the caller.
        """
        raise NotImplementedError

    def image_circle(self):
        """``(cx, cy, radius)`` of the image of the ``fov/2`` cone (mean radius).

        For a model that is not radially symmetric the radius is the mean
        distance of the rim from the principal point.
        """
        phi = np.linspace(0, 2 * np.pi, 360, endpoint=False)
        t = self.theta_max
        d = np.stack([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi), np.full_like(phi, np.cos(t))], 1)
        px, ok = self.project(d)
        cx, cy = self.principal_point
        return cx, cy, float(np.mean(np.hypot(px[ok, 0] - cx, px[ok, 1] - cy)))

    def pixel_grid(self):
        """All pixel centres ``(h*w, 2)`` in row-major order."""
        w, h = self.image_size
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        return np.stack([u.ravel(), v.ravel()], 1)

    # -- serialisation -----------------------------------------------------
    def to_dict(self) -> dict:
        return {
            "model": self.name,
            "image_size": list(self.image_size),
            "principal_point": list(self.principal_point),
            "fov_deg": self.fov_deg,
            "params": {k: (list(v) if isinstance(v, (list, tuple)) else v) for k, v in self.params.items()},
        }

    @classmethod
    def from_dict(cls, d: dict) -> "LensModel":
        if not isinstance(d, dict):
            raise LensSpecError(f"lens spec must be a JSON object, got {type(d).__name__}")
        if "image_size" not in d:
            raise LensSpecError(f"{cls.name}: lens spec has no image_size")
        extra = [k for k in d if k not in ("model", "image_size", "principal_point", "fov_deg", "params")]
        if extra:
            raise LensSpecError(f"{cls.name}: unknown key(s) {', '.join(extra)} in lens spec")
        params = d.get("params", {})
        if not isinstance(params, dict):
            raise LensSpecError(f"{cls.name}: params must be an object")
        return cls(d["image_size"], d.get("principal_point"), d.get("fov_deg", 185.0), params)

    def __eq__(self, other):
        return type(self) is type(other) and self.to_dict() == other.to_dict()

    def __repr__(self):
        ps = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}" for k, v in self.params.items())
        return (f"{type(self).__name__}({ps}, pp=({self.principal_point[0]:.3f}, "
                f"{self.principal_point[1]:.3f}), size={self.image_size}, fov={self.fov_deg:g})")


class RadialLens(LensModel):
    """A radially symmetric model ``r = R(theta)`` (pixels) with one focal length.

    Subclasses define :meth:`r_of_theta` (numpy) and :meth:`theta_of_r` (any
    ops); the 2-D formulas are shared here.
    """

    def r_of_theta(self, theta):  # pragma: no cover - abstract
        raise NotImplementedError

    def theta_of_r(self, ops, r):  # pragma: no cover - abstract
        raise NotImplementedError

    def _validate(self):
        super()._validate()
        self._check_monotonic()

    def _project(self, d):
        rho = np.hypot(d[:, 0], d[:, 1])
        theta = np.arctan2(rho, d[:, 2])
        r = self.r_of_theta(theta)
        safe = np.where(rho > 0, rho, 1.0)
        cx, cy = self.principal_point
        u = cx + r * d[:, 0] / safe
        v = cy + r * d[:, 1] / safe
        return np.stack([u, v], 1), np.isfinite(r)

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        xb = u - cx
        yb = v - cy
        r = ops.sqrt(xb * xb + yb * yb)
        theta, ok = self.theta_of_r(ops, r)
        s = ops.sin(theta) / ops.maximum(r, 1e-30)
        return s * xb, s * yb, ops.cos(theta), ok
