"""What the commands write and print: the certificate format's name, plain JSON values,
file digests, and the progress bar (one home for `cmd_verify`, `dmp_verify`, `report`
and the checker)."""

from __future__ import annotations

import hashlib
import math
import os
import sys
from fractions import Fraction
from pathlib import Path

from certificates.errors import InputError

FORMAT, FORMAT_VERSION = "cdmp-certificate", 4


def jsonable(v):
    """Plain JSON values: Fractions as floats, non-finite floats as null, tuples as lists."""
    if isinstance(v, dict):
        return {str(k): jsonable(w) for k, w in v.items()}
    if isinstance(v, list | tuple):
        return [jsonable(w) for w in v]
    if isinstance(v, bool) or v is None or isinstance(v, str | int):
        return v
    if isinstance(v, Fraction | float):
        f = float(v)
        return f if math.isfinite(f) else None
    try:  # numpy scalars and the like
        return jsonable(v.item())
    except AttributeError:
        return str(v)


def file_sha256(path: str | Path) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as err:
        raise InputError(path, "", f"cannot read file ({err.__class__.__name__})") from None


def want_progress() -> bool:
    return sys.stderr.isatty() and os.environ.get("CI", "").lower() != "true"


class progress_bar:
    """Context manager yielding a progress callback (None when no bar is wanted).

    The callback accepts ``progress(fraction)``, ``progress(done, total)`` and an
    optional message (positional str or ``message=``). A failing display never
    interrupts a proof, so errors inside it are swallowed.
    """

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.bar = None

    def __enter__(self):
        if not self.enabled:
            return None
        from rich.progress import Progress

        self.bar = Progress(transient=True, console=stderr_console())
        self.bar.start()
        self.task = self.bar.add_task("verifying", total=1.0)
        return self.update

    def update(self, *args, **kwargs) -> None:
        try:
            nums = [float(a) for a in args if isinstance(a, int | float)
                    and not isinstance(a, bool)]
            texts = [a for a in args if isinstance(a, str)]
            msg = kwargs.get("message") or (texts[0] if texts else None)
            done = nums[0] / nums[1] if len(nums) >= 2 and nums[1] else (
                nums[0] if nums else None)
            fields = {}
            if done is not None:
                fields["completed"] = min(max(done, 0.0), 1.0)
            if msg:
                fields["description"] = str(msg)[:60]
            self.bar.update(self.task, **fields)
        except Exception:  # noqa: BLE001 (display only; see class docstring)
            pass

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.stop()
        return False


def stderr_console():
    from rich.console import Console

    return Console(stderr=True)
