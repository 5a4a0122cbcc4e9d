"""Transverse contraction with a constant metric (2 states)."""

import casadi as ca
import numpy as np
import pytest
import scipy.linalg as sla
from verifier_helpers import make_system

from contraction import Box, prove_transverse, verify


def hopf_cartesian():
    x = ca.SX.sym("x", 2)
    r2 = x[0] ** 2 + x[1] ** 2
    return make_system(ca.vertcat(x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0]), x)


def transverse_rate_samples(sys, m, lo, hi, n=4000):
    """Independent float re-check of the transverse rate: v = R M f."""
    m = np.array(m, float)
    rng = np.random.default_rng(11)
    f, jf = sys.function(), sys.jacobian_function()
    worst = np.inf
    for p in lo + (np.asarray(hi) - lo) * rng.random((n, 2)):
        fx, j = np.array(f(0, p)).ravel(), np.array(jf(0, p))
        g = m @ fx
        v = np.array([-g[1], g[0]])
        worst = min(worst, -(v @ (j.T @ m + m @ j) @ v) / (2 * v @ m @ v))
    return worst


def test_hopf_cartesian_box_away_from_origin():
    sys = hopf_cartesian()
    box = Box((0.5, -0.5), (2.0, 0.5))  # excludes the origin; contains part of r = 1
    c = prove_transverse(sys, box, budget=4096, tol=0.1)
    assert c.certified and float(c.rate) > 0
    assert transverse_rate_samples(sys, c.metric, np.array(box.lower), box.upper) \
        >= float(c.rate) - 1e-9
    assert any("no equilibrium" in s for s in c.checks)


def test_box_with_equilibrium_rejected():
    c = verify(hopf_cartesian(), Box((-0.5, -0.5), (0.5, 0.5)), "transverse_contraction")
    assert not c.certified and "equilibrium" in c.reason


def test_van_der_pol_transverse_not_certified_near_origin_region():
    x = ca.SX.sym("x", 2)
    sys = make_system(ca.vertcat(x[1], (1 - x[0] ** 2) * x[1] - x[0]), x)
    c = verify(sys, Box((-0.3, -0.3), (0.3, 0.3)), "transverse_contraction")
    assert not c.certified


def test_van_der_pol_transverse_on_a_region_crossing_the_cycle():
    """VdP (mu = 1) limit cycle crosses x1 = 2, x2 = 0: transverse contraction is provable
    on [1.5, 2.5] x [-1, 1]; sampling of the same metric never beats the proven rate."""
    x = ca.SX.sym("x", 2)
    sys = make_system(ca.vertcat(x[1], (1 - x[0] ** 2) * x[1] - x[0]), x)
    box = Box((1.5, -1.0), (2.5, 1.0))
    c = prove_transverse(sys, box, budget=1500, tol=0.1)
    assert c.certified
    assert transverse_rate_samples(sys, c.metric, np.array(box.lower), box.upper) \
        >= float(c.rate) - 1e-9


def test_projected_form_agrees_with_scalar_form_on_cells():
    """The n-dimensional (projected) evaluator, run on a 2-state system, must give
    bounds below the sampled rate on the cell and close to the exact 2-D scalar form."""
    from contraction.rate_cells import TransverseRate2D, TransverseRateProjected

    sys = hopf_cartesian()
    m = [[1, 0], [0, 1]]
    proj, scal = TransverseRateProjected(sys, m), TransverseRate2D(sys, m)
    rng = np.random.default_rng(5)
    for _ in range(3):
        lo = np.array([rng.uniform(0.9, 1.4), rng.uniform(-0.3, 0.2)])
        hi = lo + 0.01
        bp, sp, _ = proj(lo, hi)
        bs, ss, _ = scal(lo, hi)
        assert bp is not None and bs is not None
        dense = min(scal.sampled(p) for p in lo + (hi - lo) * rng.random((200, 2)))
        assert float(bp) <= dense and float(bs) <= dense
        assert float(bp) >= 0.8 * dense


def hopf_polar():
    x = ca.SX.sym("x", 2)
    return make_system(ca.vertcat(x[0] * (1 - x[0] ** 2), 1), x)


def test_hopf_polar_annulus_constant_metric():
    """Polar Hopf: with a constant metric the radial term 1 - 3 r^2 must be negative,
    so r in [0.5, 2] (which reaches r < 1/sqrt 3) is not certified while r in [0.7, 2]
    is; with M = I the rate is -g'(r) / (1 + g(r)^2), g = r (1 - r^2)."""
    two_pi = 2 * np.pi
    bad = verify(hopf_polar(), Box((0.5, 0.0), (2.0, two_pi), periodic=(1,)),
                 "transverse_contraction", method="constant", budget=1024)
    assert not bad.certified
    box = Box((0.7, 0.0), (2.0, two_pi), periodic=(1,))
    c = verify(hopf_polar(), box, "transverse_contraction", method="constant", budget=2048)
    assert c.certified and c.extra["forward_invariant"] is True
    r = np.linspace(0.7, 2.0, 20001)
    g, dg = r * (1 - r**2), 1 - 3 * r**2
    identity_rate = np.min(-dg / (1 + g**2))
    assert float(c.rate) > 0.9 * identity_rate  # the search is at least as good as I
    assert transverse_rate_samples(hopf_polar(), c.metric, np.array(box.lower), box.upper) \
        >= float(c.rate) - 1e-9


def test_transverse_condition_bound_respected():
    x = ca.SX.sym("x", 2)
    sys = make_system(ca.vertcat(x[1], (1 - x[0] ** 2) * x[1] - x[0]), x)
    box = Box((1.5, -1.0), (2.5, 1.0))
    free = verify(sys, box, "transverse_contraction", method="constant", budget=1500)
    assert free.certified
    bound = 1.5 * free.cond
    c = verify(sys, box, "transverse_contraction", method="constant", cond_bound=bound,
               budget=1500)
    assert c.certified and c.cond <= bound
    tight = verify(sys, box, "transverse_contraction", method="constant", cond_bound=1.01,
                   budget=500)
    assert not tight.certified or tight.cond <= 1.01


@pytest.mark.slow
def test_three_state_transverse_projected_form():
    """Hopf x (z' = -2 z + x1/10) on a small box around the cycle: certified with the
    n-D projected form; independent sampling (basis of (M f)^perp via SVD) never beats it."""
    x = ca.SX.sym("x", 3)
    r2 = x[0] ** 2 + x[1] ** 2
    sys = make_system(ca.vertcat(x[0] * (1 - r2) - x[1], x[1] * (1 - r2) + x[0],
                                 -2 * x[2] + 0.1 * x[0]), x)
    box = Box((0.95, -0.1, -0.1), (1.1, 0.1, 0.1))
    c = prove_transverse(sys, box, budget=1500, tol=0.1)
    assert c.certified
    m = np.array(c.metric, float)
    f, jf = sys.function(), sys.jacobian_function()
    rng = np.random.default_rng(2)
    worst = np.inf
    for p in np.array(box.lower) + (np.array(box.upper) - box.lower) * rng.random((500, 3)):
        g = m @ np.array(f(0, p)).ravel()
        basis = np.linalg.svd(g[None, :])[2][1:].T  # (3, 2), orthogonal to g
        j = np.array(jf(0, p))
        s = basis.T @ (j.T @ m + m @ j) @ basis
        worst = min(worst, -sla.eigh(s, basis.T @ m @ basis, eigvals_only=True)[-1] / 2)
    assert worst >= float(c.rate) - 1e-9
