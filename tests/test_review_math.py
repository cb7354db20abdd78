"""Issue 26, "the math": stated uncertainties against simulation, cube faces at gimbal lock, the
inverses of unchecked lens members, degrees of freedom, and what the lenses say about their Jacobians."""
import math

import numpy as np
import pytest

from solvers.objective import family_directions, pole_errors

#: isotropic ray noise of the simulations (rad per tangent axis)
RAY_NOISE = 1e-3


def _family(rng, k, v0, npts=40):
    """``k`` 3D lines of direction ``v0`` seen from the origin: unit rays of ``npts`` points each."""
    rays, idx = [], []
    for i in range(k):
        p = rng.normal(size=3)
        p -= (p @ v0) * v0
        p *= rng.uniform(1.5, 4.0) / np.linalg.norm(p)
        p[2] += 1.0
        t = np.linspace(-2.0, 2.0, npts) + rng.uniform(-1.0, 1.0)
        x = p[None] + t[:, None] * v0[None]
        rays.append(x / np.linalg.norm(x, axis=1, keepdims=True))
        idx.append(np.full(npts, i))
    return np.concatenate(rays), np.concatenate(idx)


def _noisy(rng, r0):
    r = r0 + rng.normal(0.0, RAY_NOISE, r0.shape)
    return r / np.linalg.norm(r, axis=1, keepdims=True)


def test_pole_errors_match_simulation():
    # each pole's stated error along its two axes within 30 % of its spread over 200 noisy draws
    rng = np.random.default_rng(3)
    v0 = np.array([1.0, 0.3, 0.5]) / math.sqrt(1.34)
    r0, idx = _family(rng, 6, v0)
    n0, ab, _ = pole_errors(r0, idx, 6)
    d, var = [], []
    for _ in range(200):
        n, _, vv = pole_errors(_noisy(rng, r0), idx, 6)
        d.append(n * np.sign(np.sum(n * n0, axis=1))[:, None] - n0)
        var.append(vv)
    d, var = np.array(d), np.array(var)
    spread = np.std(np.einsum("tcj,caj->tca", d, ab), axis=0)  # (curve, axis)
    stated = np.sqrt(np.mean(var, axis=0))
    np.testing.assert_allclose(stated / spread, 1.0, atol=0.3)


@pytest.mark.parametrize("k", [3, 6, 12, 24])
def test_family_direction_sigma_matches_simulation(k):
    # a family of k lines, 40 points each, 1 mrad isotropic ray noise: the stated error of its vanishing
    # direction along each axis within 30 % of the spread over 200 draws, and sigma (the worse axis)
    # within 30 % of the worse axis's spread (it was sqrt(sum sigma_n^2 / mu_2): 1.5-4.5x too large here)
    rng = np.random.default_rng(k)
    v0 = np.array([1.0, 0.3, 0.5]) / math.sqrt(1.34)
    r0, idx = _family(rng, k, v0)
    fam = np.zeros(k, int)
    _, _, _, _, e = family_directions(r0, idx, k, fam, [0], axes=True)
    dv, sig, sax = [], [], []
    for _ in range(200):
        v, s, _, sa, _ = family_directions(_noisy(rng, r0), idx, k, fam, [0], axes=True)
        dv.append(v[0] * np.sign(v[0] @ v0) - v0)
        sig.append(s[0])
        sax.append(sa[0])
    spread = np.std(np.array(dv) @ e[0].T, axis=0)
    stated = np.sqrt(np.mean(np.square(sax), axis=0))
    np.testing.assert_allclose(stated / spread, 1.0, atol=0.3)
    assert math.sqrt(np.mean(np.square(sig))) / spread.max() == pytest.approx(1.0, abs=0.3)


# -- item 2: cube faces at gimbal lock ------------------------------------------------------------------------

