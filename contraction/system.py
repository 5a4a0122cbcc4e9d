"""The object every verifier works on: dx/dt = f(x, t) as a CasADi SX graph.

`contraction` knows nothing about where a system comes from (a DMP, a spec file,
a hand-written model). It only needs the states, the time symbol, the vector
field and, optionally, named blocks of states so that composition theorems can
address sub-systems.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class System:
    """A continuous-time system ``dx/dt = f(x, t)``.

    Parameters
    ----------
    x : casadi.SX, shape (n, 1)
        Purely symbolic state vector.
    f : casadi.SX, shape (n, 1)
        Vector field, an expression in `x` and `t` only.
    t : casadi.SX, shape (1, 1)
        Time symbol (present even when `f` does not depend on it).
    names : tuple of str, length n
        State names, used in reports and region specs.
    blocks : dict of str -> slice
        Named state slices (e.g. ``{"y": slice(0, 2), "z": slice(2, 4)}``).
    info : dict
        Free-form, JSON-serialisable description (parameters, provenance).
    as_written : contraction.as_written.AsWritten, optional
        The vector field as its source wrote it (constants as symbols with their
        exact values, domain conditions), when the system was parsed from text;
        the rigorous proofs use it instead of the folded floats of `f`. A metric
        may use its constant symbols ``as_written.p``.
    """

    x: ca.SX
    f: ca.SX
    t: ca.SX
    names: tuple[str, ...]
    blocks: dict[str, slice] = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    as_written: object = None

    def __post_init__(self):
        n = self.x.numel()
        if self.x.shape != (n, 1) or not self.x.is_valid_input():
            raise ValueError("System.x must be a purely symbolic column vector")
        if self.f.shape != (n, 1):
            raise ValueError(f"System.f has shape {self.f.shape}, expected ({n}, 1)")
        if len(self.names) != n:
            raise ValueError(f"System.names has {len(self.names)} entries, expected {n}")
        free = {str(v) for v in ca.symvar(self.f)}
        known = {str(v) for v in ca.symvar(self.x)} | {str(v) for v in ca.symvar(self.t)}
        if not free <= known:
            raise ValueError(f"System.f depends on undeclared symbols {sorted(free - known)}")

    @property
    def n(self) -> int:
        return self.x.numel()

    @property
    def is_autonomous(self) -> bool:
        return not ca.depends_on(self.f, self.t)

    def jacobian(self) -> ca.SX:
        """Symbolic Jacobian df/dx, shape (n, n)."""
        return ca.jacobian(self.f, self.x)

    def function(self, name: str = "f") -> ca.Function:
        """CasADi function ``(t, x) -> f``."""
        return ca.Function(name, [self.t, self.x], [self.f], ["t", "x"], ["f"])

    def jacobian_function(self, name: str = "J") -> ca.Function:
        """CasADi function ``(t, x) -> df/dx``."""
        return ca.Function(name, [self.t, self.x], [self.jacobian()], ["t", "x"], ["J"])

    def __call__(self, t: float, x) -> np.ndarray:
        """Evaluate f numerically; x of shape (n,). Returns shape (n,)."""
        return np.asarray(self.function()(t, np.asarray(x, float))).ravel()

    def expression_strings(self, expr: ca.SX) -> list[list[str]]:
        """Entries of a matrix expression as CasADi strings in the state names."""
        named = ca.vertcat(*[ca.SX.sym(nm) for nm in self.names])
        m = self.numeric(ca.SX(expr))
        m = ca.substitute(m, self.x, named)
        return [["0" if m[i, j].is_zero() else str(m[i, j]) for j in range(m.shape[1])]
                for i in range(m.shape[0])]

    def numeric(self, expr: ca.SX) -> ca.SX:
        """`expr` with the constant symbols of `as_written` (if any) set to their floats."""
        w = self.as_written
        if w is None or w.p.numel() == 0 or not ca.depends_on(ca.SX(expr), w.p):
            return ca.SX(expr)
        return ca.substitute(ca.SX(expr), w.p, ca.DM(list(w.value)))

    def hash(self) -> str:
        """Canonical hash of the vector field (sha256 of the serialised graph)."""
        fn = ca.Function("f", [self.t, self.x], [self.f])
        h = hashlib.sha256(fn.serialize().encode())
        h.update(repr(self.names).encode())
        return h.hexdigest()
