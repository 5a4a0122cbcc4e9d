"""Forward invariance of a box and absence of equilibria, proven with intervals."""

from __future__ import annotations

import numpy as np

from contraction.as_written import lift
from contraction.branch_bound import prove_on_box
from contraction.interval_graph import IntervalFunction, box_args
from contraction.region import Box
from contraction.system import System


def _f_enclosure(system: System, t_range):
    """Interval f over a box (a list of box intervals), its constants as written."""
    ins = [system.x] + ([system.t] if not system.is_autonomous else [])
    if not system.is_autonomous and t_range is None:
        raise ValueError("time-varying system needs t_range")
    lifted = lift(system)
    fun, p_args = IntervalFunction(lifted.f, ins + [lifted.p]), lifted.interval_args()
    return lambda box: fun(box + p_args)


def _extend(lo, hi, system: System, t_range):
    if system.is_autonomous:
        return np.asarray(lo, float), np.asarray(hi, float)
    return np.r_[lo, t_range[0]], np.r_[hi, t_range[1]]


def prove_forward_invariant(system: System, box: Box, *, t_range=None,
                            budget: int = 512) -> tuple[bool, str]:
    """Prove that no trajectory leaves `box` (Nagumo's condition on every face).

    On the face ``x_i = lower_i`` the enclosure of f_i must be >= 0, on
    ``x_i = upper_i`` <= 0 (inward or along). Periodic coordinates have
    identified faces and are skipped. f is assumed locally Lipschitz
    (CasADi graphs of smooth functions), as Nagumo's theorem requires.

    Returns
    -------
    (ok, detail) : (bool, str)
    """
    fun = _f_enclosure(system, t_range)
    fnum = system.function()
    lo0, hi0 = np.asarray(box.lower, float), np.asarray(box.upper, float)
    used = 0
    for i in range(system.n):
        if i in box.periodic:
            continue
        for side, val in (("lower", lo0[i]), ("upper", hi0[i])):
            lo, hi = lo0.copy(), hi0.copy()
            lo[i] = hi[i] = val

            def inward(a, b, i=i, side=side):
                fi = fun(box_args(a, b))[i][0]
                if fi[0].is_nan() or fi[1].is_nan():
                    return False
                return bool(fi[0] >= 0) if side == "lower" else bool(fi[1] <= 0)

            def outward(a, b, i=i, side=side):
                c = (a + b) / 2
                t = c[system.n] if c.size > system.n else 0.0
                fi = float(np.asarray(fnum(t, c[: system.n])).ravel()[i])
                return fi < 0 if side == "lower" else fi > 0

            a, b = _extend(lo, hi, system, t_range)
            ok, n, cell = prove_on_box(inward, a, b, budget=budget, refute=outward)
            used += n
            if not ok:
                return False, (f"f[{system.names[i]}] may point outward on the {side} face "
                               f"{system.names[i]} = {val:g}, near "
                               f"{np.round((cell[0] + cell[1]) / 2, 6).tolist()}")
    return True, f"f points inward or along on every non-periodic face ({used} face cells)"


def prove_no_equilibrium(system: System, box: Box, *, t_range=None,
                         budget: int = 2048) -> tuple[bool, str]:
    """Prove f(x) != 0 for every x in `box`: on each cell some f_i excludes 0.

    Returns
    -------
    (ok, detail) : (bool, str)
    """
    fun = _f_enclosure(system, t_range)

    def nonzero(a, b):
        for lo, hi in (e[0] for e in fun(box_args(a, b))):
            if not (lo.is_nan() or hi.is_nan()) and (lo > 0 or hi < 0):
                return True
        return False

    a, b = _extend(box.lower, box.upper, system, t_range)
    ok, n, cell = prove_on_box(nonzero, a, b, budget=budget)
    if ok:
        return True, f"f != 0 proven on all of the region ({n} cells)"
    c = np.round((cell[0] + cell[1]) / 2, 6).tolist()
    return False, f"could not exclude an equilibrium near {c}"


__all__ = ["prove_forward_invariant", "prove_no_equilibrium"]