@pytest.mark.parametrize("face", ["front", "right", "back", "left", "up", "down"])
def test_cube_face_is_the_composed_rotation(face):
    # every face's view rotation equals the cube's turn composed with the face's own, at yaws and pitches
    # including +-90 deg (the down face came out turned by twice the yaw: (0.5, 0, -0.866) against (-0.5, ...))
    from core.geometry import euler_rotation
    from core.views import CUBE_FACES, cubemap_face
    fy, fp = CUBE_FACES[face]
    for yaw in (0.0, 30.0, -45.0, 90.0, 135.0, 180.0):
        for pitch in (0.0, 20.0, -35.0, 90.0, -90.0, 60.0):
            want = euler_rotation("yxz", (yaw, pitch, 0.0)) @ euler_rotation("yxz", (fy, fp, 0.0))
            np.testing.assert_allclose(cubemap_face(face, 16, yaw, pitch).R, want, atol=1e-9,
                                       err_msg=f"{face} yaw {yaw} pitch {pitch}")


# -- item 3: the optimiser's own members project -------------------------------------------------------------

@pytest.mark.parametrize("name", ["paper_poly", "ocamcalib"])
def test_unchecked_members_project_with_finite_jacobians(name):
    # a member built by from_vector (unchecked, the fitter's) had r_max / rho_max = inf as the bisection
    # bracket: project gave inf/NaN for every ray, the axis included, and both Jacobians NaN
    from core import lens
    L = lens.preset(name, (640, 640), 185.0)
    m = type(L).from_vector(L.to_vector(300.0), L.image_size, L.principal_point, 300.0)
    assert not m.checked
    th = np.radians([0.0, 10.0, 45.0, 80.0, 92.0])
    d = np.concatenate([np.stack([np.sin(th), 0 * th, np.cos(th)], 1), [[-0.0, 0.0, 1.0], [0.3, -0.4, 0.8]]])
    px, ok = m.project(d)
    assert ok.all()
    np.testing.assert_allclose(px, L.project(d)[0], atol=1e-9)
    _, Jr, Jp, ok = m.project_jacobian(d)
    assert ok.all() and np.isfinite(Jr).all() and np.isfinite(Jp).all()
    _, dq, dp, ok = m.unproject_jacobian(px)
    assert ok.all() and np.isfinite(dq).all() and np.isfinite(dp).all()


def test_an_unchecked_member_past_its_turn_has_no_pixel_there():
    # theta(r) = k1 r + k3 r^3 with k3 < 0 turns at r = sqrt(k1 / 3|k3|): a field angle beyond its top
    # has no pixel (it was returned as the bracket's end); one below it round-trips
    from core.lens import PaperPoly
    k1, k3 = 1.0 / 300.0, -1.0 / (3.0 * 300.0 ** 3)  # turns at r = 300 px, theta = 2/3 rad (38.2 deg)
    m = PaperPoly((640, 640), (319.5, 319.5), 360.0, {"k1": k1, "k3": k3}, check=False)
    th = np.radians([20.0, 50.0])
    px, ok = m.project(np.stack([np.sin(th), 0 * th, np.cos(th)], 1))
    assert ok.tolist() == [True, False]
    r = px[0, 0] - 319.5
    assert k1 * r + k3 * r ** 3 == pytest.approx(th[0], abs=1e-12)


# -- item 5: Kannala-Brandt's inverse checked --------------------------------------------------------------

def test_kannala_brandt_inverse_past_the_members_reach_is_not_a_ray():
    # an unchecked member with k1 = -0.2 reaches theta_d = 0.861 at most (theta = 73.9 deg); a pixel at
    # theta_d = 0.9 came back as a valid ray (theta 65.9 deg, which maps back to 0.846)
    from core.lens import KannalaBrandt
    f = 300.0
    m = KannalaBrandt((800, 800), (399.5, 399.5), 360.0, {"fx": f, "fy": f, "k1": -0.2}, check=False)
    px = np.array([[399.5 + f * 0.9, 399.5], [399.5 + f * 0.8, 399.5], [399.5, 399.5 - f * 0.5]])
    d, ok = m.unproject(px)
    assert ok.tolist() == [False, True, True]
    _, rok = m.rays(px[:, 0], px[:, 1])
    assert rok.tolist() == [False, True, True]
    theta = np.arctan2(np.hypot(d[1:, 0], d[1:, 1]), d[1:, 2])
    np.testing.assert_allclose(m.theta_d(theta), [0.8, 0.5], atol=1e-12)


