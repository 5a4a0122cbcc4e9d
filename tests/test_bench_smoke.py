"""Smoke test of scripts/bench_rollout.py at a tiny size, so the benchmark cannot rot.

Timings are produced but never asserted; agreements are.
"""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

import dmp
from contraction.errors import InputError
from dmp import batch, codegen

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_rollout.py"
STEPS = 20


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_rollout", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def prim(bench):
    return bench.learn_primitive(2, 5)


def test_cdmp_paths_and_c_reference_agree(bench, prim):
    runners = bench.make_runners(prim, bench.DT, STEPS, peers=False)
    agree = bench.check_agreement(runners, prim, bench.DT, STEPS)
    assert set(agree) == {r.name for r in runners}
    for name, row in agree.items():
        assert row["ok"], (name, row)
        assert row["vs_cdmp_rk4"] <= 1e-12, (name, row)
    # the compiled rollout moved: an all-zero buffer would "agree" with nothing else
    y = runners[0].positions()
    assert y.shape == (STEPS + 1, 2) and np.abs(y[-1] - y[0]).max() > 0
    times = bench.time_interleaved(runners, 1)
    assert all(len(ts) == 1 and ts[0] > 0 for ts in times.values())


def test_peer_libraries_agree(bench, prim):
    pytest.importorskip("movement_primitives")
    pytest.importorskip("pydmps")
    have = bench.peers_available()
    if not have.get("mp_cython"):
        pytest.skip("movement_primitives without its Cython step functions")
    runners = bench.make_runners(prim, bench.DT, STEPS, peers=True)
    names = {r.name for r in runners}
    assert {"movement_primitives rk4-cython", "movement_primitives euler-cython",
            bench.Pydmps.name} <= names
    agree = bench.check_agreement(runners, prim, bench.DT, STEPS)
    for name, row in agree.items():
        assert row["ok"], (name, row)
    # the Euler libraries differ from RK4 by the integrator, not by the mapping
    assert agree[bench.Pydmps.name]["vs_cdmp_rk4"] > 100 * agree[bench.Pydmps.name][
        "vs_matched_euler"]


def test_batch_matches_rollout_of_each_modulated_node(bench):
    res = bench.bench_batch(n_dims=2, n_basis=5, n_variants=3, n_steps=STEPS, repeats=1,
                            threads=(1,), n_check=3, log=lambda s: None)
    assert res["agreement_vs_rollout"] <= 1e-10
    mode = res["modes"]["1 thread(s)"]
    assert mode["max_diff_vs_checked"] <= 1e-12 and mode["steps_per_s"] > 0


def test_batch_rhythmic_variant_matches_rollout():
    t = np.linspace(0.0, 2 * np.pi, 401)
    y = np.column_stack([np.cos(t) + 0.3 * np.cos(2 * t), np.sin(t)])
    p = dmp.learn(t, y, "rhythmic", n_basis=8)
    v = {"scale": 1.5, "rotation": 0.4, "time_scale": 2.0, "offset": [0.1, -0.2]}
    Y = batch.batch_rollout(p, [v, {}], 1e-3, 200)
    for j, var in enumerate((v, {})):
        ref = dmp.rollout(p.modulate(**var), 1e-3, 0.2).y
        assert np.abs(Y[j] - ref).max() <= 1e-10 * np.ptp(y)
    assert np.abs(Y[0] - Y[1]).max() > 0.1  # the modulation reached the compiled function


def test_batch_rejects_invalid_modulation(prim):
    with pytest.raises(InputError):
        batch.pack_variants(prim, [{"rotation": np.diag([1.0, -1.0])}])  # a reflection
    with pytest.raises(InputError):
        batch.pack_variants(prim, [{"scale": -1.0}])


