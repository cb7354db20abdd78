"""Mitsuba plugins of the harness: the ``fisheye`` and ``equirect`` sensors and
the ``linepattern`` texture.

Call :func:`register` once (it is idempotent) before loading a scene that
uses them; it also selects the Mitsuba variant (``llvm_ad_rgb`` by default,
``HARNESS_VARIANT`` overrides, e.g. ``cuda_ad_rgb`` on a GPU machine).

``fisheye`` sensor
    ``<sensor type="fisheye">`` with ``<string name="lens" value='{lens json}'/>``
    (the foundation lens schema) or ``<string name="lens_file" value="path.json"/>``,
    the usual ``to_world``, ``film`` and ``sampler``.  The film must have the
    lens's ``image_size``.  A film sample at continuous film position
    ``(x, y)`` (pixel centres at ``i + 0.5``) becomes the OpenCV pixel
    ``(u, v) = (x - 0.5, y - 0.5)`` and the ray is the zoo model's own
    :func:`scenes.drjit_ops.unproject_drjit` (no second copy of any lens
    formula).  The ray in our camera frame (x right, y down, z forward) is
    mapped to Mitsuba's local frame (+X left, +Y up, +Z forward) by
    ``diag(-1, -1, 1)``, then by ``to_world``.  Samples outside the field of
    view get zero weight and an empty ray (``maxt = 0``).  Crop windows are
    honoured (the position sample spans the crop window).

``equirect`` and ``cylindrical`` sensors
    The panoramas of :mod:`core.views` (``fov_deg``, ``vfov_deg``; the
    "rectangular" image of the paper is ``equirect``), pixel for pixel: see
    :func:`panorama_local_rays` (the same expressions as the views, evaluated
    on Dr.Jit arrays; a test checks the two agree at every pixel centre).

``linepattern`` texture
    Radiance of a planar wall as a function of the world position: a
    background, straight stripes at evenly spaced positions, checkerboards and
    sinusoidal clutter, all defined in the wall's own ``(s, t)`` coordinates
    (``p = c + s * ea + t * eb``, ``s, t`` in ``[-1, 1]``).  One JSON string
    ``spec`` (see :func:`scenes.geometry.Wall.texture_spec`).  Stripe centres
    are exact 3D straight lines.  ``lines`` stripes have a constant world
    width; ``glines`` stripes have a constant *angular* width about the plane
    through the line and an ``eye`` point (the camera centre): seen from the
    eye they are mirror-symmetric about the line's great circle, so the
    centre of the line's image is its projection (a constant world width on
    an oblique wall shifts the image centre by ~ width_px^2 tan(obliquity) /
    (4 f), 0.1 px and more for wide near lines).  ``glines3`` are ``glines``
    along any direction of the wall (3D ``origin``, ``along``, ``step``:
    e.g. tile diagonals).  ``noise`` multiplies the value so far by
    ``1 + amp * n`` with ``n`` in [-1, 1] a seeded value noise (octaves of
    world-scale lattices, integer-hashed: a procedural texture of the
    project, no bitmap); the diffuse walls of the lit scenes use it as
    their reflectance.
"""
from __future__ import annotations

import json
import math
import os
import threading

import numpy as np

from core import lens as zoo
from core import views as V
from core.errors import UsageError
from core.lens import NumpyOps
from scenes import llvm
from scenes.drjit_ops import drjit_ops, unproject_drjit

DEFAULT_VARIANT = "llvm_ad_rgb"

_registered = False
_IMPORT = threading.Lock()


def variant_name() -> str:
    """The Mitsuba variant the harness renders with (``HARNESS_VARIANT`` or the default)."""
    return os.environ.get("HARNESS_VARIANT", DEFAULT_VARIANT)


def register(variant: str | None = None):
    """Set the Mitsuba variant and register the harness plugins (idempotent).

    Returns the ``mitsuba`` module.  Raises :class:`UsageError` (one line)
    when the variant cannot be set (no usable LLVM / CUDA).
    """
    global _registered
    try:  # Dr.Jit reads DRJIT_LIBLLVM_PATH once, when it is first imported
        llvm.configure()
    except llvm.LLVMNotFoundError as e:
        raise UsageError(str(e)) from None
    import mitsuba as mi

    want = variant or variant_name()
    if mi.variant() != want:
        if _registered:
            raise UsageError(f"Mitsuba variant already set to {mi.variant()}; cannot switch to {want}")
        try:
            mi.set_variant(want)
        except Exception as e:  # ImportError / RuntimeError from drjit backends
            msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise UsageError(f"cannot use Mitsuba variant {want}: {msg}") from None
    if not _registered:
        _define_plugins(mi)
        _registered = True
    return mi


