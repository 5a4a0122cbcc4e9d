"""Randomly generated NON-contracting systems: not one may be certified.

Construction guarantees failure on the region:
* linear systems with an eigenvalue of real part >= 0 (no metric gives a
  positive rate: the rate is at most minus the spectral abscissa);
* nonlinear systems x' = A x + g(x) with an equilibrium at 0 inside the box
  whose Jacobian at 0 is A (g has zero derivative at 0) with a positive
  eigenvalue: contraction on the box would make A Hurwitz.
"""

import casadi as ca
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from verifier_helpers import make_system

from contraction import Box, verify


def unstable_matrix(draw, n):
    entries = draw(st.lists(st.floats(-3, 3), min_size=n * n, max_size=n * n))
    a = np.array(entries).reshape(n, n)
    shift = draw(st.floats(1e-6, 2.0))  # > 0: float rounding cannot make it stable
    # move the spectral abscissa to `shift` >= 0
    return a - (np.max(np.linalg.eigvals(a).real) - shift) * np.eye(n)


@st.composite
def non_contracting(draw):
    n = draw(st.integers(1, 3))
    a = unstable_matrix(draw, n)
    x = ca.SX.sym("x", n)
    f = ca.mtimes(ca.DM(a), x)
    if draw(st.booleans()):  # nonlinear terms with zero derivative at the origin
        c = draw(st.floats(-1, 1))
        f = f + c * ca.sin(x) ** 2 + 0.3 * c * x**3 * ca.cos(x)
    w = draw(st.floats(0.1, 2.0))
    return make_system(f, x), Box((-w,) * n, (w,) * n), a


@settings(max_examples=200, deadline=None, derandomize=True)
@given(non_contracting())
def test_no_non_contracting_system_is_certified(case):
    sys, box, a = case
    assume(np.max(np.linalg.eigvals(a).real) >= 0)
    cert = verify(sys, box, budget=64)  # "auto": every available method
    assert not cert.certified, (a, cert.rate)


def bump_system(n, h, s, x0):
    """x1' = -x1 + h s (sqrt(pi)/2) erf((x1 - c)/s) + ..., so that
    dx1'/dx1 = -1 + h exp(-((x1 - c)/s)^2): for h > 1 the Jacobian (triangular) has
    the eigenvalue h - 1 > 0 on the narrow strip x1 = c, which sparse samples miss;
    no constant metric is then contracting, only the interval proof can tell."""
    x = ca.SX.sym("x", n)
    bump = h * s * np.sqrt(np.pi) / 2 * ca.erf((x[0] - x0) / s)
    f = [-x[0] + bump] + [-x[i] + 0.5 * ca.sin(x[i - 1]) for i in range(1, n)]
    return make_system(ca.vertcat(*f), x)


@pytest.mark.slow  # 30 interval proofs, 14 s: the README step keeps its 5 minutes
@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.integers(1, 3), st.floats(1.05, 3.0), st.floats(0.01, 0.1), st.floats(-0.9, 0.9))
def test_narrow_unstable_strip_never_certified(n, h, s, c):
    sys = bump_system(n, h, s, c)
    assert not verify(sys, Box((-1.0,) * n, (1.0,) * n), budget=128).certified


@pytest.mark.parametrize("n", [1, 2, 3])
def test_bump_family_is_certified_when_stable(n):
    """Counterpart with the SAME budget (so the test above is not passing merely
    because the budget is too small): h < 1 is contracting and gets certified."""
    sys = bump_system(n, 0.5, 0.05, 0.3)
    c = verify(sys, Box((-1.0,) * n, (1.0,) * n), budget=128)
    assert c.certified and float(c.rate) > 0


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.integers(1, 3), st.lists(st.floats(-3, 3), min_size=9, max_size=9),
       st.floats(0.5, 2.0))
def test_stable_linear_counterpart_certified_with_same_budget(n, entries, margin):
    """Same construction with the spectral abscissa moved to -margin < 0: certified
    (with budget 64, as above), and never above the bound -alpha(A)."""
    a = np.array(entries[: n * n]).reshape(n, n)
    a = a - (np.max(np.linalg.eigvals(a).real) + margin) * np.eye(n)
    x = ca.SX.sym("x", n)
    cert = verify(make_system(ca.mtimes(ca.DM(a), x), x), Box((-1.0,) * n, (1.0,) * n),
                  budget=64)
    assert cert.certified
    assert float(cert.rate) <= -np.max(np.linalg.eigvals(a).real) + 1e-9
