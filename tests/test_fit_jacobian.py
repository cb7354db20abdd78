"""The fit's exact Jacobian (solvers.fit._Problem.fun_jac) against central differences of its residuals.

Every solve of a fit is intercepted: at the point it returns (rotations and free angles away from their
start), the Jacobian is compared column by column with central differences of ``fun``: relative error
(column norm) <= 1e-6, for every family and mode the fitter has.  The boards' rows eliminate each pose
(variable projection, Kaufman's form): for them the gradient of the sum of squares is checked instead.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from core import lens
from core.lens import MODELS
from solvers import fit as F
from solvers.curves import CurveSet
from solvers.fit import compress, fit_curves
from solvers.grid import Board
from tests.scenes_lines import family_scene

TOL = 1e-6


@pytest.fixture(scope="module")
def eqs():
    return lens.preset("equisolid", (320, 320), 185.0)


def _fd(prob, x, rel=1e-6):
    J = np.empty((len(prob.fun(x)), len(x)))
    for j in range(len(x)):
        h = rel * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        J[:, j] = (prob.fun(xp) - prob.fun(xm)) / (2 * h)
    return J


class _Checks:
    """Patches ``_Problem.solve`` to compare the Jacobians at each solution (the first ``limit`` solves)."""

    def __init__(self, monkeypatch, limit=3):
        self.errors, self.grad_errors, self.limit, self.modes = [], [], limit, set()
        orig = F._Problem.solve

        def solve(prob, *a, **k):
            sol = orig(prob, *a, **k)
            if len(self.errors) < self.limit:
                self.check(prob, np.asarray(sol.x, float))
            return sol

        monkeypatch.setattr(F._Problem, "solve", solve)

    def check(self, prob, x):
        f, J = prob.fun_jac(x)
        assert np.allclose(f, prob.fun(x), rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(f))))
        Jfd = _fd(prob, x)
        n_grid = sum(2 * len(b.corners) for b in prob.boards)
        rows = slice(0, len(f) - n_grid)
        num = np.linalg.norm(J[rows] - Jfd[rows], axis=0)
        den = np.maximum(np.linalg.norm(Jfd[rows], axis=0), 1e-9 * np.linalg.norm(Jfd[rows]))
        self.errors.append(float(np.max(num / den)))
        if n_grid:
            grid = slice(len(f) - n_grid, None)  # the boards' share of the gradient (the total is ~0 here)
            g, gfd = J[grid].T @ f[grid], Jfd[grid].T @ f[grid]
            self.grad_errors.append(float(np.linalg.norm(g - gfd) / np.linalg.norm(gfd)))
        self.modes.add(("hard" if prob.hard else "penalty" if prob.pairs else "free", prob.residual,
                        prob.nc > 0, prob.fov_deg is not None, bool(prob.boards), bool(np.any(prob.w != 1))))


@pytest.mark.parametrize("family", list(MODELS))
def test_every_family_free_angle_residual(family, eqs, monkeypatch):
    chk = _Checks(monkeypatch, 1)
    cs = family_scene(eqs, [(0, 1, 0), (1, 0, 0), (0, 0, 1)], seed=1)
    fit_curves(cs, family, max_points_per_curve=25, start_fovs_deg=(), max_nfev=6)
    assert chk.errors and max(chk.errors) < TOL, chk.errors


@pytest.mark.parametrize("family", ["paper_poly", "kannala_brandt", "ucm"])
def test_manhattan_constrained_pixel_residual_centre_and_rim_pin(family, eqs, monkeypatch):
    chk = _Checks(monkeypatch, 2)
    cs = family_scene(eqs, [(0, 1, 0), (1, 0, 0), (0, 0, 1)], seed=2)
    fit_curves(cs, family, manhattan=True, refine_centre=True, fov_deg=185.0, max_points_per_curve=25,
               start_fovs_deg=(), max_nfev=8, max_structure_rounds=1)
    assert ("hard", "pixel", True, True, False, False) in chk.modes
    assert max(chk.errors) < TOL, chk.errors


def test_atlanta_free_angles_and_robust_weights(eqs, monkeypatch):
    chk = _Checks(monkeypatch, 4)
    dirs = [(0, 1, 0)] + [(math.cos(t), 0, math.sin(t)) for t in np.radians([0, 40, 75])]
    fit_curves(family_scene(eqs, dirs, seed=3), "equisolid", manhattan=True, robust=True, robust_rounds=1,
               max_points_per_curve=25, start_fovs_deg=(), max_nfev=8, max_structure_rounds=1)
    assert any(m[0] == "hard" and m[5] for m in chk.modes), chk.modes
    assert max(chk.errors) < TOL, chk.errors


def test_penalty_mode(eqs, monkeypatch):
    chk = _Checks(monkeypatch, 2)
    fit_curves(family_scene(eqs, [(0, 1, 0), (1, 0, 0), (0, 0, 1)], seed=4), "kannala_brandt", manhattan=True,
               manhattan_mode="penalty", max_points_per_curve=25, start_fovs_deg=(), max_nfev=8,
               max_structure_rounds=1)
    assert any(m[0] == "penalty" for m in chk.modes)
    assert max(chk.errors) < TOL, chk.errors


def test_several_photos_and_a_board(eqs, monkeypatch):
    chk = _Checks(monkeypatch, 2)
    kw = dict(directions=[(1, 0, 0), (0, 1, 0)], plane=((0, 0, 1.2), (0, 0, 1)), offsets=(-3, -1.5, 1.5, 3))
    two = CurveSet.concat([family_scene(eqs, rotation_deg=(10, 15, 5), **kw),
                           family_scene(eqs, rotation_deg=(-30, 40, 60), seed=1, **kw)])
    i, j = np.mgrid[0:5, 0:7]
    ij = np.stack([j.ravel(), i.ravel()], 1).astype(float)
    world = np.column_stack([(ij - (3, 2)) * 0.1, np.zeros(len(ij))]) @ np.array(
        [[1, 0, 0], [0, 0.8, -0.6], [0, 0.6, 0.8]]).T + (0.2, 0.1, 0.9)
    px, ok = eqs.project(world)
    noisy = px + np.random.default_rng(0).normal(0.0, 0.2, px.shape)
    fit_curves(two, "kannala_brandt", manhattan=True, boards=[Board(noisy[ok], ij[ok], 0, (7, 5))],
               max_points_per_curve=25, start_fovs_deg=(), max_nfev=8, max_structure_rounds=1)
    assert any(m[4] for m in chk.modes)
    assert max(chk.errors) < TOL and max(chk.grad_errors) < TOL, (chk.errors, chk.grad_errors)


def test_compress_keeps_the_gauss_newton_quantities():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(500, 7)) * np.logspace(-3, 3, 7)
    f = rng.normal(size=500)
    ft, Jt = compress(f, J)
    assert ft.shape == (8,) and Jt.shape == (8, 7)
    assert np.isclose(ft @ ft, f @ f, rtol=1e-12)
    assert np.allclose(Jt.T @ Jt, J.T @ J, rtol=1e-9, atol=1e-9 * np.abs(J.T @ J).max())
    assert np.allclose(Jt.T @ ft, J.T @ f, rtol=1e-9, atol=1e-9 * np.abs(J.T @ f).max())
