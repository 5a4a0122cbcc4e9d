"""Many modulated variants of one primitive through ONE compiled function.

The modulation (scale a, rotation R, time scale k, offset b; `dmp.combine.Modulated`)
is a symbolic input of the compiled function, not a baked-in constant, so one
cached library rolls out any number of variants. Per variant the function forms
once ``M = a R W^T`` (n, N), ``c = a R alpha_z beta_z g + alpha_z beta_z b`` and
``tau_k = k tau`` and then integrates

    tau_k dy = z,  tau_k dz = -alpha_z beta_z y - alpha_z z + M phi(phase) + c,
    canonical system with time scale k,

with classical RK4: exactly the system `dmp.compose.build` makes for
``primitive.modulate(a, R, k, b)`` (single leaf: the transformation system is
re-timed with k), written with one dense product per stage instead of the
scalar-expanded ``a R (W^T phi + alpha_z beta_z g)``. Trajectories agree with
`dmp.rollout` of that node to rounding (tests/test_bench_smoke.py).

Parameter vector of one variant, length ``2 + n^2 + n``:
``[a, k, vec(R) (column-major), b]``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dmp import codegen
from dmp.combine import Modulated


def parameter_size(n_dims: int) -> int:
    """Length of one variant's parameter vector."""
    return 2 + n_dims * n_dims + n_dims


def pack_variants(primitive, variants) -> np.ndarray:
    """Parameter matrix of variants, shape (2 + n^2 + n, V).

    Parameters
    ----------
    primitive : Primitive
    variants : iterable of dict
        Keyword arguments of `Primitive.modulate` (scale, rotation, time_scale,
        offset); validated exactly as there.
    """
    cols = []
    for v in variants:
        m = Modulated(primitive, **v)
        cols.append(np.concatenate([[m.scale, m.time_scale], m.rotation.ravel(order="F"),
                                    m.offset]))
    if not cols:
        raise ValueError("expected at least one variant")
    return np.column_stack(cols)


def _unpack(p: ca.MX, n: int):
    a, k = p[0], p[1]
    R = ca.reshape(p[2:2 + n * n], n, n)
    b = p[2 + n * n:]
    return a, k, R, b


def variant_function(primitive, dt: float, n_steps: int,
                     unroll: bool | None = None) -> ca.Function:
    """``cdmp_variant: p (2 + n^2 + n, 1) -> y (n, n_steps)``: positions after each step.

    The state is ``(y, z, phase)`` as in `dmp.compose.build` for a single leaf.
    `unroll` (default: when n_steps <= 5000) writes one call per step, which
    reads the per-variant constants in place (measured ~10 % faster than
    `mapaccum`, which must carry them as an accumulator); longer rollouts use
    `mapaccum` to keep the graph small.
    """
    prim, n = primitive, primitive.n_dims
    az, bz = prim.alpha_z, prim.beta_z
    n_q = n * prim.n_basis + n + 1
    # the step is one SX graph: straight-line C with M read from the argument
    x, q = ca.SX.sym("x", 2 * n + prim.n_phase), ca.SX.sym("q", n_q)
    M = ca.reshape(q[: n * prim.n_basis], n, prim.n_basis)
    c, k = q[n * prim.n_basis: n_q - 1], q[n_q - 1]
    tau_k = prim.tau * k

    def rate(xx):
        y, z, ph = xx[:n], xx[n:2 * n], xx[2 * n:]
        dz = (-az * bz * y - az * z + ca.mtimes(M, prim.features(ph)) + c) / tau_k
        return ca.vertcat(z / tau_k, dz, prim.phase_rate(ph, k))

    k1 = rate(x)
    k2 = rate(x + dt / 2 * k1)
    k3 = rate(x + dt / 2 * k2)
    k4 = rate(x + dt * k3)
    x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("variant_step", [x, q], [x_next])

    p = ca.MX.sym("p", parameter_size(n))
    x0, qv = _initial(prim, p)
    if unroll is None:
        unroll = n_steps <= 5000
    if unroll:
        # one call per step, every call reading q in place: no per-step copies
        xs, xk = [], x0
        for _ in range(n_steps):
            xk = step(xk, qv)
            xs.append(xk[:n])
        return ca.Function("cdmp_variant", [p], [ca.horzcat(*xs)], ["p"], ["y"])
    # q rides along as a second accumulator: constant per variant, not repeated per step
    step2 = ca.Function("variant_step2", [x, q], [x_next, q, x_next[:n]])
    acc = step2.mapaccum("variant_acc", n_steps, [0, 1], [0, 1])
    _, _, Y = acc(x0, qv)
    return ca.Function("cdmp_variant", [p], [Y], ["p"], ["y"])


