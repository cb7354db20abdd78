"""OpenCV fisheye ``K`` / ``D`` files (``cv2.fisheye``), any file ``cv2.FileStorage`` reads:
YAML, XML, JSON.

The family is :class:`~core.lens.kannala_brandt.KannalaBrandt` exactly (``theta_d =
theta (1 + k1 theta^2 + .. + k4 theta^8)``, pixel = ``K (theta_d cos phi, theta_d sin
phi)``; OpenCV's pixel convention is this project's).  The parameters hold any field
of view, but ``cv2.fisheye``'s own functions take ``theta = atan(r)`` of the normalised
point ``(x/z, y/z)``, so they handle rays up to 90 deg off axis only (a 180 deg field):
past that a ray is imaged as its mirror through the principal point.

``cv2`` is imported inside the functions: the bottom floor imports without it.
"""
from __future__ import annotations

import os

import numpy as np

from core.lens.base import LensModel, LensSpecError
from core.lens.formats.common import Target, kannala_brandt_of
from core.lens.kannala_brandt import KannalaBrandt

SUFFIXES = (".yml", ".yaml", ".xml", ".json")


def read_storage(path, names):
    """The nodes ``names`` of a ``cv2.FileStorage`` file: ``{name: (M, N) array, float or None}``."""
    import cv2

    fs = cv2.FileStorage(os.fspath(path), cv2.FILE_STORAGE_READ)
    try:
        if not fs.isOpened():
            raise LensSpecError(f"{path}: cv2.FileStorage cannot open it")
        out = {}
        for n in names:
            node = fs.getNode(n)
            if node.empty():
                out[n] = None
            elif node.isMap() or node.isSeq():
                m = node.mat()
                if m is None:
                    raise LensSpecError(f"{path}: {n} is not a matrix")
                out[n] = np.asarray(m, dtype=np.float64)
            else:
                out[n] = float(node.real())
        return out
    finally:
        fs.release()


def first(nodes, path, *names):
    """The first of ``names`` present in ``nodes`` (LensSpecError naming them when none is)."""
    for n in names:
        if nodes.get(n) is not None:
            return nodes[n]
    raise LensSpecError(f"{path}: no {' or '.join(names)} in the file")


def image_size_of(nodes, K):
    """``image_width`` / ``image_height`` of the file, else twice the principal point plus one."""
    w, h = nodes.get("image_width"), nodes.get("image_height")
    if w is None or h is None:
        return round(2 * K[0, 2] + 1), round(2 * K[1, 2] + 1)
    return int(w), int(h)


def read(path, fov_deg: float | None = None, image_size=None) -> LensModel:
    """Read OpenCV fisheye ``K`` and ``D`` (``camera_matrix`` / ``distortion_coefficients``
    also accepted) as a :class:`KannalaBrandt` model.

    ``image_width`` / ``image_height`` and ``fov_deg`` are read when present (the
    field of view defaults to 180 deg, what ``cv2.fisheye`` itself handles).
    """
    nodes = read_storage(path, ("K", "camera_matrix", "D", "distortion_coefficients", "image_width",
                                "image_height", "fov_deg"))
    K = np.asarray(first(nodes, path, "K", "camera_matrix"))
    D = np.asarray(first(nodes, path, "D", "distortion_coefficients")).ravel()
    if K.shape != (3, 3) or D.size != 4:
        raise LensSpecError(f"{path}: K must be 3x3 and D have 4 values, got {K.shape} and {D.size}")
    if image_size is None:
        image_size = image_size_of(nodes, K)
    if fov_deg is None:
        fov_deg = nodes.get("fov_deg") or 180.0
    return KannalaBrandt(image_size, (K[0, 2], K[1, 2]), fov_deg,
                         {"fx": K[0, 0], "fy": K[1, 1], "k1": D[0], "k2": D[1], "k3": D[2], "k4": D[3]})


def write_storage(path, image_size, fov_deg, entries) -> None:
    """Write ``image_width``, ``image_height``, ``fov_deg`` and the ``(name, value)`` entries with
    ``cv2.FileStorage`` (its format from the file name)."""
    import cv2

    fs = cv2.FileStorage(os.fspath(path), cv2.FILE_STORAGE_WRITE)
    if not fs.isOpened():
        raise LensSpecError(f"{path}: cv2.FileStorage cannot write it")
    fs.write("image_width", int(image_size[0]))
    fs.write("image_height", int(image_size[1]))
    fs.write("fov_deg", float(fov_deg))
    for k, v in entries:
        fs.write(k, v)
    fs.release()


def write(model: LensModel, path) -> None:
    """Write a :class:`KannalaBrandt` model as OpenCV ``K``, ``D`` (+ size, FOV)."""
    if model.name != "kannala_brandt":
        raise LensSpecError(f"only kannala_brandt models have an OpenCV fisheye form, not {model.name}")
    p = model.params
    K = np.array([[p["fx"], 0, model.principal_point[0]], [0, p["fy"], model.principal_point[1]], [0, 0, 1.0]])
    D = np.array([[p["k1"]], [p["k2"]], [p["k3"]], [p["k4"]]])
    write_storage(path, model.image_size, model.fov_deg, [("K", K), ("D", D)])


TARGET = Target("opencv", "", KannalaBrandt, "cv2.fisheye", kannala_brandt_of, write, SUFFIXES,
                "opencv_fisheye.yml", plane=True)
