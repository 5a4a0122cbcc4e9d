"""Open-loop RK4 rollouts: the forcing of every leaf precomputed, the linear part in closed form.

No canonical system depends on (y, z), so RK4 of the phases alone visits exactly the stage
phases of RK4 on the whole composed system (`dmp.compose.build`). The RK4 step of the
linear transformation system is ``v+ = R v + sum_j g_j u_j`` per dimension (2 x 2 R, stage
gains g_j in R^2, the stage inputs u_j). A rollout is three compiled passes instead of
evaluating the full right-hand side 4 times per step:

1. the phases of every leaf at the 4 stages of every step, and each leaf's input
   coefficient (its product of parallel weights and sequence activations, a function of t
   only) at the stage times: one step of them is a CasADi function (compiled; no
   exponentials), which the kernel calls step after step;
2. per leaf, the forcing kernel (`dmp/forcing_kernel.c`): the basis features at the stage
   phases, their product with the leaf's modulated weights ``a R W^T`` and constants, and
   the combination over the stages by the gains g_j, summed over the leaves;
3. the recurrence ``v+ = R v + w`` over the steps (the same kernel library).

The same RK4 as the closed-loop rollout, in exact arithmetic; in floats the operations are
ordered differently: positions agree to about 1e-14 of their extent (tests/test_openloop.py).
The scaled velocities z lose digits in proportion to a large offset (z is small next to
``alpha_z beta_z y``, which cancels against the input): 4e-14 of their extent at an offset
of 9, 2e-11 at 5000.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dmp import basis, codegen, forcing_kernel
from dmp.combine import Modulated, Parallel, Sequence, window

BLOCK = 512  # steps per pass at most: bounds the buffers (and keeps them in cache)


@dataclass
class LeafTerm:
    """One leaf's share of the summed input ``u(t) = sum_l coef_l(t) (M_l phi_l + c_l)``."""

    label: str
    leaf: Modulated
    start: float  # absolute start time (as `dmp.compose.build`)
    coef: ca.SX  # function of the time symbol: product of weights and activations


def leaf_terms(node, t: ca.SX) -> list[LeafTerm]:
    """The leaves of `node` in `dmp.compose.build`'s order, with their input coefficients."""
    out: list[LeafTerm] = []

    def walk(nd, start, coef):
        start = start + nd.t_offset
        if isinstance(nd, Modulated):
            p = nd.primitive
            out.append(LeafTerm(f"{len(out)}:{p.name or p.kind}", nd, start, coef))
        elif isinstance(nd, Parallel):
            for c, w in zip(nd.nodes, nd.weights, strict=True):
                walk(c, start, coef * w)
        elif isinstance(nd, Sequence):
            for c, off, win in zip(nd.nodes, nd.t_offsets, nd.windows, strict=True):
                walk(c.shifted(off), start, coef * window(t - start, win))
        else:
            raise TypeError(f"not a combination node: {type(nd).__name__}")

    walk(node, 0.0, ca.SX(1.0))
    return out


def _phase_rate(term: LeafTerm, ph: ca.SX, t: ca.SX) -> ca.SX:
    """The leaf's canonical dynamics exactly as `dmp.compose.build` writes them."""
    prim, start = term.leaf.primitive, term.start
    delayed = start > 0.0 and prim.kind == "discrete"
    started = ca.if_else(t >= start, 1.0, 0.0) if delayed else 1.0
    return prim.phase_rate(ph, term.leaf.time_scale, started=started)


def rk4_stages(rate, ph, t, dt: float):
    """Classical RK4 on the phases alone, as `dmp.integrate.rk4_step` does it on the whole
    state: (next phases, the four stage phases); stage j is evaluated at time
    t, t + dt/2, t + dt/2, t + dt. `rate(x, time)` gives the phases' rates."""
    k1 = rate(ph, t)
    s2 = ph + dt / 2 * k1
    k2 = rate(s2, t + dt / 2)
    s3 = ph + dt / 2 * k2
    k3 = rate(s3, t + dt / 2)
    s4 = ph + dt * k3
    k4 = rate(s4, t + dt)
    return ph + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), (ph, s2, s3, s4)


