"""Polynomial contraction metrics by SOS (contraction.sos), with exact re-check."""

import copy
import json
from fractions import Fraction

import casadi as ca
import numpy as np
import pytest
import sympy as sp

from contraction import Box, System
from contraction._sos_exact import gram_expand, project_gram
from contraction._sos_poly import is_psd_exact, monomials, parse_polynomial
from contraction.sos import check_sos_certificate, prove_polynomial_metric

BOX = Box((-1.0, -1.0), (1.0, 1.0))


def moore_greitzer():
    x = ca.SX.sym("x", 2)
    t = ca.SX.sym("t")
    f = ca.vertcat(-x[1] - 1.5 * x[0] ** 2 - 0.5 * x[0] ** 3, 3 * x[0] - x[1])
    return System(x=x, f=f, t=t, names=("x1", "x2"))


@pytest.fixture(scope="module")
def mg_cert():
    return prove_polynomial_metric(moore_greitzer(), BOX, degree=4)


def sampled_condition(system, metric, rate, points):
    """Independent numerical check at sample points (sympy parse + CasADi Jacobian).

    Returns (max over points of the largest eigenvalue of
    Mdot + J^T M + M J + 2 rate M, min eigenvalue of M, sup eig M / inf eig M).
    """
    syms = sp.symbols(system.names, real=True)
    m = sp.Matrix([[sp.sympify(e, locals=dict(zip(system.names, syms, strict=True)))
                    for e in row] for row in metric])
    m_fn = sp.lambdify(syms, m, "numpy")
    dm_fn = [sp.lambdify(syms, m.diff(s), "numpy") for s in syms]
    f_fn = system.function()
    j_fn = system.jacobian_function()
    worst, m_min, m_max = -np.inf, np.inf, 0.0
    for p in points:
        mm = np.asarray(m_fn(*p), float)
        fv = np.asarray(f_fn(0, p)).ravel()
        jj = np.asarray(j_fn(0, p))
        mdot = sum(np.asarray(d(*p), float) * fv[k] for k, d in enumerate(dm_fn))
        a = mdot + jj.T @ mm + mm @ jj + 2 * float(rate) * mm
        worst = max(worst, np.linalg.eigvalsh(a).max())
        ev = np.linalg.eigvalsh(mm)
        m_min = min(m_min, ev.min())
        m_max = max(m_max, ev.max())
    return worst, m_min, m_max / m_min


def box_grid(box, k):
    axes = [np.linspace(lo, hi, k) for lo, hi in zip(box.lower, box.upper, strict=True)]
    return np.stack(np.meshgrid(*axes), -1).reshape(-1, len(axes))


def test_moore_greitzer_certified_on_box(mg_cert):
    c = mg_cert
    assert c.status == "certified", c.reason
    assert c.method == "sos"
    assert isinstance(c.rate, Fraction)
    # at the equilibrium x = 0, Mdot = 0, so no metric beats -Re eig J(0) = 1/2
    assert 0.45 <= c.rate <= Fraction(1, 2)
    assert len(c.metric) == 2 and all(isinstance(e, str) for row in c.metric for e in row)
    assert c.metric[0][1] == c.metric[1][0]
    assert any("exact" in s for s in c.checks)
    assert c.cond is not None and c.cond >= 1
    json.dumps(c.to_json())


def test_moore_greitzer_independent_sampling(mg_cert):
    c = mg_cert
    pts = np.vstack([box_grid(BOX, 41), np.random.default_rng(0).uniform(-1, 1, (400, 2))])
    worst, m_min, cond = sampled_condition(moore_greitzer(), c.metric, c.rate, pts)
    assert worst < 0, "rounded metric violates the contraction inequality at a sample"
    assert m_min > 0
    # the bound is on sup lambda_max / inf lambda_min over the box (overshoot constant)
    assert cond <= c.cond * (1 + 1e-9), "rigorous cond bound below a sampled value"
    # the sampled check has teeth: above the optimum it must find a violation
    worst_bad, _, _ = sampled_condition(moore_greitzer(), c.metric, Fraction(6, 10), pts)
    assert worst_bad > 0


