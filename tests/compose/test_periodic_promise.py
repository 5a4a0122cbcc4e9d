"""The paper's Remark 1 as cdmp promises it (`dmp.periodic_promise`): a composition whose
driving oscillators' periods have an exact common multiple T moves to a unique T-periodic
motion. Checked by rolling out: the difference X(t + T) - X(t) shrinks at least at the
promised rate, in the metric step by step and in the Euclidean norm with the stated
overshoot from the start, down to the integrator's floor (~1e-9 of the extent or less);
what is not proven (incommensurate periods) gets no promise.

Two forms: "position" (X = (y, z), the transformation system's rate, when only oscillators
drive the motion) and "state" (the whole state in the certificate's coordinates, the
certificate's rate, e.g. with a letter still driving or a re-timed leaf).
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

import numpy as np
import pytest

import dmp
from dmp.certify import certify
from dmp.integrate import rollout
from dmp.periodic_promise import MAX_PERIODS, periodic_promise, rounded

STEPS_PER_PERIOD = 3000


def certificate_coordinates(dsys, X):
    """The rolled-out states X (T, n) in the certificate's coordinates, in its order: each
    Cartesian oscillator (x1, x2) replaced by v = 1/r^2, everything else as it is."""
    osc = {sl.start: sl for _, leaf, sl, _ in dsys.leaves if leaf.primitive.kind == "rhythmic"}
    cols, i = [], 0
    while i < X.shape[1]:
        if i in osc:
            cols.append(1 / (X[:, i] ** 2 + X[:, i + 1] ** 2))
            i += 2
        else:
            cols.append(X[:, i])
            i += 1
    return np.column_stack(cols)


def promised_difference(p, cert, dsys, X):
    """(metric, coordinates) of the promise: M_T on (y, z), or M on the whole state."""
    n2 = 2 * dsys.n_dims
    if p.form == "position":
        M = np.array([[float(v) for v in row[:n2]] for row in cert.metric[:n2]])
        return M, X[:, :n2]
    M = np.array([[float(v) for v in row] for row in cert.metric])
    C = certificate_coordinates(dsys, X)
    assert M.shape == (C.shape[1],) * 2
    return M, C


def check_convergence(node, perturb, periods=2.2):
    """Roll out (perturbed) with dt = T / STEPS_PER_PERIOD, so that X(t + T) is a sample,
    and check the promise over `periods` periods from its start t_s on (X(t + T) - X(t) for
    t_s <= t <= t_s + (periods - 1) T); returns the measured numbers."""
    cert = certify(node)
    p = periodic_promise(node, cert)
    assert p.text is not None, p.reason
    d = dmp.build(node)
    n = d.n_dims
    x0 = d.x0.copy()
    if perturb:
        x0[:n] += 15.0 * np.cos(np.arange(n))  # positions and velocities off the orbit
        x0[n:2 * n] += 300.0 * np.sin(np.arange(n) + 1)
        for i, (_, leaf, sl, _) in enumerate(d.leaves):  # radii off the cycle, same angles
            if leaf.primitive.kind == "rhythmic":
                x0[sl] *= (1.3, 0.85)[i % 2]
    dt = p.period / STEPS_PER_PERIOD
    tr = rollout(dataclasses.replace(d, x0=x0), dt, p.start + periods * p.period,
                 compiled=False)
    k0, N = math.ceil(p.start / dt - 1e-9), STEPS_PER_PERIOD
    M, Z = promised_difference(p, cert, d, tr.x)
    dZ = Z[k0 + N:] - Z[k0:-N]
    dY = tr.y[k0 + N:] - tr.y[k0:-N]
    t = tr.t[k0:-N]
    extent = float(np.ptp(tr.y[-N:], axis=0).max())
    rate = float(p.rate)
    # 1. in the promise's metric: no overshoot, each step shrinks by exp(-rate dt) (where
    #    the difference stands far above the rounding floor: the position form reaches the
    #    floor within a period, 1e5 times above it is checked; the state form's rates are
    #    slow, so the floor is never near)
    dm = np.sqrt(np.einsum("ti,ij,tj->t", dZ, M, dZ))
    late = t - t[0] >= p.period
    above = dm > (1e5 * dm[late].max() if p.form == "position" else 1e-6 * dm[0])
    steps = -np.diff(np.log(dm))[above[1:]] / (t[1] - t[0])
    assert steps.size >= 10 and steps.min() >= rate * (1 - 1e-6), (steps.min(), rate)
    # 2. in the Euclidean norm, with C from the start: ||y(t+T) - y(t)|| <= C e^{-rate t}
    #    down to 1e-9 of the extent: RK4 advances a Cartesian oscillator's angle by an
    #    amount that depends (at dt^4) on its radius, so while a radius is off its cycle
    #    the rolled-out input drifts from the exact clock (3.5e-10 of the extent at
    #    dt = T/3000, decaying with the radius at 2 gamma^2)
    C = p.overshoot * np.linalg.norm(dZ[0])
    dy = np.linalg.norm(dY, axis=1)
    excess = dy - C * np.exp(-rate * (t - t[0]))
    assert excess.max() <= 1e-9 * extent, excess.max() / extent
    # 3. the periodic motion is reached: ~1e-9 of the extent after one period (the
    #    position form's rate, 37 /s for the defaults, gets there in a fraction of it)
    if p.form == "position":
        assert dy[late].max() <= 1e-9 * extent, dy[late].max() / extent
    fit = -np.polyfit(t[above], np.log(dm[above]), 1)[0]
    return {"form": p.form, "rate": rate, "slowest step": float(steps.min()),
            "fitted": float(fit), "start/extent": float(dy[0] / extent),
            "late/extent": float(dy[late].max() / extent), "end/extent": float(dy[-1] / extent),
            "excess/extent": float(max(excess.max(), 0.0) / extent), "period": p.period}


@pytest.mark.parametrize("perturb", [False, True], ids=["as-planned", "perturbed"])
def test_heart_and_circle_converge_to_one_periodic_motion(prims, perturb):
    """Equal periods (both time scales 1): T is one period, the rate the transformation
    system's (37.08 for the defaults), whatever the oscillators' radii."""
    node = dmp.parallel([prims["heart"].modulate(), prims["circle"].modulate(scale=0.5)],
                        [0.5, 0.5])
    got = check_convergence(node, perturb)
    assert got["period"] == pytest.approx(2 * math.pi * prims["heart"].tau, rel=1e-15)
    if perturb:  # the check is sharp: 1 % more than the certified rate would be refuted
        assert got["slowest step"] < 1.01 * got["rate"]


def test_time_scales_1_and_2_have_the_common_period_of_two_beats(prims):
    heart, circle = prims["heart"], prims["circle"]
    node = dmp.parallel([heart.modulate(time_scale=2.0), circle.modulate(scale=0.5)],
                        [0.5, 0.5])
    p = periodic_promise(node, certify(node))
    assert p.multiples == {"0:heart": 1, "1:circle": 2}
    assert p.period_over_2pi == 2 * Fraction(heart.tau)  # exact: doubling a float is exact
    check_convergence(node, perturb=True)


def test_a_sequence_is_periodic_after_its_last_window_edge(prims):
    """Paper Fig. 4's plan: B, then circle + heart. From the last finite edge (1.3 s) on,
    B's window is exactly 0 and the others exactly 1: the promise starts there."""
    node = dmp.sequence(
        [prims["B"].modulate(),
         dmp.parallel([prims["circle"].modulate(offset=[20, 5]),
                       prims["heart"].modulate(scale=0.5)], [0.8, 0.2])],
        [0.0, 1.0], [(0.0, 0.0, 1.0, 1.3), (1.0, 1.3, np.inf, np.inf)])
    p = periodic_promise(node, certify(node))
    assert p.start == 1.3 and "from t = 1.3 s on" in p.text
    assert p.multiples == {"1:circle": 1, "2:heart": 1}
    check_convergence(node, perturb=True)


