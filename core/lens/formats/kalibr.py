"""Kalibr camchain YAML (``cam0: camera_model / intrinsics / distortion_model /
distortion_coeffs / resolution``), for four of Kalibr's models:

============== ================= ===================== ===============================
``--kalibr-    camera_model,     intrinsics            family here
model``        distortion_model
============== ================= ===================== ===============================
pinhole-equi   pinhole,          fu fv pu pv;          :class:`KannalaBrandt` (k1..k4)
               equidistant       k1 k2 k3 k4
omni-radtan    omni, radtan      xi fu fv pu pv;       :class:`Omnidir` (Mei + radtan)
                                 k1 k2 r1 r2
ds             ds, none          xi alpha fu fv pu pv  :class:`DoubleSphere`
eucm           eucm, none        alpha beta fu fv      :class:`EUCM`
                                 pu pv
============== ================= ===================== ===============================

``pinhole-equi`` runs through Kalibr's pinhole projection (``x/z``, ``y/z``) first, so
Kalibr handles rays only to 90 deg off axis with it.  The extended unified model
(Khomutenko, Garcia & Martinet 2016), for a ray ``(x, y, z)``::

    d = sqrt(beta (x^2 + y^2) + z^2);  u = fx x / (alpha d + (1 - alpha) z) + cx   (v likewise)

valid where ``z > -w d``, ``w = alpha / (1 - alpha)`` for ``alpha <= 1/2`` else
``(1 - alpha) / alpha`` (Usenko et al. 2018); ``beta = 1`` is the UCM in its alpha form.
Its inverse is closed-form: ``mz = (1 - beta alpha^2 r^2) / (alpha sqrt(1 - (2 alpha - 1)
beta r^2) + 1 - alpha)``.

Pixels: Kalibr's corners come from OpenCV's detectors, so its pixel convention is
taken to be OpenCV's (this project's).  The writer adds ``cam_overlaps: []`` and a
placeholder ``rostopic`` (set your camera's topic before ``kalibr_calibrate_imu_camera``)
and records the field of view in a comment line, which Kalibr ignores.  The reader
needs PyYAML (imported inside it: the bottom floor imports without it).
"""
from __future__ import annotations

import math
import os
import re

import numpy as np

from core.lens.base import LensModel, LensSpecError, Param, focal
from core.lens.formats.common import (
    Target,
    double_sphere_of,
    imported,
    kannala_brandt_of,
    yaml_float,
)
from core.lens.formats.omnidir import Omnidir, as_zoo, omnidir_of
from core.lens.kannala_brandt import KannalaBrandt
from core.lens.ucm import DoubleSphere

SUFFIXES = (".yaml", ".yml")
#: Kalibr's --models names, as ``--kalibr-model`` takes them
MODELS = ("ds", "eucm", "omni-radtan", "pinhole-equi")
FOV_COMMENT = re.compile(r"^#\s*fov_deg:\s*([-+0-9.eE]+)", re.MULTILINE)


class EUCM(LensModel):
    """The extended unified camera model (``fx fy alpha beta``)."""

    name = "eucm"
    params_spec = (
        focal("fx", "focal length x (px)"), focal("fy", "focal length y (px)"),
        Param("alpha", "distortion", "projection parameter, in [0, 1]", lower=0.0, upper=1.0),
        Param("beta", "distortion", "ellipsoid parameter, > 0", default=1.0, lower=1e-9),
    )
    max_fov_deg = 360.0

    @classmethod
    def initial(cls, image_size, circle, theta):
        """Stereographic through the circle (``alpha = 1/2``, ``beta = 1``)."""
        cx, cy, R = circle
        f = R * (0.5 * (1 + math.cos(theta)) / math.sin(theta))
        return cls(image_size, (cx, cy), cls.max_fov_deg, {"fx": f, "fy": f, "alpha": 0.5, "beta": 1.0},
                   check=False)

    def _validate(self):
        super()._validate()
        if not (0.0 <= self.alpha <= 1.0) or self.beta <= 0:
            raise LensSpecError(f"{self.name}: alpha must be in [0, 1] and beta > 0, got {self.alpha:g}, "
                                f"{self.beta:g}")

    def _project(self, d):
        a, b = self.alpha, self.beta
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        db = np.sqrt(b * (x * x + y * y) + z * z)
        den = a * db + (1 - a) * z
        w = a / (1 - a) if a <= 0.5 else (1 - a) / a
        cx, cy = self.principal_point
        with np.errstate(divide="ignore", invalid="ignore"):
            px = np.stack([cx + self.fx * x / den, cy + self.fy * y / den], 1)
        return px, (den > 0) & (z > -w * db)

    def _unproject_xp(self, ops, u, v):
        a, b = self.alpha, self.beta
        cx, cy = self.principal_point
        mx = (u - cx) / self.fx
        my = (v - cy) / self.fy
        r2 = mx * mx + my * my
        q = 1.0 - (2 * a - 1) * b * r2
        mz = (1.0 - b * a * a * r2) / (a * ops.sqrt(ops.maximum(q, 0.0)) + 1.0 - a)
        return mx, my, mz, q >= 0


