"""cdmp's orientation and pose DMPs against movement_primitives' CartesianDMP (issue #16).

    python scripts/compare_cartesian_dmp.py                  # tilt, fixed axis, pose_tilt pose
    python scripts/compare_cartesian_dmp.py --demo examples/demos/pose_tilt.csv
    python scripts/compare_cartesian_dmp.py --pose-demo OTHER.csv --no-fine
    python scripts/compare_cartesian_dmp.py --json out/compare.json

cdmp (`dmp.orientation`, Koutras-Doulgeri): a positional DMP on the chart
``v = Log(q g*)`` (world frame, goal 0), RK4. movement_primitives 0.9.1 `CartesianDMP`
(Ude et al. 2014): ``tau^2 domega/dt = alpha_y (beta_y Log(g q*) - tau omega) + f(z)`` on
the world-frame angular velocity omega, ``q <- Exp(dt omega) q``, semi-implicit Euler
with the forcing at the end of each step (its `dmp_step_quaternion`). The same gains
(alpha_y = alpha_z, beta_y = beta_z), canonical rate (its forcing_term alpha_z =
alpha_s), basis (its overlap set to exp(-1) makes its widths log(1/overlap)/dc^2 cdmp's
1/dc^2; centres and widths are then also copied bit for bit), n_basis, tau and dt.
docs/orientation.md ("Against movement_primitives' CartesianDMP") derives where the two
coincide (a rotation about one fixed axis: ``Log(g q*) = -v`` and ``omega = dv/dt``, so
the two ODEs are one) and where they differ (a turning axis: ``omega = J(v) dv/dt``).

What is measured (angles in rad, the geodesic distance on SO(3)):
- each library's reproduction of the demo (its own learning, its own integrator; theirs
  with ``imitate(..., allow_final_velocity=True)``, which keeps the demo's final velocity
  as cdmp does, and with its default False);
- their mutual difference;
- the same weights (cdmp's) in both: with the same Euler scheme the difference is the
  formulation alone (rounding about a fixed axis), against cdmp's RK4 it is the
  integrator;
- movement_primitives with a 10x finer internal step (int_dt = dt/10): its
  reproduction error shrinks like Euler's O(dt).

Reproduction errors are taken at the demo samples that fall on the rollout's grid t_k =
k dt (all of them at 200 Hz; every third of `pose_tilt.csv`'s 150 Hz samples): at the
others the nearest grid point is up to dt/3 away, which at that demo's peak 0.32 m/s and
0.59 rad/s is an error of up to 1e-4 m and 2e-4 rad that neither library makes.

The pose (`compare_pose`, the demo `examples/demos/pose_tilt.csv`): cdmp learns one 6-D
chart primitive (x, y, z, rx, ry, rz; one phase) and CartesianDMP its position DMP and
its quaternion DMP, with the same gains and basis for both parts. The positions are one
ODE in both (``tau^2 y'' = alpha (beta (g - y) - tau y') + F(s)``, goal g = the demo's
last sample, forcing ``W^T s psi / sum psi`` without a ``(g - y0)`` factor, the same
exponential phase), and both integrate it by the classical RK4 with one step per dt; but
movement_primitives 0.9.1's `dmp_step_rk4` (Python and Cython) samples the forcing at
``t, t + dt/2, t + dt`` with t the *end* of the step: one step ahead of RK4's ``t_k,
t_k + dt/2, t_{k+1}``. Measured: cdmp's weights in its rollout against cdmp's equations in
RK4 with that one-step lead agree to rounding, and without the lead to cdmp's rollout;
its motion runs one dt early (it is cdmp's rollout at t_{k+1}, not t_k, to 2.5e-6 m).
The orientation part is the orientation comparison above (the chart's rotation columns
are learned and rolled out independently of the positions, on the same phase).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from dmp import basis  # noqa: E402
from dmp import quaternion as qt  # noqa: E402
from dmp.orientation import learn_orientation, rollout_orientation  # noqa: E402

DT = 1e-3


# --- demos ------------------------------------------------------------------------------------
def _min_jerk(x):
    return 10 * x**3 - 15 * x**4 + 6 * x**5


def tilt_demo(T=3.0, deg=40.0):
    """The smooth discrete tilt of tests/orientation/test_orientation.py (`_tilt_demo`):
    40 degrees about an axis that turns with t, ending at rest. t (601,), q (601, 4)."""
    t = np.linspace(0.0, T, 601)
    ang = np.deg2rad(deg) * _min_jerk(t / T)
    axis = np.stack([np.cos(t), np.sin(t), 0.5 + 0 * t], 1)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    start = qt.exp(np.array([0.2, -0.1, 0.3]))
    return t, qt.multiply(qt.exp(ang[:, None] * axis), start)


def fixed_axis_demo(T=3.0, deg=60.0, axis=(1.0, -2.0, 0.5)):
    """A rotation about one fixed (world) axis with a bump in its angle: the case where
    the two formulations are the same ODE. t (601,), q (601, 4)."""
    t = np.linspace(0.0, T, 601)
    x = t / T
    ang = np.deg2rad(deg) * (_min_jerk(x) + 0.6 * np.sin(np.pi * x) ** 2 * np.sin(2 * np.pi * x))
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    start = qt.exp(np.array([0.2, -0.1, 0.3]))
    return t, qt.multiply(qt.exp(ang[:, None] * u), start)


def load_quaternion_csv(path):
    """t and the columns qw, qx, qy, qz of a CSV demo (header row), signs made continuous."""
    data = np.genfromtxt(path, delimiter=",", names=True)
    t = np.asarray(data["t"], float)
    q = np.column_stack([data[c] for c in ("qw", "qx", "qy", "qz")]).astype(float)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    for k in range(1, len(q)):
        if q[k] @ q[k - 1] < 0:
            q[k] = -q[k]
    return t, q


POSE_DEMO = ROOT / "examples" / "demos" / "pose_tilt.csv"


def load_pose_demo(path=POSE_DEMO):
    """t (P,), q (P, 4), p (P, 3) of a pose demo (`dmp.orientation_io.load_orientation_demo`:
    validated, quaternions normalised and sign-unwrapped)."""
    from dmp.orientation_io import load_orientation_demo

    t, q, p = load_orientation_demo(path)
    if p is None:
        raise ValueError(f"{path}: expected a pose demo (columns x, y, z), found orientations "
                         "only")
    return t, q, p


def on_grid(t, dt):
    """The demo samples that fall on the rollout grid ``t_k = k dt`` (to 1e-6 of a step):
    their indices into the demo (i,) and their steps k (i,)."""
    x = (np.asarray(t) - t[0]) / dt
    k = np.rint(x).astype(int)
    i = np.flatnonzero(np.abs(x - k) < 1e-6)
    return i, k[i]


def angle_between(a, b):
    """Geodesic distance (rad) between unit quaternions, shape (...)."""
    return qt.angle(qt.multiply(a, qt.conjugate(b)))


# --- movement_primitives ----------------------------------------------------------------------
def peer(prim, dt=DT, int_dt=None):
    """movement_primitives' CartesianDMP with cdmp's gains, canonical rate and basis.

    ``alpha_y = alpha_z``, ``beta_y = beta_z``, ``execution_time = tau``, both forcing
    terms' ``alpha_z = alpha_s`` and ``overlap = exp(-1)`` (so that `imitate`, which builds
    its own basis from these, uses cdmp's widths 1/dc^2), centres and widths then
    overwritten with cdmp's to the bit.
    """
    from movement_primitives.dmp import CartesianDMP

    c = prim.chart
    m = CartesianDMP(execution_time=c.tau, dt=dt, n_weights_per_dim=c.n_basis,
                     int_dt=dt if int_dt is None else int_dt, alpha_y=c.alpha_z,
                     beta_y=c.beta_z)
    cc, hh = basis.gaussian_centres(c.n_basis, c.alpha_s)
    for ft in (m.forcing_term_pos, m.forcing_term_rot):
        ft.alpha_z, ft.overlap = c.alpha_s, math.exp(-1.0)
        ft._init_rbfs(3, c.n_basis, 0.0)
        ft.centers[:], ft.widths[:] = cc, hh
    return m


def peer_learned(t, q, prim, dt=DT, int_dt=None, allow_final_velocity=True, p=None):
    """`peer` after its own `imitate(T, Y)` of the demo (positions p, zero without).

    `allow_final_velocity` True keeps the demo's last velocity, as cdmp's learning does;
    its default, False, sets the last angular velocity (and acceleration) to zero, which
    misfits a demo that ends moving (the tilt demo ends turning at 0.61 rad/s). (Its
    position learning zeroes the last acceleration either way.)
    """
    m = peer(prim, dt, int_dt)
    pos = np.zeros((len(t), 3)) if p is None else np.asarray(p, float)
    m.imitate(t - t[0], np.hstack([pos, q]), allow_final_velocity=allow_final_velocity)
    return m


def peer_with_weights(prim, q0, dt=DT, p0=None):
    """`peer` with cdmp's chart weights (``weights_ = W^T``, rotation and, for a pose,
    position rows), start (p0, q0), goal (the chart's position goal, the centre)."""
    m = peer(prim, dt)
    W = prim.chart.weights.T
    m.forcing_term_rot.weights_[:, :] = W[prim.orientation]
    p_start, p_goal = np.zeros(3), np.zeros(3)
    if prim.n_position:
        m.forcing_term_pos.weights_[:, :] = W[:3]
        p_start, p_goal = np.asarray(p0, float), prim.chart.goal[:3]
    m.configure(start_y=np.r_[p_start, q0], goal_y=np.r_[p_goal, prim.centre])
    return m


def peer_open_loop(m, n_steps):
    """`CartesianDMP.open_loop()` (positions by its default `rk4-cython` step, orientations
    by the Cython `dmp_step_quaternion`) over n_steps of its dt: positions (n_steps + 1, 3)
    and quaternions (n_steps + 1, 4) at t_k = k dt."""
    _, Y = m.open_loop(run_t=n_steps * m.dt_ - 0.5 * m.dt_)
    if len(Y) != n_steps + 1:
        raise RuntimeError(f"movement_primitives returned {len(Y)} samples, expected "
                           f"{n_steps + 1}")
    return Y[:, :3], Y[:, 3:]


def peer_rollout(m, n_steps, dt=DT):
    """Its orientation open loop (`dmp_open_loop_quaternion`, the Cython step when built):
    quaternions at t_k = k dt, shape (n_steps + 1, 4)."""
    from movement_primitives.dmp._cartesian_dmp import (
        CARTESIAN_DMP_STEP_FUNCTIONS,
        DEFAULT_CARTESIAN_DMP_STEP_FUNCTION,
        dmp_open_loop_quaternion,
    )

    step = CARTESIAN_DMP_STEP_FUNCTIONS[DEFAULT_CARTESIAN_DMP_STEP_FUNCTION]
    _, Y = dmp_open_loop_quaternion(
        m.execution_time_, 0.0, dt, m.start_y[3:], m.goal_y[3:], m.alpha_y[3:],
        m.beta_y[3:], m.forcing_term_rot, None, n_steps * dt - 0.5 * dt, m.int_dt, step)
    if len(Y) != n_steps + 1:
        raise RuntimeError(f"movement_primitives returned {len(Y)} samples, expected "
                           f"{n_steps + 1}")
    return Y


# --- cdmp's equations in movement_primitives' scheme ------------------------------------------
def matched_euler(prim, q0, n_steps, dt=DT):
    """cdmp's chart DMP stepped like `dmp_step_quaternion`: semi-implicit Euler, exact
    phase and forcing at the end of each step, start velocity 0 (its open loop's).
    Quaternions at t_k, shape (n_steps + 1, 4)."""
    c = prim.chart
    cc, hh = basis.gaussian_centres(c.n_basis, c.alpha_s)
    az, bz, tau = c.alpha_z, c.beta_z, c.tau
    W = c.weights.T[prim.orientation]
    v, vd = qt.to_chart(q0, prim.centre), np.zeros(3)
    out = [v.copy()]
    for k in range(1, n_steps + 1):
        s = math.exp(-c.alpha_s * k * dt / tau)
        a = -hh * (s - cc) ** 2
        e = np.exp(a - a.max())
        F = W @ (s * e / e.sum())
        vd = vd + dt * (az * (-bz * v - tau * vd) + F) / tau**2
        v = v + dt * vd
        out.append(v.copy())
    return qt.from_chart(np.array(out), prim.centre)


def matched_rk4(prim, n_steps, dt=DT, lead=0.0, yd0=None):
    """cdmp's position equations (the first n_position chart rows) by the classical RK4,
    one step per dt, the forcing from the exact phase sampled at ``t_k + lead + (0, dt/2,
    dt)``: lead 0 is RK4 (cdmp integrates the phase as a state instead), lead dt is
    movement_primitives' `dmp_step_rk4`. Start velocity yd0 (default 0, its open loop's).
    Positions at t_k, shape (n_steps + 1, n_position)."""
    c = prim.chart
    n = prim.n_position
    cc, hh = basis.gaussian_centres(c.n_basis, c.alpha_s)
    W = c.weights.T[:n]
    az, bz, tau, g = c.alpha_z, c.beta_z, c.tau, c.goal[:n]

    # the forcing at every half step t_k + lead + j dt/2, j = 0..2 n_steps, at once
    s = np.exp(-c.alpha_s * (lead + 0.5 * dt * np.arange(2 * n_steps + 1)) / tau)
    a = -hh * (s[:, None] - cc) ** 2
    e = np.exp(a - a.max(axis=1, keepdims=True))
    F = (s[:, None] * e / e.sum(axis=1, keepdims=True)) @ W.T

    def acc(y, v, f):
        return (az * (bz * (g - y) - tau * v) + f) / tau**2

    y = c.y0[:n].copy()
    v = np.zeros(n) if yd0 is None else np.asarray(yd0, float).copy()
    out = [y.copy()]
    for k in range(n_steps):
        f0, f1, f2 = F[2 * k], F[2 * k + 1], F[2 * k + 2]
        k0 = acc(y, v, f0)
        c1 = v + 0.5 * dt * k0
        k1 = acc(y + 0.5 * dt * v, c1, f1)
        c2 = v + 0.5 * dt * k1
        k2 = acc(y + 0.5 * dt * c1, c2, f1)
        c3 = v + dt * k2
        k3 = acc(y + dt * c2, c3, f2)
        y = y + dt * (v + dt / 6 * (k0 + k1 + k2))
        v = v + dt / 6 * (k0 + 2 * k1 + 2 * k2 + k3)
        out.append(y.copy())
    return np.array(out)


def distance(a, b):
    """Euclidean distance between positions, shape (...)."""
    return np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1)


