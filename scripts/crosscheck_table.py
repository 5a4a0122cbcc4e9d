"""Print the cross-check table of docs/certify.md: each combination proven by composition
and again as one system by the general verifier (`dmp.crosscheck.monolithic_crosscheck`).

    python scripts/crosscheck_table.py            # the table's rows, as Markdown
    python scripts/crosscheck_table.py --quick    # the single primitives only

The combinations are those of tests/compose/test_crosscheck.py: N = 10 basis functions for
one phase, N = 5 and budget 8000 for two phases (the monolithic cost grows with both).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import dmp  # noqa: E402
from dmp.crosscheck import monolithic_crosscheck  # noqa: E402
from dmp.io import load_demo  # noqa: E402

KINDS = {"A": "discrete", "B": "discrete", "circle": "rhythmic", "heart": "rhythmic"}


def learned(n_basis: int) -> dict:
    out = {}
    for name, kind in KINDS.items():
        t, y = load_demo(ROOT / "examples" / "demos" / f"{name}.csv")
        out[name] = dmp.learn(t, y, kind, name=name, n_basis=n_basis)
    return out


def rows(quick: bool):
    p10 = learned(10)
    yield "A (N = 10)", p10["A"].modulate(), 4000
    yield "circle (N = 10)", p10["circle"].modulate(), 4000
    if quick:
        return
    yield ("circle + heart (N = 10)",
           dmp.parallel([p10["circle"].modulate(), p10["heart"].modulate(scale=0.5)],
                        [0.7, 0.3]), 4000)
    p5 = learned(5)
    a, b = p5["A"].modulate(), p5["B"].modulate()
    yield "A + B (N = 5)", dmp.parallel([a, b], [0.5, 0.5]), 8000
    yield ("A + circle (N = 5)",
           dmp.parallel([a, p5["circle"].modulate(scale=0.5)], [0.5, 0.5]), 8000)
    yield ("A then B (N = 5)",
           dmp.sequence([a, b], [0.0, 1.0], [(0.0, 0.0, 1.0, 1.3),
                                             (1.0, 1.3, math.inf, math.inf)]), 8000)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="single primitives only")
    args = ap.parse_args(argv)
    print("| combination (basis size) | composed | composed metric, re-proven | monolithic "
          "search | spectral bound | agrees | tight | time |")
    print("|---|---|---|---|---|---|---|---|")
    for label, node, budget in rows(args.quick):
        t0 = time.perf_counter()
        r = monolithic_crosscheck(node, budget=budget)
        dt = time.perf_counter() - t0

        def f(v):
            return "-" if v is None else f"{float(v):.3f}"

        mono = r.monolithic.rate if r.monolithic is not None and r.monolithic.certified \
            else None
        print(f"| {label} | {f(r.composed.rate)} | {f(r.composed_metric_rate)} | {f(mono)} "
              f"| {f(r.spectral_bound)} | {'yes' if r.agrees else 'no: ' + r.reason} "
              f"| {'yes' if r.tight else 'no'} | {dt:.1f} s |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
