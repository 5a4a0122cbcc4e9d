"""dmp.Runner (issue #17, online execution): the rollout's RK4 one step at a time, its state
fed back, its plan moved while it runs; certified plans only."""

from __future__ import annotations

import math
import warnings
from collections import OrderedDict

import numpy as np
import pytest

import dmp
from contraction.errors import InputError
from dmp import codegen, runner
from dmp.openloop import linear_step
from dmp.run import step_matrix_powers

DT = 1e-3


def _nodes(p):
    inf = math.inf
    return {
        # tau = 1.5: velocities are z / tau, not z
        "discrete": p["A"].modulate(time_scale=1.5, offset=[0.2, -0.1]),
        "rhythmic": p["heart"].modulate(scale=0.5, rotation=0.3),
        "sequence": dmp.sequence([p["R"].modulate(), p["B"].modulate(offset=[9, 0])],
                                 [0.0, 1.1], [(0, 0, 1.0, 1.2), (1.0, 1.2, inf, inf)]),
        # mixed time scales: the oscillator is re-timed (its own transformation system),
        # so dmp.rollout takes the closed loop here and the open loop for the others
        "mixed time scales": dmp.parallel([p["B"].modulate(), p["eight"].modulate(
            scale=0.3, time_scale=0.25)], [1.0, 1.0]),
    }


STEPS = {"discrete": 1500, "rhythmic": 1200, "sequence": 2200, "mixed time scales": 1200}


@pytest.fixture(scope="module")
def nodes(prims):
    return _nodes(prims)


def _run(r, steps):
    """(positions, velocities) of the start and every step, shape (steps + 1, n) each."""
    Y, YD = [r.y], [r.yd]
    for _ in range(steps):
        y, yd = r.step()
        Y.append(y)
        YD.append(yd)
    return np.array(Y), np.array(YD)


def _close(a, b, ref, tol=1e-12):
    """|a - b| <= tol of ref's extent (largest absolute value per column, at least 1)."""
    scale = np.maximum(np.abs(ref).max(axis=0), 1.0)
    err = (np.abs(a - b) / scale).max()
    assert err <= tol, err


@pytest.mark.parametrize("which", list(STEPS))
def test_left_alone_it_is_the_rollout(nodes, which):
    node, steps = nodes[which], STEPS[which]
    r = dmp.Runner(node, DT)
    assert r.compiled == (codegen.compiler() is not None)
    Y, YD = _run(r, steps)
    ref = dmp.rollout(node, DT, steps * DT)
    assert Y.shape == ref.y.shape and r.t == ref.t[-1]
    _close(Y, ref.y, ref.y)
    _close(YD, ref.yd, ref.yd)
    _close(r.x, ref.x[-1], ref.x)  # every state: phases, re-timed leaves' own systems
    assert np.ptp(Y, axis=0).max() > 0.1  # it moved


def test_the_virtual_machine_steps_alike(nodes):
    node = nodes["sequence"]
    a, b = dmp.Runner(node, DT), dmp.Runner(node, DT, compiled=False)
    assert not b.compiled
    ya, _ = _run(a, 300)
    yb, _ = _run(b, 300)
    _close(ya, yb, ya)


def test_without_the_trampoline_it_steps_alike(nodes, monkeypatch):
    node = nodes["mixed time scales"]
    ref = dmp.Runner(node, DT)
    monkeypatch.setattr(runner, "_trampoline", lambda: None)
    r = dmp.Runner(node, DT)
    assert r.compiled == ref.compiled
    np.testing.assert_array_equal(_run(r, 100)[0], _run(ref, 100)[0])


def test_without_a_compiler_it_warns_and_steps_on_the_virtual_machine(nodes, monkeypatch):
    node = nodes["discrete"]
    ref = dmp.Runner(node, DT)
    monkeypatch.setattr(runner, "_memo", OrderedDict())
    monkeypatch.setattr(codegen, "compiler", lambda: None)
    monkeypatch.setattr(codegen, "_warned_no_compiler", False)
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        r = dmp.Runner(node, DT)
    assert not r.compiled
    _close(_run(r, 50)[0], _run(ref, 50)[0], ref.y)


