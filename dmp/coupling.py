"""Rigorous bounds on how strongly a forcing term reacts to its phase.

The hierarchical combination theorem needs ``sup ||dF/dphase||`` over the phase
region. Interval arithmetic run on the graph of a normalised basis loses
everything to dependency (every exponent depends on the phase), so we bound the
structure instead, in arb (ball) arithmetic over small cells of the phase:

    F = sum_i w_i q_i,   q_i = e^{a_i} / sum_j e^{a_j}   (normalised basis)
    dq_i/dphase = q_i (a_i' - abar'),   abar' = sum_j q_j a_j'

and on a cell, for any reference basis k, ``q_i <= exp(max_cell (a_i - a_k))``
(the denominator is at least ``e^{a_k}``). Each factor is enclosed rigorously;
the triangle inequality gives ``||dF|| <= sum_i ||w_i|| q_i |...|``.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from flint import arb

from contraction import float_intervals as fi
from contraction.errors import BeyondRange
from contraction.exact import sqrt_up
from contraction.float_intervals import down, point, up
from dmp import basis

DEFAULT_CELLS = 500


def _iv(lo: float, hi: float) -> arb:
    """arb ball containing [lo, hi] (endpoints are exact binary floats)."""
    return arb(lo).union(arb(hi))


def _upper(x: arb) -> float:
    """A float >= every point of the ball x."""
    return math.nextafter(float(x.mid() + x.rad()), math.inf)


def _q_upper(diffs: list[arb]) -> list[arb]:
    """Upper bounds of the normalised weights ``q_i = e^{a_i} / sum_j e^{a_j}`` on a cell.

    `diffs[i]` encloses ``a_i - a_k`` for one reference basis k; since the
    denominator is at least ``e^{a_k}``, ``q_i <= min(1, exp(sup(a_i - a_k)))``.
    """
    out = []
    for d in diffs:
        ub = _upper(d)
        out.append(arb(1) if ub >= 0 else arb(ub).exp())
    return out


def discrete_coupling_bound_arb(weights: np.ndarray, alpha_s: float,
                                cells: int = DEFAULT_CELLS,
                                s_range: tuple[float, float] = (0.0, 1.0)) -> Fraction:
    """`discrete_coupling_bound` computed cell by cell in arb ball arithmetic: the
    reference the vectorised version is tested against (about 50 times slower).

    Rigorous upper bound of ``sup_s ||dF/ds||_2`` for the discrete forcing term.

    ``F(s) = s sum_i w_i q_i(s)``, ``dF/ds = sum_i w_i q_i (1 + s (a_i' - abar'))`` with
    ``a_i = -h_i (s - c_i)^2``.

    Parameters
    ----------
    weights : ndarray, shape (N, n)
    alpha_s : float
    cells : int
        Number of equal cells of `s_range` (more: tighter, slower).

    Returns
    -------
    Fraction  (an upper bound, rounded up)
    """
    c, h = basis.gaussian_centres(weights.shape[0], alpha_s)
    wn = [arb(_upper_norm(w)) for w in weights]
    dw = _weight_differences(weights)
    wmax = max(float(v.mid() + v.rad()) for v in wn)  # sum_i q_i = 1
    edges = np.linspace(s_range[0], s_range[1], cells + 1)
    best = 0.0
    for s0, s1 in zip(edges[:-1], edges[1:], strict=True):
        s = _iv(s0, s1)
        mid = 0.5 * (s0 + s1)
        k = int(np.argmin(np.abs(c - mid)))
        # a_i - a_k = h_k (s - c_k)^2 - h_i (s - c_i)^2, enclosed as a quadratic in s
        diffs = [_quad_diff(h[k], c[k], h[i], c[i], s0, s1) for i in range(len(c))]
        q = _q_upper(diffs)
        da = [abs(-2 * arb(h[i]) * (s - arb(c[i]))) for i in range(len(c))]
        dbar = sum((qi * dai for qi, dai in zip(q, da, strict=True)), arb(0))
        # F/s = sum_i w_i q_i and, because sum_i q_i (a_i' - abar') = 0, the other
        # part equals sum_i (w_i - w_k) q_i (a_i' - abar'): near bases have near
        # weights, so this keeps the cancellation the triangle inequality would lose
        part0 = min(_upper(sum((wn[i] * q[i] for i in range(len(c))), arb(0))), wmax)
        part1 = sum((dw[k][i] * q[i] * (da[i] + dbar) for i in range(len(c))), arb(0))
        total = arb(part0) + abs(s) * part1
        best = max(best, _upper(total))
    if not math.isfinite(best):
        raise BeyondRange("the phase coupling bound is beyond the float range (weights or "
                          "alpha_s too large)")
    return _round_up(best)


def discrete_coupling_bound(weights: np.ndarray, alpha_s: float, cells: int = DEFAULT_CELLS,
                            s_range: tuple[float, float] = (0.0, 1.0)) -> Fraction:
    """Rigorous upper bound of ``sup_s ||dF/ds||_2`` for the discrete forcing term.

    The bound of `discrete_coupling_bound_arb` (same cells, same reference basis per
    cell, same formula), computed for all cells and bases at once with float arrays
    rounded outward (`contraction.float_intervals`): every float operation is moved one
    float away from the exact result, exp is bounded without trusting libm, and sums of
    nonnegative terms carry their worst-case rounding. Slightly looser than arb's
    (relative ~1e-4 from the exp bound), about 50 times faster.

    Parameters
    ----------
    weights : ndarray, shape (N, n)
    alpha_s : float
    cells : int
        Number of equal cells of `s_range` (more: tighter, slower).

    Returns
    -------
    Fraction  (an upper bound, rounded up)
    """
    w = np.asarray(weights, float)
    c, h = basis.gaussian_centres(w.shape[0], alpha_s)
    edges = np.linspace(s_range[0], s_range[1], cells + 1)
    ref, q, da = gaussian_cells(c, h, edges[:-1], edges[1:])
    dbar = fi.sum_upper(up(q * da), axis=1)[:, None]
    wn = _norms_upper(w)  # (N,)
    part0 = np.minimum(fi.sum_upper(up(wn[None, :] * q), axis=1), wn.max())
    dw = _pair_norms_upper(w)[ref]  # (cells, N): ||w_i - w_k||
    part1 = fi.sum_upper(up(up(dw * q) * up(da + dbar)), axis=1)
    smax = np.maximum(np.abs(edges[:-1]), np.abs(edges[1:]))
    total = up(part0 + up(smax * part1))
    best = float(total.max(initial=0.0))
    if not math.isfinite(best):
        raise BeyondRange("the phase coupling bound is beyond the float range (weights or "
                          "alpha_s too large)")
    return _round_up(best)


def gaussian_cells(c: np.ndarray, h: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Per cell of the phase, rigorous upper bounds of the normalised Gaussian basis and of
    its exponents' slopes.

    Parameters
    ----------
    c, h : ndarray, shape (N,)
        Centres and widths (`dmp.basis.gaussian_centres`), ``a_i = -h_i (s - c_i)^2``.
    lo, hi : ndarray, shape (C,)
        The cells ``[lo, hi]`` (floats, exact).

    Returns
    -------
    ref : ndarray of int, shape (C,)
        The reference basis k of each cell (nearest centre).
    q : ndarray, shape (C, N)
        ``q_i <= min(1, exp(sup_cell (a_i - a_k)))``.
    da : ndarray, shape (C, N)
        ``|a_i'| = |2 h_i (s - c_i)|`` bounded over the cell.
    """
    s0, s1 = lo[:, None], hi[:, None]  # (cells, 1): the cells, exactly
    ref = np.argmin(np.abs(c[None, :] - 0.5 * (s0 + s1)), axis=1)  # basis k per cell
    hk, ck = point(h[ref][:, None]), point(c[ref][:, None])  # (cells, 1)
    hi, ci = point(h[None, :]), point(c[None, :])  # (1, N)
    # a_i - a_k = A s^2 + B s + C, A = h_k - h_i, B = 2 (h_i c_i - h_k c_k),
    # C = h_k c_k^2 - h_i c_i^2: an upper bound over the cell
    A = fi.sub(hk, hi)
    B = fi.mul(point(2.0), fi.sub(fi.mul(hi, ci), fi.mul(hk, ck)))
    C = fi.sub(fi.mul(hk, fi.sq(ck)), fi.mul(hi, fi.sq(ci)))

    def quad_upper(s):
        return fi.add(fi.add(fi.mul(A, fi.sq(s)), fi.mul(B, s)), C)[1]

    ends = np.maximum(quad_upper(point(s0)), quad_upper(point(s1)))
    cell = (np.broadcast_to(s0, A[0].shape), np.broadcast_to(s1, A[0].shape))
    convex = A[0] >= 0  # certainly: the maximum is at an end of the cell (A = 0: linear)
    concave = A[1] < 0  # certainly: at the vertex if the slope changes sign in the cell
    slope0 = fi.add(fi.mul(fi.mul(point(2.0), A), point(s0)), B)
    slope1 = fi.add(fi.mul(fi.mul(point(2.0), A), point(s1)), B)
    vertex_in = ~((slope0[1] < 0) | (slope1[0] > 0))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # C - B^2/(4A) = C + B^2/(4|A|) with |A| >= -A[1] > 0 (used only where concave)
        b2 = fi.sq(B)[1]
        vertex = up(C[1] + up(b2 / down(4.0 * -A[1])))
    natural = quad_upper(cell)  # A may vanish: the plain enclosure on the cell
    diff_up = np.where(convex, ends,
                       np.where(concave, np.where(vertex_in, np.maximum(ends, vertex), ends),
                                natural))
    diff_up = np.where(np.isfinite(diff_up), diff_up, np.inf)
    q = np.minimum(1.0, fi.exp_upper(np.minimum(diff_up, 0.0)))
    q = np.where(diff_up >= 0, 1.0, q)  # q_i <= min(1, exp(sup(a_i - a_k)))
    # |a_i'| = |2 h_i (s - c_i)| <= 2 h_i max(|s0 - c_i|, |s1 - c_i|)
    dist = np.maximum(np.abs(fi.sub(point(s0), ci)[0]), np.abs(fi.sub(point(s0), ci)[1]))
    dist = np.maximum(dist, np.maximum(np.abs(fi.sub(point(s1), ci)[0]),
                                       np.abs(fi.sub(point(s1), ci)[1])))
    da = up(up(2.0 * h[None, :]) * dist)
    return ref, q, da


