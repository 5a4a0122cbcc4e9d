"""Constant-metric search: the best rate for a finite set of Jacobians (cvxpy + Clarabel).

The solver only PROPOSES a metric. Nothing it returns is trusted: the caller
rounds M to rationals and proves the rate over the region with intervals.

Formulation (for fixed lambda, a feasibility SDP; lambda found by bisection)::

    M >= I,  M <= kappa I,
    A_k^T M + M A_k + 2 lambda M <= -margin I     for every sample A_k,

where kappa is the condition-number bound (cond(M) <= kappa). States are
first scaled by a power-of-two diagonal D (matrix balancing of the mean
``|A_k|``) so that systems with entries from 1 to 1e4 (DMP transformation
systems) are well conditioned; the metric is unscaled exactly as
``M_x = D^-1 M_z D^-1``.
"""

from __future__ import annotations

import warnings

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from contraction.deadline import solver_options

DEFAULT_KAPPA = 1e4


def balancing_scale(mats: list[np.ndarray]) -> np.ndarray:
    """Power-of-two scaling d (n,) with ``diag(d)^-1 A diag(d)`` balanced."""
    a = np.mean([np.abs(m) for m in mats], axis=0)
    a = a + 1e-12 * (np.abs(a).max() + 1.0) * np.ones_like(a)
    _, (d, _) = sla.matrix_balance(a, permute=False, separate=True)
    return np.asarray(d, float)


def _problem(mats: list[np.ndarray], floor: np.ndarray, ceil: np.ndarray, margin: float):
    """Feasibility SDP in M for a parametric lambda; minimises the spread of M.

    ``M <= s * ceil`` with s <= 1: with weight w = 1 the spread s is minimised
    (among the feasible metrics the best conditioned one, which keeps the
    later interval proof, whose conservatism grows with cond M, tight); with
    w = 0 the trace (a plain feasibility search). Both are parameters, so the
    problem is compiled once.
    """
    n = mats[0].shape[0]
    lam = cp.Parameter()  # the only parameter: re-solves reuse the compiled problem
    m = cp.Variable((n, n), symmetric=True)
    spread = cp.Variable(nonneg=True)
    eye = np.eye(n)
    cons = [m >> floor, m << spread * ceil, spread <= 1]
    for ak in mats:
        q = ak.T @ m + m @ ak + 2 * lam * m
        cons.append((q + q.T) / 2 << -margin * eye)
    w = cp.Parameter(nonneg=True)
    v = cp.Parameter(nonneg=True)
    obj = cp.Minimize(w * spread + v * cp.trace(m) / np.trace(ceil))
    return cp.Problem(obj, cons), lam, m, w, v


def best_constant_metric(mats: list[np.ndarray], *, cond_bound: float | None = None,
                         rel_tol: float = 2e-3, max_iter: int = 30, backoff: float = 0.01):
    """The first member of `constant_metric_family` for one backoff: (M, lam, info) or None."""
    fam = constant_metric_family(mats, cond_bound=cond_bound, rel_tol=rel_tol,
                                 max_iter=max_iter, backoffs=(backoff,))
    if fam is None:
        return None
    members, info = fam
    return members[0][1], members[0][2], info


