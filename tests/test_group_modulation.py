"""Modulation on every node (issue #14): a parallel or sequence node's scale, rotation and
offset move its whole sub-movement (y -> a R y + b), its time scale re-times it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import run_cli, write_spec

import dmp
from dmp.combine import resolve_modulation

R30 = dmp.rotation_2d(30.0)
SEQ_WINDOWS = [(0, 0, 1.2, 1.5), (1.2, 1.5, math.inf, math.inf)]


def _extent(traj):
    return float(np.ptp(traj.y, axis=0).max())


def _groups(prims):
    a, b, heart = prims["A"], prims["B"], prims["heart"]
    return {
        "parallel": dmp.parallel([a, b.modulate(offset=[9.0, 0.0])], [0.6, 0.4]),
        "sequence": dmp.sequence([a, b.modulate(offset=[9.0, 0.0])], [0.0, 1.5], SEQ_WINDOWS),
        "rhythmic": dmp.parallel([heart, prims["circle"].modulate(scale=0.5)], [0.5, 0.5]),
        "nested": dmp.sequence([dmp.parallel([a, heart.modulate(scale=0.2)], [1.0, 1.0]),
                                b.modulate(offset=[9.0, 0.0])], [0.0, 1.5], SEQ_WINDOWS),
    }


@pytest.mark.parametrize("which", ["parallel", "sequence", "rhythmic", "nested"])
def test_spatial_modulation_moves_the_whole_sub_movement(prims, which):
    node = _groups(prims)[which]
    a, b = 1.7, np.array([3.0, -2.0])
    base = dmp.rollout(node, dt=2e-3, t_end=3.0)
    moved = dmp.rollout(node.modulate(scale=a, rotation=R30, offset=b), dt=2e-3, t_end=3.0)
    want = a * base.y @ R30.T + b
    assert np.abs(moved.y - want).max() <= 1e-9 * _extent(base)
    assert np.abs(moved.yd - a * base.yd @ R30.T).max() <= 1e-9 * np.abs(base.yd).max()


@pytest.mark.parametrize("which", ["parallel", "sequence", "rhythmic", "nested"])
@pytest.mark.parametrize("k", [0.5, 2.0])
def test_time_scale_on_a_group_re_times_it(prims, which, k):
    """Every leaf of the tree has the same time scale, so the shared transformation system
    is slowed with it and the re-timed movement is the same one at t / k: the rollout at
    step k dt reproduces the one at step dt sample for sample."""
    node = _groups(prims)[which]
    base = dmp.rollout(node, dt=2e-3, t_end=3.0)
    slow = dmp.rollout(node.modulate(time_scale=k), dt=2e-3 * k, t_end=3.0 * k)
    assert slow.y.shape == base.y.shape
    assert np.abs(slow.y - base.y).max() <= 1e-9 * _extent(base)


def test_modulations_compose_in_order(prims):
    node = _groups(prims)["parallel"]
    twice = node.modulate(scale=2.0, offset=[1.0, 0.0]).modulate(rotation=R30,
                                                                 offset=[0.0, 1.0])
    once = node.modulate(scale=2.0, rotation=R30, offset=R30 @ [1.0, 0.0] + [0.0, 1.0])
    y1 = dmp.rollout(twice, dt=2e-3, t_end=1.0).y
    y2 = dmp.rollout(once, dt=2e-3, t_end=1.0).y
    assert np.abs(y1 - y2).max() <= 1e-12 * np.abs(y1).max()


def test_resolution_moves_scale_rotation_and_time_onto_the_leaves(prims):
    a, b = prims["A"], prims["B"]
    inner = dmp.sequence([a.modulate(offset=[1.0, 0.0]), b], [0.0, 1.5],
                         SEQ_WINDOWS).modulate(scale=2.0, time_scale=3.0, offset=[0.0, 5.0])
    outer = dmp.parallel([inner], [1.0]).modulate(rotation=R30)
    r = resolve_modulation(outer)
    seq = r.nodes[0]
    assert (r.scale, seq.scale, seq.time_scale) == (1.0, 1.0, 1.0)
    assert np.array_equal(seq.rotation, np.eye(2))
    assert np.allclose(seq.offset, R30 @ [0.0, 5.0])  # the group keeps its offset, rotated
    assert seq.t_offsets == (0.0, 4.5)
    assert seq.windows[0] == pytest.approx((0, 0, 3.6, 4.5))
    assert seq.windows[1][:2] == pytest.approx((3.6, 4.5))
    leaf = seq.nodes[0]
    assert leaf.scale == 2.0 and leaf.time_scale == 3.0
    assert np.allclose(leaf.rotation, R30)
    assert np.allclose(leaf.offset, R30 @ (2.0 * np.array([1.0, 0.0])))


def test_a_tree_without_group_modulation_is_unchanged_to_the_bit(prims):
    node = _groups(prims)["nested"]
    assert dmp.combine.node_key(node) == dmp.combine._key(resolve_modulation(node))


def test_group_modulation_is_certified_with_the_leaves_scaled(prims):
    from dmp.certify import certify

    node = _groups(prims)["sequence"]
    plain, scaled = certify(node), certify(node.modulate(scale=3.0, offset=[1.0, 1.0]))
    assert plain.certified and scaled.certified
    # the coupling bound grows with the scale; the offset changes no Jacobian
    from fractions import Fraction

    ratio = Fraction(scaled.extra["coupling_bound"]) / Fraction(plain.extra["coupling_bound"])
    assert float(ratio) == pytest.approx(3.0, rel=1e-6)


@pytest.mark.parametrize("bad, fragment", [
    ({"scale": 0.0}, "scale"),
    ({"time_scale": -1.0}, "time_scale"),
    ({"offset": [1.0, 2.0, 3.0]}, "offset"),
    ({"rotation": [[1.0, 0.1], [0.0, 1.0]]}, "orthonormal"),
])
def test_bad_group_modulation_is_refused_in_one_line(prims, bad, fragment):
    node = _groups(prims)["parallel"]
    with pytest.raises(Exception) as err:
        node.modulate(**bad)
    assert fragment in str(err.value) and "\n" not in str(err.value)


# --- specs: the same keys on parallel and sequence nodes --------------------------------

GROUP_SPEC = """
primitives:
  B: {kind: discrete, demo: DEMOS/B.csv}
  L: {kind: discrete, demo: DEMOS/L.csv}
