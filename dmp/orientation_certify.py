"""Certificates of orientation primitives on SO(3) (`dmp.orientation`, issue #16).

An orientation node is certified when (1) its chart node, the positional DMP on
``v = Log(R R_c^T)``, is certified by `dmp.certify.certify` (contraction of (v, z, phase),
unchanged: the dynamics are a positional DMP's), and (2) the motion provably stays in a
geodesic ball ``B(R_c, rho)`` with ``rho < pi``, where the chart is a diffeomorphism and
||v|| is the geodesic distance to R_c. (2) is `invariance_bound`: the validated enclosure
of the chart motion by `dmp.invariance.position_bound` where it applies (discrete and
rhythmic leaves, re-timed discrete leaves, in parallel and sequence trees; within about
0.5 % of the motion), else `kernel_bound` (re-timed oscillators, oscillators of different
periods):
with the deviation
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
from contraction.errors import BeyondRange
from contraction.exact import decimal_above, float_above, sqrt_up
from dmp.compose import build
from dmp.coupling import rotation_norm_bound
from dmp.orientation import CUT_MARGIN, as_orientation_node
from dmp.phase_envelope import _critically_damped, _leaf_factors, _position_gain
from dmp.structure import structure_checks

METHOD = "orientation:log_chart"


def invariance_bound(node) -> tuple[Fraction | None, str]:
    """(B, how) with ``||v(t)|| <= B`` for all t >= 0 proven, or (None, why not), for an
    orientation or pose node or plan: the validated enclosure of `dmp.invariance` where it
    applies (within about 0.5 % of the motion), else the kernel bound (module docstring)."""
    from dmp.invariance import position_bound

    node = as_orientation_node(node, "invariance_bound")
    try:
        return _invariance_bound(node, position_bound)
    except BeyondRange as err:
        return None, f"a bound of the proof is out of range: {err}"
    except (OverflowError, ZeroDivisionError) as err:  # e.g. a time scale of 1e-300
        return None, f"a number of the proof is out of range ({type(err).__name__}: {err})"


def _invariance_bound(node, position_bound):
    tight = position_bound(orientation_part(node), centre=np.zeros(3))
    if tight.bound is not None:  # within ~0.5 %: the kernel bound is never below it by much
        return Fraction(float_above(tight.bound)), (
            f"||v(t)|| <= {float_above(tight.bound):.6g} rad for all t >= 0: validated "
            f"enclosure of the chart motion (dmp.invariance, horizon {float(tight.horizon):.4g}"
            f" s, step {float(tight.step):.3g} s, then the tail)")
    kernel, how = kernel_bound(node)
    if kernel is None:
        return None, f"{how}; {tight.reason}"
    return kernel, how


def orientation_part(node):
    """The chart node restricted to its three orientation coordinates: a pose's orientation
    block is a DMP of its own (the dimensions are decoupled; one phase drives both)."""
    from dataclasses import replace

    from dmp.combine import Modulated, as_node

    chart = as_node(node.chart_node(), "orientation_part")
    if node.n_position == 0:
        return chart
    o = slice(node.n_position, node.n_position + 3)

    def cut(nd):
        if isinstance(nd, Modulated):
            p = nd.primitive
            sub = replace(p, weights=np.ascontiguousarray(p.weights[:, o]), y0=p.y0[o],
                          yd0=p.yd0[o], goal=p.goal[o], dims=tuple(p.dims[o]) if p.dims
                          else ())
            return replace(nd, primitive=sub, rotation=np.asarray(nd.rotation)[o, o],
                           offset=np.asarray(nd.offset)[o])
        return replace(nd, nodes=tuple(cut(c) for c in nd.nodes), rotation=np.eye(3),
                       offset=None if nd.offset is None else np.asarray(nd.offset)[o])

    return cut(chart)


def kernel_bound(node) -> tuple[Fraction | None, str]:
    """(B, how) from the kernel argument of the module docstring, or (None, why not)."""
    from dmp.combine import Modulated, as_node
    from dmp.envelope import push_envelope

    node = as_orientation_node(node, "kernel_bound")
    chart = as_node(node.chart_node(), "kernel_bound")
    dsys = build(chart)
    structure = structure_checks(dsys)
    if isinstance(structure, str):
        return None, f"structure: {structure}"
    n = dsys.n_dims
    shared = _critically_damped(structure.A, n)
    if shared is None:
        return None, "the transformation system is not critically damped (beta_z != alpha_z/4)"
    o = slice(node.n_position, node.n_position + 3)
    g0 = push_envelope(dsys.alpha_z, dsys.beta_z, dsys.tau).pairs[0][1]  # rate 0
    x0 = np.asarray(dsys.x0, float)
    leaves = list(_leaf_factors(chart, Fraction(1)))
    if isinstance(chart, Modulated):  # about the goal: the input is then a P F alone
        goal = np.asarray(chart.map_position(chart.primitive.goal), float)[o]
        u_sup, _ = _leaf_input(chart, o, n)
        start = _norm_above(x0[:n][o] - goal) + _norm_above(x0[n:2 * n][o])
        bound = _norm_above(goal) + g0 * start + u_sup * _position_gain(shared, Fraction(0))
    else:
        u_sup = Fraction(0)
        for (label, leaf, _sl, _s), (_leaf, w) in zip(dsys.leaves, leaves, strict=True):
            if label in dsys.retimed:
                own = _critically_damped(structure.own_A[label], n)
                if own is None:
                    return None, f"leaf {label}'s own transformation system is not critically " \
                                 "damped"
                part = _retimed_input(leaf, o, n, own, dsys.retimed[label], x0)
            else:
                part = _leaf_input(leaf, o, n)[1]
            u_sup += w * part
        start = _norm_above(x0[:n][o]) + _norm_above(x0[n:2 * n][o])
        bound = g0 * start + u_sup * _position_gain(shared, Fraction(0))
    return Fraction(float_above(bound)), (
        f"||v(t)|| <= {float_above(bound):.6g} rad for all t >= 0: the push envelope's rate-0 "
        f"gain {float(g0):.6g} on the start, plus sup ||u|| times the integral of the positive "
        "kernel of the critically damped system (sup ||F|| proven on cells)")


#: Padding of the goal term ``fl(alpha_z beta_z g)``: the graph holds it rounded (twice).
_ROUNDING = Fraction(1) + Fraction(1, 2**50)


def _leaf_input(leaf, o, n) -> tuple[Fraction, Fraction]:
    """Bounds of ``||(a R F)_o||`` and of ``||(a R (F + K g))_o||`` over the whole phase."""
    from dmp.slope_bound import forcing_sup_bound

    p = leaf.primitive
    a = Fraction(abs(float(leaf.scale))) * rotation_norm_bound(leaf.rotation)
    forcing = a * forcing_sup_bound(p.kind, np.asarray(p.weights, float)[:, _rows(leaf, o, n)],
                                    p.alpha_s)
    K = Fraction(float(p.alpha_z * p.beta_z))
    goal = a * K * _norm_above(np.asarray(p.goal, float)[_rows(leaf, o, n)]) * _ROUNDING
    offset = K * _norm_above(np.asarray(leaf.offset, float)[o]) * _ROUNDING
    return forcing, forcing + goal + offset


def _rows(leaf, o, n):
    """The primitive's dimensions that the rotation maps onto the slice o: a pose's rotation
    is block diagonal (positions, orientations), so those of o itself."""
    R = np.asarray(leaf.rotation, float)
    mask = np.zeros(n, bool)
    mask[o] = True
    if np.any(R[mask][:, ~mask]) or np.any(R[~mask][:, mask]):
        raise ValueError("the rotation mixes positions and orientations")
    return o


def _retimed_input(leaf, o, n, own, retimed, x0) -> Fraction:
    """Bound of the shared system's input ``c_p p + c_y y_l + c_z z_l`` from a re-timed leaf
    (`dmp.compose.retiming`): its own system's y_l and z_l bounded like the shared one's
    position (transition plus kernel), z_l with the kernel ``a (1 - l t) e^{-l t}`` whose
    integral of the modulus is ``2 a / (e l)`` and the transition ``|phi_21| <= b/(l e)``,
    ``|phi_22| <= 1``."""
    from flint import arb

    from dmp.envelope import _upper, push_envelope

    sl, tau_l, coef = retimed
    c_p, c_y, c_z = (abs(Fraction(float(c))) for c in coef)
    a, lam = own
    p = leaf.primitive
    _, u = _leaf_input(leaf, o, n)
    y0 = x0[sl][:n][o]
    z0 = x0[sl][n:2 * n][o]
    goal_free = _norm_above(y0) + _norm_above(z0)
    g0 = push_envelope(p.alpha_z, p.beta_z, tau_l).pairs[0][1]
    y_bound = g0 * goal_free + u * _position_gain(own, Fraction(0))
    b = lam * lam / a  # the graph's exact b: critical damping, c^2 = 4 a b with l = c / 2
    inv_e = _upper(1 / arb(1).exp())
    z_bound = b * inv_e / lam * _norm_above(y0) + _norm_above(z0) + u * 2 * a * inv_e / lam
    return c_p * u + c_y * y_bound + c_z * z_bound


#: A ball stated without a given radius is the invariance bound widened by this much (and
#: rounded up to 6 digits), so that a re-check on another machine, whose re-learned leaves
#: may differ in the last bits, proves it too.
RADIUS_MARGIN = Fraction(1, 10**6)


def certify_orientation(node, radius: float | None = None, opts=None,
                        progress=None) -> Certificate:
    """Certificate of an orientation node on the geodesic ball of `radius` (rad) around its
    centre, or not certified with the reason. Without `radius` the ball stated is the
    invariance bound widened by `RADIUS_MARGIN`.
    """
    from dmp.certify import certify

    node = as_orientation_node(node, "certify_orientation")
    region = {"so3": {"centre": [float(x) for x in node.centre]}}
    if radius is not None:
        region["so3"]["geodesic_radius"] = float(radius)
        if not radius < math.pi - CUT_MARGIN:  # the checker's rule, said up front
            return _refused(region, f"the region's geodesic radius {radius:.9g} rad reaches "
                                    f"the cut locus (pi, less a margin of {CUT_MARGIN:g}), "
                                    "where Log is not a diffeomorphism: no chart holds the "
                                    "claim")
    chart_cert = certify(node.chart_node(), opts, progress=progress)
    if not chart_cert.certified:
        return _refused(region, f"chart: {chart_cert.reason}", [chart_cert])
    bound, how = invariance_bound(node)
    if bound is None:
        return _refused(region, f"invariance: {how}", [chart_cert])
    if radius is None:
        radius = float(decimal_above(bound * (1 + RADIUS_MARGIN), 6))
        region["so3"]["geodesic_radius"] = radius
    if not bound < math.pi - CUT_MARGIN:
        return _refused(region, f"invariance: the motion is proven to stay within "
                                f"{float(bound):.6g} rad of its centre, which reaches the cut "
                                f"locus (pi, less a margin of {CUT_MARGIN:g}): no ball below pi "
                                "is proven", [chart_cert])
    if not bound <= Fraction(radius):
        return _refused(region, f"invariance: the motion is proven to stay within "
                                f"{float(bound):.9g} rad of its centre, not within the "
                                f"region's {radius:.9g} rad", [chart_cert])
    region.update(chart_cert.region)
    return Certificate(
        property=chart_cert.property, status=CERTIFIED, rate=chart_cert.rate,
        metric=chart_cert.metric, cond=chart_cert.cond, region=region, method=METHOD,
        checks=[f"the chart v = Log(R R_c^T) maps the geodesic ball of {radius:.6g} rad "
                "around R_c diffeomorphically (radius < pi), ||v|| the geodesic distance",
                how, "contraction of (v, z, phase): the chart node's certificate (a positional "
                "DMP's); Exp is 1-Lipschitz on the ball, so orientations approach each other "
                "at least as fast as their chart coordinates"],
        children=[chart_cert], extra={"label": _label(node), "invariance_bound": str(bound)})


def _refused(region, reason, children=()) -> Certificate:
    prop = children[0].property if children else "contraction"  # the chart's, if known
    return Certificate(property=prop, status=NOT_CERTIFIED, region=region,
                       method=METHOD, reason=reason, children=list(children))


def _norm_above(x) -> Fraction:
    return sqrt_up(sum((Fraction(float(v)) ** 2 for v in np.ravel(x)), Fraction(0)))


def _label(node) -> str:
    prim = getattr(node, "primitive", None)
    return (prim.name if prim is not None else "") or "orientation"


#: Certificates by what they are about (the chart tree's content, the centre, the radius,
#: the options), so that rolling out one primitive again re-uses its proof.
_memo: dict = {}
_MEMO_SIZE = 64


def orientation_certificate(node, radius=None, options=None) -> Certificate:
    """`certify_orientation`, memoised by content (`dmp.combine.node_key` of the chart)."""
    from dmp.combine import node_key

    node = as_orientation_node(node, "orientation_certificate")
    key = (node_key(node.chart_node()), np.asarray(node.centre, float).tobytes(),
           node.n_position, radius, options)
    if key not in _memo:
        if len(_memo) >= _MEMO_SIZE:
            _memo.pop(next(iter(_memo)))
        _memo[key] = certify_orientation(node, radius, options)
    return _memo[key]
