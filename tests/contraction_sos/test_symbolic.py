"""Exact SX <-> sympy conversion (contraction.symbolic)."""

import math
from fractions import Fraction

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from contraction import System
from contraction.symbolic import (
    float_to_rational,
    is_polynomial,
    polynomial_vector_field,
    sx_to_sympy,
    sympy_to_sx,
)


def _state(n=2):
    return ca.SX.sym("x", n), ca.SX.sym("t")


def test_a_float_is_its_binary_value():
    assert float_to_rational(1.5) == sp.Rational(3, 2)
    assert float_to_rational(0.5) == sp.Rational(1, 2)
    assert float_to_rational(3.0) == 3
    assert float_to_rational(-2.25) == sp.Rational(-9, 4)
    # not 1/10: a float in a graph built in Python does not say which decimal it was
    # meant to be, and every other proof reads it as its binary value too
    q = float_to_rational(0.1)
    assert Fraction(q.p, q.q) == Fraction(0.1) != Fraction(1, 10)


def test_long_floats_keep_their_binary_value():
    q = float_to_rational(math.pi)
    assert Fraction(q.p, q.q) == Fraction(math.pi)  # exact binary value
    assert q.q & (q.q - 1) == 0  # denominator is a power of two
    with pytest.raises(ValueError):
        float_to_rational(float("nan"))


def test_moore_greitzer_coefficients_exact():
    x, t = _state()
    f = ca.vertcat(-x[1] - 1.5 * x[0] ** 2 - 0.5 * x[0] ** 3, 3 * x[0] - x[1])
    s = System(x=x, f=f, t=t, names=("x1", "x2"))
    syms, polys = polynomial_vector_field(s)
    x1, x2 = syms
    assert [str(v) for v in syms] == ["x1", "x2"]
    assert polys[0].as_expr() == -x2 - sp.Rational(3, 2) * x1**2 - sp.Rational(1, 2) * x1**3
    assert polys[1].as_expr() == 3 * x1 - x2
    assert all(p.domain == sp.QQ for p in polys)
    assert is_polynomial(s)


def test_non_polynomial_and_time_varying_are_rejected():
    x, t = _state()
    assert not is_polynomial(System(x=x, f=ca.vertcat(ca.sin(x[0]), x[1]), t=t, names=("a", "b")))
    assert not is_polynomial(System(x=x, f=ca.vertcat(x[0] / x[1], x[1]), t=t, names=("a", "b")))
    assert not is_polynomial(System(x=x, f=ca.vertcat(t * x[0], x[1]), t=t, names=("a", "b")))
    assert is_polynomial(System(x=x, f=ca.vertcat(x[0] / 4, x[1] ** 3), t=t, names=("a", "b")))


def test_integer_powers_stay_exact():
    x, t = _state()
    m = sx_to_sympy(ca.vertcat(x[0] ** 3, x[0] ** -2, ca.constpow(x[1], 4), x[0] ** 0.5),
                    x, ["a", "b"])
    a, b = sp.symbols("a b", real=True)
    assert sp.simplify(m[0] - a**3) == 0
    assert sp.simplify(m[1] - a**-2) == 0
    assert sp.simplify(m[2] - b**4) == 0
    assert m[3] == sp.sqrt(a)


def _random_sx(rng, x, depth):
    """A random expression built from the operations sx_to_sympy must handle."""
    if depth == 0:
        if rng.random() < 0.6:
            return x[int(rng.integers(x.numel()))]
        return ca.SX(float(rng.integers(-8, 9)) / float(rng.choice([1, 2, 4, 8])))
    a = _random_sx(rng, x, depth - 1)
    b = _random_sx(rng, x, depth - 1)
    op = rng.integers(7)
    return [a + b, a - b, a * b, -a, a**2, 2 * a, a / 4][op]


@pytest.mark.parametrize("seed", range(12))
def test_random_polynomials_round_trip(seed):
    rng = np.random.default_rng(seed)
    x = ca.SX.sym("x", 3)
    e = _random_sx(rng, x, 4)
    syms = sp.symbols("u v w", real=True)
    s1 = sx_to_sympy(e, x, ["u", "v", "w"])[0]
    # numerically the same function ...
    fn = ca.Function("e", [x], [e])
    lam = sp.lambdify(syms, s1, "numpy")
    for p in rng.uniform(-2, 2, size=(5, 3)):
        assert float(lam(*p)) == pytest.approx(float(fn(p)), rel=1e-12, abs=1e-12)
    # ... exactly rational, and back to SX and again to sympy without change
    assert all(c.is_Rational for c in sp.Poly(s1, *syms).coeffs())
    e2 = sympy_to_sx(s1, syms, x)
    s2 = sx_to_sympy(e2, x, ["u", "v", "w"])[0]
    assert sp.expand(s1 - s2) == 0


def test_transcendental_operations_numerically():
    x, t = _state()
    e = ca.vertcat(ca.exp(x[0]), ca.log(x[1]), ca.tanh(x[0]) * ca.cos(x[1]),
                   ca.atan2(x[0], x[1]), ca.fmin(x[0], x[1]), ca.fmax(x[0], 2 * x[1]),
                   ca.fabs(x[0] - 3), ca.sqrt(x[1]) / ca.sin(x[0]), 1 / x[0])
    m = sx_to_sympy(e, x, ["a", "b"])
    a, b = sp.symbols("a b", real=True)
    fn = ca.Function("e", [x], [e])
    for p in [(0.3, 1.7), (-1.2, 0.4)]:
        want = np.asarray(fn(p)).ravel()
        got = [float(v.subs({a: p[0], b: p[1]})) for v in m]
        assert np.allclose(got, want, rtol=1e-12)
    back = ca.Function("b", [x], [sympy_to_sx(m, [a, b], x)])
    assert np.allclose(np.asarray(back([0.3, 1.7])).ravel(),
                       np.asarray(fn([0.3, 1.7])).ravel(), rtol=1e-12)


def test_unsupported_operation_is_an_error():
    x, _ = _state()
    with pytest.raises(ValueError, match="operation code"):
        sx_to_sympy(ca.floor(x[0]), x)
