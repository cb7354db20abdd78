"""The models' declarations: analytic Jacobians against central differences, the
vector form, the one monotonicity check, pixels per radian."""
import math

import numpy as np
import pytest

from core import lens

from .test_lens import ZOO

#: central-difference step, relative to each vector entry (R-scaled, so of order 1)
H = 1e-6
#: tolerances, relative to each Jacobian column's largest entry; measured maxima in the comments
TOL_RAY = 1e-6      # d pixel / d ray: measured 8.3e-10 (paper_poly_asym)
TOL_PARAM = 1e-5    # d pixel / d params: measured 1.4e-7 (paper_poly_asym)
TOL_UNPROJECT = 1e-5  # d ray / d params, d ray / d pixel (implicit differentiation): measured 1.2e-7


def field_rays(m, n=400, seed=0):
    """Random rays across the FOV (theta from 0.5 deg to 0.999 fov/2, azimuths away from phi' = 0).

    Orthographic stops at 0.95 fov/2: ``dr/dtheta = f cos(theta) -> 0`` at 90 deg, where
    ``unproject`` (and a difference quotient of it) is ill-conditioned.
    """
    rng = np.random.default_rng(seed)
    t = rng.uniform(math.radians(0.5), (0.95 if m.name == "orthographic" else 0.999) * m.theta_max, n)
    ph = rng.uniform(0.02, 2 * math.pi - 0.02, n)
    return np.stack([np.sin(t) * np.cos(ph), np.sin(t) * np.sin(ph), np.cos(t)], 1)


def rel_err(a, b):
    """Max over columns of max |a - b| / max |b| (the last axis is the column)."""
    scale = np.max(np.abs(b), axis=tuple(range(b.ndim - 1)))
    scale = np.where(scale > 0, scale, 1.0)
    return float(np.max(np.max(np.abs(a - b), axis=tuple(range(b.ndim - 1))) / scale))


def perturbed(m, x, R):
    return type(m).from_vector(x, m.image_size, m.principal_point, R, fov_deg=m.fov_deg, check=True)


@pytest.mark.parametrize("key", list(ZOO))
def test_project_jacobian_matches_finite_differences(key):
    m = ZOO[key]
    assert type(m).analytic_jacobian
    d = field_rays(m)
    px, Jr, Jp, ok = m.project_jacobian(d)
    assert ok.all()
    np.testing.assert_array_equal(px, m.project(d)[0])
    # d pixel / d ray (any ray length: the derivative is of the ray as given)
    fd = np.empty_like(Jr)
    for j in range(3):
        e = np.zeros(3)
        e[j] = H
        fd[:, :, j] = (m.project(d + e)[0] - m.project(d - e)[0]) / (2 * H)
    err_ray = rel_err(Jr, fd)
    # d pixel / d params, through the vector form (steps scaled like the parameters)
    R = m.image_circle()[2]
    x = m.to_vector(R)
    scales = m.vector_scales(R)
    fdp = np.empty_like(Jp)
    for j in range(len(x)):
        h = H * max(abs(x[j]), 1e-2)
        xa, xb = x.copy(), x.copy()
        xa[j] += h
        xb[j] -= h
        fdp[:, :, j] = (perturbed(m, xa, R).project(d)[0] - perturbed(m, xb, R).project(d)[0]) / (2 * h * scales[j])
    for j, axis in enumerate((0, 1)):  # the principal point moves the image rigidly
        fdp[:, :, len(x) + j] = np.eye(2)[axis]
    err_par = rel_err(Jp, fdp)
    print(f"{key}: d px/d ray {err_ray:.2g}, d px/d params {err_par:.2g}")
    assert err_ray < TOL_RAY and err_par < TOL_PARAM


@pytest.mark.parametrize("key", list(ZOO))
def test_unproject_jacobian_by_implicit_differentiation(key):
    m = ZOO[key]
    px, ok = m.project(field_rays(m, 200, seed=1))
    d, Dq, Dp, ok = m.unproject_jacobian(px)
    assert ok.all()
    radial = np.abs(np.einsum("ni,nij->nj", d, Dq)).max(0) / np.maximum(np.abs(Dq).max((0, 1)), 1e-300)
    assert radial.max() < 1e-12  # tangent to the sphere
    fd = np.empty_like(Dp)
    for j in range(2):
        e = np.zeros(2)
        e[j] = 1e-4
        fd[:, :, j] = (m.unproject(px + e)[0] - m.unproject(px - e)[0]) / 2e-4
    err_pix = rel_err(Dp, fd)
    R = m.image_circle()[2]
    x = m.to_vector(R)
    scales = m.vector_scales(R)
    fdq = np.empty((len(px), 3, len(x)))
    for j in range(len(x)):
        h = H * max(abs(x[j]), 1e-2)
        xa, xb = x.copy(), x.copy()
        xa[j] += h
        xb[j] -= h
        fdq[:, :, j] = (perturbed(m, xa, R).unproject(px)[0] - perturbed(m, xb, R).unproject(px)[0]) / (2 * h * scales[j])
    err_par = rel_err(Dq[:, :, :len(x)], fdq)
    print(f"{key}: d ray/d pixel {err_pix:.2g}, d ray/d params {err_par:.2g}")
    assert err_pix < TOL_UNPROJECT and err_par < TOL_UNPROJECT


