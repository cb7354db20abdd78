"""Lens files of other tools, one module per format: export targets and readers.

==========  ===================================  =============================================
format      file                                 families (``variant``)
==========  ===================================  =============================================
opencv      ``cv2.fisheye`` K, D (FileStorage)   Kannala–Brandt
omnidir     ``cv2.omnidir`` K, D, xi             Mei + radial-tangential (:class:`Omnidir`)
kalibr      camchain YAML                        ds, eucm, omni-radtan, pinhole-equi
colmap      ``cameras.txt``                      OPENCV_FISHEYE, SIMPLE_RADIAL_FISHEYE,
                                                 RADIAL_FISHEYE, THIN_PRISM_FISHEYE, FOV
ocamcalib   ``calib_results.txt``                OCamCalib (with world2cam's ``invpol``)
==========  ===================================  =============================================

:func:`target` names the export target of a format (and variant); :func:`read`
reads any of these files (``core.lens.load`` calls it for every file that is not
the project's JSON).  The families the zoo lacks (:data:`FAMILIES`) are
:class:`~core.lens.base.LensModel` classes like the zoo's, not registered as zoo
models (they are not rendered nor fitted to lines): a file of theirs loads as one,
and their project JSON loads too.
"""
from __future__ import annotations

import os

from core.lens.base import LensModel, LensSpecError
from core.lens.formats import colmap, kalibr, ocamcalib, omnidir, opencv
from core.lens.formats.colmap import FOVCamera, RadialFisheye, SimpleRadialFisheye, ThinPrismFisheye
from core.lens.formats.common import Target
from core.lens.formats.kalibr import EUCM
from core.lens.formats.omnidir import Omnidir

FORMATS = ("opencv", "omnidir", "kalibr", "colmap", "ocamcalib")
#: the variant of a format with several families when none is named
DEFAULT_VARIANT = {"kalibr": "ds", "colmap": "OPENCV_FISHEYE"}
VARIANTS = {"kalibr": kalibr.MODELS, "colmap": colmap.MODELS}
#: the families of the formats that the zoo does not have, by name
FAMILIES = {c.name: c for c in (Omnidir, EUCM, SimpleRadialFisheye, RadialFisheye, ThinPrismFisheye, FOVCamera)}


def target(fmt: str, variant: str | None = None) -> Target:
    """The export target of format ``fmt`` (and ``variant`` for kalibr / colmap); LensSpecError otherwise."""
    if fmt not in FORMATS:
        raise LensSpecError(f"unknown export format {fmt!r}; valid: {', '.join(FORMATS)}")
    if fmt not in VARIANTS:
        if variant:
            raise LensSpecError(f"{fmt} has one family; no variant ({variant!r}) to choose")
        return {"opencv": opencv.TARGET, "omnidir": omnidir.TARGET, "ocamcalib": ocamcalib.TARGET}[fmt]
    v = variant or DEFAULT_VARIANT[fmt]
    if fmt == "colmap":
        v = v.upper()
    table = kalibr.TARGETS if fmt == "kalibr" else colmap.TARGETS
    if v not in table:
        raise LensSpecError(f"unknown {fmt} model {v!r}; valid: {', '.join(VARIANTS[fmt])}")
    return table[v]


def _text(path):
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            return fh.read()
    except OSError as e:
        raise LensSpecError(f"{path}: cannot read: {e}") from None


def _storage(path, fov_deg):
    """An OpenCV FileStorage file: omnidir where it has ``xi``, else cv2.fisheye."""
    if opencv.read_storage(path, ("xi",))["xi"] is not None:
        return omnidir.read(path, fov_deg)
    return opencv.read(path, fov_deg)


def read(path, fov_deg: float | None = None) -> LensModel:
    """Read a lens file of another tool, by its name and content.

    ``.txt``: COLMAP ``cameras.txt`` (a model name in the first data line), else
    OCamCalib ``calib_results.txt``; ``.yml`` / ``.yaml``: a Kalibr camchain (a
    ``camera_model:`` key), else OpenCV FileStorage; ``.xml`` / ``.json``: OpenCV
    FileStorage.  A FileStorage file with ``xi`` is ``cv2.omnidir``'s, else
    ``cv2.fisheye``'s.
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext == ".txt":
        return colmap.read(path, fov_deg) if colmap.is_cameras_txt(_text(path)) else ocamcalib.read(path, fov_deg)
    if ext in (".yml", ".yaml") and kalibr.is_camchain(_text(path)):
        return kalibr.read(path, fov_deg)
    if ext in (".yml", ".yaml", ".xml", ".json"):
        return _storage(path, fov_deg)
    raise LensSpecError(f"{path}: unknown lens file type {ext or '(none)'}; expected .json, .txt, .yml, .yaml "
                        f"or .xml")


__all__ = ["DEFAULT_VARIANT", "EUCM", "FAMILIES", "FORMATS", "VARIANTS", "FOVCamera", "Omnidir", "RadialFisheye",
           "SimpleRadialFisheye", "Target", "ThinPrismFisheye", "read", "target"]
