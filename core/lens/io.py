"""Lens files: the project's JSON schema, and through :mod:`core.lens.formats` every
other tool's file the project reads and writes (OpenCV fisheye and omnidir K/D,
Kalibr camchains, COLMAP ``cameras.txt``, OCamCalib ``calib_results.txt``).

The JSON schema::

    {"model": "equidistant", "image_size": [w, h], "principal_point": [cx, cy],
     "fov_deg": 185.0, "params": {"f": 316.9}}
"""
from __future__ import annotations

import json
import os

from core.lens import formats
from core.lens.base import LensModel, LensSpecError
from core.lens.formats.ocamcalib import read as load_ocamcalib
from core.lens.formats.opencv import read as load_opencv_fisheye
from core.lens.formats.opencv import write as save_opencv_fisheye
from core.lens.registry import MODELS, get_model


def from_dict(d: dict) -> LensModel:
    """Build a model from its dict form (see the module docstring)."""
    if not isinstance(d, dict):
        raise LensSpecError(f"lens spec must be a JSON object, got {type(d).__name__}")
    if "model" not in d:
        raise LensSpecError("lens spec has no 'model' key")
    if d["model"] not in MODELS and d["model"] in formats.FAMILIES:
        return formats.FAMILIES[d["model"]].from_dict(d)
    return get_model(d["model"]).from_dict(d)


def load(path) -> LensModel:
    """Load a lens file: project JSON, or any file :func:`core.lens.formats.read` recognises
    (OCamCalib / COLMAP ``*.txt``, Kalibr / OpenCV ``*.yml/*.yaml``, OpenCV ``*.xml``, and
    OpenCV ``*.json``: one with ``K`` or ``camera_matrix`` and no ``model``).

    Raises LensSpecError with a one-line message for anything unreadable.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise LensSpecError(f"lens file not found: {path}")
    if os.path.splitext(path)[1].lower() in (".txt", ".yml", ".yaml", ".xml"):
        return formats.read(path)
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except json.JSONDecodeError as e:
        raise LensSpecError(f"{path}: not valid JSON: {e.msg} (line {e.lineno}, column {e.colno})") from None
    except UnicodeDecodeError:
        raise LensSpecError(f"{path}: not a lens file (binary data{_what_binary(path)}); lens files are "
                            "project JSON, OCamCalib/COLMAP .txt, Kalibr/OpenCV .yml/.yaml/.xml") from None
    except OSError as e:
        raise LensSpecError(f"{path}: cannot read: {e.strerror or e}") from None
    if isinstance(d, dict) and "model" not in d and ("K" in d or "camera_matrix" in d):
        return formats.read(path)
    try:
        return from_dict(d)
    except LensSpecError as e:
        raise LensSpecError(f"{path}: {e}") from None


#: the first bytes of the image files a lens file is most often confused with
_IMAGE_MAGIC = {b"\x89PNG": "PNG", b"\xff\xd8\xff": "JPEG", b"II*\x00": "TIFF", b"MM\x00*": "TIFF",
                b"v/1\x01": "OpenEXR", b"BM": "BMP", b"RIFF": "WebP"}


def _what_binary(path) -> str:
    """``': a PNG image'`` where the file starts as an image does, else ``''``."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(4)
    except OSError:
        return ""
    kind = next((k for m, k in _IMAGE_MAGIC.items() if head.startswith(m)), None)
    return f": a {kind} image" if kind else ""


def save(model: LensModel, path) -> None:
    """Write ``model`` as project JSON (atomically)."""
    path = os.fspath(path)
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(model.to_dict(), fh, indent=2)
        fh.write("\n")
    os.replace(tmp, path)


__all__ = ["from_dict", "load", "load_ocamcalib", "load_opencv_fisheye", "save", "save_opencv_fisheye"]