def _initial(prim, p):
    """Initial state and per-variant constants, as MX expressions of p."""
    n, az, bz = prim.n_dims, prim.alpha_z, prim.beta_z
    a, k, R, b = _unpack(p, n)
    aR = a * R
    M = ca.mtimes(aR, ca.DM(prim.weights.T))
    c = ca.mtimes(aR, ca.DM(az * bz * prim.goal)) + az * bz * b
    y0 = ca.mtimes(aR, ca.DM(prim.y0)) + b
    # z = tau_k * velocity and velocity = a R yd0 / k, so z0 = tau a R yd0
    z0 = prim.tau * ca.mtimes(aR, ca.DM(prim.yd0))
    x0 = ca.vertcat(y0, z0, ca.DM(prim.phase_start(0.0)))
    return x0, ca.vertcat(ca.vec(M), c, k)


def batch_function(primitive, dt: float, n_steps: int, n_variants: int,
                   parallelization: str = "serial", n_threads: int = 1) -> ca.Function:
    """``cdmp_batch: P (2 + n^2 + n, V) -> Y (n, n_steps * V)``: positions.

    Column block ``j * n_steps : (j + 1) * n_steps`` of Y holds variant j.
    `parallelization` is CasADi's map mode ("serial", "openmp", "thread").
    """
    var = variant_function(primitive, dt, n_steps)
    if parallelization == "serial":
        mapped = var.map(n_variants, "serial")
    else:
        mapped = var.map(n_variants, parallelization, n_threads)
    P = ca.MX.sym("P", parameter_size(primitive.n_dims), n_variants)
    return ca.Function("cdmp_batch", [P], [mapped(P)], ["P"], ["x"])


def batch_rollout(primitive, variants, dt: float, n_steps: int, *,
                  compiled: bool = True) -> np.ndarray:
    """Positions of every variant, shape (V, n_steps + 1, n), from one compiled call.

    Parameters
    ----------
    primitive : Primitive
    variants : iterable of dict (see `pack_variants`) or ndarray (2 + n^2 + n, V)
    dt : float > 0
    n_steps : int >= 1
    compiled : bool
        Generate and compile C (cached); False runs CasADi's virtual machine.
    """
    P = variants if isinstance(variants, np.ndarray) else pack_variants(primitive, variants)
    P = np.ascontiguousarray(P, dtype=float)
    V, n = P.shape[1], primitive.n_dims
    fn = batch_function(primitive, float(dt), int(n_steps), V)
    raw = codegen.raw_function(fn) if compiled else None
    if raw is not None:
        out = np.empty((V * n_steps, n))  # row-major (steps, n) = CasADi's column-major (n, steps)
        raw([np.ascontiguousarray(P.ravel(order="F"))], [out])
    else:
        out = np.asarray(fn(P)).T
    y0 = np.stack([initial_positions(primitive, P[:, j]) for j in range(V)])
    return np.concatenate([y0[:, None, :], out.reshape(V, n_steps, n)], axis=1)


def initial_positions(primitive, p: np.ndarray) -> np.ndarray:
    """``a R y0 + b`` of one parameter vector p, shape (n,)."""
    n = primitive.n_dims
    a, R, b = p[0], p[2:2 + n * n].reshape(n, n, order="F"), p[2 + n * n:]
    return a * R @ primitive.y0 + b


# --- open loop with precomputed forcing --------------------------------------------------------
def stage_features_function(primitive, dt: float, n_steps: int, time_scale: float = 1.0,
                            with_phase: bool = False):
    """``cdmp_stage_features: phase0 -> Phi (N, 4 n_steps)``: features at every RK4 stage phase.

    The canonical system does not depend on (y, z), so RK4 on the phase alone
    visits exactly the stage phases of RK4 on the whole system; column
    ``4 k + i`` holds the features at stage i of step k. `with_phase` adds a second
    output, the phase after every step (n_phase, n_steps).
    """
    prim = primitive
    ph = ca.SX.sym("phase", prim.n_phase)
    feat = ca.Function("stage_feat", [ph], [prim.features(ph)])
    r1 = prim.phase_rate(ph, time_scale)
    s2 = ph + dt / 2 * r1
    r2 = prim.phase_rate(s2, time_scale)
    s3 = ph + dt / 2 * r2
    r3 = prim.phase_rate(s3, time_scale)
    s4 = ph + dt * r3
    r4 = prim.phase_rate(s4, time_scale)
    nxt = ph + dt / 6 * (r1 + 2 * r2 + 2 * r3 + r4)
    stages = ca.horzcat(*[feat(s) for s in (ph, s2, s3, s4)])
    step = ca.Function("phase_step", [ph], [nxt, stages, nxt])
    acc = step.mapaccum("phase_acc", n_steps, 1)
    # phase0 stays an input: a constant graph would be folded into a huge literal source
    ph0 = ca.MX.sym("phase0", prim.n_phase)
    _, Phi, phases = acc(ph0)
    if with_phase:
        return ca.Function("cdmp_stage_features_ph", [ph0], [Phi, phases], ["phase0"],
                           ["phi", "phase"])
    return ca.Function("cdmp_stage_features", [ph0], [Phi], ["phase0"], ["phi"])


