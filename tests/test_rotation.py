"""One rotation helper: each former helper's matrices, reproduced bit for bit.

The project had six rotation helpers in four Euler orders (views, the
oracle, the extraction tests' room, scene poses, camera motion, the sweep's
procedural scene).  Their formulas are written out here as they were; the
one helper (:func:`core.geometry.rotation`, :func:`core.geometry.euler_rotation`)
must give the same float64 matrices, not merely close ones.
"""
import math

import numpy as np
import pytest

from core import views as V
from core.geometry import euler_rotation, rotation
from scenes.geometry import pose_from_angles
from scenes.render import MOTION_AXES


def _rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]], float)


def _ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]], float)


def _rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]], float)


def _former_rot_axis(axis, angle_rad):
    """``scenes.geometry.rot_axis`` (Rodrigues), as it was."""
    k = np.asarray(axis, float)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle_rad) * K + (1 - math.cos(angle_rad)) * K @ K


def _former_synth_rotation(yaw, pitch, roll):
    """``solvers.extract_synth.rotation``: ``Rz @ Rx @ Ry``, numpy trigonometry."""
    a, b, c = np.radians([yaw, pitch, roll])
    ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rz @ rx @ ry


ANGLES = [tuple(float(x) for x in a) for a in np.random.default_rng(0).uniform(-200, 200, (200, 3))] + \
    [(0.0, 0.0, 0.0), (90.0, -90.0, 180.0), (17.0, -23.0, 11.0), (30.0, -20.0, 10.0)]


def test_single_axis_matches_the_textbook_matrices():
    for a in np.linspace(-7, 7, 57):
        assert np.array_equal(rotation("x", a), _rx(a))
        assert np.array_equal(rotation("y", a), _ry(a))
        assert np.array_equal(rotation("z", a), _rz(a))
    # active and right-handed: x turns towards y about z, y towards z about x, z towards x about y
    e = np.eye(3)
    np.testing.assert_allclose(rotation("z", math.pi / 2) @ e[0], e[1], atol=1e-15)
    np.testing.assert_allclose(rotation("x", math.pi / 2) @ e[1], e[2], atol=1e-15)
    np.testing.assert_allclose(rotation("y", math.pi / 2) @ e[2], e[0], atol=1e-15)
    with pytest.raises(ValueError):
        rotation("w", 1.0)


@pytest.mark.parametrize("angles", ANGLES[:50] + ANGLES[-4:])
def test_former_call_sites_are_reproduced(angles):
    y, p, r = angles
    ry, pr, rr = (math.radians(a) for a in angles)
    # core.views.rotation(yaw, pitch, roll) = Ry @ Rx @ Rz (and View.R)
    assert np.array_equal(euler_rotation("yxz", angles), _ry(ry) @ _rx(pr) @ _rz(rr))
    assert np.array_equal(V.PerspectiveView(8, 8, y, p, r, fov_deg=90.0).R, _ry(ry) @ _rx(pr) @ _rz(rr))
    # scenes.geometry.pose_from_angles(rx, ry, rz) = Rx @ Ry @ Rz
    assert np.array_equal(np.array(pose_from_angles(*angles)["R_world_from_cam"]), _rx(ry) @ _ry(pr) @ _rz(rr))
    # solvers.oracle.rotation_xyz((rx, ry, rz)) = Rz @ Ry @ Rx
    assert np.array_equal(euler_rotation("zyx", angles[::-1]), _rz(rr) @ _ry(pr) @ _rx(ry))
    # solvers.extract_synth.rotation(yaw, pitch, roll) = Rz(roll) @ Rx(pitch) @ Ry(yaw)
    assert np.array_equal(euler_rotation("zxy", (r, p, y)), _former_synth_rotation(y, p, r))
    # harness.runner.sweep._rot(axis, rad): the single-axis matrices
    # scenes.render.motion_poses: rot_axis about the camera's unit axes (Rodrigues)
    for ax in (*MOTION_AXES.values(), (0.3, -0.2, 0.9)):
        assert np.array_equal(rotation(ax, ry), _former_rot_axis(ax, ry))


def test_cube_faces_keep_their_orientation():
    for face, (fy, fp) in V.CUBE_FACES.items():
        f = V.cubemap_face(face, 16, yaw=12.0, pitch=-5.0)
        want = (_ry(math.radians(12.0)) @ _rx(math.radians(-5.0))) @ (_ry(math.radians(fy)) @ _rx(math.radians(fp)))
        np.testing.assert_allclose(f.R, want, atol=1e-12)
