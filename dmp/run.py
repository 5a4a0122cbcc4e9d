"""Certified-only rollout: compile and integrate a node only when it is proven."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from dmp import integrate
from dmp.combine import as_node, node_key
from dmp.compose import DMPSystem
from dmp.options import Options

_certs: dict = {}


class UncertifiedError(RuntimeError):
    """The node has no valid certificate; the message says what failed."""


class UncertifiedWarning(RuntimeWarning):
    """An uncertified node was integrated anyway (``allow_uncertified=True``)."""


def certificate_for(node, options: Options | None = None):
    """The node's certificate, proven once per process (keyed by `node_key`)."""
    from dmp.certify import certify  # the search (and its solver) loads on first use

    opts = options or Options()
    key = (node_key(node), opts)
    if key not in _certs:
        _certs[key] = certify(node, opts)
    return _certs[key]


def rollout(node, dt: float = 1e-3, t_end: float | None = None, *, compiled: bool = True,
            allow_uncertified: bool = False, options: Options | None = None):
    """Integrate a certified node with fixed-step RK4, compiled to C.

    Parameters
    ----------
    node : Primitive, Modulated, Parallel or Sequence
    dt, t_end : step and duration (see `dmp.integrate.rollout`).
    compiled : bool
        False runs CasADi's virtual machine even for a certified node.
    allow_uncertified : bool
        Integrate a node that is not certified anyway: on the virtual machine (it is
        never compiled), with a warning naming what failed.
    options : dmp.certify.Options, optional

    Returns
    -------
    Trajectory

    Raises
    ------
    UncertifiedError
        When the node is not certified and `allow_uncertified` is False.
    """
    if isinstance(node, DMPSystem):
        raise TypeError("dmp.rollout takes a combination node; use dmp.integrate.rollout for a "
                        "built system")
    node = as_node(node, "dmp.rollout")  # a Primitive rolls out as itself
    for name, v in (("dt", dt), ("t_end", t_end)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)
                              or not np.isfinite(v) or v <= 0):
            raise ValueError(f"dmp.rollout: expected {name} > 0, got {v!r}")
    cert = certificate_for(node, options)
    if not cert.certified:
        msg = f"not certified: {cert.reason}"
        if not allow_uncertified:
            raise UncertifiedError(msg)
        warnings.warn(f"cdmp: integrating an uncertified node without compiling it ({msg})",
                      UncertifiedWarning, stacklevel=2)
        compiled = False
    traj = integrate.rollout(node, dt, t_end, compiled=compiled)
    return dataclasses.replace(traj, dims=node_dims(node))


def node_dims(node) -> tuple[str, ...]:
    """The names of a plan's dimensions: its primitives' own, when they all agree."""
    names = {leaf.primitive.dims for leaf in node.leaves()}
    return names.pop() if len(names) == 1 else ()


def reproduction_error(prim, t, y) -> tuple[float, float]:
    """How far a primitive's own unmodulated rollout is from its demonstration.

    Evidence for the user (``cdmp learn`` prints it), not a proof: the rollout runs on
    CasADi's virtual machine without a certificate. A rhythmic primitive is compared
    over its second period (the first holds the transient from the start point).

    Parameters
    ----------
    prim : Primitive
    t : array_like, shape (P,)
    y : array_like, shape (P, n)

    Returns
    -------
    (max, rms) : the position error's largest and root-mean-square norm over the
        demo's samples, as fractions of the demo's extent (its largest range).
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float).reshape(t.size, -1)
    rel = t - t[0]
    dt = float(min(1e-3, np.min(np.diff(t))))
    if prim.kind == "rhythmic":
        period = 2 * np.pi * prim.tau
        rel = np.mod(rel, period) + period
        end = 2 * period
    else:
        end = rel[-1]
    traj = integrate.rollout(prim.modulate(), dt, max(end, dt), compiled=False)
    got = np.column_stack([np.interp(rel, traj.t, traj.y[:, j]) for j in range(y.shape[1])])
    err = np.linalg.norm(got - y, axis=1)
    extent = float(np.ptp(y, axis=0).max()) or 1.0
    return float(err.max() / extent), float(np.sqrt(np.mean(err**2)) / extent)
