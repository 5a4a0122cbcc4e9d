"""Combination theorems (contraction/compose): explicit metrics re-checked exactly."""

from __future__ import annotations

from fractions import Fraction as Fr

import casadi as ca
import numpy as np
import pytest

from contraction import Box, Certificate, System
from contraction.compose import (
    hierarchical_combination,
    independent_combination,
    parallel_combination,
    time_varying_parallel_combination,
)
from contraction.prove import prove_contraction


def linear_cert(A, cond_bound=None):
    n = len(A)
    x, t = ca.SX.sym("x", n), ca.SX.sym("t")
    sysm = System(x=x, f=ca.mtimes(ca.DM(A), x), t=t, names=tuple(f"x{i}" for i in range(n)))
    cert = prove_contraction(sysm, Box((-1.0,) * n, (1.0,) * n), cond_bound=cond_bound)
    assert cert.certified
    return cert


def exact_psd(m):
    """Exact PSD test of a small symmetric rational matrix (all principal minors >= 0)."""
    import itertools

    import sympy

    n = len(m)
    M = sympy.Matrix(n, n, lambda i, j: sympy.Rational(m[i][j].numerator, m[i][j].denominator))
    return all(M.extract(list(idx), list(idx)).det() >= 0 for k in range(1, n + 1)
               for idx in itertools.combinations(range(n), k))


def lmi_residual(J, M, lam):
    """-(J^T M + M J + 2 lam M), exactly, as Fractions."""
    n = len(M)
    Jf = [[Fr(v) for v in row] for row in J]
    out = [[Fr(0)] * n for _ in range(n)]
    for i in range(n):
        for j in range(n):
            s = sum(Jf[k][i] * M[k][j] + M[i][k] * Jf[k][j] for k in range(n))
            out[i][j] = -(s + 2 * lam * M[i][j])
    return out


def test_hierarchical_metric_proves_the_cascade_exactly():
    # dx1 = -2 x1 + 5 x2, dx2 = -x2: a cascade with coupling 5
    c1, c2 = linear_cert([[-2.0]]), linear_cert([[-1.0]])
    cert = hierarchical_combination(c1, c2, Fr(5))
    assert cert.certified and cert.rate == Fr(9, 10) * min(c1.rate, c2.rate)
    J = [[-2, 5], [0, -1]]
    assert exact_psd(lmi_residual(J, cert.metric, cert.rate))
    # and the rate is not above the true optimum (eigenvalue -1)
    assert cert.rate < 1


def test_hierarchical_with_too_small_a_coupling_bound_is_caught_by_the_exact_check():
    c1, c2 = linear_cert([[-2.0]]), linear_cert([[-1.0]])
    cert = hierarchical_combination(c1, c2, Fr(1, 10))  # claims |J12| <= 0.1, truth is 5
    assert cert.certified
    assert not exact_psd(lmi_residual([[-2, 5], [0, -1]], cert.metric, cert.rate))


def test_hierarchical_refuses_bad_rates_and_uncertified_parts():
    c1, c2 = linear_cert([[-2.0]]), linear_cert([[-1.0]])
    assert not hierarchical_combination(c1, c2, Fr(1), rate=Fr(2)).certified
    bad = Certificate(property="contraction", status="not certified", region={}, reason="x")
    out = hierarchical_combination(c1, bad, Fr(1))
    assert not out.certified and "part 1 is not certified" in out.reason


def test_independent_combination_is_block_diagonal_with_min_rate():
    c1, c2 = linear_cert([[-2.0, 1.0], [0.0, -3.0]]), linear_cert([[-0.5]])
    cert = independent_combination([c1, c2])
    assert cert.rate == min(c1.rate, c2.rate)
    J = [[-2, 1, 0], [0, -3, 0], [0, 0, Fr(-1, 2)]]
    assert exact_psd(lmi_residual(J, cert.metric, cert.rate))


def test_parallel_combination_rate_from_weights():
    eye = [[Fr(1), Fr(0)], [Fr(0), Fr(1)]]
    mk = [Certificate(property="contraction", status="certified", region={}, rate=Fr(r),
                      metric=eye) for r in (1, 3)]
    cert = parallel_combination(mk, [Fr(1, 4), Fr(3, 4)])
    assert cert.rate == Fr(1, 4) + Fr(9, 4)
    assert not parallel_combination(mk, [1, -1]).certified
    other = Certificate(property="contraction", status="certified", region={}, rate=Fr(1),
                        metric=[[Fr(2), Fr(0)], [Fr(0), Fr(1)]])
    out = parallel_combination([mk[0], other], [1, 1])
    assert not out.certified and "different metrics" in out.reason


def test_parallel_combination_holds_for_the_summed_vector_field():
    A1 = np.array([[-1.0, 2.0], [-2.0, -1.0]])  # normal: both contract in the identity metric
    A2 = np.array([[-3.0, 0.0], [0.0, -2.0]])
    eye = [[Fr(1), Fr(0)], [Fr(0), Fr(1)]]
    kids = [Certificate(property="contraction", status="certified", region={}, rate=Fr(r),
                        metric=eye) for r in (1, 2)]
    cert = parallel_combination(kids, [Fr(1, 2), Fr(1, 2)])
    J = (A1 + A2) / 2
    assert exact_psd(lmi_residual(J.tolist(), cert.metric, cert.rate))


@pytest.mark.parametrize("smin,ok", [(Fr(1, 2), True), (Fr(0), False)])
def test_time_varying_parallel_combination(smin, ok):
    eye = [[Fr(1)]]
    kids = [Certificate(property="contraction", status="certified", region={}, rate=Fr(r),
                        metric=eye) for r in (2, 4)]
    cert = time_varying_parallel_combination(kids, smin)
    assert cert.certified == ok
    if ok:
        assert cert.rate == smin * 2
