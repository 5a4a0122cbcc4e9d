"""Combinations of orientation and pose primitives: one chart for the whole plan (#16).

The positional combinations (`dmp.parallel`, `dmp.sequence`) sum the leaves' inputs to one
linear transformation system. On SO(3) that sum is well defined in one tangent space: all
leaves of a plan are written in the chart ``v = Log(R R_c^T)`` at one centre R_c (by
default the last leaf's: where a sequence ends). A leaf whose own centre is R_c enters as
it is: a parallel combination is then the weighted sum of the leaves' rotation vectors at
their common goal, exactly. A leaf with another centre (a sequence from one goal to
another, or a parallel of movements about different orientations) is not linear in that
chart (``Log(Exp(v) C R_c^T)`` is not linear in v), so it is re-learned there: its own
motion (`dmp.orientation.chart_motion`), mapped to the plan's chart, is learned again with
the same kind, gains and basis (`relearned_in_chart`; the re-learned leaf reproduces the
leaf to its fit error, measured in tests/orientation). The plan is then a positional tree
on the chart, certified and rolled out as one (`dmp.orientation_certify`,
`dmp.orientation.rollout_orientation`); its state is continuous, and so is the orientation
Exp(v) R_c (no jump at window edges). Every leaf must stay below pi - CUT_MARGIN from R_c,
or the plan is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contraction.errors import InputError
from dmp import quaternion as qt
from dmp.combine import parallel, sequence
from dmp.orientation import (
    OrientationNode,
    OrientationPrimitive,
    _unit,
    as_orientation_node,
    chart_motion,
    learn_orientation,
)

#: Two centres closer than this (rad) are the same chart: a leaf within it of the plan's
#: centre enters unchanged, its motion turned by at most this angle (demo files write
#: quaternions to 12 digits, so a goal and a mean read from two files differ by ~1e-12).
SAME_CENTRE = 1e-9


@dataclass(frozen=True, eq=False)
class OrientationPlan:
    """A parallel or sequence of orientation (or pose) nodes written in one chart.

    Attributes
    ----------
    chart : dmp.Parallel or dmp.Sequence
        The positional tree on the chart coordinates.
    centre : ndarray, shape (4,)
    n_position : int
        0 or 3 (every leaf alike).
    relearned : tuple of str
        Names of the leaves that were re-learned in this chart.
    """

    chart: object
    centre: np.ndarray
    n_position: int
    relearned: tuple = ()

    def chart_node(self):
        return self.chart


def orientation_parallel(nodes, weights, centre=None) -> OrientationPlan:
    """Parallel combination on SO(3): ``v = sum_j w_j v_j`` in the chart at `centre`
    (default: the last node's centre)."""
    leaves, c, n_pos, again = _in_one_chart(nodes, centre, "orientation_parallel")
    return OrientationPlan(parallel(leaves, weights), c, n_pos, again)


def orientation_sequence(nodes, t_offsets, windows, centre=None) -> OrientationPlan:
    """Sequential combination on SO(3) with the positional windows and offsets, in the chart
    at `centre` (default: the last node's centre, where the sequence ends)."""
    leaves, c, n_pos, again = _in_one_chart(nodes, centre, "orientation_sequence")
    return OrientationPlan(sequence(leaves, t_offsets, windows), c, n_pos, again)


def _in_one_chart(nodes, centre, where):
    nodes = [as_orientation_node(nd, where) for nd in nodes]
    if not nodes:
        raise ValueError(f"{where}: expected at least one node")
    n_pos = {nd.n_position for nd in nodes}
    if len(n_pos) != 1:
        raise ValueError(f"{where}: expected only orientation or only pose nodes")
    c = nodes[-1].centre if centre is None else _unit(centre, where, "centre")
    leaves, again = [], []
    for nd in nodes:
        same = qt.angle(qt.multiply(nd.centre, qt.conjugate(c))) <= SAME_CENTRE
        if isinstance(nd, OrientationPlan):  # a plan nests in a plan of its own chart
            if not same:
                raise ValueError(f"{where}: a nested orientation plan must share the outer "
                                 "plan's centre (its leaves are written in its chart); pass "
                                 "centre= to both, or combine its primitives in one level")
            leaves.append(nd.chart)
            again.extend(nd.relearned)
        elif same:
            leaves.append(nd.chart_node())
        else:
            leaves.append(relearned_in_chart(nd, c).modulate().chart_node())
            again.append(nd.primitive.name or "?")
    return leaves, c, n_pos.pop(), tuple(again)


def relearned_in_chart(node: OrientationNode, centre: np.ndarray) -> OrientationPrimitive:
    """The node's movement learned again in the chart at `centre` from its own motion
    (`chart_motion`: deterministic samples; the plan is certified as a whole), its
    modulation included: the result is unmodulated at time scale 1.

    A discrete leaf is sampled over its duration (its goal: where it is then); a
    rhythmic one over one period after its start-up transient, so that the samples are its
    periodic motion, starting at its starting phase. Either keeps its tau.
    """
    p = node.primitive.chart
    tau = p.tau * node.time_scale
    dt = min(1e-3, tau / 500)
    if p.kind == "discrete":
        # exactly its own duration, so the re-learned leaf keeps its tau (no re-timing in
        # the plan); its goal is then where the leaf is at tau (its goal to the fit error;
        # setting the exact goal there would put a kink into the samples' derivatives)
        dt = tau / math.ceil(tau / dt)
        traj = chart_motion(node, dt, tau)
        t, sl = traj.t, slice(None)
    else:
        period = 2 * math.pi * tau
        dt = period / math.ceil(period / dt)  # whole steps per period
        per = int(round(period / dt))
        # whole periods, so the oscillator is at the phase it started with, and at least
        # 20 time constants 2 tau / alpha_z of the transformation system, so the start-up
        # transient has gone (e^-20)
        k0 = per * max(1, math.ceil(40 * tau / p.alpha_z / period))
        traj = chart_motion(node, dt, (k0 + per) * dt)
        sl = slice(k0, k0 + per + 1)
        t = traj.t[sl] - traj.t[k0]
    q = traj.q[sl]
    pos = None if traj.p is None else traj.p[sl]
    try:
        return learn_orientation(t, q, p.kind, centre, p=pos, name=p.name,
                                 source=f"leaf {p.name or '?'} in the plan's chart",
                                 alpha_z=p.alpha_z, beta_z=p.beta_z, alpha_s=p.alpha_s,
                                 n_basis=p.n_basis, gamma=p.gamma)
    except InputError as err:
        raise InputError(err.source, err.field, f"{err.expected} (a plan's leaves must all "
                         "lie within pi of its centre)") from None

