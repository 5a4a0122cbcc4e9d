"""Plots of orientation and pose movements, drawn as they are read.

An orientation movement is read in two ways: as numbers, the chart vector
``v = Log(R R_c^T)`` and its norm, the angle to the centre that the certificate bounds
(`plot_axis_angle`); and as a picture, the body frame turning along the movement
(`plot_frame_trail`). `save_orientation_plot` puts both, and a pose's positions, in one
PNG. Quaternions are scalar first ``(w, x, y, z)``, as in `dmp.quaternion`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dmp import quaternion as qt  # noqa: E402

#: Body axes x, y, z in the usual RGB order, so a reader needs no legend to tell them.
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
AXIS_NAMES = ("x", "y", "z")


def plot_axis_angle(ax, traj, radius=None):
    """Draw the chart vector and the angle to the centre over time.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    traj : dmp.orientation.OrientationTrajectory
        Uses ``traj.t`` (T,) and ``traj.v`` (T, 3), the rotation vector
        ``Log(R R_c^T)`` in radians.
    radius : float, optional
        The certified geodesic ball radius in rad, drawn as a dashed horizontal line:
        the angle must stay below it.

    Returns
    -------
    matplotlib.axes.Axes
        `ax`, with a secondary y axis in degrees on the right.
    """
    t, v = np.asarray(traj.t, float), np.asarray(traj.v, float)
    for i, name in enumerate(AXIS_NAMES):
        ax.plot(t, v[:, i], color=AXIS_COLORS[i], lw=1.2, label=f"r{name}")
    # ||v|| is the geodesic distance to R_c (no factor 2, docs/orientation.md): the
    # quantity the certificate's ball is stated in, hence the bold line
    ax.plot(t, np.linalg.norm(v, axis=1), color="k", lw=2.5, label="angle to centre")
    if radius is not None:
        ax.axhline(float(radius), color="k", ls="--", lw=1.2,
                   label=f"certified ball ({float(radius):.3g} rad)")
    ax.axhline(0.0, color="0.8", lw=0.8, zorder=0)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("rotation vector to centre [rad]")
    # degrees are what people quote for a tilt; a secondary axis costs nothing
    sec = ax.secondary_yaxis("right", functions=(np.degrees, np.radians))
    sec.set_ylabel("[deg]", rotation=0, labelpad=12)
    return ax


def frame_samples(traj, n_frames=12):
    """Indices of `n_frames` evenly spaced samples (first and last included), shape (n,)."""
    T = len(traj.t)
    return np.unique(np.linspace(0, T - 1, max(1, min(int(n_frames), T))).round().astype(int))


def plot_frame_trail(ax3d, traj, n_frames=12, length=None):
    """Draw the body frame of R(t) at evenly spaced samples as a 3-D trail.

    Each frame is three segments from its origin ``o``: ``o -> o + length R[:, i]`` for
    the body axes x (red), y (green), z (blue). Every segment gets the gid
    ``"frame {k} {axis}"`` (k the sample index) so that it can be found again.

    Parameters
    ----------
    ax3d : mpl_toolkits.mplot3d.axes3d.Axes3D
    traj : dmp.orientation.OrientationTrajectory
        Uses ``traj.t`` (T,), ``traj.q`` (T, 4) and, for a pose, ``traj.p`` (T, 3): the
        frames then sit on the drawn position path. For an orientation only, the
        origins are placed along the world x axis at x = t (seconds), as the x label says.
    n_frames : int
        How many frames to draw (fewer if the trajectory has fewer samples).
    length : float, optional
        Length of the drawn axes. By default 0.2 of the path's extent, and no more
        than the mean spacing between frames (so neighbours overlap little).

    Returns
    -------
    matplotlib.axes.Axes
        `ax3d`, with equal scales on x, y and z so right angles look right, seen from
        the usual view that looks at no drawn axis end on (`_side_view`).
    """
    idx = frame_samples(traj, n_frames)
    R = qt.to_matrix(np.asarray(traj.q, float)[idx])  # (n, 3, 3); R[:, :, i] is body axis i
    pose = traj.p is not None
    if pose:
        path = np.asarray(traj.p, float)
        origins = path[idx]
    else:
        # no position to hang the frames on: spread them along x by time
        t = np.asarray(traj.t, float)
        origins = np.zeros((len(idx), 3))
        origins[:, 0] = t[idx]
        path = origins
    if length is None:
        length = _auto_length(path, origins)

    # draw in call order: by mean depth the path line would cover the frames along it
    ax3d.computed_zorder = False
    if pose:
        ax3d.plot(*path.T, color="0.4", lw=1.5, label="position path")
        ax3d.plot(*path[0], "o", color="0.4", mec="k", ms=7)
        ax3d.plot(*path[-1], "D", color="0.4", mec="k", ms=7)
    else:
        ax3d.plot(*origins.T, color="0.75", lw=1, ls=":")
    for j, k in enumerate(idx):
        for i, name in enumerate(AXIS_NAMES):
            seg = np.stack([origins[j], origins[j] + length * R[j, :, i]])  # (2, 3)
            (line,) = ax3d.plot(*seg.T, color=AXIS_COLORS[i], lw=2,
                                label=f"body {name}" if j == 0 else None)
            line.set_gid(f"frame {int(k)} {name}")

    _equal_aspect(ax3d, np.concatenate([path, origins - length, origins + length]))
    ax3d.view_init(*_side_view(R))
    if pose:
        ax3d.set_xlabel("x")
        ax3d.set_ylabel("y")
        ax3d.set_zlabel("z")
    else:
        # the origins carry no position: only x (time) has a scale worth reading
        ax3d.set_xlabel("t [s] (frames placed along x)", labelpad=22)
        ax3d.set_yticks([])
        ax3d.set_zticks([])
    return ax3d


def _auto_length(path, origins):
    """Axis length from the drawing's scale: path (T, 3), origins (n, 3)."""
    extent = float(np.ptp(path, axis=0).max()) if len(path) else 0.0
    gaps = np.linalg.norm(np.diff(origins, axis=0), axis=1)
    spacing = float(gaps.mean()) if gaps.size else 0.0
    candidates = [c for c in (0.2 * extent, spacing) if c > 0]
    # a pose that does not move has no scale of its own: unit axes
    return min(candidates) if candidates else 1.0


