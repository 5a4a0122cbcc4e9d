"""Contraction of combined systems from their parts' certificates.

Each combination rule of "Combining Movement Primitives with Contraction Theory"
(Nah, Lachner, Hogan, Slotine; arXiv 2501.09198, Sec. II) is one function. They
take certified children (constant metrics as exact rationals, exact rates) and
return a certificate whose metric and rate are built explicitly, in exact
arithmetic, with the preconditions they checked listed in ``checks``. A failed
precondition gives a "not certified" certificate naming it; nothing is assumed.

Each docstring names the statement (and its section) and derives it. The paper's
sequential combination of Wang and Slotine (Sec. II-B-3), which couples a second
system to a first, is `contraction.sequential.sequential_combination`: it needs a
proof of ``f - u`` itself, not only the parts' certificates.
"""

from __future__ import annotations

import math
from fractions import Fraction

from contraction.certificate import CERTIFIED, NOT_CERTIFIED, Certificate
from contraction.errors import BeyondRange
from contraction.exact import dyadic_above, eigen_bounds, is_positive_definite, to_float

CONTRACTION, TRANSVERSE = "contraction", "transverse_contraction"


def _fail(prop, region, reason, children, method) -> Certificate:
    return Certificate(property=prop, status=NOT_CERTIFIED, region=region, reason=reason,
                       children=list(children), method=method)


def _constant_metric(cert: Certificate) -> list[list[Fraction]] | None:
    m = cert.metric
    if not m or not all(isinstance(v, Fraction | int) for row in m for v in row):
        return None
    return [[Fraction(v) for v in row] for row in m]


def _block_diag(blocks: list[list[list[Fraction]]]) -> list[list[Fraction]]:
    n = sum(len(b) for b in blocks)
    out = [[Fraction(0)] * n for _ in range(n)]
    k = 0
    for b in blocks:
        for i, row in enumerate(b):
            out[k + i][k:k + len(b)] = row
        k += len(b)
    return out


def _cond(*blocks: tuple[list[list[Fraction]], Fraction]) -> float:
    """Rigorous upper bound of cond(diag(s_1 B_1, s_2 B_2, ...)) from per-block bounds.

    Bounding each block separately keeps the bounds tight when the scales differ
    by many orders of magnitude (a single eigenvalue search would lose the small end).
    """
    los, his = [], []
    for b, scale in blocks:
        lo, hi = eigen_bounds(b)
        los.append(scale * lo)
        his.append(scale * hi)
    cond = to_float(max(his) / min(los)) * (1 + 1e-12)
    if not math.isfinite(cond):
        raise BeyondRange("cond(M) is beyond the float range")
    return cond


def _precheck(children, method, region):
    """Common preconditions: every child certified, with an exact constant metric."""
    prop = TRANSVERSE if any(c.property == TRANSVERSE for c in children) else CONTRACTION
    for i, c in enumerate(children):
        if not c.certified:
            return None, _fail(prop, region, f"part {i} is not certified: {c.reason}", children,
                               method)
        if _constant_metric(c) is None:
            return None, _fail(prop, region, f"part {i} has no exact constant metric (this rule "
                               "needs one)", children, method)
    return prop, None


def _start(children, method, region):
    """Shared preconditions of the sum rules: parts certified, one exact common metric.

    Returns (property, common metric, failure certificate or None, region).
    """
    region = region if region is not None else (children[0].region if children else {})
    if not children:
        return CONTRACTION, None, _fail(CONTRACTION, region, "no parts to combine", children,
                                        method), region
    prop, bad = _precheck(children, method, region)
    if bad:
        return prop, None, bad, region
    m0 = _constant_metric(children[0])
    for i, c in enumerate(children[1:], start=1):
        if _constant_metric(c) != m0:
            return prop, None, _fail(prop, region, f"parts 0 and {i} have different metrics; "
                                     "this rule needs one common metric", children,
                                     method), region
    return prop, m0, None, region


