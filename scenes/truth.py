"""Ground truth of a render: per-pixel sensor rays, visible line curves, board corners.

Pure numpy except where a Mitsuba scene is passed in (``mi``, ``mscene``):
the rays come from the scene's own sensor and visibility from ray casts into
the same scene that was rendered.
"""
from __future__ import annotations

import numpy as np

from scenes.geometry import Scene


def sensor_ray_map(mi, mscene, size, R_world_from_cam, crop=None):
    """Rays at all pixel centres from the scene's sensor (camera frame, float32) and depth."""
    import drjit as dr
    w, h = size
    x0, y0, cw, ch = crop if crop is not None else (0, 0, w, h)
    # every film pixel, expressed as the crop-relative position sample the sensor expects
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pos = mi.Point2f(((uu.ravel() + 0.5 - x0) / cw).astype(np.float32),
                     ((vv.ravel() + 0.5 - y0) / ch).astype(np.float32))
    sensor = mscene.sensors()[0]
    n = w * h
    ray, weight = sensor.sample_ray(mi.Float(np.zeros(n, np.float32)), mi.Float(np.full(n, 0.5, np.float32)),
                                    pos, mi.Point2f(0.5, 0.5))
    si = mscene.ray_intersect(ray)
    d = np.stack([np.array(ray.d.x), np.array(ray.d.y), np.array(ray.d.z)], 1).astype(np.float64)
    wv = np.array(weight.x if hasattr(weight, "x") else weight).ravel()
    valid = np.broadcast_to(wv > 0, (n,)).copy()
    t = np.array(si.t, dtype=np.float64)
    dr.sync_thread()
    dcam = d @ np.asarray(R_world_from_cam, float)          # R^T d
    dcam[~valid] = np.nan
    depth = np.where(valid & np.isfinite(t), t, np.nan)
    return (dcam.reshape(h, w, 3).astype(np.float32), valid.reshape(h, w),
            depth.reshape(h, w).astype(np.float32))


def occluded(mi, mscene, centre, points, rel_eps=1e-4):
    """True where the segment from ``centre`` to a world point hits something first."""
    import drjit as dr
    v = np.asarray(points, float) - np.asarray(centre, float)
    dist = np.linalg.norm(v, axis=1)
    d = v / dist[:, None]
    o = np.broadcast_to(np.asarray(centre, np.float32), d.shape)
    ray = mi.Ray3f(mi.Point3f(*[o[:, i].astype(np.float32) for i in range(3)]),
                   mi.Vector3f(*[d[:, i].astype(np.float32) for i in range(3)]))
    ray.maxt = mi.Float((dist * (1 - rel_eps) - rel_eps).astype(np.float32))
    hit = np.array(mscene.ray_intersect_preliminary(ray).is_valid())
    dr.sync_thread()
    return hit


def project_world(lens, R, c, P):
    """Project world points through a posed lens: (pixels (N, 2), valid)."""
    return lens.project((np.asarray(P, float) - c) @ R)