def test_incommensurate_periods_get_no_periodic_promise(prims):
    """Time scales 1 and sqrt(2): the floats' ratio is rational, but its common period
    would span ~4.5e15 periods. Time scale 3 is 3 only if fl(3 tau) == 3 tau exactly."""
    heart, circle = prims["heart"], prims["circle"]

    def promise(k):
        node = dmp.parallel([heart.modulate(), circle.modulate(time_scale=k)], [0.5, 0.5])
        cert = certify(node)
        assert cert.certified  # certified all the same: only the periodic promise is refused
        return periodic_promise(node, cert)

    p = promise(math.sqrt(2))
    assert p.text is None and p.period is None
    assert "not a proof" in p.reason and "1393/985" in p.reason
    exactly_three = Fraction(circle.tau * 3.0) == 3 * Fraction(heart.tau)
    assert (promise(3.0).text is not None) == exactly_three
    assert promise(0.5).multiples == {"0:heart": 1, "1:circle": 2}


def test_a_letter_still_driving_gives_the_whole_state_promise(prims):
    """A + heart: the letter's input converges without repeating, so (y, z) alone is not
    T-periodic; the whole system is (the letter's phase is autonomous), and the certificate
    itself gives the promise for the whole state, at its rate 0.9."""
    node = dmp.parallel([prims["A"].modulate(), prims["heart"].modulate()], [0.5, 0.5])
    cert = certify(node)
    p = periodic_promise(node, cert)
    assert p.form == "state" and p.rate == cert.rate and p.multiples == {"1:heart": 1}
    assert "whole state" in p.text and p.overshoot >= math.sqrt(cert.cond)
    got = check_convergence(node, perturb=True)
    assert got["slowest step"] >= float(cert.rate)