def eucm_of(lens: LensModel):
    """The EUCM member equal to ``lens`` (itself, a double sphere with ``xi = 0``,
    orthographic, or a UCM through :func:`ucm_of`: ``beta = 1``), or None."""
    def same(p):
        return EUCM(lens.image_size, lens.principal_point, lens.fov_deg, p)

    if isinstance(lens, EUCM):
        return same(lens.params)
    ds = double_sphere_of(lens)  # orthographic, stereographic and the UCM as xi = 0
    if ds is not None and ds.xi == 0.0:
        return same({"fx": ds.fx, "fy": ds.fy, "alpha": ds.alpha, "beta": 1.0})
    return None


def _cam(model: LensModel, variant: str) -> dict:
    """Kalibr's camera_model, intrinsics, distortion_model and distortion_coeffs of a member."""
    cx, cy = model.principal_point
    p = model.params
    if variant == "pinhole-equi":
        return {"camera_model": "pinhole", "intrinsics": [p["fx"], p["fy"], cx, cy],
                "distortion_model": "equidistant", "distortion_coeffs": [p["k1"], p["k2"], p["k3"], p["k4"]]}
    if variant == "omni-radtan":
        return {"camera_model": "omni", "intrinsics": [p["xi"], p["fx"], p["fy"], cx, cy],
                "distortion_model": "radtan", "distortion_coeffs": [p["k1"], p["k2"], p["p1"], p["p2"]]}
    if variant == "ds":
        return {"camera_model": "ds", "intrinsics": [p["xi"], p["alpha"], p["fx"], p["fy"], cx, cy],
                "distortion_model": "none", "distortion_coeffs": []}
    return {"camera_model": "eucm", "intrinsics": [p["alpha"], p["beta"], p["fx"], p["fy"], cx, cy],
            "distortion_model": "none", "distortion_coeffs": []}


def writer(variant: str, family):
    """The camchain writer of one Kalibr model (a member of ``family``)."""
    def write(model: LensModel, path) -> None:
        if not isinstance(model, family):
            raise LensSpecError(f"kalibr {variant}: a file holds a {family.name} member, not {model.name}")
        c = _cam(model, variant)

        def seq(vals):
            return "[" + ", ".join(yaml_float(v) for v in vals) + "]"

        text = (f"# Kalibr camchain (kalibr model {variant}), written by fisheye-harness\n"
                f"# fov_deg: {yaml_float(model.fov_deg)}  (the lens's field of view; Kalibr ignores comments)\n"
                "cam0:\n"
                f"  camera_model: {c['camera_model']}\n"
                f"  intrinsics: {seq(c['intrinsics'])}\n"
                f"  distortion_model: {c['distortion_model']}\n"
                f"  distortion_coeffs: {seq(c['distortion_coeffs'])}\n"
                f"  resolution: [{int(model.image_size[0])}, {int(model.image_size[1])}]\n"
                "  cam_overlaps: []\n"
                "  rostopic: /cam0/image_raw  # a placeholder: your camera's image topic\n")
        with open(os.fspath(path), "w", encoding="utf-8") as fh:
            fh.write(text)
    return write


def is_camchain(text: str) -> bool:
    """Whether a YAML file's text looks like a Kalibr camchain (a ``camera_model:`` key)."""
    return re.search(r"^\s+camera_model\s*:", text, re.MULTILINE) is not None


