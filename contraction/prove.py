"""Constant-metric proofs: search a metric on samples, then prove it on the region.

Pipeline of `prove_contraction`:

1. sample Jacobians (grid + random points; one sample if J is constant);
2. `lmi.best_constant_metric` proposes M (cutting planes: the worst points of a
   dense sample are added and the LMI re-solved);
3. M is rounded to a dyadic rational symmetric matrix and proven positive
   definite by exact LDL^T; cond(M) is bounded rigorously;
4. the rate of that fixed M is bounded over the region by interval enclosures
   of ``J^T M + M J`` with adaptive bisection (`rate_cells.ContractionRate`).

`prove_transverse` (2 states) uses the scalar form of the transverse
condition; its constant metric is proposed by a sampled local search.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
import scipy.optimize as so

from contraction.certificate import CERTIFIED, NOT_CERTIFIED, Certificate
from contraction.exact import condition_bound, is_positive_definite, rational_matrix
from contraction.fixed_metric import certify_fixed_metric, extended_box
from contraction.invariance import prove_forward_invariant, prove_no_equilibrium
from contraction.lmi import constant_metric_family
from contraction.rate_cells import (
    _transverse_basis,
)
from contraction.region import Box
from contraction.system import System
from contraction.wellposed import field_problem


def sample_points(lo: np.ndarray, hi: np.ndarray, n_random: int, seed: int = 0,
                  grid: int | None = None) -> np.ndarray:
    """Centre, a small grid (when affordable) and uniform random points, shape (m, d)."""
    d = lo.size
    pts = [(lo + hi) / 2]
    if grid is None:
        grid = 3 if 3**d <= 243 else 0
    if grid:
        axes = [np.linspace(lo[i], hi[i], grid) for i in range(d)]
        pts.extend(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, d))
    rng = np.random.default_rng(seed)
    pts.extend(lo + (hi - lo) * rng.random((n_random, d)))
    return np.asarray(pts)


def _jacobians(system: System, pts: np.ndarray) -> list[np.ndarray]:
    jf = system.jacobian_function()
    n = system.n
    out = []
    for p in pts:
        t = p[n] if p.size > n else 0.0
        j = np.array(jf(t, p[:n]))
        if np.all(np.isfinite(j)):
            out.append(j)
    return out


def _not_certified(prop, region, reason, **kw) -> Certificate:
    return Certificate(property=prop, status=NOT_CERTIFIED, region=region.to_dict(),
                       reason=reason, **kw)


def _time_check(system: System, region: Box, prop: str, t_range):
    """A not-certified certificate when no proof applies: a time-varying field without
    t_range, or one that may jump in the state or be undefined on the region."""
    if not system.is_autonomous and t_range is None:
        return _not_certified(prop, region, "the vector field depends on t: give t_range "
                              "(time is then treated as an extra interval coordinate)")
    why = field_problem(system, region, t_range)
    return None if why is None else _not_certified(prop, region, why)


def _metric_data(m_rat):
    """Exact entries and a rigorous cond bound (inf if no positive lower bound found)."""
    cond = condition_bound(m_rat)
    return [[v for v in row] for row in m_rat], (float("inf") if cond is None else cond)


def _rounded_metric(m_float, prop, region, method, cond_bound, checks, timings):
    """Round a solver's metric to exact rationals; prove it PD and bound cond(M) exactly.

    Returns (rational M, exact entries, cond bound), or the not-certified certificate.
    """
    m_rat = rational_matrix(m_float / np.max(np.abs(m_float)), bits=30, symmetric=True)
    if not is_positive_definite(m_rat):
        return _not_certified(prop, region, "rounded metric is not positive definite",
                              method=method, checks=checks, timings=timings)
    checks.append("exact LDL^T: rational M is positive definite")
    metric, cond = _metric_data(m_rat)
    checks.append(f"exact eigenvalue bounds: cond(M) <= {cond:.6g}")
    if cond_bound is not None and not cond <= cond_bound:
        return _not_certified(prop, region, f"cond(M) bound {cond:.6g} exceeds {cond_bound}",
                              method=method, checks=checks, timings=timings)
    return m_rat, metric, cond


def prove_contraction(system: System, region: Box, *, cond_bound: float | None = None,
                      t_range=None, budget: int = 4096, tol: float = 0.02,
                      progress=None, backoffs=None) -> Certificate:
    """Find a constant metric and prove contraction with it over the whole region.

    Parameters
    ----------
    system : System
    region : Box
    cond_bound : float, optional
        Required bound on cond(M).
    t_range : (float, float), optional
        Time interval for a time-varying f.
    budget : int
        Cell evaluations for the interval proof.
    tol : float
        Refine until the proven rate is within `tol` (relative) of the sampled
        rate of the same metric.

    backoffs : sequence of float, optional
        Metrics are taken at ``(1 - b)`` times the best sampled rate, for each b
        in turn until a proof succeeds (a smaller rate allows a much better
        conditioned M, which the interval proof needs). Default (0.01,) for a
        constant Jacobian, (0.05, 0.2, 0.4) otherwise; the budget is shared.
        When every member fails, up to two more rounds add cutting planes (the
        vertices of the Jacobian enclosures of the worst proof cells) to the LMI
        and try again; each round takes half of the budget left (the last, all).

    Returns
    -------
    Certificate
        method "constant-lmi"; `rate` is rigorous; `extra` holds the scaling,
        the solver statuses and the number of cells.
    """
    prop = "contraction"
    bad = _time_check(system, region, prop, t_range)
    if bad:
        return bad
    timings, checks = {}, []
    t0 = time.perf_counter()
    lo, hi = extended_box(system, region, t_range)
    constant_j = not ca.depends_on(system.jacobian(), ca.vertcat(system.x, system.t))
    pts = lo[None, :] if constant_j else sample_points(lo, hi, n_random=20)
    mats = _jacobians(system, pts)
    if not mats:
        return _not_certified(prop, region, "the Jacobian is not finite at any sample point")
    if backoffs is None:
        backoffs = (0.01,) if constant_j else (0.05, 0.2, 0.4)
    if system.n == 1:
        # every constant 1x1 metric gives the same rate: no search needed
        worst = max(float(j[0, 0]) for j in mats)
        fam = ([(0.0, np.eye(1), -worst)], {"scale": [1.0], "solves": 0, "statuses": [],
                                            "lambda_max": -worst}) if worst < 0 else None
    else:
        fam = constant_metric_family(mats, cond_bound=cond_bound, backoffs=backoffs)
    if fam is not None and not constant_j and system.n > 1:
        # cutting planes: add the worst points of a dense sample, re-solve
        dense = sample_points(lo, hi, n_random=400, seed=1, grid=0)
        dense_j = _jacobians(system, dense)
        for _ in range(2):
            _, m, lam = fam[0][0]
            rates = [_pointwise_rate(j, m) for j in dense_j]
            order = np.argsort(rates)[:8]
            if rates[order[0]] >= lam * (1 - tol / 4):
                break
            mats = mats + [dense_j[k] for k in order]
            nxt = constant_metric_family(mats, cond_bound=cond_bound, backoffs=backoffs)
            if nxt is None:
                break
            fam = nxt
    timings["lmi"] = time.perf_counter() - t0
    if fam is None:
        ab = [np.max(np.linalg.eigvals(j).real) for j in mats]
        k = int(np.argmax(ab))
        worst = pts[k].tolist() if k < len(pts) else None
        return _not_certified(
            prop, region, "no constant metric with a positive rate at the sample Jacobians "
            "(LMI infeasible or not solved to optimality)", worst_point=worst,
            sampled_rate=float(-ab[k]), method="constant-lmi",
            checks=["LMI search on sampled Jacobians (Clarabel)"], timings=timings)
    members, info = fam
    # quick pass: a member whose one-cell proof is already within tol is taken at once
    # (its branch and bound would stop there); this skips hopeless ill-conditioned ones
    if len(members) > 1:
        for b, m_float, lam in members:
            quick = _prove_member(system, region, prop, m_float, lam, b, info, len(mats),
                                  cond_bound, t_range, 1, tol, None, dict(timings),
                                  list(checks))
            if quick.certified and float(quick.rate) >= (1 - tol) * quick.sampled_rate:
                return quick
    cert, spent, vertex_cuts = None, 0, None
    for rnd in range(3):
        stats = {"evals": 0, "cells": []}
        final = rnd == 2 or constant_j or system.n == 1
        for k, (b, m_float, lam) in enumerate(members):
            last = k == len(members) - 1
            left = budget - spent - stats["evals"]
            # the last member gets half of what is left (all of it in the last round),
            # so that the cutting-plane rounds below have a budget
            share = left // (1 if final else 2) if last else min(budget // 16, left // 4)
            cert = _prove_member(system, region, prop, m_float, lam, b, info, len(mats),
                                 cond_bound, t_range, max(share, 2), tol, progress,
                                 dict(timings), list(checks), stats)
            if cert.certified:
                return cert
            checks.append(f"attempt {k + 1} (backoff {b}) failed: {cert.reason}")
        spent += stats["evals"]
        if final or spent >= budget - 2:
            break
        # cutting planes from the failed proof. The LMI is affine in J, so a metric
        # that contracts every vertex of a cell's Jacobian enclosure passes that cell;
        # the samples alone leave no room for the enclosure's width (or missed the
        # point where the metric fails)
        if vertex_cuts is None:
            vertex_cuts = _VertexCuts(system, t_range, np.max(np.abs(mats), axis=0))
        new, used = [], 0
        for lo_c, hi_c in stats["cells"]:
            vs = vertex_cuts(lo_c, hi_c)
            new += vs
            used += bool(vs)
            if used == 4:
                break
        nxt = constant_metric_family(mats + new, cond_bound=cond_bound,
                                     backoffs=backoffs) if new else None
        if nxt is None:
            break
        checks.append(f"round {rnd + 2}: {len(new)} vertex Jacobians of the worst cells "
                      "added to the LMI")
        mats = mats + new
        members, info = nxt
    return cert


class _VertexCuts:
    """Vertex matrices of the enclosure of J over a cell (for cutting planes only)."""

    def __init__(self, system, t_range, typical: np.ndarray, max_free: int = 4):
        from contraction.interval_graph import MeanValueFunction

        inputs = [system.x] + ([system.t] if not system.is_autonomous else [])
        self.fn = MeanValueFunction(system.jacobian(), inputs)
        self.n, self.max_free = system.n, max_free
        self.typical = typical  # |J| seen at the samples, (n, n)

    def __call__(self, lo, hi) -> list[np.ndarray]:
        from contraction.interval_graph import box_args, to_float_bounds

        c = (np.asarray(lo, float) + np.asarray(hi, float)) / 2
        jl, jh = to_float_bounds(self.fn(box_args(lo, hi), box_args(c, c)))
        if not (np.all(np.isfinite(jl)) and np.all(np.isfinite(jh))):
            return []
        mid, rad = (jl + jh) / 2, (jh - jl) / 2
        if np.any(rad > 1e3 * self.typical + 1e-12 * (self.typical.max() + 1.0)):
            return []  # an enclosure this wide is the cell's problem, not the metric's
        free = np.argsort(rad, axis=None)[::-1][: self.max_free]
        free = [int(k) for k in free if rad.flat[k] > 0]
        out = []
        for mask in range(2 ** len(free)):
            v = mid.copy()
            for bit, k in enumerate(free):
                v.flat[k] = jh.flat[k] if (mask >> bit) & 1 else jl.flat[k]
            out.append(v)
        return out


def _prove_member(system, region, prop, m_float, lam_lmi, backoff, info, n_mats,
                  cond_bound, t_range, budget, tol, progress, timings, checks,
                  stats=None):
    """Round one proposed metric to rationals and prove its rate on the region.

    `stats` (a dict), if given, accumulates the cell evaluations spent ("evals") and,
    for a failed proof, its worst cells ("cells", (lower, upper) pairs)."""
    checks.append(f"LMI search on {n_mats} sampled Jacobians (Clarabel, {info['solves']} "
                  f"solves, best sampled rate {info['lambda_max']:.6g}); metric taken at "
                  f"backoff {backoff}: sampled rate {lam_lmi:.6g}")
    t1 = time.perf_counter()
    rounded = _rounded_metric(m_float, prop, region, "constant-lmi", cond_bound, checks,
                              timings)
    if isinstance(rounded, Certificate):
        return rounded
    m_rat, metric, cond = rounded
    res, _ = certify_fixed_metric(system, region, m_rat, prop, t_range=t_range, tol=tol,
                                  budget=budget, progress=progress)
    timings["interval_proof"] = time.perf_counter() - t1
    if stats is not None:
        stats["evals"] += res.n_evals
        if res.bound is None or res.bound <= 0:
            worst = sorted(res.leaves, key=lambda e: -np.inf if e[2] is None else float(e[2]))
            stats["cells"].extend((lo, hi) for lo, hi, _ in worst[:16])
    checks.append(f"interval proof of M J + J^T M + 2 rate M <= 0 on {res.n_cells} cells "
                  f"({res.n_evals} cell evaluations, arb)")
    if not system.is_autonomous:
        checks.append(f"time treated as an interval coordinate, t in {list(t_range)}")
    inv, inv_detail = prove_forward_invariant(system, region, t_range=t_range, budget=128)
    checks.append(("forward invariance: " if inv else "forward invariance NOT proven: ")
                  + inv_detail)
    extra = {"scale": info["scale"], "solver_statuses": info["statuses"],
             "forward_invariant": inv,
             "t_range": None if system.is_autonomous else list(t_range),
             "cells": res.n_cells, "lmi_rate": lam_lmi, "exhausted": res.exhausted}
    common = dict(metric=metric, cond=cond, method="constant-lmi", checks=checks,
                  timings=timings, sampled_rate=res.sampled,
                  worst_point=res.worst_point.tolist(), extra=extra)
    if res.bound is None or res.bound <= 0:
        why = ("interval proof failed on a cell (budget exhausted)" if res.bound is None
               else f"proven rate {float(res.bound):.6g} is not positive")
        return _not_certified(prop, region, why, **common)
    return Certificate(property=prop, status=CERTIFIED, region=region.to_dict(),
                       rate=res.bound, **common)


def _pointwise_rate(j: np.ndarray, m: np.ndarray) -> float:
    """Float rate -lambda_max(J^T M + M J, M)/2 at one Jacobian."""
    import scipy.linalg as sla

    s = j.T @ m + m @ j
    return float(-sla.eigh((s + s.T) / 2, m, eigvals_only=True)[-1] / 2)


def _field_samples(system: System, pts: np.ndarray):
    """f (m, 2) and J (m, 2, 2) at the points (state, then time), vectorised."""
    n, m = system.n, len(pts)
    t = pts[:, n] if pts.shape[1] > n else np.zeros(m)
    fm = system.function().map(m)
    jm = system.jacobian_function().map(m)
    f = np.array(fm(t[None, :], pts[:, :n].T)).T
    j = np.array(jm(t[None, :], pts[:, :n].T)).reshape(n, m, n).transpose(1, 0, 2)
    return f, j


def _transverse_sampled_rate(samples, m: np.ndarray) -> float:
    """Smallest float transverse rate of constant M over sampled (f, J)."""
    f, j = samples
    if f.shape[1] != 2:
        return _transverse_sampled_rate_n(samples, m)
    g = f @ m  # (m, 2): M f (M symmetric)
    v = np.stack([-g[:, 1], g[:, 0]], axis=1)
    den = 2 * np.einsum("ki,ij,kj->k", v, m, v)
    mj = np.einsum("ij,kjl->kil", m, j)  # M J per sample
    num = 2 * np.einsum("ki,kij,kj->k", v, mj, v)
    if np.any(den <= 1e-300) or not np.all(np.isfinite(num)):
        return -np.inf
    return float(np.min(-num / den))


def _transverse_sampled_rate_n(samples, m: np.ndarray) -> float:
    """General n: -lambda_max(B^T S B, B^T M B)/2 with B a basis of (M f)^perp."""
    import scipy.linalg as sla

    worst = np.inf
    for fx, j in zip(*samples, strict=True):
        g = m @ fx
        if not np.linalg.norm(g) > 0:
            return -np.inf
        b = _transverse_basis(g)
        s = j.T @ m + m @ j
        try:
            mu = sla.eigh(b.T @ s @ b, b.T @ m @ b, eigvals_only=True)[-1]
        except (np.linalg.LinAlgError, ValueError):
            return -np.inf
        worst = min(worst, -mu / 2)
    return float(worst)


def _search_transverse_metric(system: System, pts: np.ndarray, starts,
                              cond_max: float = 100.0) -> np.ndarray:
    """Constant metric maximising the sampled transverse rate (Nelder-Mead on a
    log-Cholesky parametrisation)."""
    samples = _field_samples(system, pts)
    n = system.n
    tril = np.tril_indices(n)
    diag = [k for k, (i, j) in enumerate(zip(*tril, strict=True)) if i == j]

    def metric(p):
        q = np.array(p, float)
        q[diag] = np.exp(q[diag])
        lmat = np.zeros((n, n))
        lmat[tril] = q
        return lmat @ lmat.T

    def cost(p):
        m = metric(p)
        r = _transverse_sampled_rate(samples, m)
        if not np.isfinite(r):
            return 1e30
        # keep cond(M) moderate: the interval proof's conservatism grows with it
        ev = np.linalg.eigvalsh(m)
        over = np.log(ev[-1] / max(ev[0], 1e-300) / cond_max)
        return -r + (abs(r) + 1.0) * max(0.0, over)

    best, best_cost = None, np.inf
    for m0 in starts:
        p0 = np.linalg.cholesky(m0)[tril]
        p0[diag] = np.log(p0[diag])
        r = so.minimize(cost, p0, method="Nelder-Mead",
                        options={"maxiter": 300 if n == 2 else 30 * n, "xatol": 1e-4,
                                 "fatol": 1e-6})
        if r.fun < best_cost:
            best, best_cost = metric(r.x), r.fun
    return best


def prove_transverse(system: System, region: Box, *, metric=None, t_range=None,
                     budget: int = 4096, tol: float = 0.02, progress=None,
                     cond_bound: float | None = None) -> Certificate:
    """Prove transverse contraction with a constant metric.

    Two states: the scalar form (exact transverse direction). More states:
    the projected (multiplier-free Finsler) form, `rate_cells.TransverseRateProjected`.

    Checks made: f != 0 on the region (needed for the transverse direction),
    the scalar transverse condition on every cell (intervals), forward
    invariance of the region (recorded; the rate claim itself does not
    depend on it, convergence to a limit cycle does).

    Parameters
    ----------
    metric : array_like (n, n), optional
        A constant metric to use instead of searching one.
    cond_bound : float, optional
        Required bound on cond(M) (also steers the search; default preference 100).
    """
    prop = "transverse_contraction"
    if not system.is_autonomous:
        return _not_certified(prop, region, "transverse contraction is defined here for "
                              "autonomous systems only (f depends on t)")
    bad = _time_check(system, region, prop, None)
    if bad:
        return bad
    timings, checks = {}, []
    t0 = time.perf_counter()
    ok, detail = prove_no_equilibrium(system, region, t_range=t_range)
    checks.append("no equilibrium: " + detail)
    if not ok:
        return _not_certified(prop, region, "region may contain an equilibrium: " + detail,
                              checks=checks, method="constant-transverse")
    lo, hi = extended_box(system, region, t_range)
    pts = sample_points(lo, hi, n_random=60, grid=7 if system.n == 2 else 3)
    if metric is None:
        jac = _jacobians(system, pts[:1])[0]
        d = np.abs(np.diag(jac)) + np.abs(jac).sum(axis=1) + 1e-9
        starts = [np.eye(system.n), np.diag(1 / d**2) / np.max(1 / d**2)]
        cond_max = cond_bound * (1 - 1e-3) if cond_bound else 100.0
        searched = _search_transverse_metric(system, pts, starts, cond_max=cond_max)
        samples = _field_samples(system, pts)
        best_start = max(starts, key=lambda m: _transverse_sampled_rate(samples, m))
        candidates = [(searched, budget * 3 // 4), (best_start, budget - budget * 3 // 4)]
        checks.append("metric proposed by Nelder-Mead on the sampled transverse rate "
                      f"(cond <= {cond_max:.4g} preferred); fallback: the best start metric")
    else:
        candidates = [(np.asarray(metric, float), budget)]
    timings["search"] = time.perf_counter() - t0
    cert = None
    for k, (m_float, b) in enumerate(candidates):
        if k:
            checks.append(f"attempt {k} failed: {cert.reason}; next metric")
        cert = _prove_transverse_metric(system, region, m_float, b, tol, t_range, progress,
                                        list(checks), dict(timings), t0, cond_bound)
        if cert.certified:
            break
    return cert


def _prove_transverse_metric(system, region, m_float, budget, tol, t_range, progress,
                             checks, timings, t0, cond_bound=None):
    """Round one constant metric, prove it PD exactly and its transverse rate."""
    prop = "transverse_contraction"
    rounded = _rounded_metric(m_float, prop, region, "constant-transverse", cond_bound, checks,
                              timings)
    if isinstance(rounded, Certificate):
        return rounded
    m_rat, metric_out, cond = rounded
    t1 = time.perf_counter()
    res, _ = certify_fixed_metric(system, region, m_rat, prop, t_range=t_range, tol=tol,
                                  budget=budget, progress=progress)
    timings["interval_proof"] = time.perf_counter() - t1
    form = ("v^T (J^T M + M J + 2 rate M) v <= 0, v = R M f" if system.n == 2 else
            "P (J^T M + M J + 2 rate M) P - mu u u^T < 0, u = M f/|M f|, P = I - u u^T")
    checks.append(f"interval proof of {form} on {res.n_cells} cells "
                  f"({res.n_evals} cell evaluations, arb)")
    inv, inv_detail = prove_forward_invariant(system, region, t_range=t_range)
    checks.append(("forward invariance: " if inv else "forward invariance NOT proven: ")
                  + inv_detail)
    timings["total"] = time.perf_counter() - t0
    common = dict(metric=metric_out, cond=cond, method="constant-transverse", checks=checks,
                  timings=timings, sampled_rate=res.sampled,
                  worst_point=res.worst_point.tolist(),
                  extra={"cells": res.n_cells, "forward_invariant": inv,
                         "t_range": None if system.is_autonomous else list(t_range),
                         "exhausted": res.exhausted})
    if res.bound is None or res.bound <= 0:
        why = ("interval proof failed on a cell (budget exhausted)" if res.bound is None
               else f"proven transverse rate {float(res.bound):.6g} is not positive")
        return _not_certified(prop, region, why, **common)
    return Certificate(property=prop, status=CERTIFIED, region=region.to_dict(),
                       rate=res.bound, **common)


__all__ = ["prove_contraction", "prove_transverse", "certify_fixed_metric"]
