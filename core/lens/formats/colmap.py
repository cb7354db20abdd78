"""COLMAP ``cameras.txt`` (``CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]``), for COLMAP's
fisheye models:

========================= ====================================== =================================
``--colmap-model``        params                                 family here
========================= ====================================== =================================
OPENCV_FISHEYE            fx fy cx cy k1 k2 k3 k4                :class:`KannalaBrandt`
SIMPLE_RADIAL_FISHEYE     f cx cy k                              :class:`SimpleRadialFisheye`
RADIAL_FISHEYE            f cx cy k1 k2                          :class:`RadialFisheye`
THIN_PRISM_FISHEYE        fx fy cx cy k1 k2 p1 p2 k3 k4 sx1 sy1  :class:`ThinPrismFisheye`
FOV                       fx fy cx cy omega                      :class:`FOVCamera`
========================= ====================================== =================================

The formulas, in the field angle ``theta`` of the ray and its azimuth ``phi``:

* the three radial ones: ``theta_d = theta (1 + k1 theta^2 + k2 theta^4 + ...)``, pixel =
  ``(cx, cy) + f theta_d (cos phi, sin phi)`` (Kannala–Brandt with fewer terms);
* thin prism (Weng et al. 1992 on the equidistant point ``(uu, vv) = theta (cos phi,
  sin phi)``, ``r2 = theta^2``): ``uu (1 + k1 r2 + k2 r2^2 + k3 r2^3 + k4 r2^4) + 2 p1 uu
  vv + p2 (r2 + 2 uu^2) + sx1 r2`` (and ``vv`` likewise with ``p1``/``p2`` swapped and
  ``sy1``); with ``p = s = 0`` it is Kannala–Brandt;
* FOV (Devernay & Faugeras 2001): ``r_d = atan(2 tan(omega / 2) tan(theta)) / omega``,
  at most 180 deg: it is defined on the normalised plane.

COLMAP evaluates every model on the normalised plane (``img_from_cam`` divides by
``z``), so its own code handles rays up to 90 deg off axis only, whatever the
parameters hold.  COLMAP's pixel convention puts the first pixel's centre at
``(0.5, 0.5)``: ``cx, cy`` in the file are this project's plus 0.5.  The field of
view is recorded in a comment line, which COLMAP ignores.
"""
from __future__ import annotations

import math
import os
import re

import numpy as np

from core.lens.base import LensModel, LensSpecError, Param, RadialLens, focal
from core.lens.formats.common import Target, imported, kannala_brandt_of
from core.lens.kannala_brandt import KannalaBrandt

#: COLMAP's pixel centres sit at half-integers: its coordinate = ours + this
PIXEL_OFFSET = 0.5
MODELS = ("OPENCV_FISHEYE", "SIMPLE_RADIAL_FISHEYE", "RADIAL_FISHEYE", "THIN_PRISM_FISHEYE", "FOV")
FOV_COMMENT = re.compile(r"^#\s*fov_deg:\s*([-+0-9.eE]+)", re.MULTILINE)
#: fixed Newton steps of the numerical inverses
NEWTON_ITERS = 30
NEWTON_TOL = 1e-9


class _PolyFisheye(RadialLens):
    """``r = f theta (1 + k1 theta^2 + k2 theta^4 + ...)`` with the coefficients :attr:`ks`."""

    max_fov_deg = 360.0

    @property
    def ks(self):
        return [self.params[p.name] for p in self.params_spec[1:]]

    def g(self, theta):
        t2 = theta * theta
        acc = 0.0 * theta
        for k in reversed(self.ks):
            acc = (acc + k) * t2
        return theta * (1.0 + acc)

    def dg(self, theta):
        t2 = theta * theta
        acc = 0.0 * theta
        for i, k in reversed(list(enumerate(self.ks, 1))):
            acc = (acc + (2 * i + 1) * k) * t2
        return 1.0 + acc

    def dg_dparams(self, theta):
        """``d g / d k_i = theta^(2i+1)`` (the coefficients are their own vector entries)."""
        return np.stack([theta ** (2 * i + 1) for i in range(1, len(self.ks) + 1)], 1)

    def theta_of_r(self, ops, r):
        td = r / self.f
        tmax = self.theta_max * 1.01
        theta = ops.minimum(td, tmax)
        for _ in range(NEWTON_ITERS):
            theta = ops.minimum(ops.maximum(theta - (self.g(theta) - td) / self.dg(theta), 0.0), tmax)
        return theta, (r >= 0) & (ops.abs(self.g(theta) - td) <= NEWTON_TOL * (1.0 + td))