@pytest.mark.parametrize("which", ["discrete", "mixed time scales"])
def test_set_state_at_a_step_is_a_push(nodes, which):
    """The measured state fed back mid-run: the same as dmp.rollout's push there."""
    node, k, steps = nodes[which], 300, STEPS[which]
    dy, dyd = np.array([0.05, -0.02]), np.array([0.3, 0.1])
    r = dmp.Runner(node, DT)
    _run(r, k)
    phases = r.x[4:]
    r.set_state(r.y + dy, r.yd + dyd)
    np.testing.assert_array_equal(r.x[4:], phases)  # the phases are not touched
    Y, YD = _run(r, steps - k)
    ref = dmp.rollout(node, DT, steps * DT, push=(k * DT, dy, dyd))
    _close(Y, ref.y[k:], ref.y)
    _close(YD, ref.yd[k:], ref.yd)
    nominal = dmp.rollout(node, DT, steps * DT)
    assert np.abs(Y[1] - nominal.y[k + 1]).max() > 0.01  # the push did something


@pytest.mark.parametrize("which", ["discrete", "sequence"])
def test_set_offset_translates_the_plan(nodes, which):
    """From the translated start, the run is the plan translated by b - node.offset."""
    node, steps = nodes[which], STEPS[which]
    r = dmp.Runner(node, DT)
    b = r.offset + np.array([0.7, -0.4])
    r.set_offset(b)
    np.testing.assert_allclose(r.offset, b)
    r.set_state(r.y + (b - node.offset), r.yd)
    Y, _ = _run(r, steps)
    ref = dmp.rollout(node, DT, steps * DT)
    _close(Y, ref.y + (b - node.offset), ref.y)
    np.testing.assert_allclose(r.goal, runner.plan_goal(node) + (b - node.offset))


@pytest.mark.parametrize("which", ["discrete", "rhythmic", "mixed time scales"])
def test_a_goal_moved_mid_run_is_reached_at_the_transformation_systems_rate(nodes, which):
    """After set_goal(g) the motion tends to the plan translated by d = g - goal: the
    difference obeys the transformation system alone (the input changed, not the
    Jacobian), from (-d, 0): RK4's step matrix of it, to rounding."""
    node, k, steps = nodes[which], 400, STEPS[which]
    r = dmp.Runner(node, DT)
    _run(r, k)
    d = np.array([-0.3, 0.5])
    r.set_goal(r.goal + d)
    Y, YD = _run(r, steps - k)
    ref = dmp.rollout(node, DT, steps * DT)
    dev = np.stack([Y - ref.y[k:] - d, r.tau * (YD - ref.yd[k:])], axis=1)  # (m, 2, n)
    R = linear_step(r._dsys.alpha_z, r._dsys.beta_z, r.tau, DT)[0]
    want = step_matrix_powers(R, steps - k) @ np.vstack([-d, np.zeros(2)])
    assert np.abs(dev - want).max() <= 1e-11 * np.abs(d).max() * max(1.0, np.abs(ref.y).max())
    rate = r._dsys.alpha_z / (2 * r.tau)  # its double eigenvalue is -rate
    j = round(10 / rate / DT)  # ten time constants: (1 + 10) e^-10 = 5e-4 of the start
    assert np.linalg.norm(dev[j, 0]) < 1e-2 * np.linalg.norm(d)


def test_a_discrete_plan_comes_to_rest_at_its_goal_and_at_a_moved_one(nodes):
    node = nodes["sequence"]
    r = dmp.Runner(node, DT)
    goal = runner.plan_goal(node)
    np.testing.assert_allclose(goal, node.nodes[1].map_position(node.nodes[1].primitive.goal))
    y, _ = _run(r, 4000)
    extent = np.ptp(y, axis=0).max()
    assert np.linalg.norm(y[-1] - goal) < 1e-3 * extent
    g = goal + np.array([1.0, 2.0])
    r.set_goal(g)
    np.testing.assert_allclose(r.goal, g)
    y, _ = _run(r, 1500)
    assert np.linalg.norm(y[-1] - g) < 1e-3 * extent
    # what is left is the plan's own (its last phase still drives it a little), moved
    nominal = dmp.rollout(node, DT, 5.5).y[-1]
    assert np.linalg.norm((y[-1] - g) - (nominal - goal)) < 1e-9


