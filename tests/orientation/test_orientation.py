"""Orientation primitives on SO(3) (issue #16): learning on the log chart, left-rotation
modulation, the certificate's ball and the cut locus, and rollout refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import dmp
from contraction.errors import InputError
from dmp import quaternion as qt
from dmp.orientation import (
    OrientationPrimitive,
    learn_orientation,
    mean_orientation,
    rollout_orientation,
)
from dmp.orientation_certify import certify_orientation, invariance_bound


def _tilt_demo(T=3.0, deg=40.0):
    """A smooth discrete tilt by `deg` degrees about a turning axis (the angle comes to rest;
    the axis keeps turning, so the end is not at rest)."""
    t = np.linspace(0.0, T, 601)
    x = t / T
    ang = np.deg2rad(deg) * (10 * x**3 - 15 * x**4 + 6 * x**5)
    axis = np.stack([np.cos(t), np.sin(t), 0.5 + 0 * t], 1)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    start = qt.exp(np.array([0.2, -0.1, 0.3]))
    return t, qt.multiply(qt.exp(ang[:, None] * axis), start)


def _wrist(t, centre):
    v = np.stack([np.deg2rad(25) * np.sin(np.pi * t), np.deg2rad(10) * np.sin(2 * np.pi * t),
                  0 * t], 1)
    return qt.from_chart(v, centre)


@pytest.fixture(scope="module")
def tilt():
    t, q = _tilt_demo()
    return t, q, learn_orientation(t, q, "discrete", name="tilt")


@pytest.fixture(scope="module")
def wrist():
    c = qt.exp(np.array([0.3, 0.1, -0.2]))
    t = np.linspace(0.0, 2.0, 401)
    return c, learn_orientation(t, _wrist(t, c), "rhythmic", name="wrist")


def _angle_between(a, b):
    return qt.angle(qt.multiply(a, qt.conjugate(b)))


def test_a_discrete_tilt_is_reproduced_to_1e_3_rad(tilt):
    t, q, prim = tilt
    tr = rollout_orientation(prim, dt=1e-3, t_end=3.0)
    k = np.rint(t / 1e-3).astype(int)
    assert _angle_between(tr.q[k], q).max() < 1e-3
    assert _angle_between(tr.q[-1:], q[-1:])[0] < 1e-3  # at the goal
    np.testing.assert_allclose(np.linalg.norm(tr.q, axis=1), 1.0, atol=1e-12)


def test_a_rhythmic_wrist_rotation_is_reproduced_to_1e_3_rad(wrist):
    c, prim = wrist
    tr = rollout_orientation(prim, dt=1e-3, t_end=8.0)
    late = tr.t >= 4.0  # the transformation system's start-up transient has gone
    assert _angle_between(tr.q[late], _wrist(tr.t[late], c)).max() < 1e-3
    np.testing.assert_allclose(prim.centre, mean_orientation(_wrist(np.linspace(0, 2, 401)[:-1],
                                                                    c)), atol=1e-9)


def test_the_angular_velocity_is_that_of_the_rolled_out_orientation(tilt):
    tr = rollout_orientation(tilt[2], dt=1e-3, t_end=3.0)
    R = qt.to_matrix(tr.q)
    W = (R[2:] - R[:-2]) / 2e-3 @ np.swapaxes(R[1:-1], 1, 2)
    omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], 1)
    assert np.abs(omega - tr.omega[1:-1]).max() < 1e-3 * np.abs(tr.omega).max()


def test_a_left_rotation_rotates_the_whole_movement_in_the_world_frame(tilt):
    P = Rotation.from_euler("zyx", [50, -20, 10], degrees=True).as_matrix()
    prim = tilt[2]
    base = rollout_orientation(prim, dt=1e-3, t_end=2.0)
    moved = rollout_orientation(prim.modulate(rotation=P), dt=1e-3, t_end=2.0)
    want = qt.multiply(qt.from_matrix(P), base.q)
    assert _angle_between(moved.q, want).max() < 1e-9
    np.testing.assert_allclose(moved.omega, base.omega @ P.T, atol=1e-9)


def test_exp_is_1_lipschitz_on_the_ball():
    """angle(Exp(v1) Exp(v2)^T) <= ||v1 - v2|| for ||v_i|| < pi: the reason a chart rate is
    an SO(3) rate."""
    rng = np.random.default_rng(3)
    v = rng.normal(size=(2, 20000, 3))
    v *= (math.pi * rng.uniform(0, 1, size=(2, 20000, 1)) ** 0.3 /
          np.linalg.norm(v, axis=2, keepdims=True))
    d = _angle_between(qt.exp(v[0]), qt.exp(v[1]))
    assert (d <= np.linalg.norm(v[0] - v[1], axis=1) * (1 + 1e-12) + 1e-14).all()


def test_the_certificate_states_a_ball_below_pi_that_the_motion_keeps(tilt, wrist):
    for prim in (tilt[2], wrist[1]):
        cert = certify_orientation(prim)
        assert cert.certified, cert.reason
        rho = cert.region["so3"]["geodesic_radius"]
        assert rho < math.pi
        tr = rollout_orientation(prim, dt=1e-3, t_end=6.0)
        assert np.linalg.norm(tr.v, axis=1).max() <= rho
        assert qt.angle(qt.multiply(tr.q, qt.conjugate(cert.region["so3"]["centre"]))).max() \
            <= rho + 1e-12
        assert cert.children[0].certified and cert.rate == cert.children[0].rate


def test_a_region_reaching_the_cut_locus_is_not_certified(tilt):
    for rho in (math.pi, 3.5):
        cert = certify_orientation(tilt[2], radius=rho)
        assert not cert.certified and "cut locus" in cert.reason
    bound, _ = invariance_bound(tilt[2].modulate())
    cert = certify_orientation(tilt[2], radius=float(bound) / 2)
    assert not cert.certified and "invariance" in cert.reason


def test_rollout_refuses_to_leave_the_ball(tilt):
    with pytest.raises(dmp.UncertifiedError, match="not certified|leaves the certified ball"):
        rollout_orientation(tilt[2], dt=1e-3, t_end=3.0, radius=0.3)


def test_demos_reaching_the_cut_locus_are_refused():
    t = np.linspace(0, 1, 200)
    v = np.outer(np.linspace(0, math.pi - 1e-4, 200), [0, 0, 1.0])
    q = qt.exp(v[::-1])  # from near pi to the goal
    with pytest.raises(InputError, match="cut locus"):
        learn_orientation(t, q)
    with pytest.raises(InputError, match="unit quaternions"):
        learn_orientation(t, 1.1 * qt.exp(v / 2))


def test_files_round_trip(tilt):
    prim = tilt[2]
    back = OrientationPrimitive.from_dict(prim.to_dict())
    assert back.chart.content_hash() == prim.chart.content_hash()
    np.testing.assert_array_equal(back.centre, prim.centre)
    with pytest.raises(InputError, match="centre"):
        OrientationPrimitive.from_dict({**prim.to_dict(), "centre": [2, 0, 0, 0]})
