"""Sphere geometry, the bottom floor's one definition of each.

* Rotations: :func:`rotation` about one axis and :func:`euler_rotation`, a
  product of those (one convention, stated in :func:`rotation`),
  :func:`best_rotation` (Kabsch), :func:`nearest_rotation`.
* Great circles: a straight 3D line seen from the camera centre is a great
  circle of the unit sphere.  Per curve the circle's pole ``n`` is the
  eigenvector of the smallest eigenvalue of the scatter ``sum p p^T`` of its
  sphere points, and a point's spherical distance to the circle is
  ``asin(|p . n|)`` (:func:`great_circle_residuals`).
* Vanishing directions: the direction of a family of parallel lines is
  orthogonal to every pole of the family (:func:`vanishing_directions`);
  ``asin(|v_a . v_b|)`` is the residual of their orthogonality
  (:func:`orthogonality_residuals`).
* :func:`cross`: the cross product of rows (``np.cross``'s arithmetic without its overhead,
  which dominated the fit's many small calls).
* Angles: :func:`ray_angle` between unit rays, :func:`field_angle` from the
  axis, :func:`disc_grid` (pixels inside an image circle), :data:`ARCMIN` (radians ->
  arcminutes), :func:`rms_arcmin`.

Pure numpy, vectorised over curves (batched ``eigh``).
"""
from __future__ import annotations

import math

import numpy as np

ARCMIN = 60.0 * 180.0 / np.pi  #: radians -> arcminutes


def cross(a, b, axis=-1):
    """Cross product of 3-vectors along ``axis`` (-1 or a non-negative axis) of ``a`` and ``b``, broadcast.

    The same products and differences as ``np.cross`` (the results are bitwise equal) without its axis
    shuffling and checks, most of ``np.cross``'s time on the fit's small arrays.
    """
    a, b = np.asarray(a), np.asarray(b)
    if axis == -1:
        def at(x, i):
            return x[..., i]
    else:
        def at(x, i):
            return x[(slice(None),) * axis + (i,)]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), np.result_type(a, b))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        o = at(out, i)
        np.multiply(at(a, j), at(b, k), out=o)
        o -= at(a, k) * at(b, j)
    return out


def rotation(axis, angle) -> np.ndarray:
    """The active rotation by ``angle`` (rad) about ``axis``, right-handed (3x3).

    The convention of every rotation in the project: the matrix acts on
    column vectors, ``v' = R @ v`` turns ``v`` by ``angle`` about ``axis``
    counter-clockwise when the axis points at the viewer (right-hand rule).
    ``rotation("x", a)`` is ``[[1, 0, 0], [0, c, -s], [0, s, c]]``, and
    likewise about y (``[[c, 0, s], [0, 1, 0], [-s, 0, c]]``) and z
    (``[[c, -s, 0], [s, c, 0], [0, 0, 1]]``), with ``c, s = cos a, sin a``.
    As a change of frame, a rotation taking frame-B coordinates to frame-A
    coordinates is named ``R_a_from_b`` (``R_world_from_cam``).

    Parameters
    ----------
    axis : {"x", "y", "z"} or (3,) array_like
        A coordinate axis by name (exact entries ``c``, ``s``, 0, 1), or any
        non-zero vector (normalised; Rodrigues'
        ``I + sin(a) K + (1 - cos(a)) K^2`` with ``K`` the cross-product
        matrix of the unit axis).
    angle : float
        Radians.

    Returns
    -------
    (3, 3) float64 array
    """
    if isinstance(axis, str):
        if axis not in ("x", "y", "z"):
            raise ValueError(f"axis must be x, y or z, got {axis!r}")
        c, s = math.cos(angle), math.sin(angle)
        if axis == "x":
            return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        if axis == "y":
            return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    k = np.asarray(axis, float)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def euler_rotation(order, angles_deg) -> np.ndarray:
    """Product of single-axis :func:`rotation` s, written left to right (3x3).

    ``euler_rotation("yxz", (a, b, c)) = rotation("y", a) @ rotation("x", b)
    @ rotation("z", c)`` (angles in degrees, applied to a column vector from
    the right: first ``c`` about z, then ``b`` about x, then ``a`` about y,
    all about the fixed axes).  The project's uses:

    * views (:mod:`core.views`): ``"yxz"`` of (yaw, pitch, roll);
    * scene poses (:func:`scenes.geometry.pose_from_angles`): ``"xyz"``;
    * the oracle's synthetic room: ``"zyx"`` of (rz, ry, rx).

    Parameters
    ----------
    order : str
        Axis names, one per angle (e.g. ``"yxz"``).
    angles_deg : sequence of float
        One angle per axis, degrees.

    Returns
    -------
    (3, 3) float64 array
    """
    if len(order) != len(angles_deg):
        raise ValueError(f"{len(order)} axes {order!r} but {len(angles_deg)} angles")
    R = None
    for ax, a in zip(order, angles_deg):
        Ra = rotation(ax, math.radians(float(a)))
        R = Ra if R is None else R @ Ra
    return R


