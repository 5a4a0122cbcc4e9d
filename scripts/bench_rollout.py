"""Rollout benchmark (issue 6): cdmp against the libraries users pick today and plain C.

    python scripts/bench_rollout.py                       # full run (docs/performance.md)
    python scripts/bench_rollout.py --steps 20 --repeats 1 --variants 4 --quick
    python scripts/bench_rollout.py --online-only         # dmp.Runner.step() vs DMP.step (#17)
    python scripts/bench_rollout.py --orientation-only    # rollout_orientation vs CartesianDMP
    python scripts/bench_rollout.py --pose-only           # the same on a pose (position too)

One primitive per configuration (n_dims, n_basis) is learned once with `dmp.learn`
from a synthetic smooth demo of duration 1 s (so tau = 1), and the same weights
are handed to every library. How each library's parameters are matched to cdmp's
formulation is documented next to its runner and in docs/performance.md.
Every trajectory is checked against cdmp's before it is timed; all timings of one
configuration are interleaved (round-robin) and reported as medians (and minima).
"""

from __future__ import annotations

import argparse
import ctypes
import hashlib
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# one core for every runner: numpy's BLAS (used by the open-loop path) must not
# take the second core that the C loops do not get. Set before numpy loads.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import dmp  # noqa: E402
from dmp import basis, batch, codegen, integrate, openloop  # noqa: E402

CONFIGS = ((2, 50), (6, 30), (50, 60))
DT = 1e-3
# RK4 implementations of the same equations must agree to rounding; Euler ones
# are compared with a cdmp-formulation Euler loop of their own stepping convention.
AGREE_TOL = 1e-9


# --- the shared primitive ---------------------------------------------------------------------
def synthetic_demo(n_dims: int, n_samples: int = 1001):
    """Smooth discrete demo on [0, 1] s: t (P,), y (P, n); start and goal differ per dim."""
    t = np.linspace(0.0, 1.0, n_samples)
    mj = 10 * t**3 - 15 * t**4 + 6 * t**5  # minimum-jerk 0 -> 1
    cols = [(1.0 + 0.1 * j) * mj + 0.2 * np.sin(2 * np.pi * (j % 3 + 1) * t) * mj * (1 - mj)
            + 0.05 * j for j in range(n_dims)]
    return t, np.column_stack(cols)


def learn_primitive(n_dims: int, n_basis: int):
    t, y = synthetic_demo(n_dims)
    return dmp.learn(t, y, "discrete", n_basis=n_basis, name=f"bench{n_dims}x{n_basis}")


def demo_extent(prim) -> float:
    return float(np.ptp(synthetic_demo(prim.n_dims)[1], axis=0).max())


# --- hand-written C reference -------------------------------------------------------------------
C_SOURCE = r"""
/* cdmp's discrete DMP (one primitive), classical RK4, written by hand.
   State x = (y[n], z[n], s); W is (N, n) row-major; p0 = alpha_z beta_z g. */
#include <math.h>
#include <string.h>
#define MAXN 256
#define MAXB 512

static void rate(int n, int nb, const double *x, double tau, double azbz, double az,
                 double as, const double *c, const double *h, const double *W,
                 const double *p0, double *dx) {
    const double *y = x, *z = x + n;
    double s = x[2 * n], a[MAXB], e[MAXB], f[MAXN], amax = -INFINITY, sum = 0.0;
    for (int i = 0; i < nb; i++) {          /* exponents, and their max (underflow guard) */
        double d = s - c[i];
        a[i] = -h[i] * d * d;
        if (a[i] > amax) amax = a[i];
    }
    for (int i = 0; i < nb; i++) { e[i] = exp(a[i] - amax); sum += e[i]; }
    double scale = s / sum;
    for (int d = 0; d < n; d++) f[d] = 0.0;
    for (int i = 0; i < nb; i++) {          /* f += W[i, :] psi_i: vectorises over d */
        double psi = e[i] * scale;
        const double *w = W + (size_t)i * n;
        for (int d = 0; d < n; d++) f[d] += w[d] * psi;
    }
    for (int d = 0; d < n; d++) {
        dx[d] = z[d] / tau;
        dx[n + d] = (-azbz * y[d] - az * z[d] + f[d] + p0[d]) / tau;
    }
    dx[2 * n] = -as * s / tau;
}

int dmp_rollout(int n, int nb, int steps, double dt, double tau, double az, double bz,
                double as, const double *c, const double *h, const double *W,
                const double *p0, const double *x0, double *out) {
    int m = 2 * n + 1;
    double x[2 * MAXN + 1], xt[2 * MAXN + 1], k1[2 * MAXN + 1], k2[2 * MAXN + 1],
           k3[2 * MAXN + 1], k4[2 * MAXN + 1], azbz = az * bz;
    if (n > MAXN || nb > MAXB) return 1;
    memcpy(x, x0, m * sizeof(double));
    for (int k = 0; k < steps; k++) {
        rate(n, nb, x, tau, azbz, az, as, c, h, W, p0, k1);
        for (int j = 0; j < m; j++) xt[j] = x[j] + 0.5 * dt * k1[j];
        rate(n, nb, xt, tau, azbz, az, as, c, h, W, p0, k2);
        for (int j = 0; j < m; j++) xt[j] = x[j] + 0.5 * dt * k2[j];
        rate(n, nb, xt, tau, azbz, az, as, c, h, W, p0, k3);
        for (int j = 0; j < m; j++) xt[j] = x[j] + dt * k3[j];
        rate(n, nb, xt, tau, azbz, az, as, c, h, W, p0, k4);
        for (int j = 0; j < m; j++) x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        memcpy(out + (size_t)k * m, x, m * sizeof(double));
    }
    return 0;
}
"""
C_FLAGS = ("-O3",)


def build_c_reference() -> ctypes.CDLL:
    """Compile `C_SOURCE` with gcc -O3 (cached by source hash) and load it."""
    cc = codegen.compiler()
    if cc is None:
        raise RuntimeError("no C compiler: the C reference needs gcc")
    key = hashlib.sha256((C_SOURCE + " ".join(C_FLAGS)).encode()).hexdigest()[:16]
    out = codegen.cache_dir() / f"bench_reference_{key}.so"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=out.parent) as tmp:
            src = Path(tmp) / "reference.c"
            src.write_text(C_SOURCE)
            lib = Path(tmp) / out.name
            subprocess.run([cc, *C_FLAGS, "-shared", "-fPIC", "-o", str(lib), str(src), "-lm"],
                           check=True, capture_output=True)
            os.replace(lib, out)
    lib = ctypes.CDLL(str(out))
    lib.dmp_rollout.restype = ctypes.c_int
    lib.dmp_rollout.argtypes = [ctypes.c_int] * 3 + [ctypes.c_double] * 5 + [ctypes.c_void_p] * 6
    return lib


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.c_void_p)