def test_moore_greitzer_exact_recheck_and_tampering(mg_cert):
    c = mg_cert
    mg = moore_greitzer()
    ok, checks, reason = check_sos_certificate(mg, BOX, c.metric, c.rate, c.extra["sos"])
    assert ok, reason
    assert len(checks) == 3  # metric, rate, upper bound
    # a rate beyond the optimum cannot pass the exact check
    ok, _, reason = check_sos_certificate(mg, BOX, c.metric, Fraction(6, 10), c.extra["sos"])
    assert not ok and "identity" in reason
    # nor a rate just above the certified one
    ok, _, _ = check_sos_certificate(mg, BOX, c.metric, c.rate + Fraction(1, 10**6),
                                     c.extra["sos"])
    assert not ok
    # a perturbed metric coefficient
    metric = [list(r) for r in c.metric]
    metric[0][0] = metric[0][0] + " + 1/1000000*x1**2"
    ok, _, _ = check_sos_certificate(mg, BOX, metric, c.rate, c.extra["sos"])
    assert not ok
    # a perturbed Gram entry
    sos = copy.deepcopy(c.extra["sos"])
    g = sos["rate"]["gram"]
    g[0][0] = str(Fraction(g[0][0]) + Fraction(1, 10**9))
    ok, _, reason = check_sos_certificate(mg, BOX, c.metric, c.rate, sos)
    assert not ok
    # a larger box than the one proven: the multipliers no longer match
    ok, _, _ = check_sos_certificate(mg, Box((-2.0, -2.0), (2.0, 2.0)), c.metric, c.rate,
                                     c.extra["sos"])
    assert not ok


def test_claimed_rates():
    mg = moore_greitzer()
    c = prove_polynomial_metric(mg, BOX, degree=4, rate=Fraction(3, 10))
    assert c.status == "certified" and c.rate == Fraction(3, 10) and c.claim_holds
    # above the equilibrium bound 1/2: no metric can exist
    c = prove_polynomial_metric(mg, BOX, degree=4, rate=0.6)
    assert c.status == "not certified" and c.claim_holds is False and c.reason


def test_linear_system_constant_metric_optimal_rate():
    x = ca.SX.sym("x", 2)
    t = ca.SX.sym("t")
    a = np.array([[-1.0, 2.0], [0.0, -3.0]])  # eigenvalues -1, -3: optimal rate 1
    s = System(x=x, f=ca.mtimes(ca.DM(a), x), t=t, names=("a", "b"))
    c = prove_polynomial_metric(s, None, degree=0)
    assert c.status == "certified", c.reason
    assert Fraction(97, 100) <= c.rate <= 1
    # independent exact check with sympy: M > 0 and A^T M + M A + 2 rate M < 0
    m = sp.Matrix([[sp.Rational(e) for e in row] for row in c.metric])
    am = sp.Matrix(a.astype(int))
    lam = sp.Rational(c.rate.numerator, c.rate.denominator)
    assert m.is_positive_definite
    assert (-(am.T * m + m * am + 2 * lam * m)).is_positive_definite
    assert c.cond is None  # global: no upper bound proven
    assert "global" in c.region


def test_unstable_equilibrium_not_certified():
    x = ca.SX.sym("x", 1)
    t = ca.SX.sym("t")
    s = System(x=x, f=x - x**3, t=t, names=("x",))
    c = prove_polynomial_metric(s, Box((-0.5,), (0.5,)), degree=2)
    assert c.status == "not certified" and c.reason and c.rate is None


def test_unsupported_inputs_not_certified():
    x = ca.SX.sym("x", 2)
    t = ca.SX.sym("t")
    s = System(x=x, f=ca.vertcat(-ca.sin(x[0]), -x[1]), t=t, names=("a", "b"))
    c = prove_polynomial_metric(s, BOX)
    assert c.status == "not certified" and "polynomial" in c.reason
    y = ca.SX.sym("y", 2)
    s = System(x=y, f=ca.vertcat(-t * y[0], -y[1]), t=t, names=("a", "b"))
    c = prove_polynomial_metric(s, BOX)
    assert c.status == "not certified" and "time" in c.reason


def test_exact_psd_test():
    q = Fraction
    assert is_psd_exact([[q(1), q(1)], [q(1), q(1)]])[0]          # singular PSD
    assert not is_psd_exact([[q(1), q(1)], [q(1), q(1) - q(1, 10**30)]])[0]
    assert not is_psd_exact([[q(0), q(1)], [q(1), q(5)]])[0]       # zero pivot, nonzero row
    assert not is_psd_exact([[q(1), q(2)], [q(0), q(1)]])[0]       # not symmetric
    rng = np.random.default_rng(1)
    b = rng.integers(-3, 4, size=(5, 3))
    assert is_psd_exact([[q(int(v)) for v in row] for row in b @ b.T])[0]


