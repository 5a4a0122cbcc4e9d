"""How tight the certified push envelope is on every shipped example (issue #17).

For each spec: the shared transformation system's tau, the headline (rate, gain) that
`cdmp verify` prints, and the largest measured ratio ``max_t ||dy(t)|| e^{rate t} /
(||dy|| + tau ||dyd||)`` over sampled pushes (random direction in (dy, dyd), random push
time), measured on real RK4 rollouts of the certified plan restarted from the pushed state.

    python scripts/push_tightness.py [--pushes 1000] [--out docs/push_tightness.md]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certificates.spec import load_dmp_spec  # noqa: E402
from dmp.certify import certify  # noqa: E402
from dmp.compose import build  # noqa: E402
from dmp.envelope import push_envelope  # noqa: E402
from dmp.integrate import cached_rollout_function  # noqa: E402

SPECS = sorted((ROOT / "examples").glob("*.yaml")) + \
    sorted((ROOT / "examples" / "library" / "plans").glob("*.yaml"))


def measure(path: Path, pushes: int, dt: float = 1e-3, seed: int = 0) -> dict:
    spec = load_dmp_spec(path)
    if not certify(spec.plan).certified:
        return {"spec": path.name, "certified": False}
    dsys = build(spec.plan)
    n, tau = dsys.n_dims, dsys.tau
    env = push_envelope(dsys.alpha_z, dsys.beta_z, tau)
    rate, gain = env.headline()
    # the bounds peak by t = 4 / l = 8 tau / alpha_z (0.08 tau at the defaults): 5 times that
    after = max(200, int(round(40 * tau / dsys.alpha_z / dt)))
    total = 2000 + after
    fn, _ = cached_rollout_function(dsys.system, dt, total, compiled=True)
    X = np.asarray(fn(dsys.x0, (np.arange(total) * dt).reshape(1, -1))).T
    step, _ = cached_rollout_function(dsys.system, dt, after, compiled=True)
    rng = np.random.default_rng(seed)
    s = (np.arange(after) + 1) * dt
    worst = 0.0
    for _ in range(pushes):
        k = int(rng.integers(1, total - after))
        v = rng.normal(size=2 * n)
        v *= rng.choice([0.0, 1.0], size=2, p=[0.25, 0.75]).repeat(n)  # some pure pushes
        if not v.any():
            v[0] = 1.0
        dy, dyd = v[:n], v[n:]
        x = X[k - 1].copy()
        x[:n] += dy
        x[n:2 * n] += tau * dyd
        # the nominal's own step times, to the bit: a delayed start switches at t >= t_start
        Xp = np.asarray(step(x, ((k + np.arange(after)) * dt).reshape(1, -1))).T
        dev = np.linalg.norm(Xp[:, :n] - X[k:k + after, :n], axis=1)
        ratio = (dev * np.exp(float(rate) * s)).max() / (np.linalg.norm(dy) +
                                                         tau * np.linalg.norm(dyd))
        worst = max(worst, ratio)
    return {"spec": path.name, "certified": True, "tau": tau, "rate": float(rate),
            "gain": float(gain), "measured": worst, "factor": float(gain) / worst,
            "recovery": {f"{float(f):g}": t for f, t in env.recovery.items()}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pushes", type=int, default=1000)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    rows = ["| spec | tau | rate (1/s) | certified gain | largest measured ratio | gain / "
            "measured | position push to 10 % / 1 % (s) |", "|---|---|---|---|---|---|---|"]
    bad = 0
    for path in SPECS:
        m = measure(path, args.pushes)
        if not m["certified"]:
            rows.append(f"| {m['spec']} | not certified | | | | | |")
            continue
        rec = m["recovery"]
        bad += m["factor"] < 1 - 1e-9  # the bound violated on a sample (round-off aside)
        rows.append(f"| {m['spec']} | {m['tau']:g} | {m['rate']:.4g} | {m['gain']:.6g} | "
                    f"{m['measured']:.6g} | {m['factor']:.6f} | {rec['0.1']:.3g} / "
                    f"{rec['0.01']:.3g} |")
        print(rows[-1], flush=True)
    if args.out:
        args.out.write_text("\n".join(rows) + "\n")
    if bad:
        print(f"{bad} spec(s) with a sample beyond the certified bound", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
