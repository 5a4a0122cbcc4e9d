"""The constants of a spec's expressions: their exact values, enclosures and floats.

A spec's ``0.1`` means 1/10, ``pi`` means pi, ``3*(0.3333333333333333*x)`` means
0.9999999999999999 x. CasADi would hold them as floats and fold them as it builds
(``0.1*x*3`` becomes ``0.30000000000000004*x``), so the parser (`certificates.expr`)
folds every constant subexpression here, exactly (SymPy: rationals stay rationals,
irrationals stay symbolic), and gives CasADi one parameter symbol per distinct
value instead of a number. `ConstantPool.as_written` then hands the proofs the
graph with those symbols (`contraction.as_written.AsWritten`): each symbol with an
enclosure of its exact value (python-flint arb at 256 bits for irrationals), its
exact value, and the float that numeric code uses.

The pool also collects the domain conditions of the expression as written (the
argument of a ``sqrt`` is >= 0, a denominator is != 0, ...): CasADi simplifies
``sqrt(x)*sqrt(x)`` to ``x`` before any later check could see the ``sqrt``.
"""

from __future__ import annotations

import math
from fractions import Fraction

import casadi as ca
import sympy
from flint import arb, ctx

from contraction.as_written import AsWritten

PREC = 256  # bits of the enclosures of irrational constants
TINY = 1e-300  # a non-zero constant below this would round to a subnormal or to 0
PREFIX = "__c"  # parameter symbol names: a spec name cannot start with "__"


class ConstantError(ValueError):
    """A constant the parser cannot represent (the walker reports it as bad input)."""


def _arb_of(expr) -> arb:
    """Ball enclosing the real number `expr` (a SymPy number expression)."""
    if expr.is_Integer:
        return arb(int(expr))
    if expr.is_Rational:
        return arb(int(expr.p)) / arb(int(expr.q))
    if expr is sympy.pi:
        return arb.pi()
    if expr is sympy.E:
        return arb(1).exp()
    if expr.is_Add:
        out = arb(0)
        for a in expr.args:
            out += _arb_of(a)
        return out
    if expr.is_Mul:
        out = arb(1)
        for a in expr.args:
            out *= _arb_of(a)
        return out
    if expr.is_Pow:
        base, e = expr.args
        b = _arb_of(base)
        if e.is_Integer:
            return b ** int(e)
        if not b > 0:
            raise ConstantError(f"{expr} is not a real power of a positive number")
        return (_arb_of(e) * b.log()).exp()
    fn = _ARB_FUNCTIONS.get(type(expr).__name__)
    if fn is None:
        raise ConstantError(f"no enclosure for the constant {expr}")
    return fn(*[_arb_of(a) for a in expr.args])


_ARB_FUNCTIONS = {
    "sin": arb.sin, "cos": arb.cos, "tan": arb.tan, "asin": arb.asin, "acos": arb.acos,
    "atan": arb.atan, "sinh": arb.sinh, "cosh": arb.cosh, "tanh": arb.tanh,
    "exp": arb.exp, "log": arb.log, "Abs": abs, "atan2": lambda y, x: arb.atan2(y, x),
    # min/max of balls: a ball around [min of lowers, min of uppers] (resp. max)
    "Min": lambda *a: arb.union(min(v.lower() for v in a), min(v.upper() for v in a)),
    "Max": lambda *a: arb.union(max(v.lower() for v in a), max(v.upper() for v in a)),
}


def _fraction(a: arb) -> Fraction:
    man, exp = a.man_exp()
    return Fraction(int(man)) * Fraction(2) ** int(exp)


def enclosure(value) -> tuple[Fraction, Fraction, float]:
    """(lo, hi, nearest float) of a real SymPy number; rationals exactly (lo == hi)."""
    if value.is_Rational:
        q = Fraction(int(value.p), int(value.q))
        return q, q, float(q)
    old = ctx.prec
    try:
        ctx.prec = PREC
        ball = _arb_of(value)
        if not ball.is_finite():
            raise ConstantError(f"the constant {value} has no finite enclosure")
        return _fraction(ball.lower()), _fraction(ball.upper()), float(ball.mid())
    finally:
        ctx.prec = old


class ConstantPool:
    """One parameter symbol per distinct exact constant of a spec, and the domain
    conditions of its expressions as written (shared by dynamics and metric)."""

    def __init__(self):
        self._symbols: dict = {}  # exact SymPy value -> index
        self.p: list[ca.SX] = []
        self.lo: list[Fraction] = []
        self.hi: list[Fraction] = []
        self.value: list[float] = []
        self.exact: list = []
        self.domain: list[tuple[str, ca.SX, str]] = []

    def symbol(self, value) -> ca.SX:
        """The parameter symbol standing for the exact real `value` (SymPy number)."""
        k = self._symbols.get(value)
        if k is None:
            lo, hi, f = enclosure(value)
            if not math.isfinite(f):
                raise ConstantError("constant subexpression overflows")
            if f == 0.0 and not (lo == hi == 0) or (f != 0.0 and abs(f) < TINY):
                raise ConstantError(f"constant subexpression smaller than {TINY:g} in magnitude")
            k = len(self.p)
            self._symbols[value] = k
            self.p.append(ca.SX.sym(f"{PREFIX}{k}"))
            self.lo.append(lo)
            self.hi.append(hi)
            self.value.append(f)
            self.exact.append(value)
        return self.p[k]

    def require(self, kind: str, arg: ca.SX, what: str) -> None:
        """Record that `arg` must satisfy `kind` (see `AsWritten.domain`) wherever the
        expression is evaluated. Constant arguments were checked exactly already."""
        if all(str(s).startswith(PREFIX) for s in ca.symvar(arg)):
            return  # constants only: the walker decided it exactly
        self.domain.append((kind, arg, what))

    def numeric(self, expr: ca.SX) -> ca.SX:
        """`expr` with the constants so far substituted as floats."""
        if not self.p:
            return expr
        return ca.substitute(expr, ca.vertcat(*self.p), ca.DM(self.value))

    def as_written(self, x: ca.SX, t: ca.SX, exprs: list[ca.SX]) -> tuple[AsWritten, list]:
        """The `AsWritten` of a system whose vector field is ``exprs[0]``, and every
        expression (vector field first) with its constants substituted as floats."""
        p = ca.vertcat(*self.p) if self.p else ca.SX(0, 1)
        values = ca.DM(self.value) if self.p else ca.DM(0, 1)
        numeric = [ca.substitute(e, p, values) if self.p else e for e in exprs]
        written = AsWritten(p=p, f=exprs[0], lo=tuple(self.lo), hi=tuple(self.hi),
                            value=tuple(self.value), exact=tuple(self.exact),
                            domain=tuple(self.domain))
        return written, numeric
