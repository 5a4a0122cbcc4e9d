"""`cdmp rollout SPEC.yaml -o TRAJ.csv|.npz [--plot PNG]`: compiled rollout of a spec."""

from __future__ import annotations

import math
import sys
import warnings

import dmp
from certificates.errors import InputError, warning_line
from certificates.spec import load_dmp_spec, options_from_spec
from dmp.io import save_trajectory

NAME = "rollout"
HELP = "roll out a composition spec (compiled RK4) to CSV or NPZ, optionally plot it"


def add_arguments(p):
    p.add_argument("spec", help="composition spec (YAML)")
    p.add_argument("--dt", type=float, default=None, help="step (default: spec rollout.dt)")
    p.add_argument("--t-end", type=float, default=None,
                   help="duration (default: spec rollout.t_end, else until the plan settles)")
    p.add_argument("-o", "--output", required=True, help="trajectory file (.csv or .npz)")
    p.add_argument("--plot", default=None, help="also write a PNG plot")
    p.add_argument("--no-compile", action="store_true",
                   help="run on CasADi's virtual machine instead of compiled C")
    p.add_argument("--allow-uncertified", action="store_true",
                   help="roll out a spec that is not certified (virtual machine, warns)")
    p.add_argument("--json", action="store_true", help="print a summary as JSON on stdout")


def _check_paths(args):
    if not args.output.lower().endswith((".csv", ".npz")):
        raise InputError("command line", "-o", f"expected a .csv or .npz file, got "
                         f"{args.output!r}")
    if args.plot is not None and not args.plot.lower().endswith(".png"):
        raise InputError("command line", "--plot", f"expected a .png file, got {args.plot!r}")
    for name in ("dt", "t_end"):
        val = getattr(args, name)
        if val is not None and (not math.isfinite(val) or val <= 0):
            raise InputError("command line", f"--{name.replace('_', '-')}",
                             f"expected a number > 0, got {val}")


def run(args) -> int:
    _check_paths(args)
    spec = load_dmp_spec(args.spec)
    dt = args.dt or spec.dt
    t_end = args.t_end or spec.t_end
    info = spec.orientation
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if info is not None:  # issue #16: on SO(3), inside the certified ball only
                from dmp.orientation import rollout_orientation

                traj = rollout_orientation(spec.plan, dt, t_end, info.radius,
                                           compiled=not args.no_compile,
                                           allow_uncertified=args.allow_uncertified,
                                           options=options_from_spec(spec.source))
            else:
                traj = dmp.rollout(spec.plan, dt=dt, t_end=t_end, compiled=not args.no_compile,
                                   allow_uncertified=args.allow_uncertified,
                                   options=options_from_spec(spec.source))
    except dmp.UncertifiedError as err:
        print(f"cdmp: {args.spec}: {err} (--allow-uncertified integrates it anyway)",
              file=sys.stderr)
        return 1
    for w in caught:
        print(warning_line(w.message), file=sys.stderr)
    if info is not None:
        _save_orientation(spec, traj, args)
    else:
        save_trajectory(traj, args.output)
        if args.plot:
            from dmp.plot import save_plot

            save_plot(traj, args.plot, title=args.spec)
    how = "compiled C" if traj.compiled else "CasADi virtual machine"
    if getattr(args, "json", False):
        import json

        print(json.dumps({"spec": args.spec, "output": args.output, "plot": args.plot,
                          "steps": len(traj.t) - 1, "dt": dt, "t_end": float(traj.t[-1]),
                          "dims": _dims(traj), "compiled": bool(traj.compiled),
                          "certified": not any(isinstance(w.message, dmp.UncertifiedWarning)
                                               for w in caught)},
                         indent=2))
        return 0
    print(f"rolled out {args.spec}: {len(traj.t) - 1} RK4 steps of {dt:g} s on {how} -> "
          f"{args.output}" + (f", plot {args.plot}" if args.plot else ""))
    return 0


def _dims(traj) -> int:
    """Columns of positions a row holds: y's, or a pose's x, y, z and the quaternion."""
    if hasattr(traj, "q"):
        return 4 + (0 if traj.p is None else 3)
    return int(traj.y.shape[1])


def _save_orientation(spec, traj, args) -> None:
    from dmp.orientation_certify import orientation_certificate
    from dmp.orientation_io import save_orientation_trajectory

    save_orientation_trajectory(traj, args.output)
    if args.plot:
        from dmp.plot_orientation import save_orientation_plot

        cert = orientation_certificate(spec.plan, spec.orientation.radius,
                                       options_from_spec(spec.source))
        radius = cert.region["so3"]["geodesic_radius"] if cert.certified else None
        save_orientation_plot(traj, args.plot, title=args.spec, radius=radius)
