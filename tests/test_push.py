"""dmp.rollout(..., push=(t_push, dy, dyd)) (issue #17): the robot bumped during a rollout.

The deviation from the unpushed rollout obeys the linear transformation system alone; the
phases and re-timed leaves' own systems are untouched; the pushed rollout is RK4 restarted
from the pushed state (checked against dmp.Runner restarted with set_state in
tests/test_runner.py, and here against the closed-loop compiled rollout restarted)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

import dmp
from dmp.compose import build
from dmp.integrate import cached_rollout_function

DT = 1e-3


@pytest.fixture(scope="module")
def slow_a(prims):
    """A letter at tau = 1.5 (the velocity push enters z as tau dyd)."""
    return prims["A"].modulate(time_scale=1.5, offset=[0.2, -0.1])


@pytest.fixture(scope="module")
def mixed(prims):
    """A tree with a re-timed leaf (its own transformation system is a state)."""
    return dmp.parallel([prims["B"].modulate(), prims["eight"].modulate(
        scale=0.3, time_scale=0.25)], [1.0, 1.0])


def _transformation_matrix(alpha_z, beta_z, tau):
    return np.array([[0.0, 1.0], [-alpha_z * beta_z, -alpha_z]]) / tau


def test_a_zero_push_is_no_push(slow_a, mixed):
    for node in (slow_a, mixed):
        ref = dmp.rollout(node, DT, 1.2)
        for t_push in (0.0, 0.3, 1.2):
            got = dmp.rollout(node, DT, 1.2, push=(t_push, 0, [0.0, 0.0]))
            scale = np.maximum(np.abs(ref.x).max(axis=0), 1.0)
            assert (np.abs(got.x - ref.x) <= 1e-12 * scale).all()
            np.testing.assert_array_equal(got.t, ref.t)
            assert got.compiled == ref.compiled and got.dims == ref.dims


def test_the_push_lands_at_its_sample_and_nothing_else_moves(mixed):
    dy, dyd = np.array([0.02, -0.01]), np.array([0.5, 0.2])
    ref = dmp.rollout(mixed, DT, 1.2)
    got = dmp.rollout(mixed, DT, 1.2, push=(0.3, dy, dyd))  # 0.3 / 1e-3 = 299.99999999999994
    k = 300
    np.testing.assert_array_equal(got.x[:k], ref.x[:k])
    np.testing.assert_allclose(got.y[k] - ref.y[k], dy, rtol=0, atol=1e-13)
    np.testing.assert_allclose(got.yd[k] - ref.yd[k], dyd, rtol=0, atol=1e-12)
    # phases and the re-timed leaf's own (y_l, z_l): the robot was bumped, not the plan
    np.testing.assert_array_equal(got.x[:, 4:], ref.x[:, 4:])
    assert np.abs(got.y[k + 10] - ref.y[k + 10]).max() > 1e-3  # tau = 0.25: it decays fast
    # a push at the end changes the last sample only
    end = dmp.rollout(mixed, DT, 1.2, push=(1.2, dy, dyd))
    np.testing.assert_array_equal(end.x[:-1], ref.x[:-1])
    np.testing.assert_allclose(end.y[-1] - ref.y[-1], dy, rtol=0, atol=1e-13)


def test_the_push_is_the_transformation_systems_response(slow_a):
    """(y, z) pushed minus nominal = expm(A (t - t_push)) (dy, tau dyd) to 1e-9 of its
    largest value, at a step where RK4's own error is below that (it shrinks as dt^4:
    measured 7e-8 at dt = 1e-3, 2.7e-10 at 2.5e-4)."""
    dsys = build(slow_a)
    A = _transformation_matrix(dsys.alpha_z, dsys.beta_z, dsys.tau)
    dy, dyd = np.array([0.01, -0.02]), np.array([0.4, 0.3])
    errs = {}
    for dt in (5e-4, 2.5e-4):
        ref = dmp.rollout(slow_a, dt, 0.8)
        got = dmp.rollout(slow_a, dt, 0.8, push=(0.3, dy, dyd))
        k = round(0.3 / dt)
        at = np.linspace(k, len(got.t) - 1, 80).round().astype(int)  # 80 samples after it
        want = np.array([scipy.linalg.expm(A * (got.t[j] - got.t[k])) for j in at]) \
            @ np.vstack([dy, dsys.tau * dyd])
        dev = np.stack([got.y[at] - ref.y[at], dsys.tau * (got.yd[at] - ref.yd[at])], axis=1)
        errs[dt] = max(float(np.abs(dev[:, i] - want[:, i]).max() / np.abs(want[:, i]).max())
                       for i in range(2))
    assert errs[2.5e-4] <= 1e-9
    assert 10 < errs[5e-4] / errs[2.5e-4] < 24  # RK4's order: 2^4, not a modelling error


def test_the_push_is_rk4_restarted_from_the_pushed_state(prims):
    """Against the closed-loop compiled rollout run to the push, pushed and run on, for a
    sequence (its input varies in time: the restart must keep the clock)."""
    inf = math.inf
    node = dmp.sequence([prims["R"].modulate(), prims["L"].modulate(offset=[5, 0])],
                        [0.0, 1.0], [(0, 0, 0.9, 1.1), (0.9, 1.1, inf, inf)])
    k, total = 1000, 1600  # the push in the middle of the hand-over
    dy, dyd = np.array([-0.03, 0.04]), np.array([0.2, -0.6])
    got = dmp.rollout(node, DT, total * DT, push=(k * DT, dy, dyd))
    dsys = build(node)
    before, _ = cached_rollout_function(dsys.system, DT, k, compiled=True)
    X1 = np.asarray(before(dsys.x0, (np.arange(k) * DT).reshape(1, -1))).T
    x = X1[-1].copy()
    x[:2] += dy
    x[2:4] += dsys.tau * dyd
    after, _ = cached_rollout_function(dsys.system, DT, total - k, compiled=True)
    X2 = np.asarray(after(x, (np.arange(k, total) * DT).reshape(1, -1))).T
    want = np.vstack([dsys.x0, X1[:-1], x, X2])
    scale = np.maximum(np.abs(want).max(axis=0), 1.0)
    assert (np.abs(got.x - want) <= 1e-12 * scale).all(), np.abs(got.x - want).max()


def test_push_with_the_default_duration(slow_a):
    ref = dmp.rollout(slow_a, DT)
    got = dmp.rollout(slow_a, DT, None, (0.5, [0.01, 0.0], 0.0))
    assert got.t[-1] == ref.t[-1] and np.abs(got.y[500] - ref.y[500] - [0.01, 0.0]).max() < 1e-13


@pytest.mark.parametrize("push, kind, text", [
    ((0.3005, 0.0, 0.0), ValueError, r"on the step grid .*nearest are 0\.3 and 0\.301"),
    ((-0.1, 0.0, 0.0), ValueError, r"t_push in \[0, t_end = 1\]"),
    ((1.001, 0.0, 0.0), ValueError, r"t_push in \[0, t_end = 1\]"),
    ((math.nan, 0.0, 0.0), ValueError, "finite time"),
    (("0.3", 0.0, 0.0), ValueError, "finite time"),
    ((True, 0.0, 0.0), ValueError, "finite time"),
    ((0.3, [1.0, 2.0, 3.0], 0.0), ValueError, r"dy of shape \(2,\)"),
    ((0.3, 0.0, [np.inf, 0.0]), ValueError, "dyd to be finite"),
    ((0.3, "up", 0.0), TypeError, "dy as 2 numbers"),
    ((0.3, 0.0), TypeError, r"push = \(t_push, dy, dyd\)"),
    (0.3, TypeError, r"push = \(t_push, dy, dyd\)"),
    ({"t": 0.3}, TypeError, r"push = \(t_push, dy, dyd\)"),
])
def test_bad_push_gets_one_line(slow_a, push, kind, text):
    with pytest.raises(kind, match=text) as err:
        dmp.rollout(slow_a, DT, 1.0, push=push)
    assert "\n" not in str(err.value)
