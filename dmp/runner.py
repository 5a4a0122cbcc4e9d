"""Online execution: a certified plan one RK4 step at a time, for a control loop.

`Runner(node, dt)` compiles one classical RK4 step of the node's composed system (the very
step `dmp.rollout` takes: `dmp.integrate.rk4_step`) to C and calls it through ctypes with
preallocated buffers, so a step costs a few microseconds. Between steps the caller may
replace the position and velocity (`set_state`: the measured state fed back) and move the
plan (`set_goal`, `set_offset`). docs/online.md says what the certificate promises then.

The moved plan: the step function has one parameter ``d`` (n,), a constant input
``alpha_z beta_z d`` added to the shared transformation system's z equation,

    tau dz/dt = -alpha_z beta_z y - alpha_z z + u(t) + alpha_z beta_z d,

whose solutions are exactly those of ``d = 0`` translated by d (``y - d`` obeys the
unmoved system). It is a group offset added at run time: it changes the input, not the
Jacobian, so the node's certificate (its metric and rate) holds for every d, and the
motion converges from wherever it is to the translated plan at the certified rate.
``set_offset(b)`` sets ``d = b - node.offset`` (the plan's own offset becomes b) and
``set_goal(g)`` sets ``d = g - goal`` with `plan_goal` the plan's unmoved goal; with
``d = 0`` the step is `dmp.integrate.rk4_step` to the bit.
"""

from __future__ import annotations

import ctypes
import math
import numbers
import threading
from collections import OrderedDict

import casadi as ca
import numpy as np

from dmp import codegen, integrate
from dmp.combine import Modulated, Parallel, Sequence, as_node, node_key
from dmp.compose import DMPSystem, build
from dmp.options import Options
from dmp.run import UncertifiedError, _vector, certificate_for

_MEMO_SIZE = 16
_memo: OrderedDict = OrderedDict()
_memo_lock = threading.Lock()


def step_function(dsys: DMPSystem, dt: float) -> ca.Function:
    """One RK4 step of a built system with the plan's translation d as a parameter:
    ``(x (N,), k, d (n,)) -> (x_next (N,), k + 1, (y, yd) of x_next (2n,))``, at the time
    ``t = k dt`` (the product a rollout's sample times are, `dmp.integrate.rollout`).

    The same four stages as `dmp.integrate.rk4_step`, each rate plus the constant input
    ``alpha_z beta_z d / tau`` in the z rows (module docstring).
    """
    sysm, n = dsys.system, dsys.n_dims
    f = sysm.function()
    x, k, d = ca.MX.sym("x", sysm.n), ca.MX.sym("k"), ca.MX.sym("d", n)
    extra = ca.vertcat(ca.MX.zeros(n), dsys.alpha_z * dsys.beta_z / dsys.tau * d,
                       ca.MX.zeros(sysm.n - 2 * n))

    def rate(tt, xx):
        return f(tt, xx) + extra

    t = k * dt
    k1 = rate(t, x)
    k2 = rate(t + dt / 2, x + dt / 2 * k1)
    k3 = rate(t + dt / 2, x + dt / 2 * k2)
    k4 = rate(t + dt, x + dt * k3)
    nxt = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    out = ca.vertcat(nxt[:n], nxt[n:2 * n] / dsys.tau)  # as `DMPSystem.velocities`
    return ca.Function("cdmp_runner_step", [x, k, d], [nxt, k + 1, out], ["x", "k", "d"],
                       ["x_next", "k_next", "y_yd"])


def plan_goal(node) -> np.ndarray:
    """Where a plan's input holds it once every phase has settled, shape (n,).

    The superposition of its leaves' modulated goals ``a R g + b`` with the weights the plan
    ends with (a sequence's children whose window stays open, ``t3 = inf``), plus the
    groups' offsets: a discrete plan comes to rest there; a rhythmic leaf contributes the
    centre it oscillates about (its goal is its demo's mean position).
    """
    node = as_node(node, "plan_goal")
    if isinstance(node, Modulated):
        return node.map_position(node.primitive.goal)
    total = np.array(node.offset, dtype=float)
    if isinstance(node, Parallel):
        for c, w in zip(node.nodes, node.weights, strict=True):
            total = total + w * plan_goal(c)
    elif isinstance(node, Sequence):
        for c, win in zip(node.nodes, node.windows, strict=True):
            if math.isinf(win[2]):  # the window at t -> inf: 1 if it never closes, else 0
                total = total + plan_goal(c)
    return total


def _prepared(node, dt: float, compiled: bool):
    """(built system, step function, library path or None), memoised by the node's content
    and dt (building and hashing cost milliseconds; each Runner keeps its own buffers)."""
    key = (node_key(node), float(dt).hex(), bool(compiled))
    with _memo_lock:
        hit = _memo.get(key)
        if hit is not None:
            _memo.move_to_end(key)
            return hit
    dsys = build(node)
    fn = step_function(dsys, float(dt))
    path = codegen.library_path(fn) if compiled else None  # None: no compiler (warned)
    hit = (dsys, fn, path)
    with _memo_lock:
        _memo[key] = hit
        while len(_memo) > _MEMO_SIZE:
            _memo.popitem(last=False)
    return hit