# -- item 6: the Jacobians say what they are -------------------------------------------------------------

def _lens_classes():
    import core.lens.formats  # noqa: F401  (the formats' own families)
    from core.lens.base import LensModel
    out, todo = [], [LensModel]
    while todo:
        for c in todo.pop().__subclasses__():
            todo.append(c)
            if c.name and c.params_spec:
                out.append(c)
    return sorted(set(out), key=lambda c: c.name)


def test_analytic_jacobian_says_whether_finite_differences_are_used(monkeypatch):
    # Omnidir, EUCM, ThinPrismFisheye and FOVCamera said True and used the finite-difference fallback
    from core.lens.base import LensModel, RadialLens

    def refuse(*a, **k):
        raise AssertionError("finite differences")

    monkeypatch.setattr(LensModel, "_project_jacobian", refuse)
    monkeypatch.setattr(RadialLens, "dg_dparams", refuse)
    classes = _lens_classes()
    names = {c.__name__ for c in classes}
    assert {"Omnidir", "EUCM", "ThinPrismFisheye", "FOVCamera", "PaperPoly", "KannalaBrandt"} <= names
    th = np.radians([5.0, 30.0, 60.0])
    d = np.stack([np.sin(th) * 0.6, np.sin(th) * 0.8, np.cos(th)], 1)
    said = {}
    for c in classes:
        m = c.initial((640, 640), (319.5, 319.5, 300.0), math.radians(90.0))
        try:
            _, Jr, Jp, ok = m.project_jacobian(d)
            fd = False
            assert ok.all() and np.isfinite(Jr).all() and np.isfinite(Jp).all(), c.__name__
        except AssertionError as e:
            if str(e) != "finite differences":
                raise
            fd = True
        said[c.__name__] = (c.analytic_jacobian, not fd)
    wrong = {k: v for k, v in said.items() if v[0] != v[1]}
    assert not wrong, wrong
    assert not any(said[k][0] for k in ("Omnidir", "EUCM", "ThinPrismFisheye", "FOVCamera"))


def test_paper_jacobian_on_the_axis_takes_phi_prime_zero():
    # at the ray (-0.0, 0, 1) atan2 gives phi' = pi, and the Jacobian's x row came out with cos(phi(pi))
    from core.lens import PaperPoly
    m = PaperPoly((640, 480), (320.3, 239.1), 185.0, k1=1 / 145, k2=2e-6, k3=3e-8, k4=-1e-11, k5=1e-14,
                  c1=1.02, c2=-0.004, c3=0.0003, c4=-0.00001)
    _, Jm, Qm, _ = m.project_jacobian(np.array([[-0.0, 0.0, 1.0]]))
    _, Jp, Qp, _ = m.project_jacobian(np.array([[0.0, 0.0, 1.0]]))
    np.testing.assert_array_equal(Jm, Jp)
    np.testing.assert_array_equal(Qm, Qp)
    h = 1e-7  # along +x from the axis (phi' = 0): du/dx = dr/dtheta at 0 = 1 / k1
    du = (m.project(np.array([[h, 0.0, 1.0]]))[0][0, 0] - m.principal_point[0]) / h
    assert Jm[0, 0, 0] == pytest.approx(du, rel=1e-5)


# -- item 4: degrees of freedom ------------------------------------------------------------------------------

