"""`cdmp verify` end to end through `certificates.cli.main`.

Two kinds of tests:
- plumbing (exit codes, --json, -o, --report, bad input) with a tiny fake
  `contraction.verify` installed by monkeypatch, so they test this command only;
- real-behaviour expectations against the real `contraction.verify` (skipped
  until it is available in the installation).
"""

import hashlib
import importlib.util
import json
import sys
import types
from fractions import Fraction
from pathlib import Path

import pytest
import yaml

import contraction
from certificates import cmd_verify, output
from certificates.general import load_general_spec
from contraction import Certificate

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "systems"
REAL_VERIFY = cmd_verify.resolve_verify()


@pytest.fixture
def main(monkeypatch):
    """`cli.main`, registering only the subcommands present in this checkout."""
    import certificates.cli as cli

    present = tuple(n for n in cli.SUBCOMMANDS
                    if importlib.util.find_spec(f"certificates.cmd_{n}") is not None)
    monkeypatch.setattr(cli, "SUBCOMMANDS", present)
    monkeypatch.delenv("CI", raising=False)
    return cli.main


class FakeVerify:
    """Stands in for contraction.verify: records its arguments, returns a fixed verdict."""

    def __init__(self, status="certified", rate=Fraction(3, 4), claim_holds=None):
        self.status, self.rate, self.claim_holds = status, rate, claim_holds
        self.worst_point = None
        self.calls = []

    def __call__(self, system, region, property, *, metric=None, rate=None, method="auto",
                 cond_bound=None, t_range=None, budget=None, degree=None, progress=None):
        self.calls.append(dict(system=system, region=region, property=property, metric=metric,
                               rate=rate, method=method, cond_bound=cond_bound,
                               t_range=t_range, budget=budget, degree=degree,
                               progress=progress))
        ok = self.status == "certified"
        return Certificate(
            property=property, status=self.status, region=region.to_dict(),
            rate=self.rate if ok else None, method="fake", cond=float("inf") if not ok else 2.0,
            checks=["fake check"], timings={"total": 0.01},
            reason=None if ok else "fake: no metric found",
            claim_rate=None if rate is None else Fraction(str(rate)),
            claim_holds=self.claim_holds, worst_point=self.worst_point)


@pytest.fixture
def fake(monkeypatch):
    f = FakeVerify()
    monkeypatch.setattr(contraction, "verify", f, raising=False)
    without_selfcheck(monkeypatch)
    return f


def without_selfcheck(monkeypatch):
    """The fake's certificates are made up, so the independent checker (which verify runs on
    what it calls certified) would rightly reject them; the tests using it are the plumbing."""
    from certificates import cmd_verify
    from certificates.binding import seal

    monkeypatch.setattr(cmd_verify, "independently_checked",
                        lambda doc, spec, output, summary: seal(doc))


