"""The float32 map builder and the float32 Jacobian against their float64 definitions.

``build_map`` computes in float32 on threads; ``exact_map`` is the float64
reference (every pixel through ``view.rays_at`` and ``lens.project``, as the
map was built before).  The accuracy bound is ``MAP_ACCURACY`` (3e-7) times
the larger source side; measured values beside each assertion (this machine,
numpy 2.4).
"""
import numpy as np
import pytest

from core import lens as L
from core.errors import UsageError
from correction import make_view
from correction import maps as M

KINDS = {"perspective": {"fov_deg": 100, "yaw": 20.0, "pitch": -10.0, "roll": 5.0}, "equirect": {},
         "equirect_turned": {"yaw": 30.0, "pitch": 20.0, "roll": -8.0}, "cylindrical": {"vfov_deg": 100},
         "cubemap": {"face": "right"}}


def _lens(name, size=(512, 512)):
    return L.preset(name, size, fov_deg=170.0 if name == "orthographic" else 185.0)


def _view(kind, w=300, h=260):
    return make_view("equirect" if kind == "equirect_turned" else kind, w, h, **KINDS[kind])


@pytest.mark.parametrize("name", list(L.MODELS))
def test_fast_map_equals_the_float64_map(name):
    """Every model x view kind: the same valid mask pixel for pixel, entries within the stated accuracy."""
    m = _lens(name)
    worst, rim = 0.0, 0
    for kind in KINDS:
        v = _view(kind)
        M.clear_cache()
        mp = M.build_map(m, v)
        ex, ey, ok = M.exact_map(m, v)
        assert mp.map_x.dtype == np.float32 and mp.map_y.dtype == np.float32
        assert np.array_equal(mp.valid, ok), (kind, int((mp.valid != ok).sum()))
        assert ok.any(), kind
        rim += int((~ok).sum())
        assert np.all(mp.map_x[~ok] == M.INVALID) and np.all(mp.map_y[~ok] == M.INVALID)
        err = np.maximum(np.abs(mp.map_x - ex), np.abs(mp.map_y - ey))[ok].max()
        worst = max(worst, err)
    assert rim > 1000                 # both sides of the rim are exercised (the 185 deg panoramas)
    # measured 5e-5 .. 1.3e-4 px at 512^2 (paper_poly's equirect the largest)
    assert worst <= M.MAP_ACCURACY * 512, worst


@pytest.mark.parametrize("name", ["equisolid", "kannala_brandt"])
def test_fast_map_accuracy_on_a_large_image(name):
    """The bound scales with the coordinates: a 4096^2 source (measured 5.3e-4 / 6.3e-4 px)."""
    m = L.preset(name, (4096, 4096))
    v = make_view("equirect", 256, 256)
    mp = M.build_map(m, v)
    ex, ey, ok = M.exact_map(m, v)
    assert np.array_equal(mp.valid, ok)
    err = np.maximum(np.abs(mp.map_x - ex), np.abs(mp.map_y - ey))[ok].max()
    assert err <= M.MAP_ACCURACY * 4096, err
    assert err > 1e-5           # it is float32 arithmetic (not a float64 map rounded: that is 1.2e-4 here)


def _second_difference_max(a, ok, axis):
    """max |a[i-1] - 2 a[i] + a[i+1]| along ``axis`` where the three pixels are valid."""
    a = np.moveaxis(a.astype(np.float64), axis, 0)
    ok = np.moveaxis(ok, axis, 0)
    d2 = np.abs(a[:-2] - 2 * a[1:-1] + a[2:])
    both = ok[:-2] & ok[1:-1] & ok[2:]
    return float(d2[both].max()) if both.any() else 0.0


@pytest.mark.parametrize("name", list(L.MODELS))
def test_draft_map_within_the_bilinear_bound(name):
    """Every model x view kind: the draft map sees what the map sees, pixel for pixel, and its entries are
    within the bilinear interpolation bound of their cell, ``step^2 / 8 (max |f_uu| + max |f_vv|)`` with the
    second derivatives the map's own second differences (2 % more: a difference averages over two pixels;
    plus twice the map's float32 accuracy).  Measured: 0.49-0.997 of the bound, 0.13 px at most."""
    m = _lens(name)
    step = M.DRAFT_STEP
    for kind in KINDS:
        v = _view(kind)
        M.clear_cache()
        mp, dm = M.build_map(m, v), M.draft_map(m, v)
        assert np.array_equal(dm.valid, mp.valid), (kind, int((dm.valid != mp.valid).sum()))
        ok = mp.valid
        assert np.all(dm.map_x[~ok] == M.INVALID) and not dm.key == mp.key
        for a, b in ((mp.map_x, dm.map_x), (mp.map_y, dm.map_y)):
            bound = 1.02 * step ** 2 / 8 * (_second_difference_max(a, ok, 0) + _second_difference_max(a, ok, 1))
            err = float(np.abs(a - b)[ok].max())
            assert err <= bound + 2 * M.MAP_ACCURACY * 512, (kind, err, bound)
            assert err > 0                  # interpolated, not computed exactly everywhere