def test_raw_function_checks_buffer_sizes(prim):
    ds = dmp.build(prim.modulate())
    fn = dmp.integrate.rollout_function(ds.system, 1e-3, 5)
    raw = codegen.raw_function(fn)
    with pytest.raises(ValueError):
        raw([ds.x0.copy(), np.zeros(4)], [np.zeros((5, ds.system.n))])
    out = np.zeros((5, ds.system.n))
    raw([ds.x0.copy(), np.arange(5) * 1e-3], [out])
    ref = dmp.rollout(prim.modulate(), 1e-3, 5e-3).x[1:]
    assert np.abs(out - ref).max() <= 1e-12


def test_main_runs_at_tiny_size_including_first_use(bench, tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert bench.main(["--quick", "--steps", str(STEPS), "--repeats", "1", "--variants", "3",
                       "--batch-repeats", "1", "--no-peers", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Targets:" in text and "MISMATCH" not in text
    res = json.loads(out.read_text())
    first = res["first_use"]
    assert set(first) == {"1", "2"} and first["2"]["n_states"] == first["1"]["n_states"] + 1
    for r in first.values():
        assert all(math.isfinite(r[k]) and r[k] > 0 for k in
                   ("codegen_gcc_s", "hash_s", "load_external_s", "load_ctypes_s"))
    assert res["batch"]["agreement_vs_rollout"] <= 1e-10


def test_variant_function_unrolled_and_mapaccum_agree(prim):
    P = batch.pack_variants(prim, [{"scale": 0.7, "time_scale": 1.3, "offset": [1.0, 2.0]}])
    a = np.asarray(batch.variant_function(prim, 1e-3, 15, unroll=True)(P))
    b = np.asarray(batch.variant_function(prim, 1e-3, 15, unroll=False)(P))
    assert a.shape == (2, 15) and np.abs(a - b).max() == 0.0


def test_open_loop_rollout_matches_rollout(prim):
    mod = {"scale": 1.2, "rotation": 0.3, "time_scale": 1.5, "offset": [0.5, -1.0]}
    ol = batch.OpenLoopRollout(prim, 1e-3, 30, **mod)
    ol.run()
    ref = dmp.rollout(prim.modulate(**mod), 1e-3, 0.03).y
    assert ol.positions().shape == ref.shape
    assert np.abs(ol.positions() - ref).max() <= 1e-12 * np.abs(ref).max()


def test_open_loop_batch_matches_rollout(prim):
    variants = [{"scale": 1.2, "rotation": 0.3, "time_scale": 1.5, "offset": [0.5, -1.0]},
                {"scale": 0.6, "time_scale": 0.7}]
    Y = batch.OpenLoopBatch(prim, 1e-3, 40).rollout(batch.pack_variants(prim, variants))
    for j, v in enumerate(variants):
        ref = dmp.rollout(prim.modulate(**v), 1e-3, 0.04).y
        assert Y[j].shape == ref.shape
        assert np.abs(Y[j] - ref).max() <= 1e-12 * np.abs(ref).max()


@pytest.mark.parametrize("memo", ["_open_memo", "_memo"])
def test_rollout_memo_reuses_equal_systems_and_never_a_different_one(bench, prim, memo,
                                                                     monkeypatch):
    from dmp import integrate

    if memo == "_memo":  # the closed-loop path (no compiler for the open loop)
        monkeypatch.setattr(integrate, "_open_loop_applies", lambda node: False)
    table = getattr(integrate, memo)
    table.clear()  # an LRU at its size would evict instead of growing
    a = dmp.rollout(prim.modulate(), 1e-3, 0.02)
    size = len(table)
    b = dmp.rollout(prim.modulate(), 1e-3, 0.02)  # a new but equal node: a memo hit
    assert len(table) == size and np.array_equal(a.x, b.x)
    other = dmp.learn(*bench.synthetic_demo(2), n_basis=5, alpha_z=80.0, beta_z=20.0)
    c = dmp.rollout(other.modulate(), 1e-3, 0.02)
    assert len(table) == size + 1 and np.abs(c.y - a.y).max() > 0
    d = dmp.rollout(prim.modulate(), 2e-3, 0.04)  # same system, other dt: another entry
    assert len(table) == size + 2 and d.compiled
    assert np.abs(d.y[10] - a.y[-1]).max() < 1e-6  # t = 0.02 s both, coarser step
