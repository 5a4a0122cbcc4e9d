"""Polynomial contraction metrics by sum of squares (issue 3, method 2).

For a polynomial system dx/dt = f(x) we search a symmetric polynomial metric
M(x) and the largest rate lambda with, on a box B (or globally),

    M(x) >= eps_m I    and    Mdot + J^T M + M J + 2 lambda M <= -eps_r I.

Both are written as sums of squares in (x, dx): ``dx^T A(x) dx`` with the
Gram basis ``dx (x) m(x)`` (m: monomials), plus S-procedure multipliers
``g_k(x) * SOS`` for the box constraints (Aylward, Parrilo, Slotine 2008).
On a box the program is posed in exact unit-box coordinates
(`contraction._sos_coords`) and a third condition ``kappa I - M = SOS +
sum g_k SOS`` bounds sup eig M / inf eig M <= kappa / eps_m. lambda
multiplies M, so the problem is bilinear: we bisect over lambda, each step a
CLARABEL SDP.

Nothing from the solver is trusted. The metric coefficients and the rate are
rounded to rationals; the Gram matrices for that exact metric are re-solved
(smaller margins), rounded, projected exactly onto the coefficient-matching
identities (Peyrl and Parrilo 2008) and tested PSD by exact LDL^T; the
identities are recomputed from the vector field with sympy over QQ
(`contraction._sos_exact`, `contraction._sos_check`). Only then is the
certificate "certified".

Transverse contraction (the rate condition only for dx with dx^T M f = 0)
uses Finsler's multiplier: for a *given* metric (`check_polynomial_metric`)
A - rho(x) (M f)(M f)^T < 0, linear in rho; for a *search*
(`prove_polynomial_metric`) the dual metric W = M^-1 with
-Wdot + J W + W J^T + 2 lambda W - rho(x) f f^T < 0, linear in (W, rho).
"""

from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np
import sympy as sp

from contraction._sos_check import check_sos_certificate, sos_to_json, unit_problem
from contraction._sos_coords import (
    box_coordinates,
    metric_from_unit,
    metric_to_unit,
    poly_from_unit,
)
from contraction._sos_exact import (
    CONDITIONS,
    condition_targets,
    multiplier_sum,
    project_gram,
    smat_add,
    verify_identities,
)
from contraction._sos_poly import (
    degree as poly_degree,
)
from contraction._sos_poly import (
    fraction_str,
    grid_for,
    parse_polynomial,
    poly_from_sympy,
    poly_to_str,
    round_rational,
)
from contraction._sos_program import MEMORY_LIMIT, SOSProgram, metric_parameters, program_size
from contraction.certificate import CERTIFIED, NOT_CERTIFIED, Certificate
from contraction.given_metric import exact_claim
from contraction.periodic import periodicity_problem
from contraction.symbolic import polynomial_vector_field

__all__ = ["check_polynomial_metric", "check_sos_certificate", "prove_polynomial_metric"]

#: Significant digits kept when rounding metric coefficients to rationals.
METRIC_DIGITS = 6
#: Significant digits of the certified rate (rounded down).
RATE_DIGITS = 3
#: Bisection stops when the bracket is this small relative to the rate.
BISECTION_RTOL = 1e-2
#: On a box, the search keeps cond(M) <= this unless `cond_bound` says otherwise:
#: the best rate is often approached only by near-singular metrics, which are
#: numerically fragile and useless as overshoot bounds.
DEFAULT_COND_CAP = 1e4
#: Smallest rate the search tries before giving up.
MIN_RATE = 1e-4
#: Gram entries are rounded to this many digits relative to the largest one.
GRAM_DIGITS = 12


def _region_dict(region) -> dict:
    return {"global": True} if region is None else region.to_dict()


def _not_certified(prop, region, reason, timings, **kw) -> Certificate:
    return Certificate(property=prop, status=NOT_CERTIFIED, region=_region_dict(region),
                       method="sos", reason=reason, timings=timings, **kw)


def _round_down(v: float, digits: int) -> Fraction:
    """A rational <= v with `digits` significant digits (v > 0)."""
    q = grid_for([v], digits - 1)
    return Fraction(math.floor(Fraction(v) / q)) * q


