"""Turn a combination tree into one `contraction.System` (paper Sec. IV-A, IV-B).

State layout (named slices, dmpbbo-style):
    y (n)   position of the shared transformation system
    z (n)   its scaled velocity, ``z = tau dy/dt``
    then each leaf's canonical state: s (discrete) or (x1, x2) (rhythmic).

Dynamics: ``tau dy = z``, ``tau dz = -alpha_z beta_z y - alpha_z z + u(t)`` with
``u`` the tree's summed input, plus every canonical system.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from contraction.errors import PreconditionError
from contraction.system import System
from dmp.basis import unit_vector
from dmp.combine import Modulated, Parallel, Sequence, as_node, group_offset, window


@dataclass(frozen=True, eq=False)
class DMPSystem:
    """A built composition.

    Attributes
    ----------
    system : contraction.System
    x0 : ndarray, shape (n_states,)
        Initial state.
    n_dims : int
    tau, alpha_z, beta_z : float
        Shared transformation-system constants.
    leaves : list of (name, Modulated, slice, absolute start time)
    angle_reads : list of (label, SX (2, 1) symbols, SX (2, 1) definition)
        Rollout form: each oscillator's forcing is built on symbols for its unit
        vector ``(x1, x2)/r``, substituted by that definition afterwards.
    unsubstituted : SX or None
        The vector field before that substitution (`dmp.structure.structure_checks`
        checks that it reads no oscillator state but through the symbols).
    """

    system: System
    x0: np.ndarray
    n_dims: int
    tau: float
    alpha_z: float
    beta_z: float
    leaves: list
    angle_reads: list = ()
    unsubstituted: object = None

    def positions(self, X: np.ndarray) -> np.ndarray:
        """y from states X of shape (T, n_states): shape (T, n)."""
        return X[:, : self.n_dims]

    def velocities(self, X: np.ndarray) -> np.ndarray:
        return X[:, self.n_dims : 2 * self.n_dims] / self.tau


def shared_constants(node) -> tuple[float, float, float]:
    """(alpha_z, beta_z, tau) common to every leaf, else PreconditionError naming it.

    One transformation system needs one set; mixing them would leave no common
    metric for the combination (a precondition of every combination theorem).
    """
    leaves = list(node.leaves())
    ref = leaves[0].primitive
    for lf in leaves[1:]:
        p = lf.primitive
        for name in ("alpha_z", "beta_z", "tau"):
            a, b = getattr(ref, name), getattr(p, name)
            if not math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0):
                raise PreconditionError("composition", name,
                                 f"primitives {ref.name or '#0'!r} and {p.name or '?'!r} must "
                                 f"share {name} to drive one transformation system, got "
                                 f"{a:g} and {b:g}")
    return ref.alpha_z, ref.beta_z, ref.tau


def transformation_tau(node, tau_demo: float) -> float:
    """tau of the shared transformation system.

    When every leaf has the same time scale k (always so for a single primitive),
    the transformation system is slowed by k as well: the whole system is then the
    original one in rescaled time, and the movement is exactly k times slower.
    When leaves differ, no single k fits them all: the transformation system
    keeps the demonstrations' tau and tracks each re-timed input with a lag
    (measured in docs/dmp.md).
    """
    scales = {lf.time_scale for lf in node.leaves()}
    return tau_demo * scales.pop() if len(scales) == 1 else tau_demo


def build(node, form: str = "rollout") -> DMPSystem:
    """Build the composed system of a node tree (a single `Modulated` is a tree too).

    form "rollout" is the system that is rolled out and certified by composition.
    form "interval" is the same motion written for a monolithic interval proof
    (`dmp.crosscheck`): features without the max shift, and each oscillator in polar
    coordinates, its radius a state in the coordinate ``v = 1/r^2``
    (``dv/dt = 2 - 2 gamma^2 v``, as in `dmp.structure.hopf_radial_rate`) and its angle the
    clock ``phi0 + t/(tau k)`` (the forcing depends on the angle only). That system is
    time-varying when a rhythmic leaf is present.
    """
    if form not in ("rollout", "interval"):
        raise ValueError(f"unknown form {form!r}")
    node = as_node(node, "dmp.build")
    alpha_z, beta_z, tau_demo = shared_constants(node)
    tau = transformation_tau(node, tau_demo)
    n = node.n_dims
    t = ca.SX.sym("t")
    y, z = ca.SX.sym("y", n), ca.SX.sym("z", n)
    names = [f"y{i + 1}" for i in range(n)] + [f"z{i + 1}" for i in range(n)]
    blocks = {"y": slice(0, n), "z": slice(n, 2 * n)}
    ctx = _Context(t, names, blocks, 2 * n, form, alpha_z * beta_z)
    u = _input(node, ctx, start=0.0)
    x = ca.vertcat(y, z, *ctx.phases)
    f = ca.vertcat(z / tau, (-alpha_z * beta_z * y - alpha_z * z + u) / tau, *ctx.rates)
    f_pre = f
    if ctx.angle_reads:
        f = ca.substitute(f, ca.vertcat(*[a[1] for a in ctx.angle_reads]),
                          ca.vertcat(*[a[2] for a in ctx.angle_reads]))
    y0, z0 = _initial(node, tau, 1.0, 0.0)
    x0 = np.concatenate([y0, z0, *ctx.phase0])
    info = {"kind": "dmp-composition", "n_dims": n, "tau": tau, "alpha_z": alpha_z,
            "beta_z": beta_z, "leaves": [lf[0] for lf in ctx.leaves], "form": form}
    system = System(x=x, f=f, t=t, names=tuple(names), blocks=blocks, info=info)
    return DMPSystem(system, x0, n, tau, alpha_z, beta_z, ctx.leaves, ctx.angle_reads,
                     f_pre if ctx.angle_reads else None)


class _Context:
    def __init__(self, t, names, blocks, start, form="rollout", az_bz=1.0):
        self.t, self.names, self.blocks, self.next = t, names, blocks, start
        self.az_bz = az_bz  # a group's offset b enters as the constant input az_bz b
        self.phases, self.rates, self.phase0, self.leaves = [], [], [], []
        self.form = form
        self.angle_reads = []

    def new_phase(self, leaf: Modulated, start: float):
        """The leaf's canonical state; returns what its features are evaluated at."""
        prim = leaf.primitive
        label = f"{len(self.leaves)}:{prim.name or prim.kind}"
        polar = self.form == "interval" and prim.kind == "rhythmic"
        k = 1 if polar else prim.n_phase
        sym = ca.SX.sym(f"phase{len(self.leaves)}", k)
        delayed = start > 0.0 and prim.kind == "discrete"
        started = ca.if_else(self.t >= start, 1.0, 0.0) if delayed else 1.0
        x0 = prim.phase_start(max(start, 0.0), leaf.time_scale)
        self.phases.append(sym)
        if polar:
            tau_k = prim.tau * leaf.time_scale
            # the radius as v = 1/r^2, where it is linear (`dmp.structure.hopf_radial_rate`)
            self.rates.append(2.0 - 2.0 * prim.gamma**2 * sym)
            self.phase0.append(np.array([1.0 / prim.gamma**2]))
            feature_at = math.atan2(x0[1], x0[0]) + self.t / tau_k
        else:
            self.rates.append(prim.phase_rate(sym, leaf.time_scale, started=started))
            self.phase0.append(x0)
            feature_at = sym
            if prim.kind == "rhythmic":
                # the forcing reads the oscillator through (x1, x2)/r only: build it on
                # symbols for that unit vector, substituted in `build`
                feature_at = ca.SX.sym(f"unit{len(self.leaves)}", 2)
                self.angle_reads.append((label, feature_at, unit_vector(sym[0], sym[1])))
        sl = slice(self.next, self.next + k)
        suffix = ["v"] if polar else ["s"] if k == 1 else ["x1", "x2"]
        self.names.extend(f"{label}.{sfx}" for sfx in suffix)
        self.blocks[label] = sl
        self.leaves.append((label, leaf, sl, start))
        self.next += k
        return feature_at


