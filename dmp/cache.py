"""A small on-disk cache of proven numbers, keyed by content hashes.

Proving a primitive's parts costs up to a second (interval bounds); a library of
primitives should pay it once per primitive, not once per process. Entries are
JSON files named by the sha256 of their key, written atomically. A cache entry is
only a shortcut for the search: the independent checker re-proves what it uses,
and never reads this cache. The search and `dmp.rollout` trust it as they trust
the installed code (the compiled rollout libraries live beside it): whoever can
write it can make `cdmp verify` write a certificate that `cdmp check` rejects
(docs/certificates.md, threat model).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
from pathlib import Path

from dmp.io import write_atomic

VERSION = 1


def _dir() -> Path:
    root = os.environ.get("CDMP_CACHE_DIR") or os.path.join(Path.home(), ".cache", "cdmp")
    return Path(root) / "proofs"


def _path(kind: str, key: str) -> Path:
    h = hashlib.sha256(f"{VERSION}|{kind}|{key}".encode()).hexdigest()
    return _dir() / f"{kind}-{h[:40]}.json"


def get(kind: str, key: str):
    """The cached value, or None (missing or unreadable entries are misses)."""
    try:
        d = json.loads(_path(kind, key).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d.get("value") if d.get("key") == key else None


@functools.lru_cache(maxsize=8)
def code_version(*modules: str) -> str:
    """Digest of the source of the modules that compute a cached value: an entry made by
    other code (an older cdmp) is a miss, never a stale answer."""
    h = hashlib.sha256()
    for name in modules:
        spec = importlib.util.find_spec(name)
        origin = getattr(spec, "origin", None)
        h.update(Path(origin).read_bytes() if origin else name.encode())
    return h.hexdigest()[:16]


def put(kind: str, key: str, value) -> None:
    try:
        write_atomic(_path(kind, key), json.dumps({"key": key, "value": value}))
    except OSError:
        pass  # a read-only or full cache only costs time
