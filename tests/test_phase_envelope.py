"""Phase envelopes (issue #17): how far a delay or an oscillator's phase jump moves a plan,
and the tight forcing-slope bound they rest on."""

from __future__ import annotations

import json
import sys

import mpmath
import numpy as np
import pytest
from conftest import ROOT

from dmp.io import load_primitive
from dmp.phase_envelope import DELAY_S, forcing_slope, phase_envelope
from dmp.slope_bound import SLOPE_TOLERANCE, forcing_slope_bound

sys.path.insert(0, str(ROOT / "scripts"))
from phase_tightness import measure, sampled_slope  # noqa: E402

LIB = ROOT / "examples" / "library" / "primitives"


class _Prim:
    def __init__(self, kind, weights, alpha_s=1.0):
        self.kind, self.weights, self.alpha_s = kind, weights, alpha_s


def _slope_mp(prim, theta) -> float:
    """||dF/dtheta|| at one point in 80-digit arithmetic (the reference, not a bound)."""
    from dmp import basis

    mpmath.mp.dps = 80
    w = np.asarray(prim.weights, float)
    if prim.kind == "discrete":
        c, h = basis.gaussian_centres(w.shape[0], prim.alpha_s)
        th = mpmath.mpf(theta)
        a = [-mpmath.mpf(hi) * (th - mpmath.mpf(ci)) ** 2 for ci, hi in zip(c, h, strict=True)]
        da = [-2 * mpmath.mpf(hi) * (th - mpmath.mpf(ci)) for ci, hi in zip(c, h, strict=True)]
        mu, dmu = th, 1
    else:
        c, h = basis.von_mises_centres(w.shape[0])
        cs, sn = basis.von_mises_cos_sin(c)
        th = mpmath.mpf(theta)
        a = [mpmath.mpf(h[0]) * (mpmath.mpf(x) * mpmath.cos(th) + mpmath.mpf(y) * mpmath.sin(th)
                                 - 1) for x, y in zip(cs, sn, strict=True)]
        da = [mpmath.mpf(h[0]) * (mpmath.mpf(y) * mpmath.cos(th) - mpmath.mpf(x) * mpmath.sin(th))
              for x, y in zip(cs, sn, strict=True)]
        mu, dmu = 1, 0
    top = max(a)
    e = [mpmath.exp(v - top) for v in a]
    q = [v / sum(e) for v in e]
    abar = sum(qi * di for qi, di in zip(q, da, strict=True))
    vec = [sum(q[i] * (dmu + mu * (da[i] - abar)) * mpmath.mpf(w[i, d]) for i in range(len(q)))
           for d in range(w.shape[1])]
    return float(mpmath.sqrt(sum(v * v for v in vec)))


@pytest.mark.parametrize("seed", range(4))
def test_slope_bound_is_above_the_slope_and_within_its_tolerance(seed):
    """Random weights (smooth and rough, any scale), both bases: the bound is above the
    sampled supremum and above the 80-digit value where the samples peak, and within the
    refinement tolerance (plus the grid's own shortfall) of it."""
    rng = np.random.default_rng(seed)
    kind = ("discrete", "rhythmic")[seed % 2]
    N, n = int(rng.integers(3, 40)), int(rng.integers(1, 4))
    w = rng.normal(size=(N, n)) * 10 ** rng.uniform(-2, 5)
    if seed % 3 == 0:
        w = np.cumsum(w, axis=0)  # demo-like: neighbours close
    prim = _Prim(kind, w, float(rng.uniform(0.5, 6.0)))
    bound = float(forcing_slope_bound(kind, w, prim.alpha_s))
    sup = sampled_slope(prim, 100001)
    coarse = np.linspace(0, 1 if kind == "discrete" else 2 * np.pi, 41)
    vals = [_slope_mp(prim, t) for t in coarse]
    assert bound >= sup and bound >= max(vals)
    assert bound <= sup * (1 + SLOPE_TOLERANCE) * 1.001


@pytest.mark.parametrize("name", ["A", "B", "L", pytest.param("circle", marks=pytest.mark.slow),
                                  "heart"])
def test_slope_bound_is_far_below_the_certificates_coupling_bound(name):
    """The shipped primitives: within 2% of the sampled slope, where the triangle-inequality
    coupling bound of the certificates is 7.7-9.9 times it."""
    from dmp.coupling import discrete_coupling_bound

    p = load_primitive(LIB / f"{name}.json")
    sup = sampled_slope(p)
    tight = float(forcing_slope(p))
    assert sup <= tight <= sup * (1 + SLOPE_TOLERANCE) * 1.001
    if p.kind == "discrete":
        assert float(discrete_coupling_bound(p.weights, p.alpha_s)) > 7 * tight


