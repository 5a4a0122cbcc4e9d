"""Top-level entry point: verify a property of a system over a region."""

from __future__ import annotations

import casadi as ca

from contraction.certificate import CERTIFIED, NOT_CERTIFIED, PROPERTIES, Certificate
from contraction.exact import rate_text
from contraction.given_metric import check_metric, exact_claim
from contraction.prove import prove_contraction, prove_transverse
from contraction.region import Box
from contraction.system import System
from contraction.wellposed import property_problem


def _is_polynomial(system: System) -> bool:
    allowed = {ca.OP_ADD, ca.OP_SUB, ca.OP_MUL, ca.OP_NEG, ca.OP_SQ, ca.OP_TWICE,
               ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_ASSIGN, ca.OP_CONSTPOW}
    fn = ca.Function("p", [system.x, system.t], [system.f])
    return all(fn.instruction_id(k) in allowed for k in range(fn.n_instructions()))


def _with_claim(cert: Certificate, rate) -> Certificate:
    """Attach a claimed rate (any metric) to a search result."""
    if rate is None:
        return cert
    claim = exact_claim(rate)
    cert.claim_rate = claim
    cert.claim_holds = cert.certified and cert.rate >= claim
    if cert.certified and not cert.claim_holds:
        cert.status = NOT_CERTIFIED
        cert.reason = (f"best proven rate {float(cert.rate):.6g} is below the claimed "
                       f"rate {rate_text(claim)}")
    return cert


def verify(system: System, region: Box, property: str = "contraction", *,
           metric: ca.SX | None = None, rate=None, method: str = "auto",
           cond_bound: float | None = None, t_range: tuple[float, float] | None = None,
           budget: int = 4096, degree: int | None = None, progress=None) -> Certificate:
    """Prove (or fail to prove) contraction or transverse contraction over `region`.

    A claim checks `metric` at `rate`; `rate` without `metric` asks for any
    metric that proves it; neither: find the best rate.

    Parameters
    ----------
    system : System
    region : Box, dimension system.n
    property : {"contraction", "transverse_contraction"}
    metric : casadi.SX (n, n), optional
        Metric to check (expression in system.x, system.t).
    rate : Fraction, int or float, optional
        Claimed rate, taken exactly (a float is its exact binary value: pass a
        Fraction for a decimal such as 1/10).
    method : {"auto", "constant", "sos", "given"}
    cond_bound : float, optional
        Bound on cond(M) for the constant-metric search.
    t_range : (float, float), optional
        Needed when f depends on t (t becomes an interval coordinate).
    budget : int
        Cell evaluations of the interval proofs.
    degree : int, optional
        Degree of the polynomial metric for the SOS search (default 2). "auto" also
        tries SOS after a successful constant metric on small polynomial systems
        (n <= 3) and keeps the better rate: "find the best rate".
    progress : callable (done, total, message), optional

    Returns
    -------
    Certificate
    """
    if property not in PROPERTIES:
        raise ValueError(f"unknown property {property!r}; expected one of {PROPERTIES}")
    if region.n != system.n:
        raise ValueError(f"region has dimension {region.n}, system has {system.n} states")
    why = property_problem(system, property)
    if why is not None:
        return Certificate(property=property, status=NOT_CERTIFIED, region=region.to_dict(),
                           reason=why, claim_rate=None if rate is None else exact_claim(rate),
                           claim_holds=None if rate is None else False)
    if metric is not None or method == "given":
        if metric is None:
            raise ValueError("method 'given' needs a metric")
        return check_metric(system, region, metric, property, claimed_rate=rate,
                            budget=budget, t_range=t_range, progress=progress)
    tried = []
    if method in ("auto", "constant"):
        if property == "contraction":
            cert = prove_contraction(system, region, cond_bound=cond_bound, t_range=t_range,
                                     budget=budget, progress=progress)
        else:
            cert = prove_transverse(system, region, t_range=t_range, budget=budget,
                                    progress=progress, cond_bound=cond_bound)
        cert = _with_claim(cert, rate)
        best_effort = method == "auto" and rate is None and system.n <= 3
        if method == "constant" or (cert.status == CERTIFIED and not best_effort):
            return cert
        tried.append(cert)
    # a constant Jacobian (linear system): a constant metric is already optimal (no
    # metric beats minus the spectral abscissa), so SOS cannot do better
    linear = not ca.depends_on(system.jacobian(), system.x)
    if method in ("auto", "sos") and system.is_autonomous and _is_polynomial(system) \
            and not (linear and method == "auto"):
        try:
            from contraction.sos import prove_polynomial_metric
        except ImportError:
            prove_polynomial_metric = None
        if prove_polynomial_metric is not None:
            try:
                sos = prove_polynomial_metric(system, region, property=property,
                                              degree=2 if degree is None else int(degree),
                                              rate=rate, cond_bound=cond_bound)
            except Exception as exc:  # noqa: BLE001 - a failed fallback is only reported
                if tried:
                    tried[-1].checks.append(f"SOS attempt failed: {exc}")
            else:
                if sos.status == CERTIFIED and cond_bound is not None and not (
                        sos.cond is not None and sos.cond <= cond_bound):
                    # the SOS search does not take the bound: its answer does not qualify
                    sos.status = NOT_CERTIFIED
                    sos.reason = f"SOS metric cond {sos.cond} exceeds the bound {cond_bound}"
                if tried and tried[-1].status == CERTIFIED:  # keep the better of the two
                    first = tried[-1]
                    if sos.status == CERTIFIED and sos.rate > first.rate:
                        sos.children.append(first)
                        return sos
                    first.children.append(sos)
                    return first
                if sos.status == CERTIFIED or not tried:
                    return _with_claim(sos, rate) if sos.claim_rate is None else sos
                tried[-1].children.append(sos)
    if tried:
        return tried[-1]
    return Certificate(property=property, status=NOT_CERTIFIED, region=region.to_dict(),
                       reason=f"method {method!r} not applicable to this system")


__all__ = ["verify"]