def test_gram_projection_is_exact():
    n, basis = 2, monomials(2, 1)
    rng = np.random.default_rng(3)
    nb = n * len(basis)
    # a target that is exactly G(Q0) for some rational Q0
    q0 = rng.integers(-5, 6, size=(nb, nb))
    q0 = q0 + q0.T
    target = gram_expand([[Fraction(int(v)) for v in r] for r in q0], basis, n)
    noisy = [[Fraction(int(v)) + Fraction(int(rng.integers(-9, 10)), 1000) for v in r]
             for r in q0]
    noisy = [[noisy[min(i, j)][max(i, j)] for j in range(nb)] for i in range(nb)]
    qp = project_gram(target, noisy, basis, n)
    assert gram_expand(qp, basis, n) == {k: v for k, v in target.items()}
    assert all(qp[i][j] == qp[j][i] for i in range(nb) for j in range(nb))
    # a coefficient outside the basis cannot be matched
    bad = dict(target)
    bad[(0, 0)] = {**bad[(0, 0)], (5, 0): Fraction(1)}
    assert project_gram(bad, noisy, basis, n) is None


def test_polynomial_parser_is_exact_and_safe():
    p = parse_polynomial("3*x1**2/2 - x2/7 + 0.1 + (x1 - x2)**2", ["x1", "x2"])
    assert p == {(2, 0): Fraction(5, 2), (0, 1): Fraction(-1, 7), (0, 0): Fraction(1, 10),
                 (1, 1): Fraction(-2), (0, 2): Fraction(1)}
    for bad in ["__import__('os')", "x1/x2", "x1**0.5", "y + 1", "x1**x2"]:
        with pytest.raises(ValueError):
            parse_polynomial(bad, ["x1", "x2"])


def test_given_metric_claims(mg_cert):
    from contraction.sos import check_polynomial_metric

    mg = moore_greitzer()
    c = check_polynomial_metric(mg, BOX, mg_cert.metric, rate=mg_cert.rate)
    assert c.status == "certified" and c.claim_holds and c.extra["given_metric"]
    ok, _, reason = check_sos_certificate(mg, BOX, c.metric, c.rate, c.extra["sos"])
    assert ok, reason
    c = check_polynomial_metric(mg, BOX, mg_cert.metric, rate=0.55)
    assert c.status == "not certified" and c.claim_holds is False


@pytest.mark.parametrize("factor", ["1", "1000", "1/1000"])
def test_given_constant_metric_best_rate(factor):
    from contraction.sos import check_polynomial_metric

    x = ca.SX.sym("x", 2)
    t = ca.SX.sym("t")
    s = System(x=x, f=ca.vertcat(-x[0], -2 * x[1]), t=t, names=("a", "b"))
    # identity metric (any scale): the best rate is exactly 1
    c = check_polynomial_metric(s, BOX, [[factor, "0"], ["0", factor]])
    assert c.status == "certified", c.reason
    assert Fraction(97, 100) <= c.rate <= 1
    assert c.cond == pytest.approx(1, rel=1e-2)
    # an indefinite metric is never certified
    c = check_polynomial_metric(s, BOX, [["1", "0"], ["0", "-1"]])
    assert c.status == "not certified"


def test_malformed_certificate_data_is_rejected_cleanly(mg_cert):
    mg = moore_greitzer()
    sos = copy.deepcopy(mg_cert.extra["sos"])
    sos["rate"]["gram"] = sos["rate"]["gram"][:-1]
    ok, _, reason = check_sos_certificate(mg, BOX, mg_cert.metric, mg_cert.rate, sos)
    assert not ok and "gram" in reason
    sos = copy.deepcopy(mg_cert.extra["sos"])
    del sos["upper"]
    ok, _, reason = check_sos_certificate(mg, BOX, mg_cert.metric, mg_cert.rate, sos)
    assert not ok
    # a box certificate is no global certificate
    ok, _, reason = check_sos_certificate(mg, None, mg_cert.metric, mg_cert.rate,
                                          mg_cert.extra["sos"])
    assert not ok and "multiplier" in reason


def polar_hopf():
    x = ca.SX.sym("x", 2)
    t = ca.SX.sym("t")
    r = x[0]
    return System(x=x, f=ca.vertcat(r * (1 - r**2), 1.0), t=t, names=("r", "theta"))