def test_rim_pixels_decided_as_in_float64():
    """A view whose pixels straddle the FOV limit at many rows: the mask is the float64 mask exactly."""
    m = _lens("equidistant", (256, 256))
    v = make_view("equirect", 400, 101, fov_deg=220.0, vfov_deg=40.0)
    mp = M.build_map(m, v)
    d, _ = v.rays()
    theta = np.degrees(np.arccos(np.clip(d[..., 2], -1, 1)))
    assert np.array_equal(mp.valid, theta <= 92.5 + 1e-9)


def test_threads_do_not_change_the_map():
    m = _lens("kannala_brandt")
    v = _view("perspective", 640, 480)
    try:
        M.set_threads(1)
        M.clear_cache()
        one = M.build_map(m, v)
        j1 = one.jacobian()
        M.set_threads(3)
        M.clear_cache()
        three = M.build_map(m, v)
        j3 = three.jacobian()
    finally:
        M.set_threads()
        M.clear_cache()
    assert one is not three
    assert np.array_equal(one.map_x, three.map_x) and np.array_equal(one.map_y, three.map_y)
    assert np.array_equal(one.valid, three.valid)
    assert np.array_equal(j1, j3, equal_nan=True)


def _jacobian_float64(mx, my, ok):
    """The definition in float64: central differences where both neighbours are valid, else one-sided."""
    def diff(a, axis):
        a = np.moveaxis(a.astype(np.float64), axis, 0)
        v = np.moveaxis(ok, axis, 0)
        fwd = np.full(a.shape, np.nan)
        bwd = np.full(a.shape, np.nan)
        both = v[1:] & v[:-1]
        fwd[:-1] = np.where(both, a[1:] - a[:-1], np.nan)
        bwd[1:] = np.where(both, a[1:] - a[:-1], np.nan)
        out = np.where(np.isfinite(fwd) & np.isfinite(bwd), 0.5 * (fwd + bwd), np.where(np.isfinite(fwd), fwd, bwd))
        return np.moveaxis(np.where(v, out, np.nan), 0, axis)

    J = np.empty(mx.shape + (2, 2))
    J[..., 0, 0], J[..., 0, 1] = diff(mx, 1), diff(mx, 0)
    J[..., 1, 0], J[..., 1, 1] = diff(my, 1), diff(my, 0)
    return J.astype(np.float32)


@pytest.mark.parametrize("kind", ["equirect", "perspective"])
def test_float32_jacobian_is_the_float64_definition(kind):
    """Bit for bit: each difference of float32 entries is one correctly rounded subtraction."""
    m = _lens("equisolid")
    v = make_view(kind, 333, 257, **({"fov_deg": 200.0} if kind == "equirect" else {"fov_deg": 150.0, "yaw": 30.0}))
    mp = M.build_map(m, v)
    J = M.map_jacobian(mp.map_x, mp.map_y, mp.valid)
    assert J.dtype == np.float32
    assert np.isnan(J).any() and np.isfinite(J).any()
    assert np.array_equal(J, _jacobian_float64(mp.map_x, mp.map_y, mp.valid), equal_nan=True)
    # a lone valid pixel has no neighbours: NaN; a float64 table is differenced in float64
    ok = np.zeros((5, 6), bool)
    ok[2, 3] = True
    assert np.all(np.isnan(M.map_jacobian(np.ones((5, 6)), np.ones((5, 6)), ok)))
    mx = np.arange(30, dtype=np.float64).reshape(5, 6) * 0.5
    J64 = M.map_jacobian(mx, np.zeros((5, 6)), None)
    assert np.all(J64[..., 0, 0] == 0.5) and np.all(J64[..., 1, :] == 0)


def test_memory_check_refuses_one_line():
    with pytest.raises(UsageError, match="GiB") as e:
        M.check_memory(1 << 62, "the 99999x99999 map")
    assert "\n" not in str(e.value)
    M.check_memory(1 << 20, "a small map")