#: The step through one pointer: ``s = {f, arg tables (2), res tables (2), iw, w, current}``
#: calls the compiled step ``f`` from the current buffer into the other and flips it. A
#: ctypes call costs per argument: this one costs 0.45 us less than f's five (measured at
#: (6, 30): 2.95 against 3.39 us with the step itself, docs/performance.md).
_TRAMPOLINE = r"""
#include <stdint.h>
typedef int (*casadi_fn)(const double **, double **, long long *, double *, int);
int cdmp_runner_step(intptr_t *s) {
    intptr_t c = s[7];
    int r = ((casadi_fn)s[0])((const double **)s[1 + c], (double **)s[3 + c],
                              (long long *)s[5], (double *)s[6], 0);
    if (!r) s[7] = 1 - c;
    return r;
}
"""
_tramp_lock = threading.Lock()
_tramp_cache: list = []


def _trampoline():
    """The compiled `_TRAMPOLINE` (built once per machine, loaded once per process), or None
    (no compiler, a compiler that rejects it, or pointers that are not 64-bit)."""
    with _tramp_lock:
        if not _tramp_cache:
            fn = None
            if ctypes.sizeof(ctypes.c_void_p) == 8:
                try:
                    path = codegen.source_library_path("cdmp_runner_step", _TRAMPOLINE,
                                                       codegen.PORTABLE_FLAGS)
                except codegen.CompileError:
                    path = None
                if path is not None:
                    fn = ctypes.CDLL(str(path)).cdmp_runner_step
                    fn.restype, fn.argtypes = ctypes.c_int, [ctypes.c_void_p]
            _tramp_cache.append(fn)
        return _tramp_cache[0]


