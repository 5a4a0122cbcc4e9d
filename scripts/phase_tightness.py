"""How tight the certified phase envelope is on every shipped example (issue #17).

For each spec and each leaf: the proven gain of ``||dy(t)|| <= gain e^{-rate (t - t0)}
|dtheta|`` (`dmp.phase_envelope`) against the largest measured ratio ``max_t ||dy(t)||
e^{rate (t - t0)} / |dtheta|`` over sampled perturbations of that leaf's phase: a
discrete phase s moved by ds (either sign, kept in [0, 1]), an oscillator's angle
turned by dphi, at a random time t0, on real RK4 rollouts of the certified plan restarted
from the perturbed state. Also the forcing slope bound against the sampled supremum.

    python scripts/phase_tightness.py [--samples 200] [--out docs/phase_tightness.md]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certificates.spec import load_dmp_spec  # noqa: E402
from dmp.certify import certify, leaf_coupling  # noqa: E402
from dmp.compose import build  # noqa: E402
from dmp.integrate import cached_rollout_function  # noqa: E402
from dmp.options import Options  # noqa: E402
from dmp.phase_envelope import forcing_slope, phase_envelope  # noqa: E402

SPECS = sorted((ROOT / "examples").glob("*.yaml")) + \
    sorted((ROOT / "examples" / "library" / "plans").glob("*.yaml"))


def sampled_slope(prim, points: int = 200001) -> float:
    """max ||dF/dtheta|| on a fine grid of the phase (float; evidence, not a bound)."""
    from dmp import basis

    w = np.asarray(prim.weights, float)
    if prim.kind == "discrete":
        c, h = basis.gaussian_centres(w.shape[0], prim.alpha_s)
        th = np.linspace(0.0, 1.0, points)
        a, da = -h * (th[:, None] - c) ** 2, -2 * h * (th[:, None] - c)
        mu, dmu = th[:, None, None], 1.0
    else:
        c, h = basis.von_mises_centres(w.shape[0])
        th = np.linspace(0.0, 2 * np.pi, points)
        a, da = h * (np.cos(th[:, None] - c) - 1), -h * np.sin(th[:, None] - c)
        mu, dmu = 1.0, 0.0
    e = np.exp(a - a.max(axis=1, keepdims=True))
    q = e / e.sum(axis=1, keepdims=True)
    centred = da - (q * da).sum(axis=1, keepdims=True)
    dF = (q[:, :, None] * (dmu + mu * centred[:, :, None]) * w[None]).sum(axis=1)
    return float(np.linalg.norm(dF, axis=1).max())


def measure(path: Path, samples: int, dt: float = 1e-3, seed: int = 0) -> dict:
    spec = load_dmp_spec(path)
    if not certify(spec.plan).certified:
        return {"spec": path.name, "certified": False}
    env = phase_envelope(spec.plan)
    dsys = build(spec.plan)
    n = dsys.n_dims
    rng = np.random.default_rng(seed)
    rows = []
    for bound, (label, leaf, sl, _start) in zip(env.leaves, dsys.leaves, strict=True):
        rate = float(bound.rate)
        # long enough for the phase to run out (discrete) or for two periods (oscillator)
        horizon = 5.0 / rate if rate > 0 else 4 * np.pi / bound.clock
        after = int(round(horizon / dt))
        total = after + int(round(horizon / dt))
        fn, _ = cached_rollout_function(dsys.system, dt, total, compiled=True)
        X = np.asarray(fn(dsys.x0, (np.arange(total) * dt).reshape(1, -1))).T
        step, _ = cached_rollout_function(dsys.system, dt, after, compiled=True)
        s = np.arange(after) * dt + dt
        worst = 0.0
        for _ in range(samples):
            k = int(rng.integers(1, total - after))
            x = X[k - 1].copy()
            if leaf.primitive.kind == "discrete":
                s0 = x[sl][0]
                d = rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-3, np.log10(0.3))
                d = float(np.clip(s0 + d, 0.0, 1.0) - s0)
                if d == 0.0:
                    continue
                x[sl.start] += d
            else:
                d = rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-3, 0)
                c, si = np.cos(d), np.sin(d)
                x1, x2 = x[sl]
                x[sl.start], x[sl.start + 1] = c * x1 - si * x2, si * x1 + c * x2
            Xp = np.asarray(step(x, ((k + np.arange(after)) * dt).reshape(1, -1))).T
            dev = np.linalg.norm(Xp[:, :n] - X[k:k + after, :n], axis=1)
            worst = max(worst, float((dev * np.exp(rate * s)).max() / abs(d)))
        sup = sampled_slope(leaf.primitive)
        crude = leaf_coupling(leaf, Options()) if leaf.primitive.kind == "discrete" else None
        mod = abs(leaf.scale) * np.linalg.norm(leaf.rotation, 2)
        rows.append({"label": label, "kind": bound.kind, "rate": rate,
                     "gain": float(bound.gain), "measured": worst,
                     "factor": float(bound.gain) / worst if worst > 0 else float("inf"),
                     "tight_over_sampled": float(forcing_slope(leaf.primitive)) / sup,
                     "crude_over_sampled": None if crude is None else float(crude) / (sup * mod)})
    return {"spec": path.name, "certified": True, "leaves": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    rows = ["| spec | leaf | rate (1/s) | certified gain | largest measured ratio | gain / "
            "measured | slope bound / sampled (tight, certificate's) |",
            "|---|---|---|---|---|---|---|"]
    bad = 0
    for path in SPECS:
        m = measure(path, args.samples)
        if not m["certified"]:
            rows.append(f"| {m['spec']} | not certified | | | | | |")
            continue
        for r in m["leaves"]:
            bad += r["factor"] < 1 - 1e-9
            crude = "-" if r["crude_over_sampled"] is None else f"{r['crude_over_sampled']:.2f}"
            rows.append(f"| {m['spec']} | {r['label']} ({r['kind']}) | {r['rate']:.4g} | "
                        f"{r['gain']:.6g} | {r['measured']:.6g} | {r['factor']:.3f} | "
                        f"{r['tight_over_sampled']:.4f}, {crude} |")
            print(rows[-1], flush=True)
    if args.out:
        args.out.write_text("\n".join(rows) + "\n")
    if bad:
        print(f"{bad} leaf/leaves with a sample beyond the certified bound", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