def _side_view(R):
    """(elev, azim) in degrees from a few usual views, the one that looks at no drawn
    axis end on: an axis along the line of sight shrinks to a dot (the default view
    looks straight down the shipped pose demo's body y). R: (n, 3, 3)."""
    best, worst = (30.0, -60.0), np.inf
    for elev in (30.0, 15.0, 45.0):
        for azim in (-60.0, -30.0, -120.0, 30.0, -90.0, 0.0):
            e, a = np.radians(elev), np.radians(azim)
            eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
            # equal aspect: one data unit is as long on every axis, so the line of sight
            # in data coordinates is `eye`; |cos| of the worst axis, 1 = end on
            end_on = float(np.abs(np.einsum("nji,j->ni", R, eye)).max())
            if end_on < worst - 0.05:  # earlier (more usual) views win near ties
                best, worst = (elev, azim), end_on
    return best


def _equal_aspect(ax3d, points):
    """Limits and box aspect from points (N, 3) so one unit is as long on every axis."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 1e-3 * max(float((hi - lo).max()), 1e-12))
    mid = 0.5 * (lo + hi)
    ax3d.set_xlim(mid[0] - span[0] / 2, mid[0] + span[0] / 2)
    ax3d.set_ylim(mid[1] - span[1] / 2, mid[1] + span[1] / 2)
    ax3d.set_zlim(mid[2] - span[2] / 2, mid[2] + span[2] / 2)
    ax3d.set_box_aspect(span, zoom=1.15)  # 3-D axes leave a wide margin by default


def orientation_figure(traj, *, title="", radius=None):
    """A matplotlib Figure of an orientation or pose movement (the caller closes it).

    Panels, left to right: the axis-angle panel (`plot_axis_angle`), the frame trail
    (`plot_frame_trail`, 3-D) and, for a pose, x, y, z over time.

    Parameters
    ----------
    traj : dmp.orientation.OrientationTrajectory
        t (T,), q (T, 4), v (T, 3); p (T, 3) or None.
    title : str
        Figure title (default: "orientation" or "pose").
    radius : float, optional
        Certified geodesic ball radius in rad, drawn on the axis-angle panel.
    """
    pose = traj.p is not None
    n = 3 if pose else 2
    fig = plt.figure(figsize=(5.2 * n, 4.6))
    try:
        a = fig.add_subplot(1, n, 1)
        plot_axis_angle(a, traj, radius=radius)
        a.set_title("rotation vector to centre")
        # below the panel: the angle line reaches the top near the start, where "best"
        # would still cover some of it
        a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, fontsize=8,
                 frameon=False)
        b = fig.add_subplot(1, n, 2, projection="3d")
        plot_frame_trail(b, traj)
        # the key in the title: a legend inside a 3-D panel covers the box or its ticks
        b.set_title("body frames: x red, y green, z blue" + (", on the path" if pose else ""))
        if pose:
            c = fig.add_subplot(1, n, 3)
            p = np.asarray(traj.p, float)
            for i, name in enumerate(AXIS_NAMES):
                c.plot(traj.t, p[:, i], color=AXIS_COLORS[i], lw=1.5, label=name)
            c.set_xlabel("t [s]")
            c.set_ylabel("position")
            c.set_title("positions")
            c.legend(loc="best", fontsize=8)
        fig.suptitle(title or ("pose" if pose else "orientation"))
        # fixed margins, room for the legends below: tight_layout would draw the figure
        # once more only to find them (half the time of a save)
        fig.subplots_adjust(left=0.36 / n, right=1 - 0.1 / n, bottom=0.24, top=0.86,
                            wspace=0.4)
    except BaseException:
        plt.close(fig)
        raise
    return fig


def save_orientation_plot(traj, path, *, title="", radius=None):
    """Write `orientation_figure` as a PNG, atomically (`dmp.io.atomic_path`): on any
    failure no file, nor temporary file, is left behind, and an existing file at `path`
    is kept."""
    from dmp.io import atomic_path

    fig = orientation_figure(traj, title=title, radius=radius)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, format="png")
    finally:
        plt.close(fig)  # also on failure: a long report run must not pile up figures
