"""Tight rigorous bounds of a forcing term's slope, ``sup ||dF/dtheta||_2``, by Taylor
forms on cells of the phase.

`dmp.coupling.discrete_coupling_bound` bounds the slope on each cell by the triangle
inequality over the bases: sound, and about 8 times the true supremum (measured on the
shipped primitives), which the phase envelope of a plan (how far a delay moves the
position, `dmp.phase_envelope`) cannot afford. Here F' and F'' are enclosed tightly at
the midpoint m of each cell, where every quantity is a point and outward-rounded float
intervals lose only rounding, and the cell adds a loose bound of the third derivative
times r^2/2 (r the cell's half width):

    ||F'(theta)|| <= max_{t = +-r} ||F'(m) + t F''(m)|| + r^2/2 sup_cell ||F^(3)||

(the middle norm is convex in t). Cells whose bound is not yet within `SLOPE_TOLERANCE`
of the largest midpoint value are split, so the bound ends within about that fraction of
the supremum.

Both forcing terms are ``F = mu(theta) sum_i w_i q_i``, ``q_i = e^{a_i} / sum_j e^{a_j}``:

    discrete  theta = s in [0, 1],  mu = s,  a_i = -h_i (s - c_i)^2
    rhythmic  theta = phi (angle),   mu = 1,  a_i = h_i (C_i cos phi + S_i sin phi - 1)

with the graph's own float constants (C_i, S_i are the correctly rounded cos and sin of
the centres, `dmp.basis.von_mises_cos_sin`). Write d1, d2, d3 for the derivatives of
a_i, ``<v> = sum_j q_j v_j``, ``c1 = d1 - <d1>``, ``c2 = d2 - <c1 d1 + d2>``. Then
``q_i' = q_i c1_i``, ``c1' = c2``, ``c2' = d3 - <c1^2 d1 + c2 d1 + 2 c1 d2 + d3>``,
mu'' = 0, and d3 = 0 (discrete) or -d1 (rhythmic), so

    F'     = sum_i w_i q_i (mu' + mu c1_i)
    F''    = sum_i w_i q_i B_i,                 B = 2 mu' c1 + mu (c1^2 + c2)
    F^(3)  = sum_i (w_i - w_k) q_i (c1_i B_i + B_i'),
             B' = 2 mu' c2 + mu' (c1^2 + c2) + mu (2 c1 c2 + c2')

(the last bracket has q-mean zero, being the derivative of <B> = 0, so any reference
weight w_k may be subtracted; the nearest basis's keeps the cancellation the triangle
inequality would lose).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from flint import arb

from contraction import float_intervals as fi
from contraction.errors import BeyondRange
from contraction.float_intervals import point, up
from dmp import basis
from dmp.coupling import _pair_norms_upper, gaussian_cells

#: Cells the phase is first cut into, how many parts a cell is split into when its bound
#: is not yet within `SLOPE_TOLERANCE` of the largest midpoint value, and how often.
START_CELLS, SPLIT, MAX_LEVELS = 256, 4, 10
SLOPE_TOLERANCE = 2e-2
#: At most this many cell evaluations in all: where the Taylor form's third-derivative
#: bound stays huge (Gaussian widths spanning many orders of magnitude, alpha_s large
#: against n_basis) splitting would not end; the cells left are then taken as they are,
#: and a discrete slope is capped by the triangle-inequality bound (both rigorous).
MAX_CELL_EVALUATIONS = 100_000
#: The rhythmic phase is covered on [0, PERIOD_COVER] >= 2 pi (everything is 2 pi-periodic).
PERIOD_COVER = 6.2832


def forcing_slope_bound(kind: str, weights: np.ndarray, alpha_s: float = 1.0) -> Fraction:
    """Rigorous upper bound of ``sup_theta ||dF/dtheta||_2`` over the whole phase.

    Every cell's bound is rigorous; splitting only tightens, so the result is within
    about `SLOPE_TOLERANCE` of the true supremum unless `MAX_LEVELS` runs out.

    Parameters
    ----------
    kind : {"discrete", "rhythmic"}
        theta is the phase s in [0, 1], or the oscillator's angle phi (all of it).
    weights : ndarray, shape (N, n)
    alpha_s : float
        The discrete basis's (its centres depend on it); ignored for rhythmic.

    Returns
    -------
    Fraction  (an upper bound, rounded up)
    """
    w = np.asarray(weights, float)
    if kind not in ("discrete", "rhythmic"):
        raise ValueError(f"unknown forcing kind {kind!r}")
    end = 1.0 if kind == "discrete" else PERIOD_COVER
    edges = np.linspace(0.0, end, START_CELLS + 1)
    lo, hi = edges[:-1], edges[1:]
    best, target, spent = 0.0, 0.0, 0
    for level in range(MAX_LEVELS + 1):
        bound, at_mid = _cell_bounds(kind, w, alpha_s, lo, hi)
        spent += len(lo)
        target = max(target, float(at_mid.max()))
        split = bound > target * (1.0 + SLOPE_TOLERANCE)
        if level == MAX_LEVELS or spent + SPLIT * int(split.sum()) > MAX_CELL_EVALUATIONS:
            split[:] = False
        best = max(best, float(bound[~split].max(initial=0.0)))
        if not split.any():
            break
        lo, hi = _split(lo[split], hi[split])
    if kind == "discrete":
        from dmp.coupling import discrete_coupling_bound

        best = min(best, float(discrete_coupling_bound(w, alpha_s)))
    if not math.isfinite(best):
        raise BeyondRange("the forcing slope bound is beyond the float range")
    return Fraction(math.nextafter(best, math.inf))


def forcing_sup_bound(kind: str, weights: np.ndarray, alpha_s: float = 1.0,
                      cells: int = 4096) -> Fraction:
    """Rigorous upper bound of ``sup_theta ||F(theta)||_2`` over the whole phase: the value
    enclosed at each cell's midpoint plus the cell's half width times
    `forcing_slope_bound` (mean value theorem).

    Parameters and return as `forcing_slope_bound`.
    """
    w = np.asarray(weights, float)
    if kind not in ("discrete", "rhythmic"):
        raise ValueError(f"unknown forcing kind {kind!r}")
    slope = float(forcing_slope_bound(kind, w, alpha_s))
    edges = np.linspace(0.0, 1.0 if kind == "discrete" else PERIOD_COVER, cells + 1)
    mid, rad = _midpoints(edges[:-1], edges[1:])
    if kind == "discrete":
        c, h = basis.gaussian_centres(w.shape[0], alpha_s)
        a = _gaussian_at(c, h, mid)[0]
        mu = point(mid[:, None])
    else:
        c, h = basis.von_mises_centres(w.shape[0])
        cos_c, sin_c = basis.von_mises_cos_sin(c)
        a = _von_mises_at(cos_c, sin_c, h, *_cos_sin(mid))[0]
        mu = point(np.ones((len(mid), 1)))
    value = _norm_upper(_weighted(w, fi.mul(_normalised(a), mu)))
    with np.errstate(over="ignore", invalid="ignore"):
        best = float(up(value + up(rad * slope)).max(initial=0.0))
    if not math.isfinite(best):
        raise BeyondRange("the forcing bound is beyond the float range")
    return Fraction(math.nextafter(best, math.inf))


def _split(lo, hi):
    """Each cell [lo, hi] cut into SPLIT float cells that cover it (ends kept exactly)."""
    t = np.linspace(0.0, 1.0, SPLIT + 1)
    pts = lo[:, None] + (hi - lo)[:, None] * t[None, :]
    pts[:, 0], pts[:, -1] = lo, hi
    pts = np.maximum.accumulate(pts, axis=1)  # rounding may not reorder the cut points
    return pts[:, :-1].ravel(), pts[:, 1:].ravel()


def _cell_bounds(kind, w, alpha_s, lo, hi):
    """(rigorous bound of ||F'|| on each cell, upper bound of ||F'|| at its midpoint)."""
    mid, rad = _midpoints(lo, hi)
    if kind == "discrete":
        c, h = basis.gaussian_centres(w.shape[0], alpha_s)
        a, d1, d2 = _gaussian_at(c, h, mid)
        ref, q_cell, da_cell = gaussian_cells(c, h, lo, hi)
        cell = (q_cell, da_cell, np.broadcast_to(up(2.0 * h)[None, :], q_cell.shape),
                np.zeros(q_cell.shape))
        mu, mu_cell, dmu = point(mid[:, None]), np.maximum(np.abs(lo), np.abs(hi)), 1.0
    else:
        c, h = basis.von_mises_centres(w.shape[0])
        cos_c, sin_c = basis.von_mises_cos_sin(c)
        cos_m, sin_m = _cos_sin(mid)
        a, d1, d2 = _von_mises_at(cos_c, sin_c, h, cos_m, sin_m)
        ref, *cell = _von_mises_cells(c, cos_c, sin_c, h, mid, rad, cos_m, sin_m)
        mu, mu_cell, dmu = point(np.ones((len(lo), 1))), np.ones(len(lo)), 0.0
    f1, f2 = _first_two_at(w, a, d1, d2, mu, dmu)
    third = _third_derivative_upper(w, ref, *cell, mu_cell, dmu)
    r = point(rad[:, None])
    ends = np.maximum(_norm_upper(fi.add(f1, fi.mul(r, f2))),
                      _norm_upper(fi.sub(f1, fi.mul(r, f2))))
    with np.errstate(over="ignore", invalid="ignore"):
        return up(ends + up(up(up(rad * rad) / 2.0) * third)), _norm_upper(f1)


def _midpoints(lo, hi):
    """Float midpoints of the cells and an upper bound of their distance to either edge."""
    mid = np.minimum(np.maximum(0.5 * (lo + hi), lo), hi)
    rad = np.maximum(fi.sub(point(mid), point(lo))[1], fi.sub(point(hi), point(mid))[1])
    return mid, rad


def _cos_sin(x):
    """Enclosures ((lo, hi), (lo, hi)) of cos x and sin x, from arb balls."""
    out = np.empty((4, len(x)))
    for j, v in enumerate(np.asarray(x, float)):
        for k, b in enumerate((arb(v).cos(), arb(v).sin())):
            m, r = float(b.mid()), up(float(b.rad()))
            out[2 * k, j], out[2 * k + 1, j] = fi.down(m - r), up(m + r)
    return (out[0], out[1]), (out[2], out[3])


def _gaussian_at(c, h, s):
    """Enclosures of ``a_i``, ``a_i'``, ``a_i''`` at the points s, shape (P, N) each."""
    d = fi.sub(point(s[:, None]), point(c[None, :]))
    a = fi.mul(point(-h[None, :]), fi.sq(d))
    d1 = fi.mul(point(-2.0 * h[None, :]), d)  # -2 h is exact
    return a, d1, point(np.broadcast_to(-2.0 * h[None, :], d[0].shape))


