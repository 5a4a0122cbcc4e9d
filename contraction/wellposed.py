"""Is the vector field one that contraction theory speaks about, on the region?

Every proof here reads the Jacobian df/dx. That says nothing where f jumps in the state
(CasADi differentiates sign, floor, a branch of if_else to 0: ``-x + 3 sign(x)`` has
Jacobian -1 everywhere and is not contracting), and nothing where f is undefined
(``log(z)`` for z < 0 has a finite derivative 1/z). Both are refused before any proof.

Jumps in time only (a delayed start, a step window) are allowed: solutions stay
absolutely continuous in t and the displacement dynamics see J(x, t) at each t.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from contraction.as_written import lift
from contraction.branch_bound import prove_on_box
from contraction.fixed_metric import extended_box
from contraction.interval_graph import _OP_NAMES, DISCONTINUOUS, IntervalFunction, box_args
from contraction.periodic import periodicity_problem
from contraction.region import Box
from contraction.system import System

# of the operations that can jump (`interval_graph.DISCONTINUOUS`), those that jump in one
# input only; the others jump in any of theirs
_JUMPS_IN = {ca.OP_IF_ELSE_ZERO: (0,), ca.OP_COPYSIGN: (1,)}


def state_jump(system: System) -> str | None:
    """Name of an operation of f that may jump in the state, or None.

    Taint analysis over f's instructions: a value depends on the state if an input
    does; an operation from `interval_graph.DISCONTINUOUS` on such a value may make f
    discontinuous in x. (Conservative: ``x * sign(x)`` is continuous but refused.)
    """
    return jump(system.f, system, time_too=False)


def jump(expr: ca.SX, system: System, time_too: bool) -> str | None:
    """Name of an operation of `expr` that may jump in the state (and in time, with
    `time_too`), or None; see `state_jump`."""
    inputs = [system.x, system.t]
    p = getattr(system.as_written, "p", None)
    if p is not None and p.numel():
        inputs.append(p)
    try:
        fn = ca.Function("wp", inputs, [ca.SX(expr)])
    except RuntimeError:
        return "an undeclared symbol"
    tainted: dict[int, bool] = {}
    for k in range(fn.n_instructions()):
        op = fn.instruction_id(k)
        ins, outs = fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_INPUT:
            val = ins[0] == 0 or (time_too and ins[0] == 1)  # input 0 is x, 1 is t
        elif op == ca.OP_CONST:
            val = False
        elif op == ca.OP_OUTPUT:
            continue
        else:
            flags = [tainted.get(i, False) for i in ins]
            if op in DISCONTINUOUS and any(
                    flags[j] for j in _JUMPS_IN.get(op, range(len(flags))) if j < len(flags)):
                return _OP_NAMES.get(op, f"OP_{op}")[3:].lower()
            val = any(flags)
        tainted[outs[0]] = val
    return None


def field_problem(system: System, region: Box, t_range=None, budget: int = 256) -> str | None:
    """Why f is not a field the proofs apply to on the region, or None.

    Refuses a possible jump in the state; f not periodic in a periodic state
    (`contraction.periodic`); f not proven finite (interval
    enclosures with bisection, `budget` cells) on the region (and t_range); and
    a domain condition of the expressions as written (`AsWritten.domain`: a sqrt
    of a possibly negative value, a denominator that may vanish, ...) not proven
    on the region, also where CasADi has simplified the operation away.
    """
    op = state_jump(system)
    if op is not None:
        return (f"f may be discontinuous in the state (operation {op!r} on a state-dependent "
                "value): contraction needs a continuous vector field")
    if not system.is_autonomous and t_range is None:
        # definedness, finiteness and every rate proof need a bounded time range
        return ("the vector field depends on t: give t_range (region.time), over which "
                "time is an interval coordinate")
    why = periodicity_problem(system, region)
    if why is not None:
        return why
    inputs = [system.x] + ([system.t] if not system.is_autonomous else [])
    lifted = lift(system)
    ifun = IntervalFunction(lifted.f, inputs + [lifted.p])
    p_args = lifted.interval_args()
    lo, hi = extended_box(system, region, t_range)

    def finite(a, b):
        for row in ifun(box_args(a, b) + p_args):
            for lo_, hi_ in row:
                if not (lo_.is_finite() and hi_.is_finite()):
                    return False
        return True

    ok, _, cell = prove_on_box(finite, lo, hi, budget=budget)
    if not ok:
        where = np.round((np.asarray(cell[0]) + np.asarray(cell[1])) / 2, 6).tolist()
        return f"f is not proven finite on the region (near {where}): is it defined there?"
    for kind, expr, what in lifted.domain:
        why = _domain_problem(kind, expr, what, inputs + [lifted.p], p_args, lo, hi, budget)
        if why is not None:
            return why
    return None


def property_problem(system: System, prop: str) -> str | None:
    """Why `prop` is not one the proofs define for `system`, or None: transverse
    contraction needs an autonomous system with at least two states (with one, the
    only direction is along the flow, and nothing is transverse to it)."""
    if prop != "transverse_contraction":
        return None
    if system.n < 2:
        return "transverse contraction needs at least two states"
    if not system.is_autonomous:
        return "transverse contraction is defined here for autonomous systems only"
    return None


def metric_problem(system: System, region: Box, metric: ca.SX, prop: str,
                   t_range=None) -> str | None:
    """Why a state-dependent metric is not one the proofs apply to, or None.

    The conditions the verifier and the independent checker share: the shape; a
    time-varying system needs a time range; transverse contraction needs an
    autonomous system and a time-invariant metric; M must not jump (in the state or
    in time: the derivative of a jump is invisible to dM/dt, and a metric that
    drops along the flow and jumps back up "proves" any rate); M must be periodic in
    every periodic state.
    """
    n = system.n
    metric = ca.SX(metric)
    if metric.shape != (n, n):
        return f"metric has shape {metric.shape}, expected ({n}, {n})"
    why = property_problem(system, prop)
    if why is not None:
        return why
    if not system.is_autonomous and t_range is None:
        return "the vector field depends on t: give t_range (region.time in a spec)"
    if prop == "transverse_contraction" and not (
            system.is_autonomous and not ca.depends_on(metric, system.t)):
        return "transverse contraction needs an autonomous system and a time-invariant metric"
    if system.is_autonomous and ca.depends_on(metric, system.t):
        return "a time-dependent metric for an autonomous vector field is not supported"
    op = jump(metric, system, time_too=True)
    if op is not None:
        return (f"the metric may be discontinuous (operation {op!r} on a state- or "
                "time-dependent value): a metric must be continuous")
    return periodicity_problem(system, region, metric)


_DOMAIN_TEXT = {"nonneg": "a possibly negative value", "pos": "a possibly non-positive value",
                "nonzero": "a value that may be 0", "unit": "a value possibly outside [-1, 1]"}


def _domain_problem(kind, expr, what, inputs, p_args, lo, hi, budget) -> str | None:
    """None if `expr` satisfies `kind` on the whole box, else why not."""
    ifun = IntervalFunction(expr, inputs)

    def holds(a, b):
        e_lo, e_hi = ifun(box_args(a, b) + p_args)[0][0]
        if not (e_lo.is_finite() and e_hi.is_finite()):
            return False
        if kind == "nonneg":
            return bool(e_lo >= 0)
        if kind == "pos":
            return bool(e_lo > 0)
        if kind == "nonzero":
            return bool(e_lo > 0 or e_hi < 0)
        return bool(e_lo >= -1 and e_hi <= 1)

    ok, _, cell = prove_on_box(holds, lo, hi, budget=budget)
    if ok:
        return None
    where = np.round((np.asarray(cell[0]) + np.asarray(cell[1])) / 2, 6).tolist()
    return (f"the expressions as written are not proven defined on the region: {what} of "
            f"{_DOMAIN_TEXT[kind]} (near {where})")


__all__ = ["field_problem", "metric_problem", "property_problem", "state_jump"]
