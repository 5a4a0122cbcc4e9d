"""Open-loop RK4 rollouts: the forcing of every leaf precomputed, the linear part in closed form.

No canonical system depends on (y, z), so RK4 of the phases alone visits exactly the stage
phases of RK4 on the whole composed system (`dmp.compose.build`). A rollout then takes four
passes instead of evaluating the full right-hand side 4 times per step:

1. the phases of every leaf at the 4 stages of every step, and each leaf's input
   coefficient (its product of parallel weights and sequence activations, a function of t
   only) at the stage times: one compiled function, no exponentials;
2. every leaf's basis features at its stage phases, vectorised in numpy (SIMD `exp`);
3. the RK4 step of the linear transformation system is ``v+ = R v + sum_j g_j u_j`` per
   dimension (2 x 2 R, stage gains g_j in R^2, the stage inputs u_j): the four stage
   inputs enter only through two combinations, so the features are combined over the
   stages first and multiplied by the modulated weights ``a R W^T`` once, in ONE matrix
   product for all leaves (BLAS);
4. the recurrence ``v+ = R v + w`` over the steps (compiled).

The same RK4 as the closed-loop rollout, in exact arithmetic; in floats the operations are
ordered differently: positions agree to about 1e-14 of their extent (tests/test_openloop.py).
The scaled velocities z lose digits in proportion to a large offset (z is small next to
``alpha_z beta_z y``, which cancels against the input): 4e-14 of their extent at an offset
of 9, 2e-11 at 5000.
Exponents below -700 are clipped to -700 before `exp`: those terms are below 1e-304 of the
largest one (which is 1 after the max shift) and vanish in the normalised sum either way,
and numpy's vector `exp` would take its slow path on underflow.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dmp import basis, codegen
from dmp.combine import Modulated, Parallel, Sequence, window

BLOCK = 2048  # steps per pass at most: bounds memory for long rollouts
CLIP = -700.0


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


def stage_function(terms: list[LeafTerm], t: ca.SX, dt: float, n_steps: int) -> ca.Function:
    """``(phase0 (P,), times (1, S)) -> (stage phases (P, 4S), coefs (L, 4S), phases (P, S))``.

    Column ``4 k + j`` holds stage j of step k (see `rk4_stages`).
    """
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
    step = ca.Function("stage_step", [ph, tt], [nxt, ca.horzcat(*stages), cs, nxt])
    acc = step.mapaccum("stage_acc", n_steps, 1)
    ph0, times = ca.MX.sym("phase0", sum(sizes)), ca.MX.sym("times", 1, n_steps)
    _, S, C, P = acc(ph0, times)
    return ca.Function("cdmp_openloop_stages", [ph0, times], [S, C, P],
                       ["phase0", "times"], ["stages", "coefs", "phases"])


def stage_major(S: np.ndarray, n_steps: int) -> np.ndarray:
    """Rows ``4 k + j`` (step k, stage j) reordered to ``j n_steps + k``: each stage's rows
    contiguous, as `combine_stages` reads them."""
    return S.reshape(n_steps, 4, -1).transpose(1, 0, 2).reshape(4 * n_steps, -1)


def combine_stages(G: np.ndarray, UT: np.ndarray, WT: np.ndarray, W: np.ndarray) -> None:
    """``W[k] = (sum_j G[0, j] u_jk, sum_j G[1, j] u_jk)``: the recurrence's input (S, 2n)
    from the stage inputs UT (4S, n), stage-major; WT (2, S n) is work space."""
    S, n = W.shape[0], UT.shape[1]
    np.matmul(G, UT.reshape(4, S * n), out=WT)
    W[:, :n] = WT[0].reshape(S, n)
    W[:, n:] = WT[1].reshape(S, n)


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


def recurrence_function(n: int, n_steps: int) -> ca.Function:
    """``(v0 (2n,), r (4,), W (2n, S)) -> (y, z) after every step (2n, S)``: ``y+ = r0 y +
    r1 z + W_y``, ``z+ = r2 y + r3 z + W_z`` per dimension, r the 2 x 2 step matrix R
    row by row (`linear_step`)."""
    v, r, w = ca.SX.sym("v", 2 * n), ca.SX.sym("r", 4), ca.SX.sym("w", 2 * n)
    y, z = v[:n], v[n:]
    nxt = ca.vertcat(r[0] * y + r[1] * z + w[:n], r[2] * y + r[3] * z + w[n:])
    step = ca.Function("lin_step", [v, r, w], [nxt, r, nxt])
    # r rides along as a second accumulator: constant, not repeated per step
    acc = step.mapaccum("lin_acc", n_steps, [0, 1], [0, 1])
    v0, r0, W = ca.MX.sym("v0", 2 * n), ca.MX.sym("r", 4), ca.MX.sym("W", 2 * n, n_steps)
    _, _, Y = acc(v0, r0, W)
    return ca.Function("cdmp_openloop_linear", [v0, r0, W], [Y], ["v0", "r", "W"], ["yz"])


@functools.lru_cache(maxsize=64)
def _centres(kind: str, n_basis: int, alpha_s: float):
    c, h = (basis.gaussian_centres(n_basis, alpha_s) if kind == "discrete"
            else basis.von_mises_centres(n_basis))
    c.flags.writeable = h.flags.writeable = False  # shared by every call
    return c, h


def features_at(prim, stages: np.ndarray, out: np.ndarray | None = None,
                work: np.ndarray | None = None) -> np.ndarray:
    """Basis features of `prim` at its stage phases, shape (N, n_points).

    `stages` has shape (n_phase, n_points). The same real functions as
    `dmp.basis.gaussian_features` (max-shifted) and `dmp.basis.von_mises_features`.
    `out` (and, for a rhythmic primitive, `work`), of shape (N, n_points), are filled
    instead of allocating: fresh large arrays cost page faults on every call.
    """
    c, h = _centres(prim.kind, prim.n_basis, prim.alpha_s)
    shape = (prim.n_basis, stages.shape[1])
    a = np.empty(shape) if out is None else out
    if prim.kind == "discrete":
        s = stages[0]
        np.subtract(s, c[:, None], out=a)
        np.multiply(a, a, out=a)
        np.multiply(a, -h[:, None], out=a)
        np.subtract(a, a.max(axis=0), out=a)
        np.maximum(a, CLIP, out=a)
        np.exp(a, out=a)
        np.multiply(a, s / a.sum(axis=0), out=a)
        return a
    x1, x2 = stages[0], stages[1]
    r = np.sqrt(x1 * x1 + x2 * x2)
    b = np.empty(shape) if work is None else work
    np.multiply(np.cos(c)[:, None], x1 / r, out=a)
    np.multiply(np.sin(c)[:, None], x2 / r, out=b)
    np.add(a, b, out=a)
    np.subtract(a, 1.0, out=a)
    np.multiply(a, h[:, None], out=a)
    np.maximum(a, CLIP, out=a)
    np.exp(a, out=a)
    np.divide(a, a.sum(axis=0), out=a)
    return a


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

    Raises RuntimeError without a C compiler (the passes 1 and 4 are compiled). One
    instance owns its buffers: do not run it from two threads at once (`dmp.rollout`
    locks its memoised instances).
    """

    def __init__(self, node, dt: float, n_steps: int, full: bool = False):
        from dmp.compose import _initial, shared_constants, transformation_tau

        alpha_z, beta_z, tau_demo = shared_constants(node)
        self.tau = tau = transformation_tau(node, tau_demo)
        self.n, self.n_steps, self.dt, self.full = node.n_dims, int(n_steps), float(dt), full
        t = ca.SX.sym("t")
        self.terms = leaf_terms(node, t)
        Ms, cs = [], []
        for tm in self.terms:
            lf, p = tm.leaf, tm.leaf.primitive
            aR = lf.scale * lf.rotation
            az_bz = p.alpha_z * p.beta_z  # the leaf's own, as `Modulated.input` (equal to 1e-9)
            Ms.append(aR @ p.weights.T)
            cs.append(aR @ (az_bz * p.goal) + az_bz * lf.offset)
        self.M = np.ascontiguousarray(np.hstack(Ms))  # (n, sum N_l)
        self.C = np.column_stack(cs)  # (n, L)
        y0, z0 = _initial(node, tau, 1.0, 0.0)
        self.ph0 = np.concatenate([tm.leaf.primitive.phase_start(max(tm.start, 0.0),
                                                                 tm.leaf.time_scale)
                                   for tm in self.terms]).astype(float)
        self.yz0 = np.concatenate([y0, z0]).astype(float)
        self.R, self.G = linear_step(alpha_z, beta_z, tau, self.dt)
        rows = sum(tm.leaf.primitive.n_basis for tm in self.terms) + len(self.terms)
        # the features of one block take rows x 4 block doubles: keep them near 8 MB
        self.block = min(self.n_steps, BLOCK, max(64, 2**18 // rows))
        stages = stage_function(self.terms, t, self.dt, self.block)
        linear = recurrence_function(self.n, self.block)
        self.raw_stages, self.raw_linear = codegen.raw_function(stages), \
            codegen.raw_function(linear)
        if self.raw_stages is None or self.raw_linear is None:
            raise RuntimeError("cdmp: the open-loop rollout needs a C compiler")
        P, L, B = self.ph0.size, len(self.terms), self.block
        self._ph_in, self._times = np.empty(P), np.empty(B)
        self._S, self._C, self._P = np.empty((4 * B, P)), np.empty((4 * B, L)), np.empty((B, P))
        self.raw_stages.bind([self._ph_in, self._times], [self._S, self._C, self._P])
        self._v_in, self._W = np.empty(2 * self.n), np.empty((B, 2 * self.n))
        self._Y = np.empty((B, 2 * self.n))
        self._r = np.ascontiguousarray(self.R.ravel())
        self.raw_linear.bind([self._v_in, self._r, self._W], [self._Y])
        self._offsets = np.cumsum([0] + [tm.leaf.primitive.n_phase for tm in self.terms])
        self._rows = np.cumsum([0] + [tm.leaf.primitive.n_basis for tm in self.terms])
        self._phi = np.empty((int(self._rows[-1]) + L, 4 * B))
        self.MC = np.ascontiguousarray(np.hstack([self.M, self.C]))  # weights, then constants
        self._work = [np.empty((tm.leaf.primitive.n_basis, 4 * B))
                      if tm.leaf.primitive.kind == "rhythmic" else None for tm in self.terms]
        self._UT, self._WT = np.empty((4 * B, self.n)), np.empty((2, B * self.n))
        # a leaf whose coefficient is the constant 1 (no weight, no window) needs no scaling
        self._unit = [bool(ca.is_equal(tm.coef, ca.SX(1.0))) for tm in self.terms]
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
            self.raw_stages.run()
            self._combine()
            self._v_in[:] = v
            self.raw_linear.run()
            self.Y[k0:k0 + m] = self._Y[:m]
            if self.full:
                self.phases[k0:k0 + m] = self._P[:m]
            ph, v = self._P[m - 1].copy(), self._Y[m - 1].copy()

    def _combine(self) -> None:
        """W (B, 2n): the two stage combinations of the summed input, all leaves at once.

        Stage-major columns (``j B + k``: stage j of step k): the features of all leaves,
        each scaled by its coefficient where that is not constantly 1, and the
        coefficients themselves (for the constant parts) go through ONE product with the
        stacked modulated weights and constants; the stage gains combine the result.
        """
        B, L = self.block, len(self.terms)
        S = stage_major(self._S, B)
        K = self._C.reshape(B, 4, L).transpose(2, 1, 0).reshape(L, 4 * B)
        o, rows = self._offsets, self._rows
        for i, tm in enumerate(self.terms):
            phi = features_at(tm.leaf.primitive, S[:, o[i]:o[i + 1]].T,
                              out=self._phi[rows[i]:rows[i + 1]], work=self._work[i])
            if not self._unit[i]:
                phi *= K[i]
        self._phi[rows[-1]:] = K
        # the input at every stage, as (4B, n) = (stage, step, dim): contiguous per stage
        np.matmul(self._phi.T, self.MC.T, out=self._UT)
        combine_stages(self.G, self._UT, self._WT, self._W)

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
