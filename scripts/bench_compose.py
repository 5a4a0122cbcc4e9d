"""How verification cost grows with the number of primitives: composition vs monolithic.

    CDMP_CACHE_DIR=$(mktemp -d) python scripts/bench_compose.py [--sizes 1 5 10 20 40]
        [--mono-max 10] [--plot docs/figures/compose_scaling.png]

For m primitives (letters A and B alternating, slightly rescaled so each is a distinct
primitive with its own hash) combined in parallel:
- cold: `dmp.certify` with an empty proof cache (every primitive's coupling bound is
  computed);
- warm: the same again in a fresh process-level state but with the on-disk proof cache
  filled (what a library pays after changing nothing), and `changed one`: warm with one
  primitive replaced (only that one is re-proven);
- monolithic: the general verifier (`contraction.verify`) on the whole composed system
  (the interval form of `dmp.crosscheck`), with a 60 s limit, for m <= --mono-max.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _prims(m, salt=0.0):
    import dmp
    from dmp.io import load_demo

    demos = [load_demo(ROOT / "examples/demos/A.csv"), load_demo(ROOT / "examples/demos/B.csv")]
    out = []
    for i in range(m):
        t, y = demos[i % 2]
        out.append(dmp.learn(t, y * (1 + 0.001 * i + salt), name=f"P{i}"))
    return out


def _node(prims):
    import dmp

    return dmp.parallel([p.modulate() for p in prims], [1.0 / len(prims)] * len(prims))


def _certify_time(prims, clear_memo=True):
    from dmp import certify as c

    if clear_memo:
        c._coupling.cache_clear()
        c.transformation_certificate.cache_clear()
    t0 = time.perf_counter()
    cert = c.certify(_node(prims))
    return time.perf_counter() - t0, cert


def _mono(m, q):
    from contraction import Box
    from contraction.verify import verify
    from dmp.compose import build

    # the interval form of dmp.crosscheck; (y, z) = 0 is enough (J does not depend on it)
    d = build(_node(_prims(m)), form="interval")
    n = d.system.n
    k = 2 * d.n_dims
    lo = [0.0] * n
    hi = [0.0] * k + [1.0] * (n - k)
    t0 = time.perf_counter()
    cert = verify(d.system, Box(tuple(lo), tuple(hi)), method="constant", budget=16000)
    q.put((time.perf_counter() - t0, cert.status, cert.reason))


def monolithic(m, limit=60.0):
    q = mp.get_context("spawn").Queue()
    p = mp.get_context("spawn").Process(target=_mono, args=(m, q))
    t0 = time.perf_counter()
    p.start()
    p.join(limit)
    if p.is_alive():
        p.terminate()
        return {"time": time.perf_counter() - t0, "status": f"no answer in {limit:g} s"}
    dt, status, reason = q.get()
    return {"time": dt, "status": status, "reason": (reason or "")[:120]}


def plot(rows, path):
    """Seconds against primitives, log scale: composition cold/warm/changed vs monolithic."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ms = [r["m"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ms, [r["cold"] for r in rows], "o-", label="composition, cold")
    ax.plot(ms, [r["warm"] for r in rows], "s-", label="composition, warm cache")
    ax.plot(ms, [r["changed_one"] for r in rows], "^-", label="one primitive changed")
    mono = [(r["m"], r["monolithic"]["time"]) for r in rows if "monolithic" in r]
    if mono:
        ax.plot(*zip(*mono, strict=True), "x--", color="k",
                label="monolithic (general verifier, 60 s limit)")
    ax.set_xlabel("primitives combined in parallel")
    ax.set_ylabel("seconds")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 5, 10, 20, 40])
    ap.add_argument("--mono-max", type=int, default=10)
    ap.add_argument("--plot", default=None)
    ap.add_argument("--json", default=None)
    ap.add_argument("--replot", default=None, help="only redraw --plot from a --json file")
    args = ap.parse_args(argv)
    if args.replot:
        plot(json.loads(Path(args.replot).read_text()), args.plot)
        return 0
    rows = []
    for m in args.sizes:
        prims = _prims(m)
        cold, cert = _certify_time(prims)
        warm, _ = _certify_time(prims)  # disk cache filled; memo cleared again
        changed = prims[:-1] + _prims(1, salt=0.01 + 1e-4 * m)
        one, _ = _certify_time(changed)
        row = {"m": m, "states": 4 + m, "cold": cold, "warm": warm, "changed_one": one,
               "status": cert.status, "rate": float(cert.rate) if cert.rate else None}
        if m <= args.mono_max:
            row["monolithic"] = monolithic(m)
        rows.append(row)
        print(json.dumps(row))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    if args.plot:
        plot(rows, args.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
