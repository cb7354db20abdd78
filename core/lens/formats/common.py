"""What the external formats share: the export target, the exact conversions into the
zoo's families, the field of view of an imported file.

An export *target* is one family of one tool's file (``kalibr`` ``ds``, ``colmap``
``FOV``, ...): the family's class (a zoo model, or a class of this package for a
family the zoo does not have), how to write a member of it, and which lenses it holds
exactly.  Fitting a lens the family does not hold exactly is the approximation floor's
job (:func:`solvers.floor.best_member`), done by the command line.
"""
from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from core.lens.base import LensModel, LensSpecError
from core.lens.classical import Equidistant, Equisolid, Orthographic, Stereographic
from core.lens.kannala_brandt import KannalaBrandt
from core.lens.ucm import DoubleSphere, UnifiedCamera

#: the largest field angle (rad) that code working on the normalised plane ``(x/z, y/z)`` handles
PLANE_THETA_MAX = math.pi / 2


@dataclass(frozen=True)
class Target:
    """One family of one tool's lens file, as an export target.

    Attributes
    ----------
    fmt : str
        The format (``opencv``, ``omnidir``, ``kalibr``, ``colmap``, ``ocamcalib``).
    variant : str
        The family inside the format (``ds``, ``OPENCV_FISHEYE``; empty where the
        format has one).
    family : type[LensModel]
        The class whose members the file holds (fit family of the conversion).
    owner : str
        The owner's code that reads the file, for messages.
    exact : callable
        ``exact(lens) -> member or None``: the member equal to ``lens`` where the
        family holds it exactly.
    write : callable
        ``write(member, path)``.
    suffixes : tuple of str
        File name endings the writer accepts.
    file_name : str
        The name ``harness calibrate --export`` gives it beside ``model.json``.
    plane : bool
        True where the owner's code projects through the normalised plane
        ``(x/z, y/z)``: it is faithful to 90 deg off axis (a 180 deg field) whatever
        the parameters hold.
    notes : callable
        ``notes(member) -> list of str``: extra lines of the export report.
    """

    fmt: str
    variant: str
    family: type
    owner: str
    exact: Callable
    write: Callable
    suffixes: tuple
    file_name: str
    plane: bool = False
    notes: Callable = field(default=lambda member: [])

    @property
    def label(self) -> str:
        return f"{self.fmt} {self.variant}".strip()

    def check_path(self, path) -> None:
        """LensSpecError unless ``path`` ends in one of :attr:`suffixes`."""
        if not os.fspath(path).lower().endswith(self.suffixes):
            raise LensSpecError(f"{self.label}: the output file must end in {', '.join(self.suffixes)}, "
                                f"got {os.fspath(path)}")


# -- exact conversions into the zoo's families ----------------------------------------------


def _same(cls, lens, params):
    return cls(lens.image_size, lens.principal_point, lens.fov_deg, params)


def kannala_brandt_of(lens: LensModel):
    """The Kannala–Brandt member equal to ``lens`` (KB itself, equidistant with ``k = 0``), or None."""
    if isinstance(lens, KannalaBrandt):
        return _same(KannalaBrandt, lens, lens.params)
    if isinstance(lens, Equidistant):
        return _same(KannalaBrandt, lens, {"fx": lens.f, "fy": lens.f})
    return None


def ucm_of(lens: LensModel):
    """The unified-camera member equal to ``lens``, or None.

    Stereographic is ``xi = 1`` with twice the focal length; a double sphere with
    ``xi = 0`` is the UCM in its alpha form: ``xi_u = alpha / (1 - alpha)``,
    ``f_u = f / (1 - alpha)``.
    """
    if isinstance(lens, UnifiedCamera):
        return _same(UnifiedCamera, lens, lens.params)
    if isinstance(lens, Stereographic):
        return _same(UnifiedCamera, lens, {"fx": 2 * lens.f, "fy": 2 * lens.f, "xi": 1.0})
    if isinstance(lens, DoubleSphere) and lens.xi == 0.0 and lens.alpha < 1.0:
        a = lens.alpha
        return _same(UnifiedCamera, lens, {"fx": lens.fx / (1 - a), "fy": lens.fy / (1 - a), "xi": a / (1 - a)})
    return None


def double_sphere_of(lens: LensModel):
    """The double-sphere member equal to ``lens``, or None.

    ``xi = 0`` is the UCM in its alpha form (``alpha = xi_u / (1 + xi_u)``,
    ``f = f_u / (1 + xi_u)``; stereographic ``alpha = 1/2``, orthographic
    ``alpha = 1``); ``xi = alpha = 1`` is equisolid with ``f = 2 f_equisolid``
    (the second sphere's distance is ``2 cos(theta / 2)``).
    """
    if isinstance(lens, DoubleSphere):
        return _same(DoubleSphere, lens, lens.params)
    if isinstance(lens, Equisolid):
        return _same(DoubleSphere, lens, {"fx": 2 * lens.f, "fy": 2 * lens.f, "xi": 1.0, "alpha": 1.0})
    if isinstance(lens, Orthographic):
        return _same(DoubleSphere, lens, {"fx": lens.f, "fy": lens.f, "xi": 0.0, "alpha": 1.0})
    u = ucm_of(lens)
    if u is None:
        return None
    s = 1.0 + u.xi
    return _same(DoubleSphere, lens, {"fx": u.fx / s, "fy": u.fy / s, "xi": 0.0, "alpha": u.xi / s})


# -- imports --------------------------------------------------------------------------------


def imported(cls, image_size, principal_point, params, fov_deg=None, path="", cap_deg=None):
    """The validated member of an imported file.

    ``fov_deg`` (the file's, when it records one) is used as given; without it
    the field of view is what the farthest image corner sees, capped at ``cap_deg``
    (180 for a file whose owner works on the normalised plane) and shrunk until
    the member is valid (monotonic, inside its domain).
    """
    if fov_deg is not None:
        try:
            return cls(image_size, principal_point, float(fov_deg), params)
        except LensSpecError as e:
            raise LensSpecError(f"{path}: {e}") from None
    probe = cls(image_size, principal_point, cls.max_fov_deg, params, check=False)
    w, h = probe.image_size
    u, v = np.meshgrid(np.linspace(-0.5, w - 0.5, 9), np.linspace(-0.5, h - 0.5, 9))
    d, ok = probe.rays(u.ravel(), v.ravel())
    th = np.arctan2(np.hypot(d[ok, 0], d[ok, 1]), d[ok, 2])
    fov = min(2 * math.degrees(float(np.max(th))) if len(th) else 180.0, cls.max_fov_deg)
    if cap_deg is not None:
        fov = min(fov, float(cap_deg))
    last = ""
    for s in (1.0, 0.99, 0.97, 0.94, 0.9, 0.85, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3):
        try:
            return cls(image_size, principal_point, math.floor(fov * s * 100) / 100, params)
        except LensSpecError as e:
            last = str(e)
    raise LensSpecError(f"{path}: no valid lens from the file's parameters ({last})")


def yaml_float(x) -> str:
    """A float as YAML 1.1 (PyYAML, Kalibr) reads it back as a float: always a '.' in the mantissa."""
    s = repr(float(x))
    if s in ("inf", "-inf", "nan"):
        return {"inf": ".inf", "-inf": "-.inf", "nan": ".nan"}[s]
    mant, _, exp = s.partition("e")
    if "." not in mant:
        mant += ".0"
    return mant + ("e" + exp if exp else "")
