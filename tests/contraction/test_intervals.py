"""Interval enclosures must contain every sampled value; known tight cases."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contraction.interval_graph import enclose

X = ca.SX.sym("x", 2)
UNARY = [ca.sin, ca.cos, ca.exp, ca.atan, ca.tanh, ca.fabs, lambda a: a**2, lambda a: a**3,
         lambda a: ca.sqrt(a**2 + 1), lambda a: ca.log(a**2 + 0.5), lambda a: -a,
         lambda a: 1 / (a**2 + 0.3), lambda a: ca.erf(a)]
BINARY = [lambda a, b: a + b, lambda a, b: a - b, lambda a, b: a * b, ca.fmax, ca.fmin,
          lambda a, b: ca.atan2(a, b), lambda a, b: ca.if_else(a < b, a * b, a - b),
          lambda a, b: a / (b**2 + 1), lambda a, b: ca.hypot(a, b)]


def random_expr(draw, depth):
    if depth == 0:
        k = draw(st.integers(0, 2))
        return X[k] if k < 2 else ca.SX(draw(st.floats(-3, 3)))
    if draw(st.booleans()):
        return draw(st.sampled_from(UNARY))(random_expr(draw, depth - 1))
    op = draw(st.sampled_from(BINARY))
    return op(random_expr(draw, depth - 1), random_expr(draw, depth - 1))


@st.composite
def expr_and_box(draw):
    e = random_expr(draw, draw(st.integers(1, 4)))
    lo = np.array([draw(st.floats(-3, 2)), draw(st.floats(-3, 2))])
    w = np.array([draw(st.floats(0, 2)), draw(st.floats(0, 2))])
    return e, lo, lo + w


@settings(max_examples=150, deadline=None, derandomize=True)
@given(expr_and_box())
def test_enclosure_contains_samples(case):
    e, lo, hi = case
    elo, ehi = enclose(e, X, lo, hi)
    f = ca.Function("f", [X], [e])
    rng = np.random.default_rng(0)
    pts = np.vstack([lo, hi, [lo[0], hi[1]], [hi[0], lo[1]],
                     lo + (hi - lo) * rng.random((200, 2))])
    for p in pts:
        v = float(f(p))
        slack = 1e-9 * abs(v) + 1e-300  # the float evaluation's own rounding
        if np.isfinite(v):
            assert elo[0, 0] - slack <= v <= ehi[0, 0] + slack, (str(e), p, v, elo, ehi)


def test_known_tight_cases():
    x = ca.SX.sym("x")
    lo, hi = enclose(ca.vertcat(x**2, ca.sin(x), ca.exp(x), ca.fabs(x)), x, [-1], [2])
    np.testing.assert_allclose(lo.ravel(), [0, -np.sin(1), np.exp(-1), 0], atol=1e-12)
    np.testing.assert_allclose(hi.ravel(), [4, 1, np.exp(2), 2], atol=1e-12)
    # the bounds are outward: never inside the true range
    assert lo[0, 0] <= 0 and hi[2, 0] >= np.exp(2)


def test_division_by_zero_and_domain_give_no_enclosure():
    x = ca.SX.sym("x")
    lo, hi = enclose(ca.vertcat(1 / x, ca.log(x), ca.sqrt(x), x * 0 + 1), x, [-1], [1])
    assert np.all(np.isinf(lo[:3])) and np.all(np.isinf(hi[:3]))
    assert lo[3, 0] == pytest.approx(1) and hi[3, 0] == pytest.approx(1)


def test_atan2_branch_cut_gives_full_range():
    lo, hi = enclose(ca.atan2(X[1], X[0]), X, [-2, -1], [-1, 1])
    assert lo[0, 0] <= -np.pi + 1e-12 and hi[0, 0] >= np.pi - 1e-12


def test_if_else_branch_not_taken_is_ignored():
    x = ca.SX.sym("x")
    e = ca.if_else(x > 0, ca.sqrt(x), -x)
    lo, hi = enclose(e, x, [0.25], [4])
    assert lo[0, 0] == pytest.approx(0.5) and hi[0, 0] == pytest.approx(2)


def test_normalised_gaussian_basis():
    s = ca.SX.sym("s")
    c = np.linspace(0, 1, 5)
    a = -20 * (s - c) ** 2
    e = ca.exp(a - ca.mmax(a))
    psi = e / ca.sum1(e)
    lo, hi = enclose(psi, s, [0.3], [0.35])
    f = ca.Function("f", [s], [psi])
    for v in np.linspace(0.3, 0.35, 51):
        p = np.array(f(v)).ravel()
        assert np.all(lo.ravel() <= p) and np.all(p <= hi.ravel())
    assert np.all(np.isfinite(lo)) and np.all(hi <= 1 + 1e-9 + 1.0)


def test_time_dependence_needs_t_range():
    t = ca.SX.sym("t")
    with pytest.raises(ValueError):
        enclose(X[0] * t, X, [0, 0], [1, 1], t=t)
    lo, hi = enclose(X[0] * t, X, [0, 0], [1, 1], t=t, t_range=(-1, 2))
    assert lo[0, 0] <= -1 and hi[0, 0] >= 2


@settings(max_examples=150, deadline=None, derandomize=True)
@given(expr_and_box(), st.booleans())
def test_mean_value_and_taylor_forms_contain_samples(case, taylor):
    """The intersected mean-value / Taylor enclosures must stay sound, including across
    kinks (fabs, fmax), jumps (if_else) and the atan2 branch cut."""
    from contraction.interval_graph import MeanValueFunction, box_args

    e, lo, hi = case
    fn = MeanValueFunction(e, [X], second_order=taylor)
    c = (lo + hi) / 2
    (elo, ehi), = fn(box_args(lo, hi), box_args(c, c))[0]
    f = ca.Function("f", [X], [e])
    rng = np.random.default_rng(1)
    for p in np.vstack([lo, hi, lo + (hi - lo) * rng.random((200, 2))]):
        v = float(f(p))
        # slack only for the float evaluation's own rounding (subnormals included)
        slack = 1e-9 * abs(v) + 1e-300
        if np.isfinite(v) and not (elo.is_nan() or ehi.is_nan()):
            assert float(elo) - slack <= v <= float(ehi) + slack, (str(e), p, v)


def test_atan2_across_the_cut_with_mean_value_form():
    from contraction.interval_graph import MeanValueFunction, box_args

    e = ca.atan2(X[1], X[0])
    fn = MeanValueFunction(e, [X])
    lo, hi = np.array([-2.0, -0.01]), np.array([-1.9, 0.01])
    c = (lo + hi) / 2
    (a, b), = fn(box_args(lo, hi), box_args(c, c))[0]
    assert float(a) <= -3.1 and float(b) >= 3.1


def test_free_symbols_rejected():
    y = ca.SX.sym("y")
    with pytest.raises(ValueError):
        enclose(X[0] * y, X, [0, 0], [1, 1])
