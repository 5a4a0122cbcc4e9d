"""Forward invariance of a ball (issue #16): the proven bound of sup_t ||y(t) - centre||
against accurate rollouts, its tightness, and the inputs it refuses."""

from __future__ import annotations

import dataclasses
import time
from fractions import Fraction

import mpmath
import numpy as np
import pytest
from conftest import ROOT

import dmp
from dmp.compose import build
from dmp.integrate import rollout
from dmp.invariance import _kernels, _step_map, position_bound
from dmp.io import load_primitive
from dmp.runner import plan_goal

LIB = ROOT / "examples" / "library" / "primitives"
#: The bound may exceed the sampled maximum by at most this factor (measured: <= 1.006).
TIGHT = 1.05


_ROLLOUTS: dict = {}


def _sampled_max(node, centre, t_end: float, dt: float = 1e-4) -> float:
    """Largest ||y - centre|| of the plan's RK4 rollout at dt on [0, t_end] (a lower bound
    of the sup: RK4 at 1e-4 s is within 1e-10 of the ODE here, measured against DOP853 at
    rtol 1e-11). Each movement lasts about its tau and is at rest within 1e-3 of its size
    by 1.5 tau, so t_end = 1.5 tau holds the maximum (or, for a centre at the start, its
    limit to that accuracy)."""
    key = (id(node), t_end, dt)
    if key not in _ROLLOUTS:
        _ROLLOUTS[key] = (node, rollout(build(node), dt, t_end, compiled=False).y)
    return float(np.linalg.norm(_ROLLOUTS[key][1] - centre, axis=1).max())


