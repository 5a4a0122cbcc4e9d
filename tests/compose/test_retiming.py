"""Exact re-timing in a shared transformation system (issue #14).

A leaf whose own tau (its demo's, times its time scale) differs from the shared one runs its
own transformation system and drives the shared one with ``L_tau[y_l]``
(`dmp.compose.retiming`): the shared system reproduces every leaf's own movement, whatever
the other leaves do, so primitives of any demo duration combine.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import demo_at

import dmp
from dmp.certify import certify
from dmp.compose import build, retiming, transformation_tau

PERIOD = 2 * math.pi
DT = 2e-3


@pytest.fixture(scope="module")
def slow_letter(demos):
    """The letter A learned from a demo that lasts 6 s (tau 6) instead of 1 s."""
    t, y = demos["A"]
    return dmp.learn(6.0 * t, y, "discrete", name="A6")


def _roll(node, t_end):
    return dmp.rollout(node, dt=DT, t_end=t_end, compiled=False)


def _extent(*trajs):
    return max(float(np.ptp(tr.y, axis=0).max()) for tr in trajs)


def test_demos_of_different_durations_combine_exactly(prims, slow_letter):
    """The issue's case: a 6 s letter and a heart of period 2 pi, each with its own time
    scale and scale, in parallel: certified, and the rollout is the weighted sum of the
    leaves' own rollouts."""
    a = slow_letter.modulate(time_scale=0.5, scale=1.5)  # tau 3
    h = prims["heart"].modulate(time_scale=2.0, scale=0.3)  # tau 2
    node = dmp.parallel([a, h], [0.6, 0.4])
    cert = certify(node)
    assert cert.certified, cert.reason
    t_end = 8.0
    both, ra, rh = _roll(node, t_end), _roll(a, t_end), _roll(h, t_end)
    err = np.abs(both.y - (0.6 * ra.y + 0.4 * rh.y)).max() / _extent(ra, rh)
    assert err <= 1e-9
    assert len(build(node).retimed) == 1  # the slower leaf runs its own system


@pytest.mark.parametrize("k", [0.25, 1.0, 6.0])
def test_a_retimed_leaf_matches_its_retimed_demo(demos, prims, k):
    """In a tree with another tau, a re-timed leaf reproduces its demo re-timed by k as well
    as the leaf alone reproduces its demo (the fit error), at the same phase samples (step
    k dt)."""
    # another leaf faster than the re-timed one, so that it sets the shared tau
    a, other = prims["A"], prims["circle"].modulate(time_scale=0.1 if k < 1 else 0.5)
    t, y = demos["A"]
    alone = _roll(a, 1.0)
    fit = np.abs(alone.y - demo_at(demos, "A", alone.t)).max()
    node = dmp.parallel([a.modulate(time_scale=k), other], [1.0, 0.0])
    assert transformation_tau(node) != k  # the leaf is not the shared system's own
    got = dmp.rollout(node, dt=DT * k, t_end=k, compiled=False)  # a stable step for tau 0.1
    err = np.abs(got.y - demo_at(demos, "A", got.t / k)).max()
    ext = float(np.ptp(y, axis=0).max())
    assert err <= fit * (1 + 1e-6) + 1e-9 * ext
    assert fit <= 5e-4 * ext


@pytest.mark.parametrize("k", [0.25, 6.0])
def test_rhythmic_leaves_retimed_exactly(prims, k):
    h, c = prims["heart"].modulate(time_scale=k), prims["circle"].modulate(scale=0.5)
    node = dmp.parallel([h, c], [0.5, 0.5])
    cert = certify(node)
    assert cert.certified and cert.property == "transverse_contraction"
    t_end = 2 * PERIOD
    both, rh, rc = _roll(node, t_end), _roll(h, t_end), _roll(c, t_end)
    assert np.abs(both.y - 0.5 * (rh.y + rc.y)).max() <= 1e-9 * _extent(rh, rc)


