"""`cdmp learn` and `cdmp rollout`: happy paths and every kind of bad input (exit 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import DEMOS, ROOT, write_spec
from conftest import run_cli as run


def assert_bad(code, err, *fragments):
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], lines[0]


GOOD = """
primitives:
  A: {kind: discrete, demo: DEMOS/A.csv}
  heart: {kind: rhythmic, demo: DEMOS/heart.csv}
plan:
  parallel:
    - {primitive: A, weight: 0.6, rotation_deg: 30}
    - {primitive: heart, weight: 0.4, scale: 0.2}
rollout: {dt: 0.002, t_end: 1.0}
"""


def test_learn_then_rollout_learned(tmp_path, capsys):
    prim = tmp_path / "lib" / "A.json"
    code, out, err = run(capsys, "learn", DEMOS / "A.csv", "--kind", "discrete", "-o", prim)
    assert code == 0 and prim.exists(), err
    spec = write_spec(tmp_path, "primitives:\n  A: {kind: discrete, learned: lib/A.json}\n"
                      "plan: {primitive: A}\n")
    traj = tmp_path / "out.csv"
    code, out, err = run(capsys, "rollout", spec, "--t-end", "1.0", "-o", traj, "--plot",
                         tmp_path / "p.png")
    assert code == 0, err
    data = np.loadtxt(traj, delimiter=",", skiprows=1)
    assert data.shape == (1001, 5)
    assert (tmp_path / "p.png").stat().st_size > 1000


def test_rollout_npz_and_spec_defaults(tmp_path, capsys):
    spec = write_spec(tmp_path, GOOD)
    code, _, err = run(capsys, "rollout", spec, "-o", tmp_path / "o.npz")
    assert code == 0, err
    with np.load(tmp_path / "o.npz") as z:
        assert z["t"][-1] == pytest.approx(1.0) and z["y"].shape == (501, 2)


def test_shipped_examples_roll_out(tmp_path, capsys):
    for spec in sorted((ROOT / "examples").glob("*.yaml")):
        code, _, err = run(capsys, "rollout", spec, "--t-end", "0.5", "-o", tmp_path / "o.csv")
        assert code == 0, f"{spec.name}: {err}"


def _bad_demo(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


BAD_DEMOS = {
    "columns": ("x,y1\n" + "".join(f"{i},{i}\n" for i in range(200)), "first column is 't'"),
    "nan": ("t,y1\n" + "".join(f"{i},{'nan' if i == 50 else i}\n" for i in range(200)),
            "NaN"),
    "monotonic": ("t,y1\n" + "".join(f"{i % 150},{i}\n" for i in range(200)), "increasing"),
    "short": ("t,y1\n" + "".join(f"{i},{i}\n" for i in range(50)), "2*n_basis"),
}


@pytest.mark.parametrize("case", sorted(BAD_DEMOS))
def test_learn_bad_demo(tmp_path, capsys, case):
    text, fragment = BAD_DEMOS[case]
    demo = _bad_demo(tmp_path, f"{case}.csv", text)
    out = tmp_path / "p.json"
    code, _, err = run(capsys, "learn", demo, "--kind", "discrete", "-o", out)
    assert_bad(code, err, str(demo), fragment)
    assert not out.exists()


@pytest.mark.parametrize("argv,fragment", [
    (["learn", "nope.csv", "--kind", "discrete", "-o", "x.json"], "not found"),
    (["learn", str(DEMOS / "A.csv"), "--kind", "discrete", "--alpha-z", "-5", "-o", "x.json"],
     "alpha_z"),
    (["learn", str(DEMOS / "A.csv"), "--kind", "wavy", "-o", "x.json"], "invalid choice"),
    (["learn", str(DEMOS / "A.csv"), "--kind", "discrete", "--n-basis", "two", "-o", "x.json"],
     "invalid int"),
    (["learn", str(DEMOS / "A.csv"), "--kind", "discrete", "-o", "x.txt"], ".json"),
    (["rollout", "missing.yaml", "-o", "x.csv"], "not found"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_command_lines(tmp_path, capsys, monkeypatch, argv, fragment):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *argv)
    assert_bad(code, err, fragment)
    assert list(tmp_path.iterdir()) == []


BAD_SPECS = {
    "unknown top key": (GOOD + "extra: 1\n", "extra: unknown key"),
    "unknown node key": (GOOD.replace("weight: 0.6,", "weight: 0.6, colour: red,"),
                         "plan.parallel[0].colour: unknown key"),
    "wrong type": (GOOD.replace("scale: 0.2", "scale: big"), "plan.parallel[1].scale"),
    "negative weight": (GOOD.replace("weight: 0.6", "weight: -0.6"), "weight"),
    "negative gain": ("dmp: {alpha_z: -100}\n" + GOOD, "dmp.alpha_z"),
    "non-orthonormal rotation": (GOOD.replace("rotation_deg: 30", "rotation: [[1, 1], [0, 1]]"),
                                 "orthonormal"),
    "reflection": (GOOD.replace("rotation_deg: 30", "rotation: [[1, 0], [0, -1]]"), "det"),
    "nan": (GOOD.replace("scale: 0.2", "scale: .nan"), "finite"),
    "inf": (GOOD.replace("dt: 0.002", "dt: .inf"), "rollout.dt"),
    "huge": (GOOD.replace("scale: 0.2", "scale: 1e300"), "scale"),
    "unknown primitive": (GOOD.replace("primitive: heart", "primitive: hart"), "hart"),
    "missing demo": (GOOD.replace("DEMOS/A.csv", "DEMOS/Z.csv"), "not found"),
    "malformed yaml": ("primitives: [\n", "malformed"),
    "duplicate key": (GOOD + "plan: {primitive: A}\n", "duplicate key"),
    "window outside sequence": (GOOD.replace("weight: 0.6,", "weight: 0.6, window: [0,0,1,1],"),
                                "only applies to children of a sequence"),
    "bad window": ("primitives:\n  A: {kind: discrete, demo: DEMOS/A.csv}\nplan:\n  sequence:\n"
                   "    - {primitive: A, window: [0, 2, 1, 3]}\n", "t1 <= t2"),
    "two node kinds": (GOOD.replace("parallel:", "sequence: []\n  parallel:"), "exactly one"),
    "top level list": ("- 1\n- 2\n", "mapping"),
    "offset length": (GOOD.replace("scale: 0.2", "offset: [1, 2, 3]"), "expected 2 numbers"),
}


@pytest.mark.parametrize("case", sorted(BAD_SPECS))
def test_rollout_bad_spec(tmp_path, capsys, case):
    text, fragment = BAD_SPECS[case]
    spec = write_spec(tmp_path, text)
    out = tmp_path / "traj.csv"
    code, _, err = run(capsys, "rollout", spec, "-o", out, "--plot", tmp_path / "p.png")
    assert_bad(code, err, fragment)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.yaml"]


def test_console_entry_point_never_prints_a_traceback(tmp_path):
    spec = write_spec(tmp_path, GOOD.replace("scale: 0.2", "scale: [1]"))
    res = subprocess.run([sys.executable, "-m", "certificates.cli", "rollout", str(spec), "-o",
                          str(tmp_path / "x.csv")], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert res.returncode == 2
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_uncertified_spec_is_not_rolled_out_unless_allowed(tmp_path, capsys):
    # a cond(M) bound of 10 admits no positive rate for the transformation system
    spec = write_spec(tmp_path, GOOD + "verify: {cond_bound: 10}\n")
    out = tmp_path / "o.csv"
    code, _, err = run(capsys, "rollout", spec, "-o", out)
    assert code == 1 and "not certified" in err and not out.exists()
    code, _, err = run(capsys, "rollout", spec, "-o", out, "--allow-uncertified")
    assert code == 0 and out.exists() and "uncertified" in err