def test_what_does_not_drive_does_not_count(prims):
    letter = prims["A"].modulate()
    assert "no rhythmic part" in periodic_promise(letter, certify(letter)).reason
    # a weight of exactly 0 adds exactly 0: the letter does not count
    muted = dmp.parallel([letter, prims["heart"].modulate()], [0.0, 1.0])
    p = periodic_promise(muted, certify(muted))
    assert p.form == "position" and p.multiples == {"1:heart": 1}
    # every window closed: a constant input, nothing periodic
    closed = dmp.sequence([prims["heart"].modulate()], [0.0], [(0, 0, 1, 2)])
    assert "no oscillator drives" in periodic_promise(closed, certify(closed)).reason


def test_printed_bounds_are_rounded_the_safe_way():
    assert rounded(37.0766712, up=False) == "37.07" and rounded(96.7644, up=True, digits=3) == \
        "96.8"
    assert rounded(Fraction(9, 10), up=False) == "0.9" and MAX_PERIODS == 1000


def test_verify_prints_the_periodic_promise(tmp_path, capsys):
    import json

    from conftest import DEMOS

    from certificates.cli import main

    spec = tmp_path / "s.yaml"
    text = (f"primitives:\n  heart: {{kind: rhythmic, demo: {DEMOS}/heart.csv}}\n"
            f"  circle: {{kind: rhythmic, demo: {DEMOS}/circle.csv}}\n"
            "plan:\n  parallel:\n    - {primitive: heart, weight: 0.5}\n"
            "    - {primitive: circle, weight: 0.5, scale: 0.5, time_scale: K}\n")
    spec.write_text(text.replace("K", "1.0"))
    assert main(["verify", str(spec)]) == 0
    out = capsys.readouterr().out
    line = [x for x in out.splitlines() if x.startswith("  periodic (Remark 1): ")]
    assert len(line) == 1 and "T = 6.28319 s, exactly 1 period of 0:heart and 1 of " \
        "1:circle" in line[0] and "exp(-37.07 t)" in line[0]
    spec.write_text(text.replace("K", "1.4142135623730951"))
    assert main(["verify", str(spec), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["periodic"]["promise"] is None and "not a proof" in s["periodic"]["reason"]


if __name__ == "__main__":  # the measured numbers of docs/certify.md
    import sys

    sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[1]))
    from conftest import DEMOS, LETTERS

    from dmp.io import load_demo

    P = {n: dmp.learn(*load_demo(DEMOS / f"{n}.csv"), "discrete" if n in LETTERS else
                      "rhythmic", name=n) for n in ("A", "B", "heart", "circle")}
    cases = {
        "heart + circle": dmp.parallel([P["heart"].modulate(), P["circle"].modulate(
            scale=0.5)], [0.5, 0.5]),
        "heart (k 2) + circle": dmp.parallel([P["heart"].modulate(time_scale=2.0),
                                              P["circle"].modulate(scale=0.5)], [0.5, 0.5]),
        "B, then circle + heart": dmp.sequence(
            [P["B"].modulate(), dmp.parallel([P["circle"].modulate(offset=[20, 5]),
                                              P["heart"].modulate(scale=0.5)], [0.8, 0.2])],
            [0.0, 1.0], [(0.0, 0.0, 1.0, 1.3), (1.0, 1.3, np.inf, np.inf)]),
        "A + heart": dmp.parallel([P["A"].modulate(), P["heart"].modulate()], [0.5, 0.5]),
    }
    for name, node in cases.items():
        for perturb in (False, True):
            print(name, "perturbed" if perturb else "as planned",
                  check_convergence(node, perturb))