class CReference:
    """The hand-written C loop via ctypes, with preallocated numpy buffers."""

    name = "C reference (gcc -O3, hand-written)"

    def __init__(self, prim, dt, n_steps, lib=None):
        self.lib = lib or build_c_reference()
        c, h = basis.gaussian_centres(prim.n_basis, prim.alpha_s)
        self.n, self.nb, self.steps = prim.n_dims, prim.n_basis, n_steps
        self.bufs = [np.ascontiguousarray(a, dtype=float) for a in
                     (c, h, prim.weights, prim.alpha_z * prim.beta_z * prim.goal,
                      dmp.build(prim.modulate()).x0)]
        self.out = np.zeros((n_steps, 2 * self.n + 1))
        self.consts = (float(dt), prim.tau, prim.alpha_z, prim.beta_z, prim.alpha_s)
        self.ptrs = [_ptr(a) for a in self.bufs] + [_ptr(self.out)]

    def run(self):
        if self.lib.dmp_rollout(self.n, self.nb, self.steps, *self.consts, *self.ptrs):
            raise RuntimeError("C reference: sizes exceed its static buffers")

    def positions(self):
        return np.vstack([self.bufs[4][: self.n], self.out[:, : self.n]])


# --- cdmp ---------------------------------------------------------------------------------------
class CdmpCompiled:
    """cdmp's compiled rollout library, called like the C reference (ctypes, preallocated)."""

    name = "cdmp compiled (ctypes, preallocated)"

    def __init__(self, prim, dt, n_steps):
        self.ds = dmp.build(prim.modulate())
        self.fn = integrate.rollout_function(self.ds.system, dt, n_steps)
        self.raw = codegen.raw_function(self.fn)
        self.x0 = self.ds.x0.copy()
        self.times = np.arange(n_steps) * dt
        self.out = np.zeros((n_steps, self.ds.system.n))
        self.raw.bind([self.x0, self.times], [self.out])

    def run(self):
        self.raw.run()

    def positions(self):
        return np.vstack([self.x0[: self.ds.n_dims], self.out[:, : self.ds.n_dims]])


class CdmpExternal(CdmpCompiled):
    """The same library through CasADi's Python wrapper (casadi.external), numpy in/out."""

    name = "cdmp compiled (casadi.external call)"

    def __init__(self, prim, dt, n_steps):
        super().__init__(prim, dt, n_steps)
        self.ext, _ = codegen.compile_function(self.fn)
        self.t_row = self.times.reshape(1, -1)

    def run(self):
        self.X = self.ext(self.x0, self.t_row)

    def positions(self):
        return np.vstack([self.x0[: self.ds.n_dims], np.asarray(self.X).T[:, : self.ds.n_dims]])


class CdmpVM(CdmpExternal):
    """The same CasADi function on CasADi's virtual machine (no C)."""

    name = "cdmp CasADi VM"

    def run(self):
        self.X = self.fn(self.x0, self.t_row)


class CdmpOpenLoop:
    """`dmp.openloop.OpenLoopRollout`, prepared once and run: stage phases (compiled),
    features (numpy, vector exp), one BLAS product, the linear recurrence (compiled).
    What `dmp.rollout` runs for any tree when a compiler is there."""

    name = "cdmp open loop (precomputed forcing)"

    def __init__(self, prim, dt, n_steps):
        self.ol = batch.OpenLoopRollout(prim, dt, n_steps)

    def run(self):
        self.ol.run()

    def positions(self):
        return self.ol.positions()


class CdmpEndToEnd:
    """`dmp.rollout(node, dt, t_end)`: certificate memo, open-loop rollout memo (both keyed
    by the node's content), run, Trajectory."""

    name = "cdmp dmp.rollout() end to end (cached)"

    def __init__(self, prim, dt, n_steps):
        self.node, self.dt, self.t_end = prim.modulate(), dt, n_steps * dt
        self.run()

    def run(self):
        self.traj = dmp.rollout(self.node, self.dt, self.t_end)

    def positions(self):
        return self.traj.y


# --- movement_primitives (dfki-ric) -------------------------------------------------------------

def _peer_dmp(DMP, prim, dt):
    """movement_primitives' DMP with cdmp's primitive: its gains, basis and weights (the
    same ODE), for the peer rows."""
    m = DMP(prim.n_dims, execution_time=prim.tau, dt=dt, n_weights_per_dim=prim.n_basis,
            int_dt=dt, alpha_y=prim.alpha_z, beta_y=prim.beta_z)
    c, h = basis.gaussian_centres(prim.n_basis, prim.alpha_s)
    ft = m.forcing_term
    ft.alpha_z = prim.alpha_s
    ft.centers[:], ft.widths[:] = c, h
    ft.weights_[:, :] = prim.weights.T
    return m


class MovementPrimitives:
    """movement_primitives' Cython step functions on its `DMP`'s forcing term.

    Parameter map (its DMP: ``tau^2 ydd = alpha_y (beta_y (g - y) - tau yd) + f(z)``,
    ``f(z) = z W psi(z) / sum psi``, ``psi_i = exp(-w_i (z - c_i)^2)``,
    ``z = exp(-alpha_z t / tau)`` in closed form): execution_time = tau,
    alpha_y = alpha_z, beta_y = beta_z, forcing_term.alpha_z = alpha_s, its centers
    and widths overwritten with cdmp's c_i and h_i (its own widths use
    ``-log(overlap)/dc^2``), weights_ = W^T, start velocity yd0. This is exactly
    cdmp's transformation system (S = I). Its `open_loop` samples the forcing at
    ``t_{k+1}, t_{k+1} + dt/2, t_{k+1} + dt`` (one step late); we drive the same
    step function with ``last_t = t_k - dt, t = t_k`` so its RK4 stages sit at
    ``t_k, t_k + dt/2, t_k + dt`` like classical RK4. Remaining difference: its
    phase is exact, cdmp integrates the phase with RK4 (rounding level).
    """

    def __init__(self, prim, dt, n_steps, step="rk4-cython"):
        from movement_primitives.dmp import DMP
        from movement_primitives.dmp._dmp import DMP_STEP_FUNCTIONS

        self.name = f"movement_primitives {step}"
        self.step = DMP_STEP_FUNCTIONS[step]
        self.rk4 = step.startswith("rk4")
        n = prim.n_dims
        m = _peer_dmp(DMP, prim, dt)
        ft = m.forcing_term
        self.ft, self.prim, self.dt, self.n_steps = ft, prim, dt, n_steps
        self.alpha_y, self.beta_y = m.alpha_y, m.beta_y
        self.zeros = np.zeros(n)
        self.Y = np.zeros((n_steps + 1, n))

    def run(self):
        p, dt, zeros, ft, step = self.prim, self.dt, self.zeros, self.ft, self.step
        y, yd = p.y0.copy(), p.yd0.copy()
        goal, ay, by, tau = p.goal, self.alpha_y, self.beta_y, p.tau
        Y = self.Y
        Y[0] = y
        shift = dt if self.rk4 else 0.0
        for k in range(self.n_steps):
            step(k * dt - shift, (k + 1) * dt - shift, y, yd, goal, zeros, zeros, goal, zeros,
                 zeros, tau, 0.0, ay, by, ft, int_dt=dt)
            Y[k + 1] = y

    def positions(self):
        return self.Y


# --- online: one step at a time (issue 17) ---------------------------------------------------
class CdmpRunnerSteps:
    """`dmp.Runner(node, dt)`: reset, then n_steps calls of `step()` (each returns fresh
    position and velocity arrays, which a control loop would send on). The same RK4 as
    `dmp.rollout` (agreement 1e-12). `check()` runs it keeping the positions."""

    name = "cdmp dmp.Runner.step()"

    def __init__(self, prim, dt, n_steps):
        self.r = dmp.Runner(prim.modulate(), dt)
        self.n_steps = n_steps
        self.Y = np.zeros((n_steps + 1, prim.n_dims))

    def run(self):
        self.r.reset()
        step = self.r.step
        for _ in range(self.n_steps):
            y, yd = step()

    def check(self):
        r, Y = self.r, self.Y
        r.reset()
        Y[0] = r.y
        for k in range(self.n_steps):
            Y[k + 1] = r.step()[0]

    def positions(self):
        return self.Y


