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
    expected = {f"{v.stem}.yaml": rp.spec_text(v) for p in rp.panels()
                for v in p.variants + p.children}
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


def test_fig2_has_the_captions_weights_left_to_right(rp):
    """Fig. 2's caption: alpha_1 = 0.0, 0.1, ..., 1.0 and alpha_2 = 1 - alpha_1, ordered from
    left to right; kappa_s = 1, R = I; kappa_t = 1 in (A), (C), 0.25 (A) and 6 (heart) in
    (B). Both children of a weight carry the same offset, increasing with the weight."""
    by_key = {p.key: p for p in rp.panels()}
    panels = {"fig2a": ("A", "B", {}, {}), "fig2b": ("A", "heart", {"time_scale": 0.25},
                                                    {"time_scale": 6.0}),
              "fig2c": ("heart", "circle", {}, {})}
    for key, (a, b, mod_a, mod_b) in panels.items():
        prev = None
        for v, w in zip(by_key[key].variants, [i / 10 for i in range(11)], strict=True):
            first, second = v.spec["plan"]["parallel"]
            assert first["weight"] == pytest.approx(w) and v.value == pytest.approx(w)
            assert second["weight"] == pytest.approx(1 - w)
            assert (first["primitive"], second["primitive"]) == (a, b)
            for child, mod in ((first, mod_a), (second, mod_b)):
                assert child.get("time_scale", 1.0) == mod.get("time_scale", 1.0)
                assert "scale" not in child and "rotation_deg" not in child
            assert first.get("offset", [0, 0]) == second.get("offset", [0, 0])
            dx = first.get("offset", [0.0, 0.0])[0]
            assert prev is None or dx > prev, (key, w)
            prev = dx


def test_fig2_markers_follow_the_caption(rp):
    """Circles mark every start; diamonds only the goal of a discrete movement: every
    weight of (A), only alpha_1 = 1 of (B) (the heart's weight is 0 there), none of (C)."""
    from certificates.spec import load_dmp_spec

    def goals(key):
        return [rp.has_goal(load_dmp_spec(rp.SPEC_DIR / f"{v.stem}.yaml").plan)
                for v in {p.key: p for p in rp.panels()}[key].variants]

    assert goals("fig2a") == [True] * 11
    assert goals("fig2b") == [False] * 10 + [True]
    assert goals("fig2c") == [False] * 11


def test_fig3_has_the_captions_time_offsets(rp):
    """Fig. 3's caption: t_off = 0.0, 0.969, 1.939 s (A) and 0.0, 0.970, 4.499 s (B); the
    blends are smooth hand-overs centred on each offset whose activations sum to 1; each
    child is also its own spec (the dotted curves): that node, its modulation and time
    offset, alone."""
    from dmp.combine import window

    by_key = {p.key: p for p in rp.panels()}
    captions = {"fig3a": ([0.0, 0.969, 1.939], ["R", "A", "L"]),
                "fig3b": ([0.0, 0.970, 4.499], ["R", "B", "circle"])}
    for key, (offsets, names) in captions.items():
        (v,) = by_key[key].variants
        seq = v.spec["plan"]["sequence"]
        assert [c["t_offset"] for c in seq] == offsets
        assert [c["primitive"] for c in seq] == names
        wins = [tuple(c["window"]) for c in seq]
        assert wins[0][:2] == (0.0, 0.0) and wins[-1][2:] == (float("inf"),) * 2
        for i, o in enumerate(offsets[1:], start=1):
            # the hand-over to child i: around its offset, one child's fall the next's rise
            assert wins[i][0] < o < wins[i][1]
            assert wins[i - 1][2:] == wins[i][:2]
        for t in [0.01 * k for k in range(int(100 * v.spec["rollout"]["t_end"]))]:
            assert sum(window(t, w) for w in wins) == pytest.approx(1.0, abs=1e-12), t
        children = by_key[key].children
        assert [c.spec["plan"] for c in children] == [
            {k: val for k, val in c.items() if k != "window"} for c in seq]
        assert [c.value for c in children] == offsets
        # a letter is rolled out past its 1 s demo; the rhythmic child as long as the sequence
        for c, o in zip(children, offsets, strict=True):
            assert c.spec["rollout"]["t_end"] >= o + 1.2


