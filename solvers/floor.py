"""The approximation floor: the best member of a lens family fitted to a true lens.

No lines are involved: the family is fitted directly to the true lens's rays
on a grid inside its image circle, so no solver of that family can do better
than this member.  :func:`metrics.accuracy.approximation_floor` scores it.
"""
from __future__ import annotations

import numpy as np

from core.geometry import disc_grid, field_angle
from solvers.fit import build_lens, family_class, least_squares_exact, start_vector, vector_bounds
from solvers.jacobian import ray_tangents


def best_member(true_lens, family, n=64, refine_centre=True):
    """The member of ``family`` nearest to ``true_lens``: ``(lens or None, reason)``.

    Least squares on the angle between the true ray and the model's ray over
    a grid inside the true image circle (centre free unless
    ``refine_centre=False``), started from the family's equidistant-like
    start at the true field of view.

    Parameters
    ----------
    true_lens : LensModel
    family : str or LensModel subclass
        A fit family (a zoo model name, ``core.lens.MODELS``, or a class such as
        an export format's family, ``core.lens.formats``).
    n : int
        Grid across the diameter used for the fit.
    """
    cx, cy, R = true_lens.image_circle()
    px = disc_grid(true_lens, n)
    a, ok = true_lens.unproject(px)
    cls = family_class(family)
    x0 = start_vector(cls, true_lens.image_size, (cx, cy, R), true_lens.theta_max)
    m, sol, nm = fit_member(px[ok], a[ok], family, true_lens.image_size, (cx, cy, R), x0, refine_centre)
    ru = cx + R * np.cos(np.linspace(0, 2 * np.pi, 360, endpoint=False))
    rv = cy + R * np.sin(np.linspace(0, 2 * np.pi, 360, endpoint=False))
    rr, rok = m.rays(ru, rv)
    tmax = float(np.max(field_angle(rr[rok]))) if np.any(rok) else true_lens.theta_max
    est, reason = build_lens(family, true_lens.image_size, m.principal_point, cls.params_from_vector(sol.x[:nm], R),
                             tmax)
    return est, reason


def fit_member(pixels, rays, family, image_size, circle, x0, refine_centre=True, max_nfev=2000, tol=1e-14,
               centre0=None):
    """The member of ``family`` whose rays at ``pixels`` are nearest to ``rays`` (least squares on the
    chordal distance, the angle to first order), started at the vector ``x0`` (``to_vector(R)``) and the
    centre offset ``centre0`` (in units of R from the circle's centre; default none).

    Returns ``(model, scipy solution, number of model parameters)``; the model is unvalidated
    (``from_vector(check=False)``); its centre is free unless ``refine_centre=False``.
    """
    cls = family_class(family)
    cx, cy, R = circle
    x0 = np.asarray(x0, float)
    nm = len(x0)
    x0 = np.concatenate([x0, (np.zeros(2) if centre0 is None else np.asarray(centre0, float)) if refine_centre
                         else np.zeros(0)])
    px = np.asarray(pixels, float)
    a = np.asarray(rays, float)

    def model_of(x):
        pp = (cx + R * x[nm], cy + R * x[nm + 1]) if refine_centre else (cx, cy)
        return cls.from_vector(x[:nm], image_size, pp, R)

    def fun_jac(x):  # the rays' exact tangents (solvers.jacobian.ray_tangents)
        b, _ = model_of(x).rays(px[:, 0], px[:, 1])
        J = ray_tangents(model_of, x, (nm, len(x) - nm, R), px[:, 0], px[:, 1]).reshape(-1, len(x))
        return np.nan_to_num(b - a, nan=2.0).ravel(), J

    bounds = vector_bounds(cls, nm)
    if bounds is None:
        bounds = (-np.inf, np.inf)
    else:
        k = len(x0) - nm
        bounds = (np.concatenate([bounds[0], [-np.inf] * k]), np.concatenate([bounds[1], [np.inf] * k]))
        x0 = np.clip(x0, bounds[0] + np.where(np.isfinite(bounds[0]), 1e-9, 0), bounds[1])
    sol = least_squares_exact(fun_jac, x0, bounds, tol, max_nfev)
    return model_of(sol.x), sol, nm
