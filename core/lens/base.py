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

A model class also declares, in one place, everything a solver needs
(in the spirit of COLMAP's ``sensor/models.h`` and basalt's ``camera/``):

* its parameters (:class:`Param`), in groups (``focal``, ``distortion``;
  the principal point is the group every model shares), each with its
  bounds and its scale in the dimensionless *vector* form the optimiser
  works on (:meth:`LensModel.to_vector` / :meth:`LensModel.from_vector`);
* :meth:`LensModel.initial` (the simplest member through an image circle,
  a fit's start) and :meth:`LensModel.preset` (a realistic member that
  fills an image, the ground truth of the suites);
* its monotonicity limit (:meth:`LensModel.monotonic_limit`; one shared
  check on one grid, :data:`MONOTONIC_SAMPLES`);
* the Jacobians of ``project`` (:meth:`LensModel.project_jacobian`: d pixel
  / d ray and d pixel / d parameters), analytic where the formula allows,
  and from them the Jacobians of ``unproject`` by implicit differentiation
  (:meth:`LensModel.unproject_jacobian`).

A class joins the zoo with :func:`core.lens.registry.register` (a class
decorator); adding a model is one module.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from core.geometry import cross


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

    @staticmethod
    def settled(new, old):
        """True when a fixed-point iteration has stopped moving (to rounding) at every element: numpy may
        leave the loop early; a traced kernel (:mod:`scenes.drjit_ops`) runs its fixed count."""
        return bool(np.all(np.abs(new - old) <= 4e-16 * (1.0 + np.abs(old))))


#: samples of the one monotonicity grid (every model's check, every range)
MONOTONIC_SAMPLES = 4097
#: the parameter groups, in vector order (the principal point is shared by every model)
GROUPS = ("focal", "distortion", "principal_point")
#: relative step of the finite-difference Jacobian fallback
FD_STEP = 1e-6

#: an inverse (a pixel radius of a field angle, or back) is a solution when it reproduces its target to this
#: (rad); a member that cannot reach the target (unchecked, past its turn) has no pixel or ray there
INVERSE_TOL = 1e-9


def monotonic_grid(lo, hi):
    """The one grid of the monotonicity checks: :data:`MONOTONIC_SAMPLES` points on ``[lo, hi]``."""
    return np.linspace(lo, hi, MONOTONIC_SAMPLES)


def increasing_reach(fn, hi, target):
    """The finite end of the bracket an inverse of ``fn`` (increasing from 0) may search on ``[0, hi]``.

    On the one grid (:func:`monotonic_grid`): the first point where ``fn``
    reaches ``target``, or the last before it stops increasing, whichever is
    first, else ``hi`` (an unchecked member's reach: its domain is unlimited,
    but an inverse needs a finite bracket on which ``fn`` increases).
    """
    r = monotonic_grid(0.0, hi)
    with np.errstate(invalid="ignore"):
        f = fn(r)
        stop = np.nonzero(~(np.diff(f) > 0) | (f[1:] >= target))[0]
    return float(r[stop[0] + 1] if len(stop) else r[-1])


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


def polar_jacobian(d, r, dr):
    """``m = r(theta) (cos phi, sin phi)`` of rays ``d (N, 3)`` and its derivative ``dm/dd (N, 2, 3)``.

    Parameters
    ----------
    d : (N, 3) array
        Unit rays.
    r, dr : (N,) arrays
        The radial function ``r(theta)`` and ``dr/dtheta`` at each ray's theta.

    Returns
    -------
    m : (N, 2) array
    J : (N, 2, 3) array
        Derivative along the sphere (the radial component is arbitrary; the
        caller projects it out).  At the axis ``phi`` is taken as 0, where
        ``r / rho -> dr/dtheta``.
    """
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    rho = np.hypot(x, y)
    pos = rho > 0
    safe = np.where(pos, rho, 1.0)
    c = np.where(pos, x / safe, 1.0)
    s = np.where(pos, y / safe, 0.0)
    r_rho = np.where(pos, r / safe, dr)  # r / rho, its limit dr/dtheta at the axis (|d| = 1)
    # grad theta = (z cos phi, z sin phi, -rho); rho * grad phi = (-sin phi, cos phi, 0)
    gt = np.stack([z * c, z * s, -rho], 1)
    gp = np.stack([-s, c, np.zeros_like(s)], 1)
    J = np.empty((len(d), 2, 3))
    J[:, 0] = (dr * c)[:, None] * gt - (r_rho * s)[:, None] * gp
    J[:, 1] = (dr * s)[:, None] * gt + (r_rho * c)[:, None] * gp
    return np.stack([r * c, r * s], 1), J