def parallel_combination(children: list[Certificate], weights, region: dict | None = None
                         ) -> Certificate:
    """Parallel combination: ``f = sum_i w_i f_i`` on one state space (Sec. II).

    If every ``f_i`` contracts with the SAME metric M at rate ``lambda_i`` and
    ``w_i >= 0``, then ``sum_i w_i (M J_i + J_i^T M) <= -2 (sum_i w_i lambda_i) M``: the
    sum contracts in M at rate ``sum_i w_i lambda_i`` (which must be > 0).
    """
    method = "theorem:parallel_combination"
    prop, m0, bad, region = _start(children, method, region)
    if bad:
        return bad
    if prop == TRANSVERSE:
        return _fail(prop, region, "parallel combination of transverse certificates needs a "
                     "common flow direction; not supported", children, method)
    w = [Fraction(v) for v in weights]
    if len(w) != len(children):
        return _fail(prop, region, f"{len(w)} weights for {len(children)} parts", children,
                     method)
    if any(v < 0 for v in w):
        return _fail(prop, region, f"weights must be >= 0, got {[float(v) for v in w]}",
                     children, method)
    rate = sum((wi * c.rate for wi, c in zip(w, children, strict=True)), Fraction(0))
    if rate <= 0:
        return _fail(prop, region, "the weighted rate sum is not positive", children, method)
    return Certificate(property=prop, status=CERTIFIED, region=region, rate=rate, metric=m0,
                       cond=_cond((m0, Fraction(1))), method=method, children=list(children),
                       checks=["every part certified", "one common exact metric",
                               "weights >= 0", "rate = sum_i w_i lambda_i"],
                       extra={"weights": [str(v) for v in w]})


def time_varying_parallel_combination(children: list[Certificate], min_total_activation,
                                      region: dict | None = None) -> Certificate:
    """Parallel combination with time-varying weights: ``f = sum_i sigma_i(t) f_i``
    (Sec. II-B-1, which allows alpha_i(t) > 0).

    Activations ``sigma_i(t) in [0, 1]`` are bounded (and smooth, so solutions
    exist and are unique); if every ``f_i`` contracts in the same metric M at
    rate ``lambda_i`` and ``sum_i sigma_i(t) >= sigma_min > 0`` for all t, then at
    every t the sum contracts at rate ``sum_i sigma_i(t) lambda_i >= sigma_min
    min_i lambda_i``. The certificate promises that rate uniformly in t >= 0. The paper's
    ``alpha_i(t) > 0`` alone gives no uniform rate: ``dx/dt = -e^{-t} x`` shrinks the
    distance of two solutions by the factor e^{-1} in all, never to 0.

    A DMP sequence (the paper's Application 2) is not this sum of vector fields: its
    activations weight the INPUTS of one transformation system, ``f + B sum_i alpha_i(t)
    p_i`` (Remark 1's form, with ``sum_i alpha_i`` 0 in a gap and up to the number of
    overlapping windows elsewhere). The transformation system contracts whatever its
    input, so `dmp.certify` proves a sequence by `hierarchical_combination`, the
    activations entering only through their bound 1 on the coupling, and its rate does
    not depend on them; the node keeps this rule's name as its method.
    """
    method = "theorem:time_varying_parallel_combination"
    prop, m0, bad, region = _start(children, method, region)
    if bad:
        return bad
    smin = Fraction(min_total_activation)
    if smin <= 0:
        return _fail(prop, region, "the activations can all vanish at once (sum of "
                     "activations not bounded away from 0)", children, method)
    rate = smin * min(c.rate for c in children)
    return Certificate(property=prop, status=CERTIFIED, region=region, rate=rate, metric=m0,
                       cond=_cond((m0, Fraction(1))), method=method, children=list(children),
                       checks=["every part certified", "one common exact metric",
                               f"sum of activations >= {smin}", "uniform in t >= 0"])


def independent_combination(children: list[Certificate], region: dict | None = None
                            ) -> Certificate:
    """Uncoupled subsystems side by side: block-diagonal metric, the smallest rate.

    The special case of the hierarchical combination with zero coupling. With
    transverse parts, displacements transverse to each part's own flow shrink
    (each rhythmic part keeps its own neutral phase direction).
    """
    method = "theorem:independent_combination"
    region = region if region is not None else {}
    if not children:
        return _fail(CONTRACTION, region, "no parts to combine", children, method)
    prop, bad = _precheck(children, method, region)
    if bad:
        return bad
    blocks = [_constant_metric(c) for c in children]
    m = _block_diag(blocks)
    rate = min(c.rate for c in children)
    neutral = [c.extra.get("label", i) for i, c in enumerate(children)
               if c.property == TRANSVERSE]
    return Certificate(property=prop, status=CERTIFIED, region=region, rate=rate, metric=m,
                       cond=_cond(*((b, Fraction(1)) for b in blocks)), method=method,
                       children=list(children),
                       checks=["every part certified", "no coupling between parts",
                               "block-diagonal metric", "rate = min of the parts' rates"],
                       extra={"neutral_directions": neutral} if neutral else {})