def _round_up(v: float, digits: int) -> Fraction:
    """A rational >= v with `digits` significant digits (v > 0)."""
    q = grid_for([v], digits - 1)
    return Fraction(math.ceil(Fraction(v) / q)) * q


def _exact_metric(params, coeffs, n: int) -> list[list[dict]]:
    """Symmetric exact metric (dict polynomials) from rounded parameters."""
    m = [[{} for _ in range(n)] for _ in range(n)]
    for (i, j, e), v in zip(params, coeffs, strict=True):
        if v:
            m[i][j][e] = v
            m[j][i][e] = v
    return m


def _exact_grams(prog: SOSProgram, targets_fn, grams: dict | None = None) -> dict | None:
    """Round the solver's Grams and project them onto the exact identities.

    Multiplier Grams are rounded only; the main Gram of each condition is then
    projected so that the identity holds exactly (returns None if a target has
    a coefficient the basis cannot produce).
    """
    data = {}
    targets = targets_fn()
    grams = prog.gram_values() if grams is None else grams
    for name, (q, mults) in grams.items():
        basis, mbasis = prog.bases[name]
        scale = max([np.max(np.abs(q))] + [np.max(np.abs(s)) for s in mults])
        grid = grid_for([scale], GRAM_DIGITS)
        sr = [[[round_rational(v, grid) for v in row] for row in s] for s in mults]
        qr = [[round_rational(v, grid) for v in row] for row in q]
        for mat in sr + [qr]:  # exact symmetry before anything else
            for a in range(len(mat)):
                for b in range(a):
                    mat[a][b] = mat[b][a]
        residual = targets[name]
        if sr:
            residual = smat_add(residual, multiplier_sum(prog.gs, sr, mbasis, prog.n),
                                Fraction(-1))
        qp = project_gram(residual, qr, basis, prog.n)
        if qp is None:
            return None
        data[name] = {"basis": basis, "gram": qp, "mult_basis": mbasis, "mult_grams": sr}
    return data


def _certify_fixed(fdicts, fpolys, gs, deg, coeffs_exact, lam: Fraction, with_upper,
                   cond_bound, multiplier_degree, log, scale: Fraction = Fraction(1),
                   rho_degree: int | None = None, dual: bool = False):
    """Find Grams for an exact metric and rate, round them, verify exactly.

    The metric is divided by `scale` for the solve (the conditions are
    homogeneous in M, margins included; the search's metrics are normalised
    by M >= I, so for them scale is 1), and the exact Gram certificate is
    scaled back, so the check is on the metric as given.

    Returns
    -------
    (data, checks, None) on success or (None, checks, reason).
    """
    n = len(fdicts)
    scaled = [v / scale for v in coeffs_exact]
    prog = SOSProgram(fdicts, gs, deg, metric=[float(v) for v in scaled],
                      with_upper=with_upper, cond_bound=cond_bound,
                      multiplier_degree=multiplier_degree, rho_degree=rho_degree, dual=dual)
    status = prog.solve(float(lam))
    log(f"fixed-metric Gram solve at rate {float(lam):.6g}: {status}")
    if status != "optimal":
        return None, [], f"Gram search for the rounded metric: solver status {status}"
    eps_m = _round_down(0.999 * float(prog.eps_metric.value), METRIC_DIGITS)
    if eps_m <= 0:
        return None, [], "metric is not positive definite with a margin"
    kappa = None
    if with_upper:
        kappa = _round_up(1.001 * float(prog.kappa.value), METRIC_DIGITS)
    eps_r = Fraction(prog.eps_rate).limit_denominator(10**6)
    metric_s = _exact_metric(prog.params, scaled, n)
    rho_s = None
    if prog.rho is not None:  # Finsler multiplier, rounded like the metric
        rv = np.asarray(prog.rho.value, float)
        rgrid = grid_for(rv, METRIC_DIGITS)
        rho_s = {e: round_rational(v, rgrid) for e, v in zip(prog.rho_basis, rv, strict=True)}
        rho_s = {e: v for e, v in rho_s.items() if v}
    data = _exact_grams(prog, lambda: condition_targets(fpolys, metric_s, lam, eps_m, eps_r,
                                                        kappa, rho_s, dual))
    if data is None:
        return None, [], "SOS identity has a coefficient outside the Gram basis"
    data["dual"] = dual
    for name in CONDITIONS:  # back to the metric as given: everything times `scale`
        if name in data:
            d = data[name]
            d["gram"] = [[v * scale for v in row] for row in d["gram"]]
            d["mult_grams"] = [[[v * scale for v in row] for row in m] for m in d["mult_grams"]]
    data.update(eps_metric=eps_m * scale, eps_rate=eps_r * scale,
                kappa=None if kappa is None else kappa * scale)
    if rho_s is not None:  # s * rho_s (M/s f)(M/s f)^T = (rho_s / s) (M f)(M f)^T
        data["rho"] = {e: (v * scale if dual else v / scale) for e, v in rho_s.items()}
    metric = _exact_metric(prog.params, coeffs_exact, n)
    ok, checks, reason = verify_identities(fpolys, gs, metric, lam, data)
    if not ok:
        return None, checks, f"exact re-check failed: {reason}"
    return data, checks, None


