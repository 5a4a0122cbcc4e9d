"""Modulation acts as the paper's Remark 5 says: y -> a R y + b, and k-times slower."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import demo_at, extent

import dmp

PERIOD = 2 * np.pi


@pytest.mark.parametrize("name,t_end", [("A", 1.5), ("heart", 2 * PERIOD)])
@pytest.mark.parametrize("scale,deg,offset", [(0.1, 0, (0, 0)), (2.0, 60, (3, -1)),
                                              (0.7, 300, (-5, 2))])
def test_scale_rotation_offset_map_the_movement(prims, name, t_end, scale, deg, offset):
    p = prims[name]
    R = dmp.rotation_2d(deg)
    node = p.modulate(scale=scale, rotation=R, offset=offset)
    base = dmp.rollout(p.modulate(), dt=1e-3, t_end=t_end)
    mod = dmp.rollout(node, dt=1e-3, t_end=t_end)
    expected = scale * base.y @ R.T + np.asarray(offset)
    # linear transformation system: exact up to rounding
    assert np.abs(mod.y - expected).max() < 1e-9 * max(1.0, np.abs(expected).max())


@pytest.mark.parametrize("deg", [0, 60, 120, 180, 240, 300])
def test_rotated_letter_matches_rotated_demo(demos, prims, deg):
    R = dmp.rotation_2d(deg)
    traj = dmp.rollout(prims["A"].modulate(rotation=R, scale=2.0), dt=1e-3, t_end=1.0)
    ref = 2.0 * demo_at(demos, "A", traj.t) @ R.T
    assert np.abs(traj.y - ref).max() / (2.0 * extent(demos, "A")) < 5e-4


def test_rotation_3d(demos):
    t, y2 = demos["A"]
    y = np.column_stack([y2, 0.3 * y2[:, 0]])
    p = dmp.learn(t, y)
    c, s = np.cos(0.4), np.sin(0.4)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    traj = dmp.rollout(p.modulate(rotation=R), dt=1e-3, t_end=1.0)
    ref = np.column_stack([np.interp(traj.t, t, y[:, j]) for j in range(3)]) @ R.T
    assert np.abs(traj.y - ref).max() / np.ptp(y, axis=0).max() < 5e-4


@pytest.mark.parametrize("k", [0.5, 2.0, 6.0])
def test_time_scale_slows_a_single_primitive_k_times(demos, prims, k):
    traj = dmp.rollout(prims["B"].modulate(time_scale=k), dt=1e-3, t_end=k)
    ref = demo_at(demos, "B", traj.t / k)
    assert np.abs(traj.y - ref).max() / extent(demos, "B") < 5e-4


@pytest.mark.parametrize("k", [0.5, 2.0, 6.0])
def test_time_scale_rhythmic(demos, prims, k):
    traj = dmp.rollout(prims["heart"].modulate(time_scale=k), dt=1e-3, t_end=2 * k * PERIOD)
    late = traj.t > k * PERIOD
    ref = demo_at(demos, "heart", traj.t[late] / k, PERIOD)
    assert np.abs(traj.y[late] - ref).max() / extent(demos, "heart") < 5e-4


@pytest.mark.parametrize("k", [0.5, 2.0, 6.0])
def test_mixed_time_scales_are_exact(demos, prims, k):
    """A leaf re-timed by k next to a leaf of another tau reproduces its re-timed demo to the
    fit error (docs/dmp.md "Measured accuracy": 4.5e-5 to 5.1e-5 of the extent, the leaf
    alone 4.8e-5; it was 12-22 % when one transformation system kept the demo's tau)."""
    a, h = prims["A"], prims["heart"]
    node = dmp.parallel([a.modulate(time_scale=k), h.modulate()], [1.0, 0.0])
    traj = dmp.rollout(node, dt=1e-3, t_end=k)
    err = np.abs(traj.y - demo_at(demos, "A", traj.t / k)).max() / extent(demos, "A")
    assert err < 1e-4


def test_invalid_modulations_are_rejected(prims):
    from contraction.errors import InputError

    p = prims["A"]
    with pytest.raises(InputError, match="orthonormal"):
        p.modulate(rotation=[[1.0, 0.1], [0.0, 1.0]])
    with pytest.raises(InputError, match="det"):
        p.modulate(rotation=[[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(InputError, match="scale"):
        p.modulate(scale=0.0)
    with pytest.raises(InputError, match="time_scale"):
        p.modulate(time_scale=-1.0)
    with pytest.raises(InputError, match="offset"):
        p.modulate(offset=[1.0, 2.0, 3.0])
