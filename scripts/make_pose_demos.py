"""Write the shipped orientation and pose demonstrations into examples/demos/.

pose_tilt.csv (t, x, y, z, qw, qx, qy, qz): a tool reaches about 0.5 m through space in 3 s
along a gently arched path while its orientation tilts by 40 degrees about an axis that
turns through 90 degrees on the way. Position and tilt follow one minimum-jerk profile, so
both start and end at rest (zero velocity and acceleration), the goal pose reached at
t = 3 s. 451 samples. The quaternions of one stretch of samples are written with the
opposite sign (the same rotations), as a tracker that does not unwrap would write them:
the loader must make the sequence continuous again.

wrist_rhythm.csv (t, qw, qx, qy, qz): a wrist oscillating about a fixed mean orientation,
25 degrees about one axis and 8 degrees at twice the frequency about another (a narrow
figure eight), period 2 s, exactly 3 periods, sampled closed (the last sample repeats the
first). 601 samples.

wrist_period.csv: the first period of wrist_rhythm.csv (201 samples, closed), as
`cdmp learn` and specs take a rhythmic demo.

pose_polish.csv (t, x, y, z, qw, qx, qy, qz): polishing at the reach's goal pose: the
tool circles 4 cm around the goal position in the horizontal plane while the pad rocks
by 5 degrees about two tool axes in quadrature (so its mean orientation is the goal's),
period 2 s, one period sampled closed, 201 samples.

Quaternions are scalar first, [qw, qx, qy, qz], composed by the Hamilton product. No
randomness: the files are the same on every run.

    python scripts/make_pose_demos.py [OUTDIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

REACH_DURATION = 3.0
REACH_SAMPLES = 451
REACH_START = np.array([0.45, -0.20, 0.30])
REACH_GOAL = np.array([0.60, 0.26, 0.42])  # 0.50 m away (0.4985)
REACH_ARCH = 0.06  # height of the arch above the straight line, m
TILT_DEG = 40.0
AXIS_TURN_DEG = 90.0
FLIPPED = slice(180, 300)  # samples written as -q

RHYTHM_PERIOD = 2.0
RHYTHM_PERIODS = 3
RHYTHM_SAMPLES = 601
RHYTHM_AMPLITUDE_DEG = (25.0, 8.0)

POLISH_PERIOD = 2.0
POLISH_SAMPLES = 201
POLISH_RADIUS = 0.04
POLISH_ROCK_DEG = 5.0


def quat_mul(a, b):
    """Hamilton product of quaternions a, b of shape (..., 4), scalar first."""
    aw, av = a[..., :1], a[..., 1:]
    bw, bv = b[..., :1], b[..., 1:]
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    v = aw * bv + bw * av + np.cross(av, bv)
    return np.concatenate([w, v], axis=-1)


def quat_exp(r):
    """Unit quaternions, shape (..., 4), of rotation vectors r of shape (..., 3) (radians)."""
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    # sin(a/2)/a tends to 1/2; the guard only matters at exactly zero rotation
    k = np.where(angle > 1e-12, np.sin(angle / 2) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate([np.cos(angle / 2), k * r], axis=-1)


def axis_angle(axis, deg):
    axis = np.asarray(axis, float)
    return quat_exp(np.radians(deg) * axis / np.linalg.norm(axis))


def minimum_jerk(u):
    """The minimum-jerk profile 10u^3 - 15u^4 + 6u^5 on u in [0, 1]: 0 -> 1 at rest."""
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def pose_tilt():
    """The tilting reach.

    Returns
    -------
    t : ndarray, shape (P,)
    p : ndarray, shape (P, 3)
        Tool position, m.
    q : ndarray, shape (P, 4)
        Tool orientation, continuous in sign (before any flip is written).
    """
    t = np.linspace(0.0, REACH_DURATION, REACH_SAMPLES)
    s = minimum_jerk(t / REACH_DURATION)[:, None]
    # sin(pi s) has zero slope where s does, so the arch keeps the ends at rest
    up = np.array([0.0, 0.0, 1.0])
    p = REACH_START + s * (REACH_GOAL - REACH_START) + REACH_ARCH * np.sin(np.pi * s) * up
    # tool pointing down (150 degrees about x), turned 30 degrees about the vertical
    q0 = quat_mul(axis_angle([0, 0, 1], 30.0), axis_angle([1, 0, 0], 150.0))
    phi = np.radians(AXIS_TURN_DEG) * s
    axis = np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
    q = quat_mul(q0, quat_exp(np.radians(TILT_DEG) * s * axis))  # tilt in the tool's frame
    return t, p, q


def wrist_rhythm():
    """The rhythmic wrist rotation: t of shape (P,), q of shape (P, 4)."""
    t = np.linspace(0.0, RHYTHM_PERIOD * RHYTHM_PERIODS, RHYTHM_SAMPLES)
    w = 2 * np.pi / RHYTHM_PERIOD
    a1, a2 = np.radians(RHYTHM_AMPLITUDE_DEG)
    r = np.column_stack([a1 * np.sin(w * t), a2 * np.sin(2 * w * t), np.zeros_like(t)])
    mean = quat_mul(axis_angle([0, 1, 0], 20.0), axis_angle([0, 0, 1], -35.0))
    q = quat_mul(mean, quat_exp(r))
    q[-1] = q[0]  # exactly closed
    return t, q


def pose_polish():
    """The rhythmic polishing pose at the reach's goal: t (P,), p (P, 3), q (P, 4)."""
    t = np.linspace(0.0, POLISH_PERIOD, POLISH_SAMPLES)
    w = 2 * np.pi / POLISH_PERIOD
    circle = np.column_stack([np.cos(w * t), np.sin(w * t), np.zeros_like(t)])
    p = REACH_GOAL + POLISH_RADIUS * circle
    a = np.radians(POLISH_ROCK_DEG)
    goal = pose_tilt()[2][-1]
    rock = np.column_stack([a * np.sin(w * t), a * np.cos(w * t), np.zeros_like(t)])
    q = quat_mul(goal, quat_exp(rock))  # rocking about the tool's own axes
    p[-1], q[-1] = p[0], q[0]  # exactly closed
    return t, p, q


def write_csv(path, columns):
    header = ",".join(columns)
    data = np.column_stack(list(columns.values()))
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.12g")


def main(outdir="examples/demos"):
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    t, p, q = pose_tilt()
    q = q.copy()
    q[FLIPPED] *= -1
    write_csv(out / "pose_tilt.csv", {"t": t, "x": p[:, 0], "y": p[:, 1], "z": p[:, 2],
                                      **{c: q[:, j] for j, c in enumerate(("qw", "qx", "qy",
                                                                           "qz"))}})
    t, q = wrist_rhythm()
    write_csv(out / "wrist_rhythm.csv", {"t": t, **{c: q[:, j] for j, c in
                                                    enumerate(("qw", "qx", "qy", "qz"))}})
    one = RHYTHM_SAMPLES // RHYTHM_PERIODS + 1
    write_csv(out / "wrist_period.csv", {"t": t[:one], **{c: q[:one, j] for j, c in
                                                        enumerate(("qw", "qx", "qy", "qz"))}})
    t, p, q = pose_polish()
    write_csv(out / "pose_polish.csv", {"t": t, "x": p[:, 0], "y": p[:, 1], "z": p[:, 2],
                                        **{c: q[:, j] for j, c in enumerate(("qw", "qx", "qy",
                                                                             "qz"))}})
    print(f"wrote pose_tilt.csv, wrist_rhythm.csv, wrist_period.csv and pose_polish.csv to "
          f"{out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
