"""`dmp.invariance.position_bound` beyond one tau of discrete leaves: oscillator leaves
(periodic tail) and re-timed discrete leaves (their own transformation systems), against
dense rollouts: the bound must hold (>= the sampled max) and be tight."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

import dmp
from dmp.compose import build
from dmp.integrate import rollout
from dmp.invariance import position_bound
from dmp.io import load_primitive

LIB = ROOT / "examples" / "library" / "primitives"
#: bound / sampled max at most this (measured: <= 1.003 on the examples, <= 1.007 random).
TIGHT = 1.03


def _sampled_max(node, centre, t_end: float, dt: float = 5e-4) -> float:
    """Largest ||y - centre|| of the RK4 rollout at dt on [0, t_end] (a lower bound of the
    sup up to RK4's O(dt^4) error, far below the margins here)."""
    y = rollout(build(node), dt, t_end, compiled=False).y
    return float(np.linalg.norm(y - centre, axis=1).max())


def _check(node, centre, periods: float = 3.0):
    got = position_bound(node, centre=centre)
    assert got.bound is not None, got.reason
    t_end = got.parts["end"] + periods * 2 * np.pi  # every oscillator here: tau <= 1
    sampled = _sampled_max(node, np.asarray(centre, float), t_end)
    ratio = float(got.bound) / sampled
    assert ratio >= 1.0, (float(got.bound), sampled)
    assert ratio <= TIGHT, (float(got.bound), sampled)
    return got, ratio


@pytest.fixture(scope="module")
def prims():
    return {name: load_primitive(LIB / f"{name}.json")
            for name in ("A", "B", "circle", "heart")}


@pytest.mark.parametrize("path", [
    "examples/library/primitives/polish.json",
    pytest.param("examples/library/plans/tool_approach_polish.yaml", marks=pytest.mark.slow),
    pytest.param("examples/pose/tilt_and_wrist.yaml", marks=pytest.mark.slow)])
def test_shipped_orientation_examples(path):
    """The three orientation plans the kernel bound covered loosely (2.3-3x): a rhythmic
    leaf alone, a re-timed discrete leaf then a rhythmic one in a sequence, and both in
    parallel."""
    from certificates.spec import load_dmp_spec
    from dmp.orientation_certify import orientation_part

    node = orientation_part(load_dmp_spec(ROOT / path).plan)
    got, ratio = _check(node, np.zeros(3), periods=2.0)
    assert "oscillators" in " ".join(got.checks)


def test_invariance_bound_uses_it():
    """`dmp.orientation_certify.invariance_bound` now gets the enclosure (not the kernel
    bound) for a rhythmic orientation primitive."""
    from certificates.spec import load_dmp_spec
    from dmp.orientation_certify import invariance_bound

    spec = load_dmp_spec(ROOT / "examples/library/primitives/polish.json")
    bound, how = invariance_bound(spec.plan)
    assert bound is not None and "validated enclosure" in how
    assert float(bound) < 0.0875  # the motion reaches 0.0873 rad; the kernel bound was 0.262


def _rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def _random_case(prims, rng, kind):
    A, B, circle, heart = (prims[k] for k in ("A", "B", "circle", "heart"))
    disc = [A, B][rng.integers(2)].modulate(scale=float(rng.uniform(0.4, 1.5)),
                                            rotation=float(rng.uniform(-np.pi, np.pi)),
                                            time_scale=float(rng.uniform(1.3, 3.0)))
    osc = [circle, heart][rng.integers(2)].modulate(scale=float(rng.uniform(0.2, 1.0)),
                                                    rotation=float(rng.uniform(-np.pi, np.pi)))
    if kind == "parallel":
        w = float(rng.uniform(0.2, 0.8))
        return dmp.parallel([disc, osc], [w, 1.0 - w])
    if kind == "sequence":
        t1 = float(rng.uniform(1.0, 2.5))
        return dmp.sequence([disc, osc], [0.0, t1],
                            [[0, 0, t1, t1 + 0.5], [t1, t1 + 0.5, np.inf, np.inf]])
    if kind == "retimed":  # discrete only: a re-timed leaf beside a direct one
        return dmp.parallel([B, disc], [0.5, 0.5])
    return osc  # one oscillator


@pytest.mark.parametrize("kind,seed", [
    ("oscillator", 1), pytest.param("retimed", 2, marks=pytest.mark.slow),
    pytest.param("parallel", 3, marks=pytest.mark.slow),
    pytest.param("sequence", 4, marks=pytest.mark.slow)])
def test_random_cases(prims, kind, seed):
    rng = np.random.default_rng(seed)
    node = _random_case(prims, rng, kind)
    centre = rng.normal(scale=0.3, size=2)
    _check(node, centre)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10, 16))
def test_more_random_cases(prims, seed):
    rng = np.random.default_rng(seed)
    kind = ["oscillator", "retimed", "parallel", "sequence"][seed % 4]
    _check(_random_case(prims, rng, kind), rng.normal(scale=0.3, size=2))


def test_out_of_scope_gets_the_reason(prims):
    """A re-timed oscillator (its own transformation system driven by a periodic input) is
    not covered: the reason, never a bound."""
    circle = prims["circle"]
    node = dmp.parallel([prims["A"], circle.modulate(time_scale=2.0)], [0.5, 0.5])
    got = position_bound(node, centre=np.zeros(2))
    assert got.bound is None and "rhythmic and re-timed" in got.reason
    assert got.to_json() == {"bound": None, "reason": got.reason}
