"""Exact rational PD tests and rigorous eigenvalue/condition bounds."""

from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from contraction.exact import condition_bound, eigen_bounds, is_positive_definite, to_dyadic


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.lists(st.integers(-5, 5), min_size=9, max_size=9), st.integers(-3, 3))
def test_pd_matches_eigenvalues(entries, shift):
    a = np.array(entries, float).reshape(3, 3)
    a = a + a.T + shift * np.eye(3)
    ev = np.linalg.eigvalsh(a)
    rat = [[Fraction(int(v)) for v in row] for row in a]
    if ev[0] > 1e-9:
        assert is_positive_definite(rat)
    if ev[0] < -1e-9:
        assert not is_positive_definite(rat)


def test_eigen_and_condition_bounds_are_outward():
    a = [[Fraction(2), Fraction(1)], [Fraction(1), Fraction(2)]]
    lo, hi = eigen_bounds(a)
    assert lo <= 1 <= hi and hi - lo < 2 + 1e-4
    assert 3 <= condition_bound(a) < 3.001


def test_dyadic_rounding():
    v = to_dyadic(0.1, bits=30)
    assert v.denominator & (v.denominator - 1) == 0 and abs(float(v) - 0.1) < 1e-9


def test_positive_semidefinite_decides_exactly():
    from fractions import Fraction as F

    import numpy as np

    from contraction.exact import is_positive_semidefinite as psd

    assert psd([[0]]) and psd([[1, 1], [1, 1]]) and psd([[0, 0], [0, 2]])
    assert not psd([[-1]]) and not psd([[1, 2], [2, 1]]) and not psd([[0, 1], [1, 0]])
    assert not psd([[1, 0], [1, 1]])  # not symmetric
    rng = np.random.default_rng(0)
    for _ in range(300):
        n = int(rng.integers(1, 5))
        b = rng.integers(-2, 3, (n, int(rng.integers(1, 5))))
        a = b @ b.T
        assert psd([[F(int(v)) for v in r] for r in a])  # Gram matrices: PSD, often singular
        a[0, 0] -= 1
        if np.linalg.eigvalsh(a).min() < -1e-9:
            assert not psd([[F(int(v)) for v in r] for r in a])


def test_printed_bounds_round_to_their_safe_side():
    """A bound printed with 3 digits must still be a bound: up for gains and times, down for
    rates (':.3g' printed 12.449 as 12.4)."""
    from decimal import Decimal
    from fractions import Fraction

    from contraction.exact import decimal_above, decimal_below

    assert decimal_above(12.449) == "12.5" and decimal_below(12.449) == "12.4"
    assert decimal_above(Fraction(75, 2), 4) == "37.5" and decimal_above(2) == "2"
    rng = __import__("numpy").random.default_rng(2)
    for x in list(10.0 ** rng.uniform(-12, 12, 300)) + [Fraction(1, 3), Fraction(-7, 9)]:
        q = Fraction(x)
        assert Fraction(Decimal(decimal_above(x))) >= q >= Fraction(Decimal(decimal_below(x)))