def azimuth(d):
    """``(cos phi, sin phi)`` of rays ``(N, 3)`` (``(1, 0)`` on the axis)."""
    rho = np.hypot(d[:, 0], d[:, 1])
    pos = rho > 0
    safe = np.where(pos, rho, 1.0)
    return np.stack([np.where(pos, d[:, 0] / safe, 1.0), np.where(pos, d[:, 1] / safe, 0.0)], 1)


def tangent_basis(d):
    """Two unit vectors ``(N, 3, 2)`` spanning the tangent plane of the unit sphere at ``d``."""
    a = np.where(np.abs(d[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = cross(d, a)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = cross(d, e1)
    return np.stack([e1, e2], 2)


def _as_points(a, name, dim):
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1 and arr.shape[0] == dim:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}), got {np.shape(a)}")
    return arr


@dataclass(frozen=True)
class Param:
    """One declared parameter of a model.

    Attributes
    ----------
    name : str
    group : {"focal", "distortion"}
    doc : str
    default : float, list or None
        Value when the spec omits it (None: required).
    lower, upper : float
        Bounds in the vector form (dimensionless), for the optimiser.
    r_power : int
        Vector scale: ``value = x * unit * scale**r_power`` (``scale`` is the
        image-circle radius R in pixels: 1 for a focal length, ``-i`` for a
        coefficient of ``r**i``).
    unit : float
    size : bool
        True for a list parameter (OCamCalib's ``ss``) whose length is free;
        its element ``i`` has ``r_power + i * r_step``.
    r_step : int
    """

    name: str
    group: str
    doc: str
    default: Any = None
    lower: float = -np.inf
    upper: float = np.inf
    r_power: int = 0
    unit: float = 1.0
    size: bool = False
    r_step: int = 0


def focal(name="f", doc="focal length in pixels"):
    """A focal length (px): vector ``f / R``, bounded below by 1e-3."""
    return Param(name, "focal", doc, lower=1e-3, r_power=1)


class LensModel:
    """Base class: a central camera with a known image-to-ray function.

    Subclasses declare ``name``, ``params_spec`` (a tuple of :class:`Param`),
    the model's own ``max_fov_deg``, and implement ``_unproject_xp``,
    ``_project``, :meth:`initial` and :meth:`preset`, and, where the formula
    allows, ``_project_jacobian`` (else ``project_jacobian`` falls back to
    central differences and ``analytic_jacobian`` is False).  Parameters
    live in ``self.params`` (a dict, in the declared order) and, for
    convenience, as attributes.

    ``LensModel(..., check=False)`` (or :meth:`from_vector` with
    ``check=False``) builds a member without validation: the optimiser visits
    parameters a validated lens would refuse (non-monotonic on the way);
    the formulas are the same.
    """

    name: ClassVar[str] = ""
    params_spec: ClassVar[tuple[Param, ...]] = ()
    max_fov_deg: ClassVar[float] = 360.0
    description: ClassVar[str] = ""
    #: one line on the model as a line-based baseline solver (None: not a baseline)
    baseline: ClassVar[str | None] = None
    #: False where project_jacobian falls back to finite differences (set by :meth:`__init_subclass__` from
    #: the methods the class has: the fallbacks are marked ``finite_differences``)
    analytic_jacobian: ClassVar[bool] = True

    # derived from params_spec by __init_subclass__
    param_names: ClassVar[tuple[str, ...]] = ()
    param_doc: ClassVar[dict[str, str]] = {}
    param_defaults: ClassVar[dict[str, Any]] = {}

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if "params_spec" in cls.__dict__:
            spec = cls.params_spec
            cls.param_names = tuple(p.name for p in spec)
            cls.param_doc = {p.name: p.doc for p in spec}
            cls.param_defaults = {p.name: p.default for p in spec if p.default is not None}
        if "analytic_jacobian" not in cls.__dict__:
            pj = cls._project_jacobian
            cls.analytic_jacobian = not (getattr(pj, "finite_differences", False) or (
                getattr(pj, "uses_dg_dparams", False) and len(cls.params_spec) > 1
                and getattr(cls.dg_dparams, "finite_differences", False)))

    def __init__(self, image_size, principal_point=None, fov_deg=185.0, params=None, *, check=True, **kw):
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
        if check and not (math.isfinite(cx) and math.isfinite(cy)):
            raise LensSpecError(f"{self.name}: principal_point must be finite")
        self.principal_point = (cx, cy)
        try:
            fov = float(fov_deg)
        except (TypeError, ValueError):
            raise LensSpecError(f"{self.name}: fov_deg must be a number, got {fov_deg!r}")
        if check and not (0.0 < fov <= self.max_fov_deg):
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
        if check:
            self.params = {k: self._coerce(k, params[k]) for k in self.param_names}
        else:
            self.params = {k: ([float(x) for x in params[k]] if isinstance(params[k], (list, tuple, np.ndarray))
                               else float(params[k])) for k in self.param_names}
        for k, v in self.params.items():
            setattr(self, k, v)
        self.checked = bool(check)
        if check:
            self._validate()
            self._check_monotonic()
        self._derive()

    # -- parameters --------------------------------------------------------
    def _coerce(self, key, value):
        spec = next(p for p in self.params_spec if p.name == key)
        if spec.size:
            try:
                vals = [float(x) for x in value]
            except (TypeError, ValueError):
                raise LensSpecError(f"{self.name}: {key} must be a list of numbers, got {value!r}")
            if len(vals) < 2 or not all(math.isfinite(x) for x in vals):
                raise LensSpecError(f"{self.name}: {key} needs at least two finite coefficients")
            return vals
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise LensSpecError(f"{self.name}: parameter {key} must be a number, got {value!r}")
        if not math.isfinite(v):
            raise LensSpecError(f"{self.name}: parameter {key} must be finite, got {v}")
        return v

    def _validate(self):
        """Check the parameter ranges; raise LensSpecError.  Subclasses extend."""
        for p in self.params_spec:
            if p.group == "focal" and self.params[p.name] <= 0:
                raise LensSpecError(
                    f"{self.name}: focal length {p.name} must be positive, got {self.params[p.name]:g}")

    def _derive(self):
        """Set derived quantities (domain limits) after the parameters; ``self.checked`` says
        whether the lens was validated (an unchecked lens has an unlimited domain)."""

    @classmethod
    def groups(cls) -> dict[str, tuple[str, ...]]:
        """Parameter names by group (``focal``, ``distortion``, ``principal_point``)."""
        out = {g: tuple(p.name for p in cls.params_spec if p.group == g) for g in GROUPS[:2]}
        out["principal_point"] = ("cx", "cy")
        return out

    def with_params(self, **changes) -> "LensModel":
        """A copy with some parameters (or image_size/principal_point/fov_deg) changed."""
        d = self.to_dict()
        for k in ("image_size", "principal_point", "fov_deg"):
            if k in changes:
                d[k] = changes.pop(k)
        d["params"].update(changes)
        return type(self).from_dict(d)

    # -- the vector form (the optimiser's) ----------------------------------
    @classmethod
    def vector_layout(cls, n=None):
        """``[(param name, list index or None, Param, r_power)]`` of a vector of length ``n``.

        ``n`` is needed only where a list parameter has a free length (it
        takes what the scalar parameters leave).
        """
        scalars = sum(1 for p in cls.params_spec if not p.size)
        out = []
        for p in cls.params_spec:
            if p.size:
                if n is None:
                    raise ValueError(f"{cls.name}: the vector length is needed ({p.name} has a free length)")
                out += [(p.name, i, p, p.r_power + i * p.r_step) for i in range(n - scalars)]
            else:
                out.append((p.name, None, p, p.r_power))
        return out

    def vector_names(self) -> list[str]:
        """Names of the vector's entries (``ss[2]`` for list elements), in order."""
        return [k if i is None else f"{k}[{i}]" for k, i, _, _ in self._layout()]

    def _layout(self):
        n = sum(len(self.params[p.name]) if p.size else 1 for p in self.params_spec)
        return self.vector_layout(n)

    def vector_scales(self, scale) -> np.ndarray:
        """``d value / d x`` of each vector entry: ``unit * scale**r_power``."""
        return np.array([p.unit * float(scale) ** rp for _, _, p, rp in self._layout()])

    @classmethod
    def vector_bounds(cls, n=None):
        """``(lower, upper)`` arrays of the vector form (dimensionless)."""
        lay = cls.vector_layout(n)
        return np.array([p.lower for *_, p, _ in lay], float), np.array([p.upper for *_, p, _ in lay], float)

    def to_vector(self, scale) -> np.ndarray:
        """The parameters (focal, distortion) as the dimensionless vector: ``value / (unit * scale**r_power)``."""
        vals = [self.params[k] if i is None else self.params[k][i] for k, i, _, _ in self._layout()]
        return np.array([v / (p.unit * float(scale) ** rp) for v, (_, _, p, rp) in zip(vals, self._layout())])

    @classmethod
    def params_from_vector(cls, x, scale) -> dict:
        """Model parameters (model units) of a vector."""
        x = np.asarray(x, float)
        lay = cls.vector_layout(len(x))
        out: dict[str, Any] = {}
        for xi, (k, i, p, rp) in zip(x, lay):
            v = float(xi * (p.unit * float(scale) ** rp))
            if i is None:
                out[k] = v
            else:
                out.setdefault(k, []).append(v)
        return out

    @classmethod
    def from_vector(cls, x, image_size, principal_point, scale, fov_deg=None, check=False) -> "LensModel":
        """The member of a vector (see :meth:`to_vector`).

        ``check=False`` (the optimiser's): no validation, the domain
        unlimited; ``check=True``: the validated lens with ``fov_deg``.
        """
        fov = cls.max_fov_deg if fov_deg is None else fov_deg
        return cls(image_size, principal_point, fov, cls.params_from_vector(x, scale), check=check)

    # -- initialiser and preset ----------------------------------------------
    @classmethod
    def initial(cls, image_size, circle, theta) -> "LensModel":  # pragma: no cover - abstract
        """The simplest member whose image circle ``(cx, cy, R)`` sees the field angle ``theta`` (rad).

        A fit's start (unchecked; equidistant-like where the family allows).
        """
        raise NotImplementedError

    @classmethod
    def preset(cls, image_size, fov_deg, principal_point=None, R=None) -> "LensModel":  # pragma: no cover
        """A realistic member whose ``fov/2`` cone has image radius ``R`` (the suites' ground truth)."""
        raise NotImplementedError

    # -- monotonicity -------------------------------------------------------
    def _radial_profile(self, theta_hi):
        """``(theta, r, ok)``, each ``(K, n)``: field angle and image radius along ``K`` paths
        from the centre outwards, sampled on the one grid up to ``theta_hi``.

        The default samples theta (:func:`monotonic_grid`) along eight
        azimuths through ``_project``; models given as theta(r) sample r.
        """
        th = monotonic_grid(0.0, theta_hi)
        phi = np.linspace(0, 2 * np.pi, 8, endpoint=False)
        st = np.sin(th)[None, :]
        d = np.stack([st * np.cos(phi)[:, None], st * np.sin(phi)[:, None], np.broadcast_to(np.cos(th), st.shape
                                                                                            ).repeat(8, 0)], 2)
        with np.errstate(invalid="ignore", divide="ignore"):
            px, ok = self._project(d.reshape(-1, 3))
        cx, cy = self.principal_point
        r = np.hypot(px[:, 0] - cx, px[:, 1] - cy).reshape(8, -1)
        return np.broadcast_to(th, r.shape), r, ok.reshape(8, -1)

    def monotonic_limit(self, theta_hi=None) -> float:
        """The field angle (rad) up to which the image radius grows strictly with theta.

        Searched on the one grid up to ``theta_hi`` (default ``fov/2``); the
        result is ``theta_hi`` where it holds all the way, else the last
        angle before it fails (turns, leaves the domain, or never reaches).
        """
        theta_hi = self.theta_max if theta_hi is None else float(theta_hi)
        th, r, ok = self._radial_profile(theta_hi)
        with np.errstate(invalid="ignore"):
            good = ok[:, 1:] & ok[:, :1] & np.isfinite(r[:, 1:]) & np.isfinite(th[:, 1:]) \
                & (np.diff(r, axis=1) > 0) & (np.diff(th, axis=1) > 0)
        lim = theta_hi
        for k in range(len(th)):  # K <= 8 paths
            bad = np.nonzero(~good[k])[0]
            if len(bad):
                lim = min(lim, float(th[k, bad[0]]))
            elif np.max(th[k]) < theta_hi * (1 - 1e-12):
                lim = min(lim, float(th[k, -1]))
        return lim

    def _check_monotonic(self):
        """The one monotonicity check: LensSpecError unless :meth:`monotonic_limit` reaches fov/2."""
        lim = self.monotonic_limit()
        if lim < self.theta_max:
            raise LensSpecError(
                f"{self.name}: projection is not monotonic in theta inside the requested field of view "
                f"(fails near theta = {math.degrees(lim):.2f} deg of {self.fov_deg / 2:g})")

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
        d, inside = self._unit_inside(rays)
        px = np.full((d.shape[0], 2), np.nan)
        if np.any(inside):
            p, ok = self._project(d[inside])
            sub = np.zeros(d.shape[0], bool)
            sub[inside] = ok
            px[inside] = np.where(ok[:, None], p, np.nan)
            inside = sub
        return px, inside & np.all(np.isfinite(px), axis=1)

    def _unit_inside(self, rays):
        d = _as_points(rays, "rays", 3)
        n = np.linalg.norm(d, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            d = d / n
        theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
        return d, np.isfinite(theta) & (theta <= self.theta_max * (1 + 1e-12))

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

    def rays(self, u, v):
        """Unit rays of pixels ``(u, v)`` by the formula alone, and its domain mask (the optimiser's).

        No field-of-view test; non-finite components are 0 (so a residual
        stays finite), and the rays outside the domain are returned as the
        formula gives them, with ``ok`` False.
        """
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            x, y, z, ok = self._unproject_xp(NumpyOps, u, v)
            d = np.stack([x, y, z], 1)
            d = d / np.linalg.norm(d, axis=1, keepdims=True)
        ok = np.asarray(ok, bool) & np.all(np.isfinite(d), axis=1)
        return np.where(np.isfinite(d), d, 0.0), ok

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

    # -- Jacobians ------------------------------------------------------------
    def _ray_jacobian(self, u, v):
        """``(d ray / d params (M, 3, P), d ray / d principal point (M, 3, 2))`` of :meth:`rays` at pixels
        ``(u, v)``, where the unprojection is a closed formula; None where it is not (the fit then
        differentiates the projection implicitly, :func:`solvers.jacobian.ray_tangents`).  Params as
        :meth:`_project_jacobian`'s."""
        return None

    def _project_jacobian(self, d):
        """Unit rays (M, 3) inside the FOV -> ``(pixels, d px/d ray (M, 2, 3), d px/d params (M, 2, P))``.

        Params are the vector entries in model units (:meth:`vector_names`),
        without the principal point.  The ray derivative may carry any
        radial component (it is projected out).  This fallback is central
        differences; models override it with their analytic form.
        """
        px, _ = self._project(d)
        Jd = np.empty((len(d), 2, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = FD_STEP
            a, _ = self._project(_normalise(d + e))
            b, _ = self._project(_normalise(d - e))
            Jd[:, :, j] = (a - b) / (2 * FD_STEP)
        x = self.to_vector(1.0)
        Jp = np.empty((len(d), 2, len(x)))
        for j in range(len(x)):
            h = FD_STEP * max(abs(x[j]), 1e-3)
            xa, xb = x.copy(), x.copy()
            xa[j] += h
            xb[j] -= h
            a, _ = self.from_vector(xa, self.image_size, self.principal_point, 1.0)._project(d)
            b, _ = self.from_vector(xb, self.image_size, self.principal_point, 1.0)._project(d)
            Jp[:, :, j] = (a - b) / (2 * h)
        return px, Jd, Jp

    _project_jacobian.finite_differences = True

    def project_jacobian(self, rays):
        """Pixels of rays and their derivatives.

        Parameters
        ----------
        rays : (N, 3) array
            Any length (the derivative is with respect to the ray as given).

        Returns
        -------
        px : (N, 2) array
            As :meth:`project` (NaN where invalid).
        J_ray : (N, 2, 3) array
            d pixel / d ray (zero along the ray itself).
        J_params : (N, 2, P + 2) array
            d pixel / d parameters: the vector entries in model units
            (:meth:`vector_names`), then ``cx, cy``.
        valid : (N,) bool array
        """
        raw = _as_points(rays, "rays", 3)
        d, inside = self._unit_inside(raw)
        px, valid = self.project(raw)
        P = len(self._layout())
        Jr = np.full((len(d), 2, 3), np.nan)
        Jp = np.full((len(d), 2, P + 2), np.nan)
        if np.any(valid):
            du = d[valid]
            with np.errstate(invalid="ignore", divide="ignore"):
                _, Jd, Jq = self._project_jacobian(du)
            n = np.linalg.norm(raw[valid], axis=1)
            proj = (np.eye(3)[None] - du[:, :, None] * du[:, None, :]) / n[:, None, None]
            Jr[valid] = Jd @ proj
            Jp[valid, :, :P] = Jq
            Jp[valid, :, P:] = np.eye(2)[None]
        return px, Jr, Jp, valid

    def unproject_jacobian(self, pixels):
        """Rays of pixels and their derivatives, by implicit differentiation of ``project``.

        ``project(unproject(p; q); q) = p`` gives ``J_ray dray = dp - J_q dq``,
        solved in the tangent plane of the sphere at the ray.

        Returns
        -------
        rays : (N, 3) array
        dray_dparams : (N, 3, P + 2) array
            Columns as ``J_params`` of :meth:`project_jacobian`.
        dray_dpixel : (N, 3, 2) array
        valid : (N,) bool array
        """
        d, ok = self.unproject(pixels)
        P = len(self._layout())
        dq = np.full((len(d), 3, P + 2), np.nan)
        dp = np.full((len(d), 3, 2), np.nan)
        if np.any(ok):
            _, Jr, Jq, v = self.project_jacobian(d[ok])
            B = tangent_basis(d[ok])
            Ainv = np.linalg.inv(Jr @ B)
            dp[ok] = B @ Ainv
            dq[ok] = -(B @ Ainv) @ Jq
        return d, dq, dp, ok

    def pixels_per_radian(self) -> float:
        """Pixels per radian at the principal point: the mean of the x and y scales of d pixel / d ray
        on the axis (the one definition)."""
        _, J, _, _ = self.project_jacobian(np.array([[0.0, 0.0, 1.0]]))
        return float(0.5 * (abs(J[0, 0, 0]) + abs(J[0, 1, 1])))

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


def _normalise(d):
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def fill_radius(image_size, fill=0.96) -> float:
    """Radius (px) of an image circle that fills ``fill`` of the shorter image side (the presets')."""
    return fill * min(image_size) / 2.0


class RadialLens(LensModel):
    """A radially symmetric model ``r = f g(theta)`` (pixels) with one focal length ``f``.

    Subclasses define :meth:`g` and :meth:`dg` (numpy) and :meth:`theta_of_r`
    (any ops), and :meth:`dg_dparams` if they add parameters after ``f``
    (``params_spec`` must start with the focal length); the 2-D formulas,
    the initialiser, the preset and the Jacobians are shared here.
    """

    params_spec = (focal(),)

    def g(self, theta):  # pragma: no cover - abstract
        """``r / f`` at field angle theta."""
        raise NotImplementedError

    def dg(self, theta):  # pragma: no cover - abstract
        """``d g / d theta``."""
        raise NotImplementedError

    def r_of_theta(self, theta):
        return self.f * self.g(theta)

    def theta_of_r(self, ops, r):  # pragma: no cover - abstract
        raise NotImplementedError

    @classmethod
    def _g_at(cls, theta):
        """``g(theta)`` of the class (for the initialiser and the preset)."""
        return float(cls((1, 1), None, cls.max_fov_deg, {"f": 1.0}, check=False).g(theta))

    @classmethod
    def initial(cls, image_size, circle, theta):
        cx, cy, R = circle
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"f": R / cls._g_at(theta)}, check=False)

    @classmethod
    def preset(cls, image_size, fov_deg, principal_point=None, R=None):
        R = fill_radius(image_size) if R is None else R
        return cls(image_size, principal_point, fov_deg, {"f": R / cls._g_at(math.radians(fov_deg) / 2)})

    def _project(self, d):
        rho = np.hypot(d[:, 0], d[:, 1])
        theta = np.arctan2(rho, d[:, 2])
        r = self.r_of_theta(theta)
        safe = np.where(rho > 0, rho, 1.0)
        cx, cy = self.principal_point
        u = cx + r * d[:, 0] / safe
        v = cy + r * d[:, 1] / safe
        return np.stack([u, v], 1), np.isfinite(r)

    def dg_dparams(self, theta):
        """``d g / d p`` ``(N, P - 1)`` for the vector entries after ``f`` (none for the classical four).

        This default is central differences; a subclass with more
        parameters overrides it with the analytic form.
        """
        x = self.to_vector(1.0)
        out = np.empty((len(theta), len(x) - 1))
        for j in range(1, len(x)):
            h = FD_STEP * max(abs(x[j]), 1e-3)
            xa, xb = x.copy(), x.copy()
            xa[j] += h
            xb[j] -= h
            ga = self.from_vector(xa, self.image_size, self.principal_point, 1.0).g(theta)
            gb = self.from_vector(xb, self.image_size, self.principal_point, 1.0).g(theta)
            out[:, j - 1] = (ga - gb) / (2 * h)
        return out

    dg_dparams.finite_differences = True

    def _project_jacobian(self, d):
        theta = np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])
        g = self.g(theta)
        m, J = polar_jacobian(d, self.f * g, self.f * self.dg(theta))
        px = m + np.array(self.principal_point)
        unit = azimuth(d)
        Jp = np.empty((len(d), 2, len(self.params_spec)))
        Jp[:, :, 0] = unit * g[:, None]  # d r / d f = g
        if Jp.shape[2] > 1:
            Jp[:, :, 1:] = unit[:, :, None] * (self.f * self.dg_dparams(theta))[:, None, :]
        return px, J, Jp

    _project_jacobian.uses_dg_dparams = True

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        xb = u - cx
        yb = v - cy
        r = ops.sqrt(xb * xb + yb * yb)
        theta, ok = self.theta_of_r(ops, r)
        s = ops.sin(theta) / ops.maximum(r, 1e-30)
        return s * xb, s * yb, ops.cos(theta), ok