def _von_mises_at(cos_c, sin_c, h, cos_m, sin_m):
    """The same for the rhythmic exponents at angles whose cos and sin are enclosed by
    `cos_m`, `sin_m`."""
    cos_iv = (cos_m[0][:, None], cos_m[1][:, None])
    sin_iv = (sin_m[0][:, None], sin_m[1][:, None])
    C, S, H = point(cos_c[None, :]), point(sin_c[None, :]), point(h[None, :])
    proj = fi.add(fi.mul(C, cos_iv), fi.mul(S, sin_iv))  # C cos + S sin
    a = fi.mul(H, fi.sub(proj, point(1.0)))
    d1 = fi.mul(H, fi.sub(fi.mul(S, cos_iv), fi.mul(C, sin_iv)))
    return a, d1, fi.mul(point(-h[None, :]), proj)


def _von_mises_cells(c, cos_c, sin_c, h, mid, rad, cos_m, sin_m):
    """Per cell: reference basis, and upper bounds of ``q_i``, ``|a_i'|``, ``|a_i''|`` and
    ``|a_i'''|`` (which is ``|a_i'|``), shape (C, N) each.

    On a cell, cos phi and sin phi lie within `rad` of their midpoint values (both are
    1-Lipschitz); every exponent is then enclosed by interval arithmetic.
    """
    r = up(rad)[:, None]
    cos_iv = (np.maximum(fi.down(cos_m[0][:, None] - r), -1.0),
              np.minimum(up(cos_m[1][:, None] + r), 1.0))
    sin_iv = (np.maximum(fi.down(sin_m[0][:, None] - r), -1.0),
              np.minimum(up(sin_m[1][:, None] + r), 1.0))
    # the nearest centre as reference (any choice is sound)
    ref = np.argmin(np.abs(np.angle(np.exp(1j * (mid[:, None] - c[None, :])))), axis=1)
    C, S, H = point(cos_c[None, :]), point(sin_c[None, :]), point(h[None, :])
    dC = fi.sub(C, point(cos_c[ref][:, None]))
    dS = fi.sub(S, point(sin_c[ref][:, None]))
    # a_i - a_k = h (dC cos phi + dS sin phi) (all widths are equal)
    diff_up = fi.mul(H, fi.add(fi.mul(dC, cos_iv), fi.mul(dS, sin_iv)))[1]
    diff_up = np.where(np.isfinite(diff_up), diff_up, np.inf)
    q = np.where(diff_up >= 0, 1.0, np.minimum(1.0, fi.exp_upper(np.minimum(diff_up, 0.0))))
    d1 = _abs_upper(fi.mul(H, fi.sub(fi.mul(S, cos_iv), fi.mul(C, sin_iv))))
    d2 = _abs_upper(fi.mul(H, fi.add(fi.mul(C, cos_iv), fi.mul(S, sin_iv))))
    return ref, q, d1, d2, d1


