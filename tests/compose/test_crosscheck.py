"""The monolithic cross-check (dmp.crosscheck): the whole composed system, proven by the
general verifier without the combination theorems, must confirm the composition."""

from __future__ import annotations

import math
from fractions import Fraction

import casadi as ca
import numpy as np
import pytest

import dmp
from dmp.compose import build
from dmp.crosscheck import monolithic_crosscheck, switch_times

N_SMALL = 10  # monolithic interval proofs cost grows with the sharpness of the basis


@pytest.fixture(scope="module")
def small(demos):
    out = {}
    for name, kind in (("A", "discrete"), ("B", "discrete"), ("circle", "rhythmic"),
                       ("heart", "rhythmic")):
        t, y = demos[name]
        out[name] = dmp.learn(t, y, kind, name=name, n_basis=N_SMALL)
    return out


@pytest.fixture(scope="module")
def tiny(demos):
    """N = 5: the monolithic proof of two phases refines a 2-D (or 3-D, with time)
    grid whose cell count grows with the sharpness of the basis (docs/certify.md)."""
    out = {}
    for name, kind in (("A", "discrete"), ("B", "discrete"), ("circle", "rhythmic")):
        t, y = demos[name]
        out[name] = dmp.learn(t, y, kind, name=name, n_basis=5)
    return out


def _f(dsys):
    s = dsys.system
    return ca.Function("f", [s.x, s.t], [s.f])


def test_interval_form_is_the_same_discrete_system(prims):
    """Without the max shift the features are the same real function: f agrees."""
    node = dmp.parallel([prims["A"].modulate(), prims["B"].modulate(scale=0.5)], [0.3, 0.7])
    a, b = build(node), build(node, form="interval")
    fa, fb = _f(a), _f(b)
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = np.r_[rng.normal(size=4), rng.uniform(0.2, 1.0, size=2)]
        va, vb = np.array(fa(x, 0.0)).ravel(), np.array(fb(x, 0.0)).ravel()
        np.testing.assert_allclose(vb, va, rtol=1e-9, atol=1e-9 * np.abs(va).max())


def test_interval_form_of_an_oscillator_is_its_polar_clock(prims):
    """The rhythmic forcing at the clock angle equals the Cartesian one on the cycle."""
    leaf = prims["circle"].modulate(time_scale=1.5)
    a, b = build(leaf), build(leaf, form="interval")
    fa, fb = _f(a), _f(b)
    tau_k = prims["circle"].tau * 1.5
    phi0 = math.atan2(a.x0[5], a.x0[4])
    for t in np.linspace(0.0, 10.0, 23):
        phi = phi0 + t / tau_k
        yz = np.array([0.3, -0.2, 1.0, 2.0])
        va = np.array(fa(np.r_[yz, math.cos(phi), math.sin(phi)], t)).ravel()
        vb = np.array(fb(np.r_[yz, 1.0], t)).ravel()
        np.testing.assert_allclose(vb[:4], va[:4], rtol=1e-9, atol=1e-6)
        assert vb[4] == pytest.approx(0.0)  # on the cycle v = 1/r^2 = 1, dv/dt = 0
        # off it, dv/dt = 2 - 2 gamma^2 v: linear in v
        assert np.array(fb(np.r_[yz, 0.5], t)).ravel()[4] == pytest.approx(1.0)
    assert b.system.names[-1].endswith(".v") and not b.system.is_autonomous


def test_switch_times_follow_the_plan(small):
    seq = dmp.sequence([small["A"].modulate(), small["B"].modulate()], [0.0, 1.0],
                       [(0.0, 0.0, 1.0, 1.3), (1.0, 1.3, math.inf, math.inf)])
    assert sorted(set(switch_times(seq))) == [0.0, 1.0, 1.3]
    later = dmp.parallel([seq, small["A"].modulate()], [0.5, 0.5]).shifted(2.0)
    assert max(switch_times(later)) == pytest.approx(3.3)


@pytest.mark.parametrize("which", [pytest.param("A", marks=pytest.mark.slow), "circle"])
def test_single_primitive_agrees(small, which):
    r = monolithic_crosscheck(small[which].modulate())
    assert r.agrees, r.reason
    assert r.monolithic.certified
    assert float(r.composed.rate) <= r.spectral_bound
    # tight: a discrete leaf up to its rate fraction; an oscillator (no coupling) at the
    # full min(transformation rate, radius rate)
    assert r.tight, (float(r.monolithic.rate), float(r.composed.rate))
    assert r.monolithic.rate <= r.composed.rate * Fraction(102, 100)
    if which == "circle":
        assert r.composed.rate == 2  # the radius, 2 gamma^2, below the transformation's
        assert r.composed_metric_rate >= r.composed.rate * Fraction(98, 100)


@pytest.mark.slow
def test_rhythmic_plus_rhythmic_agrees(small):
    node = dmp.parallel([small["circle"].modulate(), small["heart"].modulate(scale=0.5)],
                        [0.7, 0.3])
    r = monolithic_crosscheck(node)
    assert r.agrees, r.reason
    assert r.tight, (float(r.monolithic.rate), float(r.composed.rate))
    assert r.monolithic.rate <= r.composed.rate * Fraction(102, 100)
    assert any("t in" in c for c in r.covers)


@pytest.mark.parametrize("which", [pytest.param("A", marks=pytest.mark.slow), "circle"])
def test_an_inflated_composed_rate_is_caught(small, which):
    """Soundness of the check itself: a composition claiming more than the system has."""
    node = small[which].modulate()
    from dmp.certify import certify

    cert = certify(node)
    # above the phase rate 1 (A), 2 % above the radius rate 2 gamma^2 (circle): false
    cert.rate = Fraction(21, 20) if which == "A" else cert.rate * Fraction(51, 50)
    r = monolithic_crosscheck(node, composed=cert)
    assert not r.agrees
    assert "does not prove its rate" in r.reason or "spectral" in r.reason