def test_delaying_a_running_plan_stays_within_the_stated_bound():
    """A real delay: at several times t0 the phase is set back to where it was 0.1 s earlier;
    the deviation never exceeds the text's bound times exp(-rate (t - t0))."""
    from certificates.spec import load_dmp_spec
    from dmp.compose import build
    from dmp.integrate import cached_rollout_function

    spec = load_dmp_spec(ROOT / "examples" / "reach_A.yaml")
    env = phase_envelope(spec.plan)
    bound = env.to_json()[f"delay_{DELAY_S:g}s"]["discrete"]
    dsys = build(spec.plan)
    n, dt, after = dsys.n_dims, 1e-3, 2500
    lag = int(round(DELAY_S / dt))
    starts = (lag + 1, 300, 900, 1500)
    total = max(starts) + after
    fn, _ = cached_rollout_function(dsys.system, dt, total, compiled=True)
    X = np.asarray(fn(dsys.x0, (np.arange(total) * dt).reshape(1, -1))).T
    step, _ = cached_rollout_function(dsys.system, dt, after, compiled=True)
    sl = dsys.leaves[0][2]
    decay = np.exp(-bound["rate"] * (np.arange(after) + 1) * dt)
    worst = 0.0
    for k in starts:
        x = X[k - 1].copy()
        x[sl] = X[k - 1 - lag][sl]  # the phase of 0.1 s ago
        Xp = np.asarray(step(x, ((k + np.arange(after)) * dt).reshape(1, -1))).T
        dev = np.linalg.norm(Xp[:, :n] - X[k:k + after, :n], axis=1)
        assert (dev <= bound["moves_at_most"] * decay).all()
        worst = max(worst, float((dev / decay).max()))
    assert worst > bound["moves_at_most"] / 10  # and the bound is not vacuous


@pytest.mark.parametrize("spec, samples", [
    ("reach_A.yaml", 40),
    pytest.param("library/plans/heart_polish.yaml", 5, marks=pytest.mark.slow)])
def test_shipped_examples_obey_the_phase_envelope(spec, samples):
    """scripts/phase_tightness.py on a few samples (docs/certify.md's table runs 200 per
    leaf): every sample within the gain, and the gain within 10x of the largest ratio. (An
    oscillator's ratio peaks within two periods of any jump: few samples find it.)"""
    m = measure(ROOT / "examples" / spec, samples=samples, seed=4)
    assert m["certified"]
    for leaf in m["leaves"]:
        assert 1 - 1e-9 <= leaf["factor"] <= 10.0, leaf


@pytest.mark.slow
def test_retimed_and_sequenced_examples_obey_the_phase_envelope():
    """The same on a re-timed leaf beside an oscillator, and on a sequence of three."""
    for spec in ("parallel_A_heart.yaml", "sequence_B_circle_fig4.yaml"):
        m = measure(ROOT / "examples" / spec, samples=12, seed=5)
        for leaf in m["leaves"]:
            assert 1 - 1e-9 <= leaf["factor"] <= 10.0, (spec, leaf)


def test_verify_json_has_the_phase_envelope(tmp_path, capsys):
    from certificates.cli import main

    assert main(["verify", str(ROOT / "examples" / "parallel_A_heart.yaml"), "--json"]) == 0
    phase = json.loads(capsys.readouterr().out)["envelopes"]["phase"]
    kinds = {lf["label"]: lf for lf in phase["leaves"]}
    assert kinds["0:A"]["retimed"] and kinds["0:A"]["rate"] > 0
    assert kinds["1:heart"]["kind"] == "rhythmic" and kinds["1:heart"]["rate"] == 0
    assert phase["rate"] == 0 and phase["gain"] >= sum(lf["gain"] for lf in phase["leaves"])
    assert main(["verify", str(ROOT / "examples" / "reach_A.yaml")]) == 0
    out = capsys.readouterr().out
    assert "phase: delaying the discrete phases by 0.1 s moves the position by at most" in out


def test_no_phase_envelope_without_critical_damping(prims):
    """beta_z other than alpha_z / 4: no closed-form kernel, and the reason says so."""
    from dataclasses import replace

    p = replace(prims["A"], beta_z=prims["A"].alpha_z / 3)
    env = phase_envelope(p)
    assert env.headline() is None and "critically damped" in env.reason
    assert env.to_json()["gain"] is None and "no phase envelope" in env.text()
