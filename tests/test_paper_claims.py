"""examples/paper/claims: each stated claim gets the verdict docs/paper.md reports."""

from __future__ import annotations

import json

import pytest
from conftest import ROOT

from certificates.cli import main

CLAIMS = ROOT / "examples" / "paper" / "claims"

# spec -> (exit code, status, claim holds, proven rate range)
EXPECTED = {
    "discrete_canonical": (0, "certified", True, (1.0, 1.0)),
    "hopf_design_example": (1, "refuted", False, (0.30, 0.32)),
    "hopf_identity_annulus": (0, "certified", None, (0.75, 0.774)),
    # the exact infimum 3 * 0.8**2 - 1 = 0.92 is approached, never passed
    "hopf_radius": (0, "certified", None, (0.91, 0.92)),
    # the radius as v = 1/r^2 (what compositions use): linear, 2 gamma^2 exactly
    "hopf_inverse_square_radius": (0, "certified", True, (2.0, 2.0)),
    "hopf_radius_r6": (0, "certified", True, (1.97, 2.0)),
    "transformation_cond_1e4": (0, "certified", True, (37.0, 37.5)),
    "transformation_eigenvalue_rate": (1, "not certified", False, (45.0, 50.0)),
    # Remark 3: as stated the metric is not positive definite; made so, its rate is 2 eps^2
    # (0.5 here), half the stated 4 eps^2; the corrected statement is proven below 0.5
    "remark3_as_stated": (1, "refuted", False, None),
    "remark3_rate": (1, "refuted", False, (0.49, 0.5)),
    "remark3_corrected": (0, "certified", True, (0.49, 0.5)),
    # Sec. II-B-1 and Remark 1: the rate sum_i alpha_i lambda_i in one metric, exactly
    "parallel_combination": (0, "certified", True, (1.6, 1.6)),
    # alpha_i(t): the statable claim is the infimum 1.25 over t, approached from below
    "parallel_time_varying": (0, "certified", True, (1.23, 1.25)),
    "remark1_primitive_inputs": (0, "certified", True, (1.7, 1.7)),
    # Sec. II-B-2: min(l1, l2) is not attained for equal rates (a Jordan block); with the
    # block metric diag(1, c) the tight rate is 1 - sqrt(c) k/2 = 0.9, proven below it
    "hierarchical_as_stated": (1, "not certified", False, (0.9, 1.0)),
    "hierarchical_block_metric": (1, "refuted", False, (0.89, 0.9)),
    "hierarchical_corrected": (0, "certified", True, (0.9, 0.9)),
    "hierarchical_distinct_rates": (0, "certified", True, (1.0, 1.0)),
    # Remark 2: a transverse driver with a contracting driven part holds (rate -> the
    # driven part's 1); two transverse parts do not (a neutral relative phase, rate 0)
    "remark2_driver_transverse": (0, "certified", None, (0.98, 1.0)),
    "remark2_both_transverse": (1, "refuted", False, None),
    # only the driven part transverse: not a counterexample (slow: about 80 s)
    "remark2_driven_transverse": (0, "certified", None, (0.95, 1.0)),
    # Sec. III-A-2 in the paper's Cartesian form: the identity metric's rate in polar
    "hopf_cartesian": (0, "certified", None, (0.75, 0.774)),
    # Remark 4: the transformation system, and whole discrete / rhythmic DMPs (N = 3)
    "remark4_transformation_system": (0, "certified", None, (45.0, 50.0)),
    "remark4_discrete_dmp": (0, "certified", None, (0.9, 1.0)),
    "remark4_rhythmic_dmp": (0, "certified", None, (1.9, 2.0)),
    # Sec. II-B-3: the condition f - u contracting, on the instance of test_sequential
    "sequential_f_minus_u": (0, "certified", None, (1.9, 2.0)),
}


