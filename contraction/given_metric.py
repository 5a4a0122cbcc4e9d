"""Check a user-given (possibly state-dependent) metric: the tightest rate it proves."""

from __future__ import annotations

import time
from fractions import Fraction

import casadi as ca
import numpy as np

from contraction.certificate import CERTIFIED, NOT_CERTIFIED, REFUTED, Certificate
from contraction.exact import rate_text
from contraction.fixed_metric import certify_fixed_metric, exact_constant_rate, extended_box
from contraction.invariance import prove_forward_invariant, prove_no_equilibrium
from contraction.prove import sample_points
from contraction.region import Box
from contraction.system import System
from contraction.wellposed import field_problem, metric_problem


def not_positive_definite(system: System, metric: ca.SX, points) -> tuple | None:
    """Rigorous: a point where `metric` is not positive definite, found among `points`
    (rows: state, then time), with an upper bound < 0 of ``v^T M v`` for the float
    eigenvector v of its smallest eigenvalue; or None."""
    from contraction.as_written import lift
    from contraction.interval_graph import IntervalFunction, box_args
    from contraction.intervals import iadd, imul, point

    n = system.n
    box_in = [system.x] + ([system.t] if not system.is_autonomous else [])
    num = ca.Function("M", box_in, [system.numeric(metric)])
    best = None
    for p in points:
        try:
            m = np.array(num(*([p[:n]] + ([p[n]] if len(box_in) > 1 else []))), float)
            w, v = np.linalg.eigh((m + m.T) / 2)
        except (np.linalg.LinAlgError, ValueError, RuntimeError):
            continue
        if np.all(np.isfinite(w)) and w[0] < 0 and (best is None or w[0] < best[0]):
            best = (w[0], np.asarray(p, float), v[:, 0])
    if best is None:
        return None
    _, where, vec = best
    lifted = lift(system, metric)
    fn = IntervalFunction(lifted.exprs[0], box_in + [lifted.p])
    enc = fn(box_args(where, where) + lifted.interval_args())
    total = (point(0.0)[0], point(0.0)[1])
    for i in range(n):
        for j in range(n):
            total = iadd(total, imul(imul(point(vec[i]), point(vec[j])), enc[i][j]))
    if not total[1] < 0:
        return None
    return where, float(total[1])


def exact_claim(rate) -> Fraction:
    """A claimed rate as an exact rational, never rounded (a claim 1e-13 above the truth
    is a false claim, not a true one). A float is its exact binary value."""
    if isinstance(rate, bool):
        raise TypeError("a claimed rate is a number, not a boolean")
    return Fraction(rate)