def _snapshot(prog: SOSProgram, lam: float) -> dict:
    """What a feasible solve found: rate, metric, Grams, kappa (floats)."""
    return {"rate": lam, "coeffs": prog.metric_values(), "grams": prog.gram_values(),
            "kappa": None if prog.kappa is None else float(prog.kappa.value),
            "rho": None if prog.rho is None else np.asarray(prog.rho.value, float)}


def _bisect(prog: SOSProgram, claim, log, history) -> dict | None:
    """Largest feasible rate (doubling, then bisection), or the claim alone.

    Returns the `_snapshot` of the last feasible solve, or None.
    Any status other than "optimal" counts as infeasible.
    """

    def feasible(lam):
        status = prog.solve(lam)
        history.append((float(lam), status))
        log(f"rate {lam:.6g}: {status}")
        return status == "optimal"

    if claim is not None:
        return _snapshot(prog, float(claim)) if feasible(float(claim)) else None
    best = None
    lo, hi = 0.0, 1.0
    while hi <= 2.0**20 and feasible(hi):  # bracket from above ...
        best = _snapshot(prog, hi)
        lo, hi = hi, 2 * hi
    while best is None and hi > MIN_RATE:  # ... or from below, geometrically
        if feasible(hi / 4):
            lo, best = hi / 4, _snapshot(prog, hi / 4)
        else:
            hi = hi / 4
    if best is None:
        return None
    while hi - lo > BISECTION_RTOL * lo:
        mid = (lo + hi) / 2
        if feasible(mid):
            lo, best = mid, _snapshot(prog, mid)
        else:
            hi = mid
    return best


def _parse_claim(rate) -> Fraction | None:
    if rate is None:
        return None
    return exact_claim(rate)  # never rounded: a claim is the number the caller gave


def _prepare(system, region, property, claim, transverse_ok=False):
    """Common input handling: (fpolys, fdicts, gs, coords) or a not-certified Certificate.

    On a box, `fpolys`, `fdicts` and `gs` are those of the unit-box system
    (`contraction._sos_coords`); coords = (centre, half-widths) or None.
    """
    kw = {"claim_rate": claim, "claim_holds": False if claim is not None else None}
    if property not in ("contraction", "transverse_contraction"):
        raise ValueError(f"unknown property {property!r}")
    if property == "transverse_contraction" and not transverse_ok:
        return _not_certified(property, region, "transverse contraction metric search is not "
                              "implemented by SOS (the Finsler term is bilinear in M); give a "
                              "metric to check_polynomial_metric or use another method", {},
                              **kw)
    try:
        _, fpolys = polynomial_vector_field(system)
    except ValueError as err:
        return _not_certified(property, region, f"SOS needs a polynomial autonomous system: "
                              f"{err}", {}, **kw)
    if region is not None and region.n != system.n:
        raise ValueError(f"region has {region.n} states, system {system.n}")
    if region is not None:
        why = periodicity_problem(system, region)  # a polynomial periodic in a state: constant
        if why is not None:
            return _not_certified(property, region, why, {}, **kw)
    coords = box_coordinates(region)
    fpolys, gs = unit_problem(fpolys, coords)
    fdicts = [poly_from_sympy(p) for p in fpolys]
    return fpolys, fdicts, gs, coords