class SimpleRadialFisheye(_PolyFisheye):
    """COLMAP's SIMPLE_RADIAL_FISHEYE: ``r = f theta (1 + k theta^2)``."""

    name = "colmap_simple_radial_fisheye"
    params_spec = (focal(), Param("k", "distortion", "theta^3 coefficient", default=0.0))


class RadialFisheye(_PolyFisheye):
    """COLMAP's RADIAL_FISHEYE: ``r = f theta (1 + k1 theta^2 + k2 theta^4)``."""

    name = "colmap_radial_fisheye"
    params_spec = (focal(), Param("k1", "distortion", "theta^3 coefficient", default=0.0),
                   Param("k2", "distortion", "theta^5 coefficient", default=0.0))


def thin_prism(p, uu, vv):
    """The thin-prism map of the equidistant point ``(uu, vv)`` and its 2x2 derivative."""
    k1, k2, p1, p2, k3, k4, sx, sy = p
    r2 = uu * uu + vv * vv
    rad = r2 * (k1 + r2 * (k2 + r2 * (k3 + r2 * k4)))
    drad = k1 + r2 * (2 * k2 + r2 * (3 * k3 + r2 * 4 * k4))  # d rad / d r2
    x = uu * (1 + rad) + 2 * p1 * uu * vv + p2 * (r2 + 2 * uu * uu) + sx * r2
    y = vv * (1 + rad) + 2 * p2 * uu * vv + p1 * (r2 + 2 * vv * vv) + sy * r2
    a = 1 + rad + 2 * uu * uu * drad + 2 * p1 * vv + 6 * p2 * uu + 2 * sx * uu
    b = 2 * uu * vv * drad + 2 * p1 * uu + 2 * p2 * vv + 2 * sx * vv
    c = 2 * uu * vv * drad + 2 * p2 * vv + 2 * p1 * uu + 2 * sy * uu
    d = 1 + rad + 2 * vv * vv * drad + 2 * p2 * uu + 6 * p1 * vv + 2 * sy * vv
    return x, y, a, b, c, d


