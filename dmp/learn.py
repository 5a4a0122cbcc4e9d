"""Imitation learning: fit forcing-term weights to one demonstration (paper Sec. III).

The target forcing term follows from the transformation system solved for F:
``F_target = tau^2 ydd + alpha_z tau yd + alpha_z beta_z (y - g)`` (S = I).
Weights solve ``min ||Phi W - F_target||`` by an SVD-based least-squares solver
(`numpy.linalg.lstsq`), never through an explicit inverse of ``Phi^T Phi``.
"""

from __future__ import annotations

import hashlib

import casadi as ca
import numpy as np

from contraction.errors import InputError
from dmp import basis
from dmp.primitive import KINDS, MAX_MAGNITUDE, Primitive

# A rhythmic demo counts as closed when its last point repeats its first to this
# fraction of its extent.
CLOSED_TOL = 1e-6


def _check_gains(source, alpha_z, beta_z, alpha_s, n_basis, gamma):
    for name, v in (("alpha_z", alpha_z), ("beta_z", beta_z), ("alpha_s", alpha_s),
                    ("gamma", gamma)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or \
                not 0 < v <= MAX_MAGNITUDE:
            raise InputError(source, name, f"expected a number in (0, {MAX_MAGNITUDE:g}], "
                             f"got {v!r}")
    if isinstance(n_basis, bool) or not isinstance(n_basis, int | np.integer) or n_basis < 2:
        raise InputError(source, "n_basis", f"expected an integer >= 2, got {n_basis!r}")


def _check_basis(source, alpha_s, n_basis):
    """The Gaussian basis must be representable: with a large alpha_s the last centres
    crowd towards 0 and their widths ``1/(c_{i+1} - c_i)^2`` overflow."""
    with np.errstate(all="ignore"):
        c, h = basis.gaussian_centres(n_basis, alpha_s)
    if not (np.all(c > 0) and np.all(np.isfinite(h)) and np.all(h < 1e300)):
        raise InputError(source, "alpha_s", f"expected a smaller alpha_s: with {n_basis} basis "
                         f"functions alpha_s = {alpha_s:g} makes the Gaussian basis widths "
                         "overflow")


def _as_demo(source, t, y, n_basis):
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1:
        raise InputError(source, "t", f"expected shape (P,), got {t.shape}")
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] != t.shape[0]:
        raise InputError(source, "y", f"expected shape ({t.shape[0]}, n), got {y.shape}")
    if y.shape[1] < 1:
        raise InputError(source, "y", "expected at least one dimension")
    for name, arr in (("t", t), ("y", y)):
        if not np.all(np.isfinite(arr)):
            raise InputError(source, name, "expected finite numbers, found NaN or inf")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise InputError(source, "t", f"expected strictly increasing time, t[{i + 1}] <= t[{i}]")
    if t.shape[0] < 2 * n_basis:
        raise InputError(source, "t", f"expected at least 2*n_basis = {2 * n_basis} samples, "
                         f"got {t.shape[0]}")
    return t, y


def _derivative(t, y):
    """Second-order finite differences (non-uniform spacing allowed), shape like y."""
    return np.gradient(y, t, axis=0, edge_order=2)


def _periodic_derivative(t, y, period, pad=8):
    """Derivative of one period of a periodic signal: wrap the samples around."""
    tt = np.concatenate([t[-pad:] - period, t, t[:pad] + period])
    yy = np.concatenate([y[-pad:], y, y[:pad]])
    return _derivative(tt, yy)[pad:-pad]