#: Without a claim: certify at the best rate found, else at these fractions of it
#: (with a fresh, better-conditioned metric from the search at that rate).
BACKOFF = (1.0, 0.97, 0.9)
#: Significant digits of the metric when the search's own Grams are reused.
DIRECT_DIGITS = 12


def _certify_direct(fpolys, gs, prog: SOSProgram, snap: dict, lam: Fraction):
    """Reuse the search's Grams: finely rounded metric, the solve's exact rate.

    The search keeps its Grams >= 1e-4 I (M >= I), so a metric rounded to
    `DIRECT_DIGITS` and the solve's own rate and margins perturb the
    identities far less than that margin; the projection absorbs it.

    Returns
    -------
    (data, checks, reason, coeffs_exact)
    """
    n = prog.n
    grid = grid_for(snap["coeffs"], DIRECT_DIGITS)
    coeffs = [round_rational(v, grid) for v in snap["coeffs"]]
    eps_m = Fraction(prog.eps_metric).limit_denominator(10**6)
    eps_r = Fraction(prog.eps_rate).limit_denominator(10**6)
    kappa = None
    if snap["kappa"] is not None:
        kappa = _round_up(snap["kappa"] * (1 + 1e-9), DIRECT_DIGITS)
    metric = _exact_metric(prog.params, coeffs, n)
    rho = None
    if snap["rho"] is not None:
        rgrid = grid_for(snap["rho"], DIRECT_DIGITS)
        rho = {e: round_rational(v, rgrid) for e, v in zip(prog.rho_basis, snap["rho"],
                                                             strict=True)}
        rho = {e: v for e, v in rho.items() if v}
    data = _exact_grams(prog, lambda: condition_targets(fpolys, metric, lam, eps_m, eps_r,
                                                        kappa, rho, prog.dual), snap["grams"])
    if data is None:
        return None, [], "SOS identity has a coefficient outside the Gram basis", None
    data.update(eps_metric=eps_m, eps_rate=eps_r, kappa=kappa, dual=prog.dual)
    if rho is not None:
        data["rho"] = rho
    ok, checks, reason = verify_identities(fpolys, gs, metric, lam, data)
    if not ok:
        return None, checks, f"exact re-check (search Grams) failed: {reason}", None
    return data, checks, None, coeffs


def _full_order(params, coeffs, n: int, degree: int) -> list[Fraction]:
    """Coefficients in the order of the unrestricted `metric_parameters(n, degree)`."""
    given = dict(zip(params, coeffs, strict=True))
    return [given.get(p, Fraction(0)) for p in metric_parameters(n, degree)]


def _search_attempts(fdicts, fpolys, gs, degree, prog, best, claim, with_upper, cond_bound,
                     multiplier_degree, log, history, rho_degree=None):
    """Certify the search's result; back off the rate if that fails.

    Per rate: (1) round the metric to `METRIC_DIGITS` and re-solve its Grams
    at the rate rounded to `RATE_DIGITS` (readable certificate); (2) else
    reuse the search's Grams with a finely rounded metric.

    Returns
    -------
    (data, checks, reason, rate, coeffs_exact)
    """
    tries = [(best, claim if claim is not None else _round_down(best["rate"], RATE_DIGITS),
              claim if claim is not None else Fraction(best["rate"]))]
    if claim is None:
        for f in BACKOFF[1:]:
            r = _round_down(f * best["rate"], RATE_DIGITS)
            tries.append((None, r, r))
    reason, checks = "no rate tried", []
    for attempt, (snap, lam_fixed, lam_direct) in enumerate(tries):
        if snap is None:  # a back-off rate: re-solve for a better-conditioned metric
            status = prog.solve(float(lam_fixed))
            history.append((float(lam_fixed), status))
            if status != "optimal":
                reason = f"search at rate {float(lam_fixed):g}: solver status {status}"
                log(f"attempt {attempt + 1}: {reason}")
                continue
            snap = _snapshot(prog, float(lam_fixed))
        grid = grid_for(snap["coeffs"], METRIC_DIGITS)
        coeffs = _full_order(prog.params, [round_rational(v, grid) for v in snap["coeffs"]],
                             prog.n, degree)
        data, checks, reason = _certify_fixed(fdicts, fpolys, gs, degree, coeffs, lam_fixed,
                                              with_upper, cond_bound, multiplier_degree, log,
                                              rho_degree=rho_degree, dual=prog.dual)
        if data is not None:
            return data, checks, None, lam_fixed, coeffs
        log(f"attempt {attempt + 1} (rate {float(lam_fixed):g}, rounded metric): {reason}")
        data, checks, reason, coeffs = _certify_direct(fpolys, gs, prog, snap, lam_direct)
        if data is not None:
            return data, checks, None, lam_direct, _full_order(prog.params, coeffs, prog.n,
                                                               degree)
        log(f"attempt {attempt + 1} (rate {float(lam_direct):g}, search Grams): {reason}")
    return None, checks, reason, None, None


