"""`cdmp gate`: passes on the shipped certified library; fails, listing each item, when a
certificate is missing, stale or invalid; runs in parallel and on a Dask cluster."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from certificates.cli import main
from certificates.gate import run_gate

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "examples" / "library"


def test_shipped_library_passes(capsys):
    assert main(["gate", str(LIB)]) == 0
    out = capsys.readouterr().out
    assert "11/11 certified" in out
    assert "primitives/tool.json" in out and "plans/tool_approach_polish.yaml" in out  # poses


@pytest.fixture
def lib(tmp_path):
    dst = tmp_path / "library"
    shutil.copytree(LIB, dst)
    return dst


def test_gate_lists_missing_stale_and_invalid(lib, capsys):
    (lib / "primitives" / "L.cert.json").unlink()                        # missing
    plan = lib / "plans" / "heart_polish.yaml"                           # stale
    plan.write_text(plan.read_text().replace("scale: 0.5", "scale: 0.6"))
    cert = lib / "plans" / "wave_A.cert.json"                            # invalid
    doc = json.loads(cert.read_text())
    doc["rate"] = {"exact": "1/1", "float": 1.0}
    cert.write_text(json.dumps(doc))
    prim = lib / "primitives" / "B.json"                                 # primitive changed
    p = json.loads(prim.read_text())
    p["weights"][5][1] += 0.5
    prim.write_text(json.dumps(p))
    assert main(["gate", str(lib)]) == 1
    out = capsys.readouterr().out
    rows = {r.item.split("library/")[1]: r.status for r in run_gate(lib)}
    assert rows["primitives/L.json"] == "missing"
    assert rows["plans/heart_polish.yaml"] == "stale"
    assert rows["plans/wave_A.yaml"] == "invalid"
    assert rows["primitives/B.json"] == "stale"
    assert rows["plans/B_then_L.yaml"] == "stale"  # it uses B
    assert rows["primitives/A.json"] == "valid"
    assert "failing:" in out and "L.json" in out and "wave_A.yaml" in out


def test_gate_in_parallel_agrees(lib):
    (lib / "primitives" / "L.cert.json").unlink()
    serial = {r.item: r.status for r in run_gate(lib)}
    parallel = {r.item: r.status for r in run_gate(lib, jobs=2)}
    assert serial == parallel


@pytest.mark.slow  # a cluster's start-up; the process pool is tested in the fast step
def test_gate_on_a_dask_local_cluster(lib):
    distributed = pytest.importorskip("distributed")
    (lib / "primitives" / "L.cert.json").unlink()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        rows = {r.item: r.status for r in run_gate(lib, scheduler=cluster.scheduler_address)}
    assert rows[str(lib / "primitives" / "L.json")] == "missing"
    assert sum(s == "valid" for s in rows.values()) == len(rows) - 1


def test_gate_bad_input(tmp_path, capsys):
    assert main(["gate", str(tmp_path / "nope")]) == 2
    assert main(["gate", str(tmp_path), "--jobs", "0"]) == 2
    assert main(["gate", str(tmp_path)]) == 1  # an empty library certifies nothing
