"""`cdmp verify`, `cdmp check` and `cdmp gate` agree, and none says "holds" above the
truth (issue #18): a property test on random linear systems whose exact rate is
known, and every shipped spec verified and re-checked."""

from __future__ import annotations

import shutil
from fractions import Fraction
from pathlib import Path

import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from certificates.check import check_file
from certificates.cli import main
from certificates.gate import run_gate

ROOT = Path(__file__).resolve().parents[2]

# small decimals (what a spec author writes), exact in the tests' arithmetic
decimals = st.integers(-400, 400).map(lambda k: Fraction(k, 100))
diag = st.integers(-400, -10).map(lambda k: Fraction(k, 100))


def true_rate(J, M) -> sympy.Expr:
    """The exact tight rate of J with the constant metric M: -lambda_max(S, M) / 2,
    S = J^T M + M J (the largest lambda with S + 2 lambda M <= 0)."""
    Js, Ms = sympy.Matrix(J), sympy.Matrix(M)
    mu = sympy.Symbol("mu")
    roots = sympy.Poly((Js.T * Ms + Ms * Js - mu * Ms).det(), mu).all_roots()
    return -max(roots) / 2


def above(claim: Fraction, truth) -> bool:
    d = sympy.Rational(claim.numerator, claim.denominator) - truth
    v = sympy.N(d, 60)
    if abs(v) > 1e-45:
        return bool(v > 0)
    return bool(sympy.simplify(d) > 0)


def claims_around(truth) -> list[Fraction]:
    t = Fraction(str(sympy.N(truth, 40)))
    ulp = Fraction(2) ** -52 * max(abs(t), Fraction(1, 2**20))
    out = [t * Fraction(999, 1000), t - ulp, t + ulp, t + 3 * ulp, t + Fraction(1, 10**12),
           Fraction(str(sympy.N(truth, 17)))]
    return [c for c in out if c > 0]


def text(q: Fraction) -> str:
    """A Fraction as the exact decimal a spec would write (all our claims are decimals
    or dyadics, both of which have finite decimal expansions)."""
    d, k = q.denominator, 0
    while d % 2 == 0 or d % 5 == 0:
        d //= 2 if d % 2 == 0 else 5
        k += 1
    assert d == 1, q
    s = str(abs(q.numerator) * 10**k // q.denominator).rjust(k + 1, "0")
    return ("-" if q < 0 else "") + (s[:-k] + "." + s[-k:] if k else s)


@pytest.mark.slow
@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(a=diag, b=decimals, c=decimals, d=diag, m12=st.integers(-9, 9))
def test_no_claim_above_the_exact_rate_holds(tmp_path_factory, a, b, c, d, m12):
    J = [[a, b], [c, d]]
    M = [[Fraction(2), Fraction(m12, 10)], [Fraction(m12, 10), Fraction(1)]]
    truth = true_rate(J, M)
    root = tmp_path_factory.mktemp("claims")
    verdicts = {}
    for k, claim in enumerate(claims_around(truth)):
        spec = root / f"c{k}.yaml"
        spec.write_text(
            "system: {states: [x, y], dynamics: {"
            f"x: \"{text(a)}*x + {text(b)}*y\", y: \"{text(c)}*x + {text(d)}*y\"}}}}\n"
            "region: {box: {x: [-1, 1], y: [-1, 1]}}\n"
            f"metric: [[2, {text(M[0][1])}], [{text(M[0][1])}, 1]]\nrate: {text(claim)}\n")
        code = main(["verify", str(spec), "-o", str(root / f"c{k}.cert.json")])
        if code == 0:
            assert not above(claim, truth), (J, M, claim, truth)
        v = check_file(root / f"c{k}.cert.json").status
        assert v == ("valid" if code == 0 else "not certified"), (claim, code, v)
        verdicts[spec.name] = v
        if k == 0 and truth > 0:  # 0.999 of the truth is decided exactly: it holds
            assert code == 0, (J, M, claim, truth)
    assert {Path(r.item).name: r.status for r in run_gate(root)} == verdicts


def _shipped_specs() -> list[Path]:
    ex = ROOT / "examples"
    specs = sorted(ex.glob("*.yaml")) + sorted((ex / "systems").glob("*.yaml")) + \
        sorted((ex / "paper" / "claims").glob("*.yaml"))
    # two paper panels, a discrete and a mixed one (every panel is certified by
    # tests/test_paper_figures.py, whose certificates the script re-checks in-process)
    figs = [ex / "paper" / "fig1b_scale_A_1.yaml", ex / "paper" / "fig4_R_Beight_circleheart.yaml"]
    return specs + figs


# proofs of minutes: in the slow step of CI (README), as in tests/test_paper_claims.py
SLOW_SPECS = {"remark2_driven_transverse.yaml"}


@pytest.mark.parametrize("spec", [pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW_SPECS
                                  else p for p in _shipped_specs()],
                         ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_shipped_spec_verifies_and_rechecks_alike(tmp_path, spec, capsys):
    cert = tmp_path / "cert.json"
    code = main(["verify", str(spec), "-o", str(cert)])
    assert code in (0, 1)
    v = check_file(cert, spec)
    assert v.status == ("valid" if code == 0 else "not certified"), v.reasons
    # and the gate, on a copy laid out as a library
    lib = tmp_path / "lib"
    lib.mkdir()
    if spec.parent.name == "systems" or spec.parent.name == "claims":
        shutil.copy(spec, lib / spec.name)
        shutil.copy(cert, lib / (spec.stem + ".cert.json"))
        rows = run_gate(lib)
        assert [r.status for r in rows] == [v.status], rows
