"""Exact helpers for the SOS method: monomials, rational polynomials, PSD test.

Polynomials here are dicts ``{exponent tuple: Fraction}``; symmetric
polynomial matrices are dicts ``{(i, j): polynomial}`` with ``i <= j``.
Everything is exact; floats only enter through explicit rounding functions.
"""

from __future__ import annotations

import ast
import math
from decimal import Decimal, InvalidOperation
from fractions import Fraction
from itertools import combinations_with_replacement

import numpy as np
import sympy as sp


def monomials(n: int, degree: int) -> list[tuple[int, ...]]:
    """Exponent tuples of all monomials in `n` variables of total degree <= `degree`.

    Returns
    -------
    list of tuple of int, each of length n
        Graded order (degree 0 first); empty when ``degree < 0``.
    """
    out = []
    for d in range(degree + 1):
        for combo in combinations_with_replacement(range(n), d):
            e = [0] * n
            for i in combo:
                e[i] += 1
            out.append(tuple(e))
    return out


def add_exp(a: tuple[int, ...], b: tuple[int, ...]) -> tuple[int, ...]:
    return tuple(i + j for i, j in zip(a, b, strict=True))


def padd(p: dict, q: dict, scale: Fraction = Fraction(1)) -> dict:
    """p + scale * q (new dict, zero terms dropped)."""
    out = dict(p)
    for e, c in q.items():
        v = out.get(e, 0) + scale * c
        if v:
            out[e] = v
        else:
            out.pop(e, None)
    return out


def pmul(p: dict, q: dict) -> dict:
    """Product of two polynomials."""
    out: dict = {}
    for e1, c1 in p.items():
        for e2, c2 in q.items():
            e = add_exp(e1, e2)
            out[e] = out.get(e, 0) + c1 * c2
    return {e: c for e, c in out.items() if c}


def pdiff(p: dict, k: int) -> dict:
    """Partial derivative with respect to variable `k`."""
    out = {}
    for e, c in p.items():
        if e[k]:
            e2 = list(e)
            e2[k] -= 1
            out[tuple(e2)] = c * e[k]
    return out


def poly_from_sympy(p: sp.Poly) -> dict:
    """Exact dict form of a sympy Poly over QQ."""
    return {e: Fraction(int(c.numerator), int(c.denominator))
            for e, c in p.as_dict(native=True).items() if c}


def degree(p: dict) -> int:
    """Total degree (-1 for the zero polynomial)."""
    return max((sum(e) for e in p), default=-1)


def box_constraints(lower, upper) -> list[dict]:
    """g_i(x) = (x_i - lo_i)(hi_i - x_i) >= 0 describing a box, exact rationals.

    Parameters
    ----------
    lower, upper : sequence of float, length n
        Box bounds; each float is read as its exact binary value, so the
        proven region contains exactly the floats the user gave.
    """
    n = len(lower)
    gs = []
    for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
        lo, hi = Fraction(lo), Fraction(hi)
        e0 = (0,) * n
        e1 = tuple(1 if k == i else 0 for k in range(n))
        e2 = tuple(2 if k == i else 0 for k in range(n))
        # (x - lo)(hi - x) = -x^2 + (lo + hi) x - lo hi
        g = {e2: Fraction(-1), e1: lo + hi, e0: -lo * hi}
        gs.append({e: c for e, c in g.items() if c})
    return gs


def round_rational(v: float, grid: Fraction) -> Fraction:
    """Nearest multiple of `grid` to the float `v` (exact result)."""
    return Fraction(round(Fraction(v) / grid)) * grid


def grid_for(values, digits: int) -> Fraction:
    """A power-of-ten grid giving `digits` significant digits of max |values|."""
    m = float(np.max(np.abs(values))) if np.size(values) else 0.0
    if m == 0.0 or not math.isfinite(m):
        return Fraction(1, 10**digits)
    return Fraction(10) ** (math.floor(math.log10(m)) - digits)


def is_psd_exact(a: list[list[Fraction]]) -> tuple[bool, int | None]:
    """Exact PSD test of a symmetric rational matrix by LDL^T without pivoting.

    A symmetric matrix is PSD iff symmetric Gaussian elimination meets only
    nonnegative pivots and every zero pivot has a zero remaining row.

    Parameters
    ----------
    a : list of list of Fraction, shape (N, N)

    Returns
    -------
    ok : bool
    index : int or None
        The elimination step that failed (None when PSD).
    """
    n = len(a)
    m = [list(r) for r in a]
    for i in range(n):
        for j in range(i):
            if m[i][j] != m[j][i]:
                return False, i
    for k in range(n):
        d = m[k][k]
        if d < 0:
            return False, k
        if d == 0:
            if any(m[k][j] != 0 for j in range(k + 1, n)):
                return False, k
            continue
        row = m[k]
        for i in range(k + 1, n):
            r = row[i] / d
            if r == 0:
                continue
            mi = m[i]
            for j in range(i, n):  # only the upper triangle is ever read
                if row[j]:
                    mi[j] -= r * row[j]
    return True, None


