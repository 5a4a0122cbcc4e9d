"""Modulation and combination of primitives: a tree of nodes (paper Sec. IV and V).

Leaves are `Modulated` primitives; `Parallel` adds its children's inputs with
fixed weights; `Sequence` adds them with smoothstep activations in time. All
children drive the same transformation system, so their inputs simply add.
Nodes are immutable descriptions; `dmp.compose.build` turns a tree into a system.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from contraction.errors import InputError, PreconditionError
from dmp import basis

ORTHO_TOL = 1e-9
SRC = "composition"


def rotation_2d(degrees: float) -> np.ndarray:
    """Planar rotation matrix for an angle in degrees, shape (2, 2)."""
    # correctly rounded: the matrix enters the built graph, whose hash binds a certificate
    a = math.radians(degrees)
    c, s = float(basis.correctly_rounded("cos", a)), float(basis.correctly_rounded("sin", a))
    return np.array([[c, -s], [s, c]])


def check_rotation(R, n: int, field: str = "rotation", source: str = SRC) -> np.ndarray:
    """`R` as an (n, n) rotation: orthonormal with det +1 (to 1e-9), else InputError."""
    try:
        R = np.asarray(R, dtype=float)
    except (TypeError, ValueError):
        raise InputError(source, field, f"expected a {n}x{n} matrix of numbers, got "
                         f"{R!r:.60}") from None
    if R.shape != (n, n):
        raise InputError(source, field, f"expected a {n}x{n} matrix, got shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InputError(source, field, "expected finite entries")
    err = np.abs(R.T @ R - np.eye(n)).max()
    if err > ORTHO_TOL:
        raise PreconditionError(source, field, f"expected an orthonormal matrix, "
                                f"|R^T R - I| = {err:.3g}")
    if np.linalg.det(R) < 0:
        raise PreconditionError(source, field, "expected det(R) = +1 (a rotation), got a "
                                "reflection")
    return R


def _positive(v, field, source=SRC):
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(source, field, f"expected a finite number > 0, got {v!r}")
    if v <= 0:
        raise PreconditionError(source, field, f"expected a number > 0, got {v!r}")
    return float(v)


def _time(v, field, source=SRC, allow_inf=False):
    ok = isinstance(v, int | float) and not isinstance(v, bool) and not math.isnan(v)
    if not ok or (not allow_inf and math.isinf(v)):
        raise InputError(source, field, f"expected a finite time, got {v!r}")
    return float(v)


def _set_modulation(node, n: int) -> None:
    """Validate and normalise a node's scale, rotation, time scale and offset in place
    (one rule for leaves and groups)."""
    object.__setattr__(node, "scale", _positive(node.scale, "scale"))
    object.__setattr__(node, "time_scale", _positive(node.time_scale, "time_scale"))
    R = node.rotation
    if R is None:
        R = np.eye(n)
    elif np.ndim(R) == 0:
        if n != 2:
            raise InputError(SRC, "rotation", f"an angle needs a 2-D primitive, got {n}-D")
        if isinstance(R, bool) or not isinstance(R, int | float | np.number) or \
                not math.isfinite(R):
            raise InputError(SRC, "rotation", f"expected an angle in radians or a 2x2 "
                             f"matrix, got {R!r:.60}")
        R = rotation_2d(math.degrees(float(R)))
    object.__setattr__(node, "rotation", check_rotation(R, n))
    try:
        b = np.zeros(n) if node.offset is None else np.asarray(node.offset, float).ravel()
    except (TypeError, ValueError):
        b = None
    if b is None or b.shape != (n,) or not np.all(np.isfinite(b)):
        raise InputError(SRC, "offset", f"expected {n} finite numbers, got {node.offset!r:.60}")
    object.__setattr__(node, "offset", b)


class _Modulable:
    """`modulate`, shared by leaves and groups: a new modulation on top of the node's own."""

    def modulate(self, scale: float = 1.0, rotation=None, time_scale: float = 1.0,
                 offset=None):
        """This node with ``y -> a R y + b`` applied to its whole movement, k times slower.

        Composes with the node's own modulation: the new one acts after it, so the node's
        position ``y`` becomes ``a R y + b`` (the node's own offset is scaled and rotated
        too) and its time scale is multiplied by k. On a parallel or sequence node the time
        scale also stretches the node's windows and its children's time offsets by k.
        Parameters as `Modulated`.
        """
        outer = Modulated(_Shape(self.n_dims), scale=scale, rotation=rotation,
                          time_scale=time_scale, offset=offset)
        aR = outer.scale * outer.rotation
        return replace(self, scale=outer.scale * self.scale,
                       rotation=outer.rotation @ self.rotation,
                       time_scale=outer.time_scale * self.time_scale,
                       offset=aR @ self.offset + outer.offset)