def test_fig4_is_fig3b_with_eight_on_b_and_heart_on_the_circle(rp):
    """Fig. 4's caption: on Fig. 3B's sequence, the infinity symbol (eight) in parallel with
    B and the heart in parallel with the circle; the same offsets and windows."""
    by_key = {p.key: p for p in rp.panels()}
    (v3,) = by_key["fig3b"].variants
    (v4,) = by_key["fig4"].variants
    s3, s4 = v3.spec["plan"]["sequence"], v4.spec["plan"]["sequence"]
    place = ("t_offset", "window")
    assert [{k: c[k] for k in place} for c in s4] == [{k: c[k] for k in place} for c in s3]
    assert s4[0] == s3[0]
    for i, rhythmic in ((1, "eight"), (2, "heart")):
        base, extra = s4[i]["parallel"]
        assert {k: val for k, val in base.items() if k != "weight"} == {
            k: val for k, val in s3[i].items() if k not in place}
        assert extra["primitive"] == rhythmic and rp.PRIMS[rhythmic] == "rhythmic"
    assert v4.spec["rollout"]["t_end"] == v3.spec["rollout"]["t_end"]


def test_quick_run_draws_each_fig3_child_alone_and_keeps_the_letters(rp, quick_run):
    """The dotted children are certified specs of their own, and the sequence keeps nearly
    all of each (within 0.1 of the child at the same t along >= 95 % of its arc, from its
    first 5 % to its last 5 %, and passing near its start and end)."""
    rows = {r["panel"]: r for r in quick_run[2]["panels"]}
    for key in ("fig3a", "fig3b"):
        assert [Path(c["spec"]).name for c in rows[key]["children"]] == [
            f"{c.stem}.yaml" for c in {p.key: p for p in rp.panels()}[key].children]
        stats = rows[key]["sequence"]
        assert stats["tol"] == pytest.approx(0.1)
        for c in stats["children"]:
            assert c["kept"] >= 0.95, (key, c)
            assert c["from"] <= 0.05 and c["to"] >= 0.95, (key, c)
            # the pen passes within 5 % of a letter's height of each child's start and end
            assert c["start_gap"] <= 0.5 and c["end_gap"] <= 0.5, (key, c)
        # no hand-over is much faster than the children's own strokes
        peak = max(c["peak_speed"] for c in stats["children"])
        assert max(stats["handover_peak_speeds"]) <= 1.5 * peak
    assert rows["fig4"]["children"] == [] and rows["fig4"]["sequence"] is None


def test_quick_run_stands_fig2_left_to_right(quick_run):
    """The drawn rollouts themselves are ordered by weight along y1 and do not overlap."""
    rows = {r["panel"]: r["specs"] for r in quick_run[2]["panels"]}
    for key in ("fig2a", "fig2b", "fig2c"):
        ranges = [s["y1_range"] for s in rows[key]]
        assert len(ranges) == 3
        for (_, hi), (lo, _) in zip(ranges[:-1], ranges[1:], strict=True):
            assert hi < lo, key


def test_quick_run_certifies_every_panel_and_writes_pngs(rp, quick_run):
    code, out, summary = quick_run
    assert code == 0 and summary["quick"] is True
    rows = summary["panels"]
    keys = [p.key for p in rp.panels()]
    assert [r["panel"] for r in rows] == keys
    # every panel has at least one spec, all certified with a positive rate
    assert all(r["specs"] for r in rows)
    specs = [dict(s, panel=r["panel"]) for r in rows for s in r["specs"] + r["children"]]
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