def _norms_upper(w: np.ndarray) -> np.ndarray:
    """Upper bounds of the Euclidean norms of the rows of w, shape (N,)."""
    return up(np.sqrt(fi.sum_upper(fi.sq(point(w))[1], axis=1)))


def _pair_norms_upper(w: np.ndarray) -> np.ndarray:
    """Upper bounds of ``||w_i - w_k||_2`` for all pairs, shape (N, N) (row k, column i)."""
    d = fi.sub(point(w[None, :, :]), point(w[:, None, :]))
    return up(np.sqrt(fi.sum_upper(fi.sq(d)[1], axis=2)))


def _quad_diff(hk, ck, hi, ci, s0, s1) -> arb:
    """Enclosure of ``hk (s-ck)^2 - hi (s-ci)^2`` for s in [s0, s1].

    A quadratic ``A s^2 + B s + C`` takes its extremes on a cell at the endpoints
    or, when the vertex ``-B/(2A)`` may lie in the cell, at ``C - B^2/(4A)``.
    """
    A = arb(hk) - arb(hi)
    B = 2 * (arb(hi) * arb(ci) - arb(hk) * arb(ck))
    C = arb(hk) * arb(ck) ** 2 - arb(hi) * arb(ci) ** 2
    out = A * arb(s0) ** 2 + B * arb(s0) + C
    out = out.union(A * arb(s1) ** 2 + B * arb(s1) + C)
    if A == 0:
        return out
    if 0 in A:  # near-linear: plain interval evaluation, looser but sound
        s = _iv(s0, s1)
        return out.union(A * s * s + B * s + C)
    v = -B / (2 * A)
    if v.overlaps(_iv(s0, s1)):
        out = out.union(C - B * B / (4 * A))
    return out