@dataclass(frozen=True)
class _Shape:
    """Stands for a node of n dimensions where `Modulated` validates a modulation alone."""

    n_dims: int


@dataclass(frozen=True, eq=False)
class Modulated(_Modulable):
    """A primitive with spatial scale a, rotation R, time scale k and offset b.

    Following the paper's Remark 5, the primitive's input becomes
    ``p' = a R p + alpha_z beta_z b``. Because the transformation system is linear,
    the movement it produces is exactly ``a R y + b`` (scale and rotation about
    the origin of the demo's frame, then the offset), started from the
    transformed initial state. The time scale multiplies the leaf's tau by k (k > 1:
    k times slower), its canonical system's and the transformation system's that
    reproduces it: the shared one when the tree's leaves share one tau, else the
    leaf's own (`dmp.compose.retiming`), so the movement is exactly k times slower.

    Parameters
    ----------
    primitive : Primitive
    scale : float > 0
    rotation : None, float, or ndarray (n, n)
        A rotation matrix (orthonormal, det +1); a float is a planar angle in
        radians (2-D primitives only).
    time_scale : float > 0
    offset : None or array_like (n,)
    t_offset : float
        Start time of the canonical system: a discrete phase is held at s = 1
        until then; a rhythmic one passes phase 0 at that time.
    """

    primitive: object
    scale: float = 1.0
    rotation: np.ndarray | None = None
    time_scale: float = 1.0
    offset: np.ndarray | None = None
    t_offset: float = 0.0

    def __post_init__(self):
        _set_modulation(self, self.primitive.n_dims)
        object.__setattr__(self, "t_offset", _time(self.t_offset, "t_offset"))

    @property
    def n_dims(self) -> int:
        return self.primitive.n_dims

    def leaves(self):
        yield self

    def shifted(self, dt: float):
        return replace(self, t_offset=self.t_offset + dt)

    def map_position(self, y: np.ndarray) -> np.ndarray:
        """Apply the spatial modulation to positions, y of shape (..., n)."""
        return self.scale * np.asarray(y) @ self.rotation.T + self.offset

    def input(self, phase: ca.SX, form: str = "rollout") -> ca.SX:
        """Modulated input ``a R p(phase) + alpha_z beta_z b``, shape (n, 1)."""
        p = self.primitive.input(phase, form)
        ab = self.primitive.alpha_z * self.primitive.beta_z
        return self.scale * ca.mtimes(ca.DM(self.rotation), p) + ab * ca.DM(self.offset)


class _Group(_Modulable):
    """What parallel and sequence nodes share: children of one dimension, a start time,
    and a modulation of the whole sub-movement (``y -> a R y + b``, k times slower)."""

    def _check_group(self, nodes) -> None:
        _same_dims(nodes, type(self).__name__.lower())
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "t_offset", _time(self.t_offset, "t_offset"))
        _set_modulation(self, nodes[0].n_dims)

    @property
    def n_dims(self) -> int:
        return self.nodes[0].n_dims

    def leaves(self):
        for nd in self.nodes:
            yield from nd.leaves()

    def shifted(self, dt: float):
        return replace(self, t_offset=self.t_offset + dt)


@dataclass(frozen=True, eq=False)
class Parallel(_Group):
    """Weighted sum of children's inputs (weights >= 0), paper Sec. IV-A."""

    nodes: tuple
    weights: tuple
    t_offset: float = 0.0
    scale: float = 1.0
    rotation: np.ndarray | None = None
    time_scale: float = 1.0
    offset: np.ndarray | None = None

    def __post_init__(self):
        if isinstance(self.nodes, str) or not hasattr(self.nodes, "__iter__"):
            raise TypeError("parallel: expected a list of nodes")
        nodes = tuple(as_node(n, f"parallel node {i}") for i, n in enumerate(self.nodes))
        w = tuple(self.weights)
        if not nodes:
            raise InputError(SRC, "parallel", "expected at least one node")
        if len(w) != len(nodes):
            raise InputError(SRC, "parallel.weights", f"expected {len(nodes)} weights, "
                             f"got {len(w)}")
        for i, v in enumerate(w):
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            if not ok:
                raise InputError(SRC, f"parallel.weights[{i}]", f"expected a number >= 0, "
                                 f"got {v!r}")
            if v < 0:
                raise PreconditionError(SRC, f"parallel.weights[{i}]", f"expected a weight >= 0, "
                                        f"got {v!r}")
        self._check_group(nodes)
        object.__setattr__(self, "weights", tuple(float(v) for v in w))