def test_transverse_contraction_given_metric():
    from contraction.sos import check_polynomial_metric

    s = polar_hopf()
    box = Box((0.7, 0.0), (2.0, 2 * np.pi), periodic=(1,))
    c = check_polynomial_metric(s, box, [["1", "0"], ["0", "1"]],
                                property="transverse_contraction")
    assert c.status == "certified", c.reason
    # with M = I and dx orthogonal to f = (g, 1), g = r (1 - r^2), the best rate is
    # min over r of (3 r^2 - 1) / (1 + g^2) (attained at r = 2: 11/37)
    rr = np.linspace(0.7, 2.0, 200001)
    best = ((3 * rr**2 - 1) / (1 + (rr * (1 - rr**2)) ** 2)).min()
    assert 0.9 * best <= c.rate <= best + 1e-12
    assert "finsler_rho" in c.extra
    ok, _, reason = check_sos_certificate(s, box, c.metric, c.rate, c.extra["sos"],
                                          property="transverse_contraction")
    assert ok, reason
    # the Finsler certificate does not prove (full) contraction ...
    ok, _, reason = check_sos_certificate(s, box, c.metric, c.rate, c.extra["sos"])
    assert not ok and "Finsler" in reason
    # ... which indeed fails: theta is neutral (J has a zero row), no rate > 0
    c = check_polynomial_metric(s, box, [["1", "0"], ["0", "1"]])
    assert c.status == "not certified"
    # inside r < 1/sqrt(3) the radial direction expands: not transversally contracting
    c = check_polynomial_metric(s, Box((0.3, 0.0), (2.0, 1.0)), [["1", "0"], ["0", "1"]],
                                property="transverse_contraction")
    assert c.status == "not certified"


def test_cond_bound_is_respected(mg_cert):
    c = prove_polynomial_metric(moore_greitzer(), BOX, degree=4, cond_bound=30)
    assert c.status == "certified", c.reason
    assert c.cond <= 30 < mg_cert.cond
    assert c.rate <= mg_cert.rate  # conditioning costs rate
    pts = box_grid(BOX, 31)
    worst, _, cond = sampled_condition(moore_greitzer(), c.metric, c.rate, pts)
    assert worst < 0 and cond <= c.cond


def test_direct_path_with_search_grams(monkeypatch):
    """When the readable (coarsely rounded) metric fails, the search's own Grams
    with a finely rounded metric must still give an exactly checked certificate."""
    import contraction.sos as sos_mod

    def failing(*args, **kwargs):
        return None, [], "forced failure (test)"

    monkeypatch.setattr(sos_mod, "_certify_fixed", failing)
    mg = moore_greitzer()
    c = sos_mod.prove_polynomial_metric(mg, BOX, degree=2)
    assert c.status == "certified", c.reason
    assert c.rate.denominator & (c.rate.denominator - 1) == 0  # the bisection's dyadic rate
    ok, _, reason = check_sos_certificate(mg, BOX, c.metric, c.rate, c.extra["sos"])
    assert ok, reason
    worst, m_min, cond = sampled_condition(mg, c.metric, c.rate, box_grid(BOX, 31))
    assert worst < 0 and m_min > 0 and cond <= c.cond


@pytest.mark.slow
def test_three_states_degree_two():
    x = ca.SX.sym("x", 3)
    t = ca.SX.sym("t")
    f = ca.vertcat(-x[0] + x[1] ** 2, -x[1] - x[0] * x[1] + x[2], -x[2] - x[2] ** 3 + 0.5 * x[0])
    s = System(x=x, f=f, t=t, names=("a", "b", "c"))
    box = Box((-0.5,) * 3, (0.5,) * 3)
    c = prove_polynomial_metric(s, box, degree=2)
    assert c.status == "certified", c.reason
    pts = np.vstack([box_grid(box, 9), np.random.default_rng(2).uniform(-0.5, 0.5, (300, 3))])
    worst, m_min, cond = sampled_condition(s, c.metric, c.rate, pts)
    assert worst < 0 and m_min > 0 and cond <= c.cond * (1 + 1e-9)


def test_unit_box_coordinates_round_trip():
    from contraction._sos_coords import box_coordinates, metric_from_unit, metric_to_unit

    names = ["x1", "x2"]
    m = [[parse_polynomial(e, names) for e in row]
         for row in [["1 + x1**2 - x1*x2/3", "x2/5 - 2"], ["x2/5 - 2", "7 + x2**4"]]]
    c, s = box_coordinates(Box((-2.0, -1.0), (1.0, 3.5)))
    assert c == [Fraction(-1, 2), Fraction(5, 4)] and s == [Fraction(3, 2), Fraction(9, 4)]
    assert metric_from_unit(metric_to_unit(m, c, s), c, s) == m
    assert metric_from_unit(metric_to_unit(m, c, s, dual=True), c, s, dual=True) == m
    # the unit box always covers the region's exact binary bounds
    for box in [Box((0.7, 0.0), (2.0, 2 * np.pi)), Box((0.3, -1.0), (0.3, 1e-3))]:
        c, s = box_coordinates(box)
        for k in range(2):
            lo, hi = Fraction(box.lower[k]), Fraction(box.upper[k])
            assert c[k] - s[k] <= lo and hi <= c[k] + s[k]
            assert s[k] == 1 or s[k] <= (hi - lo) / 2 * (1 + Fraction(1, 10**5))