def scatter(rays, idx, n_curves):
    """Per-curve scatter matrices ``sum p p^T`` (n_curves, 3, 3), by ``bincount`` on the six entries."""
    S = np.empty((n_curves, 3, 3))
    for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
        s = np.bincount(idx, weights=rays[:, a] * rays[:, b], minlength=n_curves)
        S[:, a, b] = s
        S[:, b, a] = s
    return S


def smallest_eigvec(S):
    """Unit eigenvector of the smallest eigenvalue of each symmetric 3x3 in ``S``."""
    w, V = np.linalg.eigh(S)
    return V[..., :, 0]


def align_signs(vecs, ref):
    """Flip each row of ``vecs`` to point the way of the same row of ``ref``."""
    if ref is None or ref.shape != vecs.shape:
        return vecs
    s = np.sign(np.sum(vecs * ref, axis=1))
    s[s == 0] = 1.0
    return vecs * s[:, None]


def curve_poles(rays, idx, n_curves, ref=None):
    """Great-circle pole of every curve (n_curves, 3), signs aligned to ``ref``."""
    return align_signs(smallest_eigvec(scatter(rays, idx, n_curves)), ref)


def point_residuals(rays, poles, idx, signed=True):
    """Spherical distance of each point to its curve's great circle (rad).

    ``asin(p . n)`` (signed, smooth for least squares) or ``asin(|p . n|)``.
    """
    dot = np.sum(rays * poles[idx], axis=1)
    if not signed:
        dot = np.abs(dot)
    return np.arcsin(np.clip(dot, -1.0, 1.0))


def great_circle_residuals(rays, idx, n_curves, ref=None):
    """Point residuals (rad) and poles for the rays of packed curves."""
    poles = curve_poles(rays, idx, n_curves, ref)
    return point_residuals(rays, poles, idx), poles


def family_labels(families, min_curves=2):
    """Family labels (>= 0) that have at least ``min_curves`` curves, sorted."""
    fam = np.asarray(families, int)
    labs, counts = np.unique(fam[fam >= 0], return_counts=True)
    return [int(l) for l, c in zip(labs, counts) if c >= min_curves]


def vanishing_directions(poles, families, labels, ref=None):
    """Vanishing direction of each family in ``labels`` (len(labels), 3).

    The unit vector most orthogonal to the family's poles (smallest
    eigenvector of ``sum n n^T``), signs aligned to ``ref``.
    """
    fam = np.asarray(families, int)
    S = np.stack([poles[fam == l].T @ poles[fam == l] for l in labels])
    return align_signs(smallest_eigvec(S), ref)


def orthogonality_residuals(vdirs):
    """``asin(v_a . v_b)`` for every pair of vanishing directions (rad, signed)."""
    n = len(vdirs)
    ia, ib = np.triu_indices(n, 1)
    dot = np.sum(vdirs[ia] * vdirs[ib], axis=1)
    return np.arcsin(np.clip(dot, -1.0, 1.0))


