"""Orientation and pose files: demonstrations (unit quaternions on SO(3)), primitive files
(`save_orientation_primitive`) and rolled-out trajectories (`save_orientation_trajectory`).

CSV with a header row naming the columns, in any order: ``t``, ``qw, qx, qy, qz`` and,
for a pose, ``x, y, z``. NPZ with arrays ``t`` (P,), ``q`` (P, 4) and optionally
``p`` (P, 3). Quaternions are scalar first, ``[qw, qx, qy, qz]``, composed by the
Hamilton product.

The loader returns a sequence a learner can difference: the sign of each quaternion is
chosen to be continuous with its predecessor (q and -q are the same rotation), and
quaternions within 0.1 of unit norm are normalised (with a warning beyond 1e-6).
Everything else it refuses with an :class:`~contraction.errors.InputError` naming the
file, the field and what was expected.
"""

from __future__ import annotations

import csv
import warnings
from pathlib import Path

import numpy as np

from contraction.errors import InputError
from dmp.io import _numeric

ORIENTATION_SUFFIXES = (".csv", ".npz")
QUAT_COLUMNS = ("qw", "qx", "qy", "qz")
POS_COLUMNS = ("x", "y", "z")
MIN_SAMPLES = 3
#: Beyond this distance from unit norm a quaternion is normalised with a warning.
NORM_WARN = 1e-6
#: Beyond this distance from unit norm a quaternion is refused: it is not a rotation
#: that was merely rounded, it is a wrong column or a wrong unit.
NORM_REFUSE = 0.1
NORM_ZERO = 1e-12