def _weight_differences(weights) -> list[list[arb]]:
    """``||w_i - w_k||_2`` upper bounds for all pairs, shape (N, N) as arb."""
    n = weights.shape[0]
    return [[arb(_upper_norm_diff(weights[i], weights[k])) for i in range(n)] for k in range(n)]


def _upper_norm_diff(a, b) -> float:
    s = arb(0)
    for u, v in zip(np.asarray(a, float), np.asarray(b, float), strict=True):
        s += (arb(float(u)) - arb(float(v))) ** 2
    return _upper(s.sqrt())


def _upper_norm(w) -> float:
    """Float upper bound of the Euclidean norm of a float vector."""
    s = arb(0)
    for v in np.asarray(w, float):
        s += arb(float(v)) ** 2
    return _upper(s.sqrt())


def _round_up(x: float) -> Fraction:
    return Fraction(math.nextafter(float(x), math.inf))


def rotation_norm_bound(R) -> Fraction:
    """Rigorous upper bound of the spectral norm of a (nearly) orthonormal matrix.

    Rotations are accepted to 1e-9, so ``||R||_2`` may exceed 1 by about that much:
    ``||R||_2^2 = lambda_max(R^T R)`` is bounded by the largest absolute row sum of
    ``R^T R``, computed exactly from the float entries (Gershgorin).
    """
    r = [[Fraction(float(v)) for v in row] for row in np.asarray(R, float)]
    n = len(r)
    g = [[sum(r[k][i] * r[k][j] for k in range(n)) for j in range(n)] for i in range(n)]
    bound2 = max(sum(abs(v) for v in row) for row in g)
    return Fraction(1) if bound2 <= 1 else sqrt_up(bound2)


def retimed_coupling(coupling: Fraction, coef) -> Fraction:
    """Bound of ``||d u_l / d(y_l, z_l, phase)||_2`` for a re-timed leaf's input to the
    shared system, ``u_l = c_p p_l + c_y y_l + c_z z_l`` (`dmp.compose.retiming`):
    ``||[c_y I, c_z I, c_p dp_l/dphase]|| <= sqrt(c_y^2 + c_z^2 + c_p^2 coupling^2)``
    (the squared norm of a block row is at most the sum of its blocks'), with the
    coefficients the exact values of the graph's float constants."""
    c_p, c_y, c_z = (Fraction(float(c)) for c in coef)
    coupling = Fraction(coupling)
    return sqrt_up(c_y * c_y + c_z * c_z + c_p * c_p * coupling * coupling)

