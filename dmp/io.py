"""Demonstration, primitive and trajectory files.

Demos: CSV with a header row, first column ``t``, one column per dimension; NPZ
with arrays ``t`` (P,) and ``y`` (P, n); MATLAB ``.mat`` with the variable (or
``struct.field``) names given as options. Trajectories are written in the same
CSV layout (t, y1..yn, yd1..ydn, or the demo's column names: t, x, y, dx, dy) or as NPZ
(t, y, yd), atomically.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from contraction.errors import InputError
from dmp.primitive import Primitive, primitive_from_dict

DEMO_SUFFIXES = (".csv", ".npz", ".mat")


def load_demo(path, t_key: str = "t", y_key: str = "y") -> tuple[np.ndarray, np.ndarray]:
    """Read a demonstration file.

    Parameters
    ----------
    path : str or Path
    t_key, y_key : str
        NPZ array names or MATLAB variable names; for a MATLAB struct use
        ``"name.field"``.

    Returns
    -------
    t : ndarray, shape (P,)
    y : ndarray, shape (P, n)
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "", "demo file not found")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        t, y = _load_csv(path)
    elif suffix == ".npz":
        t, y = _load_npz(path, t_key, y_key)
    elif suffix == ".mat":
        t, y = _load_mat(path, t_key, y_key)
    else:
        raise InputError(path, "", f"expected a demo file ending in {', '.join(DEMO_SUFFIXES)}")
    if y.ndim == 1:
        y = y[:, None]
    if t.ndim != 1 or y.ndim != 2 or y.shape[0] != t.shape[0]:
        raise InputError(path, y_key, f"expected t of shape (P,) and y of shape (P, n), got "
                         f"{t.shape} and {y.shape}")
    return t, y


def demo_dims(path) -> tuple[str, ...]:
    """Names of a demo's dimensions: a CSV header's columns after ``t`` (``x, y, z``), or
    () for NPZ/MAT files and headers of the generic form ``y1, y2, ...``."""
    path = Path(path)
    if path.suffix.lower() != ".csv":
        return ()
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            header = next(csv.reader(fh), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        return ()
    names = tuple(h.strip() for h in header[1:])
    if not names or len(set(names)) != len(names) or any(not n or len(n) > 40 for n in names) \
            or names == tuple(f"y{i + 1}" for i in range(len(names))):
        return ()
    return names


def _load_csv(path):
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise InputError(path, "", f"cannot read CSV ({err.__class__.__name__})") from None
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise InputError(path, "", "empty CSV file")
    header = [h.strip() for h in rows[0]]
    if not header or header[0] != "t":
        raise InputError(path, "header", f"expected a header row whose first column is 't', "
                         f"got {header[:3]}")
    if len(header) < 2:
        raise InputError(path, "header", "expected at least one data column after 't'")
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(path, f"line {i}", f"expected {len(header)} columns, got {len(row)}")
        for j, cell in enumerate(row):
            try:
                data[i - 2, j] = float(cell)
            except ValueError:
                raise InputError(path, f"line {i}, column {header[j]!r}",
                                 f"expected a number, got {cell.strip()[:20]!r}") from None
    return data[:, 0], data[:, 1:]


def _load_npz(path, t_key, y_key):
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in (t_key, y_key) if k not in z.files]
            if missing:
                raise InputError(path, missing[0], f"array not found; file has {z.files}")
            return _numeric(path, t_key, z[t_key]).ravel(), _numeric(path, y_key, z[y_key])
    except InputError:
        raise
    except Exception as err:  # zipfile/pickle/format errors all mean "not a valid NPZ"
        raise InputError(path, "", f"not a valid NPZ file ({err.__class__.__name__})") from None


def _load_mat(path, t_key, y_key):
    from scipy.io import loadmat

    try:
        mat = loadmat(path, squeeze_me=True, struct_as_record=False)
    except Exception as err:  # scipy raises several unrelated types for corrupt files
        raise InputError(path, "", f"not a valid MATLAB file ({err.__class__.__name__})") from None

    def get(key):
        obj = mat
        for i, part in enumerate(key.split(".")):
            try:
                obj = obj[part] if i == 0 else getattr(obj, part)
            except (KeyError, AttributeError):
                names = [k for k in mat if not k.startswith("__")]
                raise InputError(path, key, f"variable not found; file has {names}") from None
        return _numeric(path, key, obj)

    return get(t_key).ravel(), get(y_key)


def _numeric(path, key, arr):
    arr = np.asarray(arr)
    if arr.dtype.kind not in "iuf":
        raise InputError(path, key, f"expected a numeric array, got dtype {arr.dtype}")
    return arr.astype(float)


# --- primitives -----------------------------------------------------------------------------
def save_primitive(prim: Primitive, path) -> None:
    write_atomic(path, json.dumps(prim.to_dict(), indent=1) + "\n")


def load_primitive(path) -> Primitive:
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "", "primitive file not found")
    try:
        d = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(path, "", f"not a valid JSON primitive file ({err.__class__.__name__})"
                         ) from None
    return primitive_from_dict(d, str(path))


# --- trajectories ---------------------------------------------------------------------------
def dim_names(traj) -> tuple[str, ...]:
    """The trajectory's dimension names (its primitives' demo columns), else y1..yn."""
    n = traj.y.shape[1]
    dims = tuple(getattr(traj, "dims", ()) or ())
    return dims if len(dims) == n else tuple(f"y{i + 1}" for i in range(n))


def save_trajectory(traj, path) -> None:
    """Write a Trajectory as CSV (t, then the position columns named as the demo's, else
    y1..yn, then their velocities d<name> or yd1..ydn) or NPZ (t, y, yd), atomically."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npz":
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, t=traj.t, y=traj.y, yd=traj.yd)
    elif suffix == ".csv":
        n = traj.y.shape[1]
        dims = dim_names(traj)
        speeds = [f"d{d}" for d in dims] if getattr(traj, "dims", ()) else \
            [f"yd{i + 1}" for i in range(n)]
        names = ["t"] + list(dims) + speeds
        header = ",".join(names)
        data = np.column_stack([traj.t, traj.y, traj.yd])
        with atomic_path(path) as tmp:
            np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.17g")
    else:
        raise InputError(path, "", "expected an output file ending in .csv or .npz")


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; it replaces `path` only on success."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file private (0600); give it the mode a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_atomic(path, text: str) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