class MovementPrimitivesSteps:
    """movement_primitives' `DMP.step(last_y, last_yd)` loop with its rk4-cython step function,
    n_steps calls keeping each position: its API for a control loop.

    Parameters mapped as in `MovementPrimitives` (the same ODE), and configured with
    start_y = y0, start_yd = yd0, goal_y = g. Its `step` advances its clock first and samples
    the forcing one step late (see `MovementPrimitives`); starting the clock at -dt puts its RK4
    stages at ``t_k, t_k + dt/2, t_k + dt`` like classical RK4.
    """

    name = "movement_primitives DMP.step (rk4-cython)"

    def __init__(self, prim, dt, n_steps):
        from movement_primitives.dmp import DMP

        m = _peer_dmp(DMP, prim, dt)
        m.configure(start_y=prim.y0.copy(), start_yd=prim.yd0.copy(), goal_y=prim.goal.copy())
        self.m, self.dt, self.n_steps = m, dt, n_steps
        self.Y = np.zeros((n_steps + 1, prim.n_dims))

    def _start(self):
        m = self.m
        m.reset()
        m.initialized = False
        m.t = -self.dt
        return m.start_y.copy(), m.start_yd.copy()

    def run(self):
        y, yd = self._start()
        step = self.m.step
        for _ in range(self.n_steps):
            y, yd = step(y, yd, step_function="rk4-cython")

    def check(self):
        y, yd = self._start()
        Y = self.Y
        Y[0] = y
        for k in range(self.n_steps):
            y, yd = self.m.step(y, yd, step_function="rk4-cython")
            Y[k + 1] = y

    def positions(self):
        return self.Y


def bench_online(n_dims=6, n_basis=30, n_steps=1000, repeats=15, dt=DT, peers=True, log=print):
    """Microseconds per control-loop step: `dmp.Runner.step()` against movement_primitives'
    `DMP.step` (when installed), each checked against `dmp.rollout` first; interleaved
    repeats of n_steps steps, median and minimum per step."""
    prim = learn_primitive(n_dims, n_basis)
    runners = [CdmpRunnerSteps(prim, dt, n_steps)]
    if peers and peers_available().get("mp_cython"):
        runners.append(MovementPrimitivesSteps(prim, dt, n_steps))
    ref = dmp.rollout(prim.modulate(), dt, n_steps * dt).y
    ext = demo_extent(prim)
    agree = {}
    for r in runners:
        r.check()
        agree[r.name] = float(np.abs(r.positions() - ref).max() / ext)
    # the Runner's compiled step alone (one ctypes call, no arrays returned): where time goes
    one = runners[0].r
    tramp, sp = one._tramp, one._sp

    class _Bare:
        name = "  of which: the compiled step (one ctypes call)"

        def run(self):
            for _ in range(n_steps):
                tramp(sp)

    bare = [_Bare()] if tramp is not None and sp is not None else []
    times = time_interleaved(runners + bare, repeats)
    one.reset()  # the bare calls stepped it
    res = {"n_dims": n_dims, "n_basis": n_basis, "n_steps": n_steps, "repeats": repeats,
           "compiled": one.compiled, "runners": {}}
    for name, ts in times.items():
        res["runners"][name] = {"median_us": 1e6 * float(np.median(ts)) / n_steps,
                                "min_us": 1e6 * float(np.min(ts)) / n_steps,
                                "vs_rollout": agree.get(name),
                                "ok": agree.get(name, 0.0) <= AGREE_TOL}
    log(format_online(res))
    return res


def format_online(res) -> str:
    lines = [f"\nOnline: one RK4 step per call at ({res['n_dims']}, {res['n_basis']}), "
             f"{res['n_steps']} steps per run, median of {res['repeats']} interleaved runs",
             f"{'runner':52s} {'median us':>10s} {'min us':>8s}  agreement with dmp.rollout"]
    for name, r in res["runners"].items():
        agree = "" if r["vs_rollout"] is None else f"{r['vs_rollout']:.1e}"
        flag = "" if r["ok"] else "  MISMATCH"
        lines.append(f"{name:52s} {r['median_us']:10.2f} {r['min_us']:8.2f}  {agree}{flag}")
    return "\n".join(lines)


