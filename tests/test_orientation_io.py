"""Orientation and pose demo files (dmp.orientation_io) and the shipped pose demos."""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from contraction.errors import InputError
from dmp.orientation_io import load_orientation_demo

ROOT = Path(__file__).resolve().parents[1]
DEMOS = ROOT / "examples" / "demos"
POSE = DEMOS / "pose_tilt.csv"
RHYTHM = DEMOS / "wrist_rhythm.csv"
SCRIPT = ROOT / "scripts" / "make_pose_demos.py"
HEADER = "t,x,y,z,qw,qx,qy,qz"


def _load_quiet(path):
    """load_orientation_demo that fails the test on any warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return load_orientation_demo(path)


def _rotations(q):
    return Rotation.from_quat(q[:, [1, 2, 3, 0]])  # scipy is scalar last


def _write(path, t, q, p=None, header=HEADER):
    cols = [t[:, None]] + ([p] if p is not None else []) + [q]
    np.savetxt(path, np.hstack(cols), delimiter=",", header=header, comments="", fmt="%.17g")
    return path


@pytest.fixture(scope="module")
def pose():
    return _load_quiet(POSE)


@pytest.fixture(scope="module")
def raw_pose():
    """pose_tilt.csv as written, columns t, x, y, z, qw, qx, qy, qz, shape (P, 8)."""
    return np.loadtxt(POSE, delimiter=",", skiprows=1)


# --- the shipped demos -----------------------------------------------------------------------
def test_script_writes_the_shipped_files(tmp_path):
    spec = importlib.util.spec_from_file_location("make_pose_demos", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(tmp_path)
    for name in ("pose_tilt.csv", "wrist_rhythm.csv", "wrist_period.csv", "pose_polish.csv"):
        assert (tmp_path / name).read_bytes() == (DEMOS / name).read_bytes(), name


def test_pose_tilt_is_a_tilting_reach_ending_at_rest(pose, raw_pose):
    t, q, p = pose
    assert 300 <= t.shape[0] <= 600 and p.shape == (t.shape[0], 3)
    assert t[-1] == pytest.approx(3.0)
    assert np.linalg.norm(p[-1] - p[0]) == pytest.approx(0.5, abs=0.02)
    rel = _rotations(q[:1]).inv() * _rotations(q)
    assert np.degrees(rel[-1].magnitude()) == pytest.approx(40.0, abs=0.5)
    # the tilt axis turns on the way: early and final axes are far apart
    axes = rel.as_rotvec()
    early = axes[t.shape[0] // 5] / np.linalg.norm(axes[t.shape[0] // 5])
    final = axes[-1] / np.linalg.norm(axes[-1])
    assert np.degrees(np.arccos(np.clip(early @ final, -1, 1))) > 45
    # at rest at the end (and the start): the last steps move far less than the fastest
    dp = np.linalg.norm(np.diff(p, axis=0), axis=1)
    dq = (_rotations(q[:-1]).inv() * _rotations(q[1:])).magnitude()
    for d in (dp, dq):
        assert d[-1] < 1e-3 * d.max() and d[0] < 1e-3 * d.max()
    # the file holds deliberate sign flips, which the loader removed
    raw_dots = np.einsum("ij,ij->i", raw_pose[1:, 4:], raw_pose[:-1, 4:])
    assert (raw_dots < 0).sum() >= 1
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0.99)


def test_wrist_rhythm_is_three_closed_periods():
    t, q, p = _load_quiet(RHYTHM)
    assert p is None
    assert t[0] == 0 and t[-1] == pytest.approx(6.0)
    np.testing.assert_array_equal(q[-1], q[0])
    rot = _rotations(q)
    # the mean orientation is the sample at t = 0 (the oscillation's zero crossing)
    angle = np.degrees((rot[0].inv() * rot).magnitude())
    assert angle.max() == pytest.approx(25.0, abs=1.5)
    # period 2 s: q(t + 2) = q(t), up to the CSV's 12 digits
    step = int(round(2.0 / (t[1] - t[0])))
    assert np.abs(np.abs(np.einsum("ij,ij->i", q[step:], q[:-step])) - 1).max() < 1e-10
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0.99)


# --- unwrapping, normalisation, formats ------------------------------------------------------
def test_random_sign_flips_are_unwrapped(tmp_path, pose, raw_pose):
    t, q, p = pose
    rng = np.random.default_rng(16)
    for trial in range(5):
        # the file's own rows, signs flipped at random: normalising is sign-symmetric, so the
        # unwrapped result must equal the shipped file's exactly, up to one global sign
        signs = rng.choice([-1.0, 1.0], size=t.shape[0])
        path = _write(tmp_path / f"flip{trial}.csv", t, raw_pose[:, 4:] * signs[:, None], p)
        tt, qq, pp = _load_quiet(path)
        assert np.all(np.einsum("ij,ij->i", qq[1:], qq[:-1]) > 0)
        assert np.array_equal(qq, q) or np.array_equal(qq, -q)
        assert np.sign(qq[0, 0]) == np.sign(raw_pose[0, 4] * signs[0])  # the first keeps its
        np.testing.assert_array_equal(tt, t)
        np.testing.assert_array_equal(pp, p)


def test_any_column_order(tmp_path, raw_pose):
    names = HEADER.split(",")
    order = [5, 0, 7, 2, 4, 1, 6, 3]
    path = tmp_path / "shuffled.csv"
    np.savetxt(path, raw_pose[:, order], delimiter=",", header=",".join(names[i] for i in order),
               comments="", fmt="%.17g")
    for a, b in zip(_load_quiet(path), _load_quiet(POSE), strict=True):
        np.testing.assert_array_equal(a, b)


def test_non_unit_quaternions_are_normalised_with_a_warning(tmp_path, pose):
    t, q, p = pose
    scaled = q.copy()
    scaled[10] *= 1.001
    scaled[200] *= 0.99  # the farthest: named in the warning (line 202: header, 0-based)
    path = _write(tmp_path / "scaled.csv", t, scaled, p)
    with pytest.warns(UserWarning, match=r"line 202, columns qw..qz: normalised 2 of 451 .*"
                      r"norm 0\.99 \(off by 0\.01\)"):
        _, qq, _ = load_orientation_demo(path)
    np.testing.assert_allclose(qq, q, atol=1e-15)
    got = []
    load_orientation_demo(path, warn=got.append)
    assert len(got) == 1 and "scaled.csv" in got[0]
    # within 1e-6 of unit: normalised silently
    scaled = q.copy()
    scaled[200] *= 1 + 5e-7
    _, qq, _ = _load_quiet(_write(tmp_path / "close.csv", t, scaled, p))
    np.testing.assert_allclose(np.linalg.norm(qq, axis=1), 1.0, atol=1e-15)


def test_npz_and_csv_agree(tmp_path, raw_pose):
    t, p, q = raw_pose[:, 0], raw_pose[:, 1:4], raw_pose[:, 4:]
    np.savez(tmp_path / "pose.npz", t=t, q=q, p=p)
    for a, b in zip(_load_quiet(tmp_path / "pose.npz"), _load_quiet(POSE), strict=True):
        np.testing.assert_array_equal(a, b)
    np.savez(tmp_path / "orient.npz", t=t, q=q)
    tt, qq, pp = _load_quiet(tmp_path / "orient.npz")
    assert pp is None
    np.testing.assert_array_equal(qq, _load_quiet(POSE)[1])


# --- refusals --------------------------------------------------------------------------------
GOOD = ["0,1,0,0,0", "1,1,0,0,0", "2,0.8,0.6,0,0"]


def _csv(header="t,qw,qx,qy,qz", rows=GOOD):
    return "\n".join([header, *rows]) + "\n"


@pytest.mark.parametrize("content,match", [
    ("", "empty CSV"),
    ("\n \n,,\n", "empty CSV"),
    ("t,qw,qx,qy,qz\n", "t: expected at least 3 samples, got 0"),
    (_csv(rows=GOOD[:2]), "t: expected at least 3 samples, got 2"),
    (_csv("t,qw,qx,qy"), "header: .*missing qz"),
    (_csv("t,qw,qx,qy,qz,x,y"), "header: expected all of x, y, z .*missing z"),
    (_csv("t,qw,qx,qy,qz,roll"), "header, column 6: expected only the columns .*'roll'"),
    (_csv("t,qw,qx,qx,qz"), "header, column 4: expected each column once, 'qx' is also "
                            "column 3"),
    (_csv(rows=GOOD + ["3,1,0,0"]), "line 5: expected 5 cells as in the header, got 4"),
    (_csv(rows=GOOD + ["3,1,0,0,0,0"]), "line 5: expected 5 cells"),
    (_csv(rows=GOOD + ["3,one,0,0,0"]), "line 5, column 'qw': expected a number, got 'one'"),
    (_csv(rows=GOOD + ["3,1,,0,0"]), "line 5, column 'qx': expected a number, got ''"),
    (_csv(rows=GOOD + ["3,1,0,nan,0"]), "line 5, column 'qy': expected a finite number, "
                                        "got nan"),
    (_csv(rows=GOOD + ["3,1,0,0,1e309"]), "line 5, column 'qz': expected a finite number, "
                                          "got inf"),
    (_csv(rows=GOOD + ["inf,1,0,0,0"]), "line 5, column 't': expected a finite number"),
    (_csv(rows=GOOD + ["2,1,0,0,0"]), "line 5, column 't': expected strictly increasing "
                                      "time, got 2 after 2"),
    (_csv(rows=["5,1,0,0,0"] + GOOD), "line 3, column 't': expected strictly increasing"),
    (_csv(rows=GOOD + ["3,0.5,0,0,0"]), r"line 5, columns qw..qz: expected a unit quaternion "
                                        r"\(\|norm - 1\| <= 0.1\), got norm 0.5"),
    (_csv(rows=GOOD + ["3,1.2,0,0,0"]), "line 5, columns qw..qz: expected a unit quaternion"),
    (_csv(rows=GOOD + ["3,0,0,0,0"]), "line 5, columns qw..qz: .*got norm 0$"),
    (_csv(rows=GOOD + ["3,1e308,0,0,0"]), "line 5, columns qw..qz: .*got a component 1e"),
    (_csv(rows=GOOD + ["3,1e-200,1e-200,0,0"]), "line 5, columns qw..qz: .*got norm"),
    (_csv("t,x,y,z,qw,qx,qy,qz", ["0,0,0,nan,1,0,0,0"] * 3), "line 2, column 'z': expected "
                                                             "a finite number"),
])
def test_bad_csv(tmp_path, content, match):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(InputError, match=match) as err:
        load_orientation_demo(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


@pytest.mark.parametrize("content,match", [
    (b"\xff\xfe\x00t,qw\n\x80\x81", "cannot read CSV"),
    (bytes(range(256)) * 4, "cannot read CSV|expected only the columns"),
    (b"\x00\x01\x02,\x03\n\x04", "header, column 1: expected only the columns"),
])
def test_binary_junk_csv(tmp_path, content, match):
    path = tmp_path / "junk.csv"
    path.write_bytes(content)
    with pytest.raises(InputError, match=match):
        load_orientation_demo(path)


def test_bom_is_not_part_of_the_header(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + _csv().encode())
    assert load_orientation_demo(path)[0].tolist() == [0, 1, 2]


def test_bad_npz(tmp_path):
    t = np.arange(3.0)
    q = np.tile([1.0, 0, 0, 0], (3, 1))
    cases = [
        ({"t": t}, "q: array not found"),
        ({"q": q}, "t: array not found"),
        ({"t": t, "q": q, "w": t}, "w: expected only the arrays t, q and optionally p"),
        ({"t": t, "q": q[:, :3]}, r"q: expected shape \(3, 4\)"),
        ({"t": t, "q": q[:2]}, r"q: expected shape \(3, 4\)"),
        ({"t": t[:, None], "q": q}, r"t: expected shape \(P,\)"),
        ({"t": t, "q": q, "p": q}, r"p: expected shape \(3, 3\)"),
        ({"t": t.astype(str), "q": q}, "t: expected a numeric array"),
        ({"t": t, "q": q.astype(complex)}, "q: expected a numeric array"),
        ({"t": t, "q": q * 2}, r"q\[0\]: expected a unit quaternion"),
        ({"t": t, "q": np.where(np.eye(3, 4) > 0, np.nan, q)},
         r"q\[0, 0\]: expected a finite number"),
        ({"t": t[::-1], "q": q}, r"t\[1\]: expected strictly increasing"),
        ({"t": t, "q": q, "p": np.full((3, 3), np.inf)}, r"p\[0, 0\]: expected a finite"),
    ]
    for i, (arrays, match) in enumerate(cases):
        path = tmp_path / f"bad{i}.npz"
        np.savez(path, **arrays)
        with pytest.raises(InputError, match=match):
            load_orientation_demo(path)
    np.savez(tmp_path / "obj.npz", t=np.array([1, "a", None], dtype=object), q=q)
    (tmp_path / "junk.npz").write_bytes(b"PK\x03\x04 not really a zip")
    (tmp_path / "empty.npz").write_bytes(b"")
    for name in ("obj.npz", "junk.npz", "empty.npz"):
        with pytest.raises(InputError, match="not a valid NPZ"):
            load_orientation_demo(tmp_path / name)


def test_bad_paths(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_orientation_demo(tmp_path / "missing.csv")
    (tmp_path / "d.mat").write_bytes(b"")
    with pytest.raises(InputError, match="ending in .csv or .npz"):
        load_orientation_demo(tmp_path / "d.mat")
    (tmp_path / "dir.csv").mkdir()
    with pytest.raises(InputError, match="not found"):
        load_orientation_demo(tmp_path / "dir.csv")


# --- fuzz ------------------------------------------------------------------------------------
def _mutate(text: bytes, rng) -> bytes:
    lines = text.split(b"\n")
    kind = rng.integers(8)
    body = lambda: int(rng.integers(1, len(lines) - 1))  # noqa: E731 - a data line
    if kind == 0:  # random byte edits
        data = bytearray(text)
        for _ in range(rng.integers(1, 6)):
            data[rng.integers(len(data))] = rng.integers(256)
        return bytes(data)
    if kind in (1, 2):  # delete or duplicate a cell
        i = body()
        cells = lines[i].split(b",")
        j = int(rng.integers(len(cells)))
        cells[j:j + 1] = [] if kind == 1 else [cells[j], cells[j]]
        lines[i] = b",".join(cells)
    elif kind in (3, 4):  # NaN or a huge number in a cell
        i = body()
        cells = lines[i].split(b",")
        cells[rng.integers(len(cells))] = rng.choice([b"nan", b"-inf"]) if kind == 3 else \
            rng.choice([b"1e308", b"-1e308", b"1e309"])
        lines[i] = b",".join(cells)
    elif kind == 5:  # a quaternion row scaled, near or far from unit
        i = body()
        cells = lines[i].split(b",")
        f = float(rng.choice([1 + 1e-7, 1 + 1e-3, 0.95, 1.2, 0.0, -1.0, 1e-300]))
        try:
            cells[4:8] = [repr(float(c) * f).encode() for c in cells[4:8]]
        except ValueError:  # an earlier mutation broke this row already
            pass
        lines[i] = b",".join(cells)
    elif kind == 6:  # the header's names shuffled over unchanged data
        lines[0] = b",".join(rng.permutation(lines[0].split(b",")).tolist())
    else:  # truncated anywhere
        return text[:rng.integers(len(text))]
    return b"\n".join(lines)


def test_fuzz_mutated_pose_demo_loads_clean_or_raises_input_error(tmp_path):
    text = POSE.read_bytes()
    rng = np.random.default_rng(20250116)
    outcomes = {"loaded": 0, "refused": 0}
    for n in range(100):
        mutated = text
        for _ in range(rng.integers(1, 3)):  # one or two mutations
            mutated = _mutate(mutated, rng)
        path = tmp_path / f"m{n}.csv"
        path.write_bytes(mutated)
        try:
            t, q, p = load_orientation_demo(path, warn=lambda msg: None)
        except InputError as err:
            assert "\n" not in str(err) and str(err).startswith(str(path))
            outcomes["refused"] += 1
            continue
        outcomes["loaded"] += 1
        assert t.ndim == 1 and t.shape[0] >= 3 and q.shape == (t.shape[0], 4)
        assert np.all(np.isfinite(t)) and np.all(t[1:] > t[:-1])
        assert np.all(np.isfinite(q))
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
        assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) >= 0)
        assert p is None or (p.shape == (t.shape[0], 3) and np.all(np.isfinite(p)))
    # the mutations exercise both outcomes, not only one
    assert outcomes["loaded"] >= 5 and outcomes["refused"] >= 5, outcomes
