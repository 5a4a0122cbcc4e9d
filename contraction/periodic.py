"""Periodic states are glued faces: proven, not declared.

A state listed in ``Box.periodic`` (an angle) makes the box a cylinder: the proofs
skip its faces (no forward invariance there) and a trajectory that leaves through
one face comes back through the other. That is only the same system if f and the
metric take the same values on both faces, i.e. are periodic in the state with a
period the box covers. Otherwise, for example, a metric ``exp(-1.2*theta)`` earns a
rate 0.6 higher than any periodic metric can (its decay along theta' = 1 is read
as contraction) and the verifier would certify rates no limit cycle has.

This module proves periodicity exactly: every expression is converted to SymPy
with its constants as written (`contraction.as_written`) and
``e(theta + P) - e(theta)`` must simplify to 0, for a period P that the box covers:
its width, or a rational multiple of 2 pi that the width matches to 12 digits
(``[0, 6.283185307179586]`` is read as one turn, whose upper bound the spec
parser rounds up to cover 2 pi).
"""

from __future__ import annotations

from fractions import Fraction

import casadi as ca
from flint import arb

from contraction.as_written import lift

# multiples of 2 pi a periodic state's width may stand for (1/k turn, 1 or 2 turns)
TURNS = (Fraction(1, 6), Fraction(1, 4), Fraction(1, 3), Fraction(1, 2), Fraction(1),
         Fraction(2))
READ_AS_TURNS = 1e-12  # relative distance of a width to k 2 pi read as k 2 pi
MAX_OPS = 2000  # larger expressions are not simplified (SymPy could take unbounded time)


def turns_of(width: float) -> Fraction | None:
    """The multiple of 2 pi that `width` stands for (within 1e-12), or None."""
    for q in TURNS:
        target = float(q) * 2 * 3.141592653589793
        if abs(width - target) <= READ_AS_TURNS * target:
            return q
    return None


def covers(lo: float, hi: float, period) -> bool:
    """Rigorous: the box [lo, hi] is at least one `period` (SymPy number) wide."""
    import sympy as sp

    width = arb(Fraction(hi).numerator) / arb(Fraction(hi).denominator) - \
        arb(Fraction(lo).numerator) / arb(Fraction(lo).denominator)
    p = sp.Rational(period) if isinstance(period, Fraction) else period
    q = p / sp.pi
    if q.is_Rational:  # a multiple of pi
        need = arb.pi() * arb(int(q.p)) / arb(int(q.q))
    elif p.is_Rational:
        need = arb(int(p.p)) / arb(int(p.q))
    else:
        return False
    return bool(width >= need)


def periodicity_problem(system, region, metric: ca.SX | None = None) -> str | None:
    """Why f (and `metric`, an expression in x and the system's constant symbols) is
    not proven periodic in every periodic state of `region`, or None.

    A state that neither f nor the metric reads is periodic with any period.
    """
    if not region.periodic:
        return None
    import sympy as sp  # only for systems with periodic states

    from contraction.symbolic import float_to_rational, state_symbols, sx_to_sympy

    lifted = lift(system, *([ca.SX(metric)] if metric is not None else []))
    values = [s if s is not None else float_to_rational(v)
              for s, v in zip(lifted.symbolic, lifted.value, strict=True)]
    names = list(system.names)
    try:
        exprs = list(sx_to_sympy(lifted.f, system.x, names, system.t,
                                 constants=(lifted.p, values)))
        labels = [f"f[{nm}]" for nm in names]
        if metric is not None:
            m = sx_to_sympy(lifted.exprs[0], system.x, names, system.t,
                            constants=(lifted.p, values))
            n = m.shape[0]
            exprs += [m[i, j] for i in range(n) for j in range(n)]
            labels += [f"metric[{i}][{j}]" for i in range(n) for j in range(n)]
    except ValueError as err:
        return f"periodic states: cannot read the expressions exactly ({err})"
    syms = state_symbols(names)
    for i in region.periodic:
        theta = syms[i]
        lo, hi = region.lower[i], region.upper[i]
        reads = [(lab, e) for lab, e in zip(labels, exprs, strict=True) if e.has(theta)]
        if not reads:
            continue
        periods = [sp.Rational(Fraction(hi) - Fraction(lo))]
        q = turns_of(hi - lo)
        if q is not None:
            periods.insert(0, 2 * sp.pi * sp.Rational(q.numerator, q.denominator))
        whys = []
        for period in periods:
            if not covers(lo, hi, period):
                whys.append(f"the box of {names[i]} is narrower than the period {period}")
                continue
            whys.append(_first_not_periodic(reads, theta, period))
            if whys[-1] is None:
                break
        if whys[-1] is not None:
            why = whys[0]  # the most natural reading (2 pi) first
            return (f"periodic state {names[i]!r}: {why}; a periodic state's box must be "
                    "one period of f and of the metric")
    return None


def _first_not_periodic(reads, theta, period) -> str | None:
    import sympy as sp

    for label, e in reads:
        d = e.subs(theta, theta + period) - e
        if d == 0:
            continue
        if sp.count_ops(d) > MAX_OPS:
            return f"{label} is too large to show periodic with period {period}"
        if sp.simplify(d) != 0:
            return f"{label} is not shown periodic with period {period}"
    return None
