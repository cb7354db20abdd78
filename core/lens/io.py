"""Lens files: the project's JSON schema, OCamCalib ``calib_results.txt``,
OpenCV fisheye K/D (any file ``cv2.FileStorage`` reads: YAML, JSON, XML).

The JSON schema::

    {"model": "equidistant", "image_size": [w, h], "principal_point": [cx, cy],
     "fov_deg": 185.0, "params": {"f": 316.9}}
"""
from __future__ import annotations

import json
import os

import numpy as np

from core.lens.base import LensModel, LensSpecError
from core.lens.kannala_brandt import KannalaBrandt
from core.lens.ocamcalib import OCamCalib
from core.lens.registry import get_model


def from_dict(d: dict) -> LensModel:
    """Build a model from its dict form (see the module docstring)."""
    if not isinstance(d, dict):
        raise LensSpecError(f"lens spec must be a JSON object, got {type(d).__name__}")
    if "model" not in d:
        raise LensSpecError("lens spec has no 'model' key")
    return get_model(d["model"]).from_dict(d)


def load(path) -> LensModel:
    """Load a lens file: project JSON, OCamCalib ``*.txt``, or OpenCV ``*.yml/*.yaml/*.xml``.

    Raises LensSpecError with a one-line message for anything unreadable.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise LensSpecError(f"lens file not found: {path}")
    ext = os.path.splitext(path)[1].lower()
    if ext == ".txt":
        return load_ocamcalib(path)
    if ext in (".yml", ".yaml", ".xml"):
        return load_opencv_fisheye(path)
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except json.JSONDecodeError as e:
        raise LensSpecError(f"{path}: not valid JSON: {e.msg} (line {e.lineno}, column {e.colno})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise LensSpecError(f"{path}: cannot read: {e}") from None
    if isinstance(d, dict) and "model" not in d and ("K" in d or "camera_matrix" in d):
        return load_opencv_fisheye(path)
    try:
        return from_dict(d)
    except LensSpecError as e:
        raise LensSpecError(f"{path}: {e}") from None


def save(model: LensModel, path) -> None:
    """Write ``model`` as project JSON (atomically)."""
    path = os.fspath(path)
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(model.to_dict(), fh, indent=2)
        fh.write("\n")
    os.replace(tmp, path)


def load_ocamcalib(path, fov_deg: float | None = None) -> LensModel:
    """Read an OCamCalib ``calib_results.txt`` as an :class:`OCamCalib` model.

    The file holds, each after a ``#`` comment: ``n a0 a1 ...`` (ss),
    ``n p0 p1 ...`` (invpol, ignored: projection is solved exactly), the
    centre ``row col`` (0-based), the affine ``c d e`` and ``height width``.
    ``fov_deg`` defaults to what the farthest image corner sees.
    """

    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            rows = [ln.split() for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
        nums = [[float(x) for x in r] for r in rows]
        ss = nums[0][1:1 + int(nums[0][0])]
        xc, yc = nums[2][:2]
        c, d, e = nums[3][:3]
        h, w = (int(round(x)) for x in nums[4][:2])
    except (OSError, ValueError, IndexError) as err:
        raise LensSpecError(f"{path}: not an OCamCalib calib_results file ({err})") from None
    pp = (yc, xc)
    if fov_deg is None:
        fov_deg = OCamCalib.largest_monotonic_fov(ss, (w, h), pp, c, d, e)
    return OCamCalib((w, h), pp, fov_deg, {"ss": ss, "c": c, "d": d, "e": e})


def load_opencv_fisheye(path, fov_deg: float | None = None, image_size=None) -> LensModel:
    """Read OpenCV fisheye ``K`` and ``D`` (``camera_matrix`` /
    ``distortion_coefficients`` also accepted) as a :class:`KannalaBrandt` model.

    ``image_width``/``image_height`` and ``fov_deg`` are read when present.
    """
    import cv2

    fs = cv2.FileStorage(os.fspath(path), cv2.FILE_STORAGE_READ)
    try:
        if not fs.isOpened():
            raise LensSpecError(f"{path}: cv2.FileStorage cannot open it")

        def mat(*names):
            for n in names:
                node = fs.getNode(n)
                if not node.empty():
                    m = node.mat()
                    if m is None:
                        raise LensSpecError(f"{path}: {n} is not a matrix")
                    return np.asarray(m, dtype=np.float64)
            raise LensSpecError(f"{path}: no {' or '.join(names)} in the file")

        def num(name):
            node = fs.getNode(name)
            return None if node.empty() else node.real()

        K = mat("K", "camera_matrix")
        D = mat("D", "distortion_coefficients").ravel()
        if K.shape != (3, 3) or D.size != 4:
            raise LensSpecError(f"{path}: K must be 3x3 and D have 4 values, got {K.shape} and {D.size}")
        if image_size is None:
            w, h = num("image_width"), num("image_height")
            if w is None or h is None:
                image_size = (int(round(2 * K[0, 2] + 1)), int(round(2 * K[1, 2] + 1)))
            else:
                image_size = (int(w), int(h))
        if fov_deg is None:
            fov_deg = num("fov_deg") or 180.0
    finally:
        fs.release()
    return KannalaBrandt(image_size, (K[0, 2], K[1, 2]), fov_deg,
                         {"fx": K[0, 0], "fy": K[1, 1], "k1": D[0], "k2": D[1], "k3": D[2], "k4": D[3]})


def save_opencv_fisheye(model: LensModel, path) -> None:
    """Write a :class:`KannalaBrandt` model as OpenCV ``K``, ``D`` (+ size, FOV)."""
    import cv2

    if model.name != "kannala_brandt":
        raise LensSpecError(f"only kannala_brandt models have an OpenCV fisheye form, not {model.name}")
    p = model.params
    K = np.array([[p["fx"], 0, model.principal_point[0]], [0, p["fy"], model.principal_point[1]], [0, 0, 1.0]])
    D = np.array([[p["k1"]], [p["k2"]], [p["k3"]], [p["k4"]]])
    fs = cv2.FileStorage(os.fspath(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", int(model.image_size[0]))
    fs.write("image_height", int(model.image_size[1]))
    fs.write("fov_deg", float(model.fov_deg))
    fs.write("K", K)
    fs.write("D", D)
    fs.release()


__all__ = ["from_dict", "load", "save", "load_ocamcalib", "load_opencv_fisheye", "save_opencv_fisheye"]