def test_every_claim_spec_is_listed():
    assert {p.stem for p in CLAIMS.glob("*.yaml")} == set(EXPECTED)
    table = (ROOT / "docs" / "paper.md").read_text()
    for name in EXPECTED:
        assert f"claims/{name}.yaml" in table


SLOW = {"remark2_driven_transverse"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
                                  for n in sorted(EXPECTED)])
def test_claim_verdict(name, capsys):
    code = main(["verify", str(CLAIMS / f"{name}.yaml"), "--json"])
    out = json.loads(capsys.readouterr().out)
    want_code, status, holds, span = EXPECTED[name]
    lo, hi = span or (None, None)
    assert code == want_code
    assert out["status"] == status
    assert out.get("claim_holds") == holds
    if EXPECTED[name][3] is not None:
        assert lo <= out["rate"] <= hi
    if name == "remark3_as_stated":
        assert "not positive definite" in out["reason"]
    if name in ("transformation_eigenvalue_rate", "remark4_transformation_system"):
        assert out["rate"] < 50.0  # the eigenvalue rate itself is never reached
    if name == "hierarchical_as_stated":
        assert out["rate"] < 1.0  # min(l1, l2) = 1 is a supremum, never attained
    if name == "hierarchical_block_metric":
        # the tight value with this metric, 1 - sqrt(c) k/2, where the rate is worst
        assert out["sampled_rate"] == pytest.approx(1 - 0.04**0.5 / 2, abs=1e-9)
        assert "violated" in out["reason"]
    if name == "parallel_time_varying":
        # the infimum over t of 3/2 - sin(t)/4, at t = pi/2, is what sampling finds
        assert out["sampled_rate"] == pytest.approx(1.25, abs=1e-9)
    if name == "remark2_both_transverse":
        # the relative phase is neutral everywhere: the rate at the refuting point is 0
        assert abs(out["sampled_rate"]) < 1e-9
        assert "violated" in out["reason"]


def test_remark3_algebra():
    """The corrections of Remark 3, symbolically: det M > 0 needs m_thth > tau^2
    (gamma^2 - r^2)^2 (not the stated (gamma^2 - r^2) tau^2), dx = (1, 0) is M-orthogonal
    to f, and along it the transverse rate is 2 r^2 (infimum 2 eps^2, not 4 eps^2)."""
    import sympy as sp

    r, th, g, tau, m = sp.symbols("r theta gamma tau m_thth", positive=True)
    f = sp.Matrix([r * (g**2 - r**2), 1 / tau])
    M = sp.Matrix([[1 / r**2, -tau * (g**2 - r**2) / r], [-tau * (g**2 - r**2) / r, m]])
    assert sp.simplify(M.det() - (m - tau**2 * (g**2 - r**2) ** 2) / r**2) == 0
    # the stated condition allows a negative determinant: gamma = tau = 1, r = 2
    stated = ((g**2 - r**2) * tau**2 + 1).subs({g: 1, tau: 1, r: 2})
    assert (M.det().subs({m: stated, g: 1, tau: 1, r: 2})) < 0
    dx = sp.Matrix([1, 0])
    assert sp.simplify((dx.T * M * f)[0]) == 0
    J = f.jacobian([r, th])
    Mdot = sp.Matrix(2, 2, lambda i, j: sp.diff(M[i, j], r) * f[0])  # m_thth constant in r
    Mdot[1, 1] = 0
    S = Mdot + J.T * M + M * J
    rate = sp.simplify(-(dx.T * S * dx)[0] / (2 * (dx.T * M * dx)[0]))
    assert sp.simplify(rate - 2 * r**2) == 0


