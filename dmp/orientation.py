"""Orientation primitives on SO(3): a DMP on the rotation vector to the goal (issue #16).

Formulation (Koutras and Doulgeri, "A correct formulation for the orientation dynamic
movement primitives", the paper's koutras2020correct): the orientation R(t) is written as

    R(t) = Exp(v(t)) R_c,      v = Log(R R_c^T)  (the world-frame rotation vector to R_c)

with R_c the centre (the goal of a discrete movement, the mean orientation of a rhythmic
one), and the DMP is the positional one on v in R^3, goal 0 (discrete) or the demo's mean
chart point (rhythmic). Ude et al. (2014) write the transformation system on the
quaternion error and the angular velocity instead; that system is not linear in any
coordinates, and its stability argument needs the error below pi at all times without a
proof that it stays there. Here the dynamics of (v, z, phase) are exactly a positional
DMP's: linear in (v, z), so every positional certificate (contraction, rate, metric,
push and phase envelopes) holds for v verbatim, and the movement on SO(3) follows:

- Exp maps the open ball ||v|| < pi diffeomorphically onto SO(3) minus the rotations by
  pi from R_c (its cut locus), and ||v|| is the geodesic distance (angle) of R from R_c;
- on that ball Exp is 1-Lipschitz, ``angle(Exp(v1) Exp(v2)^T) <= ||v1 - v2||`` (SO(3) with
  its bi-invariant metric has nonnegative curvature and no conjugate point before 2 pi;
  `tests/orientation` checks it on samples), so two orientation motions approach each
  other at least as fast as their chart coordinates do.

A certificate states a geodesic ball ``B(R_c, rho)``, rho < pi, and needs the motion to
stay in it (`dmp.invariance` proves a bound of ||v(t)||); a rollout that leaves the ball
is refused as uncertified, never wrapped. Modulation: a rotation P acts on the left,
``R(t) -> P R(t)``, which maps v to P v and R_c to P R_c (``P Exp(v) P^T = Exp(P v)``):
the positional rotation of the chart primitive, so a pose rotated by P moves rigidly in
the world frame (position and orientation alike). A right rotation (a tool-frame change)
would leave v alone and is not offered yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contraction.errors import InputError
from dmp import quaternion as qt
from dmp.primitive import Primitive, primitive_from_dict

CHART_DIMS = ("rx", "ry", "rz")
POSITION_DIMS = ("x", "y", "z")
FORMAT = "cdmp-orientation-primitive"
FORMAT_VERSION = 1
#: Demos and certified regions must keep this far from the cut locus (rad): the chart's
#: derivatives grow without bound as ||v|| -> pi.
CUT_MARGIN = 1e-3
#: Largest turn between two consecutive demo samples (rad).
MAX_TURN = 0.25


@dataclass(frozen=True, eq=False)
class OrientationPrimitive:
    """A learned orientation (or pose) primitive: a positional primitive on the chart.

    Attributes
    ----------
    chart : Primitive
        The DMP on ``(p, v)``: n_position positions (none, or x, y, z for a pose), then
        the three chart coordinates ``v = Log(R R_c^T)`` (rx, ry, rz); one phase drives
        all of them.
    centre : ndarray, shape (4,)
        R_c as a unit quaternion (w, x, y, z), w >= 0.
    n_position : int
        0 (an orientation primitive) or 3 (a pose primitive).
    """

    chart: Primitive
    centre: np.ndarray
    n_position: int = 0

    @property
    def kind(self) -> str:
        return self.chart.kind

    @property
    def name(self) -> str:
        return self.chart.name

    @property
    def orientation(self) -> slice:
        """The chart coordinates' slice of the state's positions."""
        return slice(self.n_position, self.n_position + 3)

    def modulate(self, rotation=None, time_scale: float = 1.0, scale: float = 1.0,
                 offset=None):
        """This movement rotated on the left by `rotation` (3x3, or a unit quaternion;
        positions and orientations alike), `time_scale` times slower; `scale` multiplies an
        orientation primitive's rotation vectors, `offset` moves a pose's positions."""
        return OrientationNode(self, _rotation(rotation), float(time_scale), float(scale),
                               None if offset is None else np.asarray(offset, float))

    def content_hash(self) -> str:
        """sha256 of what defines the motion: the chart primitive's content, the centre and
        the number of positions (not the name)."""
        import hashlib

        h = hashlib.sha256(f"{FORMAT}/{FORMAT_VERSION}/{self.n_position}/".encode())
        h.update(np.ascontiguousarray(self.centre, dtype="<f8").tobytes())
        h.update(self.chart.content_hash().encode())
        return h.hexdigest()

    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": FORMAT_VERSION, "n_position": self.n_position,
                "centre": [float(x) for x in self.centre], "chart": self.chart.to_dict()}

    @classmethod
    def from_dict(cls, d, source: str = "orientation primitive") -> OrientationPrimitive:
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise InputError(source, "format", f"expected {FORMAT!r}")
        version = d.get("version")
        if type(version) is not int or version != FORMAT_VERSION:  # not True, not 1.0
            raise InputError(source, "version", f"expected {FORMAT_VERSION}")
        n_pos = d.get("n_position", 0)
        if type(n_pos) is not int or n_pos not in (0, 3):
            raise InputError(source, "n_position", "expected 0 (orientation) or 3 (pose)")
        try:
            chart = primitive_from_dict(d.get("chart"), source)
        except InputError as err:  # its fields are the chart's
            raise InputError(source, f"chart.{err.field}", err.expected) from None
        if chart.n_dims != n_pos + 3:
            raise InputError(source, "chart.weights", f"expected {n_pos + 3} dimensions")
        return cls(chart, _unit(d.get("centre"), source, "centre"), n_pos)


@dataclass(frozen=True, eq=False)
class OrientationNode:
    """An orientation or pose primitive with its modulation: left rotation P (positions
    and orientations), time scale, scale (orientation primitives), offset (poses)."""

    primitive: OrientationPrimitive
    rotation: np.ndarray
    time_scale: float = 1.0
    scale: float = 1.0
    offset: np.ndarray | None = None

    def __post_init__(self):
        pose = self.primitive.n_position > 0
        if pose and self.scale != 1.0:
            raise ValueError("scale: a pose's positions and rotation angles would scale "
                             "alike; scale its position primitive instead (not supported on "
                             "poses)")
        if self.offset is not None and (not pose or self.offset.shape != (3,)
                                        or not np.all(np.isfinite(self.offset))):
            raise ValueError("offset: expected 3 finite numbers, and only on a pose (an "
                             "orientation is moved by rotation)")

    @property
    def n_position(self) -> int:
        return self.primitive.n_position

    @property
    def centre(self) -> np.ndarray:
        """P R_c: the chart centre of the modulated movement."""
        return qt.multiply(qt.from_matrix(self.rotation), self.primitive.centre)

    def chart_node(self):
        """The positional node on the chart at `centre`: ``(p, v) -> (P p + b, a P v)``."""
        n_pos = self.primitive.n_position
        R = np.kron(np.eye(1 + (n_pos > 0)), self.rotation)
        offset = None
        if self.offset is not None:
            offset = np.concatenate([self.offset, np.zeros(3)])
        return self.primitive.chart.modulate(scale=self.scale, rotation=R,
                                             time_scale=self.time_scale, offset=offset)


@dataclass(frozen=True)
class OrientationTrajectory:
    """t (T,), q (T, 4) unit quaternions, omega (T, 3) angular velocity in the world frame,
    v (T, 3) the chart coordinates, centre (4,); for a pose also p, pd (T, 3)."""

    t: np.ndarray
    q: np.ndarray
    omega: np.ndarray
    v: np.ndarray
    centre: np.ndarray
    p: np.ndarray | None = None
    pd: np.ndarray | None = None
    compiled: bool = False  # whether the chart ran as compiled C


def learn_orientation(t, q, kind: str = "discrete", centre=None, *, p=None, name: str = "",
                      source: str = "demo", **gains) -> OrientationPrimitive:
    """Learn an orientation primitive from unit quaternions, or a pose primitive from
    quaternions and positions (one phase for both).

    Parameters
    ----------
    t : array_like, shape (P,)
    q : array_like, shape (P, 4)
        Unit quaternions (w, x, y, z), continuous (`dmp.orientation_io` unwraps signs).
    kind : {"discrete", "rhythmic"}
    centre : array_like, shape (4,), optional
        The chart centre R_c: by default the last sample (discrete: the goal) or the mean
        orientation (rhythmic, `mean_orientation`).
    p : array_like, shape (P, 3), optional
        Positions: a pose primitive.
    gains : alpha_z, beta_z, alpha_s, n_basis, gamma, period (as `dmp.learn`)

    Returns
    -------
    OrientationPrimitive
    """
    from dmp.learn import learn

    q = np.asarray(q, float)
    if q.ndim != 2 or q.shape[1] != 4 or not np.all(np.isfinite(q)):
        raise InputError(source, "q", f"expected finite quaternions of shape (P, 4), got "
                         f"{q.shape}")
    norms = np.linalg.norm(q, axis=1)
    if np.abs(norms - 1).max() > 1e-6:
        raise InputError(source, "q", f"expected unit quaternions (|q| - 1 up to "
                         f"{np.abs(norms - 1).max():.2g}; dmp.orientation_io normalises)")
    if centre is None:
        centre = q[-1] if kind == "discrete" else \
            mean_orientation(q, period_weights(np.asarray(t, float), gains.get("period")))
    centre = _unit(centre, source, "centre")
    v = qt.to_chart(q, centre)
    far = float(np.linalg.norm(v, axis=1).max())
    if far >= math.pi - CUT_MARGIN:
        raise InputError(source, "q", f"expected every orientation within pi - {CUT_MARGIN:g} "
                         f"rad of the centre (the chart's cut locus), got {far:.6g} rad")
    # Between two samples the motion is taken as the short turn joining them; only when
    # that turn is small does the chart tell a crossing of the cut locus: both samples are
    # then within the turn of angle pi, on opposite sides, and the principal Log jumps by
    # nearly 2 pi, far more than twice the turn. A coarser demo does not say which way it
    # went (a turn of 2 pi / 3 per sample can hide a crossing): refused.
    turn = qt.angle(qt.multiply(q[1:], qt.conjugate(q[:-1])))
    if turn.max(initial=0.0) > MAX_TURN:
        k = int(np.argmax(turn))
        raise InputError(source, "q", f"expected consecutive samples within {MAX_TURN:g} rad "
                         f"of each other (a demo fine enough to follow the rotation), got "
                         f"{turn[k]:.6g} rad between samples {k} and {k + 1}")
    jump = np.linalg.norm(np.diff(v, axis=0), axis=1) > 2.0 * turn + 1e-9
    if jump.any():
        k = int(np.argmax(jump))
        raise InputError(source, "q", f"expected a motion that does not cross the cut locus "
                         f"of the chart at its centre (pi rad away), crossed between samples "
                         f"{k} and {k + 1}")
    y, dims = v, CHART_DIMS
    if p is not None:
        p = np.asarray(p, float)
        if p.shape != (q.shape[0], 3):
            raise InputError(source, "p", f"expected positions of shape ({q.shape[0]}, 3), got "
                             f"{p.shape}")
        y, dims = np.concatenate([p, v], axis=1), POSITION_DIMS + CHART_DIMS
    chart = learn(t, y, kind=kind, name=name, source=source, dims=dims, **gains)
    return OrientationPrimitive(chart, centre, 0 if p is None else 3)


#: Relative difference of two taus that still share one phase in `pose_primitive` (the
#: durations of two demos of one recording, computed by subtraction, differ by rounding).
SAME_TAU = 1e-9


def pose_primitive(position: Primitive, orientation: OrientationPrimitive,
                   name: str = "") -> OrientationPrimitive:
    """A pose primitive from a position primitive (3-D) and an orientation primitive of
    the same kind, tau, gains and basis: their two DMPs driven by one phase.

    The chart primitive holds both weight blocks side by side. Its transformation systems
    are decoupled per dimension and the two phases it replaces were one ODE (same kind,
    tau and alpha_s or gamma), so its motion is exactly the two motions together.

    Raises
    ------
    InputError
        When they do not share the phase (the message names what differs).
    """
    src = name or "pose_primitive"
    if not isinstance(position, Primitive) or position.n_dims != 3:
        raise InputError(src, "position", "expected a 3-D position primitive")
    if not isinstance(orientation, OrientationPrimitive) or orientation.n_position:
        raise InputError(src, "orientation", "expected an orientation primitive (not a pose)")
    o = orientation.chart
    for what in ("kind", "alpha_z", "beta_z", "alpha_s", "gamma", "n_basis"):
        a, b = getattr(position, what), getattr(o, what)
        if a != b:
            raise InputError(src, what, f"expected the same {what} for the position and the "
                             f"orientation (one phase drives both), got {a} and {b}")
    if abs(position.tau - o.tau) > SAME_TAU * max(position.tau, o.tau):
        raise InputError(src, "tau", f"expected the same tau for the position and the "
                         f"orientation (demos of one duration or period), got "
                         f"{position.tau:.9g} s and {o.tau:.9g} s")
    from dataclasses import replace

    chart = replace(position, weights=np.hstack([position.weights, o.weights]),
                    y0=np.concatenate([position.y0, o.y0]),
                    yd0=np.concatenate([position.yd0, o.yd0]),
                    goal=np.concatenate([position.goal, o.goal]),
                    demo_hash=f"{position.demo_hash}+{o.demo_hash}", name=name or o.name,
                    dims=POSITION_DIMS + CHART_DIMS)
    return OrientationPrimitive(chart, orientation.centre, 3)


def mean_orientation(q: np.ndarray, weights=None, iterations: int = 50) -> np.ndarray:
    """The Karcher mean of unit quaternions (P, 4), with optional weights (P,): the point
    where the (weighted) chart vectors of the samples average to zero, by fixed-point
    iteration from the first sample."""
    m = _unit(q[0], "quaternions", "q[0]")
    w = np.full(len(q), 1.0 / len(q)) if weights is None else \
        np.asarray(weights, float) / np.sum(weights)
    for _ in range(iterations):
        step = w @ qt.to_chart(q, m)
        m = qt.from_chart(step, m)
        if np.linalg.norm(step) < 1e-15:
            break
    return m if m[0] >= 0 else -m


def reproduction_error(prim: OrientationPrimitive, t, q, p=None) -> dict:
    """How far the primitive's own rollout is from its demo (evidence, as
    `dmp.run.reproduction_error`): the largest angle (rad) between rolled-out and demo
    orientations, and for a pose the largest position error as a fraction of the demo's
    extent."""
    from dmp.run import at_demo_times

    t = np.asarray(t, float)
    got = at_demo_times(prim.chart, t)
    o = prim.orientation
    turn = qt.angle(qt.multiply(qt.from_chart(got[:, o], prim.centre), qt.conjugate(q)))
    out = {"angle_max_rad": float(turn.max())}
    if p is not None:
        err = np.linalg.norm(got[:, : prim.n_position] - p, axis=1)
        out["position_max"] = float(err.max() / (float(np.ptp(p, axis=0).max()) or 1.0))
    return out


def period_weights(t: np.ndarray, period: float | None) -> np.ndarray:
    """Trapezoid weights (P,) of the samples of one period, as `dmp.learn` takes its mean
    over the closed curve: a closed demo's repeated last sample weighs nothing (else a
    rhythmic centre would lean towards the first sample)."""
    span = float(t[-1] - t[0])
    closed = period is None or abs(span - period) <= 1e-9 * period
    per = span if period is None else float(period)
    w = np.zeros(len(t))
    ends = t[: len(t) - 1] if closed else t
    dt = np.diff(np.append(ends, ends[0] + per))  # the intervals of the closed curve
    w[: len(ends)] = 0.5 * (dt + np.roll(dt, 1))
    return w


def rollout_orientation(node, dt: float = 1e-3, t_end: float | None = None,
                        radius: float | None = None, *, allow_uncertified: bool = False,
                        options=None, compiled: bool = True) -> OrientationTrajectory:
    """Roll out an orientation or pose node or plan, certified-only, and map it to SO(3).

    The node must be certified by `dmp.orientation_certify.certify_orientation` on the
    geodesic ball of `radius` (default: the smallest ball its invariance bound proves):
    the chart's contraction *and* the proof that the motion stays in the ball.

    Raises
    ------
    dmp.UncertifiedError
        When it is not (unless `allow_uncertified`: then it warns and integrates on the
        virtual machine), and also when the motion leaves the ball (a defensive check of
        the proof; with `allow_uncertified`, of the ball of pi - CUT_MARGIN): never wrapped
        around the cut locus.
    """
    import warnings

    from dmp import integrate
    from dmp.orientation_certify import orientation_certificate
    from dmp.run import UncertifiedError, UncertifiedWarning

    node = as_orientation_node(node, "dmp.orientation.rollout_orientation")
    if radius is not None and not radius > 0:  # a radius of pi or more: not certified
        raise ValueError(f"radius must be > 0, got {radius!r}")
    cert = orientation_certificate(node, radius, options)
    if cert.certified:
        ball = cert.region["so3"]["geodesic_radius"]
    elif allow_uncertified:
        warnings.warn(f"cdmp: integrating an uncertified orientation node without compiling "
                      f"it (not certified: {cert.reason})", UncertifiedWarning, stacklevel=2)
        ball, compiled = math.pi - CUT_MARGIN, False
    else:
        raise UncertifiedError(f"not certified: {cert.reason}")
    # the orientation certificate holds the chart's (its child): `dmp.rollout` would look
    # the chart up and prove it a second time
    traj = integrate.rollout(node.chart_node(), dt, t_end, compiled=compiled)
    out = on_so3(node, traj.t, traj.y, traj.yd, traj.compiled)
    far = np.linalg.norm(out.v, axis=1)
    if far.max() >= ball:
        k = int(np.argmax(far >= ball))
        raise UncertifiedError(f"the orientation leaves the certified ball of {ball:.6g} rad "
                               f"around its centre at t = {traj.t[k]:.6g} s (angle "
                               f"{far[k]:.6g} rad)")
    return out


def chart_motion(node, dt: float, t_end: float) -> OrientationTrajectory:
    """The node's motion on the CasADi virtual machine, certificate or not: for sampling a
    leaf to re-learn it (`dmp.orientation_plan`), where the numbers only need to be
    deterministic, not certified (the plan that uses them is certified itself)."""
    from dmp.integrate import rollout

    node = as_orientation_node(node, "dmp.orientation.chart_motion")
    traj = rollout(node.chart_node(), dt, t_end, compiled=False)
    return on_so3(node, traj.t, traj.y, traj.yd)


def on_so3(node, t, y, yd, compiled: bool = False) -> OrientationTrajectory:
    """Chart positions y and velocities yd (T, n_position + 3) of `node` on SO(3)."""
    o = slice(node.n_position, node.n_position + 3)
    v = y[:, o]
    centre = node.centre
    q = qt.from_chart(v, centre)
    omega = np.einsum("tij,tj->ti", qt.left_jacobian(v), yd[:, o])
    if node.n_position:
        pos = slice(0, node.n_position)
        return OrientationTrajectory(t, q, omega, v, centre, y[:, pos], yd[:, pos], compiled)
    return OrientationTrajectory(t, q, omega, v, centre, compiled=compiled)


def as_orientation_node(node, where: str):
    """An `OrientationNode` or plan (`dmp.orientation_plan`) as itself, a primitive as its
    unmodulated node; TypeError (one line) for anything else."""
    from dmp.orientation_plan import OrientationPlan

    if isinstance(node, OrientationPrimitive):
        return node.modulate()
    if isinstance(node, OrientationNode | OrientationPlan):
        return node
    raise TypeError(f"{where}: expected an OrientationPrimitive, OrientationNode or "
                    f"OrientationPlan, got {type(node).__name__}")


def _rotation(rotation) -> np.ndarray:
    if rotation is None:
        return np.eye(3)
    r = np.asarray(rotation, float)
    if r.shape == (4,):
        return qt.to_matrix(_unit(r, "rotation", "rotation"))
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise ValueError(f"rotation: expected a 3x3 matrix or a unit quaternion, got shape "
                         f"{r.shape}")
    if np.abs(r.T @ r - np.eye(3)).max() > 1e-9 or np.linalg.det(r) <= 0:
        raise ValueError("rotation: expected an orthonormal 3x3 matrix with det +1")
    return r


def _unit(q, source, field) -> np.ndarray:
    try:
        a = np.asarray(q, float)
    except (TypeError, ValueError):
        raise InputError(source, field, "expected 4 numbers (w, x, y, z)") from None
    if a.shape != (4,) or not np.all(np.isfinite(a)):
        raise InputError(source, field, "expected a unit quaternion (w, x, y, z)")
    if abs(np.linalg.norm(a) - 1) > 1e-6:
        raise InputError(source, field, f"expected a unit quaternion (w, x, y, z; norm 1 to "
                         f"1e-6), got norm {np.linalg.norm(a):.9g}")
    a = a / np.linalg.norm(a)
    return a if a[0] >= 0 else -a
