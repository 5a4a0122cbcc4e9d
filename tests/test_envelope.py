"""Push envelopes (issue #17): a pushed plan's deviation, proven in the movement's units."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.linalg import expm

import dmp
from dmp.compose import build
from dmp.envelope import push_envelope
from dmp.integrate import cached_rollout_function


def _A(alpha_z, beta_z, tau):
    return np.array([[0.0, 1.0 / tau], [-alpha_z * beta_z / tau, -alpha_z / tau]])


@pytest.mark.parametrize("tau", [1.0, 0.25, 6.0])
def test_envelope_bounds_the_exact_response_and_is_tight(tau):
    """On 1000 random pushes the bound holds at every t, and for position pushes it is
    attained (the gains are the exact suprema, rounded up)."""
    env = push_envelope(100.0, 25.0, tau)
    A = _A(100.0, 25.0, tau)
    ts = np.linspace(0.0, 40.0 * tau / 50.0, 2001)  # past where every bound peaks
    phi = np.array([expm(A * t) for t in ts])  # (T, 2, 2)
    rng = np.random.default_rng(1)
    for rate, gain, gain_y in env.pairs:
        r, g, gy = float(rate), float(gain), float(gain_y)
        worst = worst_y = 0.0
        for _ in range(1000 // len(env.pairs)):
            dy, dyd = rng.normal(size=2) * rng.choice([0.0, 1.0], size=2, p=[0.2, 0.8])
            if dy == dyd == 0.0:
                continue
            dev = np.abs(phi[:, 0, 0] * dy + phi[:, 0, 1] * tau * dyd)
            ratio = (dev * np.exp(r * ts)).max() / (abs(dy) + tau * abs(dyd))
            assert ratio <= g * (1 + 1e-12)
            worst = max(worst, ratio)
        pos = (np.abs(phi[:, 0, 0]) * np.exp(r * ts)).max()
        assert pos <= gy * (1 + 1e-12)
        worst_y = max(worst_y, pos)
        assert worst_y >= 0.999 * gy  # attained: no smaller gain holds at this rate
        assert g <= 2 * max(worst, worst_y)  # the factor 2


def test_position_recovery_times_hold():
    env = push_envelope(100.0, 25.0, 1.0)
    lam = 50.0
    for frac, t in env.recovery.items():
        after = np.linspace(t, t + 1.0, 1001)
        assert ((1 + lam * after) * np.exp(-lam * after) <= float(frac) * (1 + 1e-12)).all()
        assert (1 + lam * t * 0.9) * np.exp(-lam * t * 0.9) > float(frac)  # not too loose


def test_other_damping_falls_back_to_the_metric_bound():
    from dmp.certify import transformation_certificate

    trans = transformation_certificate(100.0, 30.0, 1.0, 2, 1e4)
    env = push_envelope(100.0, 30.0, 1.0, trans)
    assert env.method.startswith("contraction")
    (rate, gain, _), = env.pairs
    A = _A(100.0, 30.0, 1.0)
    for t in np.linspace(0, 0.5, 201):
        assert np.abs(expm(A * t)[0]).max() <= float(gain) * math.exp(-float(rate) * t)
    with pytest.raises(ValueError):
        push_envelope(100.0, 30.0, 1.0)


@pytest.mark.parametrize("which", ["letter", "mixed tree"])
def test_pushed_rollouts_stay_within_the_envelope(prims, which):
    """Real pushes of certified plans (the closed-loop RK4 restarted from the pushed state):
    the deviation from the unpushed rollout obeys the envelope, including a tree with a
    re-timed leaf, whose own transformation system the push does not touch."""
    node = prims["A"].modulate() if which == "letter" else dmp.parallel(
        [prims["A"].modulate(time_scale=0.5), prims["heart"].modulate(scale=0.3)], [0.5, 0.5])
    dsys = build(node)
    dt, n = 1e-3, dsys.n_dims
    env = push_envelope(dsys.alpha_z, dsys.beta_z, dsys.tau)
    total = 1500
    fn, _ = cached_rollout_function(dsys.system, dt, total, compiled=False)
    X = np.asarray(fn(dsys.x0, (np.arange(total) * dt).reshape(1, -1))).T
    rng = np.random.default_rng(7)
    after = 300
    fn2, _ = cached_rollout_function(dsys.system, dt, after, compiled=False)
    for _ in range(6):
        k = int(rng.integers(100, total - after))
        dy, dyd = rng.normal(size=n), rng.normal(size=n) * 5.0
        x = X[k - 1].copy()  # the state at t = k dt
        x[:n] += dy
        x[n:2 * n] += dsys.tau * dyd
        Xp = np.asarray(fn2(x, ((k + np.arange(after)) * dt).reshape(1, -1))).T
        dev = np.linalg.norm(Xp[:, :n] - X[k:k + after, :n], axis=1)
        s = (np.arange(after) + 1) * dt
        size = np.linalg.norm(dy) + dsys.tau * np.linalg.norm(dyd)
        for rate, gain, _ in env.pairs:
            assert (dev <= float(gain) * np.exp(-float(rate) * s) * size * (1 + 1e-9)).all()
        # phases and a re-timed leaf's own system are untouched by the push
        np.testing.assert_array_equal(Xp[:, 2 * n:], X[k:k + after, 2 * n:])


def test_verify_prints_and_reports_the_envelope(capsys):
    from conftest import ROOT

    from certificates.cli import main

    assert main(["verify", str(ROOT / "examples" / "reach_A.yaml"), "--json"]) == 0
    push = json.loads(capsys.readouterr().out)["envelopes"]["push"]
    assert push["method"].startswith("exact") and push["gain"] > 1 and push["rate"] > 0
    assert push["position_recovery_s"]["0.1"] < push["position_recovery_s"]["0.01"]
    assert main(["verify", str(ROOT / "examples" / "reach_A.yaml")]) == 0
    out = capsys.readouterr().out
    assert "push: a push (dy, dyd) stays within" in out and "whatever its size" in out


@pytest.mark.parametrize("spec", ["reach_A.yaml", "library/plans/B_then_L.yaml"])
def test_shipped_examples_obey_the_envelope_on_sampled_pushes(spec):
    """scripts/push_tightness.py on a few pushes (the docs' table runs 1000 per example):
    every sample within the certified gain, and the gain within 2x of the largest."""
    import sys

    from conftest import ROOT

    sys.path.insert(0, str(ROOT / "scripts"))
    from push_tightness import measure

    m = measure(ROOT / "examples" / spec, pushes=40, seed=3)
    assert m["certified"] and 1 - 1e-9 <= m["factor"] <= 2.0


@pytest.mark.parametrize("tau", [1.0, 0.25])
@pytest.mark.parametrize("dt_l", [0.05, 0.5, 1.0, 1.5, 2.0, 2.45])  # l dt, up to the guard
def test_envelope_holds_for_the_rk4_rollout_at_its_step(tau, dt_l):
    """RK4 damps less than the ODE at a large step: with dt the pairs are proven for the
    rollout's own step matrix too (pairs it cannot reach are dropped). Checked on the very
    matrix the open loop steps with (`dmp.openloop.linear_step`)."""
    from dmp.openloop import linear_step

    lam = 100.0 / (2 * tau)
    dt = dt_l / lam
    env = push_envelope(100.0, 25.0, tau, dt=dt)
    assert env.pairs and env.recovery
    S = np.asarray(linear_step(100.0, 25.0, tau, dt)[0])[[0, 1]][:, [0, 1]]
    P, powers = np.eye(2), []
    for _ in range(int(60 / dt_l) + 50):
        powers.append(P)
        P = S @ P
    k = np.arange(len(powers))
    p00 = np.array([abs(p[0, 0]) for p in powers])
    p01 = np.array([abs(p[0, 1]) for p in powers])  # per unit of dz0 = tau dyd0
    for rate, gain, gain_y in env.pairs:
        grow = np.exp(float(rate) * k * dt)
        assert (np.maximum(p00, p01) * grow <= float(gain) * (1 + 1e-9)).all()
        assert (p00 * grow <= float(gain_y) * (1 + 1e-9)).all()
    # the ODE-only envelope is what fails there (the reviewer's counterexample)
    if dt_l >= 1.5:
        ode = push_envelope(100.0, 25.0, tau)
        worst = max((np.maximum(p00, p01) * np.exp(float(r) * k * dt)).max() / float(g)
                    for r, g, _ in ode.pairs)
        assert worst > 1.0
