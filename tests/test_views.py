"""Output views: conventions, the inverse, cube faces."""
import math

import numpy as np
import pytest

from core import views as V
from core.errors import UsageError


@pytest.mark.parametrize("view", [
    V.PerspectiveView(64, 48, 20.0, -10.0, 5.0, fov_deg=100.0),
    V.EquirectView(90, 80, 10.0, 0.0, 0.0, fov_deg=185.0, vfov_deg=170.0),
    V.CylindricalView(100, 60, 0.0, 15.0, 0.0, fov_deg=185.0, vfov_deg=120.0),
])
def test_project_inverts_rays_at(view):
    d, ok = view.rays()
    assert ok.all()
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, atol=1e-12)
    px, ok = view.project(d.reshape(-1, 3))
    u, v = np.meshgrid(np.arange(view.width), np.arange(view.height))
    assert ok.all()
    np.testing.assert_allclose(px, np.stack([u.ravel(), v.ravel()], 1), atol=1e-9)


def test_conventions():
    # centre pixel looks along the view axis; +yaw looks right (+x), +pitch looks up (-y)
    v = V.PerspectiveView(65, 65, fov_deg=90.0)
    d, _ = v.rays_at(32.0, 32.0)
    np.testing.assert_allclose(d, [0, 0, 1], atol=1e-15)
    d, _ = V.PerspectiveView(65, 65, yaw=30.0, fov_deg=90.0).rays_at(32.0, 32.0)
    np.testing.assert_allclose(d, [math.sin(math.radians(30)), 0, math.cos(math.radians(30))], atol=1e-15)
    d, _ = V.PerspectiveView(65, 65, pitch=30.0, fov_deg=90.0).rays_at(32.0, 32.0)
    np.testing.assert_allclose(d, [0, -math.sin(math.radians(30)), math.cos(math.radians(30))], atol=1e-15)
    # the right edge of a 90 deg view is 45 deg off axis (pixel edge at u = w - 0.5)
    d, _ = v.rays_at(64.5, 32.0)
    assert math.degrees(math.atan2(d[0], d[2])) == pytest.approx(45.0, abs=1e-12)
    # equirect: pixel edges span exactly the longitude range
    e = V.EquirectView(100, 50, fov_deg=180.0, vfov_deg=90.0)
    d, _ = e.rays_at(-0.5, 24.5)
    assert math.degrees(math.atan2(d[0], d[2])) == pytest.approx(-90.0, abs=1e-12)


def test_cube_faces_tile_the_sphere():
    dirs = {f: V.cubemap_face(f, 3).rays_at(1.0, 1.0)[0] for f in V.CUBE_FACES}
    np.testing.assert_allclose(dirs["front"], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(dirs["right"], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(dirs["back"], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(dirs["up"], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(dirs["down"], [0, 1, 0], atol=1e-12)
    with pytest.raises(UsageError, match="valid: front"):
        V.cubemap_face("sideways", 8)


@pytest.mark.parametrize("make,msg", [
    (lambda: V.PerspectiveView(0, 10), "size must be positive"),
    (lambda: V.PerspectiveView(10, 10, fov_deg=180.0), "fov must be in"),
    (lambda: V.CylindricalView(10, 10, vfov_deg=180.0), "vfov in"),
    (lambda: V.view_from_dict({"kind": "fisheye2"}), "valid: perspective"),
])
def test_bad_views(make, msg):
    with pytest.raises(UsageError, match=msg):
        make()