def demo_hash(kind: str, t: np.ndarray, y: np.ndarray) -> str:
    h = hashlib.sha256(kind.encode())
    h.update(np.ascontiguousarray(t, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(y, dtype="<f8").tobytes())
    return h.hexdigest()


def learn(t, y, kind: str = "discrete", alpha_z: float = 100.0, beta_z: float = 25.0,
          alpha_s: float = 1.0, n_basis: int = 50, *, yd=None, ydd=None, period=None,
          gamma: float = 1.0, name: str = "", source: str = "demo",
          dims=None) -> Primitive:
    """Learn a primitive from one demonstration.

    Parameters
    ----------
    t : array_like, shape (P,)
        Strictly increasing sample times.
    y : array_like, shape (P, n)
        Positions.
    kind : {"discrete", "rhythmic"}
    alpha_z, beta_z, alpha_s, n_basis : gains and number of basis functions.
    yd, ydd : array_like, shape (P, n), optional
        Velocities and accelerations; differentiated from y when not given
        (second-order differences; wrapped around the period for rhythmic demos).
    period : float, optional
        Rhythmic only. Without it the demo must be *closed* (last point equals the
        first, as the paper defines it): the period is ``t_P - t_1`` and the
        repeated last sample is dropped. With it the demo is taken as *open*: the
        samples cover ``[t_1, t_1 + period)``; a closed demo whose span equals the
        period is also accepted.
    gamma : float
        Rhythmic only: limit-cycle radius of the Andronov-Hopf oscillator.
    source : str
        Name used in error messages (e.g. the demo file).
    dims : sequence of str, length n, optional
        Names of the dimensions (`dmp.io.demo_dims` reads a CSV demo's header): they
        label trajectory files and plots.

    Returns
    -------
    Primitive
    """
    if kind not in KINDS:
        raise InputError(source, "kind", f"expected one of {list(KINDS)}, got {kind!r}")
    _check_gains(source, alpha_z, beta_z, alpha_s, n_basis, gamma)
    if kind == "discrete":
        _check_basis(source, alpha_s, n_basis)
    t, y = _as_demo(source, t, y, n_basis)
    h = demo_hash(kind, t, y)
    given = {}
    for nm, arr in (("yd", yd), ("ydd", ydd)):
        if arr is not None:
            arr = np.asarray(arr, float).reshape(y.shape) if np.size(arr) == y.size else None
            if arr is None or not np.all(np.isfinite(arr)):
                raise InputError(source, nm, f"expected finite numbers of shape {y.shape}")
            given[nm] = arr
    if kind == "discrete":
        prim = _learn_discrete(t, y, given, alpha_z, beta_z, alpha_s, n_basis)
    else:
        prim = _learn_rhythmic(t, y, given, alpha_z, beta_z, n_basis, period, gamma, source)
    object.__setattr__(prim, "demo_hash", h)
    object.__setattr__(prim, "name", name)
    if dims is not None:
        dims = tuple(str(d) for d in dims)
        if len(dims) != y.shape[1] or len(set(dims)) != len(dims):
            raise InputError(source, "dims", f"expected {y.shape[1]} distinct names, got "
                             f"{list(dims)[:6]}")
        object.__setattr__(prim, "dims", dims)
    return prim


def _target(tau, y, yd, ydd, goal, alpha_z, beta_z):
    return tau**2 * ydd + alpha_z * tau * yd + alpha_z * beta_z * (y - goal)


def _solve(phi, f_target):
    w, *_ = np.linalg.lstsq(phi, f_target, rcond=None)
    return w


def _learn_discrete(t, y, given, alpha_z, beta_z, alpha_s, n_basis):
    tau = float(t[-1] - t[0])
    yd = given.get("yd", _derivative(t, y))
    ydd = given.get("ydd", _derivative(t, yd))
    goal = y[-1].copy()
    s = np.exp(-alpha_s * (t - t[0]) / tau)
    c, h = basis.gaussian_centres(n_basis, alpha_s)
    sym = ca.SX.sym("s")
    phi = basis.evaluate(basis.gaussian_features(sym, c, h), [sym], [s])
    w = _solve(phi, _target(tau, y, yd, ydd, goal, alpha_z, beta_z))
    return Primitive("discrete", w, tau, y[0].copy(), yd[0].copy(), goal,
                     alpha_z=float(alpha_z), beta_z=float(beta_z), alpha_s=float(alpha_s))


def _learn_rhythmic(t, y, given, alpha_z, beta_z, n_basis, period, gamma, source):
    extent = max(float(np.ptp(y, axis=0).max()), 1e-300)
    closed = np.linalg.norm(y[-1] - y[0]) <= CLOSED_TOL * extent
    span = float(t[-1] - t[0])
    if period is None:
        if not closed:
            raise InputError(source, "y", "rhythmic demo is not closed (last point differs from "
                             "the first): give its period to learn it as an open sample")
        period = span
    else:
        if isinstance(period, bool) or not np.isfinite(period) or period <= 0:
            raise InputError(source, "period", f"expected a number > 0, got {period!r}")
        period = float(period)
        if span > period * (1 + 1e-9):
            raise InputError(source, "period", f"expected a period >= the demo span {span:g}, "
                             f"got {period:g}")
        closed = closed and abs(span - period) <= 1e-9 * period
    if closed:  # the last sample repeats the first: one period is t[:-1]
        t, y = t[:-1], y[:-1]
        given = {k: v[:-1] for k, v in given.items()}
    tau = period / (2.0 * np.pi)
    yd = given.get("yd", _periodic_derivative(t, y, period))
    ydd = given.get("ydd", _periodic_derivative(t, yd, period))
    # mean over the period by the trapezoid rule on the closed curve (exact for uniform sampling)
    tc = np.append(t, t[0] + period)
    yc = np.vstack([y, y[:1]])
    goal = np.trapezoid(yc, tc, axis=0) / period
    phase = 2.0 * np.pi * (t - t[0]) / period
    c, h = basis.von_mises_centres(n_basis)
    x1, x2 = ca.SX.sym("x1"), ca.SX.sym("x2")
    phi = basis.evaluate(basis.von_mises_features(x1, x2, c, h), [x1, x2],
                         [gamma * np.cos(phase), gamma * np.sin(phase)])
    w = _solve(phi, _target(tau, y, yd, ydd, goal, alpha_z, beta_z))
    return Primitive("rhythmic", w, tau, y[0].copy(), yd[0].copy(), goal,
                     alpha_z=float(alpha_z), beta_z=float(beta_z), gamma=float(gamma))
