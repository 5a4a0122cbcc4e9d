"""Graphs in which no constant is folded: what every rigorous proof evaluates.

A CasADi graph holds its constants as floats, and CasADi folds them whenever it
builds: ``0.1*x*3`` becomes ``0.30000000000000004*x``, and the Jacobian of
``-3*(0.3333333333333333*x)`` holds the float ``-1.0``, although the exact
derivative is -0.9999999999999999. A rate decided on such a Jacobian can be a
false certificate (rate 1 there). So the rigorous paths never differentiate or
decide on folded constants: `lift` rebuilds a system's graphs with every constant
a parameter symbol, evaluated

* by interval enclosures as an interval around what the constant stands for, and
* by exact decisions (rational LDL^T, SOS identities) as its exact value,

while numeric code (searches, sampling, rollouts) keeps ``System.f``.

What a constant stands for: for a system parsed from a spec, the exact number
its text wrote (``0.1`` is 1/10, ``pi`` is pi), recorded by the parser in the
system's `AsWritten`; for a system built in Python, the float in its graph (a
float is an exact binary rational). Integer exponents stay constants (``x**2``
is a square, also for negative x).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class AsWritten:
    """A vector field as its source wrote it: constants as symbols, nothing folded.

    Attributes
    ----------
    p : casadi.SX, shape (k, 1)
        One symbol per distinct constant.
    f : casadi.SX, shape (n, 1)
        The vector field in x, t and p; ``System.f`` is it with p set to `value`.
    lo, hi : tuple of Fraction, length k
        Enclosure of each constant's exact value (lo == hi for a rational).
    value : tuple of float, length k
        The float numeric code uses for each constant.
    exact : tuple, length k
        Each exact value as a SymPy number (Rational, pi, sqrt(2), ...).
    domain : tuple of (kind, casadi.SX, str)
        Conditions under which the expressions, as written, are defined: the
        expression (in x, t, p) is >= 0 ("nonneg"), > 0 ("pos"), != 0
        ("nonzero") or in [-1, 1] ("unit"); the text says which operation needs it.
    """

    p: ca.SX
    f: ca.SX
    lo: tuple[Fraction, ...]
    hi: tuple[Fraction, ...]
    value: tuple[float, ...]
    exact: tuple = ()
    domain: tuple = ()


@dataclass
class Lifted:
    """A system's vector field and further expressions with every constant lifted.

    Attributes
    ----------
    p : casadi.SX, shape (k, 1)
    f : casadi.SX, shape (n, 1)
    exprs : list of casadi.SX
        The further expressions, in x, t and p.
    lo, hi, value : lists of length k
        As in `AsWritten`.
    exact : list, length k
        Exact value of each constant as a Fraction, or None when it is irrational.
    symbolic : list, length k
        Exact value of each constant as a SymPy number (irrationals included).
    domain : tuple
        The system's `AsWritten.domain` (empty for a system built in Python).
    """

    p: ca.SX
    f: ca.SX
    exprs: list
    lo: list
    hi: list
    value: list
    exact: list
    symbolic: list
    domain: tuple = ()

    def jacobian(self, x: ca.SX) -> ca.SX:
        return ca.jacobian(self.f, x)

    def interval_args(self) -> list:
        """Interval arguments of p (enclosures), for `interval_graph` functions."""
        from contraction.intervals import exact_interval

        return [exact_interval(lo, hi) for lo, hi in zip(self.lo, self.hi, strict=True)]

    def values(self) -> np.ndarray:
        """Float arguments of p, shape (k,)."""
        return np.asarray(self.value, float)


def lift(system, *exprs: ca.SX) -> Lifted:
    """`system`'s vector field and `exprs` (in x and t, and in the system's constant
    symbols p if it has an `AsWritten`) with every remaining constant a symbol.

    Constants already symbols keep their enclosures; the others stand for their own
    float (exactly), except integer exponents, which stay constants.
    """
    written = getattr(system, "as_written", None)
    if written is not None:
        base_p, f0 = written.p, written.f
        lo, hi, value = list(written.lo), list(written.hi), list(written.value)
        exact = [_exact_fraction(e, a, b) for e, a, b in zip(written.exact, lo, hi,
                                                            strict=True)]
        symbolic = list(written.exact)
        domain = written.domain
    else:
        base_p, f0 = ca.SX(0, 1), system.f
        lo, hi, value, exact, symbolic, domain = [], [], [], [], [], ()
    outs = [ca.SX(f0)] + [ca.SX(e) for e in exprs]
    inputs = [system.x, system.t, base_p]
    fn = ca.Function("lift", inputs, outs)
    new_syms: dict[float, ca.SX] = {}
    syms_in = [[system.x[i] for i in range(system.x.numel())], [system.t],
               [base_p[i] for i in range(base_p.numel())]]
    work: dict[int, tuple[ca.SX, float | None]] = {}
    results = [ca.SX.zeros(*o.shape) for o in outs]
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins, res = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_CONST:
            c = float(fn.instruction_constant(k))
            work[res[0]] = (None, c)  # a symbol only where it is used as an operand
        elif op == ca.OP_INPUT:
            work[res[0]] = (syms_in[ins[0]][ins[1]], None)
        elif op == ca.OP_OUTPUT:
            o, nz = res
            expr, c = work[ins[0]]
            sp = outs[o].sparsity()
            r, col = sp.row()[nz], sp.get_col()[nz]
            results[o][r, col] = _operand(expr, c, new_syms)
        elif op in (ca.OP_CONSTPOW, ca.OP_POW):
            (a, ca_), (b, cb) = work[ins[0]], work[ins[1]]
            base = _operand(a, ca_, new_syms)
            if cb is not None and float(cb).is_integer():
                work[res[0]] = (ca.SX.binary(ca.OP_CONSTPOW, base, ca.SX(cb)), None)
            else:
                work[res[0]] = (ca.SX.binary(ca.OP_POW, base, _operand(b, cb, new_syms)),
                                None)
        elif len(ins) == 2:
            (a, ca_), (b, cb) = work[ins[0]], work[ins[1]]
            work[res[0]] = (ca.SX.binary(op, _operand(a, ca_, new_syms),
                                         _operand(b, cb, new_syms)), None)
        else:
            a, ca_ = work[ins[0]]
            work[res[0]] = (ca.SX.unary(op, _operand(a, ca_, new_syms)), None)
    extra = list(new_syms.items())
    for c, _ in extra:  # a float in the graph stands for itself, its binary value
        q = Fraction(c)
        lo.append(q)
        hi.append(q)
        value.append(c)
        exact.append(q)
        symbolic.append(None)
    p = ca.vertcat(base_p, *[s for _, s in extra]) if extra else base_p
    return Lifted(p=p, f=results[0], exprs=results[1:], lo=lo, hi=hi, value=value,
                  exact=exact, symbolic=symbolic, domain=domain)


def _operand(expr, c, new_syms) -> ca.SX:
    if expr is not None:
        return expr
    if not np.isfinite(c):
        return ca.SX(c)  # stays what it is: no enclosure of it is finite anyway
    s = new_syms.get(c)
    if s is None:
        s = new_syms[c] = ca.SX.sym(f"__k{len(new_syms)}")
    return s


def _exact_fraction(value, lo: Fraction, hi: Fraction) -> Fraction | None:
    if lo != hi:
        return None
    return lo if value is None or getattr(value, "is_Rational", True) else None


_EXACT_UNARY = {ca.OP_NEG: lambda a: -a, ca.OP_SQ: lambda a: a * a,
                ca.OP_TWICE: lambda a: 2 * a, ca.OP_INV: lambda a: 1 / a,
                ca.OP_ASSIGN: lambda a: a}
_EXACT_BINARY = {ca.OP_ADD: lambda a, b: a + b, ca.OP_SUB: lambda a, b: a - b,
                 ca.OP_MUL: lambda a, b: a * b, ca.OP_DIV: lambda a, b: a / b}


def exact_value(expr: ca.SX, lifted: Lifted) -> list[list[Fraction]] | None:
    """`expr` (in p only) evaluated in exact rational arithmetic, shape as `expr`.

    None when an operation is not rational (sqrt, sin, ...), a constant is
    irrational, a division is by zero, or `expr` depends on another symbol.
    """
    expr = ca.SX(expr)
    try:
        fn = ca.Function("exact", [lifted.p], [expr])
    except RuntimeError:
        return None  # depends on x or t
    vals = lifted.exact
    work: dict[int, Fraction] = {}
    out = [[Fraction(0)] * expr.shape[1] for _ in range(expr.shape[0])]
    sp = expr.sparsity()
    rows, cols = sp.row(), sp.get_col()
    try:
        for k in range(fn.n_instructions()):
            op = fn.instruction_id(k)
            ins, res = fn.instruction_input(k), fn.instruction_output(k)
            if op == ca.OP_CONST:
                c = float(fn.instruction_constant(k))
                if not np.isfinite(c):
                    return None
                work[res[0]] = Fraction(c)
            elif op == ca.OP_INPUT:
                v = vals[ins[1]]
                if v is None:
                    return None
                work[res[0]] = v
            elif op == ca.OP_OUTPUT:
                out[rows[res[1]]][cols[res[1]]] = work[ins[0]]
            elif op == ca.OP_CONSTPOW:
                base, ex = work[ins[0]], work[ins[1]]
                if ex.denominator != 1 or abs(ex) > 1000:
                    return None
                work[res[0]] = base ** int(ex)
            elif op in _EXACT_UNARY:
                work[res[0]] = _EXACT_UNARY[op](work[ins[0]])
            elif op in _EXACT_BINARY:
                work[res[0]] = _EXACT_BINARY[op](work[ins[0]], work[ins[1]])
            else:
                return None
    except ZeroDivisionError:
        return None
    return out


def exact_jacobian(system) -> list[list[Fraction]] | None:
    """The Jacobian of an affine vector field, exactly (None if f is not affine in x,
    depends on t, or a constant of its Jacobian is not an exact rational)."""
    lifted = lift(system)
    jac = lifted.jacobian(system.x)
    if ca.depends_on(jac, ca.vertcat(system.x, system.t)):
        return None
    return exact_value(jac, lifted)
