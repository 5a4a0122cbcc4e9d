"""A Primitive is a node wherever a node is accepted; wrong types get one clear line
(issue #14)."""

from __future__ import annotations

import numpy as np
import pytest

import dmp


def test_a_primitive_rolls_out_as_itself(prims):
    a = prims["A"]
    direct = dmp.rollout(a, dt=1e-3, t_end=0.5)
    modulated = dmp.rollout(a.modulate(), dt=1e-3, t_end=0.5)
    assert np.array_equal(direct.y, modulated.y)


def test_primitives_combine_without_modulate(prims):
    a, b = prims["A"], prims["B"]
    p1 = dmp.rollout(dmp.parallel([a, b], [0.3, 0.7]), dt=1e-3, t_end=0.3)
    p2 = dmp.rollout(dmp.parallel([a.modulate(), b.modulate()], [0.3, 0.7]), dt=1e-3,
                     t_end=0.3)
    assert np.array_equal(p1.y, p2.y)
    s = dmp.sequence([a, b], [0.0, 1.0], [(0, 0, 1, 1.3), (1, 1.3, np.inf, np.inf)])
    assert dmp.rollout(s, dt=1e-3, t_end=0.2).y.shape == (201, 2)


@pytest.mark.parametrize("call, fragment", [
    (lambda p: dmp.parallel([p, 3], [0.5, 0.5]), "parallel node 1: expected a node"),
    (lambda p: dmp.parallel(p, [1.0]), "parallel: expected a list of nodes"),
    (lambda p: dmp.sequence([p], 0.0, [(0, 0, 1, 1)]), "sequence: expected a list of t_offsets"),
    (lambda p: dmp.rollout("A.json"), "dmp.rollout: expected a node"),
    (lambda p: dmp.rollout(p, dt=0), "dmp.rollout: expected dt > 0"),
    (lambda p: dmp.rollout(p, dt=1e-3, t_end=float("nan")), "expected t_end > 0"),
])
def test_wrong_types_get_one_line(prims, call, fragment):
    with pytest.raises((TypeError, ValueError)) as err:
        call(prims["A"])
    msg = str(err.value)
    assert fragment in msg and "\n" not in msg
