"""Drawing extracted curves over their image, one colour per family."""
from __future__ import annotations

import cv2
import numpy as np

from solvers.circle import to_grey
from solvers.curves import CurveSet

_PALETTE = [(0, 0, 255), (0, 200, 0), (255, 80, 0), (0, 200, 255), (255, 0, 255), (255, 255, 0),
            (0, 128, 255), (128, 0, 255)]


def draw_curves(image, curves: CurveSet, thickness=1) -> np.ndarray:
    """BGR uint8 image with the curves drawn over it, one colour per family (grey: none)."""
    g = to_grey(image)
    vis = cv2.cvtColor((np.clip(g, 0, 1) * 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    vis = (vis * 0.6).astype(np.uint8)
    if curves.circle is not None:
        cx, cy, R = curves.circle
        cv2.circle(vis, (int(round(cx * 16)), int(round(cy * 16))), int(round(R * 16)), (90, 90, 90), 1,
                   cv2.LINE_AA, shift=4)
    for c, f in zip(curves.curves, curves.families):
        col = (160, 160, 160) if f < 0 else _PALETTE[f % len(_PALETTE)]
        q = np.round(c * 16).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(vis, [q], False, col, thickness, cv2.LINE_AA, shift=4)
    return vis