def hierarchical_combination(driven: Certificate, driver: Certificate, coupling,
                             *, rate=None, rate_fraction=Fraction(9, 10),
                             region: dict | None = None) -> Certificate:
    """Hierarchical combination ``dx1 = f1(x1, x2, t)``, ``dx2 = f2(x2, t)`` (Sec. II).

    With ``M1 J11 + J11^T M1 <= -2 l1 M1``, ``M2 J22 + J22^T M2 <= -2 l2 M2`` and the
    coupling bounded in the metrics, ``||Theta1 J12 Theta2^-1|| <= k`` where
    ``M = Theta^T Theta``, the metric ``diag(M1, c M2)`` proves rate ``l`` whenever
    ``l < min(l1, l2)`` and ``4 c (l1 - l)(l2 - l) >= k^2``:
    with ``u_i = |Theta_i dx_i|``, ``d/dt (u1^2 + c u2^2) <= -2 l1 u1^2 + 2 k u1 u2 -
    2 c l2 u2^2 <= -2 l (u1^2 + c u2^2)`` exactly when the 2x2 matrix
    ``[[2(l1 - l), -k], [-k, 2c(l2 - l)]]`` is positive semidefinite. Without coupling
    (k = 0) that holds at ``l = min(l1, l2)`` with c = 1: the independent combination.

    With a transverse-contracting driver (the paper's Remark 2) the same pointwise bound holds
    for displacements whose driver part is transverse to the driver's flow.

    Parameters
    ----------
    driven, driver : Certificate
        Certified, with exact constant metrics M1 (n1, n1) and M2 (n2, n2).
    coupling : Fraction
        Rigorous bound of ``sup ||J12||_2`` (Euclidean) over the region and all t.
        It is converted to the metric norms with exact eigenvalue bounds:
        ``k = sqrt(lambda_max(M1) / lambda_min(M2)) * coupling``.
    rate : Fraction, optional
        The rate to prove (< min(l1, l2)); default ``rate_fraction * min(l1, l2)``, or
        ``min(l1, l2)`` itself when the coupling is zero. Closer to the minimum costs a
        larger c, so a larger cond(M).
    """
    method = "theorem:hierarchical_combination"
    kids = [driven, driver]
    region = region if region is not None else {}
    prop, bad = _precheck(kids, method, region)
    if bad:
        return bad
    if driven.property == TRANSVERSE:
        return _fail(prop, region, "the driven part must be contracting (not only "
                     "transversally)", kids, method)
    l1, l2 = Fraction(driven.rate), Fraction(driver.rate)
    lmin = min(l1, l2)
    coupling = Fraction(coupling)
    if coupling < 0:
        return _fail(prop, region, "coupling bound must be >= 0", kids, method)
    m1, m2 = _constant_metric(driven), _constant_metric(driver)
    _, hi1 = eigen_bounds(m1)
    lo2, _ = eigen_bounds(m2)
    if lo2 <= 0:
        return _fail(prop, region, "driver metric not positive definite", kids, method)
    k2 = hi1 / lo2 * coupling**2  # k^2, exactly (no square root needed)
    if rate is not None:
        lam = Fraction(rate)
    else:
        lam = lmin if k2 == 0 else Fraction(rate_fraction) * lmin
    # without coupling the parts are independent and min(l1, l2) itself is proven
    if not (0 < lam < lmin or (k2 == 0 and lam == lmin > 0)):
        return _fail(prop, region, f"rate {float(lam):g} must lie in (0, min(l1, l2) = "
                     f"{float(lmin):g}) (or equal it without coupling)", kids, method)
    c = k2 / (4 * (l1 - lam) * (l2 - lam)) if k2 > 0 else Fraction(1)
    c = _round_up(c)
    # re-check the 2x2 condition exactly with the rounded c
    if not (4 * c * (l1 - lam) * (l2 - lam) >= k2 and c > 0):
        return _fail(prop, region, "internal: block weight failed its exact check", kids,
                     method)
    m = _block_diag([m1, [[c * v for v in row] for row in m2]])
    if not is_positive_definite(m):
        return _fail(prop, region, "combined metric not positive definite", kids, method)
    checks = ["both parts certified with exact constant metrics",
              f"coupling sup||J12|| <= {float(coupling):.6g} (rigorous bound)",
              "k^2 = lambda_max(M1)/lambda_min(M2) * coupling^2 from exact eigenvalue bounds",
              "4 c (l1 - l)(l2 - l) >= k^2 checked exactly",
              "block metric diag(M1, c M2) positive definite (exact LDL^T)"]
    extra = {"block_weight": str(c), "k_squared": str(k2),
             "rates": {"driven": str(l1), "driver": str(l2)}}
    if driver.extra.get("neutral_directions"):
        extra["neutral_directions"] = driver.extra["neutral_directions"]
    return Certificate(property=prop, status=CERTIFIED, region=region, rate=lam, metric=m,
                       cond=_cond((m1, Fraction(1)), (m2, c)), method=method, checks=checks,
                       children=kids, extra=extra)


def _round_up(c: Fraction, bits: int = 24) -> Fraction:
    """A short dyadic rational >= c (keeps metric entries small)."""
    return dyadic_above(c, bits)