def check_metric(system: System, region: Box, metric: ca.SX, property: str = "contraction",
                 claimed_rate=None, *, tol: float = 0.02, budget: int = 4096, t_range=None,
                 n_samples: int = 2000, progress=None) -> Certificate:
    """Tightest rate a given metric M(x[, t]) proves over the region.

    The rigorous lower bound is refined by bisection until it is within `tol`
    (relative) of the sampled minimum or the budget is spent (then both
    numbers are reported). M is proven positive definite on every cell.
    A claim is refuted when the sampled rate at some point is below the claim.

    Parameters
    ----------
    metric : casadi.SX, shape (n, n)
        Expression in system.x (and system.t); its symmetric part is used.
    property : {"contraction", "transverse_contraction"}
    claimed_rate : float or Fraction, optional

    Returns
    -------
    Certificate
        ``rate`` = the rigorous bound (when positive/proven), ``claim_holds`` =
        bound >= claim, status "refuted" with `worst_point` if a sample violates
        the claim.
    """
    t0 = time.perf_counter()
    metric = ca.SX(metric)
    claim = None if claimed_rate is None else exact_claim(claimed_rate)
    base = dict(property=property, region=region.to_dict(),
                metric=system.expression_strings(metric), method="given-metric",
                claim_rate=claim)
    free = {str(v) for v in ca.symvar(metric)}
    known = {str(v) for v in ca.symvar(system.x)} | {str(v) for v in ca.symvar(system.t)}
    if system.as_written is not None:  # a metric parsed with the system's constants
        known |= {str(v) for v in ca.symvar(system.as_written.p)}
    if not free <= known:
        raise ValueError(f"metric depends on undeclared symbols {sorted(free - known)}")
    why = metric_problem(system, region, metric, property, t_range) or \
        field_problem(system, region, t_range)
    if why is not None:
        return Certificate(status=NOT_CERTIFIED, reason=why, **base)
    metric = (metric + metric.T) / 2
    checks = ["symmetric part of the metric used"]
    if t_range is not None and not system.is_autonomous:
        checks.append(f"time treated as an interval coordinate, t in {list(t_range)}")
    no_eq = True
    if property == "transverse_contraction":
        no_eq, detail = prove_no_equilibrium(system, region, t_range=t_range)
        checks.append(("no equilibrium: " if no_eq else "equilibrium NOT excluded: ") + detail)
    # independent dense sampling: evidence and refutation
    lo, hi = extended_box(system, region, t_range)
    pts = sample_points(lo, hi, n_random=n_samples, seed=7, grid=0)
    corners = [np.where([(k >> i) & 1 for i in range(lo.size)], hi, lo)
               for k in range(2 ** min(lo.size, 6))]
    found = not_positive_definite(system, metric, [*corners, *pts])
    if found is not None:  # not a metric there at all: the claim, if any, is false
        where, value = found
        checks.append("the metric's failure to be positive definite proven at a point "
                      "(interval arithmetic)")
        return Certificate(status=REFUTED, claim_holds=None if claim is None else False,
                           reason=f"the metric is not positive definite at the point "
                                  f"{np.round(where, 6).tolist()} (v^T M v <= {value:.4g} "
                                  "< 0 there, proven with intervals)", checks=checks,
                           worst_point=[float(c) for c in where],
                           timings={"total": time.perf_counter() - t0}, **base)
    res, ev = certify_fixed_metric(system, region, metric, property, t_range=t_range, tol=tol,
                                   budget=budget, progress=progress)
    checks.append(f"interval proof (arb) of the {property} condition and of M > 0 on "
                  f"{res.n_cells} cells ({res.n_evals} cell evaluations)")
    rates = np.array([ev.sampled(p) for p in pts])
    k = int(np.argmin(rates))
    sampled, worst = float(rates[k]), pts[k]
    if res.sampled < sampled:
        sampled, worst = res.sampled, res.worst_point
    checks.append(f"dense sampling at {len(pts)} points (sampled, not proof): "
                  f"min rate {sampled:.6g}")
    if property == "transverse_contraction":
        inv, detail = prove_forward_invariant(system, region, t_range=t_range)
        checks.append(("forward invariance: " if inv else "forward invariance NOT proven: ")
                      + detail)
    timings = {"total": time.perf_counter() - t0}
    common = dict(checks=checks, timings=timings, sampled_rate=sampled,
                  worst_point=np.asarray(worst).tolist(),
                  extra={"cells": res.n_cells, "exhausted": res.exhausted,
                         "t_range": None if system.is_autonomous else list(t_range),
                         "gap": None if res.bound is None else sampled - float(res.bound)})
    bound = res.bound
    if claim is not None and property == "contraction" and (bound is None or bound < claim) \
            and exact_constant_rate(system, metric, claim):
        # linear system, constant metric: the strict interval test can only approach a
        # tight rate; the rational matrix inequality decides it
        bound = claim
        checks.append("J and M constant: J^T M + M J + 2 rate M <= 0 at the claimed rate "
                      "decided exactly (rational LDL^T)")
    if not no_eq:
        return Certificate(status=NOT_CERTIFIED, rate=None, reason="the region may contain "
                           "an equilibrium (transverse contraction needs f != 0)",
                           claim_holds=None if claim is None else False, **base, **common)
    if claim is not None:
        if sampled < float(claim) and ev.refutes(worst, claim):
            checks.append("refutation proven at the worst point (interval arithmetic)")
            return Certificate(status=REFUTED, rate=bound, claim_holds=False,
                               reason=f"claimed rate {rate_text(claim)} is violated at the "
                                      f"point {np.round(worst, 6).tolist()} (rate there "
                                      f"{sampled:.6g}; proven with intervals)", **base,
                               **common)
        holds = bound is not None and bound >= claim
        if holds and bound > 0:
            return Certificate(status=CERTIFIED, rate=bound, claim_holds=True, **base,
                               **common)
        if holds:
            return Certificate(status=NOT_CERTIFIED, rate=bound, claim_holds=True,
                               reason=f"the claimed rate holds but the proven rate "
                                      f"{float(bound):.6g} is not positive (no contraction)",
                               **base, **common)
        why = ("no rigorous bound on some cell" if bound is None else
               f"proven bound {rate_text(bound)} is below the claim {rate_text(claim)}")
        return Certificate(status=NOT_CERTIFIED, rate=bound, claim_holds=False,
                           reason=why + (" (budget exhausted)" if res.exhausted else ""),
                           **base, **common)
    if bound is None or bound <= 0:
        why = ("no rigorous bound on some cell" if bound is None else
               f"proven rate {float(bound):.6g} is not positive")
        return Certificate(status=NOT_CERTIFIED, rate=bound, reason=why, **base, **common)
    return Certificate(status=CERTIFIED, rate=bound, **base, **common)