def _fixed_attempts(fdicts, fpolys, gs, deg, coeffs, best, claim, with_upper, cond_bound,
                    multiplier_degree, log, scale, rho_degree):
    """Given metric: certify at the best rate found (rounded), then back off."""
    rates = [claim] if claim is not None else []
    if claim is None:
        for f in BACKOFF:
            r = _round_down(f * best["rate"], RATE_DIGITS)
            if r > 0 and r not in rates:
                rates.append(r)
    data, checks, reason = None, [], "no rate tried"
    for lam in rates:
        data, checks, reason = _certify_fixed(fdicts, fpolys, gs, deg, coeffs, lam, with_upper,
                                              cond_bound, multiplier_degree, log, scale,
                                              rho_degree)
        if data is not None:
            return data, checks, None, lam
        log(f"rate {float(lam):g} not certified: {reason}")
    return None, checks, reason, None


def _inverse_strings(w: list[list[dict]], names) -> list[list[str]]:
    """Exact W^-1 as "(adjugate entry)/(det W)" strings."""
    syms = [sp.Symbol(nm, real=True) for nm in names]
    n = len(w)

    def expr(p):
        return sp.Add(*[sp.Rational(v.numerator, v.denominator)
                        * sp.Mul(*[x**k for x, k in zip(syms, e, strict=True)])
                        for e, v in p.items()])

    wm = sp.Matrix(n, n, lambda i, j: expr(w[i][j]))
    det = sp.expand(wm.det())
    adj = wm.adjugate()
    return [[f"({sp.expand(adj[i, j])})/({det})" for j in range(n)] for i in range(n)]


def _certificate(system, region, property, params, coeffs_exact, lam, claim, data, checks,
                 timings, extra, coords) -> Certificate:
    n = system.n
    dual = bool(data.get("dual"))
    metric = _exact_metric(params, coeffs_exact, n)
    if coords is not None:
        metric = metric_from_unit(metric, *coords, dual=dual)
    metric_str = [[poly_to_str(metric[i][j], system.names) for j in range(n)]
                  for i in range(n)]
    dual_str = None
    if dual:  # the certificate's metric is M = W^-1, a matrix of rational functions
        dual_str = metric_str
        metric_str = _inverse_strings(metric, system.names)
    checks = ["vector field converted exactly to polynomials over QQ",
              f"metric of degree {max((sum(e) for _, _, e in params), default=0)} with exact "
              "rational coefficients",
              *checks,
              "region: " + ("global (R^n)" if region is None else
                            "box, as the unit box of u = S^-1 (x - c), via S-procedure "
                            "multipliers g_k = (1 - u_k)(1 + u_k)"),
              "pointwise claim: forward invariance of the region is not checked here"]
    if dual:
        checks.insert(2, "transverse: dual metric W = M^-1 searched with Finsler multiplier "
                         "rho(x) f f^T; metric M = adj(W)/det(W) exactly")
    cond = None
    if data.get("kappa") is not None:
        ce = data["kappa"] / data["eps_metric"]
        kind = "rigorous: eps_m I <= M <= kappa I proven by SOS"
        if coords is not None:  # M = S^-1 M_u S^-1: eigenvalues move by at most s_min, s_max
            ce *= (max(coords[1]) / min(coords[1])) ** 2
            kind += " (unit-box coordinates; times (max s / min s)^2 for M)"
        cond = float(ce)
        extra["cond_exact"] = fraction_str(ce)
        extra["cond_kind"] = kind
    else:
        extra["cond_kind"] = "not bounded (global certificate without cond_bound)"
    extra["sos"] = sos_to_json(data)
    if dual_str is not None:
        extra["sos"]["dual_metric"] = dual_str
        extra["dual_metric"] = dual_str
    if coords is not None:
        extra["sos"]["coordinates"] = {"center": [fraction_str(v) for v in coords[0]],
                                       "scale": [fraction_str(v) for v in coords[1]]}
    if data.get("rho") is not None:
        rho = data["rho"] if coords is None else poly_from_unit(data["rho"], *coords)
        extra["finsler_rho"] = poly_to_str(rho, system.names)
    return Certificate(property=property, status=CERTIFIED, region=_region_dict(region),
                       rate=lam, metric=metric_str, cond=cond, method="sos", checks=checks,
                       timings=timings, claim_rate=claim,
                       claim_holds=True if claim is not None else None, extra=extra)


