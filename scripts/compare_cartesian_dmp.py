"""cdmp's orientation DMP against movement_primitives' CartesianDMP (issue #16).

    python scripts/compare_cartesian_dmp.py                  # tilt demo + fixed-axis case
    python scripts/compare_cartesian_dmp.py --demo examples/demos/pose_tilt.csv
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


def peer_learned(t, q, prim, dt=DT, int_dt=None, allow_final_velocity=True):
    """`peer` after its own `imitate(T, Y)` of the demo (positions zero).

    `allow_final_velocity` True keeps the demo's last velocity, as cdmp's learning does;
    its default, False, sets the last angular velocity (and acceleration) to zero, which
    misfits a demo that ends moving (the tilt demo ends turning at 0.61 rad/s).
    """
    m = peer(prim, dt, int_dt)
    m.imitate(t - t[0], np.hstack([np.zeros((len(t), 3)), q]),
              allow_final_velocity=allow_final_velocity)
    return m


def peer_with_weights(prim, q0, dt=DT):
    """`peer` with cdmp's chart weights (``weights_ = W^T``), start q0, goal the centre."""
    m = peer(prim, dt)
    m.forcing_term_rot.weights_[:, :] = prim.chart.weights.T
    m.configure(start_y=np.r_[np.zeros(3), q0], goal_y=np.r_[np.zeros(3), prim.centre])
    return m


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
    v, vd = qt.to_chart(q0, prim.centre), np.zeros(3)
    out = [v.copy()]
    for k in range(1, n_steps + 1):
        s = math.exp(-c.alpha_s * k * dt / tau)
        a = -hh * (s - cc) ** 2
        e = np.exp(a - a.max())
        F = c.weights.T @ (s * e / e.sum())
        vd = vd + dt * (az * (-bz * v - tau * vd) + F) / tau**2
        v = v + dt * vd
        out.append(v.copy())
    return qt.from_chart(np.array(out), prim.centre)


# --- the comparison ---------------------------------------------------------------------------
def compare(t, q, dt=DT, fine=True, **gains) -> dict:
    """Learn (t, q) with both libraries and measure (module docstring). Angles in rad."""
    prim = learn_orientation(t, q, "discrete", **gains)
    T = float(t[-1] - t[0])
    n = int(round(T / dt))
    k = np.rint((t - t[0]) / dt).astype(int)
    cd = rollout_orientation(prim, dt=dt, t_end=n * dt).q
    learned = peer_learned(t, q, prim, dt)
    mp = peer_rollout(learned, n, dt)
    same_mp = peer_rollout(peer_with_weights(prim, q[0], dt), n, dt)
    same_euler = matched_euler(prim, q[0], n, dt)
    c = prim.chart
    ours = c.weights.T
    theirs = learned.forcing_term_rot.weights_
    res = {
        "n_samples": len(t), "duration_s": T, "dt": dt, "n_steps": n,
        "gains": {"alpha_z": c.alpha_z, "beta_z": c.beta_z, "alpha_s": c.alpha_s,
                  "n_basis": c.n_basis, "tau": c.tau},
        "demo_extent_rad": float(angle_between(q, q[-1]).max()),
        "cdmp_reproduction": float(angle_between(cd[k], q).max()),
        "mp_reproduction": float(angle_between(mp[k], q).max()),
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
        res["mp_reproduction_default_imitate"] = float(angle_between(mp_default[k], q).max())
        mp10 = peer_rollout(peer_learned(t, q, prim, dt, int_dt=dt / 10), n, dt)
        res["mp_reproduction_int_dt_over_10"] = float(angle_between(mp10[k], q).max())
        res["mutual_int_dt_over_10"] = float(angle_between(cd, mp10).max())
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


def format_result(name, res) -> str:
    g = res["gains"]
    lines = [f"\n{name}: {res['n_samples']} samples over {res['duration_s']:g} s, dt = "
             f"{res['dt']:g}, alpha_z = {g['alpha_z']:g}, beta_z = {g['beta_z']:g}, alpha_s = "
             f"{g['alpha_s']:g}, n_basis = {g['n_basis']}, tau = {g['tau']:g}"]
    for key, label in ROWS:
        if key in res:
            lines.append(f"  {label:60s} {res[key]:.3g}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demo", type=Path, help="a CSV with t, qw, qx, qy, qz (also compared)")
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
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
