"""Orientation and pose specs through the CLI (issue #16): verify, check, rollout, report,
gate and learn; the cut locus refused, tampered and stale certificates caught."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from certificates.binding import seal
from certificates.check import check_file
from dmp import quaternion as qt

ROOT = Path(__file__).resolve().parents[2]
DEMOS = ROOT / "examples" / "demos"
GAINS = "dmp: {alpha_z: 48, beta_z: 12, n_basis: 20}\n"


def _spec(d: Path, body: str, name="spec.yaml") -> Path:
    for f in ("pose_tilt.csv", "pose_polish.csv", "wrist_period.csv"):
        if not (d / f).exists():
            shutil.copy(DEMOS / f, d / f)
    p = d / name
    p.write_text(GAINS + body)
    return p


@pytest.fixture(scope="module")
def tilt_cert(tmp_path_factory):
    """A tilt: the certificate and its spec."""
    d = tmp_path_factory.mktemp("tilt")
    spec = _spec(d, "primitives:\n  tilt: {kind: orientation, demo: pose_tilt.csv}\n"
                    "plan: {primitive: tilt}\n")
    from certificates.cli import main

    assert main(["verify", str(spec), "-o", str(d / "cert.json")]) == 0
    return d, spec


@pytest.fixture(scope="module")
def polish_plan(tmp_path_factory):
    """The shipped pose plan: a discrete pose, then a rhythmic one (sequence)."""
    d = tmp_path_factory.mktemp("polish")
    shutil.copytree(ROOT / "examples" / "pose", d / "pose")
    shutil.copytree(DEMOS, d / "demos")
    return d / "pose" / "approach_and_polish.yaml"


def test_verify_json_states_the_ball_and_check_accepts_it(tilt_cert, capsys):
    d, spec = tilt_cert
    code, out, _ = run_cli(capsys, "verify", str(spec), "--json")
    assert code == 0
    s = json.loads(out)
    so3 = s["region"]["so3"]
    assert s["status"] == "certified" and s["property"] == "contraction"
    # the tilt turns by 40 degrees: the proven ball is just above it, and below pi
    assert math.radians(40) - 0.01 < so3["invariance_bound"] <= so3["geodesic_radius"] < 0.75
    assert "push" in s["envelopes"] and "phase" in s["envelopes"]
    v = check_file(d / "cert.json", spec)
    assert v.status == "valid", v.reasons
    assert any("geodesic ball" in c for c in v.checks)


def test_a_ball_reaching_the_cut_locus_is_not_certified(tmp_path, capsys):
    for rho, why in ((math.pi, "cut locus"), (3.5, "cut locus"), (3.1415, "cut locus"),
                     (0.3, "invariance")):
        spec = _spec(tmp_path, "primitives:\n  tilt: {kind: orientation, demo: pose_tilt.csv}\n"
                               f"plan: {{primitive: tilt}}\nregion: {{geodesic_radius: {rho}}}\n")
        code, out, _ = run_cli(capsys, "verify", str(spec), "--json")
        s = json.loads(out)
        assert code == 1 and s["status"] == "not certified" and why in s["reason"], s["reason"]
        code, _, err = run_cli(capsys, "rollout", str(spec), "-o", str(tmp_path / "t.csv"))
        assert code == 1 and "not certified" in err
        assert not (tmp_path / "t.csv").exists()


def _resealed(doc, edit):
    doc = json.loads(json.dumps(doc))
    edit(doc)
    return seal({k: w for k, w in doc.items() if k != "certificate_hash"})


TAMPERS = {
    "radius beyond pi": lambda d: d["region"]["so3"].update(geodesic_radius=3.5),
    "radius at pi": lambda d: d["region"]["so3"].update(geodesic_radius=math.pi),
    "radius below the bound": lambda d: d["region"]["so3"].update(geodesic_radius=0.3),
    "radius a string": lambda d: d["region"]["so3"].update(geodesic_radius="0.8"),
    "centre moved": lambda d: d["region"]["so3"].update(centre=[1.0, 0.0, 0.0, 0.0]),
    "ball removed": lambda d: d["region"].pop("so3"),
    "bound lowered": lambda d: d["extra"].update(invariance_bound="1/10"),
    "root rate above the chart's": lambda d: d.update(rate={"exact": "1000", "float": 1000.0}),
    "root made a plain DMP node": lambda d: d.update(method="theorem:parallel_combination"),
    "chart child doubled": lambda d: d.update(children=d["children"] * 2),
    "chart rate": lambda d: d["children"][0].update(rate={"exact": "1000", "float": 1000.0}),
    "bound beyond the ball": lambda d: d["extra"].update(invariance_bound="7"),
    "a claim added": lambda d: d.update(claim_rate={"exact": "100", "float": 100.0},
                                        claim_holds=True),
    "chart says not certified": lambda d: d["children"][0].update(status="not certified"),
    "binding's orientation edited": lambda d: (
        d["binding"]["orientation"].update(n_position=3),
        d.update(binding_hash=__import__("certificates.binding").binding.binding_hash(
            d["binding"]))),
}


@pytest.mark.parametrize("name", sorted(TAMPERS))
def test_a_tampered_orientation_certificate_is_caught(tilt_cert, tmp_path, name):
    d, spec = tilt_cert
    doc = json.loads((d / "cert.json").read_text())
    bad = tmp_path / "cert.json"
    bad.write_text(json.dumps(_resealed(doc, TAMPERS[name])))
    v = check_file(bad, spec)
    assert v.status == "invalid", (name, v.status, v.reasons)


def test_an_edited_demo_makes_the_certificate_stale(tilt_cert, tmp_path):
    d, spec = tilt_cert
    e = tmp_path / "e"
    shutil.copytree(d, e)
    lines = (e / "pose_tilt.csv").read_text().splitlines()
    lines[5] = lines[5][:-1] + ("1" if lines[5][-1] != "1" else "2")
    (e / "pose_tilt.csv").write_text("\n".join(lines) + "\n")
    v = check_file(e / "cert.json", e / "spec.yaml")
    assert v.status == "stale", v.reasons


def test_pose_plan_rolls_out_compiled_with_a_continuous_blend(polish_plan, tmp_path, capsys):
    out = tmp_path / "traj.csv"
    code, text, err = run_cli(capsys, "rollout", str(polish_plan), "-o", str(out),
                              "--plot", str(tmp_path / "p.png"), "--json")
    assert code == 0, err
    summary = json.loads(text)
    assert summary["compiled"] and summary["certified"] and summary["dims"] == 7
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["t", "x", "y", "z", "qw", "qx", "qy", "qz", "wx", "wy", "wz", "dx", "dy",
                      "dz"]
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    t, p, q, omega = data[:, 0], data[:, 1:4], data[:, 4:8], data[:, 8:11]
    assert np.allclose(np.linalg.norm(q, axis=1), 1, atol=1e-12)
    # no jump anywhere, the window edges (3 and 3.5 s) included: each 2 ms step turns by
    # what the angular velocity says, and never by more than 2 mrad
    turn = qt.angle(qt.multiply(q[1:], qt.conjugate(q[:-1])))
    dt = np.diff(t)
    assert turn.max() < 2e-3
    speed = 0.5 * (np.linalg.norm(omega[1:], axis=1) + np.linalg.norm(omega[:-1], axis=1))
    assert np.all(turn <= speed * dt * 1.05 + 1e-6)
    assert np.linalg.norm(np.diff(p, axis=0), axis=1).max() < 2e-3
    # it ends polishing: circling the goal position, the pad near the goal orientation
    late = t > 6
    assert np.ptp(p[late, 0]) > 0.06 and np.ptp(p[late, 2]) < 1e-3
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_orientation_parallel_of_a_discrete_and_a_rhythmic_leaf(tmp_path, capsys):
    spec = ROOT / "examples" / "pose" / "tilt_and_wrist.yaml"
    code, text, _ = run_cli(capsys, "verify", str(spec), "--json")
    s = json.loads(text)
    assert code == 0 and s["property"] == "transverse_contraction"
    assert s["region"]["so3"]["geodesic_radius"] < math.pi
    code, _, err = run_cli(capsys, "rollout", str(spec), "-o", str(tmp_path / "t.npz"))
    assert code == 0, err
    z = np.load(tmp_path / "t.npz")
    assert set(z.files) == {"t", "q", "omega", "v", "centre"}
    angle = np.linalg.norm(z["v"], axis=1)
    assert angle.max() < s["region"]["so3"]["invariance_bound"]
    turn = qt.angle(qt.multiply(z["q"][1:], qt.conjugate(z["q"][:-1])))
    assert turn.max() < 5e-3  # 2 ms steps: continuous


@pytest.mark.slow
def test_report_draws_the_orientation(polish_plan, tmp_path, capsys):
    cert = tmp_path / "c.json"
    code, _, err = run_cli(capsys, "verify", str(polish_plan), "-o", str(cert))
    assert code == 0, err
    code, _, err = run_cli(capsys, "report", str(cert), "-o", str(tmp_path / "r.html"))
    assert code == 0, err
    md = (tmp_path / "r.md").read_text()
    assert "rolled-out movement on SO(3)" in md and "geodesic ball of" in md
    assert (tmp_path / "r_files" / "movement.png").stat().st_size > 20_000


def test_learn_and_gate_an_orientation_library(tmp_path, capsys):
    lib = tmp_path / "lib"
    lib.mkdir()
    code, out, err = run_cli(capsys, "learn", str(DEMOS / "pose_tilt.csv"), "--kind", "pose",
                             "--n-basis", "20", "-o", str(lib / "tool.json"), "--json")
    assert code == 0, err
    fit = json.loads(out)["fit_error"]
    assert fit["angle_max_rad"] < 1e-3 and fit["position_max"] < 1e-3
    code, _, err = run_cli(capsys, "verify", str(lib / "tool.json"), "-o",
                           str(lib / "tool.cert.json"))
    assert code == 0, err
    assert run_cli(capsys, "gate", str(lib))[0] == 0
    doc = json.loads((lib / "tool.cert.json").read_text())
    doc["region"]["so3"]["geodesic_radius"] = 0.3  # below what the motion reaches
    (lib / "tool.cert.json").write_text(json.dumps(seal(
        {k: w for k, w in doc.items() if k != "certificate_hash"})))
    code, out, _ = run_cli(capsys, "gate", str(lib))
    assert code == 1 and "invalid" in out


BAD_SPECS = {
    "rotation on an inner group": (
        "plan:\n  parallel:\n    - sequence:\n        - {primitive: a}\n"
        "      rotation: [1, 0, 0, 0]\n    - {primitive: a}\n", "plan.parallel[0].rotation"),
    "scale on a pose": ("plan: {primitive: p, scale: 2}\n", "plan.scale"),
    "offset on an orientation": ("plan: {primitive: a, offset: [0, 0, 1]}\n", "plan.offset"),
    "rotation_deg": ("plan: {primitive: a, rotation_deg: 30}\n", "plan.rotation_deg"),
    "not a unit quaternion": ("plan: {primitive: a, rotation: [1, 1, 0, 0]}\n",
                              "plan.rotation"),
    "a reflection": ("plan: {primitive: a, rotation: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}\n",
                     "plan.rotation"),
    "centre not a quaternion": ("plan: {primitive: a, centre: [1, 0, 0]}\n", "plan.centre"),
    "orientation and pose mixed": ("plan:\n  parallel: [{primitive: a}, {primitive: p}]\n",
                                   "primitives"),
    "unknown region key": ("plan: {primitive: a}\nregion: {box: {}}\n", "region.box"),
    "radius a string": ("plan: {primitive: a}\nregion: {geodesic_radius: big}\n",
                        "region.geodesic_radius"),
    "time scale 1e-300": ("plan: {primitive: a, time_scale: 1.0e-300}\n", "plan.time_scale"),
}


@pytest.mark.parametrize("name", sorted(BAD_SPECS))
def test_bad_orientation_specs_get_one_line_and_exit_2(tmp_path, capsys, name):
    body, field = BAD_SPECS[name]
    prims = ("primitives:\n  a: {kind: orientation, demo: pose_tilt.csv}\n"
             "  p: {kind: pose, demo: pose_tilt.csv}\n")
    if name != "orientation and pose mixed" and "primitive: p" not in body:
        prims = "primitives:\n  a: {kind: orientation, demo: pose_tilt.csv}\n"
    if "primitive: p," in body:
        prims = "primitives:\n  p: {kind: pose, demo: pose_tilt.csv}\n"
    spec = _spec(tmp_path, prims + body)
    code, out, err = run_cli(capsys, "verify", str(spec))
    assert code == 2 and out == "", (name, out)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in err, (name, err)


def test_a_pose_kind_needs_positions(tmp_path, capsys):
    spec = _spec(tmp_path, "primitives:\n  w: {kind: pose, motion: rhythmic, "
                           "demo: wrist_period.csv}\nplan: {primitive: w}\n")
    code, _, err = run_cli(capsys, "verify", str(spec))
    assert code == 2 and "x, y, z" in err


@pytest.mark.slow
def test_fuzzed_quaternion_demos_through_cdmp_learn_exit_0_or_2(tmp_path, capsys):
    """100 mutated pose demos (bytes, cells, NaN, huge numbers, scaled quaternions, shuffled
    headers, truncation): `cdmp learn` learns or refuses each in one line, never a
    traceback."""
    from test_orientation_io import _mutate

    text = (DEMOS / "pose_tilt.csv").read_bytes()
    rng = np.random.default_rng(16)
    codes = {0: 0, 2: 0}
    for n in range(100):
        mutated = text
        for _ in range(rng.integers(1, 3)):
            mutated = _mutate(mutated, rng)
        demo = tmp_path / f"m{n}.csv"
        demo.write_bytes(mutated)
        kind = ("pose", "orientation")[n % 2]
        code, _, err = run_cli(capsys, "learn", str(demo), "--kind", kind, "--n-basis", "10",
                               "-o", str(tmp_path / f"m{n}.json"))
        assert code in codes, (n, code, err)
        codes[code] += 1
        if code == 2:
            errors = [ln for ln in err.strip().splitlines()
                      if not ln.startswith("cdmp: warning: ")]
            assert "Traceback" not in err and len(errors) == 1, err
            assert not (tmp_path / f"m{n}.json").exists()
        else:
            assert (tmp_path / f"m{n}.json").exists()
    assert codes[0] >= 5 and codes[2] >= 5, codes


def _reach_csv(d: Path) -> None:
    """The positions of the pose demo alone, as a positional demo (t, x, y, z)."""
    from dmp.orientation_io import load_orientation_demo

    t, _, p = load_orientation_demo(DEMOS / "pose_tilt.csv")
    np.savetxt(d / "reach.csv", np.column_stack([t, p]), delimiter=",", header="t,x,y,z",
               comments="", fmt="%.12g")


def test_a_pose_stacked_from_a_position_and_an_orientation_primitive(tmp_path, capsys):
    """A position primitive and an orientation primitive sharing one phase are a pose: the
    stacked one moves exactly as the pose learned from the one pose demo."""
    from certificates.spec import load_dmp_spec
    from dmp.orientation import chart_motion

    _reach_csv(tmp_path)
    stacked = _spec(tmp_path, "primitives:\n  reach: {kind: discrete, demo: reach.csv}\n"
                              "  tilt: {kind: orientation, demo: pose_tilt.csv}\n"
                              "  tool: {kind: pose, position: reach, orientation: tilt}\n"
                              "plan: {primitive: tool, offset: [0.1, 0, 0]}\n", "stacked.yaml")
    whole = _spec(tmp_path, "primitives:\n  tool: {kind: pose, demo: pose_tilt.csv}\n"
                            "plan: {primitive: tool, offset: [0.1, 0, 0]}\n", "whole.yaml")
    a = chart_motion(load_dmp_spec(stacked).plan, 1e-3, 3.0)
    b = chart_motion(load_dmp_spec(whole).plan, 1e-3, 3.0)
    assert np.abs(a.v - b.v).max() < 1e-9 and np.abs(a.p - b.p).max() < 1e-9
    code, _, err = run_cli(capsys, "verify", str(stacked), "-o", str(tmp_path / "c.json"))
    assert code == 0, err
    assert check_file(tmp_path / "c.json", stacked).status == "valid"
    # editing a part (the position demo) makes the pose's certificate stale
    text = (tmp_path / "reach.csv").read_text().replace("0.45,", "0.46,", 1)
    (tmp_path / "reach.csv").write_text(text)
    assert check_file(tmp_path / "c.json", stacked).status == "stale"


STACK_ERRORS = {
    "different durations": ("  tilt: {kind: orientation, demo: short.csv}\n", "tool.tau"),
    "a rhythmic orientation": ("  tilt: {kind: orientation, motion: rhythmic, "
                               "demo: wrist_period.csv}\n", "tool.kind"),
}


@pytest.mark.parametrize("name", sorted(STACK_ERRORS))
def test_a_stacked_pose_needs_one_phase(tmp_path, capsys, name):
    _reach_csv(tmp_path)
    lines = (DEMOS / "pose_tilt.csv").read_text().splitlines()
    (tmp_path / "short.csv").write_text("\n".join(lines[:300]) + "\n")
    tilt, field = STACK_ERRORS[name]
    spec = _spec(tmp_path, "primitives:\n  reach: {kind: discrete, demo: reach.csv}\n" + tilt +
                 "  tool: {kind: pose, position: reach, orientation: tilt}\n"
                 "plan: {primitive: tool}\n")
    code, _, err = run_cli(capsys, "verify", str(spec))
    assert code == 2 and f"primitives.{field}" in err and len(err.strip().splitlines()) == 1


def test_a_position_part_is_not_a_leaf_of_a_pose_plan(tmp_path, capsys):
    _reach_csv(tmp_path)
    spec = _spec(tmp_path, "primitives:\n  reach: {kind: discrete, demo: reach.csv}\n"
                           "  tilt: {kind: orientation, demo: pose_tilt.csv}\n"
                           "plan: {primitive: reach}\n")
    code, _, err = run_cli(capsys, "verify", str(spec))
    assert code == 2 and "plan.primitive" in err and "part of a pose" in err


@pytest.mark.parametrize("edit", [{"n_position": 3.0}, {"n_position": True}, {"version": True}])
def test_primitive_files_with_numbers_of_the_wrong_type_exit_2(tmp_path, capsys, edit):
    code, _, err = run_cli(capsys, "learn", str(DEMOS / "pose_tilt.csv"), "--kind", "pose",
                           "--n-basis", "10", "-o", str(tmp_path / "p.json"))
    assert code == 0, err
    doc = json.loads((tmp_path / "p.json").read_text())
    doc.update(edit)
    (tmp_path / "p.json").write_text(json.dumps(doc))
    code, _, err = run_cli(capsys, "verify", str(tmp_path / "p.json"))
    assert code == 2 and next(iter(edit)) in err and "Traceback" not in err