def stage_step_function(terms: list[LeafTerm], t: ca.SX, dt: float) -> ca.Function:
    """One RK4 step of every leaf's phase: ``(phase (P,), t) -> (next phase (P,), stage
    phases (P, 4), coefficients (L, 4))``, stage j in column j (see `rk4_stages`); the
    forcing kernel loops it over the steps (`ForcingKernel.stage_loop`)."""
    sizes = [tm.leaf.primitive.n_phase for tm in terms]
    ph, tt = ca.SX.sym("ph", sum(sizes)), ca.SX.sym("t")
    coefs = ca.Function("coefs", [t], [ca.vertcat(*[tm.coef for tm in terms])])

    def rate(x, time):
        xs, k = [], 0
        for tm, n in zip(terms, sizes, strict=True):
            xs.append(_phase_rate(tm, x[k:k + n], time))
            k += n
        return ca.vertcat(*xs)

    nxt, stages = rk4_stages(rate, ph, tt, dt)
    cs = ca.horzcat(coefs(tt), coefs(tt + dt / 2), coefs(tt + dt / 2), coefs(tt + dt))
    return ca.Function("cdmp_openloop_stage_step", [ph, tt], [nxt, ca.horzcat(*stages), cs],
                       ["phase", "t"], ["next", "stages", "coefs"])


def linear_step(alpha_z: float, beta_z: float, tau: float, dt: float):
    """RK4 step of one dimension of ``tau dy = z, tau dz = -alpha_z beta_z y - alpha_z z + u``
    as ``v+ = R v + sum_j G[:, j] u_j``: R (2, 2) and the stage gains G (2, 4)."""

    def step(v, u):
        def rate(x, ui):
            return np.array([x[1] / tau, (-alpha_z * beta_z * x[0] - alpha_z * x[1] + ui) / tau])

        k1 = rate(v, u[0])
        k2 = rate(v + dt / 2 * k1, u[1])
        k3 = rate(v + dt / 2 * k2, u[2])
        k4 = rate(v + dt * k3, u[3])
        return v + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    zero = np.zeros(4)
    R = np.column_stack([step(np.eye(2)[i], zero) for i in range(2)])
    G = np.column_stack([step(np.zeros(2), np.eye(4)[j]) for j in range(4)])
    return R, G


@functools.lru_cache(maxsize=64)
def _centres(kind: str, n_basis: int, alpha_s: float):
    c, h = (basis.gaussian_centres(n_basis, alpha_s) if kind == "discrete"
            else basis.von_mises_centres(n_basis))
    c.flags.writeable = h.flags.writeable = False  # shared by every call
    return c, h


def kernel_basis(prim) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """The forcing kernel's basis constants of `prim`, shape (N,) each: (centres, None,
    widths) for a discrete primitive, (cos c, sin c, widths) for a rhythmic one."""
    c, h = _centres(prim.kind, prim.n_basis, prim.alpha_s)
    return (c, None, h) if prim.kind == "discrete" else (*basis.von_mises_cos_sin(c), h)


