"""Parallel and sequential combination (paper Sec. IV), nested as in Fig. 4."""

from __future__ import annotations

import numpy as np
import pytest

import dmp
from dmp.combine import smoothstep, window


@pytest.mark.parametrize("a", [0.0, 0.3, 0.5, 1.0])
def test_parallel_weights_interpolate_between_primitives(prims, a):
    A, B = prims["A"].modulate(), prims["B"].modulate()
    both = dmp.rollout(dmp.parallel([A, B], [a, 1 - a]), dt=1e-3, t_end=1.5)
    ya = dmp.rollout(A, dt=1e-3, t_end=1.5).y
    yb = dmp.rollout(B, dt=1e-3, t_end=1.5).y
    # one linear transformation system: the combination is exactly the blend
    assert np.abs(both.y - (a * ya + (1 - a) * yb)).max() < 1e-9
    if 0 < a < 1:
        assert np.abs(both.y - ya).max() > 0.1 and np.abs(both.y - yb).max() > 0.1


def test_parallel_discrete_and_rhythmic(prims):
    node = dmp.parallel([prims["A"].modulate(time_scale=4.0), prims["heart"].modulate(scale=0.2)],
                        [0.5, 0.5])
    traj = dmp.rollout(node, dt=1e-3, t_end=6.0)
    assert np.all(np.isfinite(traj.y))
    # the rhythmic part keeps it moving after the letter's goal is reached
    assert np.ptp(traj.y[traj.t > 5.0], axis=0).max() > 0.5


def test_sequence_of_three_letters_ends_at_last_goal(prims):
    R, A, L = (prims[n] for n in "RAL")
    nodes = [R.modulate(), A.modulate(offset=[9, 0]), L.modulate(offset=[19, 0])]
    seq = dmp.sequence(nodes, t_offsets=[0.0, 1.1, 2.2],
                       windows=[(0, 0, 1.0, 1.2), (1.0, 1.2, 2.1, 2.3), (2.1, 2.3, np.inf, np.inf)])
    traj = dmp.rollout(seq, dt=1e-3, t_end=5.0)
    goal = L.goal + np.array([19, 0])
    assert np.abs(traj.y[-1] - goal).max() < 1e-3
    # and passes near each letter's goal on the way
    for p, off, t_goal in ((R, 0, 1.0), (A, 9, 2.1)):
        k = int(round(t_goal / 1e-3))
        assert np.linalg.norm(traj.y[k] - (p.goal + [off, 0])) < 0.5


def test_nested_sequence_of_parallels_and_back(prims):
    """Fig. 4 shape: sequence[ B, parallel[circle, sequence[heart, eight]] ]."""
    inner = dmp.sequence([prims["heart"].modulate(scale=0.3), prims["eight"].modulate(scale=0.3)],
                         [0.0, 3.0], [(0, 0, 3.0, 3.5), (3.0, 3.5, np.inf, np.inf)])
    par = dmp.parallel([prims["circle"].modulate(offset=[20, 5]), inner], [0.8, 0.2])
    plan = dmp.sequence([prims["B"].modulate(), par], [0.0, 1.0],
                        [(0, 0, 1.0, 1.3), (1.0, 1.3, np.inf, np.inf)])
    system = dmp.build(plan)
    assert system.system.n == 2 * 2 + 1 + 2 + 2 + 2  # y, z, B.s, circle, heart, eight
    traj = dmp.rollout(plan, dt=1e-3, t_end=10.0)
    assert np.all(np.isfinite(traj.y))
    # after the switch the motion circles around the offset centre
    late = traj.y[traj.t > 6.0]
    assert np.linalg.norm(late.mean(axis=0) - (0.8 * prims["circle"].goal + [16, 4]),
                          ) < 3.0


def test_delayed_primitive_holds_its_phase_until_start(prims):
    seq = dmp.sequence([prims["A"].modulate(), prims["L"].modulate()], [0.0, 1.5],
                       [(0, 0, 1.4, 1.5), (1.4, 1.5, np.inf, np.inf)])
    d = dmp.build(seq)
    traj = dmp.rollout(seq, dt=1e-3, t_end=2.0)
    s_L = traj.x[:, d.leaves[1][2].start]
    before = traj.t < 1.5 - 1e-9
    assert np.all(s_L[before] == 1.0)
    assert s_L[-1] < 0.7


def test_smoothstep_window():
    w = (1.0, 2.0, 3.0, 5.0)
    assert window(0.5, w) == 0.0 and window(2.5, w) == 1.0 and window(6.0, w) == 0.0
    assert window(1.5, w) == pytest.approx(0.5) and window(4.0, w) == pytest.approx(0.5)
    assert smoothstep(0.25) == pytest.approx(3 * 0.0625 - 2 * 0.015625)
    us = np.linspace(0, 1, 101)
    vals = [smoothstep(u) for u in us]
    assert np.all(np.diff(vals) >= 0)
    assert window(1.0, (1.0, 1.0, np.inf, np.inf)) == 1.0  # a hard switch at t1


def test_combination_preconditions(prims, demos):
    from contraction.errors import InputError

    A = prims["A"].modulate()
    with pytest.raises(InputError, match="weights"):
        dmp.parallel([A, A], [0.5, -0.1])
    with pytest.raises(InputError, match="t1 <= t2 <= t3 <= t4"):
        dmp.sequence([A], [0.0], [(0.0, 2.0, 1.0, 3.0)])
    t, y = demos["A"]
    slow = dmp.learn(t * 2, y)  # another tau: re-timed with its own transformation system
    assert len(dmp.build(dmp.parallel([A, slow.modulate()], [0.5, 0.5])).retimed) == 1
    other = dmp.learn(t, y, alpha_z=50.0, beta_z=12.5)
    with pytest.raises(InputError, match="share alpha_z"):
        dmp.build(dmp.parallel([A, other.modulate()], [0.5, 0.5]))


def test_delayed_rhythmic_phase_passes_zero_at_its_start(prims):
    h = prims["heart"]
    seq = dmp.sequence([prims["A"].modulate(), h.modulate(time_scale=2.0)], [0.0, 1.25],
                       [(0, 0, 1.2, 1.3), (1.2, 1.3, np.inf, np.inf)])
    d = dmp.build(seq)
    traj = dmp.rollout(seq, dt=1e-3, t_end=2.0)
    osc = traj.x[:, d.leaves[1][2]]
    k = 1250
    np.testing.assert_allclose(osc[k], [h.gamma, 0.0], atol=1e-9)
    from dmp.canonical import phase_angle

    phi = np.unwrap(phase_angle(osc[:, 0], osc[:, 1]))
    np.testing.assert_allclose(phi - phi[k], (traj.t - 1.25) / (2.0 * h.tau), atol=1e-8)


def test_rollout_refuses_uncertified_nodes(prims):
    from dmp.certify import Options

    node = prims["A"].modulate()
    strict = Options(cond_bound=10.0)  # no positive rate exists under this bound
    with pytest.raises(dmp.UncertifiedError, match="not certified"):
        dmp.rollout(node, dt=1e-3, t_end=0.1, options=strict)
    with pytest.warns(RuntimeWarning, match="uncertified"):
        traj = dmp.rollout(node, dt=1e-3, t_end=0.1, options=strict, allow_uncertified=True)
    assert not traj.compiled
    assert dmp.rollout(node, dt=1e-3, t_end=0.1).compiled
