"""The curves of a set packed once into one point array and an index (:class:`Packed`).

The great-circle objective (the paper's) and the Manhattan term (the
extension) evaluate the sphere geometry of :mod:`core.geometry` on these
arrays; :mod:`solvers.fit` minimises them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Packed:
    """All points of a curve set in one array.

    Attributes
    ----------
    u, v : (N,) float arrays
        Pixel coordinates of every point.
    idx : (N,) int array
        Curve index of each point (0..n_curves-1).
    n_curves : int
    families : (n_curves,) int array
    """

    u: np.ndarray
    v: np.ndarray
    idx: np.ndarray
    n_curves: int
    families: np.ndarray

    @classmethod
    def from_curves(cls, curves, max_points=None, seed=0):
        """Pack a :class:`CurveSet` (optionally keeping at most ``max_points`` per curve, evenly)."""
        pts, idx = [], []
        for i, c in enumerate(curves.curves):
            if max_points is not None and len(c) > max_points:
                c = c[np.round(np.linspace(0, len(c) - 1, max_points)).astype(int)]
            pts.append(c)
            idx.append(np.full(len(c), i))
        p = np.concatenate(pts) if pts else np.zeros((0, 2))
        return cls(p[:, 0].copy(), p[:, 1].copy(), np.concatenate(idx) if idx else np.zeros(0, int),
                   len(curves), np.asarray(curves.families, int))


