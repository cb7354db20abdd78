"""Forward-mode derivatives of the great-circle objective's building blocks.

Every function takes values and their tangents along the columns of the fit's vector ``x`` (a
trailing axis ``T``) and returns the tangents of its result: the fit (:mod:`solvers.fit`) strings them
together into the exact Jacobian of its residuals, instead of finite differences of the whole
objective.  What each block differentiates:

* a curve's pole, the smallest eigenvector of its scatter: first-order eigenvector perturbation
  ``dn = sum_k v_k (v_k^T dS n) / (lambda_0 - lambda_k)`` (:func:`eigvec_tangent`),
* the pole of the best great circle through a given direction (:func:`poles_through_tangent`),
* a rotation by its rotation vector (:func:`rotvec_derivatives`: Gallego and Yezzi's compact form),
* ``asin`` of a dot product (:func:`asin_dot_tangent`).

The rays' own derivatives with respect to the lens come from :func:`ray_tangents` (the models' own
projection Jacobians).
"""
from __future__ import annotations

import math

import numpy as np

from core.geometry import cross, perpendicular_basis
from core.lens.base import tangent_basis

#: relative step of the central differences of the model's ray formula (:func:`ray_tangents`)
RAY_STEP = 1e-6


def ray_tangents(model_of, x, layout, u, v, with_rays=False):
    """``d ray / d x`` ``(M, 3, len(x))`` of the pixels ``(u, v)`` (with ``with_rays``: ``(D, rays, ok)``, the
    rays and their domain mask of :meth:`LensModel.rays` too, computed once); ``layout = (nm, nc, R)``: the model's
    ``nm`` vector entries (scaled by ``R``), then ``nc`` (0 or 2) of the centre (in units of ``R``), then
    entries the rays do not depend on (zero columns).

    Forward through the model's unprojection where it is a closed formula (``LensModel._ray_jacobian``:
    the paper's polynomials, OCamCalib's); elsewhere by implicit differentiation of its projection where it is defined
    (``project(ray(p; q); q) = p``: ``d ray = -B (J_ray B)^-1 J_q dq`` in the sphere's tangent plane
    ``B``, the model's own ``_project_jacobian``); the rows where it is not (an unchecked paper or
    OCamCalib member, the optimiser's, has no projection bracket, issue 26 item 3; a point the
    inverse clamps) by central differences of the model's ray formula (about 1e-10 relative).
    """
    nm, nc, R = layout
    m = model_of(x)
    D = np.zeros((len(u), 3, len(x)))
    bad = np.ones(len(u), bool)
    d, ok = m.rays(u, v) if with_rays else (None, None)
    with np.errstate(all="ignore"):
        direct = m._ray_jacobian(u, v) if len(u) else None
    if direct is None and len(u) and d is None:
        d, ok = m.rays(u, v)
    if direct is not None:  # the unprojection is a closed formula: forward through it
        Jq, Jc = direct
        D[:, :, :nm] = Jq * m.vector_scales(R)
        if nc:
            D[:, :, nm:nm + 2] = Jc * R
        bad = ~np.all(np.isfinite(D), axis=(1, 2))
    elif len(u) and _projects(m, d[:8], u[:8], v[:8]):
        with np.errstate(all="ignore"):
            try:
                px, Jd, Jq = m._project_jacobian(d)
                B = tangent_basis(d)
                G = -_bmm(B, _inv2(_bmm(Jd, B)))
                D[:, :, :nm] = G @ (Jq * m.vector_scales(R))  # matmul: 3x einsum here
                if nc:
                    D[:, :, nm:nm + 2] = G * R
                bad = ~(np.all(np.isfinite(D), axis=(1, 2)) & (np.hypot(px[:, 0] - u, px[:, 1] - v) < 1e-6))
            except (np.linalg.LinAlgError, ValueError, FloatingPointError):
                bad[:] = True
    if np.any(bad):
        D[bad] = _ray_differences(model_of, x, nm + nc, u[bad], v[bad])
    return (D, d, ok) if with_rays else D


def _bmm(a, b):
    """Products ``a_n @ b_n`` of stacks of small matrices: the sum over the short inner index written out
    (bitwise einsum's ``nij,njk->nik``, three times faster for 2 x 2 factors of a thousand rays)."""
    out = a[:, :, 0, None] * b[:, None, 0, :]
    for j in range(1, a.shape[2]):
        out += a[:, :, j, None] * b[:, None, j, :]
    return out


def _inv2(A):
    """Inverses of 2 x 2 matrices ``(N, 2, 2)`` in closed form (NaN where singular)."""
    det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    inv = np.stack([np.stack([A[:, 1, 1], -A[:, 0, 1]], 1), np.stack([-A[:, 1, 0], A[:, 0, 0]], 1)], 1)
    return inv / np.where(det != 0, det, np.nan)[:, None, None]


def _projects(m, d, u, v):
    """Whether the model projects its own rays ``d`` of ``(u, v)`` back onto them (to 1e-6 px)."""
    with np.errstate(all="ignore"):
        px, _ = m._project(d)
    return bool(np.all(np.hypot(px[:, 0] - u, px[:, 1] - v) < 1e-6))