def test_best_radial_metric_algebra():
    """docs/certify.md, "Oscillators": in v = 1/r^2 the Hopf radius is linear with rate
    2 gamma^2; that is the metric 4 r^-6 on r, with which the rate is 2 gamma^2 at every
    r; no radial metric m(r) > 0 beats it, since at r = gamma the flow vanishes; and the
    family r^k gives (3 + k/2) r^2 - (1 + k/2) gamma^2, whose worst case over an annulus
    around the cycle is largest at k = -6."""
    import sympy as sp

    r, g, k = sp.symbols("r gamma k", positive=True)
    f = r * (g**2 - r**2)
    v = 1 / r**2
    assert sp.simplify(sp.diff(v, r) * f - (2 - 2 * g**2 * v)) == 0
    m = sp.diff(v, r) ** 2  # the pull-back of metric 1 on v
    assert sp.simplify(m - 4 * r**-6) == 0

    def rate(metric):  # scalar: m' f + 2 m f' <= -2 rate m
        return sp.simplify(-(sp.diff(metric, r) * f + 2 * metric * sp.diff(f, r)) / (2 * metric))

    assert sp.simplify(rate(m) - 2 * g**2) == 0
    mm = sp.Function("m")(r)
    at_cycle = rate(mm).subs(r, g)
    assert sp.simplify(at_cycle - 2 * g**2) == 0  # any m: f(gamma) = 0, f'(gamma) = -2 gamma^2
    fam = sp.expand(rate(r**k))
    assert sp.simplify(fam - ((3 + k / 2) * r**2 - (1 + k / 2) * g**2)) == 0
    assert rate(sp.Integer(1)) == sp.expand(3 * r**2 - g**2)  # metric 1: 3 r_in^2 - gamma^2
    # linear in r^2, so its worst case on [r_in, r_out] is at an end: best at k = -6
    worst = [min(fam.subs({g: 1, k: kk, r: end}) for end in (sp.Rational(3, 10),
                                                              sp.Rational(3, 2)))
             for kk in range(-12, 3)]
    assert max(worst) == 2 and worst.index(2) == 6 and worst.count(2) == 1


# --- Secs. II-V statement by statement (docs/paper.md, the last section) ----------------

def _spec(name: str) -> dict:
    import yaml

    return yaml.safe_load((CLAIMS / f"{name}.yaml").read_text())


def _verify_mapping(data: dict, tmp_path, tag: str, capsys) -> tuple[int, dict]:
    import yaml

    path = tmp_path / f"{tag}.yaml"
    path.write_text(yaml.safe_dump(data))
    code = main(["verify", str(path), "--json"])
    return code, json.loads(capsys.readouterr().out)


# each instance's parts: the weight parameters and the rate of each part alone in M
PARTS = {
    "parallel_combination": (("a1", "a2"), (1, 2)),
    "remark1_primitive_inputs": (("a1", "a2", "a3"), (1, 2, 3)),
}


@pytest.mark.parametrize("name", sorted(PARTS))
def test_parallel_rate_is_the_weighted_sum_of_the_parts(name, tmp_path, capsys):
    """Sec. II-B-1 / Remark 1 on the shipped instances: each part alone (one weight 1, the
    others 0) is certified in the spec's metric at its rate lambda_i, the spec's claim is
    exactly sum_i alpha_i lambda_i, and it is tight (a claim 0.001 above is refuted)."""
    from fractions import Fraction

    data = _spec(name)
    weights, rates = PARTS[name]
    for i, lam in enumerate(rates):
        part = json.loads(json.dumps(data))
        part["system"]["parameters"] = {w: (1 if j == i else 0) for j, w in enumerate(weights)}
        part["rate"] = lam
        code, out = _verify_mapping(part, tmp_path, f"part{i}", capsys)
        assert (code, out["status"], out["claim_holds"]) == (0, "certified", True), out
    alphas = [Fraction(str(data["system"]["parameters"][w])) for w in weights]
    assert Fraction(str(data["rate"])) == sum(a * lam for a, lam in zip(alphas, rates, strict=True))
    above = dict(data, rate=float(Fraction(str(data["rate"])) + Fraction(1, 1000)))
    code, out = _verify_mapping(above, tmp_path, "above", capsys)
    assert (code, out["status"]) == (1, "refuted"), out


