"""A camera's reference lens refitted to its published board corners, with outliers rejected.

A published calibration is a lens fitted to checkerboard corners; where those
corners are published too (``../shared/data/real``: the urban camera's eleven
views, the 190 deg set's seven), refitting them gives a second reference to
score line-based results against, and a per-view board residual that says how
well the published corners themselves fit one lens.  The fit is the textbook
one: each view's board pose (6 parameters) and the lens's parameters and
principal point together, by least squares on the angle between each corner's
ray and the direction of its board point; corners further than
:data:`REJECT_SIGMA` robust standard deviations from the fit are rejected and
the fit repeated until no corner changes side.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from core.errors import UsageError
from core.lens import LensModel

#: a corner further than this many robust sigmas (1.4826 MAD of the pixel residuals) is an outlier
REJECT_SIGMA = 3.0
#: rounds of rejection and refit at most
MAX_ROUNDS = 8


@dataclass
class BoardView:
    """One view of a planar board: board points ``(N, 3)`` (z = 0, metres) and their pixels ``(N, 2)``."""

    index: int
    board: np.ndarray
    pixels: np.ndarray


@dataclass
class ReferenceFit:
    """The refitted lens, the board poses and every corner's residual.

    Attributes
    ----------
    lens : LensModel
        The lens fitted to the inlier corners (checked: it can project).
    rotations, translations : list of (3, 3) and (3,) arrays
        Camera-from-board pose of each view.
    residual_px : list of (N_v,) arrays
        Reprojection error of every corner of each view (px), outliers included.
    inlier : list of (N_v,) bool arrays
    rms_px : float
        RMS reprojection error of the inliers.
    per_view_rms_px : list of float
        Inlier RMS per view (NaN for a view without inliers).
    rounds : int
        Rejection rounds run.
    """

    lens: LensModel
    rotations: list
    translations: list
    residual_px: list
    inlier: list
    rms_px: float
    per_view_rms_px: list
    rounds: int
    views: list = field(repr=False, default_factory=list)

    @property
    def n_corners(self) -> int:
        return int(sum(len(r) for r in self.residual_px))

    @property
    def n_inliers(self) -> int:
        return int(sum(int(m.sum()) for m in self.inlier))

    def to_dict(self) -> dict:
        return {"lens": self.lens.to_dict(), "rms_px": self.rms_px, "n_corners": self.n_corners,
                "n_inliers": self.n_inliers, "rounds": self.rounds,
                "per_view_rms_px": [None if not math.isfinite(v) else float(v) for v in self.per_view_rms_px]}


def read_corners(path, scale=1e-3) -> list[BoardView]:
    """Board views from a corners CSV (``view, corner, x_img_matlab, y_img_matlab, X, Y, Z``).

    Pixels are MATLAB's 1-based coordinates, turned into OpenCV's (minus 1);
    the board coordinates are multiplied by ``scale`` (millimetres to metres).
    """
    rows = []
    try:
        with open(path, newline="", encoding="utf-8") as f:
            for rec in csv.reader(line for line in f if line.strip() and not line.startswith("#")):
                rows.append([float(v) for v in rec[:7]])
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise UsageError(f"cannot read board corners from {path}: {e}") from None
    if not rows:
        raise UsageError(f"no board corners in {path}")
    a = np.asarray(rows)
    views = []
    for v in np.unique(a[:, 0]).astype(int):
        s = a[a[:, 0] == v]
        views.append(BoardView(int(v), s[:, 4:7] * scale, s[:, 2:4] - 1.0))
    return views


def _pose_from_rays(rays, board):
    """Camera-from-board pose of a planar board from the rays of its points (homography DLT)."""
    X, Y = board[:, 0], board[:, 1]
    d = rays
    z, o = np.zeros_like(X), np.ones_like(X)
    # d x (H p) = 0, two independent rows per point, H's 9 entries row-major
    r1 = np.stack([z, z, z, -d[:, 2] * X, -d[:, 2] * Y, -d[:, 2], d[:, 1] * X, d[:, 1] * Y, d[:, 1]], 1)
    r2 = np.stack([d[:, 2] * X, d[:, 2] * Y, d[:, 2], z, z, z, -d[:, 0] * X, -d[:, 0] * Y, -d[:, 0]], 1)
    A = np.concatenate([r1, r2])
    H = np.linalg.eigh(A.T @ A)[1][:, 0].reshape(3, 3)
    h1, h2, h3 = H[:, 0], H[:, 1], H[:, 2]
    lam = 2.0 / (np.linalg.norm(h1) + np.linalg.norm(h2))
    if np.mean((lam * (H @ np.stack([X, Y, o]))).T * d) < 0:
        lam = -lam
    r1v, r2v = lam * h1, lam * h2
    U, _, Vt = np.linalg.svd(np.stack([r1v, r2v, np.cross(r1v, r2v)], 1))
    Rm = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return Rm, lam * h3


def _rays(lens, pixels):
    """Unit rays of ``pixels`` by the lens's formula alone (beyond its field of view too); NaN outside
    the model's domain."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        d, ok = lens.rays(pixels[:, 0], pixels[:, 1])
        d = _unit(np.asarray(d, float))
    return np.where(np.asarray(ok, bool)[:, None], d, np.nan)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class _Problem:
    """The joint least-squares problem: lens vector, principal point, then 6 pose parameters a view."""

    def __init__(self, start: LensModel, views):
        self.cls = type(start)
        self.size = start.image_size
        self.fov = start.fov_deg
        self.scale = max(self.size)
        self.views = views
        self.n_lens = len(start.to_vector(self.scale))

    def pack(self, lens, poses):
        x = [lens.to_vector(self.scale), np.asarray(lens.principal_point, float) / self.scale]
        x += [np.r_[Rotation.from_matrix(R).as_rotvec(), t] for R, t in poses]
        return np.concatenate(x)

    def lens(self, x, check=False):
        pp = tuple(x[self.n_lens:self.n_lens + 2] * self.scale)
        return self.cls.from_vector(x[:self.n_lens], self.size, pp, self.scale, fov_deg=self.fov, check=check)

    def poses(self, x):
        p = x[self.n_lens + 2:].reshape(-1, 6)
        return [(Rotation.from_rotvec(q[:3]).as_matrix(), q[3:]) for q in p]

    def residuals(self, x, masks):
        """Each inlier corner's ray against its board point's direction: two tangent components (rad)."""
        lens = self.lens(x)
        out = []
        for (R, t), v, m in zip(self.poses(x), self.views, masks):
            d = _rays(lens, v.pixels[m])
            p = _unit(v.board[m] @ R.T + t)
            # the components of d - p in the tangent plane at p (their norm ~ the angle between them)
            e1 = _unit(np.cross(p, np.array([0.0, 1.0, 0.0])))
            e2 = np.cross(p, e1)
            diff = np.nan_to_num(d - p, nan=1.0, posinf=1.0, neginf=1.0)
            out.append(np.concatenate([(diff * e1).sum(1), (diff * e2).sum(1)]))
        return np.concatenate(out)


