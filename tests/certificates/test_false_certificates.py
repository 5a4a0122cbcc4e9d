"""No false claim reaches `cdmp check` or `cdmp gate` (issue #18).

Each test writes a spec, runs the real CLI, and, where a forger would, edits the
certificate and re-seals it with the project's own (public) `seal`.
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest

from certificates.binding import seal
from certificates.check import check_file
from certificates.cli import main
from certificates.gate import run_gate


def spec(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def verify(path: Path, *extra) -> tuple[int, dict | None]:
    out = path.with_suffix(".cert.json")
    code = main(["verify", str(path), "-o", str(out), *extra])
    return code, (json.loads(out.read_text()) if out.exists() else None)


def forge(cert: Path, **fields) -> Path:
    doc = json.loads(cert.read_text())
    doc.update(fields)
    cert.write_text(json.dumps(seal(doc)))
    return cert


ONE_D = "system: {{states: [x], dynamics: {{x: \"{f}\"}}}}\nregion: {{box: {{x: [-1, 1]}}}}\n"


# --- 1. a claim is the number the user wrote, never rounded -------------------------------
@pytest.mark.parametrize("claim", ["1.0000000000001", "1.00000000000000000001",
                                   "1.0000000000000002"])
def test_claim_a_hair_above_the_truth_is_never_certified(tmp_path, claim, capsys):
    p = spec(tmp_path, ONE_D.format(f="-x") + f"metric: [[1]]\nrate: {claim}\n")
    code, doc = verify(p)
    assert code == 1
    assert doc["status"] != "certified" and doc["claim_holds"] is False
    assert Fraction(doc["claim_rate"]["exact"]) == Fraction(claim)  # exactly as written
    cert = p.with_suffix(".cert.json")
    assert check_file(cert).status == "not certified"
    assert main(["check", str(cert)]) == 1
    assert [r.status for r in run_gate(tmp_path)] == ["not certified"]
    assert main(["gate", str(tmp_path)]) == 1
    assert claim in capsys.readouterr().out  # the claim is shown as written


def test_claim_exactly_at_the_truth_holds(tmp_path):
    p = spec(tmp_path, ONE_D.format(f="-x") + "metric: [[1]]\nrate: 1.0\n")
    code, doc = verify(p)
    assert code == 0 and doc["claim_holds"] is True
    assert check_file(p.with_suffix(".cert.json")).status == "valid"


def test_json_spec_claims_are_exact_too(tmp_path):
    from certificates.general import load_general_spec

    p = tmp_path / "spec.json"
    p.write_text('{"system": {"states": ["x"], "dynamics": {"x": "-x"}}, '
                 '"region": {"box": {"x": [-1, 1]}}, "rate": 1.00000000000000000001}')
    assert load_general_spec(p).rate == Fraction("1.00000000000000000001")


# --- 2. the checker derives its verdict, it does not read it -------------------------------
REFUTED_2D = ("system: {states: [x, y], dynamics: {x: \"-x + 4*y\", y: \"-3*y\"}}\n"
              "region: {box: {x: [-1, 1], y: [-1, 1]}}\n"
              "metric: [[1, 1], [1, 4]]\nrate: 5.0\n")


def test_forged_status_of_a_refuted_claim_is_invalid(tmp_path):
    p = spec(tmp_path, REFUTED_2D)
    code, doc = verify(p)
    assert code == 1 and doc["status"] == "refuted"
    cert = forge(p.with_suffix(".cert.json"), status="certified", claim_holds=True,
                 reason=None)
    v = check_file(cert)
    assert v.status == "invalid" and "claims rate 5" in v.reasons[0]
    assert main(["check", str(cert)]) == 1
    assert [r.status for r in run_gate(tmp_path)] == ["invalid"]


def test_forged_claim_fields_are_compared_with_the_spec(tmp_path):
    p = spec(tmp_path, ONE_D.format(f="-2*x") + "metric: [[1]]\nrate: 1.5\n")
    code, doc = verify(p)
    assert code == 0
    cert = p.with_suffix(".cert.json")
    # the stored rate (2) would still prove the spec's claim: only a comparison catches it
    forge(cert, claim_rate={"exact": "1/1", "float": 1.0})
    assert check_file(cert).status == "invalid"
    forge(cert, claim_rate=doc["claim_rate"], claim_holds=None)
    assert check_file(cert).status == "invalid"


def test_forged_rate_lowered_to_dodge_nothing(tmp_path):
    """A stored rate below the spec's claim is refused even though it re-proves."""
    p = spec(tmp_path, ONE_D.format(f="-2*x") + "metric: [[1]]\nrate: 1.5\n")
    verify(p)
    cert = forge(p.with_suffix(".cert.json"), rate={"exact": "1/1", "float": 1.0})
    v = check_file(cert)
    assert v.status == "invalid" and "below it" in v.reasons[0]


def test_claim_added_to_a_spec_after_certification_is_stale(tmp_path):
    p = spec(tmp_path, ONE_D.format(f="-x") + "metric: [[1]]\n")
    assert verify(p)[0] == 0
    p.write_text(p.read_text() + "rate: 3\n")
    assert check_file(p.with_suffix(".cert.json")).status == "stale"


def test_honest_refusal_is_not_certified_and_downgrade_without_reason_is_invalid(tmp_path):
    p = spec(tmp_path, ONE_D.format(f="x") + "metric: [[1]]\n")
    code, doc = verify(p)
    assert code == 1 and doc["status"] == "not certified"
    cert = p.with_suffix(".cert.json")
    v = check_file(cert)
    assert v.status == "not certified" and "not certified" in v.reasons[0]
    forge(cert, reason=None)
    assert check_file(cert).status == "invalid"
    forge(cert, reason="fine", claim_holds=True)
    assert check_file(cert).status == "invalid"
    forge(cert, status="proven")
    assert check_file(cert).status == "invalid"


# --- 6. the gate reports every item ---------------------------------------------------------
def test_gate_reports_every_item_when_one_cannot_be_rechecked(tmp_path, capsys):
    good = spec(tmp_path, ONE_D.format(f="-x"), "a_good.yaml")
    assert verify(good)[0] == 0
    tv = spec(tmp_path, ONE_D.format(f="-x + 0.1*sin(t)"), "b_time.yaml")  # no region.time
    code, doc = verify(tv)
    assert code == 1 and "t_range" in doc["reason"]
    forge(tv.with_suffix(".cert.json"), status="certified", reason=None,
          rate={"exact": "1/2", "float": 0.5}, metric=[[{"exact": "1/1", "float": 1.0}]])
    also = spec(tmp_path, ONE_D.format(f="-3*x"), "c_also.yaml")
    assert verify(also)[0] == 0
    (tmp_path / "d_broken.cert.json").write_text("{not json")
    spec(tmp_path, ONE_D.format(f="-x"), "d_broken.yaml")
    capsys.readouterr()
    assert main(["gate", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    rows = {Path(r.item).name: r.status for r in run_gate(tmp_path)}
    assert rows == {"a_good.yaml": "valid", "b_time.yaml": "invalid",
                    "c_also.yaml": "valid", "d_broken.yaml": "invalid"}
    assert "2/4 certified" in out
    assert check_file(tv.with_suffix(".cert.json")).status == "invalid"
    assert main(["check", str(tv.with_suffix(".cert.json"))]) == 1
