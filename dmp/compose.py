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
    retimed : dict
        label -> (slice, tau_l, coefficients) of each leaf with its own transformation
        system (`retiming`); its states ``(y_l, z_l)`` come just before its phase.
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
    retimed: dict = None  # label -> (slice of its (y_l, z_l), its tau, `retiming` coefficients)

    def __post_init__(self):
        if self.retimed is None:
            object.__setattr__(self, "retimed", {})

    def positions(self, X: np.ndarray) -> np.ndarray:
        """y from states X of shape (T, n_states): shape (T, n)."""
        return X[:, : self.n_dims]

    def velocities(self, X: np.ndarray) -> np.ndarray:
        return X[:, self.n_dims : 2 * self.n_dims] / self.tau


def shared_constants(node) -> tuple[float, float]:
    """(alpha_z, beta_z) common to every leaf, else PreconditionError naming it.

    One transformation system needs one pair: with another pair a leaf's input would
    not make it reproduce that leaf's movement, and the combination theorems need one
    metric. (tau may differ: every leaf is re-timed exactly, `retiming`.)
    """
    leaves = list(node.leaves())
    ref = leaves[0].primitive
    for lf in leaves[1:]:
        p = lf.primitive
        for name in ("alpha_z", "beta_z"):
            a, b = getattr(ref, name), getattr(p, name)
            if not math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0):
                raise PreconditionError("composition", name,
                                 f"primitives {ref.name or '#0'!r} and {p.name or '?'!r} must "
                                 f"share {name} to drive one transformation system, got "
                                 f"{a:g} and {b:g}")
    return ref.alpha_z, ref.beta_z


#: Leaves whose own tau is this close to the shared one drive it directly (as primitives of
#: one demo duration always have).
SAME_TAU = 1e-9


def leaf_tau(leaf: Modulated) -> float:
    """The leaf's own tau: its demo's, times its time scale (its phase's tau too)."""
    return leaf.primitive.tau * leaf.time_scale


def transformation_tau(node) -> float:
    """tau of the shared transformation system.

    The first leaf's own tau when every leaf's is the same (always so for a single
    primitive): the whole system is then the demo's in rescaled time, exactly k times
    slower, and no leaf needs re-timing. Otherwise the smallest leaf tau (the fastest
    leaf drives it directly; the others are re-timed, `retiming`).
    """
    taus = [leaf_tau(lf) for lf in node.leaves()]
    if all(math.isclose(t, taus[0], rel_tol=SAME_TAU, abs_tol=0.0) for t in taus):
        return taus[0]
    return min(taus)


def retiming(leaf: Modulated, tau: float) -> tuple[float, float, float] | None:
    """How a leaf whose own tau differs from the shared `tau` drives the shared system.

    The leaf runs its own transformation system ``tau_l dy_l = z_l``, ``tau_l dz_l =
    -alpha_z beta_z y_l - alpha_z z_l + p_l`` (its movement, exactly as alone), and its
    input to the shared one is ``L_tau[y_l] = tau^2 y_l'' + alpha_z tau y_l' +
    alpha_z beta_z y_l``, which makes the shared system reproduce ``y_l`` whatever tau
    is. With ``rho = tau / tau_l`` and ``y_l'' = (-alpha_z beta_z y_l - alpha_z z_l +
    p_l)/tau_l^2``, ``y_l' = z_l/tau_l``:

        u_l = rho^2 p_l + alpha_z beta_z (1 - rho^2) y_l + alpha_z (rho - rho^2) z_l.

    Returns the three float coefficients (rho^2, alpha_z beta_z (1 - rho^2),
    alpha_z (rho - rho^2)), which the graph holds as constants (so its Jacobian entries
    are their exact values), or None when the leaf drives the shared system directly.
    """
    own = leaf_tau(leaf)
    if math.isclose(own, tau, rel_tol=SAME_TAU, abs_tol=0.0):
        return None
    p = leaf.primitive
    rho = tau / own
    return rho * rho, p.alpha_z * p.beta_z * (1.0 - rho * rho), p.alpha_z * (rho - rho * rho)


def has_retimed_leaf(node) -> bool:
    """Does some leaf of the (resolved) tree run its own transformation system?"""
    tau = transformation_tau(node)
    return any(retiming(leaf, tau) is not None for leaf in node.leaves())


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
    alpha_z, beta_z = shared_constants(node)
    tau = transformation_tau(node)
    n = node.n_dims
    t = ca.SX.sym("t")
    y, z = ca.SX.sym("y", n), ca.SX.sym("z", n)
    names = [f"y{i + 1}" for i in range(n)] + [f"z{i + 1}" for i in range(n)]
    blocks = {"y": slice(0, n), "z": slice(n, 2 * n)}
    ctx = _Context(t, names, blocks, 2 * n, form, alpha_z * beta_z, tau)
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
                     f_pre if ctx.angle_reads else None, ctx.retimed)


class _Context:
    def __init__(self, t, names, blocks, start, form="rollout", az_bz=1.0, tau=1.0):
        self.t, self.names, self.blocks, self.next = t, names, blocks, start
        self.az_bz = az_bz  # a group's offset b enters as the constant input az_bz b
        self.tau = tau  # the shared transformation system's
        self.retimed = {}
        self.phases, self.rates, self.phase0, self.leaves = [], [], [], []
        self.form = form
        self.angle_reads = []

    def own_transformation(self, leaf: Modulated, start: float, coef):
        """States (y_l, z_l) of a re-timed leaf's own transformation system, placed just
        before its phase; returns the map from the leaf's input p_l to its input to the
        shared system (`retiming`)."""
        n, label = leaf.n_dims, f"{len(self.leaves)}:{leaf.primitive.name or leaf.primitive.kind}"
        p = leaf.primitive
        tau_l = leaf_tau(leaf)
        yl, zl = ca.SX.sym(f"own{len(self.leaves)}_y", n), ca.SX.sym(f"own{len(self.leaves)}_z", n)
        y0, z0 = _initial(leaf, tau_l, 1.0, start - leaf.t_offset)
        sl = slice(self.next, self.next + 2 * n)
        self.names.extend([f"{label}.y{i + 1}" for i in range(n)] +
                          [f"{label}.z{i + 1}" for i in range(n)])
        self.blocks[f"{label}.own"] = sl
        self.phases.append(ca.vertcat(yl, zl))
        self.phase0.append(np.concatenate([y0, z0]))
        self.next += 2 * n
        self.retimed[label] = (sl, tau_l, coef)
        c_p, c_y, c_z = coef
        rates_at = len(self.rates)
        self.rates.append(None)  # filled when p_l is known

        def drive(p_l):
            self.rates[rates_at] = ca.vertcat(
                zl / tau_l, (-p.alpha_z * p.beta_z * yl - p.alpha_z * zl + p_l) / tau_l)
            return c_p * p_l + c_y * yl + c_z * zl

        return drive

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
        coef = retiming(node, ctx.tau)
        if coef is not None and ctx.form != "rollout":
            raise PreconditionError("composition", "time_scale", "re-timed leaves (their own "
                                    "transformation systems) have no interval form")
        own = ctx.own_transformation(node, start, coef) if coef is not None else None
        p = node.input(ctx.new_phase(node, start), form)
        return p if own is None else own(p)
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
