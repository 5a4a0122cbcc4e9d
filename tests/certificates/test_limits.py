"""Exhaustion (issue #18, item 7): a program that cannot fit is refused before it is
built; `cdmp verify --timeout` bounds the wall-clock time of any proof."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import casadi as ca
import pytest

from certificates.cli import main
from contraction.region import Box
from contraction.sos import prove_polynomial_metric
from contraction.system import System

QUADRATIC = ("system: {{states: [x, y], dynamics: {{x: \"-x + y**2\", y: \"-2*y - x*y\"}}}}\n"
             "region: {{box: {{x: [-0.5, 0.5], y: [-0.5, 0.5]}}}}\n"
             "options: {{method: {method}, degree: {degree}}}\n")


@pytest.mark.parametrize("method", ["sos", "auto"])
def test_an_sos_program_too_large_is_refused_before_it_is_built(tmp_path, capsys, method):
    p = tmp_path / "big.yaml"
    p.write_text(QUADRATIC.format(method=method, degree=20))
    t0 = time.perf_counter()
    assert main(["verify", str(p), "-o", str(tmp_path / "c.json")]) == 2
    assert time.perf_counter() - t0 < 20
    err = capsys.readouterr().err.strip()
    assert "options.degree" in err and "GB" in err and "156x156" in err
    assert len(err.splitlines()) == 1
    assert not (tmp_path / "c.json").exists()


def test_the_python_api_refuses_it_too():
    x = ca.SX.sym("x", 2)
    s = System(x=x, f=ca.vertcat(-x[0] + x[1] ** 2, -2 * x[1] - x[0] * x[1]), t=ca.SX.sym("t"),
               names=("x", "y"))
    t0 = time.perf_counter()
    cert = prove_polynomial_metric(s, Box((-0.5, -0.5), (0.5, 0.5)), degree=20)
    assert cert.status == "not certified" and "too large" in cert.reason
    assert time.perf_counter() - t0 < 20


def test_timeout_stops_a_long_proof_and_writes_nothing(tmp_path):
    p = tmp_path / "slow.yaml"
    p.write_text(QUADRATIC.format(method="sos", degree=12))
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "certificates.cli", "verify", str(p), "-o",
                          str(tmp_path / "c.json"), "--timeout", "3"], capture_output=True,
                         text=True, cwd=Path(__file__).resolve().parents[2])
    took = time.perf_counter() - t0
    assert run.returncode == 1, run.stderr
    assert "timed out after 3 s" in run.stderr and "Traceback" not in run.stderr
    assert took < 30  # 3 s, the grace period, and the interpreter's start
    assert not (tmp_path / "c.json").exists()


def test_timeout_interrupts_python_loops_in_process(tmp_path, capsys):
    """The interval bisection is Python: the alarm stops it at the deadline."""
    p = tmp_path / "tight.yaml"
    p.write_text("system: {states: [x, y], dynamics: {x: \"-x + sin(y)*x**2\", "
                 "y: \"-y + 0.5*x*cos(x)\"}}\nregion: {box: {x: [-1, 1], y: [-1, 1]}}\n"
                 "metric: [[1, 0], [0, 1]]\nrate: 0.5\noptions: {budget: 1000000}\n")
    t0 = time.perf_counter()
    assert main(["verify", str(p), "--timeout", "1.5"]) in (0, 1)
    assert time.perf_counter() - t0 < 10


def test_an_alarm_that_c_code_turns_into_its_own_error_is_still_a_timeout():
    """numpy calling casadi's __array__ when the alarm lands re-raises it as SystemError
    (seen in CI): the deadline reads the cause and says TimeExpired, not a crash."""
    from contraction.deadline import TimeExpired, within

    def wrapped_by_c():
        try:
            raise TimeExpired("spent")
        except TimeExpired as err:
            raise SystemError("returned a result with an exception set") from err

    with pytest.raises(TimeExpired):
        with within(60.0):
            wrapped_by_c()
    with pytest.raises(SystemError):  # a SystemError of its own stays one
        with within(60.0):
            raise SystemError("not a timeout")


@pytest.mark.parametrize("bad", ["0", "-1", "nan"])
def test_a_bad_timeout_is_bad_input(tmp_path, capsys, bad):
    p = tmp_path / "s.yaml"
    p.write_text(QUADRATIC.format(method="constant", degree=2))
    assert main(["verify", str(p), "--timeout", bad]) == 2
    assert "--timeout" in capsys.readouterr().err