def _input(node, ctx: _Context, start: float) -> ca.SX:
    """Summed input of `node` whose parent starts at absolute time `start`."""
    start = start + node.t_offset
    if isinstance(node, Modulated):
        form = "unit" if ctx.form == "rollout" and node.primitive.kind == "rhythmic" else \
            ctx.form
        return node.input(ctx.new_phase(node, start), form)
    b = group_offset(node)
    total = ca.SX.zeros(node.n_dims) if b is None else ctx.az_bz * ca.DM(b)
    if isinstance(node, Parallel):
        for nd, w in zip(node.nodes, node.weights, strict=True):
            total = total + w * _input(nd, ctx, start)
        return total
    if isinstance(node, Sequence):
        for nd, off, win in zip(node.nodes, node.t_offsets, node.windows, strict=True):
            # the interval form covers t >= 0 only: edges done by then are constants
            after = -start if ctx.form == "interval" else -math.inf
            act = window(ctx.t - start, win, after)
            total = total + act * _input(nd.shifted(off), ctx, start)
        return total
    raise TypeError(f"not a combination node: {type(node).__name__}")


def _initial(node, tau: float, weight: float, start: float):
    """Initial (y, z) as the weighted superposition of the leaves active at t = 0.

    A leaf that has not started yet contributes its start position at rest. (A
    delayed rhythmic leaf is already moving at t = 0 but is usually switched off
    by its window then; should it be active, this start state is an
    approximation that the contracting transformation system forgets.)
    """
    start = start + node.t_offset
    n = node.n_dims
    if isinstance(node, Modulated):
        p = node.primitive
        y0 = node.map_position(p.y0)
        moving = start <= 0.0
        v0 = node.scale * node.rotation @ p.yd0 / node.time_scale if moving else np.zeros(n)
        return weight * y0, weight * tau * v0
    b = group_offset(node)
    y, z = (np.zeros(n) if b is None else weight * b), np.zeros(n)
    if isinstance(node, Parallel):
        parts = [(nd, w) for nd, w in zip(node.nodes, node.weights, strict=True)]
    else:
        parts = [(nd.shifted(off), window(-start, win))
                 for nd, off, win in zip(node.nodes, node.t_offsets, node.windows, strict=True)]
    for nd, w in parts:
        if w:
            dy, dz = _initial(nd, tau, weight * w, start)
            y, z = y + dy, z + dz
    return y, z
