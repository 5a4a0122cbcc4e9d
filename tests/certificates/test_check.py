"""The independent checker: valid certificates pass; every tampered field is caught;
changed specs and primitive files make a certificate stale."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest

from certificates.binding import binding_hash, seal
from certificates.check import check_file
from certificates.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def dmp_cert(tmp_path_factory):
    d = tmp_path_factory.mktemp("dmpcert")
    shutil.copy(ROOT / "examples/demos/A.csv", d / "A.csv")
    shutil.copy(ROOT / "examples/demos/circle.csv", d / "circle.csv")
    (d / "spec.yaml").write_text(
        "primitives:\n  A: {kind: discrete, demo: A.csv}\n"
        "  circle: {kind: rhythmic, demo: circle.csv}\n"
        "plan:\n  parallel:\n    - {primitive: A, weight: 0.7, scale: 0.5, time_scale: 2.0}\n"
        "    - {primitive: circle, weight: 0.3, time_scale: 2.0}\n")  # one tau: not re-timed
    # (tampering with a re-timed leaf: tests/compose/test_retiming.py)
    assert main(["verify", str(d / "spec.yaml"), "-o", str(d / "cert.json")]) == 0
    return d


@pytest.fixture(scope="module")
def general_cert(tmp_path_factory):
    d = tmp_path_factory.mktemp("gencert")
    shutil.copy(ROOT / "examples/systems/linear_stable.yaml", d / "spec.yaml")
    assert main(["verify", str(d / "spec.yaml"), "-o", str(d / "cert.json")]) == 0
    return d


def tampered(d: Path, edit, reseal: bool = True) -> Path:
    """The certificate with `edit` applied; by default re-sealed (as a forger would), so
    that only re-proving can catch the edit."""
    doc = json.loads((d / "cert.json").read_text())
    edit(doc)
    if reseal:
        doc = seal(doc)
    out = d / "tampered.json"
    out.write_text(json.dumps(doc))
    return out


def bump(v, factor=Fraction(11, 10)):
    q = Fraction(v["exact"]) * factor
    return {"exact": f"{q.numerator}/{q.denominator}", "float": float(q)}


def test_valid_certificates(dmp_cert, general_cert, capsys):
    for d in (dmp_cert, general_cert):
        v = check_file(d / "cert.json")
        assert v.status == "valid", v.reasons
        assert main(["check", str(d / "cert.json")]) == 0


def test_checker_imports_no_solver_or_search_code(dmp_cert, general_cert):
    """Not at import, and not while it re-proves a DMP and an ODE certificate."""
    code = ("import sys, certificates.check as c; "
            f"v = [c.check_file(r'{dmp_cert / 'cert.json'}').status, "
            f"c.check_file(r'{general_cert / 'cert.json'}').status]; "
            "bad = [m for m in sys.modules if m.split('.')[0] == 'cvxpy' or m in "
            "('contraction.prove', 'contraction.lmi', 'contraction.verify', "
            "'contraction.given_metric', 'contraction.sos', 'dmp.certify')]; print(v, bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.strip()
    assert out == "['valid', 'valid'] []"


def _set_metric_entry(doc):
    doc["metric"][0][0] = bump(doc["metric"][0][0], Fraction(1, 2))


DMP_TAMPERS = {
    "root rate": lambda d: d.update(rate=bump(d["rate"])),
    "root metric": _set_metric_entry,
    "block weight": lambda d: d["extra"].update(
        block_weight=str(Fraction(d["extra"]["block_weight"]) / 1000)),
    "coupling bound": lambda d: d["extra"].update(
        coupling_bound=str(Fraction(d["extra"]["coupling_bound"]) / 10)),
    "transformation rate": lambda d: d["children"][0]["children"][0].update(
        rate=bump(d["children"][0]["children"][0]["rate"], Fraction(3, 2))),
    "discrete phase rate": lambda d: d["children"][0]["children"][1].update(
        rate=bump(d["children"][0]["children"][1]["rate"])),
    "oscillator rate": lambda d: d["children"][1]["children"][1].update(
        rate=bump(d["children"][1]["children"][1]["rate"], Fraction(3))),
    "oscillator region": lambda d: d["children"][1]["children"][1]["region"].update(
        annulus=[0.99, 1.01]),
    # just above the exact radius rate 2 gamma^2
    "oscillator rate, slightly": lambda d: d["children"][1]["children"][1].update(
        rate=bump(d["children"][1]["children"][1]["rate"], Fraction(1000001, 1000000))),
    "oscillator metric": lambda d: d["children"][1]["children"][1].update(
        metric=[[{"exact": "1/2", "float": 0.5}]]),
    "oscillator clock": lambda d: d["children"][1]["children"][1]["region"].update(
        clock="none: the angle is a state"),
    "oscillator coordinate": lambda d: d["children"][1]["children"][1]["region"].update(
        coordinate="r", states=[d["children"][1]["children"][1]["region"]["states"][0][:-1]
                                + "r"]),
    "oscillator v box": lambda d: d["children"][1]["children"][1]["region"].update(
        box=[[0.5, 1.5]]),
    "weight in binding": lambda d: d["binding"]["plan"]["weights"].__setitem__(0, 0.1),
    "weight in binding, rehashed": lambda d: (
        d["binding"]["plan"]["weights"].__setitem__(0, 0.1),
        d.update(binding_hash=binding_hash(d["binding"]))),
    "binding hash": lambda d: d.update(binding_hash="0" * 64),
    "status": lambda d: d.update(status="not certified"),
    "property": lambda d: d.update(property="contraction"),
    "cond": lambda d: d.update(cond=1.0),
    "node region": lambda d: d.update(region={"states": "all of R^n"}),
    "discrete phase region": lambda d: d["children"][0]["children"][1].update(
        region={"box": [[-100.0, 100.0]], "states": ["0:A.s"]}),
    "oscillator states": lambda d: d["children"][1]["children"][1]["region"].update(
        states=["somewhere"]),
    "transformation region": lambda d: d["children"][0]["children"][0].update(
        region={"states": "y in [0, 1]"}),
    "transformation cond": lambda d: d["children"][0]["children"][0].update(cond=1.0),
}


@pytest.mark.parametrize("case", sorted(DMP_TAMPERS))
def test_dmp_tampering_is_invalid(dmp_cert, case):
    v = check_file(tampered(dmp_cert, DMP_TAMPERS[case]))
    assert v.status == "invalid", (case, v.status, v.reasons)


def _break_metric(doc):
    doc["metric"][0][1] = bump(doc["metric"][0][1], Fraction(-3))  # a metric that proves less


GENERAL_TAMPERS = {
    "rate": lambda d: d.update(rate=bump(d["rate"], Fraction(3))),
    "metric": _break_metric,
    "region": lambda d: d["region"]["box"][0].__setitem__(1, 5.0),
    "binding hash": lambda d: d.update(binding_hash="f" * 64),
    "cond": lambda d: d.update(cond=1.0),
}


def test_replaced_metric_of_a_given_metric_claim_is_invalid(tmp_path):
    shutil.copy(ROOT / "examples/systems/linear_claim.yaml", tmp_path / "spec.yaml")
    assert main(["verify", str(tmp_path / "spec.yaml"), "-o", str(tmp_path / "cert.json")]) == 0
    assert check_file(tmp_path / "cert.json").status == "valid"
    bad = tampered(tmp_path, lambda d: d.update(metric=[["1", "0"], ["0", "1e-18"]], cond=1.0))
    v = check_file(bad)
    assert v.status == "invalid" and "metric" in v.reasons[0]


def test_a_zero_metric_with_a_huge_rate_is_invalid(general_cert):
    """A singular metric satisfies J^T M + M J + 2 rate M <= 0 for every rate: the
    checker's exact path for constant J and M must require M > 0 (found in review)."""
    def zero(doc):
        doc["metric"] = [[{"exact": "0", "float": 0.0}] * 2] * 2
        doc["rate"] = {"exact": "1000", "float": 1000.0}

    v = check_file(tampered(general_cert, zero))
    assert v.status == "invalid", v.reasons