def _rel_max(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


# --- the comparison ---------------------------------------------------------------------------
def compare(t, q, dt=DT, fine=True, **gains) -> dict:
    """Learn (t, q) with both libraries and measure (module docstring). Angles in rad."""
    prim = learn_orientation(t, q, "discrete", **gains)
    T = float(t[-1] - t[0])
    n = int(round(T / dt))
    i, k = on_grid(t, dt)
    cd = rollout_orientation(prim, dt=dt, t_end=n * dt).q
    learned = peer_learned(t, q, prim, dt)
    mp = peer_rollout(learned, n, dt)
    same_mp = peer_rollout(peer_with_weights(prim, q[0], dt), n, dt)
    same_euler = matched_euler(prim, q[0], n, dt)
    c = prim.chart
    ours = c.weights.T
    theirs = learned.forcing_term_rot.weights_
    res = {
        "n_samples": len(t), "n_on_grid": len(i), "duration_s": T, "dt": dt, "n_steps": n,
        "gains": {"alpha_z": c.alpha_z, "beta_z": c.beta_z, "alpha_s": c.alpha_s,
                  "n_basis": c.n_basis, "tau": c.tau},
        "demo_extent_rad": float(angle_between(q, q[-1]).max()),
        "cdmp_reproduction": float(angle_between(cd[k], q[i]).max()),
        "mp_reproduction": float(angle_between(mp[k], q[i]).max()),
        "mutual": float(angle_between(cd, mp).max()),
        "same_weights_same_euler": float(angle_between(same_mp, same_euler).max()),
        "same_weights_mp_vs_cdmp_rk4": float(angle_between(same_mp, cd).max()),
        "cdmp_euler_vs_rk4": float(angle_between(same_euler, cd).max()),
        "weights_relative_difference": float(np.abs(theirs - ours).max() /
                                             np.abs(ours).max()),
    }
    if fine:  # the slower extras: its default imitate, its Euler at a 10x finer step
        mp_default = peer_rollout(peer_learned(t, q, prim, dt, allow_final_velocity=False),
                                  n, dt)
        res["mp_reproduction_default_imitate"] = float(angle_between(mp_default[k],
                                                                     q[i]).max())
        mp10 = peer_rollout(peer_learned(t, q, prim, dt, int_dt=dt / 10), n, dt)
        res["mp_reproduction_int_dt_over_10"] = float(angle_between(mp10[k], q[i]).max())
        res["mutual_int_dt_over_10"] = float(angle_between(cd, mp10).max())
    return res


def compare_pose(t, q, p, dt=DT, fine=True, **gains) -> dict:
    """Learn the pose demo (t, q, p) as one cdmp pose primitive and by CartesianDMP's own
    `imitate` (same gains and basis for both parts) and measure (module docstring).
    Positions in the demo's units (m for `pose_tilt.csv`), angles in rad."""
    prim = learn_orientation(t, q, "discrete", p=p, **gains)
    alone = learn_orientation(t, q, "discrete", **gains)
    T = float(t[-1] - t[0])
    n = int(round(T / dt))
    i, k = on_grid(t, dt)
    cd = rollout_orientation(prim, dt=dt, t_end=n * dt)
    learned = peer_learned(t, q, prim, dt, p=p)
    mp_p, mp_q = peer_open_loop(learned, n)
    same_p, same_q = peer_open_loop(peer_with_weights(prim, q[0], dt, p0=p[0]), n)
    lead = matched_rk4(prim, n, dt, lead=dt)
    rk4 = matched_rk4(prim, n, dt, yd0=prim.chart.yd0[:3])
    rk4_rest = matched_rk4(prim, n, dt)
    same_euler = matched_euler(prim, q[0], n, dt)
    c = prim.chart
    W = c.weights.T
    res = {
        "n_samples": len(t), "n_on_grid": len(i), "duration_s": T, "dt": dt, "n_steps": n,
        "gains": {"alpha_z": c.alpha_z, "beta_z": c.beta_z, "alpha_s": c.alpha_s,
                  "n_basis": c.n_basis, "tau": c.tau},
        "demo_extent_m": float(distance(p, p[-1]).max()),
        "demo_extent_rad": float(angle_between(q, q[-1]).max()),
        # positions
        "cdmp_reproduction_m": float(distance(cd.p[k], p[i]).max()),
        "mp_reproduction_m": float(distance(mp_p[k], p[i]).max()),
        "mutual_m": float(distance(cd.p, mp_p).max()),
        "mp_vs_cdmp_one_step_later_m": float(distance(mp_p[:-1], cd.p[1:]).max()),
        "weights_relative_difference_pos": _rel_max(learned.forcing_term_pos.weights_, W[:3]),
        "same_weights_mp_vs_lead_rk4_m": float(distance(same_p, lead).max()),
        "same_weights_mp_vs_cdmp_m": float(distance(same_p, cd.p).max()),
        "rk4_vs_cdmp_m": float(distance(rk4, cd.p).max()),
        "start_velocity_effect_m": float(distance(rk4, rk4_rest).max()),
        # orientations
        "cdmp_reproduction_rad": float(angle_between(cd.q[k], q[i]).max()),
        "mp_reproduction_rad": float(angle_between(mp_q[k], q[i]).max()),
        "mutual_rad": float(angle_between(cd.q, mp_q).max()),
        "weights_relative_difference_rot": _rel_max(learned.forcing_term_rot.weights_,
                                                    W[prim.orientation]),
        "same_weights_same_euler_rad": float(angle_between(same_q, same_euler).max()),
        "same_weights_mp_vs_cdmp_rk4_rad": float(angle_between(same_q, cd.q).max()),
        "cdmp_euler_vs_rk4_rad": float(angle_between(same_euler, cd.q).max()),
        "rotation_weights_vs_orientation_alone": _rel_max(W[prim.orientation],
                                                          alone.chart.weights.T),
    }
    if fine:  # its default imitate; its whole rollout at a 10x finer step (dt and int_dt)
        dp, dq = peer_open_loop(peer_learned(t, q, prim, dt, p=p, allow_final_velocity=False),
                                n)
        res["mp_reproduction_default_imitate_m"] = float(distance(dp[k], p[i]).max())
        res["mp_reproduction_default_imitate_rad"] = float(angle_between(dq[k], q[i]).max())
        fp, fq = peer_open_loop(peer_learned(t, q, prim, dt / 10, p=p), 10 * n)
        fp, fq = fp[::10], fq[::10]
        res["mp_reproduction_dt_over_10_m"] = float(distance(fp[k], p[i]).max())
        res["mp_reproduction_dt_over_10_rad"] = float(angle_between(fq[k], q[i]).max())
        res["mutual_dt_over_10_m"] = float(distance(cd.p, fp).max())
        res["mutual_dt_over_10_rad"] = float(angle_between(cd.q, fq).max())
    return res


ROWS = (
    ("demo_extent_rad", "largest angle of the demo from its goal"),
    ("cdmp_reproduction", "cdmp (RK4) reproduction: max angle to the demo"),
    ("mp_reproduction", "movement_primitives (Euler) reproduction"),
    ("mp_reproduction_default_imitate", "  the same, imitate(allow_final_velocity=False)"),
    ("mutual", "cdmp vs movement_primitives, each its own weights"),
    ("weights_relative_difference", "their learned weights vs cdmp's, max |dW| / max |W|"),
    ("same_weights_same_euler", "cdmp's weights in both, the same Euler scheme"),
    ("same_weights_mp_vs_cdmp_rk4", "cdmp's weights in both, their Euler vs cdmp RK4"),
    ("cdmp_euler_vs_rk4", "cdmp's equations, matched Euler vs RK4"),
    ("mp_reproduction_int_dt_over_10", "movement_primitives reproduction, int_dt = dt/10"),
    ("mutual_int_dt_over_10", "cdmp vs movement_primitives at int_dt = dt/10"),
)


POSE_ROWS = (
    ("demo_extent_m", "positions: largest distance of the demo from its goal"),
    ("cdmp_reproduction_m", "cdmp (RK4) reproduction: max distance to the demo"),
    ("mp_reproduction_m", "movement_primitives (its RK4) reproduction"),
    ("mp_reproduction_default_imitate_m", "  the same, imitate(allow_final_velocity=False)"),
    ("mp_reproduction_dt_over_10_m", "  the same, its rollout at dt/10"),
    ("mutual_m", "cdmp vs movement_primitives, each its own weights"),
    ("mutual_dt_over_10_m", "  the same, its rollout at dt/10"),
    ("mp_vs_cdmp_one_step_later_m", "movement_primitives at t_k vs cdmp at t_k+1"),
    ("weights_relative_difference_pos", "their learned weights vs cdmp's, max |dW| / max |W|"),
    ("same_weights_mp_vs_lead_rk4_m", "cdmp's weights in both: theirs vs RK4 with its lead"),
    ("same_weights_mp_vs_cdmp_m", "cdmp's weights in both: theirs vs cdmp (the lead)"),
    ("rk4_vs_cdmp_m", "cdmp's equations, RK4 (no lead) vs cdmp's rollout"),
    ("start_velocity_effect_m", "cdmp's first velocity (demo's) vs 0 (their open loop)"),
    ("demo_extent_rad", "orientations: largest angle of the demo from its goal"),
    ("cdmp_reproduction_rad", "cdmp (RK4) reproduction: max angle to the demo"),
    ("mp_reproduction_rad", "movement_primitives (Euler) reproduction"),
    ("mp_reproduction_default_imitate_rad", "  the same, imitate(allow_final_velocity=False)"),
    ("mp_reproduction_dt_over_10_rad", "  the same, its rollout at dt/10"),
    ("mutual_rad", "cdmp vs movement_primitives, each its own weights"),
    ("mutual_dt_over_10_rad", "  the same, its rollout at dt/10"),
    ("weights_relative_difference_rot", "their learned weights vs cdmp's, max |dW| / max |W|"),
    ("same_weights_same_euler_rad", "cdmp's weights in both, the same Euler scheme"),
    ("same_weights_mp_vs_cdmp_rk4_rad", "cdmp's weights in both, their Euler vs cdmp RK4"),
    ("cdmp_euler_vs_rk4_rad", "cdmp's equations, matched Euler vs RK4"),
    ("rotation_weights_vs_orientation_alone", "pose chart's rotation weights vs orientation "
                                              "alone"),
)


def format_result(name, res) -> str:
    g = res["gains"]
    lines = [f"\n{name}: {res['n_samples']} samples over {res['duration_s']:g} s, dt = "
             f"{res['dt']:g}, alpha_z = {g['alpha_z']:g}, beta_z = {g['beta_z']:g}, alpha_s = "
             f"{g['alpha_s']:g}, n_basis = {g['n_basis']}, tau = {g['tau']:g}"]
    pose = "demo_extent_m" in res
    if pose:
        lines[0] += f"; reproduction at the {res['n_on_grid']} samples on the dt grid"
    for key, label in POSE_ROWS if pose else ROWS:
        if key in res:
            line = f"  {label:60s} {res[key]:.3g}"
            if key.endswith("_m") and key != "demo_extent_m":
                line += f"  ({res[key] / res['demo_extent_m']:.2g} of the extent)"
            lines.append(line)
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demo", type=Path, help="a CSV with t, qw, qx, qy, qz (also compared)")
    ap.add_argument("--pose-demo", type=Path, default=POSE_DEMO,
                    help="the pose demo (t, x, y, z, qw, qx, qy, qz; default %(default)s)")
    ap.add_argument("--no-pose", action="store_true", help="skip the pose comparison")
    ap.add_argument("--dt", type=float, default=DT)
    ap.add_argument("--no-fine", action="store_true",
                    help="skip the extras (int_dt = dt/10, default imitate)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    try:
        import movement_primitives
    except ImportError:
        print("movement_primitives is not installed (pip install movement_primitives)")
        return 2
    print(f"movement_primitives {movement_primitives.__version__}")
    demos = {"fixed axis (60 deg about one world axis)": fixed_axis_demo(),
             "tilt (40 deg about a turning axis, tests' _tilt_demo)": tilt_demo()}
    if a.demo:
        demos[str(a.demo)] = load_quaternion_csv(a.demo)
    out = {}
    for name, (t, q) in demos.items():
        out[name] = compare(t, q, a.dt, fine=not a.no_fine)
        print(format_result(name, out[name]))
    if not a.no_pose:
        shown = a.pose_demo.resolve()
        shown = shown.relative_to(ROOT) if shown.is_relative_to(ROOT) else shown
        name = f"pose {shown} (6-D chart primitive against CartesianDMP)"
        out[name] = compare_pose(*load_pose_demo(a.pose_demo), a.dt, fine=not a.no_fine)
        print(format_result(name, out[name]))
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