def _abs_upper(iv):
    return np.maximum(np.abs(iv[0]), np.abs(iv[1]))


def _normalised(a):
    """Enclosures of ``q_i = e^{a_i} / sum_j e^{a_j}`` from those of the a_i, (P, N)."""
    shift = a[1].max(axis=1, keepdims=True)  # a_i - shift <= 0 exactly
    x = fi.sub(a, point(shift))
    e = (fi.exp_lower(x[0]), np.minimum(fi.exp_upper(np.minimum(x[1], 0.0)), 1.0))
    den = (fi.sum_lower(e[0], axis=1)[:, None], fi.sum_upper(e[1], axis=1)[:, None])
    with np.errstate(divide="ignore"):
        return fi.down(e[0] / den[1]), np.minimum(up(e[1] / den[0]), 1.0)


def _first_two_at(w, a, d1, d2, mu, dmu):
    """Enclosures of F' and F'' at P points from the exponents' there, (P, n) each."""
    q = _normalised(a)

    def mean(v):  # <v> = sum_j q_j v_j, as a column
        m = fi.sum_interval(fi.mul(q, v), axis=1)
        return m[0][:, None], m[1][:, None]

    c1 = fi.sub(d1, mean(d1))
    c2 = fi.sub(d2, mean(fi.add(fi.mul(c1, d1), d2)))
    first = fi.add(point(dmu), fi.mul(mu, c1))
    second = fi.add(fi.mul(point(2.0 * dmu), c1), fi.mul(mu, fi.add(fi.sq(c1), c2)))
    return _weighted(w, fi.mul(q, first)), _weighted(w, fi.mul(q, second))