def mitsuba_for_files():
    """The ``mitsuba`` module for file I/O only (``mi.Bitmap`` reads and writes EXR with no variant set and
    no kernel run), imported behind the same LLVM set-up as :func:`register`: Dr.Jit reads
    ``DRJIT_LIBLLVM_PATH`` once, at its first import, and a later render in this process needs it."""
    with _IMPORT:       # threads reading EXR files at once must not see a half-imported module
        try:
            llvm.configure()
        except llvm.LLVMNotFoundError:
            pass        # reading a file needs no LLVM; a render would say so itself
        import mitsuba as mi

    return mi


# ---------------------------------------------------------------------------
# pure helpers (numpy), shared with the renderer's truth code
# ---------------------------------------------------------------------------
#: our camera frame (x right, y down, z forward) -> Mitsuba's local sensor frame
MI_FROM_OURS = np.diag([-1.0, -1.0, 1.0])


def to_world_matrix(R_world_from_cam, centre) -> np.ndarray:
    """4x4 Mitsuba ``to_world`` of a camera with our pose convention."""
    M = np.eye(4)
    M[:3, :3] = np.asarray(R_world_from_cam, float) @ MI_FROM_OURS
    M[:3, 3] = np.asarray(centre, float)
    return M


def panorama_local_rays(kind, size, fov_deg, vfov_deg, u, v, xp=np):
    """View-frame rays ``(x, y, z)`` of an ``equirect`` or ``cylindrical`` view:
    :meth:`core.views.View.local_rays_xp` itself, evaluated with ``xp`` =
    numpy or drjit.  ``u, v`` are OpenCV pixel coordinates of an image of ``size``.
    """
    if kind not in ("equirect", "cylindrical"):
        raise ValueError(f"unknown panorama kind {kind!r}")
    view = V.VIEWS[kind](int(size[0]), int(size[1]), fov_deg=float(fov_deg), vfov_deg=float(vfov_deg))
    if xp is np:
        ops = NumpyOps
    else:
        ops = drjit_ops(xp)
    return view.local_rays_xp(ops, u, v)


# ---------------------------------------------------------------------------
# plugin classes (need a variant: defined inside register)
# ---------------------------------------------------------------------------
def _lens_from_props(props):
    if "lens" in props:
        try:
            d = json.loads(props["lens"])
        except json.JSONDecodeError as e:
            raise zoo.LensSpecError(f"fisheye sensor: 'lens' is not valid JSON: {e.msg}") from None
        return zoo.from_dict(d)
    if "lens_file" in props:
        return zoo.load(props["lens_file"])
    raise zoo.LensSpecError("fisheye sensor needs a 'lens' (JSON) or 'lens_file' property")


