"""dmp.integrate.rollout takes the open-loop path (precomputed forcing) for one large
primitive: the same RK4, to rounding, for every modulation and both kinds."""

from __future__ import annotations

import numpy as np
import pytest

from dmp import codegen, integrate

pytestmark = pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler")

MODS = [dict(), dict(scale=1.7, rotation=0.4, time_scale=2.0, offset=[0.3, -1.0]),
        dict(scale=0.5, time_scale=0.5)]


def _both(node, monkeypatch, t_end=1.5):
    monkeypatch.setattr(integrate, "OPEN_LOOP_MIN_WEIGHTS", 0)
    integrate._open_memo.clear()
    fast = integrate.rollout(node, 1e-3, t_end)
    used = len(integrate._open_memo)
    monkeypatch.setattr(integrate, "OPEN_LOOP_MIN_WEIGHTS", 10**9)
    return fast, integrate.rollout(node, 1e-3, t_end), used


@pytest.mark.parametrize("name", ["A", "heart"])
@pytest.mark.parametrize("k", range(len(MODS)))
def test_open_loop_is_the_same_rollout(prims, monkeypatch, name, k):
    fast, ref, used = _both(prims[name].modulate(**MODS[k]), monkeypatch)
    assert used == 1 and fast.compiled
    assert fast.x.shape == ref.x.shape
    scale = np.abs(ref.x).max()
    np.testing.assert_allclose(fast.x, ref.x, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(fast.yd, ref.yd, rtol=0, atol=1e-12 * np.abs(ref.yd).max())


def test_delayed_or_combined_nodes_take_the_default_path(prims, monkeypatch):
    import dmp

    for node in (prims["A"].modulate().shifted(0.2),
                 dmp.parallel([prims["A"].modulate(), prims["B"].modulate()], [0.5, 0.5])):
        _, _, used = _both(node, monkeypatch)
        assert used == 0


def test_small_primitives_keep_the_default_path(prims):
    assert not integrate._open_loop_applies(prims["A"].modulate())  # 2 x 50 < threshold