def _too_large(n, degree, fdicts, boxed, with_upper, multiplier_degree, rho_degree,
               dual) -> str | None:
    fdeg = max(poly_degree(p) for p in fdicts)
    sides, need = program_size(n, degree, fdeg, boxed, with_upper=with_upper,
                               multiplier_degree=multiplier_degree, rho_degree=rho_degree,
                               dual=dual)
    if need <= MEMORY_LIMIT:
        return None
    return (f"the degree-{degree} SOS program is too large: PSD blocks up to "
            f"{max(sides)}x{max(sides)} ({len(sides)} blocks) need about {need / 1e9:.1f} GB "
            f"in the solver, more than the limit {MEMORY_LIMIT / 1e9:.0f} GB: use a smaller "
            "degree")


def program_estimate(system, region, property="contraction", degree: int = 2,
                     multiplier_degree=None, finsler_degree=0) -> tuple[list[int], float] | None:
    """PSD block sides and estimated solver memory (bytes) of the SOS program that
    `prove_polynomial_metric` would build, or None if SOS does not apply (f not
    polynomial). Nothing is built."""
    try:
        _, fpolys = polynomial_vector_field(system)
    except ValueError:
        return None
    fdeg = max(p.total_degree() for p in fpolys)
    transverse = property == "transverse_contraction"
    return program_size(system.n, degree, fdeg, region is not None,
                        with_upper=True, multiplier_degree=multiplier_degree,
                        rho_degree=finsler_degree if transverse else None, dual=transverse)


