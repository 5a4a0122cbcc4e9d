"""The first hour's speed (issue #15): a newly learned primitive, from demo to rollout.

Measures, warm (imports done, compiler cache filled by a first primitive):
  1. dmp.learn of a new N = 50 primitive from a 1000-sample demo, then its first
     dmp.rollout (certify: transformation system, phase, coupling bound; build; run);
  2. `cdmp verify` of a one-primitive spec, as a process (wall time).
Target: (1) under 100 ms, (2) under 1 s.

    python scripts/bench_first_use.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    import dmp
    from dmp.io import load_demo

    t, y = load_demo(ROOT / "examples" / "demos" / "A.csv")
    tt = np.linspace(t[0], t[-1], 1000)
    yy = np.column_stack([np.interp(tt, t, y[:, j]) for j in range(y.shape[1])])
    dmp.rollout(dmp.learn(tt, yy, "discrete").modulate(), dt=1e-3, t_end=1.0)  # warm
    learn, first = [], []
    for k in range(args.repeat):
        demo = yy * (1 + 1e-3 * (k + 1))  # a new primitive each time: nothing memoised
        a = time.perf_counter()
        p = dmp.learn(tt, demo, "discrete")
        b = time.perf_counter()
        dmp.rollout(p.modulate(), dt=1e-3, t_end=1.0)
        c = time.perf_counter()
        learn.append(b - a)
        first.append(c - b)
    total = [a + b for a, b in zip(learn, first, strict=True)]
    print(f"learn (1000 samples, N = 50): median {1e3 * statistics.median(learn):.0f} ms")
    print(f"first rollout (certify + build + run 1 s): median "
          f"{1e3 * statistics.median(first):.0f} ms")
    print(f"learn + first rollout: median {1e3 * statistics.median(total):.0f} ms "
          "(target < 100 ms)")
    with tempfile.TemporaryDirectory() as d:
        spec = Path(d) / "a.yaml"
        spec.write_text(f"primitives:\n  A: {{kind: discrete, demo: "
                        f"{ROOT / 'examples' / 'demos' / 'A.csv'}}}\nplan: {{primitive: A}}\n")
        walls = []
        for _ in range(max(3, args.repeat // 2)):
            a = time.perf_counter()
            subprocess.run([sys.executable, "-m", "certificates", "verify", str(spec)],
                           check=True, capture_output=True)
            walls.append(time.perf_counter() - a)
    print(f"cdmp verify of a one-primitive spec, as a process: median "
          f"{statistics.median(walls):.2f} s (target < 1 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