@pytest.mark.parametrize("case", sorted(GENERAL_TAMPERS))
def test_general_tampering_is_invalid(general_cert, case):
    v = check_file(tampered(general_cert, GENERAL_TAMPERS[case]))
    assert v.status == "invalid", (case, v.status, v.reasons)


@pytest.mark.parametrize("which", ["dmp", "general"])
def test_any_unsealed_edit_is_invalid(dmp_cert, general_cert, which):
    """Even an edit whose claim would still re-prove (halving a metric entry of a linear
    system leaves rate 0.98 provable) is caught by the certificate hash."""
    d = dmp_cert if which == "dmp" else general_cert
    v = check_file(tampered(d, _set_metric_entry, reseal=False))
    assert v.status == "invalid" and "edited" in v.reasons[0]


def test_changed_spec_or_demo_makes_it_stale(dmp_cert, general_cert, tmp_path):
    for d, old, new in ((dmp_cert, "scale: 0.5", "scale: 0.6"),
                        (general_cert, "-2*y", "-3*y")):
        work = tmp_path / d.name
        shutil.copytree(d, work)
        spec = work / "spec.yaml"
        spec.write_text(spec.read_text().replace(old, new))
        v = check_file(work / "cert.json", spec)
        assert v.status == "stale", v.reasons
        assert main(["check", str(work / "cert.json"), str(spec)]) == 1
    work = tmp_path / "demo"
    shutil.copytree(dmp_cert, work)
    lines = (work / "A.csv").read_text().splitlines()
    t, y1, y2 = lines[500].split(",")
    lines[500] = f"{t},{float(y1) + 0.01},{y2}"
    (work / "A.csv").write_text("\n".join(lines) + "\n")
    v = check_file(work / "cert.json", work / "spec.yaml")
    assert v.status == "stale" and "primitives" in v.reasons[0] and "'A'" in v.reasons[0]