def _sympy_field(name: str, params: dict | None = None):
    """The spec's dynamics (its parameters, or `params` instead) and metric as SymPy
    expressions (test code reading its own files)."""
    import sympy as sp

    data = _spec(name)
    states = data["system"]["states"]
    syms = {s: sp.Symbol(s, real=True) for s in states}
    given = params if params is not None else (data["system"].get("parameters") or {})
    values = {sp.Symbol(k): sp.Rational(str(v)) for k, v in given.items()}
    names = set(data["system"].get("parameters") or {}) | set(given)
    loc = dict(syms, t=sp.Symbol("t", real=True), **{k: sp.Symbol(k) for k in names})
    f = sp.Matrix([sp.sympify(data["system"]["dynamics"][s], locals=loc).subs(values)
                   for s in states])
    metric = None
    if "metric" in data:
        metric = sp.Matrix([[sp.sympify(str(e), locals=loc).subs(values) for e in row]
                            for row in data["metric"]])
    return f, [syms[s] for s in states], data, metric


def test_parallel_instances_algebra():
    """The parts of parallel_combination / remark1_primitive_inputs are J_i = -lambda_i I
    + M^-1 K_i with K_i skew, so M J_i + J_i^T M = -2 lambda_i M exactly; Remark 1 is
    Sec. II-B-1: with sum alpha_i = 1, f + sum_i alpha_i B p_i = sum_i alpha_i (f + B p_i)."""
    import sympy as sp

    for name, (weights, rates) in PARTS.items():
        f, x, data, M = _sympy_field(name)
        a = [sp.Rational(str(data["system"]["parameters"][w])) for w in weights]
        for i, lam in enumerate(rates):
            fi = _sympy_field(name, {w: (1 if j == i else 0) for j, w in enumerate(weights)})[0]
            J = fi.jacobian(x)
            assert sp.simplify(M * J + J.T * M + 2 * lam * M) == sp.zeros(2, 2)
        J = f.jacobian(x)
        combined = sum(ai * li for ai, li in zip(a, rates, strict=True))
        assert sp.simplify(M * J + J.T * M + 2 * combined * M) == sp.zeros(2, 2)
    # Remark 1's identity, for any f, B p_i and weights summing to one
    fx, p1, p2, p3, a1, a2 = sp.symbols("f p1 p2 p3 alpha1 alpha2")
    a3 = 1 - a1 - a2
    assert sp.expand(fx + a1 * p1 + a2 * p2 + a3 * p3
                     - (a1 * (fx + p1) + a2 * (fx + p2) + a3 * (fx + p3))) == 0


def test_remark1_periodic_input_gives_a_periodic_solution():
    """Remark 1's second claim on remark1_primitive_inputs.yaml (2 pi-periodic input): x(t)
    and x(t + 2 pi) are two solutions, so |x(t + T) - x(t)|_M decays at the certified rate
    1.7, and x converges to a T-periodic solution (checked by RK4 with dt = 1e-3)."""
    import casadi as ca
    import numpy as np

    from certificates.general import load_general_spec

    prob = load_general_spec(CLAIMS / "remark1_primitive_inputs.yaml")
    xs_, ts_ = prob.system.x, prob.system.t
    # the system is affine in x: f = J x + d(t), J constant (checked), d read off the graph
    jac = ca.Function("J", [xs_, ts_], [ca.jacobian(prob.system.f, xs_)])
    J = np.array(jac([0.3, -0.2], 0.7))
    assert np.array_equal(J, np.array(jac([-0.5, 0.9], 2.0)))
    M = np.array(ca.DM(ca.evalf(prob.metric)))
    rate, T, dt = float(prob.rate), 2 * np.pi, 1e-3
    n_per = int(round(T / dt))
    dt = T / n_per
    n = 4 * n_per
    half = np.arange(2 * n + 1) * dt / 2  # every RK4 stage time
    d = np.array(ca.Function("f", [xs_, ts_], [prob.system.f]).map(len(half))(
        np.zeros((2, len(half))), half[None, :])).T
    x, xs = np.array([0.9, -0.7]), []
    for k in range(n + 1):
        xs.append(x)
        if k == n:
            break
        d0, dh, d1 = d[2 * k], d[2 * k + 1], d[2 * k + 2]
        k1 = J @ x + d0
        k2 = J @ (x + dt / 2 * k1) + dh
        k3 = J @ (x + dt / 2 * k2) + dh
        k4 = J @ (x + dt * k3) + d1
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    xs = np.array(xs)
    d = xs[n_per:] - xs[:-n_per]  # x(t + T) - x(t), t in [0, 3T]
    dist = np.sqrt(np.einsum("ij,jk,ik->i", d, M, d))
    t = np.arange(len(dist)) * dt
    assert dist[0] > 0.1
    assert np.all(dist <= np.exp(-rate * t) * dist[0] * (1 + 1e-6) + 1e-12)
    assert dist[-1] < 1e-6 * dist[0]  # three periods later: periodic to 1e-6