@dataclass(frozen=True, eq=False)
class Sequence(_Group):
    """Children activated in turn by smoothstep windows, paper Sec. IV-B.

    Child j starts its canonical system at ``t_offsets[j]`` and its input is
    weighted by ``window(t; t1, t2, t3, t4)``: 0 before t1, rising smoothly to 1
    on [t1, t2], 1 on [t2, t3], falling to 0 on [t3, t4], 0 after. Both times are
    measured from the start of the sequence itself. ``t3 = t4 = inf`` keeps a
    child on for good; ``t1 = t2`` (or ``t3 = t4``) is a hard switch.
    """

    nodes: tuple
    t_offsets: tuple
    windows: tuple
    t_offset: float = 0.0
    scale: float = 1.0
    rotation: np.ndarray | None = None
    time_scale: float = 1.0
    offset: np.ndarray | None = None

    def __post_init__(self):
        if isinstance(self.nodes, str) or not hasattr(self.nodes, "__iter__"):
            raise TypeError("sequence: expected a list of nodes")
        nodes = tuple(as_node(n, f"sequence node {i}") for i, n in enumerate(self.nodes))
        if not nodes:
            raise InputError(SRC, "sequence", "expected at least one node")
        offs, wins = tuple(self.t_offsets), tuple(tuple(w) for w in self.windows)
        for name, seq in (("t_offsets", offs), ("windows", wins)):
            if len(seq) != len(nodes):
                raise InputError(SRC, f"sequence.{name}", f"expected {len(nodes)} entries, "
                                 f"got {len(seq)}")
        offs = tuple(_time(v, f"sequence.t_offsets[{i}]") for i, v in enumerate(offs))
        checked = []
        for i, w in enumerate(wins):
            checked.append(check_window(w, f"sequence.windows[{i}]"))
        self._check_group(nodes)
        object.__setattr__(self, "t_offsets", offs)
        object.__setattr__(self, "windows", tuple(checked))


def check_window(w, field="window", source=SRC) -> tuple[float, float, float, float]:
    """A window [t1, t2, t3, t4] with t1 <= t2 <= t3 <= t4 (t3, t4 may be inf)."""
    w = tuple(w)
    if len(w) != 4:
        raise InputError(source, field, f"expected 4 times [t1, t2, t3, t4], got {len(w)}")
    vals = tuple(_time(v, f"{field}[{i}]", source, allow_inf=i >= 2) for i, v in enumerate(w))
    if not (vals[0] <= vals[1] <= vals[2] <= vals[3]):
        raise PreconditionError(source, field, f"expected t1 <= t2 <= t3 <= t4, got "
                                f"{list(vals)}")
    return vals


def as_node(node, where: str = "node"):
    """`node` as a combination node, its modulations resolved onto its leaves
    (`resolve_modulation`): a `Primitive` stands for itself unmodulated.

    Raises TypeError (one line, naming `where` and what was expected) for anything else.
    """
    from dmp.primitive import Primitive

    if isinstance(node, Primitive):
        return node.modulate()
    if isinstance(node, Modulated):
        return node
    if isinstance(node, Parallel | Sequence):
        return resolve_modulation(node) if _modulated_group(node) else node
    raise TypeError(f"{where}: expected a node (a Primitive, primitive.modulate(...), "
                    f"dmp.parallel or dmp.sequence), got {type(node).__name__}")


def _modulated_group(node) -> bool:
    """Does a group below (or at) `node` carry a scale, rotation or time scale?"""
    if isinstance(node, Modulated):
        return False
    own = node.scale != 1.0 or node.time_scale != 1.0 or \
        not np.array_equal(node.rotation, np.eye(node.n_dims))
    return own or any(_modulated_group(c) for c in node.nodes)


def resolve_modulation(node, scale: float = 1.0, rotation=None, time_scale: float = 1.0):
    """The same movement with every scale, rotation and time scale moved onto the leaves.

    Exact because every input enters one linear transformation system: a group's
    ``a R`` distributes over its children's weighted (or windowed) sum of inputs,
    ``a R (sum_j c_j(t) p_j) = sum_j c_j(t) (a R p_j)``, and a leaf's own offset b_l
    becomes ``a R b_l``. A group's offset stays on the group (a constant input
    ``alpha_z beta_z b`` that its children's weights or windows need not sum to 1 to
    carry). A group's time scale k multiplies its leaves' time scales and stretches its
    windows and its children's time offsets by k; its own time offset is in its parent's
    time and is stretched by the ancestors' scales only. The result's groups have scale
    1, rotation I and time scale 1; a tree without group modulation comes back equal
    (to the bit).

    Parameters
    ----------
    node : Modulated, Parallel or Sequence
    scale, rotation, time_scale : the ancestors' accumulated modulation (defaults: none).
    """
    n = node.n_dims
    R = np.eye(n) if rotation is None else rotation
    a, k = scale, time_scale
    if isinstance(node, Modulated):
        return replace(node, scale=a * node.scale, rotation=_compose_rotation(R, node.rotation),
                       time_scale=k * node.time_scale, offset=a * R @ node.offset,
                       t_offset=k * node.t_offset)
    a2, R2, k2 = a * node.scale, _compose_rotation(R, node.rotation), k * node.time_scale
    kids = tuple(resolve_modulation(c, a2, R2, k2) for c in node.nodes)
    common = {"nodes": kids, "t_offset": k * node.t_offset, "scale": 1.0, "rotation": np.eye(n),
              "time_scale": 1.0, "offset": a * R @ node.offset}
    if isinstance(node, Parallel):
        return replace(node, **common)
    return replace(node, t_offsets=tuple(k2 * v for v in node.t_offsets),
                   windows=tuple(tuple(k2 * v for v in w) for w in node.windows), **common)


