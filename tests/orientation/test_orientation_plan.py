"""Pose primitives and combinations on SO(3) (issue #16): one chart per plan, exact where
the leaves share their centre, re-learned where they do not; continuous blends."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT

from contraction.errors import InputError
from dmp import quaternion as qt
from dmp.orientation import learn_orientation, rollout_orientation
from dmp.orientation_certify import certify_orientation
from dmp.orientation_io import load_orientation_demo
from dmp.orientation_plan import orientation_parallel, orientation_sequence, relearned_in_chart

DEMOS = ROOT / "examples" / "demos"


def _angle(a, b):
    return qt.angle(qt.multiply(a, qt.conjugate(b)))


@pytest.fixture(scope="module")
def demo():
    return load_orientation_demo(DEMOS / "pose_tilt.csv")


@pytest.fixture(scope="module")
def tilt(demo):
    t, q, _ = demo
    return learn_orientation(t, q, "discrete", name="tilt")


@pytest.fixture(scope="module")
def wrist():
    t, q, _ = load_orientation_demo(DEMOS / "wrist_rhythm.csv")
    one = t <= 2.0 + 1e-9  # one period of the three
    return learn_orientation(t[one], q[one], "rhythmic", name="wrist")


def test_a_pose_demo_is_reproduced_certified_and_moved_rigidly(demo):
    t, q, p = demo
    pose = learn_orientation(t, q, "discrete", p=p, name="tool")
    tr = rollout_orientation(pose, dt=1e-3, t_end=3.0)
    k = np.rint(t / 1e-3).astype(int)
    assert _angle(tr.q[k], q).max() < 1e-3
    assert np.abs(tr.p[k] - p).max() < 1e-3 * np.ptp(p, axis=0).max()
    cert = certify_orientation(pose)
    assert cert.certified and cert.region["so3"]["geodesic_radius"] < math.pi
    P = qt.to_matrix(qt.exp(np.array([0.1, 0.5, -0.2])))
    moved = rollout_orientation(pose.modulate(rotation=P, offset=[0.1, 0, 0]), dt=1e-3,
                                t_end=3.0)
    assert np.abs(moved.p - (tr.p @ P.T + [0.1, 0, 0])).max() < 1e-12
    assert _angle(moved.q, qt.multiply(qt.from_matrix(P), tr.q)).max() < 1e-12
    with pytest.raises(ValueError, match="scale"):
        pose.modulate(scale=2.0)
    with pytest.raises(ValueError, match="offset"):
        learn_orientation(t, q).modulate(offset=[1, 0, 0])


@pytest.mark.slow  # the CLI's parallel of a tilt and a wrist is in the fast step
def test_a_parallel_of_a_tilt_and_a_wrist_rotation_at_one_goal(tilt, wrist):
    """The wrist turned onto the tilt's goal: one chart, no re-learning, and the plan's
    rotation vector is exactly the weighted sum of the leaves' own."""
    P = qt.to_matrix(qt.multiply(tilt.centre, qt.conjugate(wrist.centre)))
    a, b = tilt.modulate(), wrist.modulate(rotation=P)
    plan = orientation_parallel([a, b], [1.0, 0.5])
    assert plan.relearned == ()
    cert = certify_orientation(plan)
    assert cert.certified, cert.reason
    tr = rollout_orientation(plan, dt=1e-3, t_end=6.0)
    va = rollout_orientation(a, dt=1e-3, t_end=6.0).v
    vb = rollout_orientation(b, dt=1e-3, t_end=6.0).v
    assert np.abs(tr.v - (1.0 * va + 0.5 * vb)).max() < 1e-9
    assert np.linalg.norm(tr.v, axis=1).max() <= cert.region["so3"]["geodesic_radius"]


