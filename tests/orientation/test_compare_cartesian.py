"""cdmp's orientation DMP against movement_primitives' CartesianDMP (issue #16): where the
formulations coincide (a rotation about one fixed axis) they are one ODE, and both
libraries reproduce the demos (scripts/compare_cartesian_dmp.py, docs/orientation.md)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("movement_primitives")

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "compare_cartesian_dmp.py"


@pytest.fixture(scope="module")
def cmp():
    spec = importlib.util.spec_from_file_location("compare_cartesian_dmp", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fixed(cmp):
    return cmp.compare(*cmp.fixed_axis_demo(), fine=False)


@pytest.fixture(scope="module")
def tilt(cmp):
    return cmp.compare(*cmp.tilt_demo(), fine=False)


def test_about_a_fixed_axis_the_two_formulations_are_one_ode(fixed):
    # cdmp's weights in movement_primitives' step, against cdmp's chart equations in the
    # same semi-implicit Euler scheme: rounding (measured 5e-13 rad)
    assert fixed["same_weights_same_euler"] < 1e-10
    # each library's own learning gives the same weights but for the finite-difference
    # stencils of the velocities (measured 2e-4 of the largest weight)
    assert fixed["weights_relative_difference"] < 1e-3
    # what remains between the libraries is the integrator: Euler's O(dt) (measured 1.1e-3
    # rad both), the same as cdmp's equations stepped by Euler against RK4
    assert fixed["mutual"] < 2e-3
    assert abs(fixed["mutual"] - fixed["cdmp_euler_vs_rk4"]) < 0.05 * fixed["mutual"]


def test_both_reproduce_the_demos(fixed, tilt):
    for res in (fixed, tilt):
        assert res["cdmp_reproduction"] < 1e-4  # measured 5.0e-5, 6.0e-5 rad
        assert res["mp_reproduction"] < 2e-3  # measured 1.1e-3, 6.7e-4 rad (Euler)
        assert res["mutual"] < 2e-3


def test_about_a_turning_axis_they_are_different_systems(tilt):
    # the same weights do not give the same motion (omega = J(v) dv/dt, J != I): measured
    # 2.0e-2 rad against 6.3e-4 rad for the Euler scheme alone
    assert tilt["same_weights_same_euler"] > 10 * tilt["cdmp_euler_vs_rk4"]
    # each library learns its own weights (measured 3 % apart) and both fit the demo
    assert tilt["weights_relative_difference"] > 1e-2