# --- orientation (issue #16) -----------------------------------------------------------------
def _compare_module():
    """scripts/compare_cartesian_dmp.py: the tilt demo and the CartesianDMP mapping."""
    import importlib.util

    path = Path(__file__).resolve().parent / "compare_cartesian_dmp.py"
    spec = importlib.util.spec_from_file_location("compare_cartesian_dmp", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class _Orientation:
    """A runner of the orientation row: `run()` rolls out n_steps, `quaternions()`."""

    def quaternions(self):
        return self.Q


class CdmpOrientationRollout(_Orientation):
    """`dmp.orientation.rollout_orientation(node, dt, t_end)` of a certified primitive,
    warm (certificate and compiled rollout memoised): the chart's open loop, then Exp to
    quaternions and the angular velocity. The node (`prim.modulate()`) is made once and
    kept (the orientation certificate is memoised by content, so a primitive passed itself
    would find it too, after building its chart's key)."""

    name = "cdmp rollout_orientation() end to end"

    def __init__(self, prim, dt, n_steps):
        from dmp.orientation import rollout_orientation

        self.f, self.prim, self.dt, self.t_end = rollout_orientation, prim.modulate(), dt, \
            n_steps * dt
        self.run()

    def run(self):
        self.Q = self.f(self.prim, self.dt, self.t_end).q


def _exp_times(v, vd, c):
    """``Exp(v) c`` (w, x, y, z) and ``omega = J(v) vd`` on Python floats (numpy's
    vectorised `dmp.quaternion` helpers cost about 0.4 ms per call pair on 3-vectors)."""
    x, y, z = v
    th = math.sqrt(x * x + y * y + z * z)
    if th < 1e-4:
        k, a, b = 0.5 - th * th / 48, 0.5 - th * th / 24, 1 / 6 - th * th / 120
    else:
        k, a, b = math.sin(0.5 * th) / th, (1 - math.cos(th)) / th**2, (th - math.sin(th)) / th**3
    ew, ex, ey, ez = math.cos(0.5 * th), k * x, k * y, k * z
    cw, cx, cy, cz = c
    q = (ew * cw - ex * cx - ey * cy - ez * cz, ew * cx + ex * cw + ey * cz - ez * cy,
         ew * cy - ex * cz + ey * cw + ez * cx, ew * cz + ex * cy - ey * cx + ez * cw)
    p, r, u = vd
    c1 = (y * u - z * r, z * p - x * u, x * r - y * p)  # v x vd
    c2 = (y * c1[2] - z * c1[1], z * c1[0] - x * c1[2], x * c1[1] - y * c1[0])
    return q, (p + a * c1[0] + b * c2[0], r + a * c1[1] + b * c2[1], u + a * c1[2] + b * c2[2])


class CdmpOrientationSteps(_Orientation):
    """`dmp.Runner` on the chart node, one compiled RK4 step per call, each mapped to the
    quaternion ``Exp(v) q_c`` and ``omega = J(v) dv/dt`` (`_exp_times`): what a control
    loop sends on, as CartesianDMP.step returns y and yd."""

    name = "cdmp Runner.step() + Exp and omega"

    def __init__(self, prim, dt, n_steps):
        node = prim.modulate()
        self.r, self.c, self.n_steps = dmp.Runner(node.chart_node(), dt), \
            tuple(float(x) for x in node.centre), n_steps
        self.Q = np.zeros((n_steps + 1, 4))

    def run(self):
        r, c, Q = self.r, self.c, self.Q
        r.reset()
        Q[0] = _exp_times(r.y.tolist(), (0.0, 0.0, 0.0), c)[0]
        step = r.step
        for k in range(1, self.n_steps + 1):
            v, vd = step()
            Q[k], omega = _exp_times(v.tolist(), vd.tolist(), c)


class MpQuaternionOpenLoop(_Orientation):
    """movement_primitives' orientation open loop alone (`dmp_open_loop_quaternion`, its
    Cython `dmp_step_quaternion`: semi-implicit Euler), weights from its own `imitate` with
    cdmp's gains and basis (`compare_cartesian_dmp.peer_learned`)."""

    name = "movement_primitives quaternion open loop"

    def __init__(self, m, dt, n_steps, cmp):
        self.m, self.dt, self.n_steps, self.cmp = m, dt, n_steps, cmp

    def run(self):
        self.Q = self.cmp.peer_rollout(self.m, self.n_steps, self.dt)


class MpCartesianOpenLoop(_Orientation):
    """`CartesianDMP.open_loop()`: position (zero weights, rk4-cython) and orientation."""

    name = "movement_primitives CartesianDMP.open_loop"

    def __init__(self, m, dt, n_steps):
        self.m, self.run_t = m, n_steps * dt - 0.5 * dt

    def run(self):
        self.Q = self.m.open_loop(run_t=self.run_t)[1][:, 3:]


class MpCartesianSteps(_Orientation):
    """`CartesianDMP.step(last_y, last_yd)` n_steps times (its control-loop API)."""

    name = "movement_primitives CartesianDMP.step"

    def __init__(self, m, dt, n_steps):
        self.m, self.n_steps = m, n_steps
        self.Q = np.zeros((n_steps + 1, 4))

    def run(self):
        m, Q = self.m, self.Q
        m.reset()
        y, yd = m.start_y.copy(), m.start_yd.copy()
        Q[0] = y[3:]
        step = m.step
        for k in range(1, self.n_steps + 1):
            y, yd = step(y, yd)
            Q[k] = y[3:]


def bench_orientation(n_steps=3000, repeats=7, dt=DT, peers=True, log=print):
    """The orientation row: the tilt demo of tests/orientation (3 s), learned by cdmp and by
    movement_primitives' CartesianDMP with the same gains and basis; each runner's rollout
    checked against the demo (max angle, rad) and against cdmp's, then timed interleaved."""
    from dmp import quaternion as qt
    from dmp.orientation import learn_orientation
    from dmp.orientation_certify import certify_orientation

    cmp = _compare_module()
    t, q = cmp.tilt_demo()
    prim = learn_orientation(t, q, "discrete", name="tilt")
    cert = certify_orientation(prim)
    runners = [CdmpOrientationRollout(prim, dt, n_steps), CdmpOrientationSteps(prim, dt, n_steps)]
    if peers and peers_available().get("movement_primitives"):
        m = cmp.peer_learned(t, q, prim, dt)
        runners += [MpQuaternionOpenLoop(m, dt, n_steps, cmp), MpCartesianOpenLoop(m, dt, n_steps),
                    MpCartesianSteps(m, dt, n_steps)]
    for r in runners:
        r.run()
    ref = runners[0].quaternions()
    k = np.rint(t / dt).astype(int)
    k = k[k <= n_steps]
    res = {"demo": "tilt (tests/orientation _tilt_demo), 3 s, 601 samples", "n_steps": n_steps,
           "repeats": repeats, "certified": bool(cert.certified), "runners": {}}
    times = time_interleaved(runners, repeats)
    for r in runners:
        Q, ts = r.quaternions(), times[r.name]
        res["runners"][r.name] = {
            "median_s": float(np.median(ts)), "min_s": float(np.min(ts)),
            "per_step_us": 1e6 * float(np.median(ts)) / n_steps,
            "vs_demo_rad": float(qt.angle(qt.multiply(Q[k], qt.conjugate(q[: len(k)]))).max()),
            "vs_cdmp_rad": float(qt.angle(qt.multiply(Q, qt.conjugate(ref))).max())}
    log(format_orientation(res))
    return res


def format_orientation(res) -> str:
    lines = [f"\nOrientation: {res['demo']}; {res['n_steps']} steps at dt = {DT:g}, median of "
             f"{res['repeats']} interleaved runs (cdmp primitive certified: {res['certified']})",
             f"{'runner':44s} {'median ms':>10s} {'min ms':>9s} {'us/step':>8s} {'/cdmp':>7s}"
             f"  vs demo / vs cdmp (rad)"]
    cdmp = res["runners"][CdmpOrientationRollout.name]["median_s"]
    for name, r in res["runners"].items():
        lines.append(f"{name:44s} {1e3 * r['median_s']:10.3f} {1e3 * r['min_s']:9.3f} "
                     f"{r['per_step_us']:8.2f} {r['median_s'] / cdmp:7.1f}  "
                     f"{r['vs_demo_rad']:.1e} / {r['vs_cdmp_rad']:.1e}")
    return "\n".join(lines)


# --- pose (issue #16) ------------------------------------------------------------------------
class _Pose:
    """A runner of the pose row: `run()` rolls out n_steps; `positions()`, `quaternions()`."""

    def positions(self):
        return self.P

    def quaternions(self):
        return self.Q


class CdmpPoseRollout(_Pose, CdmpOrientationRollout):
    """`CdmpOrientationRollout` of a certified pose primitive (one 6-D chart primitive: x,
    y, z, rx, ry, rz), keeping the positions too."""

    def run(self):
        traj = self.f(self.prim, self.dt, self.t_end)
        self.P, self.Q = traj.p, traj.q


class CdmpPoseSteps(_Pose):
    """`dmp.Runner` on the 6-D chart node, one compiled RK4 step per call: the position
    and its velocity as they come, the chart point mapped to ``Exp(v) q_c`` and ``omega =
    J(v) dv/dt`` (`_exp_times`), as CartesianDMP.step returns y and yd."""

    name = "cdmp Runner.step() + Exp and omega"

    def __init__(self, prim, dt, n_steps):
        node = prim.modulate()
        self.r, self.c, self.n_steps = dmp.Runner(node.chart_node(), dt), \
            tuple(float(x) for x in node.centre), n_steps
        self.P, self.Q = np.zeros((n_steps + 1, 3)), np.zeros((n_steps + 1, 4))

    def run(self):
        r, c, P, Q = self.r, self.c, self.P, self.Q
        r.reset()
        y = r.y.tolist()
        P[0], Q[0] = y[:3], _exp_times(y[3:], (0.0, 0.0, 0.0), c)[0]
        step = r.step
        for k in range(1, self.n_steps + 1):
            y, yd = step()
            y, yd = y.tolist(), yd.tolist()
            P[k] = y[:3]
            Q[k], omega = _exp_times(y[3:], yd[3:], c)


class MpPoseOpenLoop(_Pose):
    """`CartesianDMP.open_loop()`: positions by its `rk4-cython` step, orientations by its
    Cython `dmp_step_quaternion`, weights from its own `imitate` of the pose."""

    name = "movement_primitives CartesianDMP.open_loop"

    def __init__(self, m, dt, n_steps):
        self.m, self.run_t = m, n_steps * dt - 0.5 * dt

    def run(self):
        Y = self.m.open_loop(run_t=self.run_t)[1]
        self.P, self.Q = Y[:, :3], Y[:, 3:]


class MpPoseSteps(_Pose):
    """`CartesianDMP.step(last_y, last_yd)` n_steps times (its control-loop API)."""

    name = "movement_primitives CartesianDMP.step"

    def __init__(self, m, dt, n_steps):
        self.m, self.n_steps = m, n_steps
        self.P, self.Q = np.zeros((n_steps + 1, 3)), np.zeros((n_steps + 1, 4))

    def run(self):
        m, P, Q = self.m, self.P, self.Q
        m.reset()
        y, yd = m.start_y.copy(), m.start_yd.copy()
        P[0], Q[0] = y[:3], y[3:]
        step = m.step
        for k in range(1, self.n_steps + 1):
            y, yd = step(y, yd)
            P[k], Q[k] = y[:3], y[3:]


def bench_pose(n_steps=3000, repeats=7, dt=DT, peers=True, log=print):
    """The pose row: `examples/demos/pose_tilt.csv` (3 s, 451 samples), learned by cdmp as
    one pose primitive and by CartesianDMP's own `imitate` with the same gains and basis
    (`compare_cartesian_dmp`); each runner's rollout checked against the demo (at the 151
    samples on the dt grid) and against cdmp's, positions (m) and orientations (rad), then
    timed interleaved."""
    from dmp import quaternion as qt
    from dmp.orientation import learn_orientation
    from dmp.orientation_certify import certify_orientation

    cmp = _compare_module()
    t, q, p = cmp.load_pose_demo()
    prim = learn_orientation(t, q, "discrete", p=p, name="pose_tilt")
    cert = certify_orientation(prim)
    runners = [CdmpPoseRollout(prim, dt, n_steps), CdmpPoseSteps(prim, dt, n_steps)]
    if peers and peers_available().get("movement_primitives"):
        m = cmp.peer_learned(t, q, prim, dt, p=p)
        runners += [MpPoseOpenLoop(m, dt, n_steps), MpPoseSteps(m, dt, n_steps)]
    for r in runners:
        r.run()
    P0, Q0 = runners[0].positions(), runners[0].quaternions()
    i, k = cmp.on_grid(t, dt)
    i, k = i[k <= n_steps], k[k <= n_steps]
    extent = float(np.linalg.norm(p - p[-1], axis=1).max())
    res = {"demo": "examples/demos/pose_tilt.csv (0.5 m reach, 40 deg tilt about a turning "
                   "axis), 3 s, 451 samples", "n_steps": n_steps, "repeats": repeats,
           "certified": bool(cert.certified), "extent_m": extent, "n_on_grid": len(i),
           "runners": {}}
    times = time_interleaved(runners, repeats)
    for r in runners:
        P, Q, ts = r.positions(), r.quaternions(), times[r.name]
        res["runners"][r.name] = {
            "median_s": float(np.median(ts)), "min_s": float(np.min(ts)),
            "per_step_us": 1e6 * float(np.median(ts)) / n_steps,
            "vs_demo_m": float(np.linalg.norm(P[k] - p[i], axis=1).max()),
            "vs_demo_rad": float(qt.angle(qt.multiply(Q[k], qt.conjugate(q[i]))).max()),
            "vs_cdmp_m": float(np.linalg.norm(P - P0, axis=1).max()),
            "vs_cdmp_rad": float(qt.angle(qt.multiply(Q, qt.conjugate(Q0))).max())}
    log(format_pose(res))
    return res


def format_pose(res) -> str:
    lines = [f"\nPose: {res['demo']}; {res['n_steps']} steps at dt = {DT:g}, median of "
             f"{res['repeats']} interleaved runs (cdmp primitive certified: {res['certified']});"
             f" vs demo at the {res['n_on_grid']} samples on the grid, extent "
             f"{res['extent_m']:.3g} m",
             f"{'runner':44s} {'median ms':>10s} {'min ms':>9s} {'us/step':>8s} {'/cdmp':>7s}"
             f"  vs demo m / rad   vs cdmp m / rad"]
    cdmp = res["runners"][CdmpPoseRollout.name]["median_s"]
    for name, r in res["runners"].items():
        lines.append(f"{name:44s} {1e3 * r['median_s']:10.3f} {1e3 * r['min_s']:9.3f} "
                     f"{r['per_step_us']:8.2f} {r['median_s'] / cdmp:7.1f}  "
                     f"{r['vs_demo_m']:.1e} / {r['vs_demo_rad']:.1e}  "
                     f"{r['vs_cdmp_m']:.1e} / {r['vs_cdmp_rad']:.1e}")
    return "\n".join(lines)


# --- pydmps --------------------------------------------------------------------------------------
class Pydmps:
    """pydmps 0.2 `DMPs_discrete` stepped n_steps times (its own Euler scheme).

    Parameter map (its DMP: ``ddy = (a_y (b_y (g - y) - dy/tau_p) + f) tau_p`` with a
    speed factor tau_p, ``f = x (g - y0) w psi / sum psi``, ``x`` by explicit Euler
    ``x += -a_x x dt``): tau_p = 1/tau = 1 (the demo lasts 1 s; for tau != 1 its
    ``f tau_p`` would not scale like cdmp's ``F / tau^2``), a_y = alpha_z,
    b_y = beta_z, a_x = alpha_s, c and h overwritten with cdmp's, w[d] = W[:, d] /
    (g_d - y0_d) (its front term), dy reset to yd0. It integrates
    semi-implicit Euler with the forcing at the end of each step.
    """

    name = "pydmps 0.2 step (Euler)"

    def __init__(self, prim, dt, n_steps):
        from pydmps.dmp_discrete import DMPs_discrete

        if abs(prim.tau - 1.0) > 1e-12:
            raise ValueError("pydmps mapping needs tau = 1")
        n = prim.n_dims
        span = prim.goal - prim.y0
        w = (prim.weights / span).T
        self.d = DMPs_discrete(n_dmps=n, n_bfs=prim.n_basis, dt=dt, y0=prim.y0.copy(),
                               goal=prim.goal.copy(), w=w, ay=np.full(n, prim.alpha_z),
                               by=np.full(n, prim.beta_z), ax=prim.alpha_s)
        c, h = basis.gaussian_centres(prim.n_basis, prim.alpha_s)
        self.d.c, self.d.h = c, h
        self.prim, self.n_steps = prim, n_steps
        self.Y = np.zeros((n_steps + 1, n))

    def run(self):
        d, Y = self.d, self.Y
        d.reset_state()
        d.dy[:] = self.prim.yd0
        Y[0] = d.y
        for k in range(self.n_steps):
            Y[k + 1] = d.step()[0]

    def positions(self):
        return self.Y


def matched_euler(prim, dt, n_steps, phases) -> np.ndarray:
    """cdmp's equations stepped like the Euler libraries: semi-implicit Euler,
    forcing at the end of each step with the given phase sequence s_1..s_n.

    Returns positions, shape (n_steps + 1, n).
    """
    c, h = basis.gaussian_centres(prim.n_basis, prim.alpha_s)
    y, v = prim.y0.copy(), prim.yd0.copy()
    az, bz, tau = prim.alpha_z, prim.beta_z, prim.tau
    Y = [y.copy()]
    for s in phases:
        a = -h * (s - c) ** 2
        e = np.exp(a - a.max())
        F = prim.weights.T @ (s * e / e.sum())
        acc = (az * (bz * (prim.goal - y) - tau * v) + F) / tau**2
        v = v + dt * acc
        y = y + dt * v
        Y.append(y.copy())
    return np.array(Y)


# --- measurement ---------------------------------------------------------------------------
def time_interleaved(runners: list, repeats: int) -> dict:
    """Seconds per run of each runner, round-robin so load drifts hit all alike."""
    out = {r.name: [] for r in runners}
    for _ in range(repeats):
        for r in runners:
            t0 = time.perf_counter()
            r.run()
            out[r.name].append(time.perf_counter() - t0)
    return out


def peers_available() -> dict:
    found = {}
    for mod in ("movement_primitives", "pydmps"):
        try:
            __import__(mod)
            found[mod] = True
        except ImportError:
            found[mod] = False
    if found["movement_primitives"]:
        try:
            from movement_primitives.dmp._dmp import DMP_STEP_FUNCTIONS
            found["mp_cython"] = "rk4-cython" in DMP_STEP_FUNCTIONS
        except ImportError:  # e.g. its optional pytransform3d missing
            found["movement_primitives"] = found["mp_cython"] = False
    return found


def make_runners(prim, dt, n_steps, peers: bool = True, lib=None) -> list:
    """Every runner for one configuration (peers only when installed)."""
    runners = [CdmpCompiled(prim, dt, n_steps), CReference(prim, dt, n_steps, lib),
               CdmpOpenLoop(prim, dt, n_steps), CdmpExternal(prim, dt, n_steps),
               CdmpVM(prim, dt, n_steps), CdmpEndToEnd(prim, dt, n_steps)]
    if peers:
        have = peers_available()
        if have.get("mp_cython"):
            runners += [MovementPrimitives(prim, dt, n_steps, "rk4-cython"),
                        MovementPrimitives(prim, dt, n_steps, "euler-cython")]
        if have.get("pydmps"):
            runners.append(Pydmps(prim, dt, n_steps))
    return runners


def check_agreement(runners, prim, dt, n_steps) -> dict:
    """Run each runner once; error of its positions / demo extent against cdmp's.

    RK4 runners are compared with cdmp's compiled RK4 rollout; Euler runners with
    cdmp's equations stepped by their own scheme (`matched_euler`) and, for
    information, with cdmp's RK4 rollout too.
    """
    ext = demo_extent(prim)
    for r in runners:
        r.run()
    ref = runners[0].positions()
    t_end = (np.arange(1, n_steps + 1)) * dt
    exact_phase = np.exp(-prim.alpha_s * t_end / prim.tau)
    euler_phase = (1.0 - prim.alpha_s * dt / prim.tau) ** np.arange(1, n_steps + 1)
    out = {}
    for r in runners:
        y = r.positions()
        row = {"vs_cdmp_rk4": float(np.abs(y - ref).max() / ext)}
        if isinstance(r, Pydmps):
            matched = matched_euler(prim, dt, n_steps, euler_phase)
        elif isinstance(r, MovementPrimitives) and not r.rk4:
            matched = matched_euler(prim, dt, n_steps, exact_phase)
        else:
            matched = None
        if matched is not None:
            row["vs_matched_euler"] = float(np.abs(y - matched).max() / ext)
        key = "vs_matched_euler" if matched is not None else "vs_cdmp_rk4"
        row["ok"] = row[key] <= AGREE_TOL
        out[r.name] = row
    return out


def bench_configs(configs=CONFIGS, n_steps=1000, repeats=15, dt=DT, peers=True, log=print):
    """Agreement and interleaved timings for each (n_dims, n_basis). Returns a list of dicts."""
    lib = build_c_reference()
    results = []
    for n, nb in configs:
        prim = learn_primitive(n, nb)
        t0 = time.perf_counter()
        runners = make_runners(prim, dt, n_steps, peers, lib)
        setup = time.perf_counter() - t0
        agree = check_agreement(runners, prim, dt, n_steps)
        times = time_interleaved(runners, repeats)
        rows = {name: {"median_s": float(np.median(ts)), "min_s": float(np.min(ts)),
                       **agree[name]} for name, ts in times.items()}
        res = {"n_dims": n, "n_basis": nb, "n_steps": n_steps, "repeats": repeats,
               "setup_s": setup, "runners": rows}
        results.append(res)
        log(format_config(res))
    return results


def format_config(res) -> str:
    rows = res["runners"]
    cdmp = rows[CdmpCompiled.name]["median_s"]
    lines = [f"\n(n_dims, n_basis) = ({res['n_dims']}, {res['n_basis']}), {res['n_steps']} RK4 "
             f"steps, median of {res['repeats']} interleaved runs",
             f"{'runner':44s} {'median ms':>10s} {'min ms':>9s} {'/cdmp':>8s}  agreement"]
    for name, r in rows.items():
        agree = f"{r['vs_cdmp_rk4']:.1e} vs cdmp RK4"
        if "vs_matched_euler" in r:
            agree = f"{r['vs_matched_euler']:.1e} vs matched Euler; " + agree
        flag = "" if r["ok"] else "  MISMATCH"
        lines.append(f"{name:44s} {1e3 * r['median_s']:10.3f} {1e3 * r['min_s']:9.3f} "
                     f"{r['median_s'] / cdmp:8.2f}  {agree}{flag}")
    return "\n".join(lines)


# --- batch of modulated variants ------------------------------------------------------------
def random_variants(prim, n_variants: int, seed: int = 0) -> list:
    """Scales in [0.5, 2], random rotations, time scales in [0.5, 2], offsets ~ N(0, 1)."""
    rng = np.random.default_rng(seed)
    n = prim.n_dims
    out = []
    for _ in range(n_variants):
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        if np.linalg.det(Q) < 0:
            Q[:, 0] = -Q[:, 0]
        out.append({"scale": float(rng.uniform(0.5, 2.0)), "rotation": Q,
                    "time_scale": float(rng.uniform(0.5, 2.0)),
                    "offset": rng.normal(size=n)})
    return out


def bench_batch(n_dims=6, n_basis=30, n_variants=1000, n_steps=1000, repeats=3, dt=DT,
                threads=(1, 2), n_check=3, log=print):
    """RK4 steps per second of n_variants variants through one compiled function."""
    prim = learn_primitive(n_dims, n_basis)
    variants = random_variants(prim, n_variants)
    P = batch.pack_variants(prim, variants)
    # the compiled batch agrees with dmp.rollout of each modulated node
    Y = batch.batch_rollout(prim, P[:, :n_check], dt, n_steps)
    err = max(float(np.abs(dmp.rollout(prim.modulate(**v), dt, n_steps * dt).y - Y[j]).max())
              for j, v in enumerate(variants[:n_check])) / demo_extent(prim)
    Pin = np.ascontiguousarray(P.ravel(order="F"))
    out = np.empty((n_variants * n_steps, n_dims))
    res = {"n_dims": n_dims, "n_basis": n_basis, "n_variants": n_variants, "n_steps": n_steps,
           "agreement_vs_rollout": err, "modes": {}}
    for nt in threads:
        mode = "serial" if nt == 1 else "thread"
        fn = batch.batch_function(prim, dt, n_steps, n_variants, mode, nt)
        flags = codegen.DEFAULT_FLAGS + (("-pthread",) if nt > 1 else ())
        t0 = time.perf_counter()
        raw = codegen.raw_function(fn, flags)
        build = time.perf_counter() - t0
        raw.bind([Pin], [out])
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            raw.run()
            ts.append(time.perf_counter() - t0)
        same = float(np.abs(out.reshape(n_variants, n_steps, n_dims)[:n_check]
                            - Y[:, 1:]).max())
        med = float(np.median(ts))
        res["modes"][f"{nt} thread(s)"] = {
            "median_s": med, "min_s": float(min(ts)), "steps_per_s": n_variants * n_steps / med,
            "build_or_load_s": build, "max_diff_vs_checked": same}
    # the open-loop method per variant (dmp.batch.OpenLoopBatch), one core
    t0 = time.perf_counter()
    ob = batch.OpenLoopBatch(prim, dt, n_steps)
    build = time.perf_counter() - t0
    ts, Yo = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        Yo = ob.rollout(P)
        ts.append(time.perf_counter() - t0)
    med = float(np.median(ts))
    res["modes"]["open loop, 1 core"] = {
        "median_s": med, "min_s": float(min(ts)), "steps_per_s": n_variants * n_steps / med,
        "build_or_load_s": build, "max_diff_vs_checked": float(np.abs(Yo[:n_check] - Y).max())}
    log(format_batch(res))
    return res


def format_batch(res) -> str:
    lines = [f"\nBatch: {res['n_variants']} variants x {res['n_steps']} RK4 steps at "
             f"({res['n_dims']}, {res['n_basis']}), one compiled function (and the open-loop "
             f"method per variant); agreement with "
             f"dmp.rollout {res['agreement_vs_rollout']:.1e}"]
    for mode, r in res["modes"].items():
        lines.append(f"  {mode:17s} median {r['median_s']:.3f} s (min {r['min_s']:.3f}) -> "
                     f"{r['steps_per_s']:.3g} RK4 steps/s   [codegen+gcc or load "
                     f"{r['build_or_load_s']:.2f} s]")
    return "\n".join(lines)


# --- first-use cost ------------------------------------------------------------------------------
def composition(n_primitives: int, n_dims: int = 2, n_basis: int = 50, n_steps: int = 1000):
    """A sequence of n_primitives different learned primitives with smooth hand-overs."""
    t, y = synthetic_demo(n_dims)
    prims = [dmp.learn(t, y * (1.0 + 0.1 * i) + 0.01 * i, "discrete", n_basis=n_basis)
             for i in range(n_primitives)]
    if n_primitives == 1:
        return prims[0].modulate()
    span = n_steps * DT / n_primitives
    offs = [i * span for i in range(n_primitives)]
    wins = [(o - 0.1 * span, o, o + span, o + 1.1 * span) for o in offs]
    wins[0] = (0.0, 0.0, span, 1.1 * span)
    wins[-1] = (offs[-1] - 0.1 * span, offs[-1], float("inf"), float("inf"))
    return dmp.sequence([p.modulate() for p in prims], offs, wins)


_LOAD_SNIPPET = r"""
import sys, time
sys.path.insert(0, {root!r})
import numpy as np
import casadi as ca
from dmp import codegen
fn = ca.Function.deserialize(open({ser!r}).read())
t0 = time.perf_counter(); path = codegen.library_path(fn); t1 = time.perf_counter()
f = ca.external(fn.name(), str(path)); t2 = time.perf_counter()
raw = codegen.RawFunction(path, fn.name()); t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


_OPEN_LOAD_SNIPPET = r"""
import sys, time
sys.path.insert(0, {root!r}); sys.path.insert(0, {root!r} + "/scripts")
import bench_rollout as b
from dmp import openloop
node = b.composition({k}, {n_dims}, {n_basis}, {n_steps})
t0 = time.perf_counter(); openloop.OpenLoopRollout(node, b.DT, {n_steps})
print(time.perf_counter() - t0)
"""


def first_use(sizes=(1, 10), n_dims=2, n_basis=50, n_steps=1000, log=print) -> dict:
    """Codegen + gcc time of a fresh library, and the load time of the cached one.

    Load is measured in a fresh Python process (a second dlopen in the same process
    is free): hash of the serialised function, then ``casadi.external`` and the
    ctypes `RawFunction` on the cached .so.
    """
    res = {}
    saved = os.environ.get("CDMP_CACHE_DIR")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["CDMP_CACHE_DIR"] = tmp
        try:
            for k in sizes:
                node = composition(k, n_dims, n_basis, n_steps)
                ds = dmp.build(node)
                fn = integrate.rollout_function(ds.system, DT, n_steps)
                t0 = time.perf_counter()
                path = codegen.library_path(fn)
                build = time.perf_counter() - t0
                ser = Path(tmp) / f"fn{k}.casadi"
                ser.write_text(fn.serialize())
                snippet = _LOAD_SNIPPET.format(root=str(ROOT), ser=str(ser))
                outp = subprocess.run([sys.executable, "-c", snippet], capture_output=True,
                                      text=True, check=True, env=dict(os.environ))
                hash_s, ext_s, raw_s = (float(v) for v in outp.stdout.split())
                res[k] = {"n_states": ds.system.n, "codegen_gcc_s": build, "hash_s": hash_s,
                          "load_external_s": ext_s, "load_ctypes_s": raw_s,
                          "so_bytes": path.stat().st_size}
                log(f"first use, {k}-primitive composition ({ds.system.n} states): codegen+gcc "
                    f"{build:.2f} s; cached: hash {1e3 * hash_s:.1f} ms + casadi.external load "
                    f"{1e3 * ext_s:.1f} ms (ctypes load {1e3 * raw_s:.1f} ms)")
                # the open-loop path dmp.rollout takes: its two small compiled functions
                t0 = time.perf_counter()
                openloop.OpenLoopRollout(node, DT, n_steps)
                ol_build = time.perf_counter() - t0
                snippet = _OPEN_LOAD_SNIPPET.format(root=str(ROOT), k=k, n_dims=n_dims,
                                                    n_basis=n_basis, n_steps=n_steps)
                outp = subprocess.run([sys.executable, "-c", snippet], capture_output=True,
                                      text=True, check=True, env=dict(os.environ))
                res[k].update(open_loop_build_s=ol_build, open_loop_load_s=float(outp.stdout))
                log(f"  open loop: first build (codegen+gcc) {ol_build:.2f} s; cached, in a "
                    f"fresh process {1e3 * float(outp.stdout):.1f} ms")
        finally:
            if saved is None:
                os.environ.pop("CDMP_CACHE_DIR", None)
            else:
                os.environ["CDMP_CACHE_DIR"] = saved
    return res


# --- summary -------------------------------------------------------------------------------
def machine() -> dict:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"nproc": os.cpu_count(), "cpu": model, "python": platform.python_version(),
            "casadi": ca.__version__, "numpy": np.__version__, "loadavg": load}


def targets(configs, batch_res, first, online=None) -> list[str]:
    """The issue's targets, each with the measured ratio and PASS / MISS.

    "cdmp compiled" is what `dmp.rollout` runs: the open-loop path (`dmp.openloop`),
    prepared once and run, like every peer's prepared DMP object; its end-to-end call
    and the closed-loop compiled function are reported next to it.
    """
    out = []
    for res in configs:
        rows = res["runners"]
        tag = f"({res['n_dims']}, {res['n_basis']})"
        c_loop = rows[CReference.name]["median_s"]
        mp = rows.get("movement_primitives rk4-cython")
        ol = rows.get(CdmpOpenLoop.name)
        cd = (ol or rows[CdmpCompiled.name])["median_s"]
        if mp:
            r = mp["median_s"] / cd
            out.append(f"{tag} cdmp (open loop) vs movement_primitives rk4-cython: {r:.0f}x "
                       f"faster (target >= 30x) {'PASS' if r >= 30 else 'MISS'}")
        out.append(f"{tag} cdmp (open loop) / hand-written C: {cd / c_loop:.2f} (target <= "
                   f"1.5) {'PASS' if cd / c_loop <= 1.5 else 'MISS'}")
        e2e, closed = rows.get(CdmpEndToEnd.name), rows[CdmpCompiled.name]["median_s"]
        if e2e and mp:
            out.append(f"{tag}   dmp.rollout() end to end: {mp['median_s'] / e2e['median_s']:.0f}x"
                       f" faster than rk4-cython, {e2e['median_s'] / c_loop:.2f} of the C loop")
        if mp:
            out.append(f"{tag}   closed-loop compiled function: {mp['median_s'] / closed:.0f}x "
                       f"faster than rk4-cython, {closed / c_loop:.2f} of the C loop")
    if batch_res:
        one = {k: m for k, m in batch_res["modes"].items() if k.startswith(("1 thread", "open"))}
        if one:
            best = max(one, key=lambda k: one[k]["steps_per_s"])
            sps = one[best]["steps_per_s"]
            out.append(f"batch {batch_res['n_variants']} variants at ({batch_res['n_dims']}, "
                       f"{batch_res['n_basis']}), 1 core ({best}): {sps:.3g} RK4 steps/s "
                       f"(target >= 1e6) {'PASS' if sps >= 1e6 else 'MISS'}")
    for k, r in (first or {}).items():
        if "open_loop_load_s" in r:
            out.append(f"{k}-primitive open loop: cached build {1e3 * r['open_loop_load_s']:.1f}"
                       f" ms (target < 50 ms) {'PASS' if r['open_loop_load_s'] < 0.05 else 'MISS'}"
                       f"; codegen+gcc {r['open_loop_build_s']:.2f} s")
        load = r["hash_s"] + r["load_external_s"]
        out.append(f"{k}-primitive: cached load {1e3 * load:.1f} ms (target < 50 ms) "
                   f"{'PASS' if load < 0.05 else 'MISS'}; codegen+gcc {r['codegen_gcc_s']:.2f} s"
                   + (f" (target < 10 s) {'PASS' if r['codegen_gcc_s'] < 10 else 'MISS'}"
                      if k >= 10 else ""))
    if online:
        rows, tag = online["runners"], f"({online['n_dims']}, {online['n_basis']})"
        us = rows[CdmpRunnerSteps.name]["median_us"]
        line = (f"{tag} dmp.Runner.step(): {us:.2f} us per step (target < 5 us) "
                f"{'PASS' if us < 5 else 'MISS'}")
        mp = rows.get(MovementPrimitivesSteps.name)
        if mp:
            line += (f"; movement_primitives DMP.step {mp['median_us']:.1f} us "
                     f"({mp['median_us'] / us:.0f}x longer)")
        out.append(line)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=31)
    ap.add_argument("--variants", type=int, default=1000)
    ap.add_argument("--batch-repeats", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke run)")
    ap.add_argument("--no-peers", action="store_true")
    ap.add_argument("--json", type=Path, help="write all results here")
    ap.add_argument("--online-only", action="store_true",
                    help="only the online row: dmp.Runner.step() against DMP.step")
    ap.add_argument("--orientation-only", action="store_true",
                    help="only the orientation row: rollout_orientation against CartesianDMP")
    ap.add_argument("--orientation-repeats", type=int, default=7)
    ap.add_argument("--pose-only", action="store_true",
                    help="only the pose row: rollout_orientation of a pose against CartesianDMP")
    a = ap.parse_args(argv)
    configs = ((2, 5),) if a.quick else CONFIGS
    info = machine()
    print(f"machine: nproc={info['nproc']} cpu={info['cpu']!r} python {info['python']} "
          f"casadi {info['casadi']} numpy {info['numpy']} loadavg {info['loadavg']}")
    print(f"peers: {peers_available()}")
    if a.online_only:
        online = bench_online(*((2, 5) if a.quick else (6, 30)), n_steps=a.steps,
                              repeats=a.repeats, peers=not a.no_peers)
        lines = targets([], None, None, online)
        print("\nTargets:\n" + "\n".join("  " + line for line in lines))
        if a.json:
            a.json.write_text(json.dumps({"machine": info, "online": online, "targets": lines,
                                          "argv": sys.argv}, indent=1))
        return 0
    orient_steps = 3 * a.steps  # the tilt and pose demos last 3 s: 3000 steps at the defaults
    if a.orientation_only:
        orient = bench_orientation(orient_steps, a.orientation_repeats, peers=not a.no_peers)
        if a.json:
            a.json.write_text(json.dumps({"machine": info, "orientation": orient,
                                          "argv": sys.argv}, indent=1))
        return 0
    if a.pose_only:
        pose = bench_pose(orient_steps, a.orientation_repeats, peers=not a.no_peers)
        if a.json:
            a.json.write_text(json.dumps({"machine": info, "pose": pose, "argv": sys.argv},
                                         indent=1))
        return 0
    cfg = bench_configs(configs, a.steps, a.repeats, peers=not a.no_peers)
    bres = bench_batch(n_variants=a.variants, n_steps=a.steps, repeats=a.batch_repeats,
                       n_basis=5 if a.quick else 30, threads=(1,) if a.quick else (1, 2))
    first = first_use(sizes=(1, 2) if a.quick else (1, 10), n_basis=5 if a.quick else 50,
                      n_steps=a.steps)
    online = bench_online(*((2, 5) if a.quick else (6, 30)), n_steps=a.steps,
                          repeats=a.repeats, peers=not a.no_peers)
    orient = bench_orientation(orient_steps, 1 if a.quick else a.orientation_repeats,
                               peers=not a.no_peers)
    pose = bench_pose(orient_steps, 1 if a.quick else a.orientation_repeats,
                      peers=not a.no_peers)
    print("\nTargets:")
    lines = targets(cfg, bres, first, online)
    for line in lines:
        print("  " + line)
    if a.json:
        a.json.write_text(json.dumps({"machine": info, "configs": cfg, "batch": bres,
                                      "first_use": {str(k): v for k, v in first.items()},
                                      "online": online, "orientation": orient, "pose": pose,
                                      "targets": lines, "argv": sys.argv},
                                     indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