def test_a_sequence_of_two_tilts_to_different_goals_blends_continuously(tilt):
    P2 = qt.to_matrix(qt.exp(np.array([0.0, 0.0, 0.6])))
    first, second = tilt.modulate(), tilt.modulate(rotation=P2)
    plan = orientation_sequence([first, second], [0.0, 3.0],
                                [[0, 0, 3.0, 3.5], [3.0, 3.5, math.inf, math.inf]])
    assert plan.relearned == ("tilt",)  # the first is written in the second's chart
    cert = certify_orientation(plan)
    assert cert.certified, cert.reason
    tr = rollout_orientation(plan, dt=1e-3, t_end=8.0)
    rho = cert.region["so3"]["geodesic_radius"]
    assert np.linalg.norm(tr.v, axis=1).max() <= rho <= 1.05 * np.linalg.norm(tr.v, axis=1).max()
    steps = _angle(tr.q[1:], tr.q[:-1])
    # no jump anywhere, window edges included: each 1 ms step turns by at most a few mrad
    assert steps.max() < 5e-3
    assert _angle(tr.q[-1:], second.centre[None])[0] < 1e-4  # ends at the second goal
    # before the blend the plan is the first tilt (re-learned in the other chart)
    own = rollout_orientation(first, dt=1e-3, t_end=2.9)
    assert _angle(tr.q[:2900], own.q[:2900]).max() < 1e-3


@pytest.mark.slow
def test_a_relearned_leaf_reproduces_the_leaf_in_the_new_chart(tilt, wrist):
    c = qt.exp(np.array([0.0, 0.4, 0.3]))
    for node, t_end in ((tilt.modulate(rotation=qt.to_matrix(qt.exp([0.2, 0, 0]))), 3.6),
                        (wrist.modulate(time_scale=1.5), 12.0)):
        again = relearned_in_chart(node, c)
        np.testing.assert_allclose(again.centre, c, atol=1e-15)
        a = rollout_orientation(node, dt=1e-3, t_end=t_end)
        b = rollout_orientation(again, dt=1e-3, t_end=t_end)
        late = a.t >= (0 if node.primitive.kind == "discrete" else 6.0)
        assert _angle(a.q[late], b.q[late]).max() < 1e-4


def test_plans_refuse_mixed_kinds_and_far_centres(tilt, demo):
    t, q, p = demo
    pose = learn_orientation(t, q, p=p)
    with pytest.raises(ValueError, match="only orientation or only pose"):
        orientation_parallel([tilt, pose], [0.5, 0.5])
    # a centre pi away from the tilt's goal: the goal sits on that chart's cut locus
    v0 = tilt.chart.y0  # the start, in the tilt's chart
    far = qt.multiply(qt.exp(-math.pi * v0 / np.linalg.norm(v0)), tilt.centre)
    with pytest.raises(InputError, match="within pi"):
        orientation_parallel([tilt, tilt], [0.5, 0.5], centre=far)
    with pytest.raises(InputError, match="unit quaternion"):
        orientation_parallel([tilt, tilt], [0.5, 0.5], centre=[2.0, 0, 0, np.nan])


def test_demos_crossing_the_cut_locus_between_samples_are_refused():
    """Sparse samples can step over the band near pi: the chart's jump is caught anyway."""
    t = np.linspace(0, 1, 40)
    ang = np.linspace(2.0, 4.0, 40)  # through pi about z, 0.05 rad per sample
    q = qt.exp(np.outer(ang, [0, 0, 1.0]))
    with pytest.raises(InputError, match="cut locus"):
        learn_orientation(t, q, centre=np.array([1.0, 0, 0, 0]))


def test_a_plan_nests_in_a_plan_of_its_chart(tilt):
    """An inner plan enters an outer one at its centre as its chart tree, exactly; at
    another centre it is refused with the reason."""
    from dmp.orientation import chart_motion

    slower = tilt.modulate(time_scale=1.5)
    inner = orientation_parallel([tilt, slower], [0.5, 0.5])
    outer = orientation_sequence([inner, tilt], [0.0, 4.5], [(0, 0, 4.5, 5.0),
                                                             (4.5, 5.0, math.inf, math.inf)])
    a = chart_motion(outer, 1e-3, 4.0).v
    b = chart_motion(inner, 1e-3, 4.0).v
    assert np.abs(a - b).max() < 1e-12  # before the switch: the inner plan exactly
    turned = orientation_parallel([tilt.modulate(rotation=qt.exp(np.array([0, 0, 0.3])))],
                                  [1.0])
    with pytest.raises(ValueError, match="share the outer"):
        orientation_parallel([turned, tilt], [0.5, 0.5])
