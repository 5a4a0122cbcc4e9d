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
    # no region.time, and a Jacobian that depends on t: nothing can re-prove it
    tv = spec(tmp_path, ONE_D.format(f="-(1 + 0.5*sin(t))*x"), "b_time.yaml")
    code, doc = verify(tv)
    assert code == 1 and "t_range" in doc["reason"]
    forge(tv.with_suffix(".cert.json"), status="certified", reason=None, cond=2.0,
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


# --- 4. definedness is checked on the expressions as written -------------------------------
@pytest.mark.parametrize("f", [
    "-sqrt(x)*sqrt(x)",                 # CasADi folds to -x
    "-(x**0.5)**2",                     # likewise
    "-x**0.5*x**0.5",
    "-x + 0*log(x)",                    # folds to -x
    "-x + log(x) - log(x)",
    "-x*x/x",                           # folds to -x; undefined at 0
    "-(1/x)*x*x",
    "-x + x**-1*x - 1",
    "-x*exp(log(x))/x",
    "-asin(sin(x)) + 0*acos(3*x)",      # acos of values outside [-1, 1]
    "-x + 0*tan(2*x)",                  # tan has a pole at x = pi/4 < 1
])
def test_simplified_away_domain_restrictions_are_refused(tmp_path, f):
    p = spec(tmp_path, ONE_D.format(f=f))
    code, doc = verify(p)
    assert code == 1 and doc["status"] != "certified", f
    assert "not proven defined" in doc["reason"] or "not proven finite" in doc["reason"]
    code, doc = verify(spec(tmp_path, ONE_D.format(f=f) + "metric: [[1]]\nrate: 1\n", "c.yaml"))
    assert code == 1 and doc["status"] != "certified", f


@pytest.mark.parametrize("f, box", [("-sqrt(x)*sqrt(x)", "[0, 1]"), ("-x*x/x", "[0.5, 1]"),
                                    ("-x + 0*log(x)", "[0.25, 2]"),
                                    ("-x + 0*tan(x)", "[-1, 1]")])
def test_where_the_expression_is_defined_it_is_certified(tmp_path, f, box):
    p = spec(tmp_path, f"system: {{states: [x], dynamics: {{x: \"{f}\"}}}}\n"
                       f"region: {{box: {{x: {box}}}}}\nmetric: [[1]]\nrate: 0.9\n")
    code, doc = verify(p)
    assert code == 0, doc["reason"]
    assert check_file(p.with_suffix(".cert.json")).status == "valid"


def test_a_metric_is_checked_as_written_too(tmp_path):
    p = spec(tmp_path, ONE_D.format(f="-x") + "metric: [[\"1 + 0*sqrt(x)\"]]\nrate: 1\n")
    code, doc = verify(p)
    assert code == 1 and "metric[0][0]" in doc["reason"]


# --- relatives: a constant is the number written, never a folded float ----------------------
@pytest.mark.parametrize("f, claim, holds", [
    ("-3*(0.3333333333333333*x)", "1", False),            # exactly 0.9999999999999999
    ("-3*(0.3333333333333333*x)", "0.9999999999999999", True),
    ("-0.1*x*3", "0.3", True),                            # CasADi: 0.30000000000000004
    ("-0.1*x*3", "0.30000000000000004", False),
    ("-0.3*x", "0.3", True),                              # the float 0.3 is below 3/10
    ("-0.1*x", "0.10000000000000001", False),             # the float 0.1 is above 1/10
    ("-(x*0.1 + x*0.2)", "0.3", True),
    ("-(x*0.1 + x*0.2)", "0.30000000000000004", False),
    ("-a*x", "0.10000000000000001", False),               # a parameter: a = 0.1 exactly
    ("-x/3*3", "1", True),
    ("-x/49*49", "1", True),                              # 1/49*49 is 0.9999999999999999 in floats
    ("-x*(1 + 1e-17)", "1.00000000000000001", True),
    ("-x*(1 + 1e-17)", "1.000000000000000011", False),
])
def test_constants_are_exact_decimals(tmp_path, f, claim, holds):
    text = (f"system: {{states: [x], parameters: {{a: 0.1}}, dynamics: {{x: \"{f}\"}}}}\n"
            f"region: {{box: {{x: [-1, 1]}}}}\nmetric: [[1]]\nrate: {claim}\n")
    code, doc = verify(spec(tmp_path, text))
    assert (code == 0) is holds, (f, claim, doc["reason"])
    assert doc["claim_holds"] is holds
    assert check_file(tmp_path / "spec.cert.json").status == ("valid" if holds else
                                                               "not certified")


def test_region_bounds_are_rounded_outward(tmp_path):
    """The proven box contains the decimals as written (0.9 is above the float 0.9)."""
    p = spec(tmp_path, "system: {states: [x], dynamics: {x: \"-x\"}}\n"
                       "region: {box: {x: [0.9, 1.1]}}\n")
    _, doc = verify(p)
    lo, hi = doc["region"]["box"][0]
    assert Fraction(lo) <= Fraction("0.9") and Fraction(hi) >= Fraction("1.1")


def test_irrational_constants_are_enclosed(tmp_path):
    """pi is not the float pi: a claim between the two is not certified."""
    import math

    between = Fraction(math.pi) + Fraction(1, 10**17)  # math.pi < between < pi
    assert Fraction(math.pi) < between < Fraction("3.14159265358979323846")
    p = spec(tmp_path, ONE_D.format(f="-pi*x") + f"metric: [[1]]\nrate: {float(between)!r}\n")
    assert verify(p)[0] == 1


# --- 3. periodic states are proven periodic, not declared -----------------------------------
HOPF_POLAR = ("system: {{states: [r, theta], dynamics: {{r: \"{fr}\", theta: \"1\"}}}}\n"
              "region: {{box: {{r: [0.9, 1.1], theta: [0, {width}]}}, periodic: [theta]}}\n"
              "property: transverse_contraction\n")
TWO_PI = "6.283185307179586"


def test_a_non_periodic_metric_on_a_glued_box_is_refused_and_a_forgery_is_invalid(tmp_path):
    text = HOPF_POLAR.format(fr="r*(1 - r**2)", width=TWO_PI) + (
        "metric: [[\"exp(-1.2*theta)/r**2\", 0], [0, \"exp(-1.2*theta)\"]]\nrate: 2.02\n"
        "options: {budget: 20000}\n")
    p = spec(tmp_path, text)
    code, doc = verify(p)
    assert code == 1 and doc["status"] != "certified"
    assert "periodic state 'theta'" in doc["reason"] and "metric[0][0]" in doc["reason"]
    cert = forge(p.with_suffix(".cert.json"), status="certified", reason=None,
                 claim_holds=True, rate={"exact": "53/25", "float": 2.12})
    v = check_file(cert)
    assert v.status == "invalid" and "periodic" in v.reasons[0]


@pytest.mark.parametrize("fr, width", [
    ("r*(1 - r**2) + 0.01*theta", TWO_PI),          # f not periodic
    ("r*(1 - r**2) + 0.01*sin(theta)", "3.0"),      # box narrower than the period
    ("r*(1 - r**2) + 0.01*sin(theta)", "6.28"),     # not one period (2 pi to 12 digits)
    ("r*(1 - r**2) + 0.01*sin(theta/2)", TWO_PI),   # period 4 pi
])
def test_non_periodic_dynamics_are_refused_by_every_method(tmp_path, fr, width):
    for tail in ("", "metric: [[\"1/r**2\", 0], [0, 1]]\n", "options: {method: sos}\n"):
        code, doc = verify(spec(tmp_path, HOPF_POLAR.format(fr=fr, width=width) + tail))
        assert code == 1 and doc["status"] != "certified", (fr, width, tail)
        assert any(w in doc["reason"] for w in ("periodic", "not applicable")), doc["reason"]


def test_the_contraction_property_checks_periodicity_too(tmp_path):
    text = ("system: {states: [x, a], dynamics: {x: \"-x + 0.01*a\", a: \"-0.5*sin(a)\"}}\n"
            "region: {box: {x: [-1, 1], a: [0, 6.283185307179586]}, periodic: [a]}\n")
    code, doc = verify(spec(tmp_path, text))
    assert code == 1 and "periodic state 'a'" in doc["reason"]


@pytest.mark.parametrize("fr, width", [
    ("r*(1 - r**2) + 0.01*r*sin(theta)", TWO_PI),
    ("r*(1 - r**2) + 0.01*r*cos(2*theta)", "3.141592653589793"),  # half a turn
    ("r*(1 - r**2) + 0.01*r*sin(2*pi*theta)", "1"),                # period 1, exactly
])
def test_periodic_dynamics_are_accepted(width, fr):
    import casadi as ca
    import yaml

    from certificates.general import general_problem_from_mapping
    from contraction.periodic import periodicity_problem

    prob = general_problem_from_mapping(yaml.safe_load(HOPF_POLAR.format(fr=fr, width=width)),
                                        "spec")
    assert periodicity_problem(prob.system, prob.region) is None
    m = ca.SX(2, 2)
    m[0, 0], m[1, 1] = 1, 2 + ca.cos(prob.system.x[1])
    assert (periodicity_problem(prob.system, prob.region, m) is None) is (width == TWO_PI)


def test_one_turn_is_covered_by_the_proven_box(tmp_path):
    import math

    from certificates.general import load_general_spec

    p = spec(tmp_path, HOPF_POLAR.format(fr="r*(1 - r**2)", width=TWO_PI))
    hi = load_general_spec(p).region.upper[1]
    assert hi > 2 * math.pi and Fraction(hi) > Fraction("6.28318530717958647692528")
    assert hi == math.nextafter(2 * math.pi, 7)


def test_forged_sos_metric_reading_a_periodic_state_is_invalid(tmp_path):
    p = spec(tmp_path, HOPF_POLAR.format(fr="r*(1 - r**2)", width=TWO_PI)
             + "options: {method: sos}\n")
    code, doc = verify(p)
    assert code == 0 and doc["method"] == "sos"
    cert = p.with_suffix(".cert.json")
    doc["metric"][1][1] = f"({doc['metric'][1][1]}) + 0*theta**2 + theta"
    forge(cert, metric=doc["metric"])
    v = check_file(cert)
    assert v.status == "invalid"


# --- 5. numbers beyond the float range: "not certified", never a traceback -----------------
ROOT = Path(__file__).resolve().parents[2]


def _letter_spec(tmp_path, extra: str = "", learned: str | None = None) -> Path:
    import shutil

    shutil.copy(ROOT / "examples/demos/A.csv", tmp_path / "A.csv")
    src = f"learned: {learned}" if learned else "demo: A.csv"
    return spec(tmp_path, extra + f"primitives:\n  A: {{kind: discrete, {src}}}\n"
                                  "plan:\n  primitive: A\n", "letter.yaml")


def test_huge_alpha_s_is_not_certified_cleanly(tmp_path, capsys):
    p = _letter_spec(tmp_path, "dmp: {alpha_s: 300}\n")
    code, doc = verify(p)
    assert code == 1 and doc["status"] == "not certified" and "range" in doc["reason"]
    assert main(["rollout", str(p), "-o", str(tmp_path / "y.csv")]) == 1
    assert "Traceback" not in capsys.readouterr().err


def test_alpha_s_beyond_a_representable_basis_is_bad_input(tmp_path, capsys):
    p = _letter_spec(tmp_path, "dmp: {alpha_s: 700}\n")
    assert main(["verify", str(p)]) == 2
    err = capsys.readouterr().err
    assert "alpha_s" in err and "overflow" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("weight", [1e300, 1.7e308, 1e200])
def test_huge_weights_are_refused_cleanly(tmp_path, weight, capsys, prims):
    """In a primitive file: bad input (exit 2, one line). Built in Python: not certified,
    with the reason, never an OverflowError."""
    import numpy as np

    from dmp.certify import certify
    from dmp.primitive import Primitive

    learned = tmp_path / "A.json"
    assert main(["learn", str(ROOT / "examples/demos/A.csv"), "--kind", "discrete",
                 "-o", str(learned)]) == 0
    doc = json.loads(learned.read_text())
    doc["weights"][3][0] = weight
    learned.write_text(json.dumps(doc))
    p = _letter_spec(tmp_path, learned="A.json")
    capsys.readouterr()
    for cmd in (["verify", str(p)], ["verify", str(learned)],
                ["rollout", str(p), "-o", str(tmp_path / "y.csv")]):
        assert main(cmd) == 2
        err = capsys.readouterr().err.strip()
        assert "weights" in err and len(err.splitlines()) == 1
    a = prims["A"]
    w = np.array(a.weights, float)
    w[3, 0] = weight
    big = Primitive(a.kind, w, a.tau, a.y0, a.yd0, a.goal, alpha_z=a.alpha_z,
                    beta_z=a.beta_z, alpha_s=a.alpha_s, gamma=a.gamma)
    cert = certify(big.modulate())
    assert not cert.certified and ("range" in cert.reason or "non-finite" in cert.reason)


def test_exact_helpers_take_any_size():
    from contraction.exact import dyadic_above, sqrt_up, to_float

    for x in (Fraction(10) ** 700, Fraction(1, 10**700), Fraction(2), Fraction(10**30 + 1)):
        r = sqrt_up(x)
        assert r * r >= x and (r * (1 - Fraction(1, 2**60))) ** 2 < x
        d = dyadic_above(x, 24)
        assert d >= x and d.denominator & (d.denominator - 1) == 0
    assert to_float(Fraction(10) ** 400) == float("inf")
    assert to_float(-Fraction(10) ** 400) == float("-inf")


def test_forged_huge_numbers_are_invalid_not_a_crash(tmp_path):
    p = spec(tmp_path, ONE_D.format(f="-x"))
    assert verify(p)[0] == 0
    cert = p.with_suffix(".cert.json")
    big = {"exact": f"{10**400}/1", "float": None}
    for field in ("rate", "cond"):
        doc = json.loads(cert.read_text())
        doc[field] = big if field == "rate" else 1e308
        doc["metric"] = [[{"exact": f"1/{10**400}", "float": 0.0}]]
        (tmp_path / "f.json").write_text(json.dumps(seal(doc)))
        assert check_file(tmp_path / "f.json").status == "invalid"


# --- relatives: what a person reads says what the checker says -----------------------------
def test_report_of_a_forged_certificate_says_it_is_rejected(tmp_path, capsys):
    p = spec(tmp_path, REFUTED_2D)
    verify(p)
    cert = forge(p.with_suffix(".cert.json"), status="certified", claim_holds=True,
                 reason=None)
    capsys.readouterr()
    assert main(["report", str(cert), "-o", str(tmp_path / "r.html")]) == 0
    html = (tmp_path / "r.html").read_text()
    assert "rejected by cdmp check" in html and "independent check" in html
    assert "cdmp check says invalid" in capsys.readouterr().err


def test_a_parameter_written_differently_is_a_different_binding(tmp_path):
    text = ("system: {{states: [x], parameters: {{a: {a}}}, dynamics: {{x: \"-a*x\"}}}}\n"
            "region: {{box: {{x: [-1, 1]}}}}\nmetric: [[1]]\nrate: 0.1\n")
    p = spec(tmp_path, text.format(a="0.10000000000000001"))
    assert verify(p)[0] == 0
    p.write_text(text.format(a="0.1"))  # the same float, another number
    assert check_file(p.with_suffix(".cert.json")).status == "stale"


# --- found by an adversarial review of the fixes above ---------------------------------------
def _exact(q) -> dict:
    q = Fraction(q)
    return {"exact": f"{q.numerator}/{q.denominator}", "float": float(q)}


@pytest.mark.parametrize("text", [
    # a rotation on the circle "contracts" in a metric that drops along the flow and
    # jumps back up at the branch cut: no continuous periodic metric gives a rate > 0
    "system: {states: [th], dynamics: {th: \"1\"}}\n"
    "region: {box: {th: [-3.141592653589793, 3.141592653589793]}, periodic: [th]}\n"
    "metric: [[\"10 - atan2(sin(th), cos(th))\"]]\nrate: 0.03\n",
    # a repelling cycle (Floquet exponent +0.05) "transversely contracting"
    "system: {states: [x, th], dynamics: {x: \"0.05*x\", th: \"1\"}}\n"
    "region: {box: {x: [-1, 1], th: [-3.141592653589793, 3.141592653589793]}, "
    "periodic: [th]}\nproperty: transverse_contraction\n"
    "metric: [[\"4 - atan2(sin(th), cos(th))\", 0], [0, 1]]\nrate: 0.01\n",
    # a rotation in the plane, whose flow crosses atan2's cut inside the box
    "system: {states: [x, y], dynamics: {x: \"-y\", y: \"x\"}}\n"
    "region: {box: {x: [-2, -1], y: [-1, 1]}}\n"
    "metric: [[\"10 - atan2(y, x)\", 0], [0, \"10 - atan2(y, x)\"]]\nrate: 0.03\n",
])
def test_a_metric_that_jumps_is_refused_and_its_forgery_invalid(tmp_path, text):
    p = spec(tmp_path, text)
    code, doc = verify(p)
    assert code == 1 and "discontinuous" in doc["reason"], doc["reason"]
    cert = forge(p.with_suffix(".cert.json"), status="certified", reason=None, claim_holds=True,
                 rate=doc["claim_rate"])
    v = check_file(cert)
    assert v.status == "invalid" and "discontinuous" in v.reasons[0]


def test_a_metric_that_jumps_in_time_is_refused_too():
    """(Specs cannot write a time-dependent metric; the Python API can.)"""
    import casadi as ca

    from contraction import Box, System
    from contraction.verify import verify as api_verify

    x, t = ca.SX.sym("x"), ca.SX.sym("t")
    s = System(x=x, f=-x + 0 * ca.sin(t) + 0.01 * ca.sin(t), t=t, names=("x",))
    m = 10 - ca.atan2(ca.sin(t), ca.cos(t))
    cert = api_verify(s, Box((-1.0,), (1.0,)), metric=m, rate=Fraction(102, 100),
                      t_range=(0.0, 20.0))
    assert cert.status != "certified" and "discontinuous" in cert.reason


def test_a_composed_phase_rate_is_the_exact_derivative(tmp_path):
    """CasADi's Jacobian of -(s/10) holds the float 0.1 (above 1/10): a rate 1/10 +
    5.55e-18 was certified for a system whose phase contracts at exactly 1/10."""
    import shutil

    shutil.copy(ROOT / "examples/library/primitives/A.json", tmp_path / "A.json")
    p = spec(tmp_path, "primitives: {A: {kind: discrete, learned: A.json}}\nplan:\n  parallel:\n"
                       "    - {primitive: A, weight: 0, time_scale: 10.0}\n")
    code, doc = verify(p)
    assert code == 0 and Fraction(doc["rate"]["exact"]) == Fraction(1, 10)
    assert check_file(p.with_suffix(".cert.json")).status == "valid"


def test_the_checker_holds_the_spec_to_its_cond_bound(tmp_path):
    """cond(M) <= 100 allows no positive rate for this critically damped system; a
    forged metric with cond 6.3e6 proves rate 49 but is not what the spec asks for."""
    p = spec(tmp_path, "system: {states: [y, z], dynamics: {y: \"z\", z: \"-2500*y - 100*z\"}}\n"
                       "region: {box: {y: [-1, 1], z: [-1, 1]}}\nrate: 49\n"
                       "options: {cond_bound: 100}\n")
    code, doc = verify(p)
    assert code == 1
    m = [[_exact("3126301/2"), _exact("122551/4")], [_exact("122551/4"), _exact("2403/4")]]
    cert = forge(p.with_suffix(".cert.json"), status="certified", reason=None, claim_holds=True,
                 rate=_exact(49), metric=m, cond=1e7, method="constant-lmi")
    v = check_file(cert)
    assert v.status == "invalid" and "cond_bound" in v.reasons[0]


def test_the_checker_refuses_transverse_contraction_of_a_time_varying_system(tmp_path):
    p = spec(tmp_path, "system: {states: [x, y], dynamics: {x: \"10*cos(t) - x\", "
                       "y: \"10*sin(t) - y\"}}\nregion: {box: {x: [-1, 1], y: [-1, 1]}, "
                       "time: [0, 6.3]}\nproperty: transverse_contraction\nrate: 0.5\n")
    code, doc = verify(p)
    assert code == 1
    one, zero = _exact(1), _exact(0)
    cert = forge(p.with_suffix(".cert.json"), status="certified", reason=None, claim_holds=True,
                 rate=_exact("1/2"), metric=[[one, zero], [zero, one]], cond=1.01,
                 method="constant-transverse")
    v = check_file(cert)
    assert v.status == "invalid" and "autonomous" in v.reasons[0]


@pytest.mark.parametrize("f", ["sqrt(x)*sqrt(x) - 2*x + cos(t)", "-x + log(t - 100)"])
def test_a_time_varying_spec_without_time_range_is_never_valid(tmp_path, f):
    """Without region.time nothing can be proven defined for all t: the checker's exact
    path for a constant Jacobian must not skip that."""
    p = spec(tmp_path, ONE_D.format(f=f) + "rate: 1\n")
    code, doc = verify(p)
    assert code == 1 and "t_range" in doc["reason"]
    cert = forge(p.with_suffix(".cert.json"), status="certified", reason=None, claim_holds=True,
                 rate=_exact(1), metric=[[_exact(1)]], cond=1.01, method="constant-lmi")
    v = check_file(cert)
    assert v.status == "invalid" and "t_range" in v.reasons[0]


# --- found by a second adversarial review -----------------------------------------------------
def test_an_sos_cond_is_that_of_the_metric_not_of_the_unit_box(tmp_path):
    """eps I <= M_u <= kappa I bounds the metric in unit-box coordinates; on this thin box
    cond(M) is 1e12 and no metric of cond <= 10 proves any positive rate."""
    p = spec(tmp_path, "system: {states: [x, y], dynamics: {x: \"-x + 1000*y\", y: \"-y\"}}\n"
                       "region: {box: {x: [-1000, 1000], y: [-0.001, 0.001]}}\nrate: 0.5\n"
                       "options: {method: sos, cond_bound: 10}\n")
    code, doc = verify(p)
    assert code == 1 and "exceeds the bound" in doc["reason"]
    cert = p.with_suffix(".cert.json")
    forge(cert, status="certified", reason=None, claim_holds=True)
    v = check_file(cert)
    assert v.status == "invalid" and "cond_bound" in v.reasons[0]
    forge(cert, cond=1.0)
    assert check_file(cert).status == "invalid"


def _learned(tmp_path, kind="discrete", demo="A.csv", **edits) -> Path:
    out = tmp_path / "p.json"
    assert main(["learn", str(ROOT / "examples/demos" / demo), "--kind", kind, "-o",
                 str(out)]) == 0
    doc = json.loads(out.read_text())
    for k, v in edits.items():
        (doc["params"] if k in doc["params"] else doc)[k] = v
    out.write_text(json.dumps(doc))
    return out


@pytest.mark.parametrize("kind, demo, edits, field", [
    ("discrete", "A.csv", {"goal": [1e308, -1e308]}, "goal"),   # infinity in the field
    ("discrete", "A.csv", {"y0": [1e13, 0.0]}, "y0"),
    ("rhythmic", "circle.csv", {"gamma": 1e200}, "params.gamma"),  # gamma**2 overflows
    ("discrete", "A.csv", {"weights": [[]] * 50}, "weights"),    # no dimension
])
def test_a_primitive_file_beyond_range_is_bad_input(tmp_path, capsys, kind, demo, edits,
                                                     field):
    prim = _learned(tmp_path, kind, demo, **edits)
    capsys.readouterr()
    for cmd in (["verify", str(prim)], ["rollout", str(prim), "-o", str(tmp_path / "t.csv")]):
        assert main(cmd) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and f"{prim}: {field}:" in err, err


def test_a_python_primitive_with_an_infinite_input_is_not_certified(prims):
    import numpy as np

    from dmp.certify import certify
    from dmp.primitive import Primitive

    p = prims["A"]
    huge = Primitive(p.kind, p.weights, p.tau, p.y0, p.yd0, np.array([1e308, -1e308]),
                     alpha_z=p.alpha_z, beta_z=p.beta_z, alpha_s=p.alpha_s, gamma=p.gamma)
    cert = certify(huge.modulate())
    assert not cert.certified and "non-finite" in cert.reason


def test_one_dimensional_transverse_contraction_is_refused_cleanly(tmp_path, capsys):
    p = spec(tmp_path, ONE_D.format(f="1 + x**2") + "property: transverse_contraction\n")
    for tail in ("", "metric: [[1]]\n"):
        p.write_text(ONE_D.format(f="1 + x**2") + "property: transverse_contraction\n" + tail)
        code, doc = verify(p)
        assert code == 1 and "two states" in doc["reason"]
    assert "Traceback" not in capsys.readouterr().err


def test_the_oscillator_annulus_is_the_one_the_options_give(tmp_path):
    """The certificate covers the spec's annulus: one the file narrowed (or widened, which
    would claim more) is refused, whatever the rate (2 gamma^2 holds on both)."""
    import shutil

    shutil.copy(ROOT / "examples/demos/circle.csv", tmp_path / "circle.csv")
    p = spec(tmp_path, "primitives:\n  c: {kind: rhythmic, demo: circle.csv}\n"
                       "plan: {primitive: c}\n")
    assert verify(p)[0] == 0
    cert = p.with_suffix(".cert.json")
    doc = json.loads(cert.read_text())
    osc = doc["children"][1]
    osc["region"]["annulus"] = [0.05, 20.0]
    forge(cert, children=doc["children"])
    v = check_file(cert)
    assert v.status == "invalid" and "annulus" in v.reasons[0]


def test_a_poisoned_proof_cache_never_reaches_check(tmp_path, monkeypatch):
    """The search trusts its cache (docs/certificates.md); the checker never reads it."""
    import shutil

    from dmp import cache, certify

    monkeypatch.setenv("CDMP_CACHE_DIR", str(tmp_path / "cache"))
    certify._coupling.cache_clear()
    shutil.copy(ROOT / "examples/demos/A.csv", tmp_path / "A.csv")
    p = spec(tmp_path, "dmp: {n_basis: 10}\nprimitives:\n  A: {kind: discrete, demo: A.csv}\n"
                       "plan: {primitive: A}\n")
    assert verify(p)[0] == 0
    entries = list((tmp_path / "cache" / "proofs").glob("coupling-*.json"))
    assert len(entries) == 1
    entry = json.loads(entries[0].read_text())
    entries[0].write_text(json.dumps({**entry, "value": "0"}))
    certify._coupling.cache_clear()
    code, doc = verify(p)
    certify._coupling.cache_clear()
    # The search believed the poisoned bound; the checker verify runs before it calls
    # anything certified did not, so nothing false is written.
    assert code == 1 and doc["status"] == "not certified"
    assert "independent checker" in doc["reason"]
    v = check_file(p.with_suffix(".cert.json"))
    assert v.status == "not certified" and not v.ok
    doc = json.loads(p.with_suffix(".cert.json").read_text())
    forged = seal({**doc, "status": "certified", "reason": None})
    p.with_suffix(".cert.json").write_text(json.dumps(forged))
    assert check_file(p.with_suffix(".cert.json")).status == "invalid"
    p.with_suffix(".cert.json").unlink()  # the session's re-check would flag it, rightly
    assert cache.code_version("dmp.coupling") != cache.code_version("dmp.basis")