def _rotation(axis, degrees) -> np.ndarray:
    """Rodrigues' formula, shape (3, 3)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.radians(degrees)
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


@pytest.fixture(scope="module")
def letters():
    return {name: load_primitive(LIB / f"{name}.json") for name in ("A", "B", "L")}


@pytest.fixture(scope="module")
def loop3d():
    """A 3-D primitive from a smooth synthetic demo that leaves its goal and comes back
    near it (the farthest point is mid-movement, not the start)."""
    t = np.linspace(0.0, 1.0, 300)
    u = t / t[-1]
    y = np.stack([1.5 * np.sin(np.pi * u) + 0.2 * u, 0.8 * (1 - np.cos(2 * np.pi * u)),
                  0.6 * np.sin(3 * np.pi * u)], axis=1)
    return dmp.learn(t, y, "discrete", name="loop3d")


@pytest.mark.parametrize("name", ["A", "B", "L"])
def test_letters_bound_holds_and_is_tight(letters, name):
    """Measured bound / sampled max: A 1.0054, B 1.0046, L 1.0056 (goal-centred)."""
    p = letters[name]
    got = position_bound(p)
    assert got.bound is not None, got.reason
    sampled = _sampled_max(p, p.goal, 1.5 * p.tau)
    assert float(got.bound) >= sampled
    assert float(got.bound) <= TIGHT * sampled
    assert isinstance(got.bound, Fraction) and got.step <= 1 / (4 * 50)
    assert any("critically damped" in c for c in got.checks)


def test_modulated_3d_primitive(loop3d):
    """Scale, 3-D rotation, time scale and offset: measured ratio 1.004; a second call
    (slope bound cached) takes about 0.25 s at n = 3, N = 50 on one core."""
    node = loop3d.modulate(scale=1.7, rotation=_rotation([1, -2, 0.5], 50), time_scale=1.5,
                           offset=[0.3, -0.2, 1.0])
    position_bound(node)  # the slope bound, once
    t0 = time.perf_counter()
    got = position_bound(node)
    elapsed = time.perf_counter() - t0
    assert got.bound is not None, got.reason
    centre = plan_goal(node)
    assert np.allclose(got.centre, centre)
    sampled = _sampled_max(node, centre, 1.5 * 1.5)
    assert sampled >= float(got.bound) / TIGHT
    assert float(got.bound) >= sampled
    assert elapsed < 2.0  # "well under 1 s" measured; slack for a loaded CI machine


def test_centre_at_the_start_bounds_the_tail():
    """A straight minimum-jerk reach centred at its start: the supremum is the limit
    ||goal - y0||, approached as t -> inf, so the tail (the rest distance plus its proven
    excess) is what bounds it (measured: bound / sampled max 1.0024)."""
    t = np.linspace(0.0, 1.0, 200)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    p = dmp.learn(t, np.stack([s, 0.5 * s], axis=1), "discrete", name="reach")
    got = position_bound(p, centre=p.y0)
    sampled = _sampled_max(p, p.y0, 1.5 * p.tau)
    assert float(got.bound) >= max(sampled, np.linalg.norm(p.goal - p.y0))
    assert got.parts["tail"] >= got.parts["rest"] >= np.linalg.norm(p.goal - p.y0) * (1 - 1e-12)
    assert float(got.bound) <= TIGHT * sampled


@pytest.mark.slow
def test_a_huge_weight_gets_a_larger_sound_bound(letters):
    """One weight multiplied by 1000 (a tampered file): the slope bound grows with it, the
    step shrinks, and the bound still holds (at a looser tolerance, for speed: measured
    ratio 1.020; 1.005 at the default)."""
    p = letters["A"]
    w = p.weights.copy()
    w[20, 0] *= 1e3
    huge = dataclasses.replace(p, weights=w)
    got = position_bound(huge, tolerance=0.03)
    sampled = _sampled_max(huge, huge.goal, 1.5)
    assert float(got.bound) >= sampled
    assert float(got.bound) > 50 * float(position_bound(p).bound)


def test_parallel_tree_of_discrete_leaves(letters):
    node = dmp.parallel([letters["A"].modulate(scale=0.5), letters["B"].modulate(rotation=0.4)],
                        [0.7, 0.6])
    got = position_bound(node)
    assert got.bound is not None, got.reason
    sampled = _sampled_max(node, plan_goal(node), 1.5)
    assert sampled <= float(got.bound) <= TIGHT * sampled


def test_given_step_and_horizon_are_used_and_stay_sound(letters):
    p = letters["B"]
    got = position_bound(p, horizon=3.0, step=1e-3)
    assert got.step == 2.0**-10 and got.horizon >= 3.0
    assert float(got.bound) >= _sampled_max(p, p.goal, 1.5 * p.tau)


@pytest.mark.parametrize("case", ["rhythmic re-timed", "damping", "centre", "not a node"])
def test_unsupported_inputs_get_the_reason(letters, case):
    # (rhythmic and re-timed discrete leaves are covered: tests/test_position_bound_rhythmic.py)
    A = letters["A"]
    node, want, kw = None, None, {}
    if case == "rhythmic re-timed":
        circle = load_primitive(LIB / "circle.json")
        node = dmp.parallel([circle, circle.modulate(time_scale=2.0)], [0.5, 0.5])
        want = "rhythmic and re-timed"
    elif case == "damping":
        node, want = dataclasses.replace(A, beta_z=20.0), "critically damped"
    elif case == "centre":
        node, want, kw = A, "centre", {"centre": [1.0, 2.0, 3.0]}
    else:
        node, want = "A.json", "expected a node"
    got = position_bound(node, **kw)
    assert got.bound is None and not got
    assert want in got.reason
    assert got.to_json() == {"bound": None, "reason": got.reason}


def _check_tight(node, t_end, centre=None):
    """The bound holds against the RK4 rollout at 1e-4 s on [0, t_end] and is within TIGHT
    of it; returns (result, bound / sampled max)."""
    got = position_bound(node, centre)
    assert got.bound is not None, got.reason
    c = plan_goal(node) if centre is None else np.asarray(centre, float)
    sampled = _sampled_max(node, c, t_end)
    assert sampled <= float(got.bound) <= TIGHT * sampled
    return got, float(got.bound) / sampled


@pytest.mark.slow
def test_a_leaf_not_yet_started_at_zero_in_parallel(letters):
    """A delayed start: B is held at s = 1 until 0.5 s, its initial contribution its start
    position at rest (the build's x0): measured ratio 1.0053 (A alone delayed by 0.3 s:
    1.0055)."""
    node = dmp.parallel([letters["A"].modulate(scale=0.5),
                         dmp.Modulated(letters["B"], rotation=0.4, t_offset=0.5)], [0.7, 0.6])
    got, _ = _check_tight(node, 0.5 + 1.5)
    assert any("delayed" in c for c in got.checks)


def test_a_sequence_with_a_hard_switch_and_a_smooth_blend(letters):
    """A until 1 s, blended into B (started at 1 s) on [1, 1.2]: measured ratio 1.0046."""
    A, B = letters["A"], letters["B"]
    node = dmp.sequence([A, B], [0.0, 1.0], [[0, 0, 1, 1.2], [1, 1.2, np.inf, np.inf]])
    got, _ = _check_tight(node, 1.0 + 1.5)
    assert got.horizon >= 1.2  # the tail starts after the last finite edge
    assert any("windows" in c for c in got.checks)


@pytest.mark.slow
def test_nested_groups_with_offsets_and_time_offsets(letters):
    """A parallel of a sequence (itself offset and delayed) and a leaf, offset as a whole:
    group offsets are windowed constant inputs; about its start: measured ratio 1.0032."""
    A, B, L = letters["A"], letters["B"], letters["L"]
    inner = dmp.sequence([A.modulate(scale=0.8), B], [0.0, 0.6],
                         [[0, 0.1, 0.6, 0.9], [0.6, 0.9, np.inf, np.inf]])
    inner = dataclasses.replace(inner.modulate(offset=[1.0, -0.5]), t_offset=0.2)
    node = dmp.parallel([inner, L.modulate(rotation=-0.3)], [0.6, 0.5]).modulate(
        offset=[-2.0, 3.0])
    _check_tight(node, 0.8 + 1.5, centre=build(node).x0[:2])


def test_step_map_encloses_the_matrix_exponential():
    """E = e^{A1 h} and g = int_0^h e^{A1 u} e2 du against 50-digit mpmath values."""
    a, lam, h = Fraction(1, 3), Fraction(50, 3), Fraction(1, 1024)
    E, g = _step_map(a, lam, h)
    mpmath.mp.dps = 50
    A1 = mpmath.matrix([[0, mpmath.mpf(1) / 3], [-(mpmath.mpf(50) / 3) ** 2 * 3,
                                                  -mpmath.mpf(100) / 3]])
    hh = mpmath.mpf(1) / 1024
    ex = mpmath.expm(A1 * hh)
    want_g = mpmath.inverse(A1) * (ex - mpmath.eye(2)) * mpmath.matrix([0, 1])
    for (lo, hi), v in zip(E, [ex[0, 0], ex[0, 1], ex[1, 0], ex[1, 1]], strict=True):
        assert lo <= v <= hi and hi - lo < 1e-14 * max(1.0, abs(float(v)))
    for (lo, hi), v in zip(g, [want_g[0], want_g[1]], strict=True):
        assert lo <= v <= hi


def test_kernel_masses_cover_the_closed_forms():
    """The per-step kernel masses plus their tails are upper bounds of a/l^2 and 2/(l e)
    (int of a u e^{-l u} and of |1 - l u| e^{-l u}), and within 1e-9 of them."""
    a, lam, h = Fraction(1), Fraction(50), Fraction(1, 512)
    M = 410
    ky, kz, ky_tail, kz_tail = _kernels(a, lam, h, M)
    y_mass, z_mass = 1 / 2500, 2 / (50 * np.e)
    assert y_mass <= ky.sum() + ky_tail <= y_mass * (1 + 1e-9)
    assert z_mass <= kz.sum() + kz_tail <= z_mass * (1 + 1e-9)