def test_fit_residual_dof_counts_the_poles():
    # 20 curves of 15 points, 0.5 px isotropic noise, equidistant lens (1 parameter, centre fixed): the fit's
    # E[RSS] / sigma^2 is n - p - 2 per curve (its pole); RSS / (n - p) was 13 % low.  40 draws.
    from core import lens
    from solvers.curves import CurveSet
    from solvers.fit import fit_curves
    L = lens.preset("equidistant", (640, 640), 185.0)
    rng = np.random.default_rng(0)
    sigma, ratios, dofs = 0.5, [], []
    for _ in range(40):
        cs = []
        while len(cs) < 20:
            p = rng.normal(size=3)
            p[2] = abs(p[2]) + 0.5
            v = rng.normal(size=3)
            x = p[None] + np.linspace(-0.6, 0.6, 15)[:, None] * (v / np.linalg.norm(v))[None]
            px, ok = L.project(x)
            if ok.all():
                cs.append(px + rng.normal(0.0, sigma, px.shape))
        d = fit_curves(CurveSet(cs, np.arange(20), (640, 640), circle=L.image_circle()), "equidistant",
                       residual="pixel", reject_rim=False).diagnostics
        ratios.append(2.0 * d["cost"] / sigma ** 2)
        dofs.append(d["residual_dof"])
    assert set(dofs) == {300 - 1 - 40}
    assert np.mean(ratios) / dofs[0] == pytest.approx(1.0, abs=0.05)  # measured 0.985


def test_parameter_covariance_divides_by_what_is_left():
    from solvers.fit import parameter_covariance
    J = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0], [2.0, 0.0], [0.0, 2.0]])
    r = np.array([1.0, -1.0, 0.5, 0.5, -1.0, 1.0])
    A = np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(parameter_covariance(J, r, n_eliminated=2), (r @ r) / (6 - 2 - 2) * A)


def test_per_curve_rms_is_unbiased_for_short_curves():
    # 5 points a curve, its pole fitted: mean square over count - 2 (over count it was 23 % low in RMS)
    from core.geometry import great_circle_residuals, per_curve_rms
    rng = np.random.default_rng(5)
    n_c, npts, sig = 2000, 5, 1e-3
    a = rng.uniform(0, 2 * np.pi, (n_c, 1)) + np.linspace(0, 0.5, npts)[None]
    e1 = np.array([1.0, 0.0, 0.0])
    e2 = np.array([0.0, 0.6, 0.8])
    r = np.cos(a)[..., None] * e1 + np.sin(a)[..., None] * e2
    r = (r + rng.normal(0, sig, r.shape)).reshape(-1, 3)
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    idx = np.repeat(np.arange(n_c), npts)
    res, _ = great_circle_residuals(r, idx, n_c)
    assert np.mean(per_curve_rms(res, idx, n_c) ** 2) / sig ** 2 == pytest.approx(1.0, abs=0.05)


def test_rac_rms_and_centre_error_against_simulation():
    # a 9x6 board, noise of 1 mrad in the residual's own angle (tangential about the centre): E[rms^2] is
    # sigma^2 with the centre and each view's m (5, scale-free) counted (mean over all was 13 % low), and the
    # stated centre error within 30 % of the centre's spread (its Jacobian at the centre returned)
    from core import lens
    from core.geometry import euler_rotation
    from solvers.rac import rac_centre
    m = lens.preset("equisolid", (1024, 1024), principal_point=(520.3, 505.1))
    X, Y = np.meshgrid(np.arange(9) * 0.1, np.arange(6) * 0.1)
    B = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], 1)
    px, _ = m.project(B @ euler_rotation("zxy", (10, -20, 30)).T + np.array([-0.4, -0.25, 0.6]))
    rel = px - np.array(m.principal_point)
    rho = np.hypot(*rel.T)
    tang = np.stack([-rel[:, 1], rel[:, 0]], 1) / rho[:, None]
    rng = np.random.default_rng(0)
    sig, r2, cs, st = 1e-3, [], [], []
    for _ in range(60):
        c, info = rac_centre(px + tang * (rng.normal(0, sig, len(px)) * rho)[:, None], B, init=(511.5, 511.5),
                             return_info=True)
        r2.append(info["rms_rad"] ** 2 / sig ** 2)
        cs.append(c)
        st.append(info["centre_std_px"])
    assert np.mean(r2) == pytest.approx(1.0, abs=0.08)
    spread = math.sqrt(float(np.sum(np.var(np.array(cs), axis=0))))
    assert math.sqrt(np.mean(np.square(st))) / spread == pytest.approx(1.0, abs=0.3)