def load_orientation_demo(path, *, warn=None):
    """Read an orientation (or pose) demonstration.

    Parameters
    ----------
    path : str or Path
        A ``.csv`` file (header row with ``t``, ``qw, qx, qy, qz`` and optionally
        ``x, y, z``, any order) or a ``.npz`` file (arrays ``t``, ``q`` and optionally
        ``p``).
    warn : callable, optional
        Called with one message when quaternions had to be normalised by more than
        1e-6; without it, :func:`warnings.warn` is used.

    Returns
    -------
    t : ndarray, shape (P,)
        Strictly increasing, finite sample times, P >= 3.
    q : ndarray, shape (P, 4)
        Unit quaternions ``[qw, qx, qy, qz]``, sign-unwrapped so that
        ``q[k] @ q[k-1] >= 0``; the first keeps the file's sign.
    p : ndarray, shape (P, 3), or None
        Positions ``x, y, z`` for a pose demo, None for an orientation-only one.

    Raises
    ------
    InputError
        For any file it cannot read as such a demo (never another exception type).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in ORIENTATION_SUFFIXES:
        raise InputError(path, "", "expected an orientation demo file ending in "
                         f"{' or '.join(ORIENTATION_SUFFIXES)}")
    if not path.is_file():
        raise InputError(path, "", "orientation demo file not found")
    if suffix == ".csv":
        t, q, p, where = _read_csv(path)
    else:
        t, q, p, where = _read_npz(path)
    return _validated(path, t, q, p, where, warn)


def _read_csv(path):
    """Columns of a CSV orientation demo.

    Returns t (P,), q (P, 4), p (P, 3) or None, and ``where(i, col)``: the field name of
    sample i's column col (``"q"``: its whole quaternion), by the file's line number so
    that a user can find it.
    """
    lines, rows = [], []
    try:
        # utf-8-sig: spreadsheet exports often start with a byte-order mark, which would
        # otherwise become part of the first column's name
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            for row in reader:
                if row and any(c.strip() for c in row):
                    rows.append(row)
                    lines.append(reader.line_num)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(path, "", f"cannot read CSV ({err.__class__.__name__})") from None
    if not rows:
        raise InputError(path, "", "empty CSV file")
    header = [h.strip() for h in rows[0]]
    allowed = ("t",) + QUAT_COLUMNS + POS_COLUMNS
    seen = {}
    for j, name in enumerate(header):
        if name not in allowed:
            raise InputError(path, f"header, column {j + 1}",
                             f"expected only the columns t, {', '.join(QUAT_COLUMNS)} and "
                             f"optionally {', '.join(POS_COLUMNS)} (any order), "
                             f"got {name[:20]!r}")
        if name in seen:
            raise InputError(path, f"header, column {j + 1}",
                             f"expected each column once, {name!r} is also column "
                             f"{seen[name] + 1}")
        seen[name] = j
    missing = [c for c in ("t",) + QUAT_COLUMNS if c not in seen]
    if missing:
        raise InputError(path, "header", f"expected the columns t, {', '.join(QUAT_COLUMNS)}; "
                         f"missing {', '.join(missing)}")
    has_pos = [c in seen for c in POS_COLUMNS]
    if any(has_pos) and not all(has_pos):
        absent = [c for c, h in zip(POS_COLUMNS, has_pos, strict=True) if not h]
        raise InputError(path, "header", f"expected all of {', '.join(POS_COLUMNS)} (a pose) "
                         f"or none (an orientation), missing {', '.join(absent)}")

    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise InputError(path, f"line {lines[i + 1]}",
                             f"expected {len(header)} cells as in the header, got {len(row)}")
        for j, cell in enumerate(row):
            try:
                data[i, j] = float(cell)
            except ValueError:
                raise InputError(path, f"line {lines[i + 1]}, column {header[j]!r}",
                                 f"expected a number, got {cell.strip()[:20]!r}") from None

    def where(i, col):
        if col == "q":
            return f"line {lines[i + 1]}, columns qw..qz"
        return f"line {lines[i + 1]}, column {col!r}"

    t = data[:, seen["t"]]
    q = data[:, [seen[c] for c in QUAT_COLUMNS]]
    p = data[:, [seen[c] for c in POS_COLUMNS]] if all(has_pos) else None
    return t, q, p, where


def _read_npz(path):
    """Arrays of an NPZ orientation demo; see :func:`_read_csv` for what is returned."""
    try:
        with np.load(path, allow_pickle=False) as z:
            names = list(z.files)
            for key in names:
                if key not in ("t", "q", "p"):
                    raise InputError(path, key, "expected only the arrays t, q and optionally "
                                     f"p; file has {names}")
            for key in ("t", "q"):
                if key not in names:
                    raise InputError(path, key, f"array not found; file has {names}")
            arrays = {k: _numeric(path, k, z[k]) for k in names}
    except InputError:
        raise
    except Exception as err:  # zipfile, format and pickle errors all mean "not a valid NPZ"
        raise InputError(path, "", f"not a valid NPZ file ({err.__class__.__name__})") from None
    t, q, p = arrays["t"], arrays["q"], arrays.get("p")
    if t.ndim != 1:
        raise InputError(path, "t", f"expected shape (P,), got {t.shape}")
    P = t.shape[0]
    if q.shape != (P, 4):
        raise InputError(path, "q", f"expected shape ({P}, 4) [qw, qx, qy, qz], got {q.shape}")
    if p is not None and p.shape != (P, 3):
        raise InputError(path, "p", f"expected shape ({P}, 3) [x, y, z], got {p.shape}")
    columns = {"t": "t", **{c: f"q[:, {j}]" for j, c in enumerate(QUAT_COLUMNS)},
               **{c: f"p[:, {j}]" for j, c in enumerate(POS_COLUMNS)}}

    def where(i, col):
        if col == "q":
            return f"q[{i}]"
        name = columns[col]
        return f"t[{i}]" if name == "t" else name.replace(":", str(i))

    return t, q, p, where


def _validated(path, t, q, p, where, warn):
    """Check, normalise and unwrap a demo's arrays (see :func:`load_orientation_demo`)."""
    P = t.shape[0]
    if P < MIN_SAMPLES:
        raise InputError(path, "t", f"expected at least {MIN_SAMPLES} samples, got {P}")
    blocks = [(t[:, None], ("t",)), (q, QUAT_COLUMNS)]
    if p is not None:
        blocks.append((p, POS_COLUMNS))
    for arr, cols in blocks:
        bad = ~np.isfinite(arr)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise InputError(path, where(i, cols[j]),
                             f"expected a finite number, got {arr[i, j]}")
    later = t[1:] <= t[:-1]
    if later.any():
        i = int(np.argmax(later)) + 1
        raise InputError(path, where(i, "t"), f"expected strictly increasing time, got "
                         f"{t[i]:.17g} after {t[i - 1]:.17g}")

    # A component beyond 1 + NORM_REFUSE bounds the norm from below, so huge rows are
    # refused without squaring them (1e308**2 overflows); the rest square safely.
    big = np.abs(q).max(axis=1) > 1.0 + NORM_REFUSE
    norm = np.sqrt(np.sum(np.where(big[:, None], 0.0, q) ** 2, axis=1))
    norm[big] = np.inf
    off = np.abs(norm - 1.0)
    refused = (off > NORM_REFUSE) | (norm < NORM_ZERO)
    if refused.any():
        i = int(np.argmax(refused))
        found = (f"a component {q[i, np.argmax(np.abs(q[i]))]:.6g}" if big[i]
                 else f"norm {norm[i]:.6g}")
        raise InputError(path, where(i, "q"), f"expected a unit quaternion "
                         f"(|norm - 1| <= {NORM_REFUSE:g}), got {found}")
    if (off > NORM_WARN).any():
        i = int(np.argmax(off))
        msg = (f"{path}: {where(i, 'q')}: normalised {int((off > NORM_WARN).sum())} of {P} "
               f"quaternions with |norm - 1| > {NORM_WARN:g}; the farthest has norm "
               f"{norm[i]:.9g} (off by {off[i]:.3g})")
        if warn is not None:
            warn(msg)
        else:
            warnings.warn(msg, UserWarning, stacklevel=3)
    # normalise every row, not only the warned ones, so callers get unit norm to rounding
    q = q / norm[:, None]

    # q_k -> s_k q_k with s_k = s_{k-1} sign(q_k . q_{k-1}) makes every consecutive dot
    # product non-negative; the dot products of the raw rows decide it, in one pass.
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    signs = np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])
    q = q * signs[:, None]
    return t.copy(), q, None if p is None else p.copy()