def _define_plugins(mi):
    import drjit as dr

    def _local_to_world(sensor, x, y, z):
        # our frame -> Mitsuba local (diag(-1,-1,1)) -> world
        return sensor.world_transform() @ mi.Vector3f(-x, -y, z)

    class _RaySensor(mi.Sensor):
        """Common part: film position -> OpenCV pixel -> ray (subclasses give the formula)."""

        def __init__(self, props):
            mi.Sensor.__init__(self, props)

        def _rays(self, u, v):  # pragma: no cover - abstract
            raise NotImplementedError

        def sample_ray(self, time, sample1, sample2, sample3, active=True):
            wavelengths, wav_weight = self.sample_wavelengths(
                dr.zeros(mi.SurfaceInteraction3f), sample1, active)
            film = self.film()
            pos = sample2 * mi.Vector2f(film.crop_size()) + mi.Vector2f(film.crop_offset())
            (x, y, z), ok = self._rays(pos.x - 0.5, pos.y - 0.5)
            ok = ok & active
            x = dr.select(ok, x, 0.0)
            y = dr.select(ok, y, 0.0)
            z = dr.select(ok, z, 1.0)
            d = dr.normalize(_local_to_world(self, x, y, z))
            o = self.world_transform().translation()
            ray = mi.Ray3f(o, d, time, wavelengths)
            ray.maxt = dr.select(ok, dr.inf, 0.0)
            return ray, dr.select(ok, wav_weight, 0.0)

        def sample_ray_differential(self, time, sample1, sample2, sample3, active=True):
            ray, weight = self.sample_ray(time, sample1, sample2, sample3, active)
            return mi.RayDifferential3f(ray), weight

        def traverse(self, callback):
            pass

        def parameters_changed(self, keys):
            pass

    class FisheyeSensor(_RaySensor):
        """Fisheye camera whose image-to-ray function is a lens of the zoo."""

        def __init__(self, props):
            _RaySensor.__init__(self, props)
            self.lens = _lens_from_props(props)
            fs = self.film().size()
            if tuple(int(a) for a in fs) != tuple(self.lens.image_size):
                raise ValueError(f"fisheye sensor: film size {list(fs)} differs from the lens's "
                                 f"image_size {list(self.lens.image_size)}")

        def _rays(self, u, v):
            return unproject_drjit(dr, self.lens, u, v)

        def to_string(self):
            return f"FisheyeSensor[lens={self.lens!r}]"

    class PanoramaSensor(_RaySensor):
        """Equirect / cylindrical panorama (see :func:`panorama_local_rays`)."""

        kind = ""

        def __init__(self, props):
            _RaySensor.__init__(self, props)
            self.fov = float(props.get("fov_deg", 185.0))
            self.vfov = float(props.get("vfov_deg", 185.0 if self.kind == "equirect" else 120.0))
            fs = self.film().size()
            self.size = (int(fs[0]), int(fs[1]))

        def _rays(self, u, v):
            x, y, z = panorama_local_rays(self.kind, self.size, self.fov, self.vfov, u, v, xp=dr)
            return (x, y, z), dr.full(mi.Bool, True, dr.width(u))

        def to_string(self):
            return f"{type(self).__name__}[fov={self.fov}, vfov={self.vfov}]"

    class EquirectSensor(PanoramaSensor):
        kind = "equirect"

    class CylindricalSensor(PanoramaSensor):
        kind = "cylindrical"

    class LinePattern(mi.Texture):
        """Wall radiance: background, stripes, checkers, sine clutter (see module doc)."""

        def __init__(self, props):
            mi.Texture.__init__(self, props)
            spec = json.loads(props["spec"])
            self.spec = spec
            c, ea, eb = (np.asarray(spec[k], float) for k in ("c", "ea", "eb"))
            self.c = [float(a) for a in c]
            self.ga = [float(a) for a in ea / ea.dot(ea)]
            self.gb = [float(a) for a in eb / eb.dot(eb)]
            self.la, self.lb = float(np.linalg.norm(ea)), float(np.linalg.norm(eb))
            self.ea, self.eb = [float(a) for a in ea], [float(a) for a in eb]
            self.bg = float(spec.get("bg", 0.0))
            self.layers = list(spec.get("layers", []))

        def _value(self, si):
            p = si.p
            q = (p.x - self.c[0], p.y - self.c[1], p.z - self.c[2])
            s = q[0] * self.ga[0] + q[1] * self.ga[1] + q[2] * self.ga[2]
            t = q[0] * self.gb[0] + q[1] * self.gb[1] + q[2] * self.gb[2]
            val = dr.full(mi.Float, self.bg, dr.width(s))
            for L in self.layers:
                k = L["kind"]
                if k == "lines":
                    x, scale = (s, self.la) if L["axis"] == "s" else (t, self.lb)
                    i = dr.clip(dr.round((x - L["start"]) / L["step"]), 0, L["count"] - 1)
                    dist = dr.abs(x - (L["start"] + i * L["step"])) * scale
                    on = dist < 0.5 * L["width"]
                elif k == "glines":
                    on = self._glines(p, s, t, L)
                elif k == "checker":
                    ns, nt = L["n"]
                    s0, s1, t0, t1 = L.get("box", (-1.0, 1.0, -1.0, 1.0))
                    a = dr.floor((s - s0) * (ns / (s1 - s0)))
                    b = dr.floor((t - t0) * (nt / (t1 - t0)))
                    inside = (a >= 0) & (a < ns) & (b >= 0) & (b < nt)
                    ab = a + b
                    odd = (ab - 2.0 * dr.floor(ab * 0.5)) > 0.5
                    val = dr.select(inside, dr.select(odd, L["hi"], L["lo"]), val)
                    continue
                elif k == "sine":
                    f = L["offset"] + L["amp"] * dr.sin(L["freq"] * s + L["phase"])
                    slope = L["amp"] * L["freq"] * dr.cos(L["freq"] * s + L["phase"]) * (self.lb / self.la)
                    dist = dr.abs(t - f) * self.lb / dr.sqrt(1.0 + slope * slope)
                    on = (dist < 0.5 * L["width"]) & (s >= L.get("s_min", -1.0)) & (s <= L.get("s_max", 1.0))
                elif k == "rect":
                    s0, s1, t0, t1 = L["box"]
                    on = (s >= s0) & (s <= s1) & (t >= t0) & (t <= t1)
                elif k == "glines3":
                    on = self._glines3(p, L)
                elif k == "noise":
                    val = val * (1.0 + L["amp"] * self._noise(s, t, L))
                    continue
                else:
                    raise ValueError(f"linepattern: unknown layer kind {k!r}")
                val = dr.select(on, L["value"], val)
            return val

        def _glines(self, p, s, t, L):
            """Stripes of constant angular width about each line's plane through ``eye``."""
            x = s if L["axis"] == "s" else t
            along = mi.Vector3f(*(self.eb if L["axis"] == "s" else self.ea))
            across = mi.Vector3f(*(self.ea if L["axis"] == "s" else self.eb))
            eye = mi.Vector3f(*L["eye"])
            q = mi.Vector3f(p) - eye
            qn = dr.norm(q)
            lim = math.sin(0.5 * L["angle"])
            i0 = dr.round((x - L["start"]) / L["step"])
            on = dr.full(mi.Bool, False, dr.width(x))
            for di in (-1.0, 0.0, 1.0):
                i = i0 + di
                ok = (i >= 0) & (i <= L["count"] - 1)
                a = mi.Vector3f(*self.c) + (L["start"] + i * L["step"]) * across - eye
                n = dr.cross(a, along)
                on |= ok & (dr.abs(dr.dot(n, q)) < lim * dr.norm(n) * qn)
            return on

        def _glines3(self, p, L):
            """``glines`` along ``along`` at ``origin + i * step`` (3D; ``step`` across the lines)."""
            eye = mi.Vector3f(*L["eye"])
            along = mi.Vector3f(*L["along"])
            st = np.asarray(L["step"], float)
            g = [float(a) for a in st / st.dot(st)]
            o = L["origin"]
            x = (p.x - o[0]) * g[0] + (p.y - o[1]) * g[1] + (p.z - o[2]) * g[2]
            q = mi.Vector3f(p) - eye
            qn = dr.norm(q)
            lim = math.sin(0.5 * L["angle"])
            i0 = dr.round(x)
            on = dr.full(mi.Bool, False, dr.width(x))
            for di in (-1.0, 0.0, 1.0):
                i = i0 + di
                ok = (i >= 0) & (i <= L["count"] - 1)
                a = mi.Vector3f(*o) + i * mi.Vector3f(*L["step"]) - eye
                n = dr.cross(a, along)
                on |= ok & (dr.abs(dr.dot(n, q)) < lim * dr.norm(n) * qn)
            return on

        def _noise(self, s, t, L):
            """Seeded value noise in [-1, 1]: octaves of bilinear, smoothstepped lattices."""
            tot = dr.zeros(mi.Float, dr.width(s))
            wsum = 0.0
            for k, (scale, weight) in enumerate(zip(L["scale"], L["weight"])):
                u, v = s * (self.la / scale), t * (self.lb / scale)
                iu, iv = dr.floor(u), dr.floor(v)
                fu, fv = u - iu, v - iv
                fu, fv = fu * fu * (3.0 - 2.0 * fu), fv * fv * (3.0 - 2.0 * fv)
                iu, iv = mi.Int32(iu), mi.Int32(iv)
                seed = int(L.get("seed", 0)) * 1013 + k * 7919

                def h(a, b, seed=seed):
                    x = mi.UInt32(a) * 73856093 ^ mi.UInt32(b) * 19349663 ^ mi.UInt32(seed) * 83492791
                    x = x ^ (x >> 13)
                    x = x * 1540483477
                    x = x ^ (x >> 15)
                    return mi.Float(x & 0xFFFFFF) * (2.0 / 16777216.0) - 1.0

                n0 = h(iu, iv) * (1.0 - fu) + h(iu + 1, iv) * fu
                n1 = h(iu, iv + 1) * (1.0 - fu) + h(iu + 1, iv + 1) * fu
                tot += weight * (n0 * (1.0 - fv) + n1 * fv)
                wsum += weight
            return tot / wsum

        def eval(self, si, active=True):
            v = self._value(si)
            return mi.Color3f(v, v, v)

        def eval_1(self, si, active=True):
            return self._value(si)

        def mean(self):
            return float(self.spec.get("mean", self.bg))

        def max(self):
            return float(max([self.bg] + [L.get("value", L.get("hi", 0.0)) for L in self.layers]))

        def is_spatially_varying(self):
            return True

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"LinePattern[{len(self.layers)} layers]"

    mi.register_sensor("fisheye", lambda props: FisheyeSensor(props))
    mi.register_sensor("equirect", lambda props: EquirectSensor(props))
    mi.register_sensor("cylindrical", lambda props: CylindricalSensor(props))
    mi.register_texture("linepattern", lambda props: LinePattern(props))
