"""Exact rational linear algebra for checking solver answers without trusting them.

Solver output (floats) is first rounded to *dyadic* rationals with a bounded
number of significant bits: they are exact in both `fractions.Fraction` and
`flint.arb`, so the exact and the interval checks see the same numbers.
"""

from __future__ import annotations

import decimal
import math
from fractions import Fraction

import numpy as np

from contraction.errors import BeyondRange


def rate_text(q: Fraction) -> str:
    """A rate for a message, never rounded out of recognition: a float (a proven bound)
    as Python prints it, a decimal (a claim) digit for digit (a claim 1e-20 above 1
    does not print as 1), anything else as a float and its exact rational."""
    try:
        r = repr(float(q))
    except OverflowError:
        return str(q)
    if Fraction(r) == q or Fraction(float(q)) == q:  # a float: its repr names it
        return r
    d, k = q.denominator, 0
    while d % 10 == 0 or d % 5 == 0 or d % 2 == 0:
        d //= 10 if d % 10 == 0 else (5 if d % 5 == 0 else 2)
        k += 1
    if d == 1 and k <= 60:  # a decimal (as a spec writes it): print it digit for digit
        digits = str(abs(q.numerator) * 10**k // q.denominator).rjust(k + 1, "0")
        text = (digits[:-k] + "." + digits[-k:]).rstrip("0").rstrip(".")
        return ("-" if q < 0 else "") + text
    return f"{r} (exactly {q.numerator}/{q.denominator})"


def to_float(q: Fraction) -> float:
    """float(q), or +-inf where q is beyond the float range (never OverflowError)."""
    try:
        return float(q)
    except OverflowError:
        return math.inf if q > 0 else -math.inf


def float_above(q: Fraction) -> float:
    """The smallest float >= q (q a rational of float range)."""
    f = float(q)
    return math.nextafter(f, math.inf) if Fraction(f) < q else f


def float_below(q: Fraction) -> float:
    """The largest float <= q (q a rational of float range)."""
    f = float(q)
    return math.nextafter(f, -math.inf) if Fraction(f) > q else f


def decimal_above(x, digits: int = 3) -> str:
    """x written with `digits` significant decimal digits, rounded up (a bound printed
    must still be a bound): ``decimal_above(12.449) == "12.5"``."""
    return _decimal(x, digits, decimal.ROUND_CEILING)


def decimal_below(x, digits: int = 3) -> str:
    """x written with `digits` significant decimal digits, rounded down (for a proven rate
    or any lower bound)."""
    return _decimal(x, digits, decimal.ROUND_FLOOR)


def _decimal(x, digits, rounding) -> str:
    q = Fraction(x)
    wide = decimal.Context(prec=60, rounding=rounding)  # directed: keeps the side
    d = wide.divide(decimal.Decimal(q.numerator), decimal.Decimal(q.denominator))
    d = decimal.Context(prec=digits, rounding=rounding).plus(d)
    return format(d.normalize(), "f") if abs(d.adjusted()) < 6 else format(d, "g")


def dyadic_above(q: Fraction, bits: int = 24) -> Fraction:
    """The smallest dyadic rational >= q with `bits` significant bits, exactly (no
    float on the way, so any size of q)."""
    q = Fraction(q)
    if q == 0:
        return q
    e = abs(q.numerator).bit_length() - q.denominator.bit_length() - bits
    step = Fraction(2) ** e
    return -((-q / step).__floor__()) * step


def to_dyadic(v: float, bits: int = 30) -> Fraction:
    """Round v to a dyadic rational with `bits` significant bits (0 stays 0)."""
    v = float(v)
    if not math.isfinite(v):
        raise BeyondRange(f"cannot round {v} to a rational")
    if v == 0.0:
        return Fraction(0)
    e = math.frexp(v)[1] - bits
    return Fraction(round(math.ldexp(v, -e))) * Fraction(2) ** e


def rational_matrix(a, bits: int = 30, symmetric: bool = False) -> list[list[Fraction]]:
    """Dyadic rational copy of a float matrix, shape (p, q) -> nested lists.

    With ``symmetric=True`` the upper triangle is mirrored, so the result is
    exactly symmetric.
    """
    a = np.asarray(a, float)
    if symmetric:
        a = (a + a.T) / 2
    p, q = a.shape
    r = [[to_dyadic(a[i, j], bits) for j in range(q)] for i in range(p)]
    if symmetric:
        for i in range(p):
            for j in range(i):
                r[i][j] = r[j][i]
    return r


def ldl_pivots(a: list[list[Fraction]]) -> list[Fraction] | None:
    """Exact LDL^T pivots of a symmetric rational matrix (n, n).

    Returns the n pivots if every leading pivot is positive, else None at
    the first non-positive pivot. All pivots > 0 <=> the matrix is positive
    definite (Sylvester's criterion in elimination form).
    """
    n = len(a)
    w = [[Fraction(v) for v in row] for row in a]
    piv = []
    for k in range(n):
        d = w[k][k]
        if d <= 0:
            return None
        piv.append(d)
        _eliminate(w, k)
    return piv


def _eliminate(w: list[list[Fraction]], k: int) -> None:
    """Schur complement of the nonzero pivot w[k][k], in place (rows/cols > k)."""
    n, d = len(w), w[k][k]
    for i in range(k + 1, n):
        if w[i][k] == 0:
            continue
        f = w[i][k] / d
        for j in range(k + 1, n):
            w[i][j] -= f * w[k][j]


def is_positive_definite(a: list[list[Fraction]]) -> bool:
    """Exact test: symmetric rational matrix (n, n) is positive definite."""
    n = len(a)
    if any(a[i][j] != a[j][i] for i in range(n) for j in range(i)):
        return False
    return ldl_pivots(a) is not None


def is_positive_semidefinite(a: list[list[Fraction]]) -> bool:
    """Exact test: symmetric rational matrix (n, n) is positive SEMIdefinite.

    Symmetric elimination: a negative pivot refutes; a zero pivot is allowed only
    with a zero row (a PSD matrix with a zero diagonal entry has that row zero), which
    is then dropped. Every Schur complement of a PSD matrix is PSD, so this decides.
    """
    n = len(a)
    w = [[Fraction(v) for v in row] for row in a]
    if any(w[i][j] != w[j][i] for i in range(n) for j in range(i)):
        return False
    for k in range(n):
        d = w[k][k]
        if d < 0:
            return False
        if d == 0:
            if any(w[k][j] != 0 for j in range(k + 1, n)):
                return False
            continue
        _eliminate(w, k)
    return True


def shifted(a: list[list[Fraction]], s: Fraction, sign: int = 1) -> list[list[Fraction]]:
    """``sign * a + s I`` exactly."""
    n = len(a)
    return [[sign * a[i][j] + (s if i == j else 0) for j in range(n)] for i in range(n)]


def eigen_bounds(a: list[list[Fraction]], rel: float = 1e-6) -> tuple[Fraction, Fraction]:
    """Rigorous bounds ``lo <= lambda_min(a)``, ``lambda_max(a) <= hi``.

    Float eigenvalues only propose the bounds; each is proven exactly
    (``a - lo I`` and ``hi I - a`` positive definite) or pushed outwards. A
    block-diagonal matrix (after any symmetric permutation) is bounded block by block:
    its spectrum is the union of theirs, and a block-diagonal metric of blocks on
    very different scales (a composition's) has a condition number that no float
    eigenvalue of the whole resolves.

    Parameters
    ----------
    a : nested lists of Fraction, shape (n, n), symmetric
    """
    blocks = _diagonal_blocks(a)
    if len(blocks) > 1:
        bounds = [_eigen_bounds([[a[i][j] for j in b] for i in b], rel) for b in blocks]
        return min(lo for lo, _ in bounds), max(hi for _, hi in bounds)
    return _eigen_bounds(a, rel)


def _diagonal_blocks(a) -> list[list[int]]:
    """Index sets of the irreducible diagonal blocks of a symmetric matrix (the connected
    components of its nonzero pattern)."""
    n, seen, out = len(a), set(), []
    for s in range(n):
        if s in seen:
            continue
        comp, todo = [], [s]
        seen.add(s)
        while todo:
            i = todo.pop()
            comp.append(i)
            for j in range(n):
                if j not in seen and (a[i][j] != 0 or a[j][i] != 0):
                    seen.add(j)
                    todo.append(j)
        out.append(sorted(comp))
    return out


def _eigen_bounds(a, rel):
    af = np.array([[to_float(v) for v in row] for row in a], float)
    if not np.all(np.isfinite(af)) or not np.all(np.abs(af) < 1e300):
        raise BeyondRange("a metric entry is beyond the float range (> 1e300)")
    ev = np.linalg.eigvalsh(af)
    if not np.all(np.isfinite(ev)):
        raise BeyondRange("the metric's eigenvalues are beyond the float range")
    span = max(abs(ev[0]), abs(ev[-1]), 1e-300)
    lo, hi = ev[0], ev[-1]
    for k in range(60):
        # step relative to |lambda_min| (tiny for ill-conditioned M), floored by round-off
        step = max(abs(lo) * rel, span * 1e-14) * 4**k
        flo = to_dyadic(lo - step)
        if is_positive_definite(shifted(a, -flo)):
            break
    else:
        raise ArithmeticError("no lower eigenvalue bound found")
    for k in range(60):
        step = max(abs(hi) * rel, span * 1e-14) * 4**k
        fhi = to_dyadic(hi + step)
        if is_positive_definite(shifted(a, fhi, sign=-1)):
            break
    else:
        raise ArithmeticError("no upper eigenvalue bound found")
    return flo, fhi


def condition_bound(m: list[list[Fraction]]) -> float | None:
    """Rigorous upper bound (rounded up) of cond(M) for an exact PD matrix, else None."""
    lo, hi = eigen_bounds(m)
    if lo <= 0:
        return None
    return math.nextafter(to_float(hi / lo), math.inf)


def sqrt_up(x: Fraction) -> Fraction:
    """A rational >= sqrt(x) (x >= 0), checked exactly: a float proposal pushed up."""
    x = Fraction(x)
    if x <= 0:
        return Fraction(0)
    # integer square root of x 4^k, k chosen for ~64 significant bits: exact at any size
    k = max(0, (128 - (x.numerator.bit_length() - x.denominator.bit_length())) // 2)
    n = -((-x * 4**k).__floor__())  # ceil(x 4^k)
    r = math.isqrt(n)
    if r * r < n:
        r += 1
    return Fraction(r, 2**k)