def test_hierarchical_algebra():
    """Sec. II-B-2 on the shipped instances. Equal rates: J = [[-l, 0], [k, -l]] is a Jordan
    block, exp(J t) = e^(-l t) [[1, 0], [k t, 1]], so e^(l t) |exp(J t)| is unbounded and no
    metric with a I <= M <= b I proves rate l = min(l1, l2). With diag(1, c) the condition
    is 4 (l1 - lam)(l2 - lam) >= c k^2 (compose.hierarchical_combination's, with its
    driven-first block weight 1/c): for equal rates lam = l - sqrt(c) k/2 (0.9 for the
    shipped c = 0.04). Distinct rates: the eigenvector metric proves min(l1, l2) itself."""
    import sympy as sp

    t, k, c, lam = sp.symbols("t k c lambda", positive=True)
    l = sp.Symbol("l", positive=True)
    J = sp.Matrix([[-l, 0], [k, -l]])
    E = sp.simplify((J * t).exp())
    assert sp.simplify(E - sp.exp(-l * t) * sp.Matrix([[1, 0], [k * t, 1]])) == sp.zeros(2, 2)
    assert sp.limit((sp.exp(l * t) * E)[1, 0], t, sp.oo) == sp.oo
    # block metric diag(1, c): the 2x2 condition and its tight rate
    l1, l2 = sp.symbols("l1 l2", positive=True)
    Jg = sp.Matrix([[-l1, 0], [k, -l2]])
    D = sp.diag(1, c)
    S = -(D * Jg + Jg.T * D + 2 * lam * D)  # must be PSD
    assert sp.factor(S.det()) == sp.factor(c * (4 * (l1 - lam) * (l2 - lam) - c * k**2))
    tight = sp.solve(sp.Eq(S.det().subs({l1: 1, l2: 1}), 0), lam)
    assert 1 - sp.sqrt(c) * k / 2 in tight
    data = _spec("hierarchical_block_metric")["system"]["parameters"]
    shipped = (1 - sp.sqrt(sp.Rational(str(data["c"]))) * sp.Rational(str(data["k"])) / 2)
    assert shipped == sp.Rational(str(_spec("hierarchical_corrected")["rate"]))
    # compose's convention: diag(M1 = driven, c' M2 = driver), 4 c' (l1 - l)(l2 - l) >= k^2
    assert sp.simplify((4 * (1 / c) * (l1 - lam) * (l2 - lam) - k**2) * c
                       - (4 * (l1 - lam) * (l2 - lam) - c * k**2)) == 0
    # distinct rates: the spec's metric proves min(l1, l2) = l1 exactly (PSD, singular)
    f, x, data, Md = _sympy_field("hierarchical_distinct_rates")
    Jd = f.jacobian(x)
    pars = data["system"]["parameters"]
    lmin = min(sp.Rational(str(pars["l1"])), sp.Rational(str(pars["l2"])))
    assert lmin == sp.Rational(str(data["rate"]))
    Q = -(Md * Jd + Jd.T * Md + 2 * lmin * Md)
    assert Q.det() == 0 and all(ev >= 0 for ev in Q.eigenvals())
    above = -(Md * Jd + Jd.T * Md + 2 * (lmin + sp.Rational(1, 100)) * Md)
    assert not all(ev >= 0 for ev in above.eigenvals())  # and nothing above it


