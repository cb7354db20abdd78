"""metrics.accuracy against closed forms."""
import math

import numpy as np
import pytest

from core import lens
from core.geometry import euler_rotation
from metrics import accuracy as acc
from solvers.floor import best_member
from solvers.oracle import from_truth, synthetic_room

ARCMIN = 60 * 180 / math.pi


@pytest.fixture(scope="module")
def eqd():
    return lens.preset("equidistant", (512, 512), 185.0)


def test_identical_lens_has_zero_error_and_bins_cover_the_field(eqd):
    e = acc.angular_error(eqd, eqd)
    assert e["mean"] == 0 and e["max"] < 1e-9 and e["coverage"] == 1.0
    bins = e["by_field_angle"]
    assert bins[0][0] == 0.0 and bins[-1][1] == pytest.approx(92.5)
    assert all(b[1] - b[0] <= 10 + 1e-12 for b in bins) and len(bins) == 10
    assert e["n"] > 0.7 * 256 * 256  # pi/4 of the grid lies inside the circle


def test_focal_error_is_linear_in_field_angle(eqd):
    """Equidistant with f (1 + eps): the error at field angle theta is eps * theta / (1 + eps).

    Pixels are uniform in the image, so inside a bin [lo, hi] (r proportional to theta) the mean
    theta is 2/3 (hi^3 - lo^3) / (hi^2 - lo^2).
    """
    eps = 1e-3
    est = eqd.with_params(f=eqd.f * (1 + eps))
    e = acc.angular_error(eqd, est, bin_deg=5.0)
    for lo, hi, mean in e["by_field_angle"][1:]:
        mid = math.radians(2 / 3 * (hi ** 3 - lo ** 3) / (hi ** 2 - lo ** 2))
        assert mean == pytest.approx(eps / (1 + eps) * mid * ARCMIN, rel=0.01)
    assert e["max"] == pytest.approx(eps / (1 + eps) * math.radians(92.5) * ARCMIN, rel=1e-3)


def test_principal_point_shift_and_centre_error(eqd):
    est = eqd.with_params(principal_point=(eqd.principal_point[0] + 1.0, eqd.principal_point[1]))
    assert acc.centre_error_px(eqd, est) == pytest.approx(1.0)
    e = acc.angular_error(eqd, est, bin_deg=2.0)
    # near the axis a 1 px shift is 1/f rad
    assert e["by_field_angle"][0][2] == pytest.approx(1.0 / eqd.f * ARCMIN, rel=0.02)


def test_best_rotation_recovers_a_rotation():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(500, 3))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    Q = euler_rotation("zyx", (20.0, -7.0, 3.0))
    b = a @ Q.T
    Qh = acc.best_rotation(a, b)
    assert np.abs(Qh - Q).max() < 1e-12


def test_spherical_residual_zero_for_truth_and_sigma_scaled(eqd):
    t = synthetic_room(eqd)
    assert acc.spherical_residual(eqd, from_truth(t)) < 1e-9  # measured 1.3e-12 arcmin
    s = acc.spherical_residual(eqd, from_truth(t, sigma_px=0.5, seed=1))
    # one coordinate of the noise is across the curve: about sigma / f rad (equidistant, dtheta/dr = 1/f;
    # tangentially sin(theta)/r is smaller, so a bit less on average)
    assert 0.6 * 0.5 / eqd.f * ARCMIN < s < 1.05 * 0.5 / eqd.f * ARCMIN  # measured 10.31 of 11.29


def test_approximation_floor_zero_in_family_positive_outside():
    m = lens.preset("stereographic", (256, 256), 185.0)
    assert acc.approximation_floor(m, *best_member(m, "stereographic"))["mean"] < 1e-6
    f = acc.approximation_floor(m, *best_member(m, "equidistant"))
    assert f["mean"] > 100  # measured 217.6 arcmin: one f cannot turn 2 tan(t/2) into t
    assert acc.approximation_floor(m, *best_member(m, "paper_poly"))["mean"] < 0.1  # measured 0.0543


def test_valley_records_and_plot(tmp_path, eqd):
    rec = acc.ambiguity_valley(eqd, from_truth(synthetic_room(eqd)), [0.5, 1.0, 2.0])
    assert [r["a"] for r in rec] == [0.5, 1.0, 2.0]
    assert rec[1]["error_mean_arcmin"] < 1e-9
    assert rec[0]["rim_deg"] == pytest.approx(math.degrees(math.atan2(0.5 * math.sin(math.radians(92.5)),
                                                                      math.cos(math.radians(92.5)))))
    png = acc.plot_valley(rec, tmp_path / "valley.png")
    data = open(png, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_max_field_restricts_pixels(eqd):
    est = eqd.with_params(f=eqd.f * 1.001)
    full = acc.angular_error(eqd, est)
    low = acc.angular_error(eqd, est, max_field_deg=45.0)
    assert low["max"] <= 45 * 60 * 0.001 / 1.001 * 1.001 and low["n"] < full["n"]
