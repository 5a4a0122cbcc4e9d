"""Findings of the adversarial review of the phase envelope and the SO(3) certificates,
kept as tests: bounded work on nasty bases, and coarse demos through the cut locus."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dmp
import dmp.slope_bound as sb
from contraction.errors import InputError
from dmp import basis
from dmp import quaternion as qt
from dmp.orientation import learn_orientation

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("n_basis, alpha_s", [(3, 15.0), (10, 60.0)])
def test_slope_bound_does_bounded_work_and_stays_an_upper_bound(monkeypatch, n_basis, alpha_s):
    """Gaussian widths over many orders of magnitude (alpha_s large against n_basis): the
    refinement stops at its budget (it ran out of memory before), still above the slope."""
    seen = {"cells": 0}
    orig = sb._cell_bounds

    def counted(kind, w, a, lo, hi):
        seen["cells"] += len(lo)
        return orig(kind, w, a, lo, hi)

    monkeypatch.setattr(sb, "_cell_bounds", counted)
    w = np.arange(float(n_basis))[:, None]
    bound = float(sb.forcing_slope_bound("discrete", w, alpha_s))
    assert seen["cells"] <= sb.MAX_CELL_EVALUATIONS
    c, h = basis.gaussian_centres(n_basis, alpha_s)
    s = np.concatenate([np.linspace(0, 1, 20001), np.geomspace(1e-30, 1e-2, 20001)])
    a, da = -h * (s[:, None] - c) ** 2, -2 * h * (s[:, None] - c)
    e = np.exp(a - a.max(axis=1, keepdims=True))
    q = e / e.sum(axis=1, keepdims=True)
    dF = (q * (1.0 + s[:, None] * (da - (q * da).sum(axis=1, keepdims=True)))) @ w
    assert bound >= float(np.abs(dF).max())


def test_the_phase_envelope_of_such_a_certified_primitive_answers(monkeypatch, tmp_path):
    from dmp.phase_envelope import _slope, phase_envelope

    monkeypatch.setenv("CDMP_CACHE_DIR", str(tmp_path))
    _slope.cache_clear()
    t = np.linspace(0.0, 1.0, 301)
    y = np.stack([10 * t**3 - 15 * t**4 + 6 * t**5, np.sin(np.pi * t)], 1)
    p = dmp.learn(t, y, kind="discrete", alpha_s=15.0, n_basis=3)
    env = phase_envelope(p.modulate(time_scale=2.0))
    assert env.headline() is not None or env.reason


def test_a_coarsely_sampled_turn_through_the_cut_locus_is_refused():
    """A steady turn of 2.28 rad per sample crosses angle pi unseen by the chart's jump
    test (the chart steps only 1.76 times the turn): too coarse a demo is refused."""
    theta = -0.28 + 2.28 * np.arange(4)
    q = qt.exp(theta[:, None] * np.array([0.0, 0.0, 1.0]))
    with pytest.raises(InputError, match="within 0.25 rad of each other"):
        learn_orientation(np.arange(4.0), q, "discrete", centre=np.array([1.0, 0, 0, 0]),
                          n_basis=2)


# --- the second review (issue #16's specs and checker) ---------------------------------------
def test_a_far_start_or_a_zero_motion_costs_bounded_work():
    """A leaf started at t = 1e6 ran the enclosure out of memory; a plan of zero weights
    refined its steps without end. Now: a reason at once, and a bound at once."""
    import dmp
    from dmp.invariance import position_bound
    from dmp.io import load_demo

    t, y = load_demo(ROOT / "examples" / "demos" / "A.csv")
    A = dmp.learn(t, y, "discrete", n_basis=20)
    far = position_bound(dmp.parallel([A.modulate().shifted(1e6)], [1.0]))
    assert far.bound is None and "steps" in far.reason
    zero = position_bound(dmp.parallel([A.modulate(), A.modulate()], [0.0, 0.0]))
    assert zero.bound is not None and zero.bound < 1e-100


def test_a_root_leaf_starts_at_its_t_offset(tmp_path):
    """The root primitive's t_offset was bound but not applied."""
    from certificates.spec import load_dmp_spec
    from dmp.orientation import chart_motion

    (tmp_path / "pose_tilt.csv").write_bytes((ROOT / "examples/demos/pose_tilt.csv").read_bytes())
    moves = []
    for off in (0.0, 5.0):
        (tmp_path / "s.yaml").write_text(
            "primitives:\n  tilt: {kind: orientation, demo: pose_tilt.csv}\n"
            f"plan: {{primitive: tilt, t_offset: {off}}}\n")
        tr = chart_motion(load_dmp_spec(tmp_path / "s.yaml").plan, 1e-3, 6.0)
        moves.append(np.linalg.norm(tr.v[1000] - tr.v[0]))
    assert moves[0] > 0.1 and moves[1] < 0.01, moves  # held (up to its drift) until 5 s