def prove_polynomial_metric(system, region, property="contraction", *, degree=4, rate=None,
                            cond_bound=None, multiplier_degree=None, finsler_degree=0,
                            progress=None) -> Certificate:
    """Search and exactly certify a polynomial contraction metric by SOS.

    Parameters
    ----------
    system : contraction.System
        Autonomous system with polynomial f (exact rational coefficients
        after `contraction.symbolic` conversion).
    region : contraction.Box or None
        Box where the claim is made (S-procedure), or None for all of R^n.
    property : {"contraction", "transverse_contraction"}
        For "transverse_contraction" the unknown is the dual metric
        W = M^-1 (polynomial, degree `degree`), the rate condition is needed
        only for dx with dx^T M f = 0 and is relaxed by Finsler's multiplier
        rho(x) f f^T (degree `finsler_degree`): with dz = M dx,
        dz^T (-Wdot + J W + W J^T + 2 lambda W - rho f f^T) dz < 0. The
        certificate's metric is then M = W^-1 (rational functions), and
        ``extra["dual_metric"]`` holds W.
    degree : int
        Total degree of the metric entries (0: constant metric).
    rate : float or Fraction, optional
        Claimed rate: prove this lambda instead of maximising it (a float is
        read as the short rational it prints as, see `contraction.symbolic`).
    cond_bound : float, optional
        Require sup lambda_max(M) / inf lambda_min(M) <= cond_bound over the
        region (default on a box: `DEFAULT_COND_CAP`; globally: none).
    multiplier_degree : int, optional
        Half-degree of the S-procedure multipliers (default: one below the
        Gram basis).
    finsler_degree : int
        Degree of the Finsler multiplier rho(x) (transverse only).
    progress : callable(str), optional
        Receives one line per step.

    Returns
    -------
    contraction.Certificate
        ``method="sos"``; ``metric`` entries are exact polynomial strings in
        the state names; ``rate`` is the exact certified rate; ``cond`` is a
        rigorous bound on a box (kappa / eps_m, exact value in
        ``extra["cond_exact"]``), None globally; ``extra["sos"]`` holds the
        exact Gram certificate for `check_sos_certificate`.
    """
    t0 = time.perf_counter()
    log = progress or (lambda msg: None)
    claim = _parse_claim(rate)
    prep = _prepare(system, region, property, claim, transverse_ok=True)
    if isinstance(prep, Certificate):
        return prep
    fpolys, fdicts, gs, coords = prep
    # transverse: search the dual metric W = M^-1 with a Finsler multiplier
    # rho(x) f f^T, which is linear in (W, rho)
    transverse = property == "transverse_contraction"
    rho_degree = finsler_degree if transverse else None
    with_upper = region is not None or cond_bound is not None
    if cond_bound is None and region is not None:
        cond_bound = DEFAULT_COND_CAP  # near-singular metrics do not survive rounding
    timings = {"convert": time.perf_counter() - t0}
    too_big = _too_large(system.n, degree, fdicts, gs is not None, with_upper,
                         multiplier_degree, rho_degree, transverse)
    if too_big:
        return _not_certified(property, region, too_big, timings, claim_rate=claim,
                              claim_holds=False if claim is not None else None)
    t1 = time.perf_counter()
    prog = SOSProgram(fdicts, gs, degree, with_upper=with_upper, cond_bound=cond_bound,
                      multiplier_degree=multiplier_degree, rho_degree=rho_degree,
                      dual=transverse, exclude=() if region is None else region.periodic)
    timings["build"] = time.perf_counter() - t1
    t1 = time.perf_counter()
    history: list = []
    best = _bisect(prog, claim, log, history)
    timings["search"] = time.perf_counter() - t1
    extra = {"degree": degree, "solver": "CLARABEL", "bisection": history}
    kw = {"claim_rate": claim, "claim_holds": False if claim is not None else None}
    if best is None:
        what = f"rate {float(claim):g}" if claim is not None else f"any rate >= {MIN_RATE:g}"
        timings["total"] = time.perf_counter() - t0
        return _not_certified(property, region, f"no degree-{degree} polynomial metric found "
                              f"for {what} (solver statuses: "
                              f"{sorted({s for _, s in history})})", timings, extra=extra, **kw)
    t1 = time.perf_counter()
    data, checks, reason, lam, coeffs_exact = _search_attempts(
        fdicts, fpolys, gs, degree, prog, best, claim, with_upper, cond_bound,
        multiplier_degree, log, history, rho_degree)
    timings["exact_check"] = time.perf_counter() - t1
    timings["total"] = time.perf_counter() - t0
    if data is None:
        return _not_certified(property, region, reason, timings, extra=extra, **kw)
    checks = ["solver's metric rounded to rationals", *checks]
    return _certificate(system, region, property, metric_parameters(system.n, degree),
                        coeffs_exact, lam, claim, data, checks, timings, extra, coords)


def _metric_scale(m: list[list[dict]], region) -> Fraction:
    """Power of ten near the smallest eigenvalue of M at the region's centre.

    Only a normalisation for the solver (the search uses M >= I); any positive
    value is sound.
    """
    n = len(m)
    c = np.zeros(n) if region is None else region.center
    mc = np.array([[sum(float(v) * float(np.prod(c ** np.array(e))) for e, v in m[i][j].items())
                    for j in range(n)] for i in range(n)])
    ev = float(np.linalg.eigvalsh(mc).min()) if np.all(np.isfinite(mc)) else 0.0
    return grid_for([ev], 0) if ev > 0 else Fraction(1)