def write(tmp_path, spec, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(spec if isinstance(spec, str) else yaml.safe_dump(spec), encoding="utf-8")
    return path


def linear(rate=None, metric=None, unstable=False):
    spec = {"system": {"states": ["x", "y"],
                       "dynamics": {"x": ("0.5*x" if unstable else "-x") + " + 0.5*y",
                                    "y": "-2*y"}},
            "region": {"box": {"x": [-1, 1], "y": [-1, 1]}}}
    if rate is not None:
        spec["rate"] = rate
    if metric is not None:
        spec["metric"] = metric
    return spec


def run_json(main, capsys, *argv):
    code = main(["verify", *map(str, argv), "--json"])
    out, err = capsys.readouterr()
    return code, json.loads(out), err


# ---------------------------------------------------------------- plumbing (fake verifier)

def test_certified_exits_0_with_the_json_summary(main, capsys, fake, tmp_path):
    code, s, err = run_json(main, capsys, write(tmp_path, linear()))
    assert code == 0 and err == "" and s["warnings"] == []
    assert s["status"] == "certified" and s["property"] == "contraction"
    assert s["rate"] == 0.75 and s["rate_exact"] == "3/4"
    assert "claim_holds" not in s  # no rate was claimed
    assert s["region"]["states"] == ["x", "y"]
    assert s["region"]["box"] == [[-1.0, 1.0], [-1.0, 1.0]] and s["region"]["periodic"] == []
    assert s["cond"] == 2.0 and s["method"] == "fake" and s["checks"] == ["fake check"]
    assert s["reason"] is None and s["timings"] == {"total": 0.01}
    call = fake.calls[0]
    assert call["metric"] is None and call["rate"] is None and call["method"] == "auto"
    assert call["property"] == "contraction" and call["progress"] is None  # not a TTY


def test_not_certified_human_summary_shows_reason_and_worst_point(main, capsys, fake,
                                                                 tmp_path):
    fake.status, fake.worst_point = "not certified", [0.25, -1.0]
    assert main(["verify", str(write(tmp_path, linear()))]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith(": not certified (contraction), method fake, cond inf")
    assert "  reason: fake: no metric found" in out
    assert "  worst sampled point: x=0.25, y=-1" in out


def test_not_certified_exits_1(main, capsys, fake, tmp_path):
    fake.status = "not certified"
    code, s, _ = run_json(main, capsys, write(tmp_path, linear()))
    assert code == 1
    assert s["status"] == "not certified" and s["rate"] is None and s["rate_exact"] is None
    assert s["reason"] == "fake: no metric found"
    assert s["cond"] is None  # inf is not JSON: null


@pytest.mark.parametrize("holds, rate, expect_code, expect_holds", [
    (True, Fraction(1), 0, True),
    (False, Fraction(1), 1, False),
    (None, Fraction(1, 2), 0, True),  # verifier silent: a proven 1/2 >= claim 0.4 proves it
    (None, Fraction(2, 5), 0, True),  # equality holds exactly: 0.4 is 2/5
    (None, Fraction(39, 100), 1, False),
    (True, Fraction(1, 3), 1, False),  # "holds" but proven rate below the claim: no
])
def test_claim_decides_the_exit_code(main, capsys, fake, tmp_path, holds, rate, expect_code,
                                     expect_holds):
    fake.claim_holds, fake.rate = holds, rate
    code, s, _ = run_json(main, capsys, write(tmp_path, linear(rate=0.4)))
    assert code == expect_code
    assert s["claim_holds"] is expect_holds and s["claim_rate"] == 0.4
    assert fake.calls[0]["rate"] == Fraction(2, 5)  # the decimal as written, exactly


def test_refuted_claim_is_never_ok(main, capsys, fake, tmp_path):
    fake.status, fake.claim_holds = "refuted", True  # contradictory verdict: status wins
    code, s, _ = run_json(main, capsys, write(tmp_path, linear(rate=0.4)))
    assert code == 1 and s["claim_holds"] is False


def test_spec_fields_reach_the_verifier(main, capsys, fake):
    assert main(["verify", str(EXAMPLES / "hopf_claim.yaml"), "--json"]) == 0
    call = fake.calls[-1]
    assert call["property"] == "transverse_contraction"
    assert call["metric"].shape == (2, 2) and call["rate"] == 0.25
    assert call["region"].periodic == (1,)
    assert main(["verify", str(EXAMPLES / "duffing.yaml"), "--json"]) == 0
    assert fake.calls[-1]["t_range"] == (0.0, 10.0)
    assert main(["verify", str(EXAMPLES / "moore_greitzer.yaml"), "--json"]) == 0
    assert fake.calls[-1]["degree"] == 4
    capsys.readouterr()


def test_option_the_verifier_does_not_take_is_a_warning(main, capsys, monkeypatch, tmp_path):
    calls = []

    def narrow_verify(system, region, property, *, metric=None, rate=None, method="auto",
                      t_range=None, budget=4096, progress=None):
        calls.append(budget)
        return FakeVerify()(system, region, property, metric=metric, rate=rate)

    monkeypatch.setattr(contraction, "verify", narrow_verify, raising=False)
    without_selfcheck(monkeypatch)
    spec = linear()
    spec["options"] = {"degree": 2, "budget": 7}
    code, s, err = run_json(main, capsys, write(tmp_path, spec))
    assert code == 0 and calls == [7]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cdmp: warning: ")
    assert "options.degree is ignored" in lines[0]
    assert s["warnings"] == [lines[0].removeprefix("cdmp: warning: ")]


def test_output_certificate_file(main, capsys, fake, tmp_path):
    spec = write(tmp_path, linear())
    out = tmp_path / "out" / "cert.json"
    assert main(["verify", str(spec), "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    from certificates.output import FORMAT_VERSION

    assert doc["format"] == "cdmp-certificate" and doc["version"] == FORMAT_VERSION == 4
    assert doc["spec"] == str(spec)
    assert doc["spec_sha256"] == hashlib.sha256(spec.read_bytes()).hexdigest()
    assert doc["system_hash"] == load_general_spec(spec).system.hash()
    assert doc["status"] == "certified" and doc["rate"] == {"exact": "3/4", "float": 0.75}
    assert sorted(p.name for p in out.parent.iterdir()) == ["cert.json"]  # no temp leftovers
    human = capsys.readouterr().out
    assert human.startswith(f"{spec}: certified (contraction), rate 0.75 (exact 3/4)")
    assert "x in [-1, 1]" in human


def test_no_certificate_file_if_the_run_fails(main, monkeypatch, tmp_path):
    def broken_verify(*args, **kwargs):
        raise RuntimeError("solver crashed")

    monkeypatch.setattr(contraction, "verify", broken_verify, raising=False)
    out = tmp_path / "cert.json"
    with pytest.raises(RuntimeError):
        main(["verify", str(write(tmp_path, linear())), "-o", str(out)])
    assert list(tmp_path.iterdir()) == [tmp_path / "spec.yaml"]


def test_markdown_report(main, capsys, fake, tmp_path):
    rep = tmp_path / "rep"
    assert main(["verify", str(EXAMPLES / "hopf_claim.yaml"), "--report", str(rep)]) == 0
    text = (rep / "report.md").read_text()
    assert "**status**: certified" in text and "transverse_contraction" in text
    assert "`r*(gamma**2 - r**2)`" in text and "theta in [0, 6.28319] (periodic)" in text
    assert "claim" in text and "`1/r**2`" in text
    capsys.readouterr()


def test_progress_bar_only_on_a_tty_and_not_in_ci(monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    monkeypatch.setenv("CI", "true")
    assert not output.want_progress()
    monkeypatch.delenv("CI")
    assert output.want_progress()
    with output.progress_bar(enabled=True) as progress:
        progress(0.5)
        progress(3, 4, "cells")
        progress("phase", message="x")
        progress(object())  # nonsense never breaks a proof
    with output.progress_bar(enabled=False) as progress:
        assert progress is None


def test_dmp_spec_goes_to_the_dmp_hook(main, capsys, monkeypatch, tmp_path):
    seen = []
    hook = types.ModuleType("certificates.dmp_verify")
    hook.verify_dmp_spec = lambda path, args: seen.append((path, args.json)) or 1
    monkeypatch.setitem(sys.modules, "certificates.dmp_verify", hook)
    spec = write(tmp_path, {"primitives": {"A": {"kind": "discrete", "demo": "a.csv"}}})
    assert main(["verify", str(spec), "--json"]) == 1
    assert seen == [(spec, True)]


def test_dmp_spec_without_the_hook_is_a_clear_error(main, capsys, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "certificates.dmp_verify", None)  # "not installed"
    spec = write(tmp_path, {"plan": {"primitive": "A"}})
    assert main(["verify", str(spec)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "DMP composition specs are verified by a later release" in err[0]


BAD_SPECS = {  # case: (file text, what the one stderr line must say)
    "malformed": ("system: [unclosed\n", "malformed YAML"),
    "not a mapping": ("- a\n- b\n", "expected a mapping at the top level"),
    "neither kind": ("rate: 1\n", "expected a general-system spec"),
    "unknown key": (yaml.safe_dump({**linear(), "bogus": 1}), "bogus: unknown key"),
    "bad expression": (yaml.safe_dump(linear()).replace("-2*y", "__import__('os')"),
                       "system.dynamics.y: invalid expression"),
    "nan": (yaml.safe_dump(linear()).replace("- -1", "- .nan", 1),
            "region.box.x[0]: expected a finite number"),
    "duplicate": (yaml.safe_dump(linear()) + "region: {}\n", "duplicate key 'region'"),
    "asymmetric metric": (yaml.safe_dump(linear(metric=[[1, 0.5], [0, 1]])),
                          "metric[0][1]: metric must be symmetric"),
    "negative rate": (yaml.safe_dump(linear(rate=-1)), "rate: expected a number > 0"),
}


@pytest.mark.parametrize("case", sorted(BAD_SPECS))
def test_bad_specs_exit_2_with_one_line_and_write_nothing(main, capsys, monkeypatch, tmp_path,
                                                           case):
    def must_not_run(*args, **kwargs):  # AssertionError is not turned into exit 2 by main()
        raise AssertionError("verify must not run on bad input")

    monkeypatch.setattr(contraction, "verify", must_not_run, raising=False)
    text, contains = BAD_SPECS[case]
    spec = write(tmp_path, text)
    out, rep = tmp_path / "cert.json", tmp_path / "rep"
    code = main(["verify", str(spec), "-o", str(out), "--report", str(rep), "--json"])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"cdmp: error: {spec}"), captured.err
    assert contains in lines[0], lines[0]
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists() and not rep.exists()


@pytest.mark.parametrize("argv, contains", [
    (["verify"], "SPEC.yaml"),
    (["verify", "a.yaml", "--bogus"], "--bogus"),
    (["verify", "/nonexistent/spec.yaml"], "file not found"),
])
def test_bad_command_lines_exit_2(main, capsys, argv, contains):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and contains in err[0] and "Traceback" not in err[0]


@pytest.mark.parametrize("option, target", [
    ("-o", "."), ("-o", "spec.yaml/cert.json"), ("--report", "spec.yaml"),
    ("--report", "spec.yaml/rep"),
])
def test_unusable_output_paths_are_bad_input(main, capsys, fake, tmp_path, option, target):
    spec = write(tmp_path, linear())
    assert main(["verify", str(spec), option, str(tmp_path / target)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"command line: {option}: " in err[0]
    assert fake.calls == []  # refused before any proof work


def test_help_mentions_the_outputs(main, capsys):
    with pytest.raises(SystemExit) as info:
        main(["verify", "--help"])
    assert info.value.code == 0
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert "--json" in out and "report.md" in out and "report.html" in out


# ---------------------------------------------------------------- the real verifier

real = pytest.mark.skipif(REAL_VERIFY is None, reason="contraction.verify not in this checkout")


@real
def test_real_stable_linear_system_is_certified(main, capsys, tmp_path):
    code, s, _ = run_json(main, capsys, EXAMPLES / "linear_stable.yaml")
    assert code == 0 and s["status"] == "certified"
    # eigenvalues -1, -2: no metric proves a rate above 1 (J^T M + M J <= -2 rate M)
    assert 0 < s["rate"] <= 1 + 1e-12
    assert Fraction(s["rate_exact"]) <= 1


@real
def test_real_unstable_linear_system_is_not_certified(main, capsys, tmp_path):
    code, s, _ = run_json(main, capsys, EXAMPLES / "linear_unstable.yaml")
    assert code == 1 and s["status"] != "certified" and s["reason"]


@real
def test_real_claim_above_the_optimum_is_refuted(main, capsys, tmp_path):
    # the best rate of linear() is 1 (eigenvalues -1, -2); 1.5 cannot be proven
    code, s, _ = run_json(main, capsys, write(tmp_path, linear(rate=1.5)))
    assert code == 1 and s["claim_holds"] is False


@real
def test_real_claim_with_metric_holds(main, capsys, tmp_path):
    code, s, _ = run_json(main, capsys, EXAMPLES / "linear_claim.yaml")
    assert code == 0 and s["status"] == "certified" and s["claim_holds"] is True
    assert s["rate"] >= 0.5


@real
def test_real_bad_claim_metric_is_not_certified(main, capsys, tmp_path):
    # the identity metric does not prove contraction for J = [[-1, 4], [0, -3]]
    spec = yaml.safe_load((EXAMPLES / "linear_claim.yaml").read_text())
    spec["metric"] = [[1, 0], [0, 1]]
    code, s, _ = run_json(main, capsys, write(tmp_path, spec))
    assert code == 1 and s["claim_holds"] is False


@real
def test_real_transverse_claim_with_state_dependent_metric(main, capsys, tmp_path):
    # transverse rate of M = diag(1/r**2, 1) is 2 r^2 / (1 + (1 - r^2)^2) >= 0.32 on r >= 0.5
    code, s, _ = run_json(main, capsys, EXAMPLES / "hopf_claim.yaml")
    assert code == 0 and s["claim_holds"] is True and 0.25 <= s["rate"] <= 0.32 + 1e-9
    spec = yaml.safe_load((EXAMPLES / "hopf_claim.yaml").read_text())
    spec["rate"] = 0.4  # false at r = 0.5
    code, s, _ = run_json(main, capsys, write(tmp_path, spec))
    assert code == 1 and s["claim_holds"] is False and s["status"] != "certified"


@real
def test_real_certificate_file_is_complete_json(main, capsys, tmp_path):
    out = tmp_path / "cert.json"
    assert main(["verify", str(EXAMPLES / "van_der_pol.yaml"), "-o", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["format"] == "cdmp-certificate" and doc["status"] == "certified"
    assert doc["system_hash"] == load_general_spec(EXAMPLES / "van_der_pol.yaml").system.hash()
    assert Fraction(doc["rate"]["exact"]) > 0
    capsys.readouterr()


def test_verify_calls_certified_only_what_the_checker_re_proves(main, capsys, monkeypatch,
                                                                tmp_path):
    """A search that says "certified" for an expanding system (here a lying stand-in) is not
    believed: verify runs the independent checker first, and writes "not certified"."""
    from certificates.check import check_file

    monkeypatch.setattr(contraction, "verify", FakeVerify(), raising=False)
    out = tmp_path / "c.json"
    code = main(["verify", str(write(tmp_path, linear(unstable=True))), "-o", str(out),
                 "--json"])
    captured = capsys.readouterr()
    s = json.loads(captured.out)
    assert code == 1 and s["status"] == "not certified" and s["ok"] is False
    assert "independent checker" in s["reason"]
    assert "does not accept the search's certificate" in captured.err
    doc = json.loads(out.read_text())
    assert doc["status"] == "not certified"
    assert check_file(out).status == "not certified"
