"""dmp.integrate.rollout takes the open-loop path (dmp.openloop: the forcing precomputed,
the linear part in closed form) for every tree: the same RK4, to rounding, for every
modulation, both kinds, weights, windows and delayed starts."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dmp
from dmp import codegen, integrate

pytestmark = pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler")

MODS = [dict(), dict(scale=1.7, rotation=0.4, time_scale=2.0, offset=[0.3, -1.0]),
        dict(scale=0.5, time_scale=0.5)]


def _both(node, monkeypatch, t_end=1.5, dt=1e-3):
    integrate._open_memo.clear()
    fast = integrate.rollout(node, dt, t_end)
    used = len(integrate._open_memo)
    with monkeypatch.context() as m:
        m.setattr(integrate, "_open_loop_applies", lambda node: False)
        ref = integrate.rollout(node, dt, t_end)
    return fast, ref, used


def _agree(fast, ref):
    assert fast.compiled and fast.x.shape == ref.x.shape
    scale = np.abs(ref.x).max(axis=0)
    assert (np.abs(fast.x - ref.x) <= 1e-12 * scale).all(), np.abs(fast.x - ref.x).max(axis=0)
    np.testing.assert_allclose(fast.yd, ref.yd, rtol=0, atol=1e-12 * np.abs(ref.yd).max())
    np.testing.assert_array_equal(fast.t, ref.t)


@pytest.mark.parametrize("name", ["A", "heart"])
@pytest.mark.parametrize("k", range(len(MODS)))
def test_one_primitive_is_the_same_rollout(prims, monkeypatch, name, k):
    fast, ref, used = _both(prims[name].modulate(**MODS[k]), monkeypatch)
    assert used == 1
    _agree(fast, ref)


def _trees(p):
    inf = math.inf
    return {
        "delayed leaf": p["A"].modulate().shifted(0.2),
        "parallel letter + heart": dmp.parallel([p["A"].modulate(), p["heart"].modulate(
            scale=0.3)], [0.6, 0.4]),
        "sequence with an oscillator": dmp.sequence(
            [p["R"].modulate(), p["B"].modulate(offset=[9, 0]),
             p["circle"].modulate(scale=0.5, rotation=math.pi)], [0.0, 1.5, 3.0],
            [(0, 0, 1.2, 1.5), (1.2, 1.5, 2.7, 3.0), (2.7, 3.0, inf, inf)]),
        "sequence of parallels, step windows": dmp.sequence(
            [p["A"].modulate(), dmp.parallel([p["B"].modulate(), p["eight"].modulate(
                scale=0.3)], [1.0, 1.0])], [0.0, 1.0],
            [(0, 0, 1.0, 1.0), (1.0, 1.0, inf, inf)]),
    }


def test_retimed_leaves_take_the_closed_loop(prims, monkeypatch):
    """A leaf of another tau runs its own transformation system, a state of the graph the
    kernel does not step: such trees take the closed loop (`dmp.compose.retiming`)."""
    node = dmp.parallel([prims["B"].modulate(), prims["eight"].modulate(scale=0.3,
                                                                        time_scale=0.25)],
                        [1.0, 1.0])
    fast, ref, used = _both(node, monkeypatch)
    assert used == 0
    assert np.array_equal(fast.x, ref.x)


@pytest.mark.parametrize("which", ["delayed leaf", "parallel letter + heart",
                                   "sequence with an oscillator",
                                   "sequence of parallels, step windows"])
def test_trees_are_the_same_rollout(prims, monkeypatch, which):
    fast, ref, used = _both(_trees(prims)[which], monkeypatch, t_end=4.0)
    assert used == 1
    _agree(fast, ref)


def test_long_rollouts_run_in_blocks(prims, monkeypatch):
    from dmp import openloop

    monkeypatch.setattr(openloop, "BLOCK", 300)  # 1001 steps: 3 whole blocks and a tail
    fast, ref, _ = _both(prims["heart"].modulate(scale=0.7), monkeypatch, t_end=1.001)
    _agree(fast, ref)


def test_without_a_compiler_the_default_path_runs(prims, monkeypatch):
    monkeypatch.setattr(codegen, "compiler", lambda: None)
    assert not integrate._open_loop_applies(prims["A"].modulate())


def test_threads_sharing_one_memo_entry_get_the_right_rollout(prims):
    """The memoised open loop owns one set of buffers: concurrent calls must not mix."""
    from concurrent.futures import ThreadPoolExecutor

    node = prims["A"].modulate(scale=1.3)
    ref = integrate.rollout(node, 1e-3, 1.0)
    with ThreadPoolExecutor(4) as ex:
        outs = list(ex.map(lambda _: integrate.rollout(node, 1e-3, 1.0), range(16)))
    for o in outs:
        np.testing.assert_array_equal(o.x, ref.x)


def test_leaves_keep_their_own_gains_within_the_shared_tolerance(prims, monkeypatch):
    """alpha_z may differ by up to 1e-9 between leaves of one tree (shared_constants): each
    leaf's constant input uses its own alpha_z beta_z, as the built graph does."""
    import dataclasses

    b = dataclasses.replace(prims["B"], alpha_z=prims["B"].alpha_z * (1 + 9e-10))
    node = dmp.parallel([prims["A"].modulate(), b.modulate(offset=[500.0, -500.0])],
                        [1.0, 1.0])
    fast, ref, used = _both(node, monkeypatch)
    assert used == 1
    ext = np.abs(ref.y).max(axis=0)
    assert (np.abs(fast.y - ref.y) <= 1e-13 * ext).all()


def test_the_memo_does_not_keep_the_trajectory(prims):
    integrate._open_memo.clear()
    integrate.rollout(prims["A"].modulate(), 1e-3, 2.0)
    (ol, _lock), = integrate._open_memo.values()
    assert ol.Y is None and ol.phases is None