class ThinPrismFisheye(LensModel):
    """COLMAP's THIN_PRISM_FISHEYE (``fx fy k1 k2 p1 p2 k3 k4 sx1 sy1``)."""

    name = "colmap_thin_prism_fisheye"
    params_spec = (
        focal("fx", "focal length x (px)"), focal("fy", "focal length y (px)"),
        *(Param(n, "distortion", doc, default=0.0) for n, doc in (
            ("k1", "theta^3 coefficient"), ("k2", "theta^5 coefficient"), ("p1", "tangential p1"),
            ("p2", "tangential p2"), ("k3", "theta^7 coefficient"), ("k4", "theta^9 coefficient"),
            ("sx1", "thin prism x"), ("sy1", "thin prism y"))),
    )
    max_fov_deg = 360.0

    @classmethod
    def initial(cls, image_size, circle, theta):
        """Equidistant through the circle."""
        cx, cy, R = circle
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"fx": R / theta, "fy": R / theta}, check=False)

    @property
    def distortion(self):
        return tuple(self.params[k] for k in ("k1", "k2", "p1", "p2", "k3", "k4", "sx1", "sy1"))

    def _project(self, d):
        rho = np.hypot(d[:, 0], d[:, 1])
        theta = np.arctan2(rho, d[:, 2])
        s = np.where(rho > 0, theta / np.where(rho > 0, rho, 1.0), 1.0)
        x, y, *_ = thin_prism(self.distortion, s * d[:, 0], s * d[:, 1])
        cx, cy = self.principal_point
        return np.stack([cx + self.fx * x, cy + self.fy * y], 1), np.ones(len(d), bool)

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        mx, my = (u - cx) / self.fx, (v - cy) / self.fy
        uu, vv = mx, my
        p = self.distortion
        for _ in range(NEWTON_ITERS):
            x, y, a, b, c, d = thin_prism(p, uu, vv)
            ex, ey = x - mx, y - my
            det = a * d - b * c
            uu = uu - (d * ex - b * ey) / det
            vv = vv - (a * ey - c * ex) / det
        x, y, *_ = thin_prism(p, uu, vv)
        ok = (ops.abs(x - mx) + ops.abs(y - my)) <= NEWTON_TOL * (1.0 + ops.abs(mx) + ops.abs(my))
        theta = ops.sqrt(uu * uu + vv * vv)
        s = ops.sin(theta) / ops.maximum(theta, 1e-30)
        return s * uu, s * vv, ops.cos(theta), ok & (theta <= math.pi)


class FOVCamera(LensModel):
    """COLMAP's FOV model (``fx fy omega``), in the field angle: ``r_d = atan2(2 tan(omega/2) sin theta,
    cos theta) / omega``; at most 180 deg."""

    name = "colmap_fov"
    params_spec = (focal("fx", "focal length x (px)"), focal("fy", "focal length y (px)"),
                   Param("omega", "distortion", "field-of-view parameter (rad)", lower=1e-6, upper=3.1))
    max_fov_deg = 180.0

    @classmethod
    def initial(cls, image_size, circle, theta):
        """Equidistant through the circle: ``omega = 2 atan(1/2)`` makes ``r_d = theta / omega``."""
        cx, cy, R = circle
        w = 2 * math.atan(0.5)
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"fx": R * w / theta, "fy": R * w / theta, "omega": w},
                   check=False)

    def _project(self, d):
        rho = np.hypot(d[:, 0], d[:, 1])
        t = math.tan(self.omega / 2)
        rd = np.arctan2(2 * t * rho, d[:, 2]) / self.omega
        s = np.where(rho > 0, rd / np.where(rho > 0, rho, 1.0), 2 * t / self.omega)
        cx, cy = self.principal_point
        return np.stack([cx + self.fx * s * d[:, 0], cy + self.fy * s * d[:, 1]], 1), np.ones(len(d), bool)

    def _unproject_xp(self, ops, u, v):
        cx, cy = self.principal_point
        mx, my = (u - cx) / self.fx, (v - cy) / self.fy
        rd = ops.sqrt(mx * mx + my * my)
        a = rd * self.omega
        theta = ops.atan2(ops.sin(a), 2 * math.tan(self.omega / 2) * ops.cos(a))
        s = ops.sin(theta) / ops.maximum(rd, 1e-30)
        return s * mx, s * my, ops.cos(theta), a < math.pi


# -- exact conversions ----------------------------------------------------------------------


def _kb_subset(cls, names):
    """``exact(lens)`` of a radial subset family: the Kannala–Brandt member (:func:`kannala_brandt_of`)
    with ``fx = fy`` and the coefficients the family lacks zero; ``names`` maps its parameters to KB's."""
    def exact(lens):
        kb = kannala_brandt_of(lens)
        if kb is None or kb.fx != kb.fy or any(kb.params[k] != 0.0 for k in ("k1", "k2", "k3", "k4")
                                               if k not in names.values()):
            return None
        return cls(lens.image_size, lens.principal_point, lens.fov_deg,
                   {"f": kb.fx, **{n: kb.params[k] for n, k in names.items()}})
    return exact