def _compose_rotation(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """``outer @ inner``, a rotation: each factor passed the orthonormality check, but their
    errors add, so a product beyond the tolerance is replaced by the nearest rotation (its
    polar factor). Exact rotations (identity, 2-D angles) are never touched."""
    R = outer @ inner
    if np.abs(R.T @ R - np.eye(len(R))).max() > ORTHO_TOL:
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    return R


def group_offset(node) -> np.ndarray | None:
    """The constant offset a resolved group adds to its sub-movement, or None (a leaf's
    offset is part of its input; zero offsets are None too)."""
    if isinstance(node, Modulated) or not np.any(node.offset):
        return None
    return node.offset


def _same_dims(nodes, field):
    dims = {nd.n_dims for nd in nodes}
    if len(dims) != 1:
        raise InputError(SRC, field, f"expected children of one dimension, got {sorted(dims)}")


def parallel(nodes, weights) -> Parallel:
    """Parallel combination ``p = sum_j w_j p_j`` (weights >= 0); a node may be a Primitive."""
    return Parallel(_items(nodes, "parallel", "nodes"), _items(weights, "parallel", "weights"))


def sequence(nodes, t_offsets, windows) -> Sequence:
    """Sequential combination with time offsets and smoothstep windows; a node may be a
    Primitive."""
    return Sequence(_items(nodes, "sequence", "nodes"), _items(t_offsets, "sequence",
                                                               "t_offsets"),
                    _items(windows, "sequence", "windows"))


def _items(seq, what: str, name: str) -> tuple:
    if isinstance(seq, str | bytes) or not hasattr(seq, "__iter__"):
        raise TypeError(f"{what}: expected a list of {name}, got {type(seq).__name__}")
    return tuple(seq)


def smoothstep(u):
    """Cubic smoothstep ``3u^2 - 2u^3`` clamped to [0, 1] (SX or float)."""
    if isinstance(u, ca.SX):
        c = ca.fmin(ca.fmax(u, 0), 1)
    else:
        c = min(max(float(u), 0.0), 1.0)
    return c * c * (3 - 2 * c)


def window(t, w, after: float = -math.inf):
    """Activation of window w = (t1, t2, t3, t4) at time t (SX or float), in [0, 1].

    `after`: t is known to be >= after; an edge complete by then is the constant 1
    (the same values there, and no step left in the graph for interval proofs).
    """
    t1, t2, t3, t4 = w
    up = _edge(t, t1, t2, after)
    if math.isinf(t3):
        return up
    return up - _edge(t, t3, t4, after)


def _edge(t, a, b, after: float = -math.inf):
    """0 before a, smooth rise on [a, b], 1 after b (a step at a when a == b)."""
    if b <= after and a <= after:
        return 1.0
    if b > a:
        return smoothstep((t - a) / (b - a))
    if isinstance(t, ca.SX):
        return ca.if_else(t >= a, 1.0, 0.0)
    return 1.0 if t >= a else 0.0


def node_key(node) -> tuple:
    """Everything `dmp.compose.build` reads from a node tree, as a hashable key.

    The built system is a deterministic function of it, so it keys the certificate as
    well as the system's hash does, without building the graph (which costs more than a
    rollout of a large primitive).
    """
    return _key(as_node(node, "node_key"))


def _key(node) -> tuple:
    if isinstance(node, Modulated):
        return ("m", node.primitive.content_hash(), node.primitive.name, float(node.scale),
                node.rotation.tobytes(), float(node.time_scale), node.offset.tobytes(),
                float(node.t_offset))
    b = group_offset(node)
    own = (float(node.t_offset),) if b is None else (float(node.t_offset), b.tobytes())
    if isinstance(node, Parallel):
        return ("p", tuple(map(float, node.weights)), own, tuple(_key(c) for c in node.nodes))
    return ("s", tuple(map(float, node.t_offsets)),
            tuple(tuple(map(float, w)) for w in node.windows), own,
            tuple(_key(c) for c in node.nodes))