def _ray_differences(model_of, x, k, u, v):
    """``d ray / d x`` by central differences of the model's ray formula in the first ``k`` entries."""
    D = np.zeros((len(u), 3, len(x)))
    for j in range(k):
        h = RAY_STEP * max(1.0, abs(float(x[j])))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        rp, _ = model_of(xp).rays(u, v)
        rm, _ = model_of(xm).rays(u, v)
        D[:, :, j] = (rp - rm) / (2 * h)
    return D


def segment_sum(a, starts):
    """Sums of the rows of ``a`` over the contiguous segments beginning at ``starts`` (each non-empty)."""
    return np.add.reduceat(a, starts, axis=0)


def scatter_tangent(rays, drays, weights, starts):
    """Tangent ``(C, 3, 3, T)`` of the curves' scatters ``S_c = w_c sum p p^T`` (points contiguous by curve)."""
    X = np.einsum("nit,nj->nijt", drays, rays)
    X = X + np.swapaxes(X, 1, 2)
    return segment_sum(X, starts) * weights[:, None, None, None]


def eigvec_tangent(w, V, dS, k=0):
    """Tangent ``(..., n, T)`` of the ``k``-th unit eigenvector of symmetric matrices ``V diag(w) V^T``."""
    n = V[..., :, k]
    out = np.zeros(n.shape + (dS.shape[-1],))
    for j in range(V.shape[-1]):
        if j == k:
            continue
        vj = V[..., :, j]
        gap = w[..., k] - w[..., j]
        gap = np.where(np.abs(gap) > 1e-300, gap, -1e-300)
        c = np.einsum("...i,...ijt,...j->...t", vj, dS, n) / gap[..., None]
        out += vj[..., :, None] * c[..., None, :]
    return out


def poles_through_tangent(S, dS, v, dv):
    """Value ``(C, 3)`` and tangent ``(C, 3, T)`` of :func:`core.geometry.poles_through` (``S``, ``v`` and theirs)."""
    b1, b2 = perpendicular_basis(v)
    helper = np.where(np.abs(v[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    c = cross(v, helper)
    dc = cross(dv, helper[:, :, None], axis=1)  # (C, 3, T)
    nc = np.linalg.norm(c, axis=1)
    db1 = (dc - b1[:, :, None] * np.einsum("ci,cit->ct", b1, dc)[:, None, :]) / nc[:, None, None]
    db2 = cross(dv, b1[:, :, None], axis=1) + cross(v[:, :, None], db1, axis=1)
    B = np.stack([b1, b2], 2)  # (C, 3, 2)
    dB = np.stack([db1, db2], 2)  # (C, 3, 2, T)
    A = np.einsum("cia,cij,cjb->cab", B, S, B)
    SB = np.einsum("cij,cjb->cib", S, B)
    dA = (np.einsum("ciat,cib->cabt", dB, SB) + np.einsum("cia,cijt,cjb->cabt", B, dS, B)
          + np.einsum("cia,cibt->cabt", SB, dB))
    w, E = np.linalg.eigh(A)
    e = E[:, :, 0]
    de = eigvec_tangent(w, E, dA)
    return np.einsum("cia,ca->ci", B, e), np.einsum("ciat,ca->cit", dB, e) + np.einsum("cia,cat->cit", B, de)


def rotvec_derivatives(q):
    """``d R / d q_i`` ``(3, 3, 3)`` (index ``i`` first) of the rotation ``R = exp([q]_x)``.

    Gallego and Yezzi (2015): ``dR/dq_i = (q_i [q]_x + [q x (I - R) e_i]_x) R / |q|^2``; below
    ``|q| = 1e-6`` the series ``[e_i]_x + ([e_i]_x [q]_x + [q]_x [e_i]_x) / 2`` (error O(|q|^2)).
    """
    q = np.asarray(q, float)
    th = float(np.linalg.norm(q))
    E = [_skew(e) for e in np.eye(3)]
    Kq = _skew(q)
    if th < 1e-6:
        return np.stack([Ei + 0.5 * (Ei @ Kq + Kq @ Ei) for Ei in E])
    R = np.eye(3) + math.sin(th) / th * Kq + (1 - math.cos(th)) / th ** 2 * (Kq @ Kq)
    IR = np.eye(3) - R
    return np.stack([(q[i] * Kq + _skew(cross(q, IR[:, i]))) @ R / th ** 2 for i in range(3)])


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]], float)


def asin_dot_tangent(a, b, da, db):
    """Tangent of ``asin(clip(a . b))`` along the last axis of ``da``, ``db`` (rows of ``a``, ``b``)."""
    dot = np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)
    g = 1.0 / np.sqrt(np.maximum(1.0 - dot ** 2, 1e-300))
    return (np.einsum("...i,...it->...t", b, da) + np.einsum("...i,...it->...t", a, db)) * g[..., None]


def theta_tangent(r, dr):
    """Tangent of the field angle ``atan2(hypot(x, y), z)`` of unit rays ``r`` ``(M, 3)``."""
    rho = np.maximum(np.hypot(r[:, 0], r[:, 1]), 1e-300)
    drho = (r[:, 0, None] * dr[:, 0] + r[:, 1, None] * dr[:, 1]) / rho[:, None]
    return (r[:, 2, None] * drho - rho[:, None] * dr[:, 2]) / (rho ** 2 + r[:, 2] ** 2)[:, None]