def test_remark2_two_oscillators_keep_their_relative_phase():
    """Remark 2 read inclusively fails: in remark2_both_transverse.yaml the relative phase
    theta1 - theta2 is conserved, and the displacement (0, 1, 0, -1) is orthogonal to f in
    the spec's metric I everywhere and neutral (J d = 0): rate 0 for every state."""
    import sympy as sp

    f, x, _, M = _sympy_field("remark2_both_transverse")
    assert sp.simplify(f[1] - f[3]) == 0  # d/dt (theta1 - theta2) = 0
    d = sp.Matrix([0, 1, 0, -1])
    assert sp.simplify((d.T * M * f)[0]) == 0
    assert sp.simplify(f.jacobian(x) * d) == sp.zeros(4, 1)


def test_hopf_polar_form_and_the_angle_convention():
    """Sec. III-A-2 / Remark 3: Eq. canonical_system_andronov in polar coordinates is
    r' = r (gamma^2 - r^2) and theta' = 1/tau for the angle atan2(x2, x1) (the phase
    s_r = arctan(x2/x1) of Sec. III-A-2, read four-quadrant); Remark 3's
    theta = arctan(x1/x2) turns the other way, theta' = -1/tau; arctan(x2/x1) itself has
    period pi in the angle (it cannot tell antipodal points apart), so s_r needs atan2."""
    import sympy as sp

    x1, x2 = sp.symbols("x1 x2", real=True)
    g, tau = sp.symbols("gamma tau", positive=True)
    r2 = x1**2 + x2**2
    f = sp.Matrix([(g**2 - r2) * x1 - x2 / tau, x1 / tau + (g**2 - r2) * x2])
    r = sp.sqrt(r2)
    rdot = (sp.Matrix([r]).jacobian([x1, x2]) * f)[0]
    assert sp.simplify(rdot - r * (g**2 - r2)) == 0

    def rate_of(angle):
        return sp.simplify((sp.Matrix([angle]).jacobian([x1, x2]) * f)[0])

    assert rate_of(sp.atan2(x2, x1)) == 1 / tau
    assert rate_of(sp.atan(x2 / x1)) == 1 / tau
    assert rate_of(sp.atan(x1 / x2)) == -1 / tau  # Remark 3's definition
    phi = sp.Symbol("phi", real=True)
    a = sp.atan(sp.sin(phi) / sp.cos(phi))
    assert sp.simplify(a.subs(phi, sp.pi / 3) - a.subs(phi, sp.pi / 3 + sp.pi)) == 0


def test_von_mises_centres_of_the_paper_repeat_a_basis():
    """Sec. III-B-2: c_i = 2 pi (i-1)/(N-1) puts c_1 = 0 and c_N = 2 pi at one phase, so
    psi_1 = psi_N and the regression matrix A (N x P) has rank N - 1: A A^T is singular
    and the paper's W = B A^T (A A^T)^-1 does not exist. cdmp's c_i = 2 pi (i-1)/N
    (dmp.basis.von_mises_centres) gives full rank."""
    import numpy as np

    from dmp import basis

    n, P = 10, 1200
    phase = 2 * np.pi * np.arange(P) / P

    def features(c, h):
        psi = np.exp(h[:, None] * (np.cos(phase[None, :] - c[:, None]) - 1))
        return psi / psi.sum(axis=0)

    h = np.full(n, 2.5 * n)
    paper = 2 * np.pi * np.arange(n) / (n - 1)
    A = features(paper, h)
    assert np.allclose(A[0], A[-1], atol=1e-12)
    assert np.linalg.matrix_rank(A) == n - 1
    c, hc = basis.von_mises_centres(n)
    assert np.linalg.matrix_rank(features(c, hc)) == n