def check_polynomial_metric(system, region, metric, property="contraction", *, rate=None,
                            cond_bound=None, multiplier_degree=None, finsler_degree=0,
                            progress=None) -> Certificate:
    """Certify a given polynomial metric by SOS (best rate, or a claimed one).

    For ``property="transverse_contraction"`` the rate condition is required
    only for dx with dx^T M f = 0: by Finsler's lemma it suffices that
    ``A - rho(x) (M f)(M f)^T < 0`` for a polynomial rho (here A =
    Mdot + J^T M + M J + 2 lambda M), which is linear in rho for a fixed M.

    Parameters
    ----------
    system : contraction.System
        Autonomous, polynomial.
    region : contraction.Box or None
    metric : list of list of str, shape (n, n)
        Symmetric polynomial entries in the state names (whitelist parser:
        numbers, names, + - * / by constants, ** with integer exponents).
    property, rate, cond_bound, multiplier_degree, progress
        As in `prove_polynomial_metric`.
    finsler_degree : int
        Degree of the Finsler multiplier rho(x) (transverse only).

    Returns
    -------
    contraction.Certificate
        As `prove_polynomial_metric`, with ``extra["given_metric"] = True``.
    """
    t0 = time.perf_counter()
    log = progress or (lambda msg: None)
    claim = _parse_claim(rate)
    prep = _prepare(system, region, property, claim, transverse_ok=True)
    if isinstance(prep, Certificate):
        return prep
    fpolys, fdicts, gs, coords = prep
    n = system.n
    rho_degree = finsler_degree if property == "transverse_contraction" else None
    try:
        m = [[parse_polynomial(str(e), system.names) for e in row] for row in metric]
    except ValueError as err:
        return _not_certified(property, region, f"metric: {err}", {}, claim_rate=claim,
                              claim_holds=False if claim is not None else None)
    if len(m) != n or any(len(r) != n for r in m):
        raise ValueError(f"metric must be {n} x {n}")
    if any(m[i][j] != m[j][i] for i in range(n) for j in range(n)):
        return _not_certified(property, region, "metric is not symmetric", {},
                              claim_rate=claim, claim_holds=False if claim is not None else None)
    if coords is not None:
        m = metric_to_unit(m, *coords)
    degree = max(max((sum(e) for e in p), default=0) for row in m for p in row)
    params = metric_parameters(n, degree)
    coeffs_exact = [m[i][j].get(e, Fraction(0)) for (i, j, e) in params]
    with_upper = region is not None or cond_bound is not None
    too_big = _too_large(n, degree, fdicts, gs is not None, with_upper, multiplier_degree,
                         rho_degree, False)
    if too_big:
        return _not_certified(property, region, too_big, {}, claim_rate=claim,
                              claim_holds=False if claim is not None else None)
    scale = _metric_scale(m, None)
    prog = SOSProgram(fdicts, gs, degree, metric=[float(v / scale) for v in coeffs_exact],
                      with_upper=with_upper, cond_bound=cond_bound,
                      multiplier_degree=multiplier_degree, rho_degree=rho_degree)
    history: list = []
    timings = {"convert": time.perf_counter() - t0}
    t1 = time.perf_counter()
    best = _bisect(prog, claim, log, history)
    timings["search"] = time.perf_counter() - t1
    extra = {"degree": degree, "solver": "CLARABEL", "bisection": history,
             "given_metric": True}
    kw = {"claim_rate": claim, "claim_holds": False if claim is not None else None}
    if best is None:
        timings["total"] = time.perf_counter() - t0
        return _not_certified(property, region, "no SOS certificate for the given metric "
                              f"(solver statuses: {sorted({s for _, s in history})})",
                              timings, extra=extra, **kw)
    t1 = time.perf_counter()
    data, checks, reason, lam = _fixed_attempts(
        fdicts, fpolys, gs, degree, coeffs_exact, best, claim, with_upper, cond_bound,
        multiplier_degree, log, scale, rho_degree)
    timings["exact_check"] = time.perf_counter() - t1
    timings["total"] = time.perf_counter() - t0
    if data is None:
        return _not_certified(property, region, reason, timings, extra=extra, **kw)
    return _certificate(system, region, property, params, coeffs_exact, lam, claim, data,
                        checks, timings, extra, coords)