plan:
  sequence:
    - {primitive: B, window: [0.0, 0.0, 1.2, 1.5]}
    - {primitive: L, offset: [9, 0], t_offset: 1.5, window: [1.2, 1.5, .inf, .inf]}
  scale: 0.5
  rotation_deg: 90
  offset: [1, 2]
  time_scale: 2
rollout: {dt: 0.004, t_end: 2.0}
"""


def test_group_keys_in_a_spec_certify_check_and_bind(tmp_path, capsys):
    from certificates.spec import load_dmp_spec

    spec = write_spec(tmp_path, GROUP_SPEC)
    cert = tmp_path / "spec.cert.json"
    code, out, _ = run_cli(capsys, "verify", spec, "-o", cert)
    assert code == 0 and "certified (contraction), rate 0.45" in out  # slowed by 2
    assert run_cli(capsys, "check", cert, spec)[0] == 0
    # the plan rolls out as the unmodulated sequence, turned, halved, moved and slowed
    unmodulated = GROUP_SPEC.replace("  scale: 0.5\n  rotation_deg: 90\n  offset: [1, 2]\n"
                                     "  time_scale: 2\n", "")
    assert unmodulated != GROUP_SPEC
    plain = load_dmp_spec(write_spec(tmp_path, unmodulated, "p.yaml"))
    base = dmp.rollout(plain.plan, dt=2e-3, t_end=1.0)
    moved = dmp.rollout(load_dmp_spec(spec).plan, dt=4e-3, t_end=2.0)
    R = dmp.rotation_2d(90.0)
    assert np.abs(moved.y - (0.5 * base.y @ R.T + [1, 2])).max() <= 1e-9 * _extent(base)
    # a changed group offset makes the certificate stale
    other = write_spec(tmp_path, GROUP_SPEC.replace("offset: [1, 2]", "offset: [1, 2.5]"), "o.yaml")
    code, out, _ = run_cli(capsys, "check", cert, other)
    assert code == 1 and "stale" in out


@pytest.mark.parametrize("edit, fragment", [
    (("scale: 0.5", "scale: -0.5"), "plan.scale: expected a number > 0, got -0.5 (the sequence"),
    (("time_scale: 2", "time_scale: [2]"), "plan.time_scale: expected a number"),
    (("offset: [1, 2]", "offset: [1, 2, 3]"), "plan.offset"),
    (("rotation_deg: 90", "rotation: [[1, 0], [0, -1]]"), "plan.rotation"),
])
def test_bad_group_keys_name_the_node(tmp_path, capsys, edit, fragment):
    spec = write_spec(tmp_path, GROUP_SPEC.replace(*edit))
    code, out, err = run_cli(capsys, "verify", spec)
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("bad", [{"offset": "x"}, {"rotation": "x"},
                                 {"rotation": [[1, "a"], [0, 1]]}, {"rotation": float("nan")},
                                 {"scale": "a"}])
def test_wrong_types_in_modulate_get_one_line(prims, bad):
    from contraction.errors import InputError

    for node in (prims["A"], _groups(prims)["sequence"]):
        with pytest.raises(InputError) as err:
            node.modulate(**bad)
        assert "\n" not in str(err.value) and "expected" in str(err.value)


def test_nested_modulations_out_of_range_name_the_file(tmp_path, capsys):
    """Each value passes its own check (<= 1e12), their product does not: one line naming
    the file and the plan (an adversarial review found the file missing)."""
    node = "{primitive: A}"
    for _ in range(27):
        node = f"{{parallel: [{node}], scale: 1.0e+12}}"
    spec = write_spec(tmp_path, "primitives:\n  A: {kind: discrete, demo: DEMOS/A.csv}\n"
                 f"plan: {node}\n")
    code, out, err = run_cli(capsys, "verify", spec)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert str(spec) in err and "plan" in err and "out-of-range scale" in err


def test_composed_rotations_near_the_tolerance_stay_rotations(prims):
    """Two rotations each within the 1e-9 orthonormality tolerance compose to one beyond
    it; the product is replaced by its nearest rotation rather than refused."""
    eps = 4.6e-10
    R = np.array([[1.0 + eps, 0.0], [0.0, 1.0 + eps]])
    inner = dmp.parallel([prims["A"].modulate(rotation=R)], [1.0])
    node = dmp.parallel([inner.modulate(rotation=R)], [1.0])
    leaf = resolve_modulation(node).nodes[0].nodes[0]
    assert np.abs(leaf.rotation.T @ leaf.rotation - np.eye(2)).max() < 1e-12
