"""Oracle curves of arbitrary families of parallel 3D lines (for the structure-constraint tests).

:func:`family_scene` places, for each direction, a grid of parallel lines
around the camera and images them exactly through a lens
(:func:`solvers.oracle.line_image`), so that scenes other than the box room
(a skewed third family, an Atlanta world, one plane's pair) have exact truth.
"""
from __future__ import annotations

import numpy as np

from core.geometry import euler_rotation, perpendicular_basis
from solvers.curves import CurveSet
from solvers.oracle import line_image


def family_scene(lens, directions, *, rotation_deg=(17.0, -23.0, 11.0), offsets=(-1.6, -0.8, 0.8, 1.6),
                 half_length=6.0, sigma_px=0.1, seed=0, min_points=20, plane=None):
    """Curves of parallel-line families seen through ``lens``.

    Parameters
    ----------
    lens : LensModel
    directions : (K, 3) world directions, one per family
    rotation_deg : camera orientation, ``R_world_from_cam`` = ``euler_rotation("zyx", reversed)``
    offsets : line offsets (world units) on each axis of the plane orthogonal to a direction
        (a grid of ``len(offsets)^2`` lines per family, none through the camera)
    half_length : half length of every line
    sigma_px : Gaussian pixel noise
    seed : noise seed
    min_points : shorter visible parts are dropped
    plane : (point, normal) or None
        Put every line in this plane instead (one plane's families: a board, a façade):
        lines through ``point + o * (normal x d)`` for each offset ``o``.

    Returns
    -------
    CurveSet
        Family label = index of the direction; the lens's image circle.
    """
    R = euler_rotation("zyx", tuple(rotation_deg)[::-1])
    rng = np.random.default_rng(seed)
    curves, fams = [], []
    for k, d in enumerate(np.asarray(directions, float)):
        d = d / np.linalg.norm(d)
        if plane is None:
            b1, b2 = perpendicular_basis(d[None])
            origins = [a * b1[0] + b * b2[0] for a in offsets for b in offsets]
        else:
            p, n = (np.asarray(v, float) for v in plane)
            e = np.cross(n / np.linalg.norm(n), d)
            origins = [p + o * e for o in np.linspace(min(offsets), max(offsets), 2 * len(offsets))]
        for o in origins:
            segs = [s for s in line_image(lens, R, np.zeros(3), o - half_length * d, o + half_length * d)
                    if len(s) >= min_points]
            if segs:
                c = np.concatenate(segs)
                curves.append(c + rng.normal(0.0, sigma_px, c.shape) if sigma_px > 0 else c)
                fams.append(k)
    return CurveSet(curves, np.array(fams, int), lens.image_size, lens.image_circle(),
                    meta={"source": "family_scene", "rotation_deg": list(rotation_deg)})
