"""scripts/reproduce_paper.py: every panel of Figures 1-4 from a certified spec, as a PNG."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "reproduce_paper.py"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def rp():
    spec = importlib.util.spec_from_file_location("reproduce_paper", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["reproduce_paper"] = mod
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def quick_run(rp, tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    summary = out / "summary.json"
    code = rp.main(["--quick", "--out", str(out), "--summary-json", str(summary)])
    return code, out, json.loads(summary.read_text())


def test_committed_specs_are_the_generated_ones(rp):
    """Users run the committed specs: they must be exactly what the script draws."""
    expected = {f"{v.stem}.yaml": rp.spec_text(v) for p in rp.panels() for v in p.variants}
    on_disk = {p.name: p.read_text() for p in rp.SPEC_DIR.glob("*.yaml")}
    assert set(on_disk) == set(expected)
    stale = [name for name, text in expected.items() if on_disk[name] != text]
    assert not stale, f"regenerate with --write-specs: {stale}"


def test_panels_are_the_papers(rp):
    """14 panels: Fig. 1 A-H, Fig. 2 a-c, Fig. 3 a-b, Fig. 4."""
    keys = [p.key for p in rp.panels()]
    assert keys == [f"fig1{c}" for c in "abcdefgh"] + ["fig2a", "fig2b", "fig2c", "fig3a",
                                                       "fig3b", "fig4"]


def test_fig1_has_the_captions_values(rp):
    """Fig. 1's caption: eight spatial scales, six rotations, time scales 0.5, 1, 2 drawn at
    t = [0.25, ..., 2.0] tau_d (letter, tau_d = 1 s) and T (heart, T = 2 pi)."""
    import math

    by_key = {p.key: p for p in rp.panels()}
    scales = [0.1, 0.2, 0.3, 0.5, 0.8, 1.0, 1.5, 2.0]
    snaps = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]
    for prim, (alone, sc, rot, ts), unit in (("A", "abcd", 1.0), ("heart", "efgh", 2 * math.pi)):
        (v,) = by_key[f"fig1{alone}"].variants
        assert v.spec["plan"] == {"primitive": prim}
        plans = {k: [v.spec["plan"] for v in by_key[f"fig1{k}"].variants] for k in (sc, rot, ts)}
        assert plans[sc] == [{"primitive": prim, "scale": s} for s in scales]
        assert plans[rot] == [{"primitive": prim, "rotation_deg": r}
                              for r in (0, 60, 120, 180, 240, 300)]
        assert plans[ts] == [{"primitive": prim, "time_scale": k} for k in (0.5, 1.0, 2.0)]
        panel = by_key[f"fig1{ts}"]
        assert panel.snapshots == pytest.approx([f * unit for f in snaps])
        # every time scale is rolled out past the last snapshot
        assert all(v.spec["rollout"]["t_end"] >= max(panel.snapshots) - 1e-12
                   for v in panel.variants)
    # the caption's diamonds mark the discrete goal only
    assert all(by_key[f"fig1{c}"].extra.get("goal_marker", True) for c in "abcd")
    assert not any(by_key[f"fig1{c}"].extra["goal_marker"] for c in "efgh")


def test_quick_run_certifies_every_panel_and_writes_pngs(rp, quick_run):
    code, out, summary = quick_run
    assert code == 0 and summary["quick"] is True
    rows = summary["panels"]
    keys = [p.key for p in rp.panels()]
    assert [r["panel"] for r in rows] == keys
    # every panel has at least one spec, all certified with a positive rate
    assert all(r["specs"] for r in rows)
    specs = [dict(s, panel=r["panel"]) for r in rows for s in r["specs"]]
    for r in specs:
        assert r["status"] == "certified", r
        assert r["rate"] is not None and r["rate"] > 0
        assert r["property"] in ("contraction", "transverse_contraction")
    rhythmic = {r["panel"] for r in specs if r["property"] == "transverse_contraction"}
    assert rhythmic == {"fig1e", "fig1f", "fig1g", "fig1h", "fig2b", "fig2c", "fig3b", "fig4"}
    pngs = {r["panel"]: Path(r["png"]) for r in rows}
    for key, path in pngs.items():
        assert path.parent == out and path.name == f"{key}.png"
        data = path.read_bytes()
        assert data[:8] == PNG_MAGIC, key
        assert len(data) > 5000, key  # a drawn figure, not an empty canvas
    table = (out / "certificates.md").read_text()
    for r in specs:
        assert Path(r["spec"]).name in table


def test_quick_mode_reduces_variants_but_keeps_the_extremes(rp, quick_run):
    rows = {r["panel"]: r["specs"] for r in quick_run[2]["panels"]}
    n_quick = sum(len(s) for s in rows.values())
    n_full = sum(len(p.variants) for p in rp.panels())
    assert n_quick < n_full
    assert {Path(s["spec"]).name for s in rows["fig2a"]} == {
        "fig2a_A_B_w0.yaml", "fig2a_A_B_w0p5.yaml", "fig2a_A_B_w1.yaml"}


def test_uncertified_spec_makes_the_script_exit_1(rp, tmp_path, monkeypatch, capsys):
    """Under a cond(M) bound of 10 the transformation system has no positive rate, so
    the spec is not certified: its panel must fail, by name."""
    spec = yaml.safe_load((rp.SPEC_DIR / "fig2b_A_heart_w0.yaml").read_text())
    spec["verify"] = {"cond_bound": 10}
    specs = tmp_path / "specs"
    specs.mkdir()
    (specs / "bad_heart.yaml").write_text(yaml.safe_dump(spec))
    (tmp_path / "demos").symlink_to(ROOT / "examples" / "demos")
    panel = rp.Panel("figX", "a slow heart", "weights",
                     [rp.Variant("bad_heart", 0.0, spec, "test")], [0.0])
    monkeypatch.setattr(rp, "panels", lambda: [panel])
    out = tmp_path / "out"
    code = rp.run(out, quick=True, spec_dir=specs)
    assert code == 1
    err = capsys.readouterr().err
    assert "figX" in err and "bad_heart.yaml" in err
    assert not (out / "figX.png").exists()
    assert "not certified" in (out / "certificates.md").read_text()


def test_missing_spec_is_bad_input(rp, tmp_path, capsys):
    assert rp.run(tmp_path / "out", quick=True, spec_dir=tmp_path) == 2
    assert "missing" in capsys.readouterr().err


def test_cli_verify_agrees_with_the_script(rp, quick_run):
    """`cdmp verify --json` on a committed spec gives the certificate the script reports."""
    import subprocess

    (fig4,) = [r for r in quick_run[2]["panels"] if r["panel"] == "fig4"][0]["specs"]
    proc = subprocess.run([sys.executable, "-m", "certificates.cli", "verify", fig4["spec"],
                           "--json"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["status"] == "certified" == fig4["status"]
    assert out["property"] == fig4["property"]
    assert out["rate"] == pytest.approx(fig4["rate"], rel=1e-12)