def test_forcing_and_learning_algebra():
    """Secs. III-B to III-D as written, and the one inconsistency: the imitation target
    b_d = tau^2 ydd + alpha_z tau yd + alpha_z beta_z (y - g) is the transformation system
    solved for F (S = I, z = tau yd); the transformation system is critically damped for
    beta_z = alpha_z/4 at every tau (not only tau = 1), double eigenvalue -alpha_z/(2 tau);
    Sec. IV-A's input p = F + alpha_z beta_z g^(d) with g = 0 is the same system; but the
    discrete regression features a_d = s sigma(s) are s times the forcing's features
    sigma(s) (which already carry the factor s), so the literal fit is off by s: cdmp
    uses sigma(s) in both (dmp.basis.gaussian_features)."""
    import sympy as sp

    t = sp.Symbol("t")
    tau, az, bz, g, F = sp.symbols("tau alpha_z beta_z g F", positive=True)
    lam = sp.Symbol("lambda")
    y = sp.Function("y")(t)
    z = tau * y.diff(t)
    zdot_rhs = (az * (bz * (g - y) - z) + F) / tau
    Fsol = sp.solve(sp.Eq(z.diff(t), zdot_rhs), F)[0]
    target = tau**2 * y.diff(t, 2) + az * tau * y.diff(t) + az * bz * (y - g)
    assert sp.simplify(Fsol - target) == 0
    char = sp.Poly(tau**2 * lam**2 + az * tau * lam + az * bz, lam)
    assert sp.simplify(char.discriminant().subs(bz, az / 4)) == 0
    assert sp.factor(sp.discriminant(char.as_expr(), lam)) == sp.factor(tau**2 * az * (az - 4 * bz))
    assert sp.solve(char.as_expr().subs(bz, az / 4), lam) == [-az / (2 * tau)]
    p = F + az * bz * g
    assert sp.simplify((az * (bz * (0 - y) - z) + p) - (az * (bz * (g - y) - z) + F)) == 0
    s = sp.Symbol("s", positive=True)
    psi = sp.symbols("psi1:4", positive=True)
    sigma = [s * q / sum(psi) for q in psi]
    a_d = [s * v for v in sigma]
    assert all(sp.simplify(a / v) == s for a, v in zip(a_d, sigma, strict=True))