def fraction_str(q: Fraction) -> str:
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


# ---------------------------------------------------------------------------
# A whitelist parser for polynomial strings (no eval): numbers, state names,
# + - * / (by constants only) and ** with nonnegative integer exponents.


def parse_polynomial(text: str, names) -> dict:
    """Parse a polynomial expression string into the exact dict form.

    Parameters
    ----------
    text : str
        E.g. ``"3*x1**2/2 - x2/7 + 1"``; decimal literals are read exactly
        (``0.1 -> 1/10``).
    names : sequence of str, length n
        Variable names, in exponent-tuple order.

    Raises
    ------
    ValueError
        For anything that is not a polynomial with rational coefficients.
    """
    names = list(names)
    n = len(names)
    try:
        tree = ast.parse(str(text), mode="eval")
    except SyntaxError as err:
        raise ValueError(f"cannot parse polynomial {text!r}: {err.msg}") from None

    def const(c):
        return {(0,) * n: Fraction(c)} if c else {}

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            v = node.value
            if isinstance(v, float):  # the digits as written, not the float they round to
                seg = ast.get_source_segment(str(text), node)
                try:
                    return const(Fraction(Decimal(seg.replace("_", ""))))
                except (InvalidOperation, AttributeError, ValueError):
                    return const(Fraction(str(v)))
            return const(v)
        if isinstance(node, ast.Name):
            if node.id not in names:
                raise ValueError(f"unknown name {node.id!r} in {text!r}")
            k = names.index(node.id)
            return {tuple(1 if i == k else 0 for i in range(n)): Fraction(1)}
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            p = walk(node.operand)
            return {e: -c for e, c in p.items()} if isinstance(node.op, ast.USub) else p
        if isinstance(node, ast.BinOp):
            a = walk(node.left)
            b = walk(node.right)
            if isinstance(node.op, ast.Add):
                return padd(a, b)
            if isinstance(node.op, ast.Sub):
                return padd(a, b, Fraction(-1))
            if isinstance(node.op, ast.Mult):
                return pmul(a, b)
            if isinstance(node.op, ast.Div):
                if degree(b) != 0:
                    raise ValueError(f"division by a non-constant in {text!r}")
                c = b[(0,) * n]
                return {e: v / c for e, v in a.items()}
            if isinstance(node.op, ast.Pow):
                if degree(b) > 0 or (b and b[(0,) * n].denominator != 1):
                    raise ValueError(f"non-integer exponent in {text!r}")
                k = int(b.get((0,) * n, 0))
                if k < 0 or k > 64:
                    raise ValueError(f"exponent {k} out of range in {text!r}")
                out = const(1)
                for _ in range(k):
                    out = pmul(out, a)
                return out
        raise ValueError(f"not a polynomial expression: {text!r}")

    return walk(tree)


def parse_rational(text: str, names) -> tuple[dict, dict]:
    """Parse a rational function string into (numerator, denominator) dicts.

    Same whitelist as `parse_polynomial`, but division by polynomials is
    allowed. The result is not reduced.
    """
    names = list(names)
    n = len(names)
    one = {(0,) * n: Fraction(1)}
    try:
        tree = ast.parse(str(text), mode="eval")
    except SyntaxError as err:
        raise ValueError(f"cannot parse {text!r}: {err.msg}") from None

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add | ast.Sub | ast.Mult
                                                      | ast.Div):
            (a, b), (c, d) = walk(node.left), walk(node.right)
            if isinstance(node.op, ast.Mult):
                return pmul(a, c), pmul(b, d)
            if isinstance(node.op, ast.Div):
                if not c:
                    raise ValueError(f"division by zero in {text!r}")
                return pmul(a, d), pmul(b, c)
            sign = Fraction(1) if isinstance(node.op, ast.Add) else Fraction(-1)
            return padd(pmul(a, d), pmul(c, b), sign), pmul(b, d)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            a, b = walk(node.operand)
            return ({e: -v for e, v in a.items()} if isinstance(node.op, ast.USub) else a), b
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            a, b = walk(node.left)
            k = parse_polynomial(ast.unparse(node.right), names)
            if degree(k) > 0 or (k and k[(0,) * n].denominator != 1):
                raise ValueError(f"non-integer exponent in {text!r}")
            e = int(k.get((0,) * n, 0))
            if not 0 <= e <= 64:
                raise ValueError(f"exponent {e} out of range in {text!r}")
            num, den = one, one
            for _ in range(e):
                num, den = pmul(num, a), pmul(den, b)
            return num, den
        return parse_polynomial(ast.unparse(node), names), one

    return walk(tree)


def poly_to_str(p: dict, names) -> str:
    """Readable exact string of a dict polynomial (sympy's printer)."""
    syms = [sp.Symbol(nm, real=True) for nm in names]
    expr = sp.Add(*[sp.Rational(c.numerator, c.denominator)
                    * sp.Mul(*[s**k for s, k in zip(syms, e, strict=True)])
                    for e, c in p.items()])
    return str(expr)