def read(path, fov_deg: float | None = None) -> LensModel:
    """Read the first camera (``cam0``, else the first ``cam*`` key) of a camchain.

    ``pinhole`` + ``equidistant`` is a :class:`KannalaBrandt` model; ``omni`` +
    ``radtan`` (or ``none``) an :class:`Omnidir` (a zoo UCM where the distortion is
    zero); ``ds`` a :class:`DoubleSphere`; ``eucm`` an :class:`EUCM`.  Other
    combinations (perspective ones: ``pinhole`` + ``radtan``, ...) are refused.
    The field of view is the file's ``# fov_deg:`` comment, else what the image
    corners see (at most 180 deg for ``pinhole-equi``).
    """
    import yaml

    try:
        with open(os.fspath(path), encoding="utf-8") as fh:
            text = fh.read()
        doc = yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise LensSpecError(f"{path}: not a readable YAML file ({str(e).splitlines()[0]})") from None
    cams = [k for k in (doc or {}) if str(k).startswith("cam")] if isinstance(doc, dict) else []
    if not cams:
        raise LensSpecError(f"{path}: no cam0 in the camchain")
    cam = doc["cam0"] if "cam0" in doc else doc[cams[0]]
    try:
        cm, dm = str(cam["camera_model"]), str(cam.get("distortion_model", "none"))
        it = [float(v) for v in cam["intrinsics"]]
        dc = [float(v) for v in cam.get("distortion_coeffs") or []]
        w, h = (int(v) for v in cam["resolution"])
    except (KeyError, TypeError, ValueError) as e:
        raise LensSpecError(f"{path}: not a Kalibr camchain camera ({type(e).__name__}: {e})") from None
    if fov_deg is None:
        m = FOV_COMMENT.search(text)
        fov_deg = float(m.group(1)) if m else None

    def need(n_it, n_dc):
        if len(it) != n_it or len(dc) != n_dc:
            raise LensSpecError(f"{path}: kalibr {cm}-{dm} needs {n_it} intrinsics and {n_dc} distortion "
                                f"coefficients, got {len(it)} and {len(dc)}")

    if cm == "pinhole" and dm in ("equidistant", "equi"):
        need(4, 4)
        return imported(KannalaBrandt, (w, h), it[2:4], dict(zip(("fx", "fy"), it[:2]),
                        **dict(zip(("k1", "k2", "k3", "k4"), dc))), fov_deg, path, cap_deg=180.0)
    if cm == "omni" and dm in ("radtan", "none"):
        need(5, 4 if dm == "radtan" else 0)
        dist = dict(zip(("k1", "k2", "p1", "p2"), dc))
        return as_zoo(imported(Omnidir, (w, h), it[3:5], {"xi": it[0], "fx": it[1], "fy": it[2], **dist},
                               fov_deg, path))
    if cm == "ds" and dm == "none":
        need(6, 0)
        return imported(DoubleSphere, (w, h), it[4:6], {"xi": it[0], "alpha": it[1], "fx": it[2], "fy": it[3]},
                        fov_deg, path)
    if cm == "eucm" and dm == "none":
        need(6, 0)
        return imported(EUCM, (w, h), it[4:6], {"alpha": it[0], "beta": it[1], "fx": it[2], "fy": it[3]},
                        fov_deg, path)
    raise LensSpecError(f"{path}: kalibr camera_model {cm} with distortion_model {dm} is not read here "
                        f"(fisheye models read: {', '.join(MODELS)})")


TARGETS = {
    "pinhole-equi": Target("kalibr", "pinhole-equi", KannalaBrandt, "Kalibr's pinhole-equi", kannala_brandt_of,
                           writer("pinhole-equi", KannalaBrandt), SUFFIXES, "camchain.yaml", plane=True),
    "omni-radtan": Target("kalibr", "omni-radtan", Omnidir, "Kalibr's omni-radtan", omnidir_of,
                          writer("omni-radtan", Omnidir), SUFFIXES, "camchain.yaml"),
    "ds": Target("kalibr", "ds", DoubleSphere, "Kalibr's ds", double_sphere_of, writer("ds", DoubleSphere),
                 SUFFIXES, "camchain.yaml"),
    "eucm": Target("kalibr", "eucm", EUCM, "Kalibr's eucm", eucm_of, writer("eucm", EUCM), SUFFIXES,
                   "camchain.yaml"),
}

