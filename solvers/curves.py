"""The solvers' input: the images of straight 3D lines in one fisheye image.

A :class:`CurveSet` is what both the automatic line extraction and the oracle
(truth curves, optionally with noise and outliers) produce, and what every
solver consumes.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np


@dataclass
class CurveSet:
    """Curves in OpenCV pixel coordinates, one per straight 3D line.

    Attributes
    ----------
    curves : list of (N_i, 2) float64 arrays
        Points along the image of one straight line (ordered along it).
    families : (n,) int array
        Parallel-family label of each curve (curves whose 3D lines share a
        direction share a label); -1 where unknown.
    image_size : (w, h)
    circle : (cx, cy, R) or None
        The image circle, if known (from a circle finder or the truth).
    ids : list or None
        Truth line id of each curve (oracle mode), else None.
    meta : dict
        Free-form provenance (source, sigma, seed, ...).
    """

    curves: list
    families: np.ndarray
    image_size: tuple
    circle: tuple | None = None
    ids: list | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.curves = [np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in self.curves]
        fam = np.full(len(self.curves), -1, int) if self.families is None else np.asarray(self.families, int)
        if fam.shape != (len(self.curves),):
            raise ValueError(f"families must have one label per curve ({len(self.curves)}), got {fam.shape}")
        self.families = fam
        self.image_size = tuple(int(v) for v in self.image_size)

    def __len__(self):
        return len(self.curves)

    @property
    def n_points(self) -> int:
        return int(sum(len(c) for c in self.curves))

    def subset(self, idx) -> "CurveSet":
        idx = list(idx)
        return CurveSet([self.curves[i] for i in idx], self.families[idx], self.image_size, self.circle,
                        None if self.ids is None else [self.ids[i] for i in idx], dict(self.meta))

    def to_dict(self) -> dict:
        return {"image_size": list(self.image_size), "circle": None if self.circle is None else list(self.circle),
                "families": self.families.tolist(), "ids": self.ids, "meta": self.meta,
                "curves": [c.tolist() for c in self.curves]}

    @classmethod
    def from_dict(cls, d: dict) -> "CurveSet":
        return cls(d["curves"], d.get("families"), d["image_size"],
                   None if d.get("circle") is None else tuple(d["circle"]), d.get("ids"), d.get("meta", {}))

    def save(self, path):
        with open(path, "w") as fh:
            json.dump(self.to_dict(), fh)

    @classmethod
    def load(cls, path) -> "CurveSet":
        with open(path) as fh:
            return cls.from_dict(json.load(fh))
