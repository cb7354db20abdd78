"""Ground-truth lenses: one realistic member of every model family, sized so
that the ``fov/2`` cone fills 96 % of the shorter image side.

``preset("equisolid", image_size=(512, 512), fov_deg=185)`` is what scenes,
suites and tests mean by "the equisolid lens".
"""
from __future__ import annotations

import math

from core.lens.base import LensModel, LensSpecError
from core.lens.registry import MODELS

FILL = 0.96


def _radius(image_size):
    return FILL * min(image_size) / 2.0


def preset(name: str, image_size=(1024, 1024), fov_deg: float = 185.0, principal_point=None) -> LensModel:
    """A ground-truth lens of family ``name`` whose image circle fills the image."""
    if name not in MODELS:
        raise LensSpecError(f"unknown lens model {name!r}; valid: {', '.join(MODELS)}")
    w, h = image_size
    R = _radius(image_size)
    t = math.radians(fov_deg) / 2.0
    pp = principal_point
    cls = MODELS[name]
    if name == "equidistant":
        p = {"f": R / t}
    elif name == "equisolid":
        p = {"f": R / (2 * math.sin(t / 2))}
    elif name == "stereographic":
        p = {"f": R / (2 * math.tan(t / 2))}
    elif name == "orthographic":
        p = {"f": R / math.sin(min(t, math.pi / 2))}
    elif name == "kannala_brandt":
        k = {"k1": -0.02, "k2": 0.003, "k3": -0.0005, "k4": 0.0}
        td = t * (1 + k["k1"] * t**2 + k["k2"] * t**4 + k["k3"] * t**6)
        p = {"fx": R / td, "fy": R / td, **k}
    elif name == "paper_poly":
        # theta = a r + b r^3 with 85 % of theta_max carried by the linear term
        p = {"k1": 0.85 * t / R, "k2": 0.0, "k3": 0.15 * t / R**3, "k4": 0.0, "k5": 0.0,
             "c1": 1.0, "c2": 0.0, "c3": 0.0, "c4": 0.0}
    elif name == "ucm":
        xi = 0.9
        p = {"fx": R * (math.cos(t) + xi) / math.sin(t), "xi": xi}
        p["fy"] = p["fx"]
    elif name == "double_sphere":
        xi, a = -0.2, 0.6
        x, z = math.sin(t), math.cos(t)
        d2 = math.sqrt(x * x + (xi + z) ** 2)
        f = R * (a * d2 + (1 - a) * (xi + z)) / x
        p = {"fx": f, "fy": f, "xi": xi, "alpha": a}
    elif name == "ocamcalib":
        a0 = -0.62 * R
        a2 = (-R / math.tan(t) - a0) / R**2
        p = {"ss": [a0, 0.0, a2], "c": 1.0, "d": 0.0, "e": 0.0}
    else:  # pragma: no cover - every registered model has a preset
        raise LensSpecError(f"no preset for {name}")
    return cls(image_size, pp, fov_deg, p)


def preset_names() -> list[str]:
    return list(MODELS)


__all__ = ["preset", "preset_names"]