def test_reset_starts_over(nodes):
    r = dmp.Runner(nodes["rhythmic"], DT)
    first, _ = _run(r, 200)
    r.set_goal(r.goal + 1.0)
    r.set_state(r.y + 0.1, r.yd)
    _run(r, 10)
    r.reset()
    assert r.t == 0.0 and np.array_equal(r.offset, nodes["rhythmic"].offset)
    again, _ = _run(r, 200)
    np.testing.assert_array_equal(first, again)


def test_runners_of_one_plan_are_independent(nodes):
    a, b = dmp.Runner(nodes["discrete"], DT), dmp.Runner(nodes["discrete"], DT)
    a.set_offset(a.offset + 1.0)
    ya, _ = _run(a, 100)
    yb, _ = _run(b, 100)
    ref = dmp.rollout(nodes["discrete"], DT, 0.1).y
    _close(yb, ref, ref)
    assert np.abs(ya - yb).max() > 0.1


def test_refuses_an_uncertified_plan(prims):
    from dmp.options import Options

    with pytest.raises(dmp.UncertifiedError, match="not certified"):
        dmp.Runner(prims["A"].modulate(), DT, options=Options(cond_bound=10.0))


def test_bad_input_gets_one_line(nodes, prims):
    node = nodes["discrete"]
    r = dmp.Runner(node, DT)
    cases = [
        (lambda: r.set_state([0.0, 1.0, 2.0], [0.0, 0.0]), ValueError, r"y of shape \(2,\)"),
        (lambda: r.set_state([0.0, 1.0], [np.nan, 0.0]), ValueError, "yd to be finite"),
        (lambda: r.set_goal("far"), TypeError, "g as 2 numbers"),
        (lambda: r.set_offset([[1.0, 2.0]]), ValueError, r"b of shape \(2,\)"),
        (lambda: dmp.Runner(node, 0.0), ValueError, "dt > 0"),
        (lambda: dmp.Runner(node, True), ValueError, "dt > 0"),
        (lambda: dmp.Runner(node, 0.1), InputError, "RK4 unstable"),
        (lambda: dmp.Runner(dmp.build(node), DT), TypeError, "not a built system"),
        (lambda: dmp.Runner("A", DT), TypeError, "expected a node"),
    ]
    for call, kind, text in cases:
        with pytest.raises(kind, match=text) as err:
            call()
        assert "\n" not in str(err.value)
    assert r.t == 0.0 and np.array_equal(r.y, dmp.build(node).x0[:2])  # nothing changed


def test_step_returns_fresh_arrays(nodes):
    r = dmp.Runner(nodes["discrete"], DT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        y1, yd1 = r.step()
    keep = y1.copy()
    r.step()
    np.testing.assert_array_equal(y1, keep)
    assert y1.shape == yd1.shape == (2,)


def test_the_online_example_runs(tmp_path, capsys):
    """examples/online_push.py: pushed, goal moved, plotted (about 9 s with a fresh cache,
    most of it certifying and compiling the letter)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "online_push.py"
    spec = importlib.util.spec_from_file_location("online_push", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "fig" / "online.png"
    assert mod.main([str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    text = capsys.readouterr().out
    assert "certified: True" in text and f"wrote {out}" in text
    # the Runner, pushed through set_state, is the pushed rollout until the goal moves
    agree = float(text.split("Runner vs rollout before the move: ")[1].split()[0])
    assert agree < 1e-10
    assert mod.main(["a", "b"]) == 2


def test_the_benchmark_row_checks_what_it_times():
    """scripts/bench_rollout.py's online row at a tiny size: every runner agrees with
    dmp.rollout before it is timed (movement_primitives' DMP.step too, when installed)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "bench_rollout.py"
    spec = importlib.util.spec_from_file_location("bench_rollout_online", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    res = bench.bench_online(2, 5, n_steps=30, repeats=1, log=lambda s: None)
    rows = res["runners"]
    assert rows[bench.CdmpRunnerSteps.name]["vs_rollout"] <= 1e-12
    if bench.peers_available().get("mp_cython"):
        assert rows[bench.MovementPrimitivesSteps.name]["vs_rollout"] <= bench.AGREE_TOL
    assert all(r["ok"] and r["median_us"] > 0 for r in rows.values())
    line = bench.targets([], None, None, res)[-1]
    assert "dmp.Runner.step()" in line and "us per step" in line
