"""Rigorous rate of a FIXED metric over a box: interval bisection, no solver.

Shared by the search (which proposes a metric, then proves it here) and by the
independent checker (which re-proves a stored metric here), so both run the same
trusted code and neither imports the SDP solver through it.
"""

from __future__ import annotations

import numpy as np

from contraction.branch_bound import min_rate_over_box
from contraction.rate_cells import ContractionRate, TransverseRate2D, TransverseRateProjected
from contraction.region import Box
from contraction.system import System


def extended_box(system: System, region: Box, t_range):
    """Box bounds with time appended for a time-varying system, shapes (n[+1],)."""
    lo, hi = np.asarray(region.lower, float), np.asarray(region.upper, float)
    if system.is_autonomous:
        return lo, hi
    return np.r_[lo, t_range[0]], np.r_[hi, t_range[1]]



def certify_fixed_metric(system: System, region: Box, metric, prop: str, *, t_range=None,
                         tol: float = 0.02, budget: int = 4096, target=None, progress=None):
    """Rigorous rate of a fixed metric (constant rational (n, n) or SX) over the region.

    Returns
    -------
    (RateBound, evaluator)
    """
    if prop == "contraction":
        ev = ContractionRate(system, metric, t_range)
    elif system.n == 2:
        ev = TransverseRate2D(system, metric, t_range)
    else:
        ev = TransverseRateProjected(system, metric, t_range)
    lo, hi = extended_box(system, region, t_range)
    res = min_rate_over_box(ev, lo, hi, tol=tol, budget=budget, target=target,
                            progress=progress, relevant=ev.relevant)
    return res, ev


def exact_constant_rate(system: System, metric, rate) -> bool | None:
    """Decide contraction at `rate` exactly when J and M are constant: M positive
    definite and ``J^T M + M J + 2 rate M <= 0``.

    For a linear system the interval proof can only approach a tight rate (its test is
    strict); with J and M constant the condition is one rational matrix inequality.
    J and an expression metric are evaluated exactly on the graphs with their
    constants as written (`contraction.as_written`), never on folded floats.
    Returns True/False, or None when J or M is not constant (or not exactly known).
    """
    from fractions import Fraction

    import casadi as ca

    from contraction.as_written import exact_value, lift
    from contraction.exact import is_positive_definite, is_positive_semidefinite

    z = ca.vertcat(system.x, system.t)
    m = ca.SX(metric) if isinstance(metric, ca.SX) else None
    lifted = lift(system, *([m] if m is not None else []))
    jac = lifted.jacobian(system.x)
    if ca.depends_on(jac, z) or (m is not None and ca.depends_on(lifted.exprs[0], z)):
        return None
    J = exact_value(jac, lifted)
    if J is None:
        return None
    n = system.n
    if m is not None:
        me = exact_value(lifted.exprs[0], lifted)
        if me is None:
            return None
        M = [[(me[i][j] + me[j][i]) / 2 for j in range(n)] for i in range(n)]
    else:
        M = [[Fraction(v) for v in row] for row in metric]
    if not is_positive_definite(M):
        return False  # without M > 0 the inequality says nothing (M = 0 satisfies it)
    r = Fraction(rate)
    neg = [[-(sum(J[k][i] * M[k][j] + M[i][k] * J[k][j] for k in range(n)) + 2 * r * M[i][j])
            for j in range(n)] for i in range(n)]
    return is_positive_semidefinite(neg)
