"""The sequential combination of Wang and Slotine (paper Sec. II-B-3).

    dx1/dt = f(x1, t)
    dx2/dt = f(x2, t) + u(x1) - u(x2)

"If f - u is contracting, then x2(t) -> x1(t)." Both solutions solve the same system
``dy/dt = g(y, t) + w(t)`` with ``g = f - u`` and the input ``w(t) = u(x1(t))``: x1
because ``f = g + u``, x2 by its definition. An input that depends on t only does not
change the Jacobian, so a proof that g contracts in a metric M at rate lambda is a
proof for that system, and its two solutions x1, x2 converge:
``|x2(t) - x1(t)|_M <= e^(-lambda t) |x2(0) - x1(0)|_M``.

Over a region rather than everywhere this needs the segment between x1(t) and x2(t) to
stay where the proof holds: with a constant metric on a box (convex) it does whenever
both solutions are in the box, which is the hypothesis the certificate states (it is not
proven: whether x1 and x2 stay in the box depends on their starts and on f). A
state-dependent metric would need the same of its geodesics, which we cannot check, so
this rule asks for a constant one.
"""

from __future__ import annotations

from fractions import Fraction

import casadi as ca

from contraction.certificate import NOT_CERTIFIED, Certificate
from contraction.region import Box
from contraction.system import System

METHOD = "theorem:sequential_combination"


def sequential_combination(system: System, u: ca.SX, region: Box, *, rate=None,
                           metric: ca.SX | None = None,
                           t_range: tuple[float, float] | None = None,
                           budget: int = 4096) -> Certificate:
    """Prove that the follower ``dx2 = f(x2, t) + u(x1) - u(x2)`` converges to ``x1``.

    Parameters
    ----------
    system : System
        The leader ``dx1/dt = f(x1, t)``, shape (n,).
    u : casadi.SX, shape (n, 1)
        The coupling ``u(x)``, an expression in ``system.x`` only (the paper's u does not
        read t).
    region : Box, dimension n
        Where the proof of ``f - u`` holds; the promise is for as long as both solutions
        stay in it.
    rate : Fraction, int or float, optional
        The convergence rate to prove (taken exactly); default: the best found.
    metric : casadi.SX (n, n), optional
        A constant metric to check; default: one is searched for.
    t_range : (float, float), optional
        Needed when f depends on t (`contraction.verify`).

    Returns
    -------
    Certificate
        Method ``theorem:sequential_combination``; its child is the certificate of
        ``f - u`` (contraction, constant metric), its rate and metric are the follower's
        convergence rate and metric. Not certified, with the reason, when u is not of
        the right form, the metric is not constant or ``f - u`` is not proven contracting.
    """
    from contraction.verify import verify

    region_dict = region.to_dict()
    u = ca.SX(u)
    if u.shape != (system.n, 1):
        return _refuse(region_dict, f"u must have shape ({system.n}, 1) like f, got "
                       f"{u.shape}")
    if ca.depends_on(u, system.t):
        return _refuse(region_dict, "u reads t; the rule needs u(x) (a time-varying "
                       "coupling is an input, which this rule does not cover)")
    states = ca.symvar(system.x)
    if any(not any(ca.is_equal(v, w) for w in states) for v in ca.symvar(u)):
        return _refuse(region_dict, "u reads symbols that are not states of the system")
    if metric is not None and ca.symvar(ca.SX(metric)):
        return _refuse(region_dict, "the metric must be constant (no states, t or other "
                       "symbols): with a state-dependent one the segment argument needs its "
                       "geodesics in the region")
    g = System(x=system.x, f=system.f - u, t=system.t, names=system.names,
               blocks=dict(system.blocks), info={**system.info, "rule": "f - u"})
    part = verify(g, region, "contraction", metric=metric, rate=rate,
                  method="given" if metric is not None else "constant",
                  t_range=t_range, budget=budget)
    part.extra = {**part.extra, "label": "f - u"}
    if not part.certified:
        return Certificate(property="contraction", status=NOT_CERTIFIED, region=region_dict,
                           method=METHOD, children=[part],
                           reason=f"f - u is not proven contracting: {part.reason}")
    if metric is not None:  # constant (checked above): its values, exactly as the graph has them
        values = ca.DM(ca.evalf(ca.SX(metric)))
        n = values.shape[0]
        # the symmetric part, which is what the proof checked
        part_metric = [[(Fraction(float(values[i, j])) + Fraction(float(values[j, i]))) / 2
                        for j in range(n)] for i in range(n)]
    else:
        part_metric = part.metric
    if not _constant(part_metric):
        return Certificate(property="contraction", status=NOT_CERTIFIED, region=region_dict,
                           method=METHOD, children=[part],
                           reason="the proof of f - u has a state-dependent metric; the "
                           "rule needs a constant one")
    return Certificate(
        property="contraction", status=part.status, region=region_dict, rate=part.rate,
        metric=part_metric, cond=part.cond, method=METHOD, children=[part],
        claim_rate=part.claim_rate, claim_holds=part.claim_holds,
        checks=["u depends on x only",
                f"f - u contracts at rate {float(part.rate):.6g} in a constant metric on the "
                "box (child certificate)",
                "x1 and x2 both solve dy/dt = (f - u)(y, t) + u(x1(t)): they converge at "
                "that rate in the metric while both stay in the box (convex)"])


def _constant(metric) -> bool:
    return bool(metric) and all(isinstance(v, Fraction | int) for row in metric for v in row)


def _refuse(region: dict, reason: str) -> Certificate:
    return Certificate(property="contraction", status=NOT_CERTIFIED, region=region,
                       method=METHOD, reason=f"precondition failed: {reason}")
