"""Certificates of orientation primitives on SO(3) (`dmp.orientation`, issue #16).

An orientation node is certified when (1) its chart node, the positional DMP on
``v = Log(R R_c^T)``, is certified by `dmp.certify.certify` (contraction of (v, z, phase),
unchanged: the dynamics are a positional DMP's), and (2) the motion provably stays in a
geodesic ball ``B(R_c, rho)`` with ``rho < pi``, where the chart is a diffeomorphism and
||v|| is the geodesic distance to R_c. (2) is `invariance_bound`: with the deviation
``e = v - g`` from the chart goal g, ``e(t) = [Phi(t) e(0)]_v + int_0^t h(t - x) a P F(x) dx``
for the critically damped system, with its positive kernel h of integral
``1/(tau^2 l^2) = 1/(alpha_z beta_z)`` and the transition bounded by the push envelope's
rate-0 gain (`dmp.envelope`), so

    ||v(t) - g|| <= G0 (||v(0) - g|| + ||z(0)||) + |a| ||P|| sup ||F|| / (tau^2 l^2)

for all t >= 0, with sup ||F|| proven by `dmp.slope_bound.forcing_sup_bound` (within 0.3 %
of the sampled supremum). Orientation motions are slow against the transformation
system, so F is mostly ``alpha_z beta_z v`` and this is close to the motion's own extent.
A region that reaches the cut locus (rho >= pi) is never certified.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from contraction.certificate import CERTIFIED, NOT_CERTIFIED, Certificate
from contraction.exact import float_above, sqrt_up
from dmp.compose import build
from dmp.coupling import rotation_norm_bound
from dmp.orientation import CUT_MARGIN, OrientationNode, OrientationPrimitive
from dmp.structure import structure_checks

METHOD = "orientation:log_chart"


def invariance_bound(node: OrientationNode) -> tuple[Fraction | None, str]:
    """(B, how) with ``||v(t)|| <= B`` for all t >= 0 proven (module docstring), or
    (None, why not)."""
    from dmp.envelope import push_envelope
    from dmp.phase_envelope import _critically_damped
    from dmp.slope_bound import forcing_sup_bound

    chart = node.chart_node()
    dsys = build(chart)
    structure = structure_checks(dsys)
    if isinstance(structure, str):
        return None, f"structure: {structure}"
    sys_ = _critically_damped(structure.A, 3)
    if sys_ is None:
        return None, "the transformation system is not critically damped (beta_z != alpha_z/4)"
    a, lam = sys_
    p = chart.primitive
    g0 = push_envelope(dsys.alpha_z, dsys.beta_z, dsys.tau).pairs[0][1]  # rate 0
    goal = np.asarray(chart.map_position(p.goal), float)
    x0 = np.asarray(dsys.x0, float)
    start = _norm_above(x0[:3] - goal) + _norm_above(x0[3:6])
    forcing = (Fraction(abs(float(chart.scale))) * rotation_norm_bound(chart.rotation) *
               forcing_sup_bound(p.kind, p.weights, p.alpha_s))
    bound = _norm_above(goal) + g0 * start + forcing * a * a / (lam * lam)
    return Fraction(float_above(bound)), (
        f"||v(t)|| <= ||g|| + G0 (||v0 - g|| + ||z0||) + a ||P|| sup||F|| / (tau^2 l^2) = "
        f"{float_above(bound):.6g} rad for all t >= 0 (G0 = {float(g0):.6g}, the push "
        f"envelope's rate-0 gain; sup||F|| proven on cells; the kernel is positive)")


def certify_orientation(node, radius: float | None = None, opts=None) -> Certificate:
    """Certificate of an orientation node on the geodesic ball of `radius` (rad) around its
    centre, or not certified with the reason. Without `radius` the smallest ball the
    invariance bound proves is stated.
    """
    from dmp.certify import certify

    if isinstance(node, OrientationPrimitive):
        node = node.modulate()
    if not isinstance(node, OrientationNode):
        raise TypeError(f"certify_orientation: expected an OrientationPrimitive or "
                        f"OrientationNode, got {type(node).__name__}")
    region = {"so3": {"centre": [float(x) for x in node.centre]}}
    if radius is not None:
        region["so3"]["geodesic_radius"] = float(radius)
        if not radius < math.pi:
            return _refused(region, f"the region's geodesic radius {radius:g} rad reaches the "
                                    "cut locus (pi), where Log is not a diffeomorphism: no "
                                    "chart holds the claim")
    chart_cert = certify(node.chart_node(), opts)
    if not chart_cert.certified:
        return _refused(region, f"chart: {chart_cert.reason}", [chart_cert])
    bound, how = invariance_bound(node)
    if bound is None:
        return _refused(region, f"invariance: {how}", [chart_cert])
    if radius is None:
        radius = float(bound)
        region["so3"]["geodesic_radius"] = radius
    if not bound <= Fraction(radius) or not bound < math.pi - CUT_MARGIN:
        return _refused(region, f"invariance: the motion is proven to stay within "
                                f"{float(bound):.6g} rad of its centre, not within {radius:g} "
                                "rad (< pi)", [chart_cert])
    region.update(chart_cert.region)
    return Certificate(
        property=chart_cert.property, status=CERTIFIED, rate=chart_cert.rate,
        metric=chart_cert.metric, cond=chart_cert.cond, region=region, method=METHOD,
        checks=[f"the chart v = Log(R R_c^T) maps the geodesic ball of {radius:.6g} rad "
                "around R_c diffeomorphically (radius < pi), ||v|| the geodesic distance",
                how, "contraction of (v, z, phase): the chart node's certificate (a positional "
                "DMP's); Exp is 1-Lipschitz on the ball, so orientations approach each other "
                "at least as fast as their chart coordinates"],
        children=[chart_cert], extra={"label": node.primitive.name or "orientation",
                                      "invariance_bound": str(bound)})


def _refused(region, reason, children=()) -> Certificate:
    return Certificate(property="contraction", status=NOT_CERTIFIED, region=region,
                       method=METHOD, reason=reason, children=list(children))


def _norm_above(x) -> Fraction:
    return sqrt_up(sum((Fraction(float(v)) ** 2 for v in np.ravel(x)), Fraction(0)))
