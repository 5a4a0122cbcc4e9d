"""The CI gate: every primitive file and spec in a library needs a valid, fresh certificate.

Convention: the certificate of ``X.yaml`` (a spec) or ``X.json`` (a primitive file) is
``X.cert.json`` beside it, as written by ``cdmp verify X.yaml -o X.cert.json``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

MISSING, VALID = "missing", "valid"


@dataclass
class Row:
    item: str
    kind: str
    status: str
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.status == VALID


def certificate_path(item: Path) -> Path:
    return item.with_name(item.name[: -len(item.suffix)] + ".cert.json")


def discover(root: Path) -> list[tuple[Path, str]]:
    """Specs (*.yaml, *.yml) and primitive files (JSON with format cdmp-primitive or
    cdmp-orientation-primitive)."""
    items = []
    for p in sorted(root.rglob("*")):
        if not p.is_file() or any(part.startswith(".") for part in p.relative_to(root).parts):
            continue
        if p.suffix.lower() in (".yaml", ".yml"):
            items.append((p, "spec"))
        elif p.suffix.lower() == ".json" and not p.name.endswith(".cert.json"):
            try:
                fmt = json.loads(p.read_text(encoding="utf-8")).get("format")
            except (OSError, ValueError, AttributeError):
                fmt = None
            if fmt in ("cdmp-primitive", "cdmp-orientation-primitive"):
                items.append((p, "primitive"))
    return items


def check_item(item: str, kind: str) -> Row:
    """One row of the gate (a plain function of strings, so it runs in any worker)."""
    from certificates.check import check_file
    from contraction.errors import InputError

    path = Path(item)
    cert = certificate_path(path)
    if not cert.is_file():
        return Row(item, kind, MISSING, f"no {cert.name}")
    try:
        v = check_file(cert, path)
    except InputError as err:  # the certificate file itself is unreadable
        return Row(item, kind, "invalid", str(err))
    except Exception as err:  # noqa: BLE001 - one broken item must not hide the others
        return Row(item, kind, "error", f"the check failed ({type(err).__name__}: "
                   f"{' '.join(str(err).split())[:200]})")
    return Row(item, kind, v.status, "; ".join(v.reasons))


def run_gate(root: Path, jobs: int = 1, scheduler: str | None = None,
             progress=None) -> list[Row]:
    items = [(str(p), k) for p, k in discover(root)]
    if scheduler:
        from dask.distributed import Client

        with Client(scheduler) as client:
            futures = client.map(check_item, *zip(*items, strict=True), pure=False) if items \
                else []
            return [f.result() for f in futures]
    if jobs > 1 and len(items) > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            return list(pool.map(check_item, *zip(*items, strict=True)))
    rows = []
    for i, (item, kind) in enumerate(items):
        rows.append(check_item(item, kind))
        if progress:
            progress(i + 1, len(items), item)
    return rows
