"""quad_plant.core.rotation, the one rotation module: conventions against oracles written here
(elementary rotation matrices, Rodrigues' formula, the cross product), scalar against vectorised
forms, and what the vectorised forms do with a row that is no rotation."""
import math

import numpy as np
import pytest

from quad_plant.core.rotation import (euler_zyx, euler_zyx_many, euler_zyx_wxyz, quat_exp,
                                      quat_from_euler, quat_from_euler_many, quat_multiply,
                                      quat_rotate, quat_rotate_many, quat_yaw, rotation_matrix,
                                      skew, wrap_angle, wrap_angles)


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _random_quats(n, seed=3):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


@pytest.mark.parametrize('rpy', [(0.3, -0.2, 1.1), (-1.2, 0.7, -2.9), (0.0, 0.0, math.pi / 2),
                                 (2.5, -1.4, 0.4)])
def test_zyx_convention_against_elementary_rotations(rpy):
    r, p, y = rpy
    expected = _rz(y) @ _ry(p) @ _rx(r)          # R = Rz(yaw) Ry(pitch) Rx(roll), body -> world
    q = quat_from_euler(r, p, y)
    np.testing.assert_allclose(rotation_matrix(q), expected, atol=1e-12)
    np.testing.assert_allclose(euler_zyx(q), rpy, atol=1e-12)
    np.testing.assert_allclose(euler_zyx_wxyz(*q), rpy, atol=1e-12)
    assert quat_yaw(q) == pytest.approx(y, abs=1e-12)
    assert quat_yaw(3.0 * q) == pytest.approx(y, abs=1e-12)      # any norm
    v = np.array([0.4, -1.0, 2.0])
    np.testing.assert_allclose(quat_rotate(q, v), expected @ v, atol=1e-12)


def test_vectorised_forms_equal_the_scalar_ones():
    q = _random_quats(500)
    scalar = np.array([euler_zyx(x) for x in q])
    np.testing.assert_allclose(euler_zyx_many(q), scalar, atol=1e-12)
    rpy = scalar
    back = quat_from_euler_many(rpy)
    for a, b in zip(back, (quat_from_euler(*e) for e in rpy)):
        np.testing.assert_allclose(a, b, atol=1e-12)
    v = np.random.default_rng(4).normal(size=(500, 3))
    np.testing.assert_allclose(quat_rotate_many(q, v),
                               np.array([rotation_matrix(x) @ w for x, w in zip(q, v)]),
                               atol=1e-12)


def test_a_row_that_is_no_rotation_gives_nan_not_an_exception():
    q = np.array([[0.0, 0.0, 0.0, 0.0], [math.nan, 0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 0.0],
                  [math.inf, 0.0, 0.0, 0.0], [1e308, 1e308, 0.0, 0.0]])
    rpy = euler_zyx_many(q)
    assert np.all(np.isnan(rpy[[0, 1, 3, 4]]))
    np.testing.assert_allclose(rpy[2], 0.0, atol=1e-15)
    v = quat_rotate_many(q, np.ones((5, 3)))
    assert np.all(np.isnan(v[[0, 1, 3, 4]]))
    np.testing.assert_allclose(v[2], 1.0)
    assert euler_zyx_many(np.zeros((0, 4))).shape == (0, 3)
    assert quat_rotate_many(np.zeros((0, 4)), np.zeros((0, 3))).shape == (0, 3)


def test_one_wrap_convention_half_open_at_minus_pi():
    for a in (math.pi, -math.pi, 3 * math.pi, -3 * math.pi):
        assert wrap_angle(a) == pytest.approx(math.pi, abs=1e-12)
    for a, w in ((0.1, 0.1), (2 * math.pi + 0.1, 0.1), (-0.1, -0.1),
                 (math.pi + 0.1, -math.pi + 0.1)):
        assert wrap_angle(a) == pytest.approx(w, abs=1e-12)
    a = np.linspace(-20.0, 20.0, 4001)
    np.testing.assert_allclose(wrap_angles(a), [wrap_angle(x) for x in a], atol=1e-12)
    assert np.all((wrap_angles(a) > -math.pi) & (wrap_angles(a) <= math.pi))


def test_skew_is_the_cross_product_and_quat_exp_is_rodrigues():
    rng = np.random.default_rng(5)
    for _ in range(20):
        v, u = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(skew(v) @ u, np.cross(v, u), atol=1e-12)
        theta = rng.normal(size=3)
        a = np.linalg.norm(theta)
        k = skew(theta / a)
        rodrigues = np.eye(3) + math.sin(a) * k + (1.0 - math.cos(a)) * k @ k
        q = quat_exp(theta)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(rotation_matrix(q), rodrigues, atol=1e-12)
    # below the small-angle threshold: first order, unit norm
    q = quat_exp([1e-13, -2e-13, 0.0])
    np.testing.assert_allclose(q, [1.0, 0.5e-13, -1e-13, 0.0], atol=1e-20)
    # a rotation by theta then by -theta is none (Hamilton product, [w, x, y, z])
    np.testing.assert_allclose(quat_multiply(quat_exp([0.3, -0.1, 0.2]),
                                             quat_exp([-0.3, 0.1, -0.2])),
                               [1.0, 0.0, 0.0, 0.0], atol=1e-12)
