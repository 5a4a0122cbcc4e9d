"""Outward-rounded float interval arithmetic (`contraction.float_intervals`), and the
vectorised coupling bound built on it, against exact arithmetic and the arb reference."""

from __future__ import annotations

from fractions import Fraction

import mpmath
import numpy as np
import pytest

from contraction import float_intervals as fi

RNG = np.random.default_rng(11)


def _floats(n):
    mags = 10.0 ** RNG.uniform(-300, 300, n)
    x = RNG.choice([-1.0, 1.0], n) * mags * RNG.uniform(0.5, 2, n)
    return np.concatenate([x, RNG.normal(size=n), [0.0, 1.0, -1.0, 2.0**-1074, 0.5]])


@pytest.mark.parametrize("op, exact", [
    (fi.add, lambda a, b: a + b), (fi.sub, lambda a, b: a - b), (fi.mul, lambda a, b: a * b)])
def test_each_operation_encloses_the_exact_result(op, exact):
    a, b = _floats(400), _floats(400)[::-1]
    lo, hi = op(fi.point(a), fi.point(b))
    for x, y, lo_, hi_ in zip(a, b, lo, hi, strict=True):
        if not (np.isfinite(lo_) and np.isfinite(hi_)):
            continue
        e = exact(Fraction(x), Fraction(y))
        assert Fraction(lo_) <= e <= Fraction(hi_)


def test_square_and_sums_bound_the_exact_values():
    a = _floats(300)
    lo, hi = fi.sq((a, a))
    for x, lo_, hi_ in zip(a, lo, hi, strict=True):
        if np.isfinite(hi_):
            assert Fraction(lo_) <= Fraction(x) ** 2 <= Fraction(hi_)
    x = np.abs(RNG.normal(size=(20, 1000))) * 10.0 ** RNG.uniform(-5, 5, (20, 1000))
    s = fi.sum_upper(x, axis=1)
    for row, bound in zip(x, s, strict=True):
        assert sum(Fraction(v) for v in row) <= Fraction(bound)


def test_exp_upper_bounds_exp_from_above_and_closely():
    x = np.concatenate([-np.abs(RNG.normal(size=200)) * 10.0 ** RNG.uniform(-8, 2.8, 200),
                        [0.0, -1e-300, -700.0, -699.999, -1.0 / 16, -0.0625000001]])
    b = fi.exp_upper(x)
    mpmath.mp.prec = 200
    for v, bound in zip(x, b, strict=True):
        e = mpmath.exp(mpmath.mpf(v))
        assert mpmath.mpf(bound) >= e
        if v >= -700:  # below, the bound is exp(-700)
            assert mpmath.mpf(bound) <= e * (1 + mpmath.mpf("1e-4"))
    assert fi.exp_upper(np.array([-1000.0]))[0] >= float(mpmath.exp(-1000))


def test_exp_lower_bounds_exp_from_below_and_closely():
    x = np.concatenate([-np.abs(RNG.normal(size=200)) * 10.0 ** RNG.uniform(-8, 2.8, 200),
                        [0.0, -1e-300, -700.0, -699.999, -1.0 / 16, -0.0625000001, -800.0]])
    b = fi.exp_lower(x)
    mpmath.mp.prec = 200
    for v, bound in zip(x, b, strict=True):
        e = mpmath.exp(mpmath.mpf(v))
        assert 0 <= mpmath.mpf(bound) <= e
        if v >= -700:
            assert mpmath.mpf(bound) >= e * (1 - mpmath.mpf("3e-9") * max(1, abs(v)))


def test_sum_lower_and_sum_interval_enclose_the_exact_sums():
    x = np.abs(RNG.normal(size=(20, 500))) * 10.0 ** RNG.uniform(-5, 5, (20, 500))
    for row, lo in zip(x, fi.sum_lower(x, axis=1), strict=True):
        assert Fraction(lo) <= sum(Fraction(v) for v in row)
    lo = RNG.normal(size=(20, 500)) * 10.0 ** RNG.uniform(-5, 5, (20, 500))
    hi = lo + np.abs(RNG.normal(size=lo.shape))
    s_lo, s_hi = fi.sum_interval((lo, hi), axis=1)
    for a, b, sl, sh in zip(lo, hi, s_lo, s_hi, strict=True):
        assert Fraction(sl) <= sum(Fraction(v) for v in a)
        assert sum(Fraction(v) for v in b) <= Fraction(sh)


@pytest.mark.parametrize("name", ["A", "B", "L", "R"])
def test_fast_coupling_bound_is_a_bound_and_close_to_the_reference(prims, name):
    from dmp import basis
    from dmp.coupling import discrete_coupling_bound, discrete_coupling_bound_arb

    p = prims[name]
    w = np.asarray(p.weights, float)
    fast = discrete_coupling_bound(w, p.alpha_s, cells=100)
    ref = discrete_coupling_bound_arb(w, p.alpha_s, cells=100)
    assert ref * (1 - Fraction(1, 10**6)) <= fast <= ref * (1 + Fraction(1, 10**3))
    # and above the sampled supremum of ||dF/ds||
    c, h = basis.gaussian_centres(w.shape[0], p.alpha_s)
    s = np.linspace(0.0, 1.0, 20001)[:, None]
    a = -h * (s - c) ** 2
    q = np.exp(a - a.max(axis=1, keepdims=True))
    q /= q.sum(axis=1, keepdims=True)
    da = -2 * h * (s - c)
    dbar = (q * da).sum(axis=1, keepdims=True)
    dF = q @ w + s * ((q * (da - dbar)) @ w)
    assert float(np.linalg.norm(dF, axis=1).max()) <= float(fast)


def test_fast_coupling_bound_of_random_weights_dominates_samples():
    from dmp.coupling import discrete_coupling_bound, discrete_coupling_bound_arb

    for n_basis, alpha_s in ((5, 1.0), (20, 3.0), (50, 8.0)):
        w = RNG.normal(size=(n_basis, 3)) * 100
        fast = discrete_coupling_bound(w, alpha_s, cells=60)
        ref = discrete_coupling_bound_arb(w, alpha_s, cells=60)
        assert ref * (1 - Fraction(1, 10**6)) <= fast <= ref * (1 + Fraction(1, 10**3))