def fit_reference(views, start: LensModel, *, reject_sigma=REJECT_SIGMA, max_rounds=MAX_ROUNDS,
                  min_corners=6) -> ReferenceFit:
    """Refit ``views``' corners with the family of ``start`` (its members, principal point free).

    Parameters
    ----------
    views : list of BoardView
        The published corners (:func:`read_corners`).
    start : LensModel
        Starting lens (the published calibration itself, or any lens near it); its family is fitted
        and its field of view kept.
    reject_sigma : float
        Outlier threshold in robust sigmas of the pixel residuals.
    max_rounds : int
        Rejection rounds at most.
    min_corners : int
        A view keeps at least this many inliers (its best ones) so that its pose stays determined.

    Returns
    -------
    ReferenceFit
    """
    if len(views) < 2:
        raise UsageError(f"a reference fit needs at least two board views, got {len(views)}")
    prob = _Problem(start, views)
    poses = [_pose_from_rays(_rays(start, v.pixels), v.board) for v in views]
    x = prob.pack(start, poses)
    masks = [np.ones(len(v.pixels), bool) for v in views]
    rounds = 0
    for rounds in range(1, max_rounds + 1):
        sol = least_squares(prob.residuals, x, args=(masks,), method="trf", x_scale="jac")
        x = sol.x
        res = _pixel_residuals(prob, x)
        allr = np.concatenate(res)
        inl = np.concatenate(masks)
        sigma = 1.4826 * np.median(np.abs(allr[inl])) if inl.any() else np.inf
        new = [r <= reject_sigma * max(sigma, 1e-6) for r in res]
        for k, (r, m) in enumerate(zip(res, new)):
            if m.sum() < min_corners:
                keep = np.argsort(r)[:min_corners]
                new[k] = np.zeros(len(r), bool)
                new[k][keep] = True
        if all(np.array_equal(a, b) for a, b in zip(new, masks)):
            break
        masks = new
    lens = prob.lens(x, check=True)
    inl = np.concatenate(masks)
    per_view = [float(np.sqrt(np.mean(r[m] ** 2))) if m.any() else float("nan") for r, m in zip(res, masks)]
    Rs, ts = zip(*prob.poses(x))
    return ReferenceFit(lens, list(Rs), list(ts), res, masks, float(np.sqrt(np.mean(allr[inl] ** 2))),
                        per_view, rounds, list(views))


def _pixel_residuals(prob, x):
    """Every corner's reprojection error (px) at ``x``, through the checked lens's projection."""
    lens = prob.lens(x, check=True)
    out = []
    for (R, t), v in zip(prob.poses(x), prob.views):
        px, ok = lens.project(v.board @ R.T + t)
        e = np.hypot(*(np.asarray(px, float) - v.pixels).T)
        out.append(np.where(ok & np.isfinite(e), e, np.inf))
    return out


def board_residuals(lens: LensModel, views) -> list[float]:
    """Per-view RMS reprojection error (px) of ``views`` at a fixed ``lens``, each view's pose fitted alone
    (how well one lens explains each photo's board); infinite for a view with a corner the lens has no
    ray for."""
    out = []
    for v in views:
        prob = _Problem(lens, [v])
        rays = _rays(lens, v.pixels)
        if not np.isfinite(rays).all():
            out.append(float("inf"))
            continue
        R, t = _pose_from_rays(rays, v.board)
        x0 = prob.pack(lens, [(R, t)])
        nl = prob.n_lens + 2
        mask = [np.ones(len(v.pixels), bool)]

        def fun(q):
            return prob.residuals(np.r_[x0[:nl], q], mask)
        q = least_squares(fun, x0[nl:], method="trf").x
        r = _pixel_residuals(prob, np.r_[x0[:nl], q])[0]
        out.append(float(np.sqrt(np.mean(r ** 2))))
    return out

