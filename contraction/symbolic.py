"""Exact symbolic views of CasADi graphs: SX -> sympy (and back).

Sum-of-squares proofs need the vector field as a polynomial with *exact*
rational coefficients. A system's constants are read as `contraction.as_written`
says: for a system parsed from a spec, the number its text wrote (``0.1`` is
1/10, ``pi`` is pi); for a graph built in Python, the float itself, which is an
exact binary rational (``Fraction(0.1)``, not 1/10: a float does not say which
decimal it was meant to be, and every other proof reads it so too).

The graph is walked instruction by instruction (``Function.instruction_*``),
never by printing and re-parsing, so nothing is lost or guessed.
"""

from __future__ import annotations

from fractions import Fraction

import casadi as ca
import sympy as sp


def float_to_rational(c: float) -> sp.Rational:
    """The exact binary value of a float constant.

    Parameters
    ----------
    c : float
        A finite float.

    Returns
    -------
    sympy.Rational
        ``p/q`` equal to `c` exactly.
    """
    c = float(c)
    if c != c or c in (float("inf"), float("-inf")):
        raise ValueError(f"non-finite constant {c!r} has no rational value")
    q = Fraction(c)
    return sp.Rational(q.numerator, q.denominator)


def state_symbols(names) -> list[sp.Symbol]:
    """Real sympy symbols named after the states."""
    return [sp.Symbol(str(nm), real=True) for nm in names]


def _int_exponent(e):
    """The sympy Integer for an integral exponent, else the exponent itself."""
    if isinstance(e, sp.Rational) and e.q == 1:
        return sp.Integer(e.p)
    return e


_UNARY = {
    ca.OP_NEG: lambda a: -a,
    ca.OP_SQ: lambda a: a**2,
    ca.OP_TWICE: lambda a: 2 * a,
    ca.OP_INV: lambda a: 1 / a,
    ca.OP_EXP: sp.exp,
    ca.OP_LOG: sp.log,
    ca.OP_SIN: sp.sin,
    ca.OP_COS: sp.cos,
    ca.OP_TAN: sp.tan,
    ca.OP_SQRT: sp.sqrt,
    ca.OP_TANH: sp.tanh,
    ca.OP_SINH: sp.sinh,
    ca.OP_COSH: sp.cosh,
    ca.OP_ASIN: sp.asin,
    ca.OP_ACOS: sp.acos,
    ca.OP_ATAN: sp.atan,
    ca.OP_FABS: sp.Abs,
    ca.OP_SIGN: sp.sign,
    ca.OP_ASSIGN: lambda a: a,
}

_BINARY = {
    ca.OP_ADD: lambda a, b: a + b,
    ca.OP_SUB: lambda a, b: a - b,
    ca.OP_MUL: lambda a, b: a * b,
    ca.OP_DIV: lambda a, b: a / b,
    ca.OP_POW: lambda a, b: a ** _int_exponent(b),
    ca.OP_CONSTPOW: lambda a, b: a ** _int_exponent(b),
    ca.OP_ATAN2: sp.atan2,
    ca.OP_FMIN: sp.Min,
    ca.OP_FMAX: sp.Max,
    ca.OP_HYPOT: lambda a, b: sp.sqrt(a**2 + b**2),
}


def sx_to_sympy(expr: ca.SX, x: ca.SX, names: list[str] | None = None,
                t: ca.SX | None = None, constants=None) -> sp.Matrix:
    """Convert a CasADi SX expression into an exact sympy matrix.

    Parameters
    ----------
    expr : casadi.SX, shape (r, c)
        Expression in the symbols of `x` (and `t`).
    x : casadi.SX, shape (n, 1)
        Purely symbolic state vector.
    names : list of str, length n, optional
        Symbol names for the states (default ``x0, x1, ...``).
    t : casadi.SX, shape (1, 1), optional
        Time symbol, converted to the sympy symbol ``t`` (``t_time`` when a
        state is called ``t``).
    constants : (casadi.SX of shape (k, 1), sequence of k SymPy numbers), optional
        Constant symbols in `expr` and their exact values.

    Returns
    -------
    sympy.Matrix, shape (r, c)
        Entries are sympy expressions; float constants become rationals
        (see the module docstring), integral exponents become integers.

    Raises
    ------
    ValueError
        On an operation without an exact sympy counterpart or a free symbol
        that is neither a state nor time.
    """
    expr = ca.SX(expr)
    n = x.numel()
    names = list(names) if names is not None else [f"x{i}" for i in range(n)]
    if len(names) != n:
        raise ValueError(f"{len(names)} names for {n} states")
    inputs_sx = [x] + ([t] if t is not None else [])
    tname = "t" if "t" not in names else "t_time"  # never alias a state called t
    inputs_sym = [state_symbols(names)] + ([[sp.Symbol(tname, real=True)]] if t is not None else [])
    if constants is not None:
        inputs_sx.append(constants[0])
        inputs_sym.append(list(constants[1]))
    try:
        fn = ca.Function("sx_to_sympy", inputs_sx, [expr])
    except RuntimeError as err:
        raise ValueError(f"expression depends on symbols other than x and t: {err}") from None

    work: dict[int, sp.Expr] = {}
    out = sp.zeros(*expr.shape)
    rows, cols = fn.sparsity_out(0).get_triplet()
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins = fn.instruction_input(k)
        outs = fn.instruction_output(k)
        if op == ca.OP_INPUT:
            work[outs[0]] = inputs_sym[ins[0]][ins[1]]
        elif op == ca.OP_OUTPUT:
            out[rows[outs[1]], cols[outs[1]]] = work[ins[0]]
        elif op == ca.OP_CONST:
            work[outs[0]] = float_to_rational(fn.instruction_constant(k))
        elif op in _UNARY:
            work[outs[0]] = _UNARY[op](work[ins[0]])
        elif op in _BINARY:
            work[outs[0]] = _BINARY[op](work[ins[0]], work[ins[1]])
        else:
            raise ValueError(f"CasADi operation code {op} has no exact sympy conversion")
    return out


