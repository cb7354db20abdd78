"""The solvers' input: the images of straight 3D lines in one or several fisheye images of one camera.

A :class:`CurveSet` is what both the automatic line extraction and the oracle
(truth curves, optionally with noise and outliers) produce, and what every
solver consumes.  Curves of several photographs taken with one lens are
joined by :meth:`CurveSet.concat`: each curve keeps the index of its image
(``groups``) and families are relabelled per image, so that a family never
spans two images (the vanishing directions of different images are
unrelated: the camera turned between them).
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
    groups : (n,) int array
        Index of the image each curve was seen in (default all 0: one image).
        Curves of different groups share the lens, not the rotation.
    """

    curves: list
    families: np.ndarray
    image_size: tuple
    circle: tuple | None = None
    ids: list | None = None
    meta: dict = field(default_factory=dict)
    groups: np.ndarray | None = None

    def __post_init__(self):
        self.curves = [np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in self.curves]
        fam = np.full(len(self.curves), -1, int) if self.families is None else np.asarray(self.families, int)
        if fam.shape != (len(self.curves),):
            raise ValueError(f"families must have one label per curve ({len(self.curves)}), got {fam.shape}")
        self.families = fam
        grp = np.zeros(len(self.curves), int) if self.groups is None else np.asarray(self.groups, int)
        if grp.shape != (len(self.curves),):
            raise ValueError(f"groups must have one image index per curve ({len(self.curves)}), got {grp.shape}")
        self.groups = grp
        self.image_size = tuple(int(v) for v in self.image_size)

    def __len__(self):
        return len(self.curves)

    @property
    def n_points(self) -> int:
        return int(sum(len(c) for c in self.curves))

    def subset(self, idx) -> CurveSet:
        idx = list(idx)
        return CurveSet([self.curves[i] for i in idx], self.families[idx], self.image_size, self.circle,
                        None if self.ids is None else [self.ids[i] for i in idx], dict(self.meta),
                        self.groups[idx])

    def to_dict(self) -> dict:
        return {"image_size": list(self.image_size), "circle": None if self.circle is None else list(self.circle),
                "families": self.families.tolist(), "groups": self.groups.tolist(), "ids": self.ids, "meta": self.meta,
                "curves": [c.tolist() for c in self.curves]}

    @classmethod
    def from_dict(cls, d: dict) -> CurveSet:
        return cls(d["curves"], d.get("families"), d["image_size"],
                   None if d.get("circle") is None else tuple(d["circle"]), d.get("ids"), d.get("meta", {}),
                   d.get("groups"))

    @property
    def n_groups(self) -> int:
        """Number of images the curves come from (``max(groups) + 1``; 0 for no curves)."""
        return int(self.groups.max()) + 1 if len(self.groups) else 0

    @classmethod
    def concat(cls, sets) -> CurveSet:
        """The curves of several images of one camera as one set.

        Image ``k`` of ``sets`` becomes group ``k`` (a set that already holds
        several groups keeps them, shifted after the previous sets'); its
        family labels are shifted past every label used before, so equal
        labels never join curves of two images; -1 (no family) stays -1.
        The image size must agree; the circle is the first set's that has
        one (``meta["circles"]`` lists every set's), ``ids`` are kept when
        every set has them, ``meta["sets"]`` holds each set's meta.

        Parameters
        ----------
        sets : sequence of CurveSet

        Returns
        -------
        CurveSet
        """
        sets = list(sets)
        if not sets:
            raise ValueError("concat needs at least one CurveSet")
        size = sets[0].image_size
        if any(s.image_size != size for s in sets):
            raise ValueError(f"concat needs one image size, got {sorted({s.image_size for s in sets})}")
        curves, fams, groups = [], [], []
        f_off, g_off = 0, 0
        for s in sets:
            curves += s.curves
            fams.append(np.where(s.families >= 0, s.families + f_off, -1))
            groups.append(s.groups + g_off)
            f_off += int(s.families.max()) + 1 if np.any(s.families >= 0) else 0
            g_off += max(s.n_groups, 1)
        circle = next((s.circle for s in sets if s.circle is not None), None)
        ids = [i for s in sets for i in s.ids] if all(s.ids is not None for s in sets) else None
        meta = {"source": "concat", "circles": [None if s.circle is None else list(s.circle) for s in sets],
                "sets": [s.meta for s in sets]}
        return cls(curves, np.concatenate(fams), size, circle, ids, meta, np.concatenate(groups))

    def save(self, path):
        with open(path, "w") as fh:
            json.dump(self.to_dict(), fh)

    @classmethod
    def load(cls, path) -> CurveSet:
        with open(path) as fh:
            return cls.from_dict(json.load(fh))