def test_sequence_follows_each_childs_own_retimed_movement(prims):
    """While one child is on alone, the sequence is that child's own rollout: exactly before
    the first blend, and once the blend's transient (decaying at the shared system's rate)
    is gone after it."""
    a = prims["A"].modulate(time_scale=2.0)
    b = prims["B"].modulate(time_scale=0.5, offset=[9.0, 0.0])
    wins = [(0, 0, 2.4, 2.7), (2.4, 2.7, math.inf, math.inf)]
    seq = dmp.sequence([a, b], [0.0, 2.7], wins)
    assert certify(seq).certified
    got = _roll(seq, 4.5)
    ra, rb = _roll(a, 4.5), _roll(b.shifted(2.7), 4.5)
    ext = _extent(ra, rb)
    first = got.t <= 2.4
    assert np.abs(got.y[first] - ra.y[first]).max() <= 1e-9 * ext
    late = got.t >= 3.0
    assert np.abs(got.y[late] - rb.y[late]).max() <= 1e-6 * ext


def test_nested_tree_retimed(prims):
    inner = dmp.parallel([prims["A"].modulate(time_scale=3.0),
                          prims["heart"].modulate(time_scale=0.25, scale=0.2)], [1.0, 1.0])
    seq = dmp.sequence([inner, prims["L"].modulate(offset=[12.0, 0.0])], [0.0, 3.6],
                       [(0, 0, 3.3, 3.6), (3.3, 3.6, math.inf, math.inf)])
    cert = certify(seq)
    assert cert.certified and cert.property == "transverse_contraction"
    got = _roll(seq, 3.3)
    ra, rh = _roll(inner.nodes[0], 3.3), _roll(inner.nodes[1], 3.3)
    assert np.abs(got.y - (ra.y + rh.y)).max() <= 1e-9 * _extent(ra, rh)


def test_equal_taus_need_no_retiming(prims):
    """Leaves of one tau (any time scale shared by all) drive the shared system directly,
    as before: no extra states."""
    node = dmp.parallel([prims["A"].modulate(time_scale=2.0),
                         prims["heart"].modulate(time_scale=2.0)], [0.5, 0.5])
    assert build(node).retimed == {}
    assert retiming(node.nodes[0], transformation_tau(node)) is None


def test_retimed_certificate_checked_and_tampering_caught(tmp_path):
    from certificates.binding import seal
    from certificates.check import check_document
    from certificates.cli import main

    spec = tmp_path / "mixed.yaml"
    spec.write_text(
        "primitives:\n"
        f"  A: {{kind: discrete, demo: {_demo('A')}}}\n"
        f"  heart: {{kind: rhythmic, demo: {_demo('heart')}}}\n"
        "plan:\n  parallel:\n"
        "    - {primitive: A, weight: 0.5, time_scale: 0.25}\n"
        "    - {primitive: heart, weight: 0.5, time_scale: 6}\n")
    out = tmp_path / "mixed.cert.json"
    assert main(["verify", str(spec), "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert check_document(doc, out, spec).status == "valid"
    retimed = doc["children"][1]
    assert retimed["method"] == "retimed:hierarchical_combination"

    def tampered(edit):
        d = json.loads(out.read_text())
        edit(d["children"][1])
        return check_document(seal(d), out, spec)  # re-sealed, as a forger would

    # a smaller coupling from the leaf's own system (as if its re-timing factor were 1)
    v = tampered(lambda c: c["extra"].__setitem__("coupling_bound", "1"))
    assert v.status == "invalid"
    # the leaf's own transformation system claimed at the shared system's faster rate
    own = retimed["children"][1]["children"][0]

    def faster(c):
        c["children"][1]["children"][0]["rate"] = doc["children"][1]["children"][0]["rate"]
    assert own["rate"] != doc["children"][1]["children"][0]["rate"]
    assert tampered(faster).status == "invalid"


def _demo(name):
    from conftest import DEMOS

    return str(DEMOS / f"{name}.csv")
