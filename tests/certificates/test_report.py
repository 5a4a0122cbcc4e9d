"""`cdmp report` and `cdmp verify --report`: self-contained HTML, Markdown twin, bad input."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import pytest

from certificates import cli

ROOT = Path(__file__).resolve().parents[2]
REACH = ROOT / "examples" / "reach_A.yaml"
LINEAR = ROOT / "examples" / "systems" / "linear_stable.yaml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    """Certificates made by the real `cdmp verify -o` (once for the module)."""
    d = tmp_path_factory.mktemp("certs")
    out = {}
    for name, spec in (("dmp", REACH), ("general", LINEAR)):
        cert = d / f"{name}.json"
        assert cli.main(["verify", str(spec), "-o", str(cert)]) == 0
        out[name] = cert
    return out


def external_refs(text: str) -> list[str]:
    """src/href values that would need a network (or any other file)."""
    refs = re.findall(r"""(?:src|href)\s*=\s*["']([^"']*)["']""", text, flags=re.I)
    return [r for r in refs if not r.startswith("data:") and not r.startswith("#")]


def check_markdown_twin(md: Path, files: Path) -> str:
    text = md.read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert links, "the Markdown twin links its figures"
    for link in links:
        png = md.parent / link
        assert png.parent == files and png.read_bytes()[:8] == PNG_MAGIC
    return text


def test_dmp_report(certs, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "A.html"
    assert cli.main(["report", str(certs["dmp"]), "-o", str(out)]) == 0
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert len(lines) == 1 and str(out) in lines[0] and "A.md" in lines[0]  # one final line
    page = out.read_text()
    assert external_refs(page) == [] and "http://" not in page and "https://" not in page
    pngs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(pngs) >= 3  # movement, perturbed, distance
    doc = json.loads(certs["dmp"].read_text())
    cond = doc["cond"]
    for label in ("certified", "contraction", "rate", "cond(M)", "sqrt(cond M)",
                  "Composition tree", "transformation system", "0:A",
                  "primitive:hierarchical_combination", "exact:linear-scalar",
                  "Checks", "Timings", f"{doc['rate']['exact']}", f"{cond:.6g}",
                  f"{math.sqrt(cond):.6g}", "0:A.s in [0, 1]", "certified envelope",
                  "times above the largest measured ratio",
                  "push (position and velocity bumped)", "whatever its size and direction",
                  "phase (a delay, or an oscillator&#x27;s phase jump)",
                  "delaying the discrete phases by 0.1 s moves the position by at most"):
        assert label in page, label
    # the transformation metric: searched (LMI), or an earlier search's metric re-decided
    # for this tau; which one depends on what ran before in the process
    assert "constant-lmi" in page or "exact:scaled-metric" in page
    assert "rolled-out movement" in page and "perturbed initial conditions" in page
    md = check_markdown_twin(tmp_path / "A.md", tmp_path / "A_files")
    assert "**status**: certified" in md and "0:A" in md and f"{math.sqrt(cond):.6g}" in md
    assert {p.name for p in (tmp_path / "A_files").iterdir()} >= {"movement.png",
                                                                  "perturbed.png",
                                                                  "distance.png"}


def test_general_report_and_spec_found_beside_the_certificate(certs, tmp_path, capsys,
                                                              monkeypatch):
    # certificate and spec in one folder, the spec named relative to it, run from elsewhere
    shutil.copy(LINEAR, tmp_path / "linear_stable.yaml")
    doc = json.loads(certs["general"].read_text())
    doc["spec"] = "linear_stable.yaml"
    cert = tmp_path / "cert.json"
    cert.write_text(json.dumps(doc))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    capsys.readouterr()
    assert cli.main(["report", str(cert), "-o", str(tmp_path / "r.html")]) == 0
    page = (tmp_path / "r.html").read_text()
    assert external_refs(page) == [] and page.count("data:image/png;base64,") >= 3
    for label in ("certified", "constant-lmi", "-x + 0.5*y", "x in [-1, 1]", "phase portrait",
                  "certified envelope", f"{doc['rate']['exact']}", "sqrt(cond M)"):
        assert label in page, label
    assert "not found" not in page and "has changed" not in page
    check_markdown_twin(tmp_path / "r.md", tmp_path / "r_files")


def test_missing_or_changed_spec_is_said_not_fatal(certs, tmp_path, capsys):
    doc = json.loads(certs["general"].read_text())
    doc["spec"] = str(tmp_path / "gone.yaml")
    cert = tmp_path / "cert.json"
    cert.write_text(json.dumps(doc))
    assert cli.main(["report", str(cert), "-o", str(tmp_path / "r.html")]) == 0
    page = (tmp_path / "r.html").read_text()
    assert "was not found" in page and "data:image/png" not in page and "certified" in page
    # a spec edited after verification: the report says the plots are not covered
    doc["spec"], doc["spec_sha256"] = str(LINEAR), "0" * 64
    cert.write_text(json.dumps(doc))
    assert cli.main(["report", str(cert), "-o", str(tmp_path / "s.html")]) == 0
    assert "has changed since this certificate was made" in (tmp_path / "s.html").read_text()
    capsys.readouterr()


@pytest.mark.parametrize("spec, expect", [(LINEAR, "`-x + 0.5*y`"),
                                          (REACH, "primitive:hierarchical_combination")])
def test_verify_report_dir_writes_html_and_markdown(tmp_path, capsys, spec, expect):
    rep = tmp_path / "rep"
    assert cli.main(["verify", str(spec), "--report", str(rep), "--json"]) == 0
    captured = capsys.readouterr()
    json.loads(captured.out)  # --json stays machine-readable: the files line went to stderr
    assert "report.html" in captured.err
    page = (rep / "report.html").read_text()
    assert external_refs(page) == [] and "data:image/png;base64," in page
    md = check_markdown_twin(rep / "report.md", rep / "report_files")
    assert "**status**: certified" in md and expect in md


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p

HEAD = '{"format": "cdmp-certificate", "version": 4, "kind": "dmp", '

BAD = {
    "missing file": (None, "file not found"),
    "malformed JSON": ('{"format": "cdmp-certificate", ', "malformed at line 1"),
    "not an object": ("[1, 2, 3]", "expected a cdmp certificate"),
    "not a certificate": ('{"status": "certified"}', "expected a cdmp certificate"),
    "wrong version": ('{"format": "cdmp-certificate", "version": 7, "status": "certified", '
                      '"property": "contraction", "rate": 1}', "version"),
    "bad status": (HEAD + '"status": "proven", '
                   '"property": "contraction", "rate": 1}', "status"),
    "bad child": (HEAD + '"status": "certified", '
                  '"property": "contraction", "rate": 1, "children": [{"status": "x"}]}',
                  "children[0].status"),
    "bad method": (HEAD + '"status": "certified", '
                   '"property": "contraction", "rate": 1, "method": {}}', "method"),
    "bad timings": (HEAD + '"status": "certified", '
                    '"property": "contraction", "rate": 1, "timings": {"lmi": []}}', "timings"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_certificates_exit_2_one_line_nothing_written(tmp_path, capsys, case):
    text, contains = BAD[case]
    cert = tmp_path / "cert.json" if text is None else _write(tmp_path, "cert.json", text)
    out = tmp_path / "out" / "r.html"
    code = cli.main(["report", str(cert), "-o", str(out)])
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"cdmp: error: {cert}"), captured.err
    assert contains in lines[0] and "Traceback" not in captured.err
    assert captured.out == "" and not (tmp_path / "out").exists()


def test_bad_output_name_exit_2(certs, tmp_path, capsys):
    assert cli.main(["report", str(certs["general"]), "-o", str(tmp_path / "r.md")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "-o" in err[0] and ".html" in err[0]
    assert list(tmp_path.iterdir()) == []
