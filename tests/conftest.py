"""Shared fixtures: the shipped demos, learned once per test session."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DEMOS = ROOT / "examples" / "demos"
LETTERS = ("A", "B", "R", "L")
CURVES = ("circle", "heart", "eight")


@pytest.fixture(scope="session", autouse=True)
def _private_cache(tmp_path_factory):
    """Compiled rollouts go to a per-session cache, never the user's."""
    os.environ["CDMP_CACHE_DIR"] = str(tmp_path_factory.mktemp("cdmp-cache"))


@pytest.fixture(scope="session")
def demos():
    from dmp.io import load_demo

    return {name: load_demo(DEMOS / f"{name}.csv") for name in LETTERS + CURVES}


@pytest.fixture(scope="session")
def prims(demos):
    import dmp

    out = {}
    for name, (t, y) in demos.items():
        kind = "discrete" if name in LETTERS else "rhythmic"
        out[name] = dmp.learn(t, y, kind, name=name)
    return out


def demo_at(demos, name, times, period=None):
    """Demo positions interpolated at `times` (wrapped by `period`), shape (T, n)."""
    t, y = demos[name]
    tt = np.mod(times, period) if period else times
    return np.column_stack([np.interp(tt, t, y[:, j]) for j in range(y.shape[1])])


def extent(demos, name):
    return float(np.ptp(demos[name][1], axis=0).max())


def write_spec(tmp_path, text, name="spec.yaml"):
    """A spec file in tmp_path, with DEMOS standing for the shipped demos' folder."""
    p = tmp_path / name
    p.write_text(text.replace("DEMOS", str(DEMOS)))
    return p


def run_cli(capsys, *argv):
    """(exit code, stdout, stderr) of ``cdmp argv...``, run in-process."""
    from certificates.cli import main

    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# --- every certificate the suite writes is re-checked at the end (issue #18, item 8) ------
# `cdmp verify` and `cdmp check` must accept the same certificates: each certificate a
# test writes with `cdmp verify -o` is re-checked when the session ends, if neither it nor
# its spec was changed since (tests that tamper with them check their own verdicts). A
# certified file must be "valid", any other "not certified".
_WRITTEN: list[tuple[Path, bytes, Path, dict]] = []
_CHECKED: set = set()  # (path, bytes) of certificates a test ran the checker on


def _file_bytes(p: Path) -> bytes | None:
    try:
        return p.read_bytes()
    except OSError:
        return None


def _snapshot(folder: Path) -> dict:
    """(mtime, size) of every file below `folder`: what a spec may name (demos,
    primitive files) changes only if this does."""
    out = {}
    for f in folder.rglob("*"):
        try:
            if f.is_file() and not f.name.endswith(".cert.json"):
                st = f.stat()
                out[f] = (st.st_mtime_ns, st.st_size)
        except OSError:
            pass
    return out


def _real_verifier() -> bool:
    """False while a test stands a fake verifier in for `contraction.verify`."""
    import importlib

    import contraction

    real = importlib.import_module("contraction.verify").verify
    return contraction.__dict__.get("verify", real) is real


@pytest.fixture(scope="session", autouse=True)
def _record_written_certificates():
    import json

    from certificates import cmd_verify, dmp_verify

    def recording(writer):
        def write(path, text, *a, **kw):
            out = writer(path, text, *a, **kw)
            try:
                doc = json.loads(text)
            except ValueError:
                return out
            if isinstance(doc, dict) and doc.get("format") == "cdmp-certificate" and \
                    _real_verifier():
                spec = Path(str(doc.get("spec", "")))
                if not spec.is_absolute():
                    spec = Path.cwd() / spec
                _WRITTEN.append((Path(path).resolve(), text.encode(), spec,
                                 _snapshot(spec.parent)))
            return out
        return write

    from certificates import check

    def remembering(load):  # a certificate a test checked itself need not be re-checked
        def wrapped(path, *a, **kw):
            doc = load(path, *a, **kw)
            _CHECKED.add((Path(path).resolve(), _file_bytes(Path(path))))
            return doc
        return wrapped

    saved = {m: m.write_text_atomic for m in (cmd_verify, dmp_verify)}
    for m, w in saved.items():
        m.write_text_atomic = recording(w)
    saved_load = check.load_certificate
    check.load_certificate = remembering(saved_load)
    yield
    for m, w in saved.items():
        m.write_text_atomic = w
    check.load_certificate = saved_load


def pytest_configure(config):
    # under pytest-xdist the workers re-check their own certificates and leave the
    # result here for the controller, which reports it and sets the exit status
    if not hasattr(config, "workerinput") and "CDMP_RECHECK_DIR" not in os.environ:
        import tempfile

        os.environ["CDMP_RECHECK_DIR"] = tempfile.mkdtemp(prefix="cdmp-recheck-")


def pytest_sessionfinish(session, exitstatus):
    import json

    folder = Path(os.environ.get("CDMP_RECHECK_DIR", "."))
    worker = getattr(session.config, "workerinput", None)
    if worker is None:  # the controller (or a run without xdist): report everything
        checked, mismatches = _recheck()
        for f in sorted(folder.glob("recheck-*.json")):
            c, m = json.loads(f.read_text())
            checked, mismatches = checked + c, mismatches + m
        if not checked:
            return
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.ensure_newline()
            reporter.write_line(f"re-checked {checked} certificate(s) written by cdmp verify "
                                f"during the tests: {len(mismatches)} disagreement(s)")
            for line in mismatches:
                reporter.write_line("  " + line)
        if mismatches:
            session.exitstatus = 1
        return
    result = _recheck()
    (folder / f"recheck-{worker['workerid']}.json").write_text(json.dumps(result))


def _recheck() -> tuple[int, list[str]]:
    """(certificates re-checked, disagreements) of this process's records."""
    if not _WRITTEN or os.environ.get("CDMP_SKIP_RECHECK"):
        return 0, []
    import json

    from certificates.check import check_file

    mismatches, checked = [], 0
    for cert, text, spec, files in _WRITTEN:
        if (cert, text) in _CHECKED:
            continue  # the test itself ran the checker on exactly this file
        if _file_bytes(cert) != text or spec not in files or _snapshot(spec.parent) != files:
            continue  # edited since (a tampering or staleness test)
        want = "valid" if json.loads(text).get("status") == "certified" else "not certified"
        try:
            got = check_file(cert, spec).status
        except Exception as err:  # noqa: BLE001 - reported below
            got = f"error {type(err).__name__}: {err}"
        checked += 1
        if got != want:
            mismatches.append(f"{cert}: verify wrote {want!r}, check says {got!r}")
    return checked, mismatches
