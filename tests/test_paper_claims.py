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
}


def test_every_claim_spec_is_listed():
    assert {p.stem for p in CLAIMS.glob("*.yaml")} == set(EXPECTED)
    table = (ROOT / "docs" / "paper.md").read_text()
    for name in EXPECTED:
        assert f"claims/{name}.yaml" in table


@pytest.mark.parametrize("name", sorted(EXPECTED))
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
    if name == "transformation_eigenvalue_rate":
        assert out["rate"] < 50.0  # the eigenvalue rate itself is never reached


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
