import numpy as np
import pytest

from rio3d.geometry.rotations import (
    axis_angle_matrix,
    quarter_residual_rad,
    random_rotation,
    rotation_angle_deg,
    rotation_z,
    tilt_angle_deg,
    yaw_rad,
)
from rio3d.geometry.transforms import (
    apply_transform,
    invert_transform,
    is_rigid,
    make_transform,
    transform_normals,
)


def test_apply_known_motion():
    T = make_transform(rotation_z(np.pi / 2), [1.0, 0.0, 0.0])
    out = apply_transform(T, np.array([[1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(out, [[1.0, 1.0, 0.0]], atol=1e-12)


def test_invert_roundtrip_and_batch():
    rng = np.random.default_rng(0)
    Ts = np.stack([make_transform(random_rotation(rng), rng.normal(size=3)) for _ in range(5)])
    inv = invert_transform(Ts)
    np.testing.assert_allclose(inv @ Ts, np.broadcast_to(np.eye(4), Ts.shape), atol=1e-12)
    np.testing.assert_allclose(invert_transform(Ts[0]), np.linalg.inv(Ts[0]), atol=1e-12)


def test_apply_keeps_float32():
    pts = np.zeros((4, 3), np.float32)
    assert apply_transform(np.eye(4), pts).dtype == np.float32
    assert transform_normals(np.eye(4), pts).dtype == np.float32


def test_rotation_angles():
    assert rotation_angle_deg(rotation_z(np.radians(37))) == pytest.approx(37)
    assert rotation_angle_deg(np.eye(3)) == pytest.approx(0)
    R = axis_angle_matrix([1, 0, 0], np.radians(25))
    assert tilt_angle_deg(R) == pytest.approx(25)
    assert tilt_angle_deg(rotation_z(1.0)) == pytest.approx(0, abs=1e-6)
    batch = rotation_z(np.radians([10.0, 20.0]))
    np.testing.assert_allclose(rotation_angle_deg(batch), [10, 20])


@pytest.mark.parametrize("deg", [-179.0, -100.0, -45.0, -10.0, 0.0, 37.0, 44.9, 91.0, 135.0,
                                 180.0])
def test_yaw_and_its_remainder_after_quarter_turns(deg):
    a = np.radians(deg)
    assert np.cos(yaw_rad(rotation_z(a)) - a) == pytest.approx(1.0)
    r = quarter_residual_rad(a)
    assert -np.pi / 4 <= r < np.pi / 4
    q = (a - r) / (np.pi / 2)
    assert q == pytest.approx(round(q), abs=1e-9)  # a quarter turn apart
    # a small tilt does not change the yaw much
    tilted = rotation_z(a) @ axis_angle_matrix([1, 0, 0], np.radians(3))
    assert np.cos(yaw_rad(tilted) - a) == pytest.approx(1.0, abs=1e-6)


def test_is_rigid():
    assert is_rigid(make_transform(rotation_z(0.3), [1, 2, 3]))
    bad = np.eye(4)
    bad[0, 0] = 2
    assert not is_rigid(bad)
    assert not is_rigid(np.diag([1.0, 1.0, -1.0, 1.0]))