def system_to_sympy(system) -> tuple[list[sp.Symbol], sp.Matrix]:
    """The vector field of a `contraction.System` as sympy.

    Returns
    -------
    symbols : list of sympy.Symbol, length n
    f : sympy.Matrix, shape (n, 1)
        May contain the symbol ``t`` for a non-autonomous system.
    """
    from contraction.as_written import lift

    syms = state_symbols(system.names)
    lifted = lift(system)
    values = [s if s is not None else float_to_rational(v)
              for s, v in zip(lifted.symbolic, lifted.value, strict=True)]
    f = sx_to_sympy(lifted.f, system.x, list(system.names), system.t,
                    constants=(lifted.p, values))
    return syms, f


def is_polynomial(system) -> bool:
    """Whether f(x) is a time-independent polynomial with rational coefficients."""
    try:
        polynomial_vector_field(system)
    except ValueError:
        return False
    return True


def polynomial_vector_field(system) -> tuple[list[sp.Symbol], list[sp.Poly]]:
    """The vector field as exact polynomials over QQ.

    Parameters
    ----------
    system : contraction.System
        Autonomous system whose f is polynomial in the states.

    Returns
    -------
    symbols : list of sympy.Symbol, length n
    polys : list of sympy.Poly, length n
        ``polys[i]`` is f_i in `symbols`, domain QQ.

    Raises
    ------
    ValueError
        When f depends on time or is not a polynomial in the states.
    """
    if not system.is_autonomous:
        raise ValueError("f depends on time")
    syms, f = system_to_sympy(system)
    polys = []
    for i, fi in enumerate(f):
        fi = sp.expand(fi)
        if not fi.is_polynomial(*syms):
            raise ValueError(f"f[{i}] = {fi} is not a polynomial in the states")
        try:
            p = sp.Poly(fi, *syms, domain="QQ")
        except (sp.PolynomialError, sp.CoercionFailed) as err:
            raise ValueError(f"f[{i}] has no exact rational coefficients: {err}") from None
        polys.append(p)
    return syms, polys


_SX_FUNCS = {
    sp.exp: ca.exp, sp.log: ca.log, sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan,
    sp.tanh: ca.tanh, sp.sinh: ca.sinh, sp.cosh: ca.cosh, sp.asin: ca.asin,
    sp.acos: ca.acos, sp.atan: ca.atan, sp.Abs: ca.fabs, sp.sign: ca.sign,
}


def sympy_to_sx(expr, symbols, x: ca.SX) -> ca.SX:
    """Convert a sympy expression (or matrix) in `symbols` to CasADi SX in `x`.

    Parameters
    ----------
    expr : sympy.Expr or sympy.Matrix, shape (r, c)
    symbols : sequence of sympy.Symbol, length n
        ``symbols[i]`` becomes ``x[i]``.
    x : casadi.SX, shape (n, 1)

    Returns
    -------
    casadi.SX, shape (1, 1) or (r, c)
        Rational constants become the nearest floats.
    """
    table = {s: x[i] for i, s in enumerate(symbols)}

    def conv(e):
        if e in table:
            return table[e]
        if e.is_Number:
            return ca.SX(float(e))
        if e.is_Symbol:
            raise ValueError(f"unknown symbol {e} (expected one of {list(symbols)})")
        if e.is_Add:
            parts = [conv(a) for a in e.args]
            return sum(parts[1:], parts[0])
        if e.is_Mul:
            acc = conv(e.args[0])
            for a in e.args[1:]:
                acc = acc * conv(a)
            return acc
        if e.is_Pow:
            base, ex = e.args
            if ex.is_Integer:
                return ca.constpow(conv(base), int(ex)) if int(ex) >= 0 else 1 / ca.constpow(
                    conv(base), -int(ex))
            if ex == sp.Rational(1, 2):
                return ca.sqrt(conv(base))
            return ca.power(conv(base), conv(ex))
        if isinstance(e, sp.Min):
            parts = [conv(a) for a in e.args]
            acc = parts[0]
            for p in parts[1:]:
                acc = ca.fmin(acc, p)
            return acc
        if isinstance(e, sp.Max):
            parts = [conv(a) for a in e.args]
            acc = parts[0]
            for p in parts[1:]:
                acc = ca.fmax(acc, p)
            return acc
        if isinstance(e, sp.atan2):
            return ca.atan2(conv(e.args[0]), conv(e.args[1]))
        if e.func in _SX_FUNCS:
            return _SX_FUNCS[e.func](conv(e.args[0]))
        raise ValueError(f"no CasADi counterpart for {e.func}")

    if isinstance(expr, sp.MatrixBase):
        r, c = expr.shape
        out = ca.SX.zeros(r, c)
        for i in range(r):
            for j in range(c):
                out[i, j] = conv(sp.sympify(expr[i, j]))
        return out
    return conv(sp.sympify(expr))
