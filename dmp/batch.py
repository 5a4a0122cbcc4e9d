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

from dmp import codegen, forcing_kernel, openloop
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
class OpenLoopRollout(openloop.OpenLoopRollout):
    """`dmp.openloop.OpenLoopRollout` of ``primitive.modulate(**modulation)``.

    Parameters
    ----------
    primitive : Primitive
    dt : float
    n_steps : int
    full : bool
    modulation : keyword arguments of `Primitive.modulate`
    """

    def __init__(self, primitive, dt: float, n_steps: int, full: bool = False, **modulation):
        super().__init__(Modulated(primitive, **modulation), dt, n_steps, full=full)
        self.prim = primitive
        self.y0 = self.yz0[: primitive.n_dims].copy()


class OpenLoopBatch:
    """Many modulated variants of one primitive by the open-loop method of `dmp.openloop`.

    One compiled step serves every variant for the phase RK4, with the time scale k as an
    input, looped over the steps by the forcing kernel (`dmp.forcing_kernel`); per variant
    the kernel forms the features at the stage phases, their product with ``a R W^T`` and
    the stage combination, and runs the linear recurrence with the variant's 2 x 2 step
    matrix. The same RK4 as `dmp.rollout` of each ``primitive.modulate(...)`` (to rounding;
    tests/test_bench_smoke.py).

    Parameters
    ----------
    primitive : Primitive
    dt : float
    n_steps : int

    Raises RuntimeError without a C compiler. One instance owns its buffers: do not run
    it from two threads at once.
    """

    def __init__(self, primitive, dt: float, n_steps: int):
        self.prim, self.dt, self.n_steps = primitive, float(dt), int(n_steps)
        prim, n, S = primitive, primitive.n_dims, self.n_steps
        self.kernel = forcing_kernel.load()
        if self.kernel is None:
            raise RuntimeError("cdmp: the open-loop batch needs a C compiler")
        ph, k, t = ca.SX.sym("ph", prim.n_phase), ca.SX.sym("k"), ca.SX.sym("t")
        nxt, stages = openloop.rk4_stages(lambda x, _t: prim.phase_rate(x, k), ph, t,
                                          self.dt)
        # one step, the time scale k a third input; no coefficients (a single leaf's are 1)
        step = ca.Function("cdmp_batch_stage_step", [ph, t, k],
                           [nxt, ca.horzcat(*stages), ca.SX(0, 4)])
        self.raw_step = codegen.raw_function(step)
        if self.raw_step is None:
            raise RuntimeError("cdmp: the open-loop batch needs a C compiler")
        self._ph0, self._k, self._times = np.empty(prim.n_phase), np.empty(1), np.zeros(S)
        self._S = np.empty((4 * S, prim.n_phase))  # step-major stage phases
        self._P = np.empty((S, prim.n_phase))
        self._stages = self.kernel.stage_loop(self.raw_step, self._ph0, self._times, self._S,
                                              np.empty((4 * S, 0)), self._P, extra=(self._k,))
        # filled per variant, in place: the prepared calls hold their addresses
        self._MT, self._cst = np.empty((prim.n_basis, n)), np.empty(n)
        self._G, self._r = np.empty((2, 4)), np.empty(4)
        self._v0, self._W, self._Y = np.empty(2 * n), np.empty((S, 2 * n)), np.empty((S, 2 * n))
        # the band from the weights: a R modulation leaves its row-norm ratio unchanged
        self._forcing = self.kernel.leaf_forcing(
            prim.kind, self._S, 0, *openloop.kernel_basis(prim), None, 0, self._MT, self._cst,
            self._G, self._W, np.empty(self.kernel.work_size(prim.n_basis, n)),
            band=forcing_kernel.band_for(prim.weights))
        self._recurrence = self.kernel.recurrence(self._r, self._v0, self._W, self._Y, S)

    def rollout(self, P: np.ndarray) -> np.ndarray:
        """Positions of every variant, shape (V, n_steps + 1, n).

        P : ndarray (2 + n^2 + n, V), from `pack_variants`.
        """
        prim, n, S = self.prim, self.prim.n_dims, self.n_steps
        az_bz = prim.alpha_z * prim.beta_z
        P = np.asarray(P, dtype=float)
        if P.ndim != 2 or P.shape[0] != parameter_size(n):
            raise ValueError(f"expected variants of shape ({parameter_size(n)}, V), got "
                             f"{P.shape} (see pack_variants)")
        out = np.empty((P.shape[1], S + 1, n))
        for j in range(P.shape[1]):
            p = P[:, j]
            a, k, R, b = p[0], p[1], p[2:2 + n * n].reshape(n, n, order="F"), p[2 + n * n:]
            aR = a * R
            np.matmul(prim.weights, aR.T, out=self._MT)  # (a R W^T)^T
            self._cst[:] = aR @ (az_bz * prim.goal) + az_bz * b
            self._ph0[:] = prim.phase_start(0.0, k)
            self._k[0] = k
            if self._stages():
                raise RuntimeError("cdmp: the compiled phase step returned an error")
            Rm, self._G[:] = openloop.linear_step(prim.alpha_z, prim.beta_z, prim.tau * k,
                                                  self.dt)
            self._r[:] = Rm.ravel()
            self._W.fill(0.0)
            self._forcing()
            y0 = aR @ prim.y0 + b
            self._v0[:n], self._v0[n:] = y0, prim.tau * aR @ prim.yd0
            self._recurrence()
            out[j, 0], out[j, 1:] = y0, self._Y[:, :n]
        return out