def test_learned_primitive_file_changed_is_stale(tmp_path):
    assert main(["learn", str(ROOT / "examples/demos/L.csv"), "--kind", "discrete", "-o",
                 str(tmp_path / "L.json")]) == 0
    spec = tmp_path / "s.yaml"
    spec.write_text("primitives:\n  L: {kind: discrete, learned: L.json}\nplan: {primitive: L}\n")
    assert main(["verify", str(spec), "-o", str(tmp_path / "c.json")]) == 0
    assert check_file(tmp_path / "c.json").status == "valid"
    doc = json.loads((tmp_path / "L.json").read_text())
    doc["weights"][3][0] += 1.0
    (tmp_path / "L.json").write_text(json.dumps(doc))
    assert check_file(tmp_path / "c.json").status == "stale"


@pytest.mark.parametrize("content,fragment", [("{", "not a JSON"), ("[]", "format"),
                                               ('{"format": "cdmp-certificate"}', "version"),
                                               ('{"format": "cdmp-certificate", "version": 1}',
                                                "older cdmp")])
def test_bad_certificate_files_exit_2(tmp_path, capsys, content, fragment):
    p = tmp_path / "c.json"
    p.write_text(content)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_written_certificates_match_the_json_schema(dmp_cert, general_cert, tmp_path):
    import jsonschema
    schema = json.loads((ROOT / "certificates/schema/certificate-v4.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    for d in (dmp_cert, general_cert):
        jsonschema.validate(json.loads((d / "cert.json").read_text()), schema)
    bad = json.loads((dmp_cert / "cert.json").read_text())
    bad["rate"] = 0.9  # a float where an exact number is required
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)


def test_sos_certificate_is_rechecked_exactly(tmp_path):
    shutil.copy(ROOT / "examples/systems/moore_greitzer.yaml", tmp_path / "spec.yaml")
    assert main(["verify", str(tmp_path / "spec.yaml"), "-o", str(tmp_path / "cert.json")]) == 0
    doc = json.loads((tmp_path / "cert.json").read_text())
    assert doc["method"] == "sos" and float(Fraction(doc["rate"]["exact"])) > 0.45
    v = check_file(tmp_path / "cert.json")
    assert v.status == "valid", v.reasons
    bad = tampered(tmp_path, lambda d: d.update(rate=bump(d["rate"], Fraction(101, 100))))
    v = check_file(bad)
    assert v.status == "invalid" and "SOS" in v.reasons[0]


def test_a_system_hash_from_another_casadi_release_keeps_a_certificate_valid(dmp_cert,
                                                                            general_cert):
    """The hash of CasADi's serialisation changes with the release; the certificate is
    bound to the spec, the primitives and the options, and re-proven on the rebuilt
    system, so a different stored hash is noted, never believed nor fatal."""
    for d in (dmp_cert, general_cert):
        v = check_file(tampered(d, lambda doc: doc.update(system_hash="0" * 64)))
        assert v.status == "valid", v.reasons
        assert any("system_hash" in c for c in v.checks)
