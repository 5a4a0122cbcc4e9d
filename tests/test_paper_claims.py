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
    want_code, status, holds, (lo, hi) = EXPECTED[name]
    assert code == want_code
    assert out["status"] == status
    assert out.get("claim_holds") == holds
    assert lo <= out["rate"] <= hi
    if name == "transformation_eigenvalue_rate":
        assert out["rate"] < 50.0  # the eigenvalue rate itself is never reached
