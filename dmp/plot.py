"""Plots of rolled-out movements: starts as circles, goals as diamonds."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DISCRETE = "tab:blue"
RHYTHMIC = "tab:orange"


def dim_names(traj):
    from dmp.io import dim_names as names

    return names(traj)


def plot_trajectory(ax, traj, *, color=DISCRETE, label=None, goal=None, demo=None):
    """Draw a 2-D path (or y against t for 1-D) with start and goal markers."""
    y = traj.y
    if demo is not None:
        ax.plot(*(demo.T if y.shape[1] >= 2 else (None,)), color="0.6", ls="--", lw=1.5,
                label="demo")
    if y.shape[1] >= 2:
        ax.plot(y[:, 0], y[:, 1], color=color, lw=2, label=label)
        ax.plot(*y[0, :2], "o", color=color, mec="k", ms=8)
        g = y[-1, :2] if goal is None else np.asarray(goal)[:2]
        ax.plot(*g, "D", color=color, mec="k", ms=8)
        ax.set_aspect("equal", adjustable="datalim")
        dims = dim_names(traj)
        ax.set_xlabel(dims[0])
        ax.set_ylabel(dims[1])
    else:
        ax.plot(traj.t, y[:, 0], color=color, lw=2, label=label)
        ax.plot(traj.t[0], y[0, 0], "o", color=color, mec="k", ms=8)
        ax.plot(traj.t[-1], y[-1, 0], "D", color=color, mec="k", ms=8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("y")
    return ax


def save_plot(traj, path, *, title="", color=DISCRETE):
    """Write a PNG of a trajectory: path on the left, positions over time on the right."""
    from dmp.io import atomic_path

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.5))
    plot_trajectory(a, traj, color=color)
    dims = dim_names(traj)
    a.set_title((title or "movement") + (f" (projection on {dims[0]}, {dims[1]})"
                                         if len(dims) > 2 else ""))
    for i in range(traj.y.shape[1]):
        b.plot(traj.t, traj.y[:, i], lw=1.5, label=dims[i])
    b.set_xlabel("t [s]")
    b.set_title("positions")
    b.legend(loc="best")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
