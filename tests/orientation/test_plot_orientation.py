"""dmp.plot_orientation: the PNG is written (atomically), the certified ball is drawn when
given, and the frame trail's segments are the rotated body axes.

Trajectories are built by hand (a turn about a turning axis, on an arched path) so the
tests need no learning or certification and stay fast.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from dmp import quaternion as qt  # noqa: E402
from dmp.orientation import OrientationTrajectory  # noqa: E402
from dmp.plot_orientation import (  # noqa: E402
    frame_samples,
    plot_axis_angle,
    plot_frame_trail,
    save_orientation_plot,
)

PNG = b"\x89PNG\r\n\x1a\n"


def _traj(pose: bool, T: int = 150) -> OrientationTrajectory:
    t = np.linspace(0.0, 2.0, T)
    s = 1.0 - (10 * (t / 2) ** 3 - 15 * (t / 2) ** 4 + 6 * (t / 2) ** 5)  # 1 -> 0, at rest
    axis = np.stack([np.cos(1.5 * t), np.sin(1.5 * t), 0.5 + 0 * t], axis=1)
    v = 0.6 * s[:, None] * axis / np.linalg.norm(axis, axis=1, keepdims=True)
    centre = qt.exp(np.array([0.1, -0.2, 0.3]))
    q = qt.from_chart(v, centre)
    p = pd = None
    if pose:
        u = 1.0 - s
        p = np.stack([0.4 + 0.1 * u, -0.2 + 0.5 * u, 0.3 + 0.15 * np.sin(np.pi * u)], axis=1)
        pd = np.gradient(p, t, axis=0)
    return OrientationTrajectory(t, q, np.zeros((T, 3)), v, centre, p, pd)


@pytest.mark.parametrize("pose", [True, False], ids=["pose", "orientation"])
def test_png_is_written(tmp_path, pose):
    out = tmp_path / "plots" / "movement.png"  # parent created on the way
    save_orientation_plot(_traj(pose), out, title="test", radius=0.7)
    data = out.read_bytes()
    assert data.startswith(PNG)
    assert len(data) > 20_000  # three panels of drawing, not an empty canvas
    assert [f.name for f in out.parent.iterdir()] == ["movement.png"]  # no temp file left


def test_certified_ball_is_drawn_only_when_given():
    traj = _traj(pose=False)
    fig, (a, b) = plt.subplots(1, 2)
    try:
        plot_axis_angle(a, traj, radius=0.7)
        plot_axis_angle(b, traj)
        lines = {ln.get_label(): ln for ln in a.get_lines()}
        ball = [ln for label, ln in lines.items() if label.startswith("certified ball")]
        assert len(ball) == 1
        assert np.allclose(ball[0].get_ydata(), 0.7) and ball[0].get_linestyle() == "--"
        assert not any(ln.get_label().startswith("certified ball") for ln in b.get_lines())
        # the components and the angle, which is the geodesic distance ||v||
        for i, name in enumerate(("rx", "ry", "rz")):
            assert np.array_equal(lines[name].get_ydata(), traj.v[:, i])
        angle = lines["angle to centre"]
        assert np.allclose(angle.get_ydata(), np.linalg.norm(traj.v, axis=1))
        assert angle.get_linewidth() > lines["rx"].get_linewidth()
    finally:
        plt.close(fig)


@pytest.mark.parametrize("pose", [True, False], ids=["pose", "orientation"])
def test_frame_trail_segments_are_the_rotated_axes(pose):
    traj = _traj(pose)
    fig = plt.figure()
    try:
        ax = fig.add_subplot(projection="3d")
        plot_frame_trail(ax, traj, n_frames=5, length=0.1)
        segs = {ln.get_gid(): np.array(ln.get_data_3d()).T for ln in ax.get_lines()
                if ln.get_gid()}
        idx = frame_samples(traj, 5)
        assert len(idx) == 5 and idx[0] == 0 and idx[-1] == len(traj.t) - 1
        assert len(segs) == 3 * len(idx)
        R = qt.to_matrix(traj.q)
        for k in idx:
            origin = traj.p[k] if pose else np.array([traj.t[k], 0.0, 0.0])
            for i, name in enumerate("xyz"):
                seg = segs[f"frame {k} {name}"]  # (2, 3): from the origin to its tip
                assert np.allclose(seg[0], origin)
                assert np.allclose(seg[1] - seg[0], 0.1 * R[k][:, i])
        if not pose:
            assert "along x" in ax.get_xlabel()  # the origins' placement is said
    finally:
        plt.close(fig)


def test_automatic_length_follows_the_drawing():
    traj = _traj(pose=True)
    still = OrientationTrajectory(traj.t, traj.q, traj.omega, traj.v, traj.centre,
                                  np.ones_like(traj.p), np.zeros_like(traj.p))
    for tr in (traj, still):  # a pose that does not move still gets visible axes
        fig = plt.figure()
        try:
            ax = fig.add_subplot(projection="3d")
            plot_frame_trail(ax, tr)
            seg = next(np.array(ln.get_data_3d()).T for ln in ax.get_lines()
                       if ln.get_gid() == "frame 0 x")
            length = np.linalg.norm(seg[1] - seg[0])
            extent = np.ptp(tr.p, axis=0).max()
            assert length > 0 and (extent == 0 or length <= 0.2 * extent + 1e-12)
        finally:
            plt.close(fig)


def test_failed_writes_leave_no_file(tmp_path, monkeypatch):
    traj = _traj(pose=False, T=40)
    figures = plt.get_fignums()

    def fake_savefig(self, fname, **kw):  # what matters is the file's fate, not pixels
        with open(fname, "wb") as fh:
            fh.write(PNG)

    monkeypatch.setattr(Figure, "savefig", fake_savefig)
    # unwritable: the parent "directory" is a file
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    with pytest.raises(OSError):
        save_orientation_plot(traj, blocker / "out.png")
    # the final rename fails: the target is a directory; the temp file must go too
    (tmp_path / "dir.png").mkdir()
    with pytest.raises(OSError):
        save_orientation_plot(traj, tmp_path / "dir.png")
    # savefig fails half way: an existing plot is kept as it was
    old = tmp_path / "old.png"
    old.write_bytes(b"previous")

    def broken(self, fname, **kw):
        fake_savefig(self, fname)
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        save_orientation_plot(traj, old)
    assert old.read_bytes() == b"previous"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["blocker", "dir.png", "old.png"]
    assert list((tmp_path / "dir.png").iterdir()) == []
    assert plt.get_fignums() == figures  # figures closed on failure as well
