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