class OpenLoopRollout:
    """RK4 rollout of a composition with every leaf's forcing precomputed (module docstring).

    Parameters
    ----------
    node : Modulated, Parallel or Sequence
    dt : float
    n_steps : int
    full : bool
        Also keep the phases, for `states()` (every state, in the layout of
        `dmp.compose.build`).

    Raises RuntimeError without a C compiler (every pass is compiled). One
    instance owns its buffers: do not run it from two threads at once (`dmp.rollout`
    locks its memoised instances).
    """

    def __init__(self, node, dt: float, n_steps: int, full: bool = False):
        from dmp.compose import _initial, shared_constants, transformation_tau

        alpha_z, beta_z = shared_constants(node)
        self.tau = tau = transformation_tau(node)
        self.n, self.n_steps, self.dt, self.full = node.n_dims, int(n_steps), float(dt), full
        t = ca.SX.sym("t")
        self.terms = leaf_terms(node, t)
        y0, z0 = _initial(node, tau, 1.0, 0.0)
        self.ph0 = np.concatenate([tm.leaf.primitive.phase_start(max(tm.start, 0.0),
                                                                 tm.leaf.time_scale)
                                   for tm in self.terms]).astype(float)
        self.yz0 = np.concatenate([y0, z0]).astype(float)
        self.R, self.G = linear_step(alpha_z, beta_z, tau, self.dt)
        self.block = min(self.n_steps, BLOCK)
        self.kernel = forcing_kernel.load()  # first: without it nothing else is worth building
        if self.kernel is None:
            raise RuntimeError("cdmp: the open-loop rollout needs a C compiler")
        self.raw_step = codegen.raw_function(stage_step_function(self.terms, t, self.dt))
        if self.raw_step is None:
            raise RuntimeError("cdmp: the open-loop rollout needs a C compiler")
        P, L, B = self.ph0.size, len(self.terms), self.block
        self._ph_in, self._times = np.empty(P), np.empty(B)
        self._S, self._C, self._P = np.empty((4 * B, P)), np.empty((4 * B, L)), np.empty((B, P))
        self._stages = self.kernel.stage_loop(self.raw_step, self._ph_in, self._times,
                                              self._S, self._C, self._P)
        self._v_in, self._W = np.empty(2 * self.n), np.empty((B, 2 * self.n))
        self._Y = np.empty((B, 2 * self.n))
        self._r = np.ascontiguousarray(self.R.ravel())
        self._G = np.ascontiguousarray(self.G)
        offsets = np.cumsum([0] + [tm.leaf.primitive.n_phase for tm in self.terms])
        self._leaf_calls = []  # each call keeps its arrays alive
        for i, tm in enumerate(self.terms):
            lf, p = tm.leaf, tm.leaf.primitive
            aR = lf.scale * lf.rotation
            az_bz = p.alpha_z * p.beta_z  # the leaf's own, as `Modulated.input` (equal to 1e-9)
            MT = np.ascontiguousarray(p.weights @ aR.T)  # (a R W^T)^T, (N, n)
            cst = np.ascontiguousarray(aR @ (az_bz * p.goal) + az_bz * lf.offset, dtype=float)
            # a leaf whose coefficient is the constant 1 (no weight, no window) needs none
            unit = bool(ca.is_equal(tm.coef, ca.SX(1.0)))
            self._leaf_calls.append(self.kernel.leaf_forcing(
                p.kind, self._S, int(offsets[i]), *kernel_basis(p), None if unit else self._C,
                i, MT, cst, self._G, self._W, np.empty(self.kernel.work_size(p.n_basis, self.n))))
        self._recurrence = self.kernel.recurrence(self._r, self._v_in, self._W, self._Y, B)
        self.Y = self.phases = None

    def run(self) -> None:
        """Roll out; the results (`positions()`, `states()`) are held until `release()`."""
        v, ph, B = self.yz0.copy(), self.ph0.copy(), self.block
        self.Y = np.empty((self.n_steps, 2 * self.n))
        self.phases = np.empty((self.n_steps, self.ph0.size)) if self.full else None
        for k0 in range(0, self.n_steps, B):
            m = min(B, self.n_steps - k0)  # the last block runs whole, its tail is dropped
            self._ph_in[:] = ph
            self._times[:] = (k0 + np.arange(B)) * self.dt
            if self._stages():
                raise RuntimeError("cdmp: the compiled phase step returned an error")
            self._W.fill(0.0)
            for call in self._leaf_calls:
                call()
            self._v_in[:] = v
            self._recurrence()
            self.Y[k0:k0 + m] = self._Y[:m]
            if self.full:
                self.phases[k0:k0 + m] = self._P[:m]
            ph, v = self._P[m - 1].copy(), self._Y[m - 1].copy()

    def release(self) -> None:
        """Drop the last results (a memoised instance should not hold a long rollout)."""
        self.Y = self.phases = None

    def positions(self) -> np.ndarray:
        """Positions after run(), shape (n_steps + 1, n)."""
        return np.vstack([self.yz0[: self.n], self.Y[:, : self.n]])

    def states(self) -> np.ndarray:
        """All states after run() with ``full=True``, shape (n_steps + 1, n_states)."""
        if not self.full:
            raise ValueError("states() needs OpenLoopRollout(..., full=True)")
        first = np.concatenate([self.yz0, self.ph0])
        return np.vstack([first, np.hstack([self.Y, self.phases])])
