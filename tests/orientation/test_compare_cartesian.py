"""cdmp's orientation DMP against movement_primitives' CartesianDMP (issue #16): where the
formulations coincide (a rotation about one fixed axis) they are one ODE, and both
libraries reproduce the demos (scripts/compare_cartesian_dmp.py, docs/orientation.md).
The pose (examples/demos/pose_tilt.csv): the positions are one ODE in both, integrated by
RK4 in both, but movement_primitives samples the forcing one step ahead; the orientation
part is the orientation comparison."""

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


@pytest.fixture(scope="module")
def pose(cmp):
    return cmp.compare_pose(*cmp.load_pose_demo(), fine=False)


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


def test_pose_positions_are_one_ode_and_its_rk4_samples_the_forcing_a_step_ahead(pose):
    # cdmp's position weights in movement_primitives' own position step (`dmp_step_rk4`)
    # against cdmp's equations in the classical RK4 with the forcing sampled at t_k + dt
    # + (0, dt/2, dt), its convention: the same arithmetic up to the order of operations,
    # so rounding (measured 6.3e-16 m; 1e-12 bounds 3000 steps of it on a 0.6 m state)
    assert pose["same_weights_mp_vs_lead_rk4_m"] < 1e-12
    # the same RK4 sampling the forcing on time, from cdmp's first velocity, is cdmp's own
    # rollout, whose phase is an RK4-integrated state instead of exp(-alpha_s t / tau):
    # measured 3.2e-13 m (that phase's error is ~1e-20 per step; 1e-10 is 300x the rounding)
    assert pose["rk4_vs_cdmp_m"] < 1e-10
    # so the whole same-weights difference is that lead, 1e9 times the rounding (measured
    # 3.1e-4 m, 6.3e-4 of the 0.5 m extent): their motion runs one dt early, it is cdmp's at
    # t_{k+1} to 2.3e-6 m (the rest: the start velocity, 4e-7 m, and the learning)
    assert pose["same_weights_mp_vs_cdmp_m"] > 1e6 * pose["rk4_vs_cdmp_m"]
    assert pose["mp_vs_cdmp_one_step_later_m"] < 0.02 * pose["mutual_m"]
    assert pose["start_velocity_effect_m"] < 1e-6
    # each library's own learning: the same weights but for the finite-difference
    # stencils and its zeroed last acceleration (measured 7.8e-5 of the largest weight)
    assert pose["weights_relative_difference_pos"] < 1e-3


def test_pose_both_reproduce_the_demo(pose):
    ext = pose["demo_extent_m"]  # 0.498 m from the goal at most
    assert pose["n_on_grid"] == 151  # every third of the 150 Hz samples lies on t_k
    assert pose["cdmp_reproduction_m"] < 1e-4 * ext  # measured 2.4e-5 m (4.7e-5 of it)
    assert pose["cdmp_reproduction_rad"] < 1e-4  # measured 3.2e-5 rad
    assert pose["mp_reproduction_m"] < 2e-3 * ext  # measured 3.1e-4 m: the one-step lead
    assert pose["mp_reproduction_rad"] < 2e-3  # measured 6.1e-4 rad: its Euler step
    assert pose["mutual_m"] < 2e-3 * ext and pose["mutual_rad"] < 2e-3


def test_pose_orientation_is_the_orientation_comparison(pose):
    # one phase, decoupled rows: the pose chart's rotation weights are those of the
    # orientation primitive alone (measured 4.5e-15 relative)
    assert pose["rotation_weights_vs_orientation_alone"] < 1e-12
    # the axis turns through 90 degrees: the same weights give motions 1.3e-2 rad apart,
    # 20x what the Euler scheme alone accounts for (6.1e-4): the J(v) of the formulation
    assert pose["same_weights_same_euler_rad"] > 10 * pose["cdmp_euler_vs_rk4_rad"]
    assert pose["weights_relative_difference_rot"] > 1e-2  # measured 2.2e-2
