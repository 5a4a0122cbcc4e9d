"""`cdmp learn DEMO --kind discrete|rhythmic -o PRIM.json`: imitation learning."""

from __future__ import annotations

import dmp
from certificates.errors import InputError
from dmp.io import demo_dims, load_demo, save_primitive

NAME = "learn"
HELP = "learn a primitive from a demonstration (CSV, NPZ or MAT)"


def add_arguments(p):
    p.add_argument("demo", help="demo file: CSV (header, first column t), NPZ (t, y) or MAT")
    p.add_argument("--kind", required=True, choices=["discrete", "rhythmic"])
    p.add_argument("--alpha-z", type=float, default=100.0)
    p.add_argument("--beta-z", type=float, default=25.0)
    p.add_argument("--alpha-s", type=float, default=1.0)
    p.add_argument("--n-basis", type=int, default=50)
    p.add_argument("--gamma", type=float, default=1.0, help="rhythmic limit-cycle radius")
    p.add_argument("--period", type=float, default=None,
                   help="rhythmic: period of an open demo (default: the demo must be closed)")
    p.add_argument("--t-key", default="t", help="NPZ/MAT name of the time array")
    p.add_argument("--y-key", default="y", help="NPZ/MAT name of the positions (struct.field ok)")
    p.add_argument("--name", default="", help="primitive name (default: the demo file's stem)")
    p.add_argument("-o", "--output", required=True, help="primitive file to write (.json)")
    p.add_argument("--json", action="store_true", help="print a summary as JSON on stdout")


def run(args) -> int:
    if not args.output.endswith(".json"):
        raise InputError("command line", "-o", f"expected a .json file, got {args.output!r}")
    t, y = load_demo(args.demo, args.t_key, args.y_key)
    from pathlib import Path

    prim = dmp.learn(t, y, args.kind, args.alpha_z, args.beta_z, args.alpha_s, args.n_basis,
                     period=args.period, gamma=args.gamma,
                     name=args.name or Path(args.demo).stem, source=args.demo,
                     dims=demo_dims(args.demo) or None)
    save_primitive(prim, args.output)
    from dmp.run import reproduction_error

    worst, rms = reproduction_error(prim, t, y)
    if args.json:
        import json

        print(json.dumps({"primitive": args.output, "name": prim.name, "kind": prim.kind,
                          "dims": prim.n_dims, "n_basis": prim.n_basis, "tau": prim.tau,
                          "fit_error": {"max": worst, "rms": rms,
                                        "of": "the demo's extent (largest range)"}}, indent=2))
        return 0
    print(f"learned {prim.kind} primitive '{prim.name}' ({prim.n_dims}-D, {prim.n_basis} basis "
          f"functions, tau = {prim.tau:.4g} s) -> {args.output}")
    print(f"  fit: its own rollout is off the demo by {100 * worst:.2g} % (max) and "
          f"{100 * rms:.2g} % (RMS) of the demo's extent")
    return 0