def rms_arcmin(res):
    """Root mean square of residuals in radians, in arcminutes."""
    res = np.asarray(res, float)
    return float(np.sqrt(np.mean(res * res)) * ARCMIN) if res.size else float("nan")


def per_curve_rms(res, idx, n_curves):
    """RMS residual of every curve (rad), over its ``count - 2`` degrees of freedom (its pole is fitted)."""
    ss = np.bincount(idx, weights=res * res, minlength=n_curves)
    nn = np.bincount(idx, minlength=n_curves)
    return np.sqrt(ss / np.maximum(nn - 2, 1))


def perpendicular_basis(v):
    """Two unit vectors ``(b1, b2)`` spanning the plane orthogonal to each row of ``v``."""
    v = np.asarray(v, float)
    helper = np.where(np.abs(v[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    b1 = cross(v, helper)
    b1 /= np.linalg.norm(b1, axis=1, keepdims=True)
    b2 = cross(v, b1)
    return b1, b2


def poles_through(S, v):
    """Pole of the best great circle through ``+-v`` for each scatter in ``S``.

    Minimises ``n^T S n`` over unit ``n`` orthogonal to ``v`` (one row of
    ``v`` per scatter): the smallest eigenvector of the 2x2 restriction of
    ``S`` to the plane ``v^perp``.
    """
    b1, b2 = perpendicular_basis(v)
    B = np.stack([b1, b2], 2)  # (n, 3, 2)
    A = np.einsum("nia,nij,njb->nab", B, S, B)
    e = smallest_eigvec(A)  # (n, 2)
    return np.einsum("nia,na->ni", B, e)


def nearest_rotation(V):
    """The rotation nearest to ``V`` (columns = directions), flipping the last column if needed."""
    U, _, Wt = np.linalg.svd(V)
    Q = U @ Wt
    if np.linalg.det(Q) < 0:
        Q[:, -1] *= -1
    return Q


def ray_angle(a, b):
    """Angle (rad) between rows of unit vectors ``a`` and ``b`` (robust near 0 and pi)."""
    return np.arctan2(np.linalg.norm(cross(a, b), axis=1), np.sum(a * b, axis=1))


def best_rotation(src, dst):
    """Rotation ``Q`` minimising ``sum |Q src_i - dst_i|^2`` (Kabsch), 3x3."""
    H = src.T @ dst
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    return Vt.T @ D @ U.T


def field_angle(d):
    """Angle (rad) of each unit ray (row of ``d``) from the optical axis +z."""
    return np.arctan2(np.hypot(d[:, 0], d[:, 1]), d[:, 2])


def disc_grid(true_lens, n=256):
    """Pixels of an ``n x n`` grid spanning the true image circle, kept inside it.

    Parameters
    ----------
    true_lens : LensModel
    n : int
        Grid points across the circle's diameter (about ``pi n^2 / 4`` kept).

    Returns
    -------
    (M, 2) float array of pixels.
    """
    cx, cy, R = true_lens.image_circle()
    g = np.linspace(-R, R, int(n))
    U, V = np.meshgrid(g, g)
    keep = U * U + V * V <= R * R * (1 - 1e-12)
    return np.stack([cx + U[keep], cy + V[keep]], 1)


def valley_map(rays, a):
    """Apply ``M = diag(a, a, 1)`` to unit rays and renormalise: the valley.

    A linear map sends planes through the centre to planes, so every great
    circle stays a great circle: straightness alone cannot tell ``a`` from 1.
    Directions on the axis and in the image plane stay where they are, so
    neither can the orthogonality of such vanishing directions.
    """
    d = np.asarray(rays, float) * np.array([a, a, 1.0])
    return d / np.linalg.norm(d, axis=1, keepdims=True)