# --- primitive files and trajectories --------------------------------------------------------
def save_orientation_primitive(prim, path) -> None:
    """Write an `OrientationPrimitive` as JSON (format ``cdmp-orientation-primitive``)."""
    import json

    from dmp.io import write_atomic

    write_atomic(path, json.dumps(prim.to_dict(), indent=1) + "\n")


def load_orientation_primitive(path):
    """Read an orientation or pose primitive file; InputError (one line) for anything else."""
    import json

    from dmp.orientation import OrientationPrimitive

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "", "primitive file not found")
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
        raise InputError(path, "", f"not a valid JSON primitive file ({err.__class__.__name__})"
                         ) from None
    return OrientationPrimitive.from_dict(d, str(path))


def trajectory_columns(traj) -> tuple[list[str], np.ndarray]:
    """The CSV columns of an `OrientationTrajectory`: t, x, y, z (a pose), qw, qx, qy, qz,
    the world-frame angular velocity wx, wy, wz, and a pose's velocities dx, dy, dz."""
    names, cols = ["t"], [traj.t[:, None]]
    if traj.p is not None:
        names += list(POS_COLUMNS)
        cols.append(traj.p)
    names += list(QUAT_COLUMNS) + ["wx", "wy", "wz"]
    cols += [traj.q, traj.omega]
    if traj.p is not None:
        names += [f"d{c}" for c in POS_COLUMNS]
        cols.append(traj.pd)
    return names, np.hstack(cols)


def save_orientation_trajectory(traj, path) -> None:
    """Write an `OrientationTrajectory` atomically: CSV (`trajectory_columns`) or NPZ (t, q,
    omega, v, centre, and p, pd for a pose)."""
    from dmp.io import atomic_path

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        names, data = trajectory_columns(traj)
        with atomic_path(path) as tmp:
            np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="",
                       fmt="%.17g")
    elif suffix == ".npz":
        arrays = {"t": traj.t, "q": traj.q, "omega": traj.omega, "v": traj.v,
                  "centre": traj.centre}
        if traj.p is not None:
            arrays.update(p=traj.p, pd=traj.pd)
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
    else:
        raise InputError(path, "", "expected an output file ending in .csv or .npz")
