"""dmp.quaternion against scipy's Rotation (an independent implementation)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dmp import quaternion as qt

RNG = np.random.default_rng(7)


def _xyzw(q):
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _wxyz(q):
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def _same_rotation(a, b, tol=1e-12):
    d = np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))
    assert d.max() <= tol, d.max()


def test_product_exp_log_and_matrices_agree_with_scipy():
    ra, rb = Rotation.random(200, random_state=1), Rotation.random(200, random_state=2)
    a, b = _wxyz(ra.as_quat()), _wxyz(rb.as_quat())
    _same_rotation(qt.multiply(a, b), _wxyz((ra * rb).as_quat()))
    np.testing.assert_allclose(qt.to_matrix(a), ra.as_matrix(), atol=1e-14)
    _same_rotation(qt.from_matrix(ra.as_matrix()), a)
    v = ra.as_rotvec()
    np.testing.assert_allclose(qt.log(a), v, atol=1e-12)
    _same_rotation(qt.exp(v), a)
    np.testing.assert_allclose(qt.angle(a), np.linalg.norm(v, axis=-1), atol=1e-12)


@pytest.mark.parametrize("theta", [0.0, 1e-300, 1e-12, 1e-6, 1.0, 3.0, np.pi - 1e-9])
def test_log_inverts_exp_at_every_angle(theta):
    u = RNG.normal(size=3)
    v = theta * u / np.linalg.norm(u)
    back = qt.log(qt.exp(v))
    assert np.linalg.norm(back - v) <= 1e-15 + 1e-12 * theta
    assert np.isclose(qt.angle(qt.exp(v)), theta, rtol=1e-12, atol=1e-300)


def test_chart_is_the_geodesic_distance_and_left_rotation_is_linear_in_it():
    """||to_chart(q, c)|| is the angle of q c*; rotating the whole movement on the left by P
    maps its chart vector v (at c) to P v (at P c): the rule orientation modulation uses."""
    q = _wxyz(Rotation.random(50, random_state=3).as_quat())
    c = _wxyz(Rotation.random(random_state=4).as_quat())
    v = qt.to_chart(q, c)
    want = (Rotation.from_quat(_xyzw(q)) * Rotation.from_quat(_xyzw(c)).inv()).magnitude()
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), want, atol=1e-12)
    _same_rotation(qt.from_chart(v, c), q)
    P = _wxyz(Rotation.random(random_state=5).as_quat())
    Pm = qt.to_matrix(P)
    np.testing.assert_allclose(qt.to_chart(qt.multiply(P, q), qt.multiply(P, c)), v @ Pm.T,
                               atol=1e-12)


def test_left_jacobian_maps_chart_velocity_to_angular_velocity():
    v0, dv = RNG.normal(size=3), RNG.normal(size=3)
    c = _wxyz(Rotation.random(random_state=6).as_quat())
    h = 1e-6
    R = lambda s: qt.to_matrix(qt.from_chart(v0 + s * dv, c))  # noqa: E731
    Rdot = (R(h) - R(-h)) / (2 * h)
    W = Rdot @ R(0.0).T  # [omega] in the world frame
    omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
    np.testing.assert_allclose(qt.left_jacobian(v0) @ dv, omega, atol=1e-8)
    np.testing.assert_allclose(qt.left_jacobian(np.full(3, 1e-9)), np.eye(3), atol=1e-9)
