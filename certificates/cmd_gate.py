"""`cdmp gate DIR`: CI gate over a primitive library (exit 0 all certified, 1 otherwise)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from certificates.errors import InputError
from certificates.gate import run_gate

NAME = "gate"
HELP = ("check that every primitive file and spec under DIR has a valid, fresh certificate "
        "(X.cert.json beside X); exit 0 all certified, 1 otherwise")


def add_arguments(p):
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--jobs", type=int, default=1, help="check in N local processes")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the checks on a Dask distributed cluster (needs 'distributed')")
    p.add_argument("--json", action="store_true",
                   help="print the rows (item, kind, status, detail) as JSON on stdout")


def run(args) -> int:
    root = Path(args.dir)
    if not root.is_dir():
        raise InputError(args.dir, "", "expected a directory")
    if args.jobs < 1:
        raise InputError("command line", "--jobs", f"expected >= 1, got {args.jobs}")
    if args.scheduler:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise InputError("command line", "--scheduler", "needs the 'distributed' package "
                             "(pip install 'cdmp[dask]')") from None
    rows = run_gate(root, args.jobs, args.scheduler)
    bad = [r for r in rows if not r.ok]
    if getattr(args, "json", False):
        import json

        print(json.dumps({"dir": str(root), "certified": len(rows) - len(bad),
                          "total": len(rows), "ok": bool(rows) and not bad,
                          "rows": [vars(r) for r in rows]}, indent=2))
        return 0 if rows and not bad else 1
    if not rows:
        print(f"{root}: no primitive files or specs found")
        return 1
    _table(rows)
    print(f"{len(rows) - len(bad)}/{len(rows)} certified" +
          (f"; failing: {', '.join(r.item for r in bad)}" if bad else ""))
    return 1 if bad else 0


def _table(rows):
    if sys.stdout.isatty() and not os.environ.get("CI"):
        from rich.console import Console
        from rich.table import Table

        t = Table(title="cdmp gate")
        for col in ("item", "kind", "status", "detail"):
            t.add_column(col)
        for r in rows:
            style = "green" if r.ok else "red"
            t.add_row(r.item, r.kind, f"[{style}]{r.status}[/]", r.detail[:80])
        Console().print(t)
        return
    w = max(len(r.item) for r in rows)
    for r in rows:
        print(f"{r.item:<{w}}  {r.kind:<9}  {r.status:<8}  {r.detail[:100]}")