@pytest.mark.parametrize("key", list(ZOO))
def test_vector_form_round_trip(key):
    m = ZOO[key]
    R = m.image_circle()[2]
    x = m.to_vector(R)
    assert len(x) == len(m.vector_names())
    back = type(m).from_vector(x, m.image_size, m.principal_point, R, fov_deg=m.fov_deg, check=True)
    for k, v in m.params.items():
        assert back.params[k] == pytest.approx(v, rel=1e-14, abs=1e-300)
    lo, hi = type(m).vector_bounds(len(x))
    assert np.all(lo <= x) and np.all(x <= hi)
    groups = type(m).groups()
    assert groups["principal_point"] == ("cx", "cy")
    assert sorted(groups["focal"] + groups["distortion"]) == sorted(m.param_names)


@pytest.mark.parametrize("name", list(lens.MODELS))
def test_initial_and_preset_through_the_circle(name):
    cls = lens.get_model(name)
    fov = 180.0 if name == "orthographic" else 185.0
    t = math.radians(fov) / 2
    circle = (300.2, 244.9, 201.5)
    start = cls.initial((640, 480), circle, t)
    assert not start.checked
    ray = [math.sin(t), 0.0, math.cos(t)]
    lens_ok = cls((640, 480), circle[:2], fov, start.params)  # the start is a valid lens as well
    px, ok = lens_ok.project([ray])
    assert ok[0] and math.hypot(px[0, 0] - circle[0], px[0, 1] - circle[1]) == pytest.approx(circle[2], rel=1e-9)
    p = cls.preset((640, 480), fov, R=201.5)
    assert p.image_circle()[2] == pytest.approx(201.5, rel=1e-9)


def test_monotonic_limit_closed_form():
    """UCM with xi > 1: the image radius peaks where 1 + xi cos(theta) = 0."""
    m = lens.UnifiedCamera((640, 480), None, 180.0, fx=300.0, fy=300.0, xi=1.6)
    lim = m.monotonic_limit(math.radians(179.0))
    step = math.radians(179.0) / (lens.base.MONOTONIC_SAMPLES - 1)
    assert abs(lim - math.acos(-1 / 1.6)) < 2 * step
    with pytest.raises(lens.LensSpecError, match="not monotonic"):
        lens.UnifiedCamera((640, 480), None, 2 * math.degrees(lim) + 1.0, fx=300.0, fy=300.0, xi=1.6)
    # Kannala-Brandt: theta_d' = 1 + 3 k1 theta^2 = 0
    kb = lens.KannalaBrandt((640, 480), None, 100.0, fx=200.0, fy=200.0, k1=-0.2)
    assert abs(kb.monotonic_limit(math.radians(170.0)) - math.sqrt(1 / 0.6)) < 2 * math.radians(170.0) / 4096


@pytest.mark.parametrize("name", list(lens.MODELS))
def test_pixels_per_radian(name):
    """Against the small-angle difference quotient of project (the other copies' definition)."""
    m = lens.preset(name, (1024, 1024), 180.0 if name == "orthographic" else 185.0)
    h = 1e-6
    px, _ = m.project(np.array([[math.sin(h), 0, math.cos(h)], [0, math.sin(h), math.cos(h)], [0, 0, 1.0]]))
    fd = 0.5 * (abs(px[0, 0] - px[2, 0]) + abs(px[1, 1] - px[2, 1])) / h
    print(f"{name}: {m.pixels_per_radian():.6f} px/rad (difference quotient {fd:.6f})")
    assert m.pixels_per_radian() == pytest.approx(fd, rel=1e-5)
    if isinstance(m, lens.RadialLens):
        assert m.pixels_per_radian() == pytest.approx(m.f * float(m.dg(np.array(0.0))), rel=1e-14)
