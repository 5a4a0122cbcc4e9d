"""Rigorous interval enclosures of CasADi SX expressions over boxes.

The SX graph is compiled once into a list of Python closures (one per CasADi
instruction, `contraction.intervals` gives each operation); evaluating it on a box runs
that list with interval operands. Also the mean-value form used by the rate proofs, and
the graph predicates (jumps, kinks) of the well-posedness checks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np
from flint import arb

from contraction.intervals import (
    BINARY,
    UNARY,
    ZERO,
    Interval,
    _is_undef,
    iadd,
    imul,
    interval,
    isq,
    isub,
    iweight,
    point,
)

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