def sample_line_curves(project, P0, P1, max_step=1.0, n0=129, max_iter=30, bounds=None,
                       max_points=4_000_000):
    """Points on 3D segments ``(P0[i], P1[i])`` whose projections are <= ``max_step``
    px apart wherever both neighbours are valid, refined at visibility changes.

    ``project(P (N, 3)) -> (px (N, 2), valid (N,))``; all segments are refined
    together (one projection per iteration).  With ``bounds = (w, h)`` only
    intervals whose chord's bounding box meets the image (2 px margin) are
    refined (a perspective projection runs off to infinity).  Returns a list
    of ``(lam (n,), px (n, 2), valid (n,))`` per segment, sorted along it.
    """
    P0, P1 = np.asarray(P0, float).reshape(-1, 3), np.asarray(P1, float).reshape(-1, 3)
    m = len(P0)
    lid = np.repeat(np.arange(m), n0)
    lam = np.tile(np.linspace(0.0, 1.0, n0), m)
    for _ in range(max_iter + 1):
        order = np.lexsort((lam, lid))
        lid, lam = lid[order], lam[order]
        px, ok = project(P0[lid] + lam[:, None] * (P1 - P0)[lid])
        same = lid[:-1] == lid[1:]
        step = np.hypot(*np.diff(px, axis=0).T)
        both = ok[:-1] & ok[1:]
        long_ = both & ~(step <= max_step)
        if bounds is not None:
            w, h = bounds
            lo, hi = np.minimum(px[:-1], px[1:]), np.maximum(px[:-1], px[1:])
            long_ &= (hi[:, 0] >= -2.5) & (lo[:, 0] <= w + 1.5) & (hi[:, 1] >= -2.5) & (lo[:, 1] <= h + 1.5)
        bad = same & (long_ | ((ok[:-1] != ok[1:]) & (np.diff(lam) > 1e-7)))
        if not np.any(bad) or _ == max_iter:
            break
        if len(lam) + int(bad.sum()) > max_points:
            raise RuntimeError(f"line sampling needs more than {max_points} points")
        lam = np.concatenate([lam, 0.5 * (lam[:-1][bad] + lam[1:][bad])])
        lid = np.concatenate([lid, lid[:-1][bad]])
    cuts = np.searchsorted(lid, np.arange(m + 1))
    return [(lam[a:b], px[a:b], ok[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]


def _runs(mask):
    """(start, stop) index pairs of the runs of True in a 1-D mask."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    dm = np.diff(m)
    return list(zip(np.nonzero(dm == 1)[0], np.nonzero(dm == -1)[0]))


def line_truth(mi, mscene, scene: Scene, project, centre, image_size, max_step=1.0):
    """Every line of the scene with its visible image polylines (``segments``).

    A sample is visible when it projects inside the image (and the field of
    view) and the segment from the camera centre to its 3D point hits
    nothing first (one batched ray cast for all lines).
    """
    w, h = image_size
    samples = []
    if not scene.lines:
        return []
    P0 = np.array([Ln["p0"] for Ln in scene.lines], float)
    P1 = np.array([Ln["p1"] for Ln in scene.lines], float)
    for p0, p1, (lam, px, ok) in zip(P0, P1, sample_line_curves(project, P0, P1, max_step,
                                                                  bounds=image_size)):
        inside = ok & (px[:, 0] >= -0.5) & (px[:, 0] <= w - 0.5) & (px[:, 1] >= -0.5) & (px[:, 1] <= h - 0.5)
        samples.append((p0, p1, lam, px, inside))
    pts = [p0 + lam[m][:, None] * (p1 - p0) for p0, p1, lam, _, m in samples]
    allp = np.concatenate(pts) if pts else np.zeros((0, 3))
    hidden = occluded(mi, mscene, centre, allp) if len(allp) else np.zeros(0, bool)
    out, k = [], 0
    for Ln, (p0, p1, lam, px, inside) in zip(scene.lines, samples):
        vis = inside.copy()
        n = int(inside.sum())
        vis[inside] = ~hidden[k:k + n]
        k += n
        # a jump longer than the sampling allows is a seam of a panorama: split there
        if len(px) > 1:
            jump = np.r_[np.hypot(*np.diff(px, axis=0).T) > 4 * max_step, False]
            vis_split = vis & ~np.r_[False, jump[:-1]]
        else:
            vis_split = vis
        segs = [px[a:b].round(5).tolist() for a, b in _runs(vis_split) if b - a >= 2]
        out.append({"id": Ln["id"], "family": Ln["family"], "p0": p0.tolist(),
                    "p1": p1.tolist(), "segments": segs,
                    **{k: Ln[k] for k in ("kind", "group") if k in Ln}})   # the lit scenes' lines
    return out


def board_truth(boards, project, mi, mscene, centre, size):
    """Checker boards with their inner corners projected (``corners_px``, NaN -> None) and
    ``corners_visible`` (inside the image and not occluded)."""
    out = []
    w, h = size
    for b in boards:
        P = np.asarray(b["corners_world"], float)
        px, ok = project(P)
        ok = ok & (px[:, 0] >= -0.5) & (px[:, 0] <= w - 0.5) & (px[:, 1] >= -0.5) & (px[:, 1] <= h - 0.5)
        if np.any(ok):
            ok[ok] = ~occluded(mi, mscene, centre, P[ok])
        px = np.where(ok[:, None], px, np.nan)
        out.append({**b, "corners_px": [[None if not np.isfinite(x) else float(x) for x in p] for p in px],
                    "corners_visible": ok.tolist()})
    return out