class Runner:
    """A certified plan stepped one RK4 step at a time (a control loop's stepper).

    Left alone, N steps equal ``dmp.rollout(node, dt, N dt)`` (the same RK4; to rounding,
    tests/test_runner.py). Refuses an uncertified node, like `dmp.rollout`.

    Parameters
    ----------
    node : Primitive, Modulated, Parallel or Sequence
    dt : float > 0
        The step, within RK4's stability limit (as `dmp.rollout`).
    options : dmp.options.Options, optional
        Certification options (as `dmp.rollout`).
    compiled : bool
        False steps on CasADi's virtual machine (as without a C compiler, which warns).

    Attributes
    ----------
    dt, tau : the step and the shared transformation system's tau (``z = tau dy/dt``)
    n_dims : int
    compiled : bool  whether the C library steps
    certificate : the node's certificate (`dmp.run.certificate_for`)

    One Runner is one state: do not step it from two threads at once.
    """

    def __init__(self, node, dt: float = 1e-3, *, options: Options | None = None,
                 compiled: bool = True):
        if isinstance(node, DMPSystem):
            raise TypeError("dmp.Runner takes a combination node, not a built system")
        node = as_node(node, "dmp.Runner")
        if isinstance(dt, bool) or not isinstance(dt, numbers.Real) or not math.isfinite(dt) \
                or dt <= 0:
            raise ValueError(f"dmp.Runner: expected dt > 0, got {dt!r}")
        dt = float(dt)
        integrate._check_step(node, dt)
        cert = certificate_for(node, options)
        if not cert.certified:
            raise UncertifiedError(f"not certified: {cert.reason}")
        self.certificate = cert
        self.dt, self.n_dims = dt, node.n_dims
        self._dsys, self._fn, path = _prepared(node, dt, compiled)
        self.tau = self._dsys.tau
        self._offset0 = np.array(node.offset, dtype=float)
        self._goal0 = plan_goal(node)
        n, N = self.n_dims, self._dsys.system.n
        # two state buffers stepped into each other (no copy per step), the step counter
        # beside each, the translation d, the output (y, yd); `_S` is the stepper's state
        # (`_TRAMPOLINE`), its last entry the current buffer (0 or 1) on every path
        self._x = [np.empty(N), np.empty(N)]
        self._k = [np.zeros(1), np.zeros(1)]
        self._d = np.zeros(n)
        self._out = np.empty(2 * n)
        self._yv, self._ydv = self._out[:n], self._out[n:]
        self._S = np.zeros(8, dtype=np.int64)
        self._raw = self._tramp = self._sp = None
        self.compiled = path is not None
        if self.compiled:
            self._raw = codegen.RawFunction(path, self._fn.name())  # holds the library
            addr, (n_arg, n_res, n_iw, n_w) = self._raw.c_entry()
            self._iw, self._w = np.zeros(n_iw, dtype=np.int64), np.zeros(n_w)
            self._tables = []  # kept alive: `_S` holds their addresses
            for i in (0, 1):  # the step from buffer i into buffer 1 - i
                arg = (ctypes.c_void_p * n_arg)()
                res = (ctypes.c_void_p * n_res)()
                arg[0], arg[1], arg[2] = (self._x[i].ctypes.data, self._k[i].ctypes.data,
                                          self._d.ctypes.data)
                res[0], res[1], res[2] = (self._x[1 - i].ctypes.data,
                                          self._k[1 - i].ctypes.data, self._out.ctypes.data)
                self._tables.append((arg, res))
            self._S[:7] = [addr, ctypes.addressof(self._tables[0][0]),
                           ctypes.addressof(self._tables[1][0]),
                           ctypes.addressof(self._tables[0][1]),
                           ctypes.addressof(self._tables[1][1]), self._iw.ctypes.data,
                           self._w.ctypes.data]
            self._tramp = _trampoline()
            self._sp = ctypes.c_void_p(self._S.ctypes.data)
            if self._tramp is None:  # the compiled step through ctypes directly (slower)
                proto = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p,
                                         ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int)
                self._c = proto(addr)
        self.reset()

    # --- state ----------------------------------------------------------------------------
    @property
    def t(self) -> float:
        """The time of the current state, ``k dt`` after k steps (as a rollout's samples)."""
        return float(self._k[self._S[7]][0]) * self.dt

    @property
    def y(self) -> np.ndarray:
        """The current position, shape (n,) (a copy)."""
        return self._x[self._S[7]][:self.n_dims].copy()

    @property
    def yd(self) -> np.ndarray:
        """The current velocity dy/dt, shape (n,)."""
        n = self.n_dims
        return self._x[self._S[7]][n:2 * n] / self.tau

    @property
    def x(self) -> np.ndarray:
        """Every state of the composed system (`dmp.compose.build`'s layout), a copy."""
        return self._x[self._S[7]].copy()

    @property
    def goal(self) -> np.ndarray:
        """The plan's goal (`plan_goal`), moved by `set_goal` / `set_offset`."""
        return self._goal0 + self._d

    @property
    def offset(self) -> np.ndarray:
        """The plan's offset (the node's own, ``node.offset``), moved likewise."""
        return self._offset0 + self._d

    # --- control --------------------------------------------------------------------------
    def step(self) -> tuple[np.ndarray, np.ndarray]:
        """Advance one RK4 step of dt; returns the new (position, velocity), each (n,)."""
        if self._sp is not None and self._tramp is not None:
            if self._tramp(self._sp):
                raise RuntimeError("cdmp: the compiled step returned an error")
        else:
            self._step_slowly()
        return self._yv.copy(), self._ydv.copy()

    def _step_slowly(self) -> None:
        """The step without the trampoline: CasADi's VM, or the compiled step called
        through ctypes with its five arguments."""
        cur = int(self._S[7])
        if self.compiled:
            arg, res = self._tables[cur]
            if self._c(ctypes.addressof(arg), ctypes.addressof(res), self._iw.ctypes.data,
                       self._w.ctypes.data, 0):
                raise RuntimeError("cdmp: the compiled step returned an error")
        else:
            nxt, k, out = self._fn(self._x[cur], self._k[cur], self._d)
            self._x[1 - cur][:] = np.asarray(nxt).ravel()
            self._k[1 - cur][:] = float(k)
            self._out[:] = np.asarray(out).ravel()
        self._S[7] = 1 - cur

    def set_state(self, y, yd) -> None:
        """Replace the position and the velocity dy/dt (each n numbers): the measured state
        fed back. The phases (and re-timed leaves' own systems) are not touched."""
        n = self.n_dims
        y = _vector("dmp.Runner.set_state", "y", y, n)
        yd = _vector("dmp.Runner.set_state", "yd", yd, n)
        x = self._x[self._S[7]]
        x[:n], x[n:2 * n] = y, self.tau * yd

    def set_offset(self, b) -> None:
        """Move the whole plan so that its offset is b (n numbers): from now on it tracks
        ``y + (b - node.offset)`` of the plan as built. The state is not moved."""
        b = _vector("dmp.Runner.set_offset", "b", b, self.n_dims)
        self._d[:] = b - self._offset0

    def set_goal(self, g) -> None:
        """Move the whole plan so that its goal (`plan_goal`) is g (n numbers): the same
        translation as `set_offset`, named by where the plan ends."""
        g = _vector("dmp.Runner.set_goal", "g", g, self.n_dims)
        self._d[:] = g - self._goal0

    def reset(self) -> None:
        """Back to t = 0, the initial state and the plan as built (no goal or offset change)."""
        self._S[7] = 0
        self._x[0][:] = self._dsys.x0
        self._k[0][:] = 0.0
        self._d[:] = 0.0

    def __repr__(self) -> str:
        return (f"Runner(n_dims={self.n_dims}, dt={self.dt:g}, t={self.t:g}, "
                f"compiled={self.compiled})")
