"""The forcing kernel (dmp/forcing_kernel.c) against a dense numpy statement of the same
functions, and its fallbacks."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import dmp
from dmp import codegen, forcing_kernel, openloop
from dmp.combine import Modulated

pytestmark = pytest.mark.skipif(codegen.compiler() is None, reason="needs a C compiler")
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def kernel():
    k = forcing_kernel.load()
    assert k is not None
    return k


def dense_forcing(kind, phase, c, h, coef, MT, cst, G):
    """W (n_points/4, 2n) with every basis function, as `dmp.basis` writes the features."""
    if kind == "discrete":
        s = phase[:, 0]
        a = -h[None, :] * (s[:, None] - c[None, :]) ** 2
        e = np.exp(np.maximum(a - a.max(axis=1, keepdims=True), -700.0))
        phi = s[:, None] * e / e.sum(axis=1, keepdims=True)
    else:
        r = np.sqrt(phase[:, 0] * phase[:, 0] + phase[:, 1] * phase[:, 1])  # as the graph
        cosd = np.cos(c)[None, :] * (phase[:, :1] / r[:, None]) \
            + np.sin(c)[None, :] * (phase[:, 1:2] / r[:, None])
        e = np.exp(np.maximum(h[None, :] * (cosd - 1.0), -700.0))
        phi = e / e.sum(axis=1, keepdims=True)
    k = np.ones(len(phase)) if coef is None else coef
    u = k[:, None] * (phi @ MT + cst[None, :])  # (n_points, n)
    u = u.reshape(-1, 4, u.shape[1])  # (step, stage, dim)
    return np.hstack([np.einsum("j,kjd->kd", G[0], u), np.einsum("j,kjd->kd", G[1], u)])


def run_kernel(kernel, kind, phase, c, h, coef, MT, cst, G):
    n_points, (nb, n) = len(phase), MT.shape
    c1, c2 = (c, None) if kind == "discrete" else (np.cos(c), np.sin(c))
    W = np.zeros((n_points // 4, 2 * n))
    work = np.empty(kernel.work_size(nb, n))
    C = None if coef is None else np.ascontiguousarray(coef.reshape(-1, 1))
    kernel.leaf_forcing(kind, np.ascontiguousarray(phase), 0, c1, c2, h, C, 0,
                        np.ascontiguousarray(MT), cst, np.ascontiguousarray(G), W, work)()
    return W


def case(kind, n_steps, nb, n, seed, h_scale=1.0, coef=True):
    rng = np.random.default_rng(seed)
    prim_c, prim_h = openloop._centres(kind, nb, 1.0)
    h = prim_h * h_scale
    if kind == "discrete":
        phase = np.exp(-np.linspace(0.0, 3.0, 4 * n_steps))[:, None]
    else:
        ang = np.linspace(0.0, 9.0, 4 * n_steps)
        rad = 1.0 + 0.3 * np.sin(3 * ang)
        phase = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    MT = rng.normal(scale=300.0, size=(nb, n))
    cst = rng.normal(scale=50.0, size=n)
    k = rng.uniform(0.0, 1.0, 4 * n_steps) if coef else None
    G = rng.normal(size=(2, 4))
    return phase, prim_c, h, k, MT, cst, G


@pytest.mark.parametrize("kind", ["discrete", "rhythmic"])
@pytest.mark.parametrize("n_steps,nb,n", [(37, 50, 2), (4, 7, 3), (250, 60, 50), (1, 2, 1)])
def test_kernel_matches_the_dense_features(kernel, kind, n_steps, nb, n):
    # 37 steps: 148 stage points, not a multiple of the 16-point chunk (a short last chunk)
    args = case(kind, n_steps, nb, n, seed=n_steps + nb)
    W, ref = run_kernel(kernel, kind, *args), dense_forcing(kind, *args)
    scale = np.abs(ref).max()
    assert np.abs(W - ref).max() <= 1e-13 * scale


@pytest.mark.parametrize("kind", ["discrete", "rhythmic"])
@pytest.mark.parametrize("h_scale", [1e-3, 1e3])
def test_band_of_basis_functions_is_exact_for_wide_and_narrow_bases(kernel, kind, h_scale):
    # wide bases: every basis function is in the band; narrow ones: one or two are
    args = case(kind, 40, 30, 4, seed=3, h_scale=h_scale, coef=False)
    W, ref = run_kernel(kernel, kind, *args), dense_forcing(kind, *args)
    assert np.abs(W - ref).max() <= 1e-13 * np.abs(ref).max()


@pytest.mark.parametrize("kind", ["discrete", "rhythmic"])
def test_a_nan_phase_gives_nan_not_a_finite_forcing(kernel, kind):
    phase, c, h, k, MT, cst, G = case(kind, 40, 30, 3, seed=5)
    phase = phase.copy()
    phase[4 * 17 + 2] = np.nan  # stage 2 of step 17 (in a chunk with finite points)
    phase[4 * 32:4 * 36] = np.nan  # the whole chunk of steps 32-35
    W = run_kernel(kernel, kind, phase, c, h, k, MT, cst, G)
    bad = np.zeros(40, bool)
    bad[[17, 32, 33, 34, 35]] = True
    assert np.isnan(W[bad]).all() and np.isfinite(W[~bad]).all()


@pytest.mark.parametrize("nb", [1000, 2000])
def test_many_rhythmic_bases_keep_the_graphs_rounding(kernel, nb):
    # h = 2.5 N magnifies an ulp of cos d: a fused multiply-add there was 2.3e-13 at N = 2000
    args = case("rhythmic", 40, nb, 2, seed=nb)
    W, ref = run_kernel(kernel, "rhythmic", *args), dense_forcing("rhythmic", *args)
    assert np.abs(W - ref).max() <= 1e-14 * np.abs(ref).max()


def test_band_widens_for_an_outlying_weight(kernel):
    # a weight 1e12 times the others: its basis function's far tail still counts
    phase, c, h, k, MT, cst, G = case("discrete", 60, 30, 2, seed=8, coef=False)
    typical = np.abs(dense_forcing("discrete", phase, c, h, k, MT, cst, G)).max()
    MT = MT.copy()
    MT[3] *= 1e12
    W, ref = (run_kernel(kernel, "discrete", phase, c, h, k, MT, cst, G),
              dense_forcing("discrete", phase, c, h, k, MT, cst, G))
    assert np.all(np.abs(W - ref) <= 1e-13 * (np.abs(ref) + typical))
    assert forcing_kernel.band_for(MT) < forcing_kernel.BAND - 20
    assert forcing_kernel.band_for(MT[:, :1] * 0.0) == forcing_kernel.BAND


def test_a_temporary_phase_array_is_kept_alive(kernel):
    import gc

    phase, c, h, k, MT, cst, G = case("discrete", 40, 30, 2, seed=9)
    W = np.zeros((40, 4))
    call = kernel.leaf_forcing("discrete", np.ascontiguousarray(phase * 1.0), 0, c, None, h,
                               np.ascontiguousarray(k.reshape(-1, 1) * 1.0), 0, MT, cst, G, W,
                               np.empty(kernel.work_size(30, 2)))
    gc.collect()
    junk = [np.full(phase.shape, 7.0) for _ in range(50)]  # reuse of freed memory shows
    call()
    del junk
    ref = dense_forcing("discrete", phase, c, h, k, MT, cst, G)
    assert np.abs(W - ref).max() <= 1e-13 * np.abs(ref).max()


def test_exp_overflows_to_inf_and_keeps_nan(kernel):
    got = kernel.exp(np.array([709.0, 709.5, 800.0, np.inf, np.nan]))
    assert got[0] == pytest.approx(np.exp(709.0), rel=4 * EPS)
    assert np.all(got[1:4] == np.inf) and np.isnan(got[4])


def test_a_radius_that_underflows_gives_nan_like_the_graph(kernel):
    # |x|^2 underflows: the unit vector is no longer one and the exponents overflow
    phase, c, h, k, MT, cst, G = case("rhythmic", 12, 1500, 2, seed=10, coef=False)
    phase = phase.copy()
    phase[16:20] = [2.72e-162, 0.0]  # |x|^2 = 7e-324: |u| = 1.22
    W = run_kernel(kernel, "rhythmic", phase, c, h, k, MT, cst, G)
    with np.errstate(all="ignore"):
        ref = dense_forcing("rhythmic", phase, c, h, k, MT, cst, G)
    assert np.isnan(ref[4]).all() and np.isnan(W[4]).all()
    ok = np.ones(12, bool)
    ok[4] = False
    assert np.abs(W[ok] - ref[ok]).max() <= 1e-13 * np.abs(ref[ok]).max()


def test_exp_is_within_two_ulp_of_numpy(kernel):
    rng = np.random.default_rng(0)
    x = np.concatenate([np.linspace(-708.0, 709.0, 200_001), rng.uniform(-50.0, 0.0, 100_000),
                        -np.logspace(-300, 2, 1000), np.logspace(-300, 2, 1000), [0.0]])
    got, ref = kernel.exp(x), np.exp(x)
    assert np.max(np.abs(got - ref) / ref) <= 2 * EPS
    assert kernel.exp(np.array([0.0]))[0] == 1.0
    assert kernel.exp(x[:7]).shape == (7,)  # a tail shorter than the vector width


def test_baseline_build_agrees_with_the_native_one(kernel):
    base = forcing_kernel.ForcingKernel(codegen.source_library_path(
        "cdmp_forcing", forcing_kernel.SOURCE.read_text(), forcing_kernel.FLAG_SETS[-1]))
    for kind in ("discrete", "rhythmic"):
        args = case(kind, 37, 50, 6, seed=11)
        a, b = run_kernel(kernel, kind, *args), run_kernel(base, kind, *args)
        assert np.abs(a - b).max() <= 1e-13 * np.abs(a).max()


def test_without_a_cpu_identity_only_the_baseline_is_built(monkeypatch, tmp_path):
    monkeypatch.setenv("CDMP_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(forcing_kernel, "cpu_identity", lambda: None)
    forcing_kernel._load.cache_clear()
    try:
        k = forcing_kernel.load()
        base = codegen.source_library_path("cdmp_forcing", forcing_kernel.SOURCE.read_text(),
                                           forcing_kernel.FLAG_SETS[-1])
        assert k.path == base
        assert [p.name for p in (tmp_path / "compiled").glob("cdmp_forcing_*.so")] == [base.name]
    finally:
        forcing_kernel._load.cache_clear()


def test_sizes_are_checked_before_the_c_code_runs(kernel):
    phase, c, h, _, MT, cst, G = case("discrete", 8, 10, 2, seed=1)
    W, work = np.zeros((8, 4)), np.empty(kernel.work_size(10, 2))
    with pytest.raises(ValueError, match="W"):
        kernel.leaf_forcing("discrete", phase, 0, c, None, h, None, 0, MT, cst, G,
                            np.zeros((7, 4)), work)
    with pytest.raises(ValueError, match="work"):
        kernel.leaf_forcing("discrete", phase, 0, c, None, h, None, 0, MT, cst, G, W,
                            np.empty(3))
    with pytest.raises(TypeError, match="MT"):
        kernel.leaf_forcing("discrete", phase, 0, c, None, h, None, 0,
                            np.asfortranarray(MT), cst, G, W, work)
    with pytest.raises(ValueError, match="phase"):
        kernel.leaf_forcing("rhythmic", phase, 0, c, c, h, None, 0, MT, cst, G, W, work)
    with pytest.raises(ValueError, match="kind"):
        kernel.leaf_forcing("Discrete", phase, 0, c, None, h, None, 0, MT, cst, G, W, work)
    with pytest.raises(ValueError, match="coef"):
        kernel.leaf_forcing("discrete", phase, 0, c, None, h, np.ones(32), 0, MT, cst, G, W,
                            work)
    frozen = W.copy()
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="writeable"):
        kernel.leaf_forcing("discrete", phase, 0, c, None, h, None, 0, MT, cst, G, frozen, work)
    both = np.zeros(W.size + work.size)
    with pytest.raises(ValueError, match="overlaps"):
        kernel.leaf_forcing("discrete", phase, 0, c, None, h, None, 0, MT, cst, G,
                            both[:W.size].reshape(W.shape), both[W.size // 2:])
    with pytest.raises(ValueError, match="overlaps"):
        kernel.recurrence(np.eye(2).ravel(), np.zeros(4), W, W, 8)


def test_cpu_identity_keys_the_native_build(monkeypatch, tmp_path):
    # a library built with -march=native on one CPU is never loaded on another
    monkeypatch.setenv("CDMP_CACHE_DIR", str(tmp_path))
    text = forcing_kernel.SOURCE.read_text()
    a = codegen.source_library_path("cdmp_forcing", text, ("-O3",), "cpu-a")
    b = codegen.source_library_path("cdmp_forcing", text, ("-O3",), "cpu-b")
    assert a != b and a.exists() and b.exists()
    assert forcing_kernel.cpu_identity() == forcing_kernel.cpu_identity()


def test_a_kernel_that_does_not_compile_falls_back_to_the_closed_loop(monkeypatch):
    from dmp import integrate

    prim = letter_primitive()
    node = Modulated(prim)
    ref = integrate.rollout(node, dt=1e-3, t_end=0.3)

    def broken(*_a, **_k):
        raise RuntimeError("cdmp: C compilation failed: test")

    forcing_kernel._load.cache_clear()
    integrate._open_memo.clear()
    monkeypatch.setattr(codegen, "source_library_path", broken)
    try:
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            assert forcing_kernel.load() is None
        assert any("did not compile" in str(w.message) for w in seen)
        with pytest.raises(RuntimeError, match="C compiler"):
            openloop.OpenLoopRollout(node, 1e-3, 10)

        def not_built(*_a, **_k):
            raise AssertionError("the open loop's stage function was built without a kernel")

        monkeypatch.setattr(openloop, "stage_step_function", not_built)
        got = integrate.rollout(node, dt=1e-3, t_end=0.3)  # the closed-loop function
        assert np.abs(got.y - ref.y).max() <= 1e-12 * np.abs(ref.y).max()
    finally:
        forcing_kernel._load.cache_clear()
        integrate._open_memo.clear()


def demo():
    t = np.linspace(0.0, 1.0, 201)
    return t, np.column_stack([np.sin(t), t**2])


def letter_primitive():
    t, y = demo()
    return dmp.learn(t, y, n_basis=20)


def test_stage_loop_checks_the_step_function(kernel):
    import casadi as ca

    t = ca.SX.sym("t")
    node = Modulated(letter_primitive())
    step = codegen.raw_function(openloop.stage_step_function(openloop.leaf_terms(node, t), t,
                                                             1e-3))
    S, C, Ph = np.empty((40, 1)), np.empty((40, 1)), np.empty((10, 1))
    call = kernel.stage_loop(step, np.ones(1), np.arange(10) * 1e-3, S, C, Ph)
    assert call() == 0
    # RK4 of tau ds = -alpha_s s from s = 1: the next phase is the last stage's successor
    assert np.all(np.diff(Ph[:, 0]) < 0) and Ph[0, 0] < 1.0 and np.all(C == 1.0)
    with pytest.raises(ValueError, match="step"):
        kernel.stage_loop(step, np.ones(2), np.arange(10) * 1e-3, np.empty((40, 2)), C,
                          np.empty((10, 2)))
    with pytest.raises(ValueError, match="S"):
        kernel.stage_loop(step, np.ones(1), np.arange(10) * 1e-3, np.empty((39, 1)), C, Ph)


def _tree():
    a = letter_primitive()
    seq = dmp.sequence([a.modulate(), a.modulate(scale=2.0)], [0.0, 0.4],
                       [(0, 0, 0.35, 0.45), (0.35, 0.45, np.inf, np.inf)])
    return dmp.parallel([seq, a.modulate(time_scale=1.5).shifted(0.05)], [0.7, 0.3])


def test_stage_loop_equals_the_casadi_step_called_step_by_step(kernel):
    import casadi as ca

    t = ca.SX.sym("t")
    node, dt, n = _tree(), 2.5e-3, 37
    fn = openloop.stage_step_function(openloop.leaf_terms(node, t), t, dt)
    ol = openloop.OpenLoopRollout(node, dt, n)
    P, L = ol.ph0.size, len(ol.terms)
    S, C, Ph = np.empty((4 * n, P)), np.empty((4 * n, L)), np.empty((n, P))
    times = np.arange(n) * dt
    assert kernel.stage_loop(codegen.raw_function(fn), ol.ph0.copy(), times, S, C, Ph)() == 0
    ph = ol.ph0.copy()
    for k in range(n):
        nxt, st, cs = (np.asarray(v) for v in fn(ph, times[k]))
        assert np.allclose(S[4 * k:4 * k + 4], st.T, rtol=1e-15, atol=0)
        assert np.allclose(C[4 * k:4 * k + 4], cs.T, rtol=1e-15, atol=0)
        assert np.allclose(Ph[k], nxt.ravel(), rtol=1e-15, atol=0)
        ph = Ph[k].copy()


def test_stage_loop_tables_are_its_own(kernel):
    # neither a rejected second loop on the same step nor a bind() of the step reaches them
    from dmp import batch

    prim = letter_primitive()
    ob = batch.OpenLoopBatch(prim, 1e-3, 50)
    P = batch.pack_variants(prim, [dict(scale=1.0, time_scale=1.7)])
    ref = ob.rollout(P)
    tmp_k = np.array([3.0])
    with pytest.raises(ValueError):
        kernel.stage_loop(ob.raw_step, ob._ph0, ob._times, np.empty(3), np.empty((200, 0)),
                          ob._P, extra=(tmp_k,))
    del tmp_k
    ob.raw_step.bind([np.zeros(prim.n_phase), np.zeros(1), np.full(1, 9.0)],
                     [np.zeros(prim.n_phase), np.zeros(4 * prim.n_phase), np.zeros(0)])
    assert np.array_equal(ob.rollout(P), ref)