def thin_prism_of(lens):
    """The thin-prism member equal to ``lens`` (Kannala–Brandt with ``p = s = 0``), or None."""
    if isinstance(lens, ThinPrismFisheye):
        return ThinPrismFisheye(lens.image_size, lens.principal_point, lens.fov_deg, lens.params)
    kb = kannala_brandt_of(lens)
    return None if kb is None else ThinPrismFisheye(lens.image_size, lens.principal_point, lens.fov_deg, kb.params)


def fov_of(lens):
    """The FOV member equal to ``lens`` (only itself: no zoo model is one), or None."""
    if isinstance(lens, FOVCamera):
        return FOVCamera(lens.image_size, lens.principal_point, lens.fov_deg, lens.params)
    return None


# -- the file -------------------------------------------------------------------------------


def _params(model: LensModel, variant: str) -> list:
    cx, cy = (c + PIXEL_OFFSET for c in model.principal_point)
    p = model.params
    if variant == "OPENCV_FISHEYE":
        return [p["fx"], p["fy"], cx, cy, p["k1"], p["k2"], p["k3"], p["k4"]]
    if variant == "SIMPLE_RADIAL_FISHEYE":
        return [p["f"], cx, cy, p["k"]]
    if variant == "RADIAL_FISHEYE":
        return [p["f"], cx, cy, p["k1"], p["k2"]]
    if variant == "THIN_PRISM_FISHEYE":
        return [p["fx"], p["fy"], cx, cy, *model.distortion]
    return [p["fx"], p["fy"], cx, cy, p["omega"]]


def writer(variant: str, family):
    """The ``cameras.txt`` writer of one COLMAP model (a member of ``family``), camera id 1."""
    def write(model: LensModel, path) -> None:
        if not isinstance(model, family):
            raise LensSpecError(f"colmap {variant}: a file holds a {family.name} member, not {model.name}")
        vals = " ".join(repr(float(v)) for v in _params(model, variant))
        text = ("# Camera list with one line of data per camera:\n"
                "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
                "# Number of cameras: 1\n"
                f"# fov_deg: {float(model.fov_deg)!r}  (written by fisheye-harness; COLMAP ignores comments)\n"
                f"1 {variant} {int(model.image_size[0])} {int(model.image_size[1])} {vals}\n")
        with open(os.fspath(path), "w", encoding="utf-8") as fh:
            fh.write(text)
    return write


def data_lines(text: str) -> list:
    """The non-comment lines of a ``cameras.txt``, split."""
    return [ln.split() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]


def is_cameras_txt(text: str) -> bool:
    """Whether a ``.txt`` holds COLMAP cameras (``ID MODEL W H ...`` with a model name), not OCamCalib numbers."""
    rows = data_lines(text)
    return bool(rows) and len(rows[0]) >= 4 and re.fullmatch(r"[A-Z][A-Z0-9_]*", rows[0][1]) is not None


