"""Online execution of a certified plan: pushed at t = 0.3 s, its goal moved half way.

    python examples/online_push.py [out.png]        # default out/online_push.png

The letter A (examples/reach_A.yaml) is rolled out three ways:

1. nominal: `dmp.rollout(plan, dt, t_end)`;
2. pushed: `dmp.rollout(..., push=(0.3, dy, 0))`, dy 1 % of the letter's extent;
3. online: a `dmp.Runner` stepped one RK4 step at a time, given the same push as a measured
   state (`set_state`) at t = 0.3 s, and at half time moved (`set_goal`) so the letter ends
   10 % of its extent higher.

It prints how far each run is from the plan it follows and writes a figure: the paths, and
the deviations over time on a log scale (each decays at the transformation system's rate;
docs/online.md says what the certificate promises about it).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import dmp  # noqa: E402
from certificates.spec import load_dmp_spec  # noqa: E402

T_PUSH = 0.3


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) > 1:
        print("usage: python examples/online_push.py [out.png]", file=sys.stderr)
        return 2
    out = Path(argv[0]) if argv else ROOT / "out" / "online_push.png"
    spec = load_dmp_spec(ROOT / "examples" / "reach_A.yaml")
    plan, dt, t_end = spec.plan, spec.dt, spec.t_end
    steps = round(t_end / dt)

    nominal = dmp.rollout(plan, dt, t_end)
    extent = float(np.ptp(nominal.y, axis=0).max())
    dy = np.array([0.01 * extent, -0.005 * extent])  # about 1 % of the letter, sideways
    pushed = dmp.rollout(plan, dt, t_end, push=(T_PUSH, dy, np.zeros(2)))

    runner = dmp.Runner(plan, dt)
    shift = np.array([0.0, 0.1 * extent])  # the letter ends 10 % higher
    k_push, k_goal = round(T_PUSH / dt), steps // 2
    online = [runner.y]
    for k in range(1, steps + 1):
        y, yd = runner.step()
        if k == k_push:  # the measured state, bumped
            runner.set_state(y + dy, yd)
            y = runner.y
        if k == k_goal:
            runner.set_goal(runner.goal + shift)
        online.append(y)
    online = np.array(online)

    t = nominal.t
    push_dev = np.linalg.norm(pushed.y - nominal.y, axis=1)
    moved = nominal.y + np.where(np.arange(t.size)[:, None] >= k_goal, shift, 0.0)
    online_dev = np.linalg.norm(online - moved, axis=1)
    after = round(0.1 / dt)
    print(f"cdmp: the letter A, extent {extent:.3g}; certified: {runner.certificate.certified}")
    print(f"push of {np.linalg.norm(dy):.3g} at t = {T_PUSH} s: {push_dev[k_push + after]:.2e} "
          f"from the plan 0.1 s later, {push_dev[-1]:.1e} at the end")
    print(f"online run (pushed alike, goal moved by {np.linalg.norm(shift):.3g} at t = "
          f"{k_goal * dt:g} s): {online_dev[k_goal + after]:.2e} from the moved plan 0.1 s "
          f"later, {online_dev[-1]:.1e} at the end; Runner vs rollout before the move: "
          f"{np.abs(online[:k_goal] - pushed.y[:k_goal]).max():.1e}")

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax.plot(*nominal.y.T, color="0.6", lw=3, label="nominal")
    ax.plot(*pushed.y.T, color="C0", lw=1.2, label=f"pushed at {T_PUSH} s")
    ax.plot(*online.T, color="C3", lw=1.2, ls="--", label="Runner: pushed, goal moved")
    ax.plot(*moved[-1], "x", color="C3", ms=9, label="moved goal")
    ax.plot(*pushed.y[k_push], "o", color="C0", ms=4)
    ax.set_aspect("equal")
    ax.set_title("paths")
    ax.legend(fontsize=8, loc="best")
    floor = 1e-16 * extent
    bx.semilogy(t, np.maximum(push_dev, floor), color="C0", label="pushed - nominal")
    bx.semilogy(t, np.maximum(online_dev, floor), color="C3", ls="--",
                label="Runner - (nominal, moved after the goal change)")
    bx.axvline(T_PUSH, color="0.7", lw=0.8)
    bx.axvline(k_goal * dt, color="0.7", lw=0.8)
    bx.set_xlabel("t [s]")
    bx.set_ylabel("|deviation|")
    bx.set_ylim(floor, 2 * extent)
    bx.set_title("deviation from the plan followed")
    bx.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
