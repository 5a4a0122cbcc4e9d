"""A learned movement primitive and its input to the shared transformation system.

Following the paper (Sec. IV-A), every primitive contributes an input
``p = F(phase) + alpha_z beta_z g`` to ONE transformation system with zero goal,
``tau dz = -alpha_z beta_z y - alpha_z z + p``. This is what makes parallel and
sequential combinations simple sums of inputs on a single contracting system.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from contraction.errors import InputError
from dmp import basis
from dmp.canonical import discrete_phase_rate, hopf_rate

KINDS = ("discrete", "rhythmic")
FORMAT = "cdmp-primitive"
FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class Primitive:
    """A learned discrete or rhythmic primitive.

    Attributes
    ----------
    kind : {"discrete", "rhythmic"}
    weights : ndarray, shape (N, n)
        Forcing-term weights, one column per dimension.
    tau : float
        Time constant of the demonstration: its duration (discrete) or
        ``T / (2 pi)`` (rhythmic, period T). Also the transformation system's tau.
    y0, yd0 : ndarray, shape (n,)
        Position and velocity at the start of the demonstration.
    goal : ndarray, shape (n,)
        Final position (discrete) or mean position over the period (rhythmic).
    alpha_z, beta_z, alpha_s, gamma : float
        Gains; alpha_s is used by discrete primitives, gamma (limit-cycle radius)
        by rhythmic ones.
    dims : tuple of str, length n, or ()
        Names of the dimensions (the demo's column names, e.g. ``("x", "y", "z")``);
        they label files and plots and are no part of the dynamics (nor of its hash).
    demo_hash : str
        sha256 of the demonstration arrays this primitive was learned from.
    """

    kind: str
    weights: np.ndarray
    tau: float
    y0: np.ndarray
    yd0: np.ndarray
    goal: np.ndarray
    alpha_z: float = 100.0
    beta_z: float = 25.0
    alpha_s: float = 1.0
    gamma: float = 1.0
    demo_hash: str = ""
    name: str = field(default="", compare=False)
    dims: tuple = field(default=(), compare=False)  # names of the dimensions (a demo's columns)

    @property
    def n_dims(self) -> int:
        return self.weights.shape[1]

    @property
    def n_basis(self) -> int:
        return self.weights.shape[0]

    @property
    def n_phase(self) -> int:
        """Number of canonical-system states (1 discrete, 2 rhythmic)."""
        return 1 if self.kind == "discrete" else 2

    # --- canonical system and input, as SX ------------------------------------------------
    def phase_rate(self, phase: ca.SX, time_scale: float = 1.0, started=1.0) -> ca.SX:
        """Canonical dynamics ``d(phase)/dt`` with tau multiplied by `time_scale`.

        `started` (1, or a 0/1 expression in time) delays a discrete phase: before
        the start it obeys ``tau ds = -alpha_s (s - 1)``, which holds s = 1 exactly
        and has the same Jacobian ``-alpha_s/tau`` as after the start, so the
        phase contracts at one rate for all t. (Rhythmic phases are delayed by
        their initial state instead, see `phase_start`.)
        """
        tau = self.tau * time_scale
        if self.kind == "discrete":
            return discrete_phase_rate(phase - (1.0 - started), self.alpha_s, tau)
        return hopf_rate(phase, self.gamma, tau)

    def phase_start(self, delay: float = 0.0, time_scale: float = 1.0) -> np.ndarray:
        """Initial canonical state for a phase that starts at t = `delay`.

        Discrete: s = 1 (held there until the start). Rhythmic: the point of phase
        ``-delay / (k tau)`` on the limit cycle, so the oscillator passes phase 0
        exactly at t = `delay` while its dynamics stay autonomous.
        """
        if self.kind == "discrete":
            return np.array([1.0])
        phi = -delay / (self.tau * time_scale)
        return self.gamma * np.array([np.cos(phi), np.sin(phi)])

    def features(self, phase: ca.SX, form: str = "rollout") -> ca.SX:
        """Normalised basis features at the canonical state, shape (N, 1).

        form "rollout": the numerically safe graph that is rolled out. "interval": the
        same real function in a graph fit for interval proofs: a discrete phase
        without the max shift, a rhythmic phase given as its angle (1 entry).
        "unit": a rhythmic phase given as its unit vector (cos phi, sin phi) (2
        entries; how `dmp.compose.build` keeps the radius out of the forcing).
        """
        if form not in ("rollout", "interval", "unit"):
            raise ValueError(f"unknown feature form {form!r}")
        if self.kind == "discrete":
            c, h = basis.gaussian_centres(self.n_basis, self.alpha_s)
            if form == "interval":
                return basis.gaussian_features_unshifted(phase[0], c, h)
            return basis.gaussian_features(phase[0], c, h)
        c, h = basis.von_mises_centres(self.n_basis)
        if form == "interval":
            return basis.von_mises_features_of_angle(phase[0], c, h)
        if form == "unit":
            return basis.von_mises_features_of_unit(phase[0], phase[1], c, h)
        return basis.von_mises_features(phase[0], phase[1], c, h)

    def forcing(self, phase: ca.SX, form: str = "rollout") -> ca.SX:
        """Forcing term F(phase) = W^T features, shape (n, 1) (S = I)."""
        return ca.mtimes(ca.DM(self.weights).T, self.features(phase, form))

    def input(self, phase: ca.SX, form: str = "rollout") -> ca.SX:
        """Primitive input ``p = F + alpha_z beta_z g``, shape (n, 1)."""
        return self.forcing(phase, form) + self.alpha_z * self.beta_z * ca.DM(self.goal)

    # --- modulation -------------------------------------------------------------------------
    def modulate(self, scale: float = 1.0, rotation=None, time_scale: float = 1.0,
                 offset=None):
        """This primitive with a spatial scale, rotation, time scale and offset.

        See `dmp.combine.Modulated` for the exact meaning (paper Remark 5).
        """
        from dmp.combine import Modulated

        return Modulated(self, scale=scale, rotation=rotation, time_scale=time_scale,
                         offset=offset)

    # --- files ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = self._scalars()
        demo_hash = d.pop("demo_hash")  # the files' field order, kept
        out = {**d, "y0": self.y0.tolist(), "yd0": self.yd0.tolist(),
               "goal": self.goal.tolist(), "weights": self.weights.tolist(),
               "demo_hash": demo_hash, "name": self.name}
        if self.dims:
            out["dims"] = list(self.dims)
        return out

    def _scalars(self) -> dict:
        """Every field of `to_dict` but the arrays and the name."""
        return {
            "format": FORMAT, "version": FORMAT_VERSION, "kind": self.kind,
            "params": {"alpha_z": self.alpha_z, "beta_z": self.beta_z,
                       "alpha_s": self.alpha_s, "gamma": self.gamma,
                       "n_basis": self.n_basis},
            "tau": self.tau, "demo_hash": self.demo_hash,
        }

    def content_hash(self) -> str:
        """sha256 of everything that defines the dynamics (not the name).

        The arrays enter as little-endian float64 bytes (exact, and 100 times faster than
        their JSON text: the hash keys every `dmp.rollout` call's memo), the rest as
        canonical JSON.
        """
        d = self._scalars()
        d["shape"] = list(self.weights.shape)
        h = hashlib.sha256(json.dumps(d, sort_keys=True).encode())
        for a in (self.y0, self.yd0, self.goal, self.weights):
            h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
        return h.hexdigest()

    @classmethod
    def from_dict(cls, d: dict, source: str = "primitive") -> Primitive:
        return primitive_from_dict(d, source)


#: A primitive file's numbers beyond this are typos (as in specs): a goal of 1e308 puts
#: infinity into the vector field, where no contraction proof looks.
MAX_MAGNITUDE = 1e12


def primitive_from_dict(d, source: str) -> Primitive:
    """Validate a primitive dict (as written by `Primitive.to_dict`)."""
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise InputError(source, "format", f"expected {FORMAT!r}")
    if d.get("version") != FORMAT_VERSION:
        raise InputError(source, "version", f"expected {FORMAT_VERSION}, got {d.get('version')!r}")
    if d.get("kind") not in KINDS:
        raise InputError(source, "kind", f"expected one of {list(KINDS)}, got {d.get('kind')!r}")
    params = d.get("params")
    if not isinstance(params, dict):
        raise InputError(source, "params", "expected a mapping")

    def arr(key, ndim):
        try:
            a = np.asarray(d[key], dtype=float)
        except (KeyError, TypeError, ValueError):
            raise InputError(source, key, "expected a numeric array") from None
        if a.ndim != ndim or not np.all(np.isfinite(a)):
            raise InputError(source, key, f"expected a finite {ndim}-D array")
        if a.size and np.abs(a).max() > MAX_MAGNITUDE:
            raise InputError(source, key, f"expected numbers of magnitude <= "
                             f"{MAX_MAGNITUDE:g}, got {np.abs(a).max():g}")
        return a

    def pos(key, container=params, field=None):
        v = container.get(key)
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or \
                not 0 < v <= MAX_MAGNITUDE:
            raise InputError(source, field or f"params.{key}", f"expected a number in (0, "
                             f"{MAX_MAGNITUDE:g}], got {v!r}")
        return float(v)

    w = arr("weights", 2)
    if w.shape[0] < 2 or w.shape[1] < 1:
        raise InputError(source, "weights", f"expected n_basis >= 2 rows of at least one "
                         f"dimension, got shape {w.shape}")
    n = w.shape[1]
    vecs = {k: arr(k, 1) for k in ("y0", "yd0", "goal")}
    for k, v in vecs.items():
        if v.shape != (n,):
            raise InputError(source, k, f"expected {n} numbers, got {v.shape[0]}")
    if params.get("n_basis") != w.shape[0]:
        raise InputError(source, "params.n_basis", f"expected {w.shape[0]} (rows of weights)")
    dims = d.get("dims", [])
    if not (isinstance(dims, list) and all(isinstance(x, str) and 0 < len(x) <= 40
                                           for x in dims) and len(dims) in (0, n)
            and len(set(dims)) == len(dims)):
        raise InputError(source, "dims", f"expected {n} distinct names (strings), or none")
    return Primitive(d["kind"], w, pos("tau", d, "tau"), vecs["y0"], vecs["yd0"], vecs["goal"],
                     alpha_z=pos("alpha_z"), beta_z=pos("beta_z"), alpha_s=pos("alpha_s"),
                     gamma=pos("gamma"), demo_hash=str(d.get("demo_hash", "")),
                     name=str(d.get("name", "")), dims=tuple(dims))