def linear_rollout_function(primitive, dt: float, n_steps: int, time_scale: float = 1.0,
                            full: bool = False):
    """``cdmp_linear_rk4: (yz0 (2n,), U (n, 4 n_steps)) -> y (n, n_steps)``.

    RK4 of the transformation system ``tau_k dy = z, tau_k dz = -alpha_z beta_z y
    - alpha_z z + u`` with the input given at every stage (column ``4 k + i``).
    `full` returns (y, z) after every step, (2n, n_steps).
    """
    n, az, bz = primitive.n_dims, primitive.alpha_z, primitive.beta_z
    tau = primitive.tau * time_scale
    yz, u = ca.SX.sym("yz", 2 * n), ca.SX.sym("u", 4 * n)

    def rate(v, ui):
        return ca.vertcat(v[n:] / tau, (-az * bz * v[:n] - az * v[n:] + ui) / tau)

    us = [u[i * n:(i + 1) * n] for i in range(4)]
    k1 = rate(yz, us[0])
    k2 = rate(yz + dt / 2 * k1, us[1])
    k3 = rate(yz + dt / 2 * k2, us[2])
    k4 = rate(yz + dt * k3, us[3])
    nxt = yz + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = ca.Function("linear_step", [yz, u], [nxt, nxt if full else nxt[:n]])
    acc = step.mapaccum("linear_acc", n_steps, 1)
    yz0, U = ca.MX.sym("yz0", 2 * n), ca.MX.sym("U", n, 4 * n_steps)
    _, Y = acc(yz0, ca.reshape(U, 4 * n, n_steps))
    return ca.Function("cdmp_linear_rk4_full" if full else "cdmp_linear_rk4", [yz0, U], [Y],
                       ["yz0", "U"], ["y"])


class OpenLoopRollout:
    """RK4 rollout of one modulated primitive with the forcing precomputed.

    Three passes: compiled features at all 4 n_steps RK4 stage phases (the
    exponentials), ONE dense product ``U = a R W^T Phi + c`` (BLAS, through
    numpy), and a compiled RK4 of the linear transformation system driven by U.
    The same RK4 as `dmp.rollout` of ``primitive.modulate(...)`` (agreement to
    rounding; tests/test_bench_smoke.py), but the n x N product runs as one
    matrix-matrix product instead of 4 n_steps scalar-expanded ones.

    Parameters
    ----------
    primitive : Primitive
    dt : float
    n_steps : int
    modulation : keyword arguments of `Primitive.modulate`
    """

    def __init__(self, primitive, dt: float, n_steps: int, full: bool = False, **modulation):
        m = Modulated(primitive, **modulation)
        self.full = full
        self.prim, self.n_steps, n = primitive, n_steps, primitive.n_dims
        az_bz = primitive.alpha_z * primitive.beta_z
        aR = m.scale * m.rotation
        self.M = np.ascontiguousarray(aR @ primitive.weights.T)  # (n, N)
        self.c = (aR @ (az_bz * primitive.goal) + az_bz * m.offset)[:, None]
        self.yz0 = np.concatenate([aR @ primitive.y0 + m.offset,
                                   primitive.tau * aR @ primitive.yd0])
        self.y0 = self.yz0[:n].copy()
        feats = stage_features_function(primitive, dt, n_steps, m.time_scale, with_phase=full)
        lin = linear_rollout_function(primitive, dt, n_steps, m.time_scale, full=full)
        self.raw_phi, self.raw_lin = codegen.raw_function(feats), codegen.raw_function(lin)
        if self.raw_phi is None or self.raw_lin is None:
            raise RuntimeError("cdmp: the open-loop rollout needs a C compiler")
        # CasADi column-major (N, 4S) is numpy row-major (4S, N): Phi^T
        self.phiT = np.empty((4 * n_steps, primitive.n_basis))
        self.UT = np.empty((4 * n_steps, n))
        self.Y = np.empty((n_steps, 2 * n if full else n))
        self.ph0 = np.asarray(primitive.phase_start(0.0, m.time_scale), dtype=float)
        self.phases = np.empty((n_steps, primitive.n_phase))
        self.raw_phi.bind([self.ph0], [self.phiT, self.phases] if full else [self.phiT])
        self.raw_lin.bind([self.yz0, self.UT], [self.Y])

    def run(self) -> None:
        self.raw_phi.run()
        np.matmul(self.phiT, self.M.T, out=self.UT)
        self.UT += self.c.T
        self.raw_lin.run()

    def positions(self) -> np.ndarray:
        """Positions after run(), shape (n_steps + 1, n)."""
        return np.vstack([self.y0, self.Y[:, : self.prim.n_dims]])

    def states(self) -> np.ndarray:
        """All states (y, z, phase) after run() with ``full=True``, shape (n_steps + 1,
        2 n + n_phase), in the layout of `dmp.compose.build`."""
        if not self.full:
            raise ValueError("states() needs OpenLoopRollout(..., full=True)")
        first = np.concatenate([self.yz0, self.ph0])
        return np.vstack([first, np.hstack([self.Y, self.phases])])
