"""Rigorous interval arithmetic: one function per CasADi operation.

`contraction.interval_graph` compiles an SX graph into these operations (the tables
`UNARY` and `BINARY`, keyed by CasADi op code) and evaluates it over boxes.

An interval is a pair ``(lo, hi)`` of *exact* `flint.arb` points. Every
operation computes its endpoints with arb ball arithmetic and keeps only the
ball's lower/upper bound, so each result encloses the exact real result of
the operation on every point of its operands (inclusion monotonicity). The
trusted arithmetic is arb's; floats only enter as exact inputs.

An endpoint that is ``nan`` means "no finite enclosure" (division by an
interval containing 0, log of a non-positive number, a pole of tan...). It
propagates through every later operation except a branch that is certainly
not taken (``if_else_zero`` with a condition that is certainly 0), matching
CasADi's own semantics. `interval_graph.enclose` reports such entries as ``(-inf, inf)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import casadi as ca
from flint import arb

NAN = arb("nan")
ZERO = arb(0)
ONE = arb(1)
PI = arb.pi()
Interval = tuple  # (lo: arb, hi: arb), both exact points (or nan)
UNDEF: Interval = (NAN, NAN)
BOOL: Interval = (ZERO, ONE)  # the enclosure {0, 1} of an undecided comparison


def point(v: float) -> Interval:
    """The degenerate interval [v, v] (a float is an exact dyadic number)."""
    a = arb(float(v))
    return (a, a)


def exact_interval(lo, hi) -> Interval:
    """An interval with exact (arb point) endpoints enclosing [lo, hi], for rational
    lo <= hi (Fractions, ints or floats): outward where a rational is no dyadic."""
    from fractions import Fraction

    a, b = Fraction(lo), Fraction(hi)
    if not a <= b:
        raise ValueError(f"empty interval [{a}, {b}]")
    la = arb(a.numerator) / arb(a.denominator)
    lb = la if b == a else arb(b.numerator) / arb(b.denominator)
    return (la.lower(), lb.upper())


def interval(lo: float, hi: float) -> Interval:
    """The interval [lo, hi] with float endpoints (exact)."""
    if not lo <= hi:
        raise ValueError(f"empty interval [{lo}, {hi}]")
    return (arb(float(lo)), arb(float(hi)))


def _is_undef(a: Interval) -> bool:
    return a[0].is_nan() or a[1].is_nan()


def _hull(balls: Sequence[arb]) -> Interval:
    """Smallest interval with exact endpoints enclosing all arb balls."""
    lo = hi = None
    for b in balls:
        if not b.is_finite():  # also false for nan
            return UNDEF
        bl, bu = b.lower(), b.upper()
        if lo is None or bl < lo:
            lo = bl
        if hi is None or bu > hi:
            hi = bu
    return (lo, hi)


def _monotone(fn: Callable[[arb], arb], a: Interval) -> Interval:
    """Image of a monotone function: evaluate at the endpoints only."""
    if _is_undef(a):
        return UNDEF
    return _hull((fn(a[0]), fn(a[1])))


def _contains(a: Interval, v: arb) -> bool:
    """True unless v is certainly outside [lo, hi] (conservative: may say True)."""
    return not (v < a[0] or v > a[1])


# ---------------------------------------------------------------------------
# arithmetic


# arb never overflows and nan propagates through arb arithmetic, so the
# monotone operations below need no special cases: a nan endpoint stays nan.
def iadd(a, b):
    return ((a[0] + b[0]).lower(), (a[1] + b[1]).upper())


def isub(a, b):
    return ((a[0] - b[1]).lower(), (a[1] - b[0]).upper())


def ineg(a):
    return (-a[1], -a[0])


def imul(a, b):
    # nan endpoints fail every comparison below and are caught by _hull
    a0, a1 = a
    b0, b1 = b
    if a0 is a1:  # a point (constants, parameters): two products
        if a0 >= 0:
            return ((a0 * b0).lower(), (a0 * b1).upper())
        if a0 <= 0:
            return ((a0 * b1).lower(), (a0 * b0).upper())
    if b0 is b1:
        if b0 >= 0:
            return ((a0 * b0).lower(), (a1 * b0).upper())
        if b0 <= 0:
            return ((a1 * b0).lower(), (a0 * b0).upper())
    if a0 >= 0 and b0 >= 0:  # sign cases: two products instead of four
        return ((a0 * b0).lower(), (a1 * b1).upper())
    if a1 <= 0 and b1 <= 0:
        return ((a1 * b1).lower(), (a0 * b0).upper())
    if a0 >= 0 and b1 <= 0:
        return ((a1 * b0).lower(), (a0 * b1).upper())
    if a1 <= 0 and b0 >= 0:
        return ((a0 * b1).lower(), (a1 * b0).upper())
    return _hull((a0 * b0, a0 * b1, a1 * b0, a1 * b1))


def iinv(a):
    if _is_undef(a) or _contains(a, ZERO):
        return UNDEF
    return _hull((ONE / a[0], ONE / a[1]))


def idiv(a, b):
    if _is_undef(a) or _is_undef(b) or _contains(b, ZERO):
        return UNDEF
    return _hull((a[0] / b[0], a[0] / b[1], a[1] / b[0], a[1] / b[1]))


def iabs(a):
    if _is_undef(a):
        return UNDEF
    if a[0] >= 0:
        return a
    if a[1] <= 0:
        return ineg(a)
    return (ZERO, -a[0] if -a[0] > a[1] else a[1])


def isq(a):
    if _is_undef(a):
        return UNDEF
    m = iabs(a)
    return _hull((m[0] * m[0], m[1] * m[1]))


def ipow_int(a, n: int):
    """a**n for an integer n (negative n: 1 / a**|n|)."""
    if n == 0:
        return (ONE, ONE)
    if n < 0:
        return iinv(ipow_int(a, -n))
    if _is_undef(a):
        return UNDEF
    if n % 2 == 0:
        m = iabs(a)
        return _hull((m[0] ** n, m[1] ** n))
    return _hull((a[0] ** n, a[1] ** n))


def ipow(a, b):
    """a**b; an exact integer exponent uses `ipow_int`, else exp(b log a)."""
    if _is_undef(a) or _is_undef(b):
        return UNDEF
    if b[0] == b[1] and b[0].is_integer():
        return ipow_int(a, int(b[0].unique_fmpz()))
    if b[0] == b[1] and b[0] == arb(0.5):
        return isqrt(a)
    if a[0] >= 0 and b[0] > 0:
        # a^b (a >= 0, b > 0) is monotone in each argument: extremes at the corners,
        # with 0^b = 0 (exp(b log a) has no enclosure at a = 0)
        return _hull([ZERO if x == 0 else (y * x.log()).exp() for x in a for y in b])
    return iexp(imul(b, ilog(a)))


def isqrt(a):
    if _is_undef(a) or a[0] < 0:
        return UNDEF
    return _hull((a[0].sqrt(), a[1].sqrt()))


def iexp(a):
    return _monotone(arb.exp, a)


def ilog(a):
    if _is_undef(a) or not a[0] > 0:
        return UNDEF
    return _monotone(arb.log, a)


def _periodic_extremum(a: Interval, at: arb) -> bool:
    """Whether [lo, hi] may contain a point ``at + 2 k pi`` (conservative)."""
    two_pi = 2 * PI
    klo = float(((a[0] - at) / two_pi).lower())
    khi = float(((a[1] - at) / two_pi).upper())
    if not (abs(klo) < 1e6 and abs(khi) < 1e6):
        return True
    # an integer k in [klo, khi] exists unless certainly not (widened by 1e-9 for
    # the float conversion, so the answer errs towards "may contain")
    return math.floor(khi + 1e-9) >= math.ceil(klo - 1e-9)


def _trig(a, fn: Callable[[arb], arb], max_at: arb, min_at: arb):
    if _is_undef(a):
        return UNDEF
    if not a[1] - a[0] < 2 * PI:
        return (-ONE, ONE)
    lo, hi = _hull((fn(a[0]), fn(a[1])))
    if _periodic_extremum(a, max_at):
        hi = ONE
    if _periodic_extremum(a, min_at):
        lo = -ONE
    return (lo, hi)


def isin(a):
    return _trig(a, arb.sin, PI / 2, -PI / 2)


def icos(a):
    return _trig(a, arb.cos, ZERO, PI)


def itan(a):
    # monotone between poles pi/2 + k pi; a possible pole -> no enclosure
    if _is_undef(a) or not a[1] - a[0] < PI:
        return UNDEF
    if _periodic_extremum(a, PI / 2) or _periodic_extremum(a, -PI / 2):
        return UNDEF
    return _monotone(arb.tan, a)


def iatan(a):
    return _monotone(arb.atan, a)


def iatan2(y, x):
    """atan2(y, x) on the branch (-pi, pi]: exact formulas away from the cut."""
    if _is_undef(y) or _is_undef(x):
        return UNDEF
    if x[0] > 0:
        return iatan(idiv(y, x))
    half = (PI / 2).lower(), (PI / 2).upper()
    if y[0] > 0:  # upper half plane: atan2 = pi/2 - atan(x/y)
        return isub((half[0], half[1]), iatan(idiv(x, y)))
    if y[1] < 0:  # lower half plane: atan2 = -pi/2 - atan(x/y)
        return isub((-half[1], -half[0]), iatan(idiv(x, y)))
    return ((-PI).lower(), PI.upper())  # may straddle the branch cut or the origin


def itanh(a):
    return _monotone(arb.tanh, a)


def isinh(a):
    return _monotone(arb.sinh, a)


def icosh(a):
    return _even(arb.cosh, a)


def _even(fn, a):
    """Image of an even function increasing on [0, inf)."""
    m = iabs(a)
    return _monotone(fn, m) if not _is_undef(m) else UNDEF


def iasinh(a):
    return _monotone(arb.asinh, a)


def iasin(a):
    if _is_undef(a) or a[0] < -1 or a[1] > 1:
        return UNDEF
    return _monotone(arb.asin, a)


def iacos(a):
    if _is_undef(a) or a[0] < -1 or a[1] > 1:
        return UNDEF
    return _monotone(arb.acos, a)


def iatanh(a):
    if _is_undef(a) or not (a[0] > -1 and a[1] < 1):
        return UNDEF
    return _monotone(arb.atanh, a)


def ierf(a):
    return _monotone(arb.erf, a)


def iexpm1(a):
    return _monotone(arb.expm1, a)


def ilog1p(a):
    if _is_undef(a) or not a[0] > -1:
        return UNDEF
    return _monotone(arb.log1p, a)


def ifloor(a):
    if _is_undef(a):
        return UNDEF
    return (a[0].floor(), a[1].floor())


def iceil(a):
    if _is_undef(a):
        return UNDEF
    return (a[0].ceil(), a[1].ceil())


def imin(a, b):
    if _is_undef(a) or _is_undef(b):
        return UNDEF
    return (a[0] if a[0] < b[0] else b[0], a[1] if a[1] < b[1] else b[1])


def imax(a, b):
    if _is_undef(a) or _is_undef(b):
        return UNDEF
    return (a[0] if a[0] > b[0] else b[0], a[1] if a[1] > b[1] else b[1])


def isign(a):
    if _is_undef(a):
        return UNDEF
    if a[0] > 0:
        return (ONE, ONE)
    if a[1] < 0:
        return (-ONE, -ONE)
    if a[0] == a[1]:  # exactly zero
        return (ZERO, ZERO)
    return (-ONE if a[0] < 0 else ZERO, ONE if a[1] > 0 else ZERO)


def icopysign(a, b):
    m = iabs(a)
    if _is_undef(m):
        return UNDEF
    if not _is_undef(b) and b[0] > 0:
        return m
    if not _is_undef(b) and b[1] < 0:
        return ineg(m)
    return (-m[1], m[1])


def ihypot(a, b):
    return isqrt(iadd(isq(a), isq(b)))


# ---------------------------------------------------------------------------
# logic: results are {0}, {1} or the enclosure [0, 1] of an undecided test


def _truth(certainly_true: bool, certainly_false: bool) -> Interval:
    if certainly_true:
        return (ONE, ONE)
    if certainly_false:
        return (ZERO, ZERO)
    return BOOL


def ilt(a, b):
    if _is_undef(a) or _is_undef(b):
        return BOOL
    return _truth(a[1] < b[0], a[0] >= b[1])


def ile(a, b):
    if _is_undef(a) or _is_undef(b):
        return BOOL
    return _truth(a[1] <= b[0], a[0] > b[1])


def ieq(a, b):
    if _is_undef(a) or _is_undef(b):
        return BOOL
    exact_equal = a[0] == a[1] and b[0] == b[1] and a[0] == b[0]
    return _truth(exact_equal, a[1] < b[0] or b[1] < a[0])


def ine(a, b):
    return inot(ieq(a, b))


def _zero_state(a) -> tuple[bool, bool]:
    """(certainly zero, certainly nonzero)."""
    if _is_undef(a):
        return False, False
    zero = a[0] == a[1] and a[0].is_zero()
    return zero, (a[0] > 0 or a[1] < 0)


def inot(a):
    zero, nonzero = _zero_state(a)
    return _truth(zero, nonzero)


def iand(a, b):
    za, na = _zero_state(a)
    zb, nb = _zero_state(b)
    return _truth(na and nb, za or zb)


def ior(a, b):
    za, na = _zero_state(a)
    zb, nb = _zero_state(b)
    return _truth(na or nb, za and zb)


def iif_else_zero(c, a):
    """``c ? a : 0``; a branch certainly not taken is ignored (CasADi semantics)."""
    zero, nonzero = _zero_state(c)
    if zero:
        return (ZERO, ZERO)
    if nonzero:
        return a
    if _is_undef(a):
        return UNDEF
    return (a[0] if a[0] < 0 else ZERO, a[1] if a[1] > 0 else ZERO)


def iweight(c, total):
    """``c / total`` for a comparison c in {0, 1} and total = c + (the swapped
    comparison), which is in {1, 2}: the derivative weight of fmin/fmax, in [0, 1]."""
    if _is_undef(c):
        return (ZERO, ONE)
    lo = total[0] if not _is_undef(total) and total[0] > ONE else ONE
    hi = total[1] if not _is_undef(total) and total[1] < arb(2) else arb(2)
    if lo > hi:  # cannot happen for true comparisons; stay sound
        lo, hi = ONE, arb(2)
    q = idiv(c, (lo, hi))
    return (q[0] if q[0] > ZERO else ZERO, q[1] if q[1] < ONE else ONE)


def _twice(a):
    return iadd(a, a)


UNARY = {
    ca.OP_ASSIGN: lambda a: a, ca.OP_NEG: ineg, ca.OP_SQ: isq, ca.OP_TWICE: _twice,
    ca.OP_INV: iinv, ca.OP_SQRT: isqrt, ca.OP_EXP: iexp, ca.OP_LOG: ilog,
    ca.OP_SIN: isin, ca.OP_COS: icos, ca.OP_TAN: itan, ca.OP_ATAN: iatan,
    ca.OP_TANH: itanh, ca.OP_SINH: isinh, ca.OP_COSH: icosh, ca.OP_ASINH: iasinh,
    ca.OP_ASIN: iasin, ca.OP_ACOS: iacos, ca.OP_ATANH: iatanh, ca.OP_FABS: iabs,
    ca.OP_ERF: ierf, ca.OP_EXPM1: iexpm1, ca.OP_LOG1P: ilog1p, ca.OP_FLOOR: ifloor,
    ca.OP_CEIL: iceil, ca.OP_SIGN: isign, ca.OP_NOT: inot,
}
BINARY = {
    ca.OP_ADD: iadd, ca.OP_SUB: isub, ca.OP_MUL: imul, ca.OP_DIV: idiv,
    ca.OP_POW: ipow, ca.OP_CONSTPOW: ipow, ca.OP_FMIN: imin, ca.OP_FMAX: imax,
    ca.OP_ATAN2: iatan2, ca.OP_LT: ilt, ca.OP_LE: ile, ca.OP_EQ: ieq, ca.OP_NE: ine,
    ca.OP_AND: iand, ca.OP_OR: ior, ca.OP_IF_ELSE_ZERO: iif_else_zero,
    ca.OP_COPYSIGN: icopysign, ca.OP_HYPOT: ihypot,
}
