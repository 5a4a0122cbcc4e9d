"""Rigorous interval enclosures of CasADi SX expressions over boxes.

The SX graph is compiled once into a list of Python closures (one per CasADi
instruction); evaluating it on a box runs that list with interval operands.

An interval is a pair ``(lo, hi)`` of *exact* `flint.arb` points. Every
operation computes its endpoints with arb ball arithmetic and keeps only the
ball's lower/upper bound, so each result encloses the exact real result of
the operation on every point of its operands (inclusion monotonicity). The
trusted arithmetic is arb's; floats only enter as exact inputs.

An endpoint that is ``nan`` means "no finite enclosure" (division by an
interval containing 0, log of a non-positive number, a pole of tan...). It
propagates through every later operation except a branch that is certainly
not taken (``if_else_zero`` with a condition that is certainly 0), matching
CasADi's own semantics. `enclose` reports such entries as ``(-inf, inf)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np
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
_OP_NAMES = {getattr(ca, k): k for k in dir(ca) if k.startswith("OP_")}


# ---------------------------------------------------------------------------
# compiled evaluation


class IntervalFunction:
    """An SX function compiled for interval evaluation.

    Parameters
    ----------
    exprs : casadi.SX
        The expression (any shape (p, q)).
    inputs : list of casadi.SX
        Purely symbolic inputs; each is flattened (column-major) into the
        interval argument list in order.

    Raises
    ------
    NotImplementedError
        If the graph uses an operation without an interval rule.
    """

    def __init__(self, exprs: ca.SX, inputs: Sequence[ca.SX]):
        exprs = ca.SX(exprs)
        self.shape = exprs.shape
        fn = ca.Function("enclose", list(inputs), [exprs], {"cse": True})
        self.n_in = [v.numel() for v in inputs]
        offsets = np.concatenate([[0], np.cumsum(self.n_in)]).astype(int)
        sp = fn.sparsity_out(0)
        rows, cols = sp.get_triplet()
        self._out_pos = list(zip(rows, cols, strict=True))
        self.n_work = fn.sz_w()
        prog = []
        # CasADi differentiates fmin/fmax into w = c1 / (c1 + c2) with c1, c2 the two
        # comparisons of the same operands; they cannot both be false, so c1 + c2 lies
        # in [1, 2], which a plain enclosure cannot know (it divides by [0, 2]).
        # Slots are reused, so contents are tracked by value ids.
        vid, tag, fresh = {}, {}, iter(range(1, 1 << 62))
        for k in range(fn.n_instructions()):
            op = fn.instruction_id(k)
            ins, outs = fn.instruction_input(k), fn.instruction_output(k)
            cur = [vid.get(i) for i in ins] if op not in (ca.OP_CONST, ca.OP_INPUT) else []
            new_tag, weight = None, False
            if op in (ca.OP_LE, ca.OP_LT):
                new_tag = ("cmp", op == ca.OP_LE, cur[0], cur[1])
            elif op == ca.OP_ADD:
                p, q = tag.get(cur[0]), tag.get(cur[1])
                # (a <= b) + (b <= a) >= 1; with one strict comparison still exactly 1;
                # (a < b) + (b < a) can be 0 and is not matched
                if p and q and p[0] == q[0] == "cmp" and (p[1] or q[1]) \
                        and (p[2], p[3]) == (q[3], q[2]) and None not in p[2:]:
                    new_tag = ("cmpsum", cur[0], cur[1])
            elif op == ca.OP_DIV:
                d = tag.get(cur[1])
                weight = bool(d and d[0] == "cmpsum" and cur[0] in d[1:])
            if op != ca.OP_OUTPUT:
                v = next(fresh)
                vid[outs[0]] = v
                if new_tag is not None:
                    tag[v] = new_tag
            if weight:
                prog.append(("b", outs[0], iweight, ins[0], ins[1]))
            elif op == ca.OP_CONST:
                prog.append(("c", outs[0], point(fn.instruction_constant(k))))
            elif op == ca.OP_INPUT:
                prog.append(("i", outs[0], int(offsets[ins[0]] + ins[1])))
            elif op == ca.OP_OUTPUT:
                prog.append(("o", outs[1], ins[0]))
            elif op in UNARY:
                prog.append(("u", outs[0], UNARY[op], ins[0]))
            elif op in BINARY:
                prog.append(("b", outs[0], BINARY[op], ins[0], ins[1]))
            else:
                raise NotImplementedError(
                    f"no interval rule for CasADi operation {_OP_NAMES.get(op, op)}")
        self._prog = prog
        self.n_instructions = len(prog)
        self._run = self._codegen(prog)

    @staticmethod
    def _codegen(prog):
        """Straight-line Python for the instruction list (no per-instruction dispatch).

        The source is built only from integer indices and references into the
        tables `fns` / `consts`; no user text is ever executed.
        """
        fns, consts, names, lines = [], [], {}, ["def run(A, O):"]
        for ins in prog:
            kind = ins[0]
            if kind in ("u", "b"):
                fn = ins[2]
                if id(fn) not in names:
                    names[id(fn)] = f"F{len(fns)}"
                    fns.append(fn)
                f = names[id(fn)]
                argl = f"w{ins[3]}" if kind == "u" else f"w{ins[3]}, w{ins[4]}"
                lines.append(f"    w{ins[1]} = {f}({argl})")
            elif kind == "c":
                lines.append(f"    w{ins[1]} = C{len(consts)}")
                consts.append(ins[2])
            elif kind == "i":
                lines.append(f"    w{ins[1]} = A[{int(ins[2])}]")
            else:
                lines.append(f"    O[{int(ins[1])}] = w{ins[2]}")
        lines.append("    return O")
        env = {f"F{k}": fn for k, fn in enumerate(fns)}
        env.update({f"C{k}": c for k, c in enumerate(consts)})
        exec(compile("\n".join(lines), "<interval graph>", "exec"), env)  # noqa: S102
        return env["run"]

    def __call__(self, args: Sequence[Interval]) -> list[list[Interval]]:
        """Enclosure over the box ``args`` (one interval per flattened input).

        Returns
        -------
        list of list of Interval, shape `self.shape`
        """
        out = self._run(args, [None] * len(self._out_pos))
        res = [[(ZERO, ZERO)] * self.shape[1] for _ in range(self.shape[0])]
        for (r, c), v in zip(self._out_pos, out, strict=True):
            res[r][c] = v
        return res


def box_args(lower, upper) -> list[Interval]:
    """Interval arguments of a box; lower, upper of shape (n,)."""
    return [interval(lo, hi) for lo, hi in zip(np.ravel(lower), np.ravel(upper), strict=True)]


def to_float_bounds(iv: list[list[Interval]]) -> tuple[np.ndarray, np.ndarray]:
    """Outward-rounded float bounds of an interval matrix, shapes (p, q)."""
    p, q = len(iv), len(iv[0]) if iv else 0
    lo, hi = np.empty((p, q)), np.empty((p, q))
    for i in range(p):
        for j in range(q):
            a, b = iv[i][j]
            if _is_undef((a, b)):
                lo[i, j], hi[i, j] = -np.inf, np.inf
            else:
                lo[i, j] = math.nextafter(float(a), -math.inf)
                hi[i, j] = math.nextafter(float(b), math.inf)
                # float() rounds to nearest; the nudge makes both bounds outward
    return lo, hi


def enclose(expr: ca.SX, x: ca.SX, lower, upper, t: ca.SX | None = None,
            t_range: tuple[float, float] | None = None,
            mean_value: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous bounds of `expr` over the box ``lower <= x <= upper``.

    Parameters
    ----------
    expr : casadi.SX, shape (p, q)
    x : casadi.SX, shape (n, 1)
        Symbolic variables of the box.
    lower, upper : array_like, shape (n,)
    t : casadi.SX, optional
        Time symbol; if `expr` depends on it, `t_range` must be given.
    t_range : (float, float), optional
    mean_value : bool
        Intersect with the mean-value (and, when cheap, Taylor) form; used only
        where valid (no jumps in the graph). Never wider than the natural form.

    Returns
    -------
    lo, hi : ndarray, shape (p, q)
        ``lo <= expr(x, t) <= hi`` for every x in the box (and t in `t_range`).
        Entries without a finite enclosure are ``-inf, inf``.
    """
    expr = ca.SX(expr)
    known = {str(v) for v in ca.symvar(x)} | ({str(v) for v in ca.symvar(t)} if t is not None
                                              else set())
    free = {str(v) for v in ca.symvar(expr)} - known
    if free:
        raise ValueError(f"expr depends on symbols outside x (and t): {sorted(free)}")
    inputs, args = [x], box_args(lower, upper)
    mid = 0.5 * (np.ravel(lower).astype(float) + np.ravel(upper).astype(float))
    centre = box_args(mid, mid)
    if t is not None and ca.depends_on(expr, t):
        if t_range is None:
            raise ValueError("expr depends on t: give t_range")
        inputs.append(t)
        args.append(interval(*t_range))
        tc = 0.5 * (t_range[0] + t_range[1])
        centre.append(interval(tc, tc))
    if not mean_value:
        return to_float_bounds(IntervalFunction(expr, inputs)(args))
    return to_float_bounds(MeanValueFunction(expr, inputs)(args, centre))


