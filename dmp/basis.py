"""Basis functions of the forcing terms (paper Sec. III-A and III-B).

Each basis is built once as a CasADi SX expression; learning evaluates the very
same graph numerically, so the weights are fitted to exactly what is rolled out.
"""

from __future__ import annotations

import functools

import casadi as ca
import mpmath  # sympy's own dependency
import numpy as np


@functools.lru_cache(maxsize=1024)
def _correctly_rounded(fn: str, x: float) -> float:
    # The basis constants enter the built graph, whose hash binds a certificate; libm's
    # and numpy's exp/cos/sin differ in the last bit between CPUs (numpy's AVX-512 exp
    # from its AVX2 one), the value correctly rounded from 200 bits does not.
    with mpmath.workprec(200):
        return float(getattr(mpmath, fn)(mpmath.mpf(x)))


def correctly_rounded(fn: str, x: np.ndarray) -> np.ndarray:
    """``fn`` (exp, cos or sin) of every element, correctly rounded: the same on every machine."""
    return np.array([_correctly_rounded(fn, float(v)) for v in np.asarray(x, float).ravel()]
                    ).reshape(np.shape(x))


def gaussian_centres(n_basis: int, alpha_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres and widths of the discrete (Gaussian) basis.

    ``c_i = exp(-alpha_s (i-1)/(N-1))`` spreads the centres evenly in time over the
    demonstration (the phase decays exponentially); ``h_i = 1/(c_{i+1}-c_i)^2`` and
    ``h_N = h_{N-1}`` make neighbours overlap by the same amount.

    Returns
    -------
    c, h : ndarray, shape (N,)
    """
    if n_basis < 2:
        raise ValueError("n_basis must be >= 2")
    c = correctly_rounded("exp", -alpha_s * np.arange(n_basis) / (n_basis - 1))
    h = np.empty(n_basis)
    h[:-1] = 1.0 / np.diff(c) ** 2
    h[-1] = h[-2]
    return c, h


def von_mises_centres(n_basis: int) -> tuple[np.ndarray, np.ndarray]:
    """Centres and widths of the rhythmic (von Mises) basis.

    The paper writes ``c_i = 2 pi (i-1)/(N-1)``, which puts the first and the last
    centre at the same phase (0 and 2 pi) and leaves one basis redundant. We use
    ``c_i = 2 pi (i-1)/N``: N distinct, evenly spaced centres on the circle.
    Widths ``h_i = 2.5 N`` as in the paper.

    Returns
    -------
    c, h : ndarray, shape (N,)
    """
    if n_basis < 2:
        raise ValueError("n_basis must be >= 2")
    c = 2.0 * np.pi * np.arange(n_basis) / n_basis
    return c, np.full(n_basis, 2.5 * n_basis)


def gaussian_features(s: ca.SX, c: np.ndarray, h: np.ndarray) -> ca.SX:
    """Discrete features ``s * psi_i(s) / sum_j psi_j(s)``, shape (N, 1).

    ``psi_i = exp(-h_i (s - c_i)^2)``. For small s every psi underflows to 0 in
    double precision (h reaches ~1e4), so the ratio is formed after subtracting
    the largest exponent: mathematically identical, numerically safe.
    """
    a = -ca.DM(h) * (s - ca.DM(c)) ** 2
    e = ca.exp(a - ca.mmax(a))
    return s * e / ca.sum1(e)


def gaussian_features_unshifted(s: ca.SX, c: np.ndarray, h: np.ndarray) -> ca.SX:
    """`gaussian_features` without the max shift, shape (N, 1): the same real function.

    For interval proofs (`dmp.compose.build(..., form="interval")`). The shift is a
    nonsmooth function of s whose derivative cancels only algebraically, which
    interval arithmetic cannot see: the Jacobian of the shifted graph encloses to
    NaN where two exponents tie. Arb balls do not underflow, so no shift is needed
    there; in double precision this form underflows (0/0) for s far below every
    centre, which only removes such points from the solver's samples.
    """
    e = ca.exp(-ca.DM(h) * (s - ca.DM(c)) ** 2)
    return s * e / ca.sum1(e)


def von_mises_features_of_angle(phi: ca.SX, c: np.ndarray, h: np.ndarray) -> ca.SX:
    """`von_mises_features` as a function of the phase angle phi itself, shape (N, 1).

    The same values as at any state ``(r cos phi, r sin phi)``: the features do not
    depend on r. Used where the phase is a clock (`dmp.compose.build(...,
    form="interval")`).
    """
    e = ca.exp(ca.DM(h) * (ca.cos(phi - ca.DM(c)) - 1.0))
    return e / ca.sum1(e)


def unit_vector(x1: ca.SX, x2: ca.SX) -> ca.SX:
    """``(x1, x2) / r``, the oscillator's phase as the point (cos phi, sin phi), shape (2, 1).

    Homogeneous of degree 0 in (x1, x2): it does not change with the radius. That is
    what makes the coupling from an oscillator's radius to its forcing zero
    (`dmp.structure.structure_checks` verifies that the forcing reads the oscillator
    only through this expression).
    """
    r = ca.sqrt(x1**2 + x2**2)
    return ca.vertcat(x1 / r, x2 / r)


def von_mises_cos_sin(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of the von Mises centres, correctly rounded: the graph's constants."""
    return correctly_rounded("cos", c), correctly_rounded("sin", c)


def von_mises_features_of_unit(u1: ca.SX, u2: ca.SX, c: np.ndarray, h: np.ndarray) -> ca.SX:
    """`von_mises_features` at the phase given as the unit vector (cos phi, sin phi)."""
    cos_c, sin_c = von_mises_cos_sin(c)
    cosd = u1 * ca.DM(cos_c) + u2 * ca.DM(sin_c)
    e = ca.exp(ca.DM(h) * (cosd - 1.0))
    return e / ca.sum1(e)


def von_mises_features(x1: ca.SX, x2: ca.SX, c: np.ndarray, h: np.ndarray) -> ca.SX:
    """Rhythmic features ``psi_i(phi) / sum_j psi_j(phi)``, shape (N, 1).

    ``psi_i = exp(h_i (cos(phi - c_i) - 1))`` with the phase phi of the oscillator
    state (x1, x2). We use ``cos(phi - c) = (x1/r) cos c + (x2/r) sin c`` instead of
    ``atan2``: the same value, but smooth in the state (no branch cut at 2 pi),
    which the verifier's Jacobians need.
    """
    u = unit_vector(x1, x2)
    return von_mises_features_of_unit(u[0], u[1], c, h)


def evaluate(features: ca.SX, inputs: list[ca.SX], values: list[np.ndarray]) -> np.ndarray:
    """Evaluate a feature column at P points.

    Parameters
    ----------
    features : SX, shape (N, 1)
    inputs : list of SX scalars the features depend on
    values : list of ndarray, each shape (P,)

    Returns
    -------
    ndarray, shape (P, N)
    """
    fn = ca.Function("features", inputs, [features])
    P = len(values[0])
    out = fn.map(P)(*[np.asarray(v, float).reshape(1, P) for v in values])
    return np.asarray(out).T
