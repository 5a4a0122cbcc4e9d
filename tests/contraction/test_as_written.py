"""Rigorous graphs keep every constant as written (`contraction.as_written`)."""

from __future__ import annotations

from fractions import Fraction

import casadi as ca
import numpy as np

from contraction.as_written import exact_jacobian, exact_value, lift
from contraction.interval_graph import IntervalFunction, box_args
from contraction.region import Box
from contraction.system import System
from contraction.verify import verify

X, T = ca.SX.sym("x"), ca.SX.sym("t")
C = 0.3333333333333333


def system(f, x=X) -> System:
    return System(x=x, f=f, t=T, names=tuple(f"x{i}" for i in range(x.numel())))


def test_casadi_folds_constants_in_the_jacobian_and_lift_does_not():
    s = system(-3 * ca.sin(C * X))
    assert float(ca.DM(ca.substitute(s.jacobian(), X, 0))) == -1.0  # 3 * C folded to 1
    lifted = lift(s)
    jac = lifted.jacobian(X)
    (lo, hi), = IntervalFunction(jac, [X, lifted.p])(box_args([0.0], [0.0])
                                                      + lifted.interval_args())[0]
    want = -3 * Fraction(C)  # the float system's derivative, exactly
    assert Fraction(float(lo.mid())) <= want <= Fraction(float(hi.mid()))
    # decided exactly, the lifted Jacobian is that derivative, not the folded -1
    assert exact_value(ca.substitute(jac, X, 0), lifted) == [[want]]


def test_lifted_graph_has_no_constants_but_integer_exponents():
    y = ca.SX.sym("y", 2)
    s = system(ca.vertcat(-y[0] + 4 * y[1] ** 3, -3 * y[1] + y[0] ** 2 / 3 + y[0] ** 0.5), y)
    lifted = lift(s, 2.5 * ca.sin(y[1]))
    fn = ca.Function("g", [y, lifted.p], [lifted.f, *lifted.exprs])
    consts = [float(fn.instruction_constant(k)) for k in range(fn.n_instructions())
              if fn.instruction_id(k) == ca.OP_CONST]
    assert all(c.is_integer() for c in consts)  # only the exponents 3 and 2
    out = fn([0.49, 0.3], lifted.values())
    ref = ca.Function("r", [y], [s.f, 2.5 * ca.sin(y[1])])([0.49, 0.3])
    for a, b in zip(out, ref, strict=True):
        assert np.allclose(np.array(a), np.array(b), rtol=1e-15)


def test_exact_jacobian_of_an_affine_field_is_the_floats_exactly():
    y = ca.SX.sym("y", 2)
    s = system(ca.vertcat(-0.1 * y[0] + y[1] / 3, -y[1] * 0.7 + 2), y)
    J = exact_jacobian(s)
    assert J == [[-Fraction(0.1), 1 / Fraction(3)], [Fraction(0), -Fraction(0.7)]]
    assert exact_jacobian(system(-X**3)) is None  # not affine
    assert exact_jacobian(system(-ca.sin(X) + X)) is None


def test_exact_value_refuses_what_it_cannot_do_exactly():
    p = ca.SX.sym("p")
    s = system(-X)
    lifted = lift(s)
    lifted.p = p
    lifted.exact = [Fraction(1, 3)]
    assert exact_value(3 * p, lifted) == [[Fraction(1)]]
    assert exact_value(ca.sqrt(p), lifted) is None
    assert exact_value(1 / (p - p), lifted) is None
    lifted.exact = [None]  # an irrational constant
    assert exact_value(3 * p, lifted) is None


def test_a_claim_at_the_folded_value_is_not_certified():
    """-3 sin(C x) at x = 0 has rate 3 C = 0.99999999999999994..., not the folded 1."""
    s = system(-3 * ca.sin(C * X))
    cert = verify(s, Box((0.0,), (0.0,)), metric=ca.SX(1), rate=Fraction(1))
    assert cert.status != "certified" and cert.claim_holds is False