def test_shifted_anisotropic_box():
    mg = moore_greitzer()
    box = Box((-2.0, -0.5), (1.0, 3.0))
    c = prove_polynomial_metric(mg, box, degree=4)
    assert c.status == "certified", c.reason
    assert c.rate <= Fraction(1, 2)  # the box contains the equilibrium
    ok, _, reason = check_sos_certificate(mg, box, c.metric, c.rate, c.extra["sos"])
    assert ok, reason
    pts = np.vstack([box_grid(box, 41), np.random.default_rng(5).uniform(box.lower, box.upper,
                                                                         (500, 2))])
    worst, m_min, cond = sampled_condition(mg, c.metric, c.rate, pts)
    assert worst < 0 and m_min > 0 and cond <= c.cond * (1 + 1e-9)
    # the same certificate read against another box of the same shape fails
    other = Box((-1.0, -0.5), (2.0, 3.0))
    ok, _, _ = check_sos_certificate(mg, other, c.metric, c.rate, c.extra["sos"])
    assert not ok


def sampled_transverse(system, metric, rate, points):
    """Max over points of dx^T (Mdot + J^T M + M J + 2 rate M) dx / |dx|^2 for the
    dx with dx^T M f = 0 (n = 2: dx = (-w2, w1), w = M f); sympy, independent."""
    syms = sp.symbols(system.names, real=True)
    loc = dict(zip(system.names, syms, strict=True))
    m = sp.Matrix([[sp.sympify(e, locals=loc) for e in row] for row in metric])
    m_fn = sp.lambdify(syms, m, "numpy")
    dm_fn = [sp.lambdify(syms, m.diff(s), "numpy") for s in syms]
    f_fn, j_fn = system.function(), system.jacobian_function()
    worst = -np.inf
    for p in points:
        mm = np.asarray(m_fn(*p), float)
        fv = np.asarray(f_fn(0, p)).ravel()
        jj = np.asarray(j_fn(0, p))
        mdot = sum(np.asarray(d(*p), float) * fv[k] for k, d in enumerate(dm_fn))
        a = mdot + jj.T @ mm + mm @ jj + 2 * float(rate) * mm
        w = mm @ fv
        dx = np.array([-w[1], w[0]])
        worst = max(worst, dx @ a @ dx / (dx @ dx))
    return worst


def test_transverse_search_dual_metric():
    s = polar_hopf()
    box = Box((0.7, 0.0), (2.0, 2 * np.pi), periodic=(1,))
    c = prove_polynomial_metric(s, box, property="transverse_contraction", degree=2)
    assert c.status == "certified", c.reason
    assert c.property == "transverse_contraction" and c.rate > 0
    # transverse Floquet exponent of the limit cycle r = 1 is -2: no rate beats 2
    assert c.rate <= 2
    assert "dual_metric" in c.extra and "/" in c.metric[0][0]
    assert all("theta" not in e for row in c.extra["dual_metric"] for e in row)  # periodic
    ok, checks, reason = check_sos_certificate(s, box, c.metric, c.rate, c.extra["sos"],
                                               property="transverse_contraction")
    assert ok, reason
    assert any("inverse" in ch for ch in checks)
    pts = box_grid(box, 41)
    assert sampled_transverse(s, c.metric, c.rate, pts) < 0
    # tampering: a metric that is not the inverse of the dual metric
    bad = [list(r) for r in c.metric]
    bad[0][0] = bad[0][0] + " + 1/1000"
    ok, _, reason = check_sos_certificate(s, box, bad, c.rate, c.extra["sos"],
                                          property="transverse_contraction")
    assert not ok and "inverse" in reason
    # a certificate with a Finsler term is no contraction certificate
    ok, _, _ = check_sos_certificate(s, box, c.metric, c.rate, c.extra["sos"])
    assert not ok


def test_transverse_needs_contraction_at_equilibria():
    x = ca.SX.sym("x", 1)
    t = ca.SX.sym("t")
    s = System(x=x, f=x - x**3, t=t, names=("x",))
    c = prove_polynomial_metric(s, Box((-0.5,), (0.5,)), property="transverse_contraction",
                                degree=2)
    assert c.status == "not certified"


def test_exact_checker_does_not_load_the_solver():
    import subprocess
    import sys

    code = ("import sys, contraction; before = 'cvxpy' in sys.modules; "
            "import contraction._sos_check; "
            "print(before or 'cvxpy' not in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=str(__import__("pathlib").Path(__file__).parents[2]))
    assert out.stdout.strip() == "True"
