"""`cdmp learn DEMO --kind discrete|rhythmic|orientation|pose -o PRIM.json`: imitation learning."""

from __future__ import annotations

import sys

import dmp
from certificates.errors import InputError, warning_line
from dmp.io import demo_dims, load_demo, save_primitive

NAME = "learn"
HELP = "learn a primitive from a demonstration (CSV, NPZ or MAT)"


def add_arguments(p):
    p.add_argument("demo", help="demo file: CSV (header, first column t), NPZ (t, y) or MAT")
    p.add_argument("--kind", required=True, choices=["discrete", "rhythmic", "orientation",
                                                     "pose"],
                   help="discrete | rhythmic (positions), orientation | pose (quaternion demos "
                        "with columns qw, qx, qy, qz, and x, y, z for a pose)")
    p.add_argument("--motion", choices=["discrete", "rhythmic"], default="discrete",
                   help="orientation and pose: a discrete or a rhythmic movement")
    p.add_argument("--centre", default=None,
                   help="orientation and pose: the chart centre w,x,y,z (default: the goal, or "
                        "a rhythmic demo's mean orientation)")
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
    if args.kind in ("orientation", "pose"):
        return _learn_orientation(args)
    for flag in ("centre",):
        if getattr(args, flag) is not None:
            raise InputError("command line", f"--{flag}", "only for --kind orientation or pose")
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


def _learn_orientation(args) -> int:
    """An orientation or pose primitive (issue #16) from a quaternion demo."""
    import json
    import math
    from pathlib import Path

    from dmp.orientation import learn_orientation, reproduction_error
    from dmp.orientation_io import load_orientation_demo, save_orientation_primitive

    t, q, p = load_orientation_demo(
        args.demo, warn=lambda msg: print(warning_line(msg), file=sys.stderr))
    if args.kind == "pose" and p is None:
        raise InputError(args.demo, "", "a pose demo needs columns x, y, z (NPZ: array p)")
    p = p if args.kind == "pose" else None
    centre = None
    if args.centre is not None:
        try:
            centre = [float(x) for x in args.centre.split(",")]
        except ValueError:
            centre = None
        if centre is None or len(centre) != 4 or not all(map(math.isfinite, centre)):
            raise InputError("command line", "--centre", f"expected 4 numbers w,x,y,z, got "
                             f"{args.centre!r}")
    if args.period is not None and args.motion != "rhythmic":
        raise InputError("command line", "--period", "only for --motion rhythmic")
    prim = learn_orientation(t, q, args.motion, centre, p=p,
                             name=args.name or Path(args.demo).stem, source=args.demo,
                             alpha_z=args.alpha_z, beta_z=args.beta_z, alpha_s=args.alpha_s,
                             n_basis=args.n_basis, gamma=args.gamma, period=args.period)
    save_orientation_primitive(prim, args.output)
    fit = reproduction_error(prim, t, q, p)
    if args.json:
        print(json.dumps({"primitive": args.output, "name": prim.name, "kind": args.kind,
                          "motion": prim.kind, "n_basis": prim.chart.n_basis,
                          "tau": prim.chart.tau, "centre": [float(x) for x in prim.centre],
                          "fit_error": fit}, indent=2))
        return 0
    print(f"learned {prim.kind} {args.kind} primitive '{prim.name}' ({prim.chart.n_basis} basis "
          f"functions, tau = {prim.chart.tau:.4g} s, chart centre "
          f"[{', '.join(f'{x:.6g}' for x in prim.centre)}]) -> {args.output}")
    line = f"  fit: its own rollout is off the demo by {fit['angle_max_rad']:.2g} rad (max angle)"
    if "position_max" in fit:
        line += f" and {100 * fit['position_max']:.2g} % of the positions' extent (max)"
    print(line)
    return 0
