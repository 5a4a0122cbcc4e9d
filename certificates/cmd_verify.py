"""`cdmp verify SPEC.yaml [-o CERT.json] [--report DIR] [--json]`.

Exit codes: 0 certified (and the claimed rate, if any, holds), 1 not certified
or claim refuted, 2 bad input (one line on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import os
import sys
import types
from fractions import Fraction
from pathlib import Path
from typing import Any

from certificates.atomic import write_text_atomic
from certificates.errors import InputError
from certificates.output import (
    FORMAT,
    FORMAT_VERSION,
    file_sha256,
    jsonable,
    progress_bar,
    want_progress,
)
from certificates.promise import promise_text
from certificates.selfcheck import independently_checked
from certificates.validate import load_mapping
from contraction.exact import rate_text

NAME = "verify"
HELP = ("prove contraction (or transverse contraction) of a spec over its region; "
        "exit 0 certified, 1 not certified or claim refuted, 2 bad input")
OPTIONAL_KWARGS = ("cond_bound", "budget", "degree")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", metavar="SPEC.yaml",
                        help="general-system spec (key 'system') or DMP composition spec")
    parser.add_argument("-o", "--output", metavar="CERT.json",
                        help="write the certificate of the completed attempt, certified or "
                             "not (atomically); nothing for bad input or a timeout")
    parser.add_argument("--report", metavar="DIR",
                        help="write DIR/report.html (self-contained, plots inline) and "
                             "DIR/report.md with DIR/report_files/*.png")
    parser.add_argument("--json", action="store_true",
                        help="print a machine-readable summary on stdout")
    parser.add_argument("--timeout", type=float, metavar="SECONDS", default=None,
                        help="give up after SECONDS of wall-clock time: not certified "
                             "(exit 1), nothing written")
    parser.add_argument("--cross-check-budget", type=int, metavar="CELLS", default=None,
                        help="cell evaluations of the cross-check's interval proofs (default: "
                             "verify.cross_check_budget of the spec, else by basis size)")
    parser.add_argument("--cross-check", action="store_true",
                        help="DMP specs with at most 3 primitives: also prove the whole "
                             "composed system with the general verifier and compare "
                             "(evidence only; docs/certify.md)")


def run(args: argparse.Namespace) -> int:
    from contraction.deadline import TimeExpired, within

    timeout = getattr(args, "timeout", None)
    if timeout is not None and not (0 < timeout < 1e9):
        raise InputError("command line", "--timeout", f"expected seconds > 0, got {timeout:g}")
    if timeout is None:
        return _run(args)
    message = (f"cdmp: {args.spec}: not certified: timed out after {timeout:g} s "
               "(--timeout); nothing was written")
    # a solver inside one long native call sees its own time limit only between
    # iterations; past a grace period the `cdmp` process stops (outputs are written
    # atomically at the very end, so nothing is left half-written). Only its own
    # process: a Python caller of main() is never killed.
    import threading

    def _stop():
        print(message, file=sys.stderr, flush=True)
        os._exit(1)

    watchdog = None
    if getattr(args, "own_process", False):
        watchdog = threading.Timer(timeout + max(2.0, 0.1 * timeout), _stop)
        watchdog.daemon = True
        watchdog.start()
    try:
        with within(timeout):
            return _run(args)
    except TimeExpired:
        print(message, file=sys.stderr)
        return 1
    finally:
        if watchdog is not None:
            watchdog.cancel()


def _run(args: argparse.Namespace) -> int:
    path = Path(args.spec)
    _check_outputs(args)
    if path.suffix.lower() == ".json":  # a primitive file: certify it on its own
        return _verify_dmp(path, args)
    data = load_mapping(path)
    if "system" in data:
        if getattr(args, "cross_check", False):
            raise InputError(path, "", "--cross-check applies to DMP composition specs, not "
                             "to general-system specs")
        digest = file_sha256(path)  # of the spec as loaded, before the (long) proof
        from certificates.general import general_problem_from_mapping  # SymPy: only here

        problem = general_problem_from_mapping(data, str(path))
        _check_sos_size(problem)
        return verify_general(problem, args, spec_sha256=digest)
    if "plan" in data or "primitives" in data:
        return _verify_dmp(path, args)
    raise InputError(path, "", "expected a general-system spec (top-level key 'system') or a "
                     "DMP composition spec (keys 'primitives', 'plan')")


def _check_sos_size(problem) -> None:
    """Refuse, before building it, an SOS program that cannot fit (exit 2)."""
    if problem.method not in ("auto", "sos") or problem.metric is not None:
        return
    from contraction._sos_program import MEMORY_LIMIT
    from contraction.sos import program_estimate

    degree = 2 if problem.degree is None else problem.degree
    est = program_estimate(problem.system, problem.region, problem.property, degree)
    if est is not None and est[1] > MEMORY_LIMIT:
        sides, need = est
        raise InputError(problem.source, "options.degree",
                         f"expected a smaller degree: the degree-{degree} SOS program has "
                         f"PSD blocks up to {max(sides)}x{max(sides)} and needs about "
                         f"{need / 1e9:.0f} GB, more than the limit "
                         f"{MEMORY_LIMIT / 1e9:.0f} GB")


def _check_outputs(args) -> None:
    """Refuse unusable output paths before spending time on a proof."""
    if args.output:
        out = Path(args.output)
        if out.is_dir():
            raise InputError("command line", "-o", f"{out} is a directory, expected a file")
        _check_parents("-o", out)
    if args.report:
        rep = Path(args.report)
        if rep.exists() and not rep.is_dir():
            raise InputError("command line", "--report", f"{rep} exists and is not a directory")
        _check_parents("--report", rep)


def _check_parents(option: str, path: Path) -> None:
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError("command line", option, f"{parent} is not a directory")
            return


def _verify_dmp(path: Path, args) -> int:
    try:
        mod = importlib.import_module("certificates.dmp_verify")
    except ModuleNotFoundError as err:
        if err.name != "certificates.dmp_verify":
            raise
        raise InputError(path, "", "DMP composition specs are verified by a later release "
                         "(certificates.dmp_verify is not installed)") from None
    return int(mod.verify_dmp_spec(path, args))


def resolve_verify():
    """`contraction.verify` (a function exported by the package or a module holding it)."""
    import contraction

    fn = getattr(contraction, "verify", None)
    if fn is None:
        try:
            fn = importlib.import_module("contraction.verify")
        except ModuleNotFoundError as err:
            if err.name != "contraction.verify":
                raise
            return None
    if isinstance(fn, types.ModuleType):
        fn = getattr(fn, "verify", None)
    return fn if callable(fn) else None


def verify_general(problem, args, spec_sha256: str | None = None) -> int:
    """Run the verifier on a parsed general spec, write outputs, print, return exit code."""
    verify = resolve_verify()
    if verify is None:
        print("cdmp: error: this installation has no contraction.verify; nothing was "
              "verified", file=sys.stderr)
        return 1
    kwargs: dict[str, Any] = {"metric": problem.metric_written, "rate": problem.rate,
                              "method": problem.method, "t_range": problem.t_range}
    accepted = _accepted_kwargs(verify)
    warnings = []
    for key in OPTIONAL_KWARGS:
        value = getattr(problem, key)
        if value is None:
            continue  # the verifier's own default applies
        if accepted is not None and key not in accepted:
            # not an input error (the spec is valid), but never silent either
            warnings.append(f"{problem.source}: options.{key} is ignored: the installed "
                            "verifier does not take it")
            continue
        kwargs[key] = value
    for w in warnings:
        print(f"cdmp: warning: {w}", file=sys.stderr)
    with progress_bar(enabled=want_progress()) as progress:
        cert = verify(problem.system, problem.region, problem.property, progress=progress,
                      **kwargs)

    summary = summarize(cert, problem)
    summary["warnings"] = warnings
    from certificates.binding import binding_hash, general_binding

    doc = cert.to_json()
    binding = general_binding(problem)
    doc.update({"format": FORMAT, "version": FORMAT_VERSION, "kind": "general",
                "spec": problem.source, "spec_sha256": spec_sha256,
                "system_hash": problem.system.hash(), "binding": binding,
                "binding_hash": binding_hash(binding)})
    doc = independently_checked(jsonable(doc), problem.source, args.output, summary)
    if args.output:
        write_text_atomic(args.output, json.dumps(doc, indent=2, allow_nan=False) + "\n")
    if args.report:
        from certificates.report import write_verify_report

        write_verify_report(jsonable(doc), args)
    if args.json:
        print(json.dumps(jsonable(summary), indent=2, allow_nan=False))
    else:
        _print_human(summary)
    return 0 if summary["ok"] else 1


def _accepted_kwargs(fn) -> set[str] | None:
    """Keyword names `fn` accepts, or None if it takes **kwargs (or cannot be inspected)."""
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return None
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return None
    return {p.name for p in params}


def summarize(cert, problem) -> dict:
    """The `--json` summary of a certificate (plain Python values, floats may be inf/nan).

    ``ok`` is the exit-0 condition: certified, and the claimed rate holds if one was given.
    """
    rate = cert.rate
    claimed = problem.rate is not None
    out: dict[str, Any] = {
        "spec": problem.source,
        "status": cert.status,
        "property": cert.property,
        "rate": None if rate is None else float(rate),
        "rate_exact": None if rate is None else _exact(rate),
        # the region proven is the spec's region (the verifier never shrinks it)
        "region": {"states": list(problem.names), **problem.region.to_dict(),
                   "time": None if problem.t_range is None else list(problem.t_range)},
        "cond": cert.cond,
        "method": cert.method,
        "checks": list(cert.checks),
        "reason": cert.reason,
        "timings": dict(cert.timings),
        "sampled_rate": cert.sampled_rate,
        "worst_point": cert.worst_point,
        "system_hash": problem.system.hash(),
    }
    certified = cert.status == "certified"
    if claimed:
        # A claim holds only if the run is certified, the proven rate reaches the
        # claim (exactly, as written in decimal), and the verifier does not deny it.
        # The verifier saying "holds" with a smaller proven rate is inconsistent: no.
        reaches = rate is not None and Fraction(rate) >= problem.rate
        out["claim_rate"] = float(problem.rate)
        out["claim_rate_exact"] = _exact(problem.rate)
        out["claim_holds"] = certified and reaches and cert.claim_holds is not False
    out["ok"] = certified and (not claimed or out["claim_holds"])
    return out


def _exact(v) -> str:
    q = Fraction(v)
    return f"{q.numerator}/{q.denominator}"


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _region_lines(summary: dict) -> list[str]:
    reg = summary["region"]
    per = set(reg.get("periodic", []))
    lines = []
    for i, (name, (lo, hi)) in enumerate(zip(reg["states"], reg.get("box", []), strict=False)):
        lines.append(f"{name} in [{lo:g}, {hi:g}]" + (" (periodic)" if i in per else ""))
    if reg.get("time"):
        lines.append(f"t in [{reg['time'][0]:g}, {reg['time'][1]:g}]")
    return lines


def _point(s: dict) -> str:
    try:
        return ", ".join(f"{n}={float(v):.4g}" for n, v in zip(s["region"]["states"],
                                                               s["worst_point"], strict=False))
    except (TypeError, ValueError):  # a verifier's odd worst_point is shown, not fatal
        return str(s["worst_point"])[:200]


def _headline(s: dict) -> str:
    text = f"{s['spec']}: {s['status']} ({s['property']})"
    if s["rate"] is not None:
        text += f", rate {_fmt(s['rate'])} (exact {s['rate_exact']})"
    if s["method"]:
        text += f", method {s['method']}"
    if s["cond"] is not None:
        text += f", cond {_fmt(s['cond'])}"
    return text


def _print_human(s: dict) -> None:
    lines = ["region: " + ", ".join(_region_lines(s))]
    if "claim_rate" in s:
        lines.append(f"claim: rate {rate_text(Fraction(s['claim_rate_exact']))} "
                     f"{'holds' if s['claim_holds'] else 'NOT proven'}")
    if s["reason"]:
        lines.append(f"reason: {s['reason']}")
    if s["sampled_rate"] is not None:
        lines.append(f"sampled (evidence only, not a proof): rate {_fmt(s['sampled_rate'])}")
    if s["worst_point"] is not None and not s["ok"]:
        lines.append("worst sampled point: " + _point(s))
    if s["status"] == "certified":
        lines.append("promise: " + promise_text(s["property"], s["rate"], s["cond"]))
    if sys.stdout.isatty():
        from rich.console import Console
        from rich.markup import escape

        style = "bold green" if s["ok"] else "bold red"
        console = Console()
        console.print(f"[{style}]{escape(_headline(s))}[/]")
        for line in lines:
            console.print("  " + escape(line))
    else:
        print(_headline(s))
        for line in lines:
            print("  " + line)