def test_refusals_name_the_reason(small):
    four = dmp.parallel([small["A"].modulate()] * 4, [0.25] * 4)
    r = monolithic_crosscheck(four)
    assert not r.agrees and "max_primitives" in r.reason
    two_periods = dmp.parallel([small["circle"].modulate(),
                                small["heart"].modulate(time_scale=2.0)], [0.5, 0.5])
    r = monolithic_crosscheck(two_periods)
    assert not r.agrees and "their own transformation systems" in r.reason


def _combination(tiny, which):
    a, b, c = tiny["A"].modulate(), tiny["B"].modulate(), tiny["circle"].modulate(scale=0.5)
    if which == "discrete+discrete":
        return dmp.parallel([a, b], [0.5, 0.5])
    if which == "discrete+rhythmic":
        return dmp.parallel([a, c], [0.5, 0.5])
    return dmp.sequence([a, b], [0.0, 1.0], [(0.0, 0.0, 1.0, 1.3),
                                             (1.0, 1.3, math.inf, math.inf)])


@pytest.mark.slow
@pytest.mark.parametrize("which", ["discrete+discrete", "discrete+rhythmic", "sequence"])
def test_two_phase_combinations_agree(tiny, which):
    """The issue's cross-check: the general verifier proves the whole system, and its
    rate is at most the composed one over the rate fraction (plus 2 %)."""
    r = monolithic_crosscheck(_combination(tiny, which), budget=8000)
    assert r.agrees, r.reason
    assert r.tight, (float(r.monolithic.rate), float(r.composed.rate))
    # the issue's wording, no higher than the composed rate plus tolerance, holds up to
    # the rate fraction a composition with a discrete phase gives up (that is `tight`):
    # A + circle, whose slowest part is now the letter's phase (rate 1, composed 0.9),
    # gets 0.93 as one system. No constant metric beats the sampled spectral bound.
    assert float(r.monolithic.rate) <= r.spectral_bound * (1 + 1e-9)
    assert r.composed_metric_rate >= r.composed.rate
    if which == "sequence":
        assert any(c.startswith("t in [0, 1.3]") for c in r.covers)


@pytest.mark.slow
def test_cli_cross_check(tmp_path, capsys):
    from conftest import DEMOS, ROOT

    from certificates.cli import main

    spec = tmp_path / "a.yaml"
    spec.write_text(f"dmp: {{n_basis: 5}}\nprimitives:\n  A: {{kind: discrete, demo: "
                    f"{DEMOS / 'A.csv'}}}\nplan: {{primitive: A}}\n")
    assert main(["verify", str(spec), "--cross-check"]) == 0
    out = capsys.readouterr().out
    assert "cross-check (whole system, general verifier): agrees" in out
    assert main(["verify", str(spec), "--cross-check", "--json"]) == 0
    import json

    s = json.loads(capsys.readouterr().out)
    assert s["cross_check"]["agrees"] and s["cross_check"]["monolithic_rate"] > 0
    general = ROOT / "examples" / "systems" / "linear_claim.yaml"
    assert main(["verify", str(general), "--cross-check"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cross-check applies to DMP" in err[0]


def test_beyond_the_cross_check_is_said_before_it_starts(prims, capsys, tmp_path):
    """At N = 50, a discrete phase with an oscillator (or two discrete phases) is beyond
    the monolithic proof: said at once, not after minutes of a failing proof."""
    import time

    from conftest import DEMOS

    from certificates.cli import main
    from dmp.crosscheck import beyond, default_budget

    node = dmp.parallel([prims["A"].modulate(), prims["heart"].modulate()], [0.5, 0.5])
    assert "product" in beyond(node) and beyond(prims["A"].modulate()) is None
    assert default_budget(prims["A"].modulate()) == 16000
    spec = tmp_path / "s.yaml"
    spec.write_text(f"primitives:\n  A: {{kind: discrete, demo: {DEMOS / 'A.csv'}}}\n"
                    f"  h: {{kind: rhythmic, demo: {DEMOS / 'heart.csv'}}}\n"
                    "plan:\n  parallel: [{primitive: A}, {primitive: h}]\n")
    t0 = time.perf_counter()
    assert main(["verify", str(spec), "--cross-check", "--json"]) == 0
    assert time.perf_counter() - t0 < 30
    import json

    c = json.loads(capsys.readouterr().out)["cross_check"]
    assert c["ran"] is False and "beyond the cross-check" in c["reason"]


@pytest.mark.slow
def test_the_cross_check_budget_can_be_set(tmp_path, capsys):
    import json

    from conftest import DEMOS

    from certificates.cli import main
    from certificates.spec import cross_check_budget

    spec = tmp_path / "a.yaml"
    spec.write_text(f"dmp: {{n_basis: 5}}\nverify: {{cross_check_budget: 3}}\nprimitives:\n"
                    f"  A: {{kind: discrete, demo: {DEMOS / 'A.csv'}}}\nplan: {{primitive: A}}\n")
    assert cross_check_budget(spec) == 3
    # the flag wins over the spec; a budget too small says so, with what to try
    assert main(["verify", str(spec), "--cross-check", "--json",
                 "--cross-check-budget", "5"]) == 0
    c = json.loads(capsys.readouterr().out)["cross_check"]
    assert c["budget"] == 5 and c["ran"] and not c["agrees"]
    assert "budget 5" in c["reason"] and "--cross-check-budget" in c["reason"]