def test_time_scaling_readings():
    """Sec. III-E and Remark 5. Let Y be the demo, reproduced exactly: F(s_d(u)) =
    tau_d^2 Y'' + alpha_z tau_d Y' + alpha_z beta_z (Y - g_d), s_d(u) = exp(-alpha_s u/tau_d).
    (a) Sec. III-E, S = kappa_s I, g = y0 + kappa_s g_d, tau = kappa_t tau_d (the phase
    slowed with it): y0 + kappa_s Y(t/kappa_t) solves the DMP exactly, y0 + kappa_s
    Y(kappa_t t), as the paper writes it, only for kappa_t = 1. (b) Remark 5: the input
    kappa_s p(kappa_t t) into the demo's system (tau_d kept) reproduces kappa_s Y(kappa_t t)
    only up to kappa_s ((kappa_t^2 - 1) tau_d^2 Y'' + (kappa_t - 1) alpha_z tau_d Y'): exact
    iff kappa_t = 1, unless the transformation system is re-timed too (cdmp: exact
    re-timing, docs/dmp.md choice 5). (c) Remark 5's initial condition: with input kappa_s p
    (no alpha_z beta_z y0 in it) the difference y - kappa_s Y from y(0) = y0 solves the
    homogeneous system and decays: y0 is forgotten, the limit is kappa_s Y, not
    y0 + kappa_s Y; the offset input alpha_z beta_z y_off gives y_off + kappa_s Y."""
    import sympy as sp

    t, u = sp.symbols("t u", real=True)
    taud, az, bz, ks, kt, y0, gd, a_s = sp.symbols(
        "tau_d alpha_z beta_z kappa_s kappa_t y0 g_d alpha_s", positive=True)
    Y = sp.Function("Y")

    def forcing_along(uu):  # the learned forcing at the demo's phase s_d(uu)
        return (taud**2 * Y(u).diff(u, 2) + az * taud * Y(u).diff(u)
                + az * bz * (Y(u) - gd)).subs(u, uu)

    def dmp_residual(y, tau, g, S, forcing):
        return tau**2 * y.diff(t, 2) + az * tau * y.diff(t) + az * bz * (y - g) - S * forcing

    tau = kt * taud
    g = y0 + ks * gd
    # the canonical system with tau = kt taud: s(t) = s_d(t/kt), so F(s(t)) = forcing(t/kt)
    s_of_t = sp.exp(-a_s * t / tau)
    assert sp.simplify(s_of_t - sp.exp(-a_s * (t / kt) / taud)) == 0
    exact = dmp_residual(y0 + ks * Y(t / kt), tau, g, ks, forcing_along(t / kt))
    assert sp.simplify(exact.doit()) == 0
    as_written = dmp_residual(y0 + ks * Y(kt * t), tau, g, ks, forcing_along(t / kt)).doit()
    assert sp.simplify(as_written.subs(kt, 1)) == 0
    assert sp.simplify(as_written) != 0
    # (b) Remark 5: tau_d kept, input ks p(kt t), p = F + az bz gd; target ks Y(kt t)
    rem5 = dmp_residual(ks * Y(kt * t), taud, 0, ks, forcing_along(kt * t) + az * bz * gd).doit()
    expected = ks * ((kt**2 - 1) * taud**2 * Y(u).diff(u, 2)
                     + (kt - 1) * az * taud * Y(u).diff(u)).subs(u, kt * t).doit()
    assert sp.simplify(rem5 - expected) == 0
    # (c) the initial condition is forgotten: e = y - ks Y(.) with e(0) = y0, e'(0) = 0
    a = az / (2 * taud)
    e = y0 * (1 + a * t) * sp.exp(-a * t)
    hom = (taud**2 * e.diff(t, 2) + az * taud * e.diff(t) + az * bz * e).subs(bz, az / 4)
    assert sp.simplify(hom) == 0
    assert e.subs(t, 0) == y0 and sp.simplify(e.diff(t).subs(t, 0)) == 0
    assert sp.limit(e, t, sp.oo) == 0


def test_activation_function_as_written():
    """Eq. activation_function: the cubic smoothstep ramps are C1 (value and slope match
    at t1..t4) and stay in [0, 1]; cdmp's dmp.combine.window is the same function."""
    import numpy as np
    import sympy as sp

    from dmp.combine import window

    t = sp.Symbol("t", real=True)
    t1, t2, t3, t4 = (sp.Rational(v) for v in ("1/2", "3/2", "5/2", "4"))
    up = 3 * ((t - t1) / (t2 - t1))**2 - 2 * ((t - t1) / (t2 - t1))**3
    down = 1 - 3 * ((t - t3) / (t4 - t3))**2 + 2 * ((t - t3) / (t4 - t3))**3
    for expr, a, b, va, vb in ((up, t1, t2, 0, 1), (down, t3, t4, 1, 0)):
        assert expr.subs(t, a) == va and expr.subs(t, b) == vb
        assert expr.diff(t).subs(t, a) == 0 and expr.diff(t).subs(t, b) == 0
    grid = np.linspace(0, 5, 501)
    paper = [0.0 if x < t1 else float(up.subs(t, x)) if x < t2 else 1.0 if x < t3
             else float(down.subs(t, x)) if x < t4 else 0.0 for x in grid]
    ours = [window(float(x), (0.5, 1.5, 2.5, 4.0)) for x in grid]
    assert np.allclose(paper, ours, atol=1e-12)
    assert min(ours) >= 0 and max(ours) <= 1
