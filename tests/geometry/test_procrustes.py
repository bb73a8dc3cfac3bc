import numpy as np
import pytest

from rio3d.geometry.procrustes import kabsch
from rio3d.geometry.rotations import random_rotation
from rio3d.geometry.transforms import apply_transform, make_transform


@pytest.fixture
def rng():
    return np.random.default_rng(1)


def test_recovers_known_transform(rng):
    P = rng.normal(size=(30, 3))
    T = make_transform(random_rotation(rng), rng.normal(size=3))
    est = kabsch(P, apply_transform(T, P))
    np.testing.assert_allclose(est, T, atol=1e-9)


def test_weights_ignore_outliers(rng):
    P = rng.normal(size=(40, 3))
    T = make_transform(random_rotation(rng), [0.5, -1, 2])
    Q = apply_transform(T, P)
    Q[:10] += rng.normal(scale=5, size=(10, 3))
    w = np.ones(40)
    w[:10] = 0
    np.testing.assert_allclose(kabsch(P, Q, w), T, atol=1e-9)


def test_reflection_is_not_returned(rng):
    P = rng.normal(size=(20, 3))
    Q = P * np.array([1, 1, -1])  # a mirror image: best orthogonal fit is a reflection
    T = kabsch(P, Q)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
    T_ref = kabsch(P, Q, allow_reflection=True)
    assert np.linalg.det(T_ref[:3, :3]) == pytest.approx(-1.0)


def test_scale(rng):
    P = rng.normal(size=(20, 3))
    R = random_rotation(rng)
    Q = 2.5 * P @ R.T + 1.0
    T = kabsch(P, Q, estimate_scale=True)
    np.testing.assert_allclose(apply_transform(T, P), Q, atol=1e-9)


def test_batched(rng):
    P = rng.normal(size=(7, 3, 3))
    Ts = np.stack([make_transform(random_rotation(rng), rng.normal(size=3)) for _ in range(7)])
    Q = apply_transform(Ts, P)
    np.testing.assert_allclose(kabsch(P, Q), Ts, atol=1e-8)


def test_bad_shapes():
    with pytest.raises(ValueError):
        kabsch(np.zeros((3, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError):
        kabsch(np.zeros((3, 3)), np.zeros((3, 3)), weights=-np.ones(3))


def test_zero_weights_give_identity():
    np.testing.assert_allclose(kabsch(np.ones((3, 3)), np.zeros((3, 3)), np.zeros(3)), np.eye(4))
