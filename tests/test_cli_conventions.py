"""Command-line conventions a new user expects (issue #15): --version, a bare `cdmp`,
`python -m certificates`, --json on every reporting command, honest hints."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from conftest import DEMOS, ROOT

from certificates import __version__
from certificates.cli import main
from certificates.errors import warning_line


def test_version_and_usage(capsys):
    with pytest.raises(SystemExit) as ex:
        main(["--version"])
    assert ex.value.code == 0 and capsys.readouterr().out.strip() == f"cdmp {__version__}"
    assert main([]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: cdmp") and "verify" in out and "gate" in out


def test_python_dash_m_runs_the_cli():
    run = subprocess.run([sys.executable, "-m", "certificates", "--version"],
                         capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0 and run.stdout.strip() == f"cdmp {__version__}"


def test_learn_reports_the_fit_error_and_json(tmp_path, capsys):
    out = tmp_path / "A.json"
    assert main(["learn", str(DEMOS / "A.csv"), "--kind", "discrete", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "fit:" in text and "% (max)" in text and "% (RMS)" in text
    assert main(["learn", str(DEMOS / "A.csv"), "--kind", "discrete", "--n-basis", "5",
                 "-o", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["n_basis"] == 5 and 0 < s["fit_error"]["rms"] <= s["fit_error"]["max"] < 1


def test_gate_rollout_and_check_speak_json(tmp_path, capsys):
    lib = ROOT / "examples" / "library"
    assert main(["gate", str(lib), "--json"]) == 0
    g = json.loads(capsys.readouterr().out)
    assert g["ok"] and g["certified"] == g["total"] == len(g["rows"]) > 0
    assert main(["check", str(lib / "primitives" / "A.cert.json"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "valid"
    spec = tmp_path / "a.yaml"
    spec.write_text(f"primitives:\n  A: {{kind: discrete, demo: {DEMOS / 'A.csv'}}}\n"
                    "plan: {primitive: A}\n")
    assert main(["rollout", str(spec), "-o", str(tmp_path / "a.csv"), "--t-end", "0.2",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["certified"] and r["steps"] == 200 and r["dims"] == 2


def test_rollout_of_an_ode_spec_says_what_rollout_takes(tmp_path, capsys):
    spec = ROOT / "examples" / "systems" / "linear_stable.yaml"
    assert main(["rollout", str(spec), "-o", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "general ODE spec" in err and "composition" in err


def test_uncertified_hint_is_true(tmp_path, capsys):
    """The refusal says --allow-uncertified integrates it: then it must."""
    spec = tmp_path / "a.yaml"
    spec.write_text(f"dmp: {{alpha_s: 300}}\nprimitives:\n  A: {{kind: discrete, demo: "
                    f"{DEMOS / 'A.csv'}}}\nplan: {{primitive: A}}\n")
    out = tmp_path / "a.csv"
    assert main(["rollout", str(spec), "-o", str(out), "--t-end", "0.1"]) == 1
    assert "--allow-uncertified integrates it anyway" in capsys.readouterr().err
    assert main(["rollout", str(spec), "-o", str(out), "--t-end", "0.1",
                 "--allow-uncertified", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["certified"] is False and out.exists()


def test_warnings_have_one_prefix():
    assert warning_line("cdmp: no C compiler found") == "cdmp: warning: no C compiler found"
    assert warning_line("plain text\nsecond line") == "cdmp: warning: plain text second line"


def test_a_missing_cc_is_said_not_ignored(monkeypatch):
    from dmp import codegen

    monkeypatch.setenv("CC", "/nonexistent/gcc")
    codegen._compiler.cache_clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = codegen.compiler()
    codegen._compiler.cache_clear()
    assert any("$CC=/nonexistent/gcc" in str(w.message) for w in caught)
    assert found is None or Path(found).name in ("gcc", "cc")


def test_output_policy_of_verify(tmp_path, capsys):
    """-o writes the certificate of every completed attempt (certified or not: exit 0
    or 1), and nothing for bad input (exit 2) or a timeout."""
    def run(text, *extra):
        spec, out = tmp_path / "s.yaml", tmp_path / "s.cert.json"
        out.unlink(missing_ok=True)
        spec.write_text(text)
        return main(["verify", str(spec), "-o", str(out), *extra]), out

    base = "system: {states: [x], dynamics: {x: \"-x\"}}\nregion: {box: {x: [-1, 1]}}\n"
    code, out = run(base)
    assert code == 0 and json.loads(out.read_text())["status"] == "certified"
    code, out = run(base + "metric: [[1]]\nrate: 2\n")
    assert code == 1 and json.loads(out.read_text())["status"] == "refuted"
    code, out = run(base.replace("-x", "x"))
    assert code == 1 and json.loads(out.read_text())["status"] == "not certified"
    code, out = run(base + "rate: -1\n")
    assert code == 2 and not out.exists()
    dmp_bad = (f"primitives:\n  A: {{kind: discrete, demo: {DEMOS / 'A.csv'}}}\n"
               "plan: {primitive: A, scale: -1}\n")
    code, out = run(dmp_bad)
    assert code == 2 and not out.exists()


def test_demo_column_names_survive_into_primitives_rollouts_and_plots(tmp_path, capsys):
    import numpy as np

    t = np.linspace(0.0, 1.0, 200)
    np.savetxt(tmp_path / "d.csv", np.column_stack([t, np.sin(t), np.cos(t), t**2]),
               delimiter=",", header="t,x,y,z", comments="")
    prim = tmp_path / "p.json"
    assert main(["learn", str(tmp_path / "d.csv"), "--kind", "discrete", "-o", str(prim)]) == 0
    assert json.loads(prim.read_text())["dims"] == ["x", "y", "z"]
    spec = tmp_path / "s.yaml"
    spec.write_text("primitives:\n  P: {kind: discrete, learned: p.json}\nplan: {primitive: P}\n")
    out = tmp_path / "o.csv"
    assert main(["rollout", str(spec), "-o", str(out), "--t-end", "0.2",
                 "--plot", str(tmp_path / "o.png")]) == 0
    assert out.read_text().splitlines()[0] == "t,x,y,z,dx,dy,dz"
    # a primitive file without names (older files) still loads, and rolls out as y1..yn
    doc = json.loads(prim.read_text())
    del doc["dims"]
    prim.write_text(json.dumps(doc))
    assert main(["rollout", str(spec), "-o", str(out), "--t-end", "0.2"]) == 0
    assert out.read_text().splitlines()[0] == "t,y1,y2,y3,yd1,yd2,yd3"


def test_the_dimension_names_are_no_part_of_the_dynamics(prims):
    import dataclasses

    a = prims["A"]
    named = dataclasses.replace(a, dims=("x", "y"))
    assert named.content_hash() == a.content_hash()


def test_the_readme_python_example_runs(monkeypatch):
    import re

    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(ROOT)
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)  # noqa: S102 - our own README
    assert scope["traj"].y.shape[1] == 2 and scope["alone"].y.shape == (1001, 2)


def test_verify_says_what_a_certificate_promises(tmp_path, capsys):
    spec = tmp_path / "s.yaml"
    spec.write_text("system: {states: [x, y], dynamics: {x: \"-x + 0.5*y\", y: \"-2*y\"}}\n"
                    "region: {box: {x: [-1, 1], y: [-1, 1]}}\n")
    assert main(["verify", str(spec)]) == 0
    out = capsys.readouterr().out
    assert "promise:" in out and "exp(-" in out and "sqrt(cond(M))" in out
    assert "upper bound" in out  # the overshoot factor is called what it is


def test_a_rhythmic_promise_names_the_coordinates_it_holds_in():
    from certificates.promise import promise_text

    text = promise_text("transverse_contraction", 2.0, 9.36e3, dmp=True)
    assert "(phase aside)" in text and "1/r^2" in text and "exp(-2 t)" in text
    assert "1/r^2" not in promise_text("transverse_contraction", 2.0, 1.0)


def test_a_three_dimensional_plot_says_it_is_a_projection(tmp_path, monkeypatch):
    import numpy as np

    from dmp import plot
    from dmp.integrate import Trajectory

    titles = []
    real = plot.plt.Axes.set_title
    monkeypatch.setattr(plot.plt.Axes, "set_title",
                        lambda ax, text, *a, **k: (titles.append(text), real(ax, text, *a,
                                                                            **k))[1])
    t = np.linspace(0, 1, 11)
    y = np.column_stack([t, t**2, t**3])
    traj = Trajectory(t, y, y, y, False, dims=("x", "y", "z"))
    plot.save_plot(traj, tmp_path / "p.png", title="plan")
    assert any("projection on x, y" in s for s in titles)


def test_a_reader_that_goes_away_gets_no_traceback_and_no_error_line(tmp_path):
    """`cdmp verify X | head -1`: the pipe closes early; cdmp says nothing and exits 141."""
    spec = tmp_path / "s.yaml"
    spec.write_text("system: {states: [x], dynamics: {x: \"-x\"}}\nregion: {box: {x: [-1, 1]}}\n")
    p = subprocess.Popen([sys.executable, "-m", "certificates", "verify", str(spec)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # the reader is gone before anything is written
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 141
    assert err == ""
