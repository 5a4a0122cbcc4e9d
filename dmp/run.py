"""Certified-only rollout: compile and integrate a node only when it is proven."""

from __future__ import annotations

import dataclasses
import math
import numbers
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


def rollout(node, dt: float = 1e-3, t_end: float | None = None, push=None, *,
            compiled: bool = True, allow_uncertified: bool = False,
            options: Options | None = None):
    """Integrate a certified node with fixed-step RK4, compiled to C.

    Parameters
    ----------
    node : Primitive, Modulated, Parallel or Sequence
    dt, t_end : step and duration (see `dmp.integrate.rollout`).
    push : (t_push, dy, dyd), optional
        Bump the robot during the rollout: at the sample ``k = t_push / dt`` (t_push must be
        a time of the step grid, a multiple of dt to 1e-9 of a step, with 0 <= t_push <=
        t_end) the position changes by dy and the velocity dy/dt by dyd (each n numbers, or
        one number for every dimension), so z changes by ``tau dyd``; the phases and every
        re-timed leaf's own transformation system are unchanged. Sample k holds the pushed
        state and the rollout continues from it (`pushed`).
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
    if push is not None:
        if t_end is None:
            t_end = integrate.default_duration(node)
        push = push_arguments(push, node.n_dims, dt, max(1, round(t_end / dt)))
    cert = certificate_for(node, options)
    if not cert.certified:
        msg = f"not certified: {cert.reason}"
        if not allow_uncertified:
            raise UncertifiedError(msg)
        warnings.warn(f"cdmp: integrating an uncertified node without compiling it ({msg})",
                      UncertifiedWarning, stacklevel=2)
        compiled = False
    traj = integrate.rollout(node, dt, t_end, compiled=compiled)
    if push is not None:
        from dmp.compose import shared_constants, transformation_tau

        traj = pushed(traj, *push, dt, *shared_constants(node), transformation_tau(node))
    return dataclasses.replace(traj, dims=node_dims(node))


#: How far from the step grid a push time may be, in steps.
PUSH_GRID_TOL = 1e-9


def push_arguments(push, n: int, dt: float, n_steps: int) -> tuple[int, np.ndarray, np.ndarray]:
    """Validate ``push = (t_push, dy, dyd)`` of an n-dimensional rollout of n_steps steps.

    Returns (k, dy (n,), dyd (n,)): the sample that holds the pushed state. Raises TypeError
    or ValueError (one line, naming what was expected).
    """
    if isinstance(push, str | bytes | dict) or not hasattr(push, "__len__") or len(push) != 3:
        raise TypeError(f"dmp.rollout: expected push = (t_push, dy, dyd), got {push!r:.80}")
    t_push, dy, dyd = push
    if isinstance(t_push, bool) or not isinstance(t_push, numbers.Real) \
            or not math.isfinite(t_push):
        raise ValueError(f"dmp.rollout: expected push's t_push to be a finite time in s, got "
                         f"{t_push!r:.40}")
    steps = float(t_push) / dt
    k = round(steps)
    if abs(steps - k) > PUSH_GRID_TOL:
        lo = math.floor(steps)
        raise ValueError(f"dmp.rollout: expected push's t_push on the step grid (a multiple of "
                         f"dt = {dt:g}), got {t_push!r}; the nearest are {lo * dt:.12g} and "
                         f"{(lo + 1) * dt:.12g}")
    if not 0 <= k <= n_steps:
        raise ValueError(f"dmp.rollout: expected push's t_push in [0, t_end = "
                         f"{n_steps * dt:.12g}], got {t_push!r}")
    return k, _vector("dmp.rollout", "push's dy", dy, n), _vector("dmp.rollout", "push's dyd",
                                                                 dyd, n)


def _vector(where: str, name: str, v, n: int) -> np.ndarray:
    """`v` as n finite floats (one number stands for all n); TypeError / ValueError else."""
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{where}: expected {name} as {n} numbers, got {v!r:.60}") from None
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{where}: expected {name} of shape ({n},), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: expected {name} to be finite, got {a.tolist()}")
    return a


def pushed(traj, k: int, dy: np.ndarray, dyd: np.ndarray, dt: float, alpha_z: float,
           beta_z: float, tau: float):
    """`traj` (a rollout, every state) with the push (dy, dyd) applied at sample k.

    A push changes (y, z) by (dy, tau dyd) and nothing else; no phase and no re-timed leaf's
    own transformation system reads (y, z), and the shared system is linear in them
    (`dmp.structure.structure_checks` proves both on the graph of every certified node), so
    one RK4 step maps the pushed state to the unpushed one plus ``R`` times the deviation,
    with R the RK4 step matrix of ``tau dy = z, tau dz = -alpha_z beta_z y - alpha_z z`` per
    dimension (`dmp.openloop.linear_step`): the pushed rollout is the unpushed one plus
    ``R^(j - k) (dy, tau dyd)`` at every sample j >= k. That is RK4 restarted from the
    pushed state, in exact arithmetic; in floats it agrees with it to rounding
    (tests/test_push.py, against `dmp.Runner` restarted with `set_state`), and it keeps
    every fast path of the unpushed rollout (the open loop, the memos).
    """
    from dmp.openloop import linear_step

    n = dy.size
    X = traj.x.copy()
    R = linear_step(alpha_z, beta_z, tau, dt)[0]
    # the deviation at samples k, k+1, ... block by block: R^i (i < B) times its value at the
    # block's start (bounded memory for any length)
    P = step_matrix_powers(R, min(PUSH_BLOCK, X.shape[0] - k) - 1)
    RB = P[-1] @ R  # R^B
    v = np.vstack([dy, tau * dyd])  # (2, n)
    for j in range(k, X.shape[0], P.shape[0]):
        m = min(P.shape[0], X.shape[0] - j)
        dev = P[:m] @ v  # (m, 2, n)
        X[j:j + m, :n] += dev[:, 0, :]
        X[j:j + m, n:2 * n] += dev[:, 1, :]
        v = RB @ v
    return dataclasses.replace(traj, y=X[:, :n], yd=X[:, n:2 * n] / tau, x=X)


PUSH_BLOCK = 4096  # samples per block of `pushed`


def step_matrix_powers(R: np.ndarray, m: int) -> np.ndarray:
    """``R^0, R^1, ..., R^m`` of a square matrix R, shape (m + 1, d, d), by doubling
    (log2 m products: each power is a product of at most that many factors)."""
    d = R.shape[0]
    P = np.empty((m + 1, d, d))
    P[0] = np.eye(d)
    have, Rh = 1, R.copy()  # P[:have] filled, Rh = R^have
    while have <= m:
        take = min(have, m + 1 - have)
        P[have:have + take] = P[:take] @ Rh
        have += take
        Rh = Rh @ Rh
    return P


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
    err = np.linalg.norm(at_demo_times(prim, t) - y, axis=1)
    extent = float(np.ptp(y, axis=0).max()) or 1.0
    return float(err.max() / extent), float(np.sqrt(np.mean(err**2)) / extent)


def at_demo_times(prim, t) -> np.ndarray:
    """The primitive's own unmodulated rollout (virtual machine) at the demo's sample
    times t (P,), shape (P, n); a rhythmic one over its second period."""
    rel = t - t[0]
    dt = float(min(1e-3, np.min(np.diff(t))))
    if prim.kind == "rhythmic":
        period = 2 * np.pi * prim.tau
        rel = np.mod(rel, period) + period
        end = 2 * period
    else:
        end = rel[-1]
    traj = integrate.rollout(prim.modulate(), dt, max(end, dt), compiled=False)
    return np.column_stack([np.interp(rel, traj.t, traj.y[:, j])
                            for j in range(traj.y.shape[1])])
