"""Fixed-step RK4 rollouts of a composed system, compiled to C (paper Sec. III-E)."""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import casadi as ca
import numpy as np

from contraction.errors import InputError
from dmp import codegen, forcing_kernel
from dmp.combine import Modulated, Parallel, Sequence, as_node, group_offset, node_key
from dmp.compose import DMPSystem, build, has_retimed_leaf


@dataclass(frozen=True)
class Trajectory:
    """A rolled-out movement.

    Attributes
    ----------
    t : ndarray, shape (T,)
    y : ndarray, shape (T, n)  positions
    yd : ndarray, shape (T, n) velocities
    x : ndarray, shape (T, n_states) full states (transformation + canonical)
    compiled : bool  whether the C library ran (False: CasADi virtual machine)
    dims : tuple of str  names of the n dimensions (its primitives' demo columns), or ()
    """

    t: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    x: np.ndarray
    compiled: bool
    dims: tuple = ()


def rk4_step(system, dt: float) -> ca.Function:
    """One classical RK4 step ``(x, t) -> x_next``.

    Built at the MX level over four calls of the system's SX function, not by
    inlining it four times: the generated C then holds the right-hand side once
    (4x less code: gcc compiles a 50-dimensional primitive in seconds instead of
    tens of seconds, and the loop stays in the instruction cache). The arithmetic
    is the same, operation by operation.
    """
    f = system.function()
    x, t = ca.MX.sym("x", system.n), ca.MX.sym("t")
    k1 = f(t, x)
    k2 = f(t + dt / 2, x + dt / 2 * k1)
    k3 = f(t + dt / 2, x + dt / 2 * k2)
    k4 = f(t + dt, x + dt * k3)
    return ca.Function("rk4_step", [x, t], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def rollout_function(system, dt: float, n_steps: int) -> ca.Function:
    """``(x0 (n,1), times (1, n_steps)) -> states (n, n_steps)``: all steps in one call."""
    acc = rk4_step(system, dt).mapaccum(n_steps)
    x0, times = ca.MX.sym("x0", system.n), ca.MX.sym("times", 1, n_steps)
    # wrap so the generated C symbol has a fixed name (mapaccum names nest by powers of 10)
    return ca.Function("cdmp_rollout", [x0, times], [acc(x0, times)], ["x0", "times"], ["x"])


# In-process memo of rollout functions: building the MX rollout and serialising it
# for the disk-cache key cost more than the integration itself (8.7 ms vs 2 ms at
# (2, 50), 166 ms vs 15 ms at (50, 60)). The function is fully determined by the
# system's SX function (its serialisation holds every constant exactly), dt and the
# number of steps, so that is the key. Small LRU: entries hold compiled libraries.
_MEMO_SIZE = 32
_memo: OrderedDict = OrderedDict()


def cached_rollout_function(system, dt: float, n_steps: int,
                            compiled: bool) -> tuple[ca.Function, bool]:
    """`rollout_function`, compiled via `codegen.compile_function` when asked, memoised.

    Returns
    -------
    function : casadi.Function
    compiled : bool
        Whether `function` is a compiled library.
    """
    key = (codegen.function_hash(system.function()), float(dt).hex(), int(n_steps),
           bool(compiled))

    def make():
        fn = rollout_function(system, float(dt), int(n_steps))
        return codegen.compile_function(fn) if compiled else (fn, False)

    return _memoised(_memo, key, make)


_memo_lock = threading.Lock()


def _memoised(memo: OrderedDict, key, make, size: int = _MEMO_SIZE):
    """``memo[key]``, made by `make()` on a miss (None is not stored); LRU of `size`.

    Thread-safe; `make` runs outside the lock (two threads may both make a missing entry:
    the last one is kept, both are valid).
    """
    with _memo_lock:
        hit = memo.get(key)
        if hit is not None:
            memo.move_to_end(key)
            return hit
    hit = make()
    if hit is not None:
        with _memo_lock:
            memo[key] = hit
            memo.move_to_end(key)
            while len(memo) > size:
                memo.popitem(last=False)
    return hit


def default_duration(node) -> float:
    """Long enough to see a node's movement settle: the latest leaf's end + margin."""
    end = 0.0
    node = as_node(node, "default_duration")

    def walk(nd, start):
        nonlocal end
        start += nd.t_offset
        if isinstance(nd, Modulated):
            p = nd.primitive
            length = p.tau * nd.time_scale * (1.2 if p.kind == "discrete" else 2 * 2 * math.pi)
            end = max(end, start + length)
        elif isinstance(nd, Parallel):
            for c in nd.nodes:
                walk(c, start)
        elif isinstance(nd, Sequence):
            for c, off, win in zip(nd.nodes, nd.t_offsets, nd.windows, strict=True):
                walk(c.shifted(off), start)
                if math.isfinite(win[3]):
                    end = max(end, start + win[3])

    walk(node, 0.0)
    return end


#: RK4 is stable on the negative real axis for |lambda dt| < 2.785; kept below with a margin
RK4_REAL_LIMIT = 2.5


def _check_step(node, dt: float) -> None:
    """Refuse a step that makes RK4 unstable on the fastest transformation system: its
    double eigenvalue is ``-alpha_z / (2 tau)`` (critical damping), the stiffest of a tree
    (phases and oscillator radii are far slower)."""
    from dmp.compose import leaf_tau

    worst = max(lf.primitive.alpha_z / (2 * leaf_tau(lf)) for lf in node.leaves())
    if dt * worst > RK4_REAL_LIMIT:
        raise InputError("rollout", "dt", f"expected a step below {RK4_REAL_LIMIT / worst:.3g} "
                         f"s: the fastest transformation system (eigenvalue -{worst:.4g}/s) "
                         f"makes RK4 unstable at dt = {dt:g}")


def rollout(node, dt: float = 1e-3, t_end: float | None = None, *,
            compiled: bool = True) -> Trajectory:
    """Integrate a node (or a built `DMPSystem`) with fixed-step RK4, certificate or not.

    This is the integrator itself; `dmp.rollout` checks the certificate first and
    calls it.

    Parameters
    ----------
    node : Modulated, Parallel, Sequence or DMPSystem
    dt : float > 0
    t_end : float > 0, optional
        Defaults to `default_duration(node)`.
    compiled : bool
        Generate C, compile with gcc -O3 and run that (cached by hash); False runs
        CasADi's virtual machine.

    Returns
    -------
    Trajectory with T = round(t_end / dt) + 1 samples.
    """
    if not isinstance(node, DMPSystem):
        node = as_node(node, "dmp.integrate.rollout")
    if t_end is None:
        t_end = default_duration(node) if not isinstance(node, DMPSystem) else 1.0
    for name, v in (("dt", dt), ("t_end", t_end)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
            raise InputError("rollout", name, f"expected a number > 0, got {v!r}")
    if not isinstance(node, DMPSystem):
        _check_step(node, dt)
    n_steps = max(1, round(t_end / dt))
    if n_steps > 50_000_000:
        raise InputError("rollout", "t_end", f"expected at most 5e7 steps, got {n_steps}")
    if compiled and _open_loop_applies(node):
        got = _open_loop_states(node, float(dt), n_steps)
        if got is not None:
            X, tau, n = *got, node.n_dims
            t = np.arange(n_steps + 1) * dt
            return Trajectory(t, X[:, :n], X[:, n:2 * n] / tau, X, True)
    dsys = node if isinstance(node, DMPSystem) else build(node)
    fn, ran_compiled = cached_rollout_function(dsys.system, float(dt), n_steps, compiled)
    times = np.arange(n_steps) * dt
    X = np.asarray(fn(dsys.x0, times.reshape(1, -1)))
    X = np.hstack([dsys.x0.reshape(-1, 1), X]).T
    t = np.arange(n_steps + 1) * dt
    return Trajectory(t, dsys.positions(X), dsys.velocities(X), X, ran_compiled)


# --- open loop: the forcing precomputed -----------------------------------------------------
# Entries keep their block buffers (the stage phases and the combined inputs of up to 512
# steps: preallocated, they save the page faults of fresh arrays on every call), so fewer
# of them than of compiled functions.
OPEN_MEMO_SIZE = 8
_open_memo: OrderedDict = OrderedDict()


def _open_loop_applies(node) -> bool:
    # load() is None without a compiler, too; the kernel sums leaf inputs only, so a group's
    # offset (a constant input of its own) takes the default path, as do re-timed leaves
    # (their own transformation systems are states of the graph)
    return isinstance(node, Modulated | Parallel | Sequence) and not _has_group_offset(node) \
        and not has_retimed_leaf(node) and forcing_kernel.load() is not None


def _has_group_offset(node) -> bool:
    if isinstance(node, Modulated):
        return False
    return group_offset(node) is not None or any(_has_group_offset(c) for c in node.nodes)


def _open_loop_states(node, dt: float, n_steps: int):
    """(all states, tau) of the RK4 rollout of `node` by `dmp.openloop.OpenLoopRollout` (the
    same RK4: no phase depends on (y, z)), or None to use the default path.

    No composed graph is built (at (50, 60) that alone costs more than the rollout).
    """
    from dmp.openloop import OpenLoopRollout

    def make():
        try:
            return OpenLoopRollout(node, dt, n_steps, full=True), threading.Lock()
        except RuntimeError:  # no compiler after all: the default path decides
            return None

    hit = _memoised(_open_memo, (node_key(node), dt.hex(), n_steps), make, OPEN_MEMO_SIZE)
    if hit is None:
        return None
    ol, lock = hit
    with lock:  # one set of buffers per memo entry: one rollout at a time through it
        ol.run()
        X = ol.states()  # a fresh array: the block buffers stay with the memo
        ol.release()  # the results do not
        return X, ol.tau