def _weighted(w, v):
    """``sum_i w_i v_i`` for interval columns v (P, N): (P, n) intervals."""
    cols = [fi.sum_interval(fi.mul(v, point(w[None, :, d])), axis=1) for d in range(w.shape[1])]
    return np.stack([c[0] for c in cols], axis=1), np.stack([c[1] for c in cols], axis=1)


def _norm_upper(v):
    """Upper bound of the Euclidean norm of each row of an interval matrix (P, n)."""
    return up(np.sqrt(fi.sum_upper(fi.sq(v)[1], axis=1)))


def _third_derivative_upper(w, ref, q, d1, d2, d3, mu, dmu):
    """Upper bounds of ``sup_cell ||F^(3)||_2`` (module docstring), shape (C,): every
    quantity replaced by a bound of its modulus."""
    def mean(v):
        return fi.sum_upper(up(q * v), axis=1)[:, None]

    with np.errstate(over="ignore", invalid="ignore"):
        D1 = up(d1 + mean(d1))  # |c1|
        D2 = up(d2 + mean(up(up(D1 * d1) + d2)))  # |c2|
        D1sq = up(D1 * D1)
        D3 = up(d3 + mean(up(up(up(D1sq * d1) + up(D2 * d1)) + up(up(2.0 * D1 * d2) + d3))))
        m = mu[:, None]
        B = up(up(2.0 * dmu * D1) + up(m * up(D1sq + D2)))
        dB = up(up(up(2.0 * dmu * D2) + up(dmu * up(D1sq + D2))) +
                up(m * up(up(2.0 * up(D1 * D2)) + D3)))
        dw = _pair_norms_upper(np.asarray(w, float))[ref]  # ||w_i - w_k||
        return fi.sum_upper(up(up(dw * q) * up(up(D1 * B) + dB)), axis=1)