DISCONTINUOUS = {ca.OP_FLOOR, ca.OP_CEIL, ca.OP_SIGN, ca.OP_LT, ca.OP_LE, ca.OP_EQ,
                 ca.OP_NE, ca.OP_NOT, ca.OP_AND, ca.OP_OR, ca.OP_IF_ELSE_ZERO,
                 ca.OP_COPYSIGN, ca.OP_ATAN2}


def is_lipschitz_graph(expr: ca.SX, inputs: Sequence[ca.SX]) -> bool:
    """True if the graph has no discontinuous operation (jumps break mean-value forms)."""
    fn = ca.Function("chk", list(inputs), [ca.SX(expr)])
    return all(fn.instruction_id(k) not in DISCONTINUOUS for k in range(fn.n_instructions()))


KINKS = {ca.OP_FABS, ca.OP_FMIN, ca.OP_FMAX}


def is_smooth_graph(expr: ca.SX, inputs: Sequence[ca.SX]) -> bool:
    """True if the graph has neither jumps nor kinks (Taylor forms need C^2)."""
    fn = ca.Function("chk", list(inputs), [ca.SX(expr)])
    bad = DISCONTINUOUS | KINKS
    return all(fn.instruction_id(k) not in bad for k in range(fn.n_instructions()))


class MeanValueFunction:
    """Natural enclosure intersected with the mean-value form.

    For a locally Lipschitz g (no jumps in the graph; kinks such as fabs/fmax
    are covered by Lebourg's mean-value theorem with the interval hull of the
    Clarke gradient, which CasADi's derivative graph encloses),
    ``g(x) in g(c) + sum_k dg/dz_k(cell) (z_k - c_k)`` for x in the cell. The
    width of this form shrinks quadratically with the cell size.

    For a smooth graph (no kinks either) with few variables and outputs, the
    second-order Taylor form ``g(c) + grad g(c) dz + dz^T H(cell) dz / 2``
    (Taylor's theorem with the Lagrange remainder, H the Hessian enclosed over
    the cell) is intersected as well; its first-order term is evaluated at the
    centre only, so it is much tighter for polynomial-like graphs.

    Parameters
    ----------
    expr : casadi.SX, shape (p, q)
    box_inputs : list of casadi.SX
        Inputs that vary over the cell (differentiated).
    fixed_inputs : list of casadi.SX
        Inputs evaluated at point intervals (constant metric entries).
    second_order : bool or None
        Use the Taylor form; default: when smooth, <= 3 variables, <= 16 entries
        and a Hessian graph of at most `max_hessian_instructions` instructions.
    """

    def __init__(self, expr: ca.SX, box_inputs, fixed_inputs=(), second_order=None,
                 max_hessian_instructions: int = 3000):
        expr = ca.SX(expr)
        self.shape = expr.shape
        self.row_weights = None  # per column-major entry, for the splitting hint
        z = ca.vertcat(*box_inputs)
        self.nz = z.numel()
        vec = ca.vec(expr)
        inputs = list(box_inputs) + list(fixed_inputs)
        self.natural = IntervalFunction(expr, inputs)
        self.use_mv = is_lipschitz_graph(expr, inputs) and ca.depends_on(vec, z)
        if self.use_mv:
            self.grad = IntervalFunction(ca.jacobian(vec, z), inputs)
        self.n_instructions = self.natural.n_instructions + (
            self.grad.n_instructions if self.use_mv else 0)
        if second_order is None:
            second_order = self.nz <= 3 and vec.numel() <= 16
        self.use_taylor = bool(self.use_mv and second_order and is_smooth_graph(expr, inputs))
        if self.use_taylor:
            hess = [ca.vec(ca.hessian(vec[r], z)[0]) for r in range(vec.numel())]
            self.hess = IntervalFunction(ca.horzcat(*hess), inputs)  # (nz*nz, P)
            if self.hess.n_instructions > max_hessian_instructions:
                self.use_taylor = False  # too costly per cell: first-order form only
            else:
                self.n_instructions += self.hess.n_instructions

    def _taylor(self, row, at_c, g_c, h, dz):
        """Second-order form of entry `row` (column-major)."""
        t = at_c
        for k in range(self.nz):
            t = iadd(t, imul(g_c[row][k], dz[k]))
        half = (arb(0.5), arb(0.5))
        for k in range(self.nz):
            t = iadd(t, imul(half, imul(h[k + self.nz * k][row], isq(dz[k]))))
            for m in range(k + 1, self.nz):
                t = iadd(t, imul(h[k + self.nz * m][row], imul(dz[k], dz[m])))
        return t

    def __call__(self, args, centre_args):
        """args: cell intervals; centre_args: the same with the box part at a point."""
        nat = self.natural(args)
        self.spread = None
        if not self.use_mv:
            return nat
        g = self.grad(args)
        self.spread = _spread(g, [isub(args[k], centre_args[k]) for k in range(self.nz)],
                              self.row_weights)
        at_c = self.natural(centre_args)
        dz = [isub(args[k], centre_args[k]) for k in range(self.nz)]
        if self.use_taylor:
            g_c, h = self.grad(centre_args), self.hess(args)
        p, q = self.shape
        out = [[None] * q for _ in range(p)]
        for j in range(q):
            for i in range(p):
                e = nat[i][j]
                if _is_undef(e):
                    out[i][j] = e
                    continue
                row = i + p * j  # column-major index of the entry
                mv = at_c[i][j]
                for k in range(self.nz):
                    mv = iadd(mv, imul(g[row][k], dz[k]))
                if not _is_undef(mv):
                    e = _intersect(e, mv)
                if self.use_taylor:
                    tay = self._taylor(row, at_c[i][j], g_c, h, dz)
                    if not _is_undef(tay):
                        e = _intersect(e, tay)
                out[i][j] = e
        return out


def _spread(g, dz, weights=None) -> list[float]:
    """How much of the mean-value width each cell coordinate causes, shape (nz,):
    ``sum_rows weight_row |dg/dz_k| |dz_k|`` in floats (a splitting hint, not a bound).
    `weights` put the entries on one scale (default 1)."""
    out = [0.0] * len(dz)
    for k, d in enumerate(dz):
        w = max(abs(float(d[0])), abs(float(d[1])))
        if w == 0.0:
            continue
        tot = 0.0
        for r, row in enumerate(g):
            lo, hi = float(row[k][0]), float(row[k][1])
            tot += max(abs(lo), abs(hi)) * (1.0 if weights is None else weights[r])
        out[k] = tot * w if math.isfinite(tot) else math.inf
    return out


def _intersect(a: Interval, b: Interval) -> Interval:
    """Intersection of two enclosures of the same value (both contain it)."""
    return (a[0] if a[0] > b[0] else b[0], a[1] if a[1] < b[1] else b[1])