def constant_metric_family(mats: list[np.ndarray], *, cond_bound: float | None = None,
                           rel_tol: float = 2e-3, max_iter: int = 30,
                           backoffs=(0.01,)):
    """Largest lambda (by bisection) with a common metric for all sample Jacobians.

    Parameters
    ----------
    mats : list of ndarray, each (n, n)
        Sample Jacobians (original coordinates).
    cond_bound : float, optional
        Bound on cond(M); default `DEFAULT_KAPPA`.
    backoffs : sequence of float
        For each b, the best conditioned metric for rate ``(1 - b) * lambda_max``
        (from the same compiled problem).
    rel_tol : float
        Bisection stops when the bracket is below ``rel_tol * |upper bound|``.

    Returns
    -------
    (members, info) or None
        members: list of (b, M, lam) with M (n, n) a float metric in original
        coordinates from an OPTIMAL solve and lam its sampled rate; info: dict
        (scale, solves, statuses, lambda_max). None if no metric with lam > 0
        exists for the samples (or the solver never reported optimal).
    """
    mats = [np.asarray(m, float) for m in mats]
    n = mats[0].shape[0]
    d = balancing_scale(mats)
    z = [(m / d[:, None]) * d[None, :] for m in mats]  # D^-1 A D
    if cond_bound:
        # cond of the ORIGINAL-coordinate metric M_x = D^-1 M_z D^-1: c I <= M_x <= kappa c I
        # <=> c D^2 <= M_z <= kappa c D^2 (a little room left for the rational rounding)
        c = 1.0 / np.min(d) ** 2
        floor = c * np.diag(d**2)
        ceil = float(cond_bound) * (1 - 1e-5) * c * np.diag(d**2)
    else:
        floor, ceil = np.eye(n), DEFAULT_KAPPA * np.eye(n)
    # an upper bound: no metric beats minus the spectral abscissa of any sample
    hi = min(-np.max(np.linalg.eigvals(m).real) for m in z)
    info = {"scale": d.tolist(), "solves": 0, "statuses": []}
    if hi <= 0:
        info["reason"] = f"a sample Jacobian has spectral abscissa {-hi:.6g} >= 0"
        return None
    scale = max(np.abs(zk).max() for zk in z)
    prob, lam_p, m_var, w_p, v_p = _problem(z, floor, ceil, 1e-7 * scale)

    def solve(lam, conditioned):
        lam_p.value = lam
        w_p.value, v_p.value = (1.0, 0.0) if conditioned else (1e-3, 1.0)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # inaccurate => not optimal => rejected below
                prob.solve(solver="CLARABEL", **solver_options())
        except cp.error.SolverError:
            info["statuses"].append("solver error")
            return "solver error"
        info["solves"] += 1
        info["statuses"].append(prob.status)
        return prob.status

    def feasible(lam, conditioned=False, accept_inaccurate=False):
        """M from an OPTIMAL solve; with accept_inaccurate, True marks an inaccurate
        solve (used only to move the bisection bracket, never as the metric).

        The feasibility question does not depend on the objective, so when one
        objective leaves the solver short of OPTIMAL (badly scaled systems such as
        a critically damped DMP under a cond bound), the other one is tried.
        """
        status = solve(lam, conditioned)
        if status != cp.OPTIMAL and status != cp.INFEASIBLE:
            status2 = solve(lam, not conditioned)
            if status2 in (cp.OPTIMAL, cp.INFEASIBLE):
                status = status2
        if status == cp.OPTIMAL:
            return m_var.value.copy()
        return True if accept_inaccurate and status == cp.OPTIMAL_INACCURATE else None

    lo, best = 0.0, feasible(1e-6 * hi)
    if best is None:
        info["reason"] = "no common metric even for a rate near 0 at the sample Jacobians"
        return None
    lo = lo_opt = 1e-6 * hi
    for _ in range(max_iter):
        if hi - lo <= rel_tol * hi:
            break
        mid = (lo + hi) / 2
        m = feasible(mid, accept_inaccurate=True)
        if m is None:
            hi = mid
        else:
            lo = mid
            if m is not True:
                best, lo_opt = m, mid
    # back off from the bisection limit: a much better conditioned metric; only an
    # OPTIMAL solve may supply a metric
    info["lambda_max"] = lo
    members = []
    for b in backoffs:
        lam_b = lo * (1 - b)
        m = feasible(lam_b, conditioned=True)
        if m is None:  # the spread objective is harder numerically: plain search
            m = feasible(lam_b)
        if m is None and lam_b >= lo_opt:
            m, lam_b = best, lo_opt
        if m is not None:
            mz = (m + m.T) / 2
            members.append((b, mz / d[:, None] / d[None, :], lam_b))
    if not members:
        mz = (best + best.T) / 2
        members.append((0.0, mz / d[:, None] / d[None, :], lo_opt))
    return members, info