def read(path, fov_deg: float | None = None) -> LensModel:
    """Read the first camera of a ``cameras.txt``.

    OPENCV_FISHEYE, SIMPLE_RADIAL_FISHEYE and RADIAL_FISHEYE are
    :class:`KannalaBrandt` models (the latter two with ``fx = fy`` and the missing
    ``k`` zero), THIN_PRISM_FISHEYE too where ``p = s = 0`` (else a
    :class:`ThinPrismFisheye`), FOV a :class:`FOVCamera`; other models are refused.
    The field of view is the file's ``# fov_deg:`` comment, else what the image
    corners see, at most 180 deg.
    """
    try:
        with open(os.fspath(path), encoding="utf-8") as fh:
            text = fh.read()
        row = data_lines(text)[0]
        model, (w, h) = row[1], (int(row[2]), int(row[3]))
        p = [float(v) for v in row[4:]]
    except (OSError, UnicodeDecodeError, IndexError, ValueError) as e:
        raise LensSpecError(f"{path}: not a COLMAP cameras.txt ({e})") from None
    if fov_deg is None:
        m = FOV_COMMENT.search(text)
        fov_deg = float(m.group(1)) if m else None
    n = {"OPENCV_FISHEYE": 8, "SIMPLE_RADIAL_FISHEYE": 4, "RADIAL_FISHEYE": 5, "THIN_PRISM_FISHEYE": 12, "FOV": 5}
    if model not in n:
        raise LensSpecError(f"{path}: COLMAP model {model} is not read here (fisheye models read: "
                            f"{', '.join(MODELS)})")
    if len(p) != n[model]:
        raise LensSpecError(f"{path}: COLMAP {model} has {n[model]} parameters, got {len(p)}")
    size = (w, h)

    def pp(i):
        return p[i] - PIXEL_OFFSET, p[i + 1] - PIXEL_OFFSET

    def kb(fx, fy, c, ks):
        return imported(KannalaBrandt, size, c, {"fx": fx, "fy": fy, **dict(zip(("k1", "k2", "k3", "k4"), ks))},
                        fov_deg, path, cap_deg=180.0)

    if model == "OPENCV_FISHEYE":
        return kb(p[0], p[1], pp(2), p[4:8])
    if model in ("SIMPLE_RADIAL_FISHEYE", "RADIAL_FISHEYE"):
        return kb(p[0], p[0], pp(1), p[3:])
    if model == "THIN_PRISM_FISHEYE":
        if all(v == 0.0 for v in (p[6], p[7], p[10], p[11])):
            return kb(p[0], p[1], pp(2), [p[4], p[5], p[8], p[9]])
        names = ("k1", "k2", "p1", "p2", "k3", "k4", "sx1", "sy1")
        return imported(ThinPrismFisheye, size, pp(2), {"fx": p[0], "fy": p[1], **dict(zip(names, p[4:]))},
                        fov_deg, path, cap_deg=180.0)
    return imported(FOVCamera, size, pp(2), {"fx": p[0], "fy": p[1], "omega": p[4]}, fov_deg, path)


TARGETS = {
    "OPENCV_FISHEYE": Target("colmap", "OPENCV_FISHEYE", KannalaBrandt, "COLMAP's OPENCV_FISHEYE",
                             kannala_brandt_of, writer("OPENCV_FISHEYE", KannalaBrandt), (".txt",), "cameras.txt",
                             plane=True),
    "SIMPLE_RADIAL_FISHEYE": Target("colmap", "SIMPLE_RADIAL_FISHEYE", SimpleRadialFisheye,
                                    "COLMAP's SIMPLE_RADIAL_FISHEYE", _kb_subset(SimpleRadialFisheye, {"k": "k1"}),
                                    writer("SIMPLE_RADIAL_FISHEYE", SimpleRadialFisheye), (".txt",), "cameras.txt",
                                    plane=True),
    "RADIAL_FISHEYE": Target("colmap", "RADIAL_FISHEYE", RadialFisheye, "COLMAP's RADIAL_FISHEYE",
                             _kb_subset(RadialFisheye, {"k1": "k1", "k2": "k2"}),
                             writer("RADIAL_FISHEYE", RadialFisheye), (".txt",), "cameras.txt", plane=True),
    "THIN_PRISM_FISHEYE": Target("colmap", "THIN_PRISM_FISHEYE", ThinPrismFisheye, "COLMAP's THIN_PRISM_FISHEYE",
                                 thin_prism_of, writer("THIN_PRISM_FISHEYE", ThinPrismFisheye), (".txt",),
                                 "cameras.txt", plane=True),
    "FOV": Target("colmap", "FOV", FOVCamera, "COLMAP's FOV", fov_of, writer("FOV", FOVCamera), (".txt",),
                  "cameras.txt", plane=True),
}
