"""Interval arithmetic on float arrays by outward rounding (vectorised, no arb).

IEEE 754 rounds every +, -, *, / and sqrt to the nearest float, so the exact result of
one operation on floats lies between the neighbours of the rounded one:
``nextafter(r, -inf) <= exact <= nextafter(r, +inf)`` (also where the spacing of the
floats changes at a power of two, and for subnormal results). Each function here
computes with numpy and moves the result one float outward, so ``(lo, hi)`` arrays
enclose the exact real results, element by element. numpy evaluates each elementwise
operation on its own (no fused multiply-add), which the argument needs.

`exp_upper` bounds exp from above without trusting the platform's `exp` (whose
accuracy IEEE does not fix): a truncated Taylor series bounds ``e^u`` from below for
u >= 0, so ``e^-u <= 1 / T4(u)``, used on ``x / 2^m`` and squared back m times.

The arrays are (lo, hi) pairs; an interval that may be unbounded holds infinities, and
every consumer treats a non-finite upper bound as "no bound".
"""

from __future__ import annotations

import numpy as np

UP, DOWN = np.inf, -np.inf


def up(x) -> np.ndarray:
    """The next float above x (an upper bound of the exact value x was rounded from)."""
    return np.nextafter(x, UP)


def down(x) -> np.ndarray:
    return np.nextafter(x, DOWN)


def point(x) -> tuple[np.ndarray, np.ndarray]:
    """The degenerate interval of exact floats."""
    x = np.asarray(x, float)
    return x, x


def add(a, b):
    with np.errstate(over="ignore", invalid="ignore"):  # overflow: an infinite bound
        return down(a[0] + b[0]), up(a[1] + b[1])


def sub(a, b):
    with np.errstate(over="ignore", invalid="ignore"):
        return down(a[0] - b[1]), up(a[1] - b[0])


def mul(a, b):
    with np.errstate(over="ignore", invalid="ignore"):
        p = np.stack(np.broadcast_arrays(a[0] * b[0], a[0] * b[1], a[1] * b[0],
                                         a[1] * b[1]))
    return down(p.min(axis=0)), up(p.max(axis=0))


def sq(a):
    lo, hi = np.asarray(a[0], float), np.asarray(a[1], float)
    m_lo = np.where((lo <= 0) & (hi >= 0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
    m_hi = np.maximum(np.abs(lo), np.abs(hi))
    with np.errstate(over="ignore"):  # an overflow is an infinite (no) bound
        return down(m_lo * m_lo), up(m_hi * m_hi)


def sum_upper(x, axis=-1) -> np.ndarray:
    """An upper bound of the exact sum of nonnegative floats along `axis`.

    Any order of float summation of n terms errs by at most (n - 1) u sum|x_i|
    (u = 2^-53, Higham's gamma_{n-1} to first order; the factor below covers it with
    room to spare), so the computed sum times (1 + 2 n u), rounded up, bounds it.
    """
    x = np.asarray(x, float)
    n = x.shape[axis] if x.ndim else 1
    return up(up(np.sum(x, axis=axis)) * (1.0 + 2.0 * (n + 1) * 2.0**-53))


def exp_upper(x) -> np.ndarray:
    """Elementwise upper bound of exp(x) for x <= 0 (x > 0 gives an upper bound >= 1 of
    nothing useful: callers clamp with min(1, .)). Below -700 the bound of -700 is used.

    With u = -x / 2^m <= 1/16: e^-u <= 1 / (1 + u + u^2/2 + u^3/6 + u^4/24), whose
    relative excess is below u^5/120 < 1e-8; squaring m times (rounded up) gives
    e^x <= (1 / T4(u))^(2^m), within a relative 1e-4 of e^x on [-700, 0].
    """
    x = np.maximum(np.minimum(np.asarray(x, float), 0.0), -700.0)
    m, u = _halvings(-x)
    # T4(u) from below: every term is >= 0, each operation rounded down
    u2 = down(u * u)
    u3 = down(u2 * u)
    u4 = down(u3 * u)
    t4 = down(down(down(down(1.0 + u) + down(u2 / 2.0)) + down(u3 / 6.0)) + down(u4 / 24.0))
    b = up(1.0 / t4)
    for step in range(int(m.max(initial=0))):
        more = m > step
        b = np.where(more, up(b * b), b)
    return b


def sum_lower(x, axis=-1) -> np.ndarray:
    """A lower bound of the exact sum of nonnegative floats along `axis` (`sum_upper`'s
    twin: the computed sum times (1 - 2 n u), rounded down)."""
    x = np.asarray(x, float)
    n = x.shape[axis] if x.ndim else 1
    return np.maximum(down(down(np.sum(x, axis=axis)) * (1.0 - 2.0 * (n + 1) * 2.0**-53)), 0.0)


def sum_interval(a, axis=-1):
    """An enclosure of the exact sum of intervals along `axis`, signs mixed: each float sum
    errs by at most ``2 (n + 1) u sum |x_i|`` (as in `sum_upper`), added outward."""
    lo, hi = (np.asarray(v, float) for v in a)
    n = lo.shape[axis] if lo.ndim else 1
    g = 2.0 * (n + 1) * 2.0**-53
    with np.errstate(over="ignore", invalid="ignore"):
        err_lo = up(sum_upper(np.abs(lo), axis=axis) * g)
        err_hi = up(sum_upper(np.abs(hi), axis=axis) * g)
        return down(down(np.sum(lo, axis=axis)) - err_lo), up(up(np.sum(hi, axis=axis)) + err_hi)


def exp_lower(x) -> np.ndarray:
    """Elementwise lower bound of exp(x) for x <= 0 (0 below -700), `exp_upper`'s twin.

    With u = -x / 2^m <= 1/16, the alternating series gives ``e^-u >= 1 - u + u^2/2 -
    u^3/6 + u^4/24 - u^5/120`` (it stops after a negative term, and its terms decrease),
    each operation rounded down; squaring m times rounded down keeps a lower bound
    (everything is positive), within a relative ``|x| 2e-9`` of e^x.
    """
    x = np.minimum(np.asarray(x, float), 0.0)
    dead = x < -700.0
    m, u = _halvings(-np.maximum(x, -700.0))
    # positive terms rounded down, negative ones bounded from above and subtracted
    u2_lo, u2_hi = down(u * u), up(u * u)
    u3_hi = up(u2_hi * u)
    u4_lo = down(down(u2_lo * u) * u)
    u5_hi = up(up(u3_hi * u) * u)
    t = down(1.0 - u)
    t = down(t + down(u2_lo / 2.0))
    t = down(t - up(u3_hi / 6.0))
    t = down(t + down(u4_lo / 24.0))
    b = np.maximum(down(t - up(u5_hi / 120.0)), 0.0)
    for step in range(int(m.max(initial=0))):
        more = m > step
        b = np.where(more, down(b * b), b)
    return np.where(dead, 0.0, b)


def _halvings(mag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, u) with ``u = mag / 2^m <= 1/16`` exactly, for 0 <= mag <= 700: the argument
    reduction of `exp_upper` and `exp_lower` (their bounds are squared back m times)."""
    m = np.zeros(mag.shape, dtype=int)
    big = mag > 1.0 / 16
    m[big] = np.ceil(np.log2(mag[big] * 16.0)).astype(int)
    # an exact power-of-two scaling (no underflow in this range), checked, not assumed
    u = np.ldexp(mag, -m)
    m = np.where(u > 1.0 / 16, m + 1, m)
    return m, np.ldexp(mag, -m)
