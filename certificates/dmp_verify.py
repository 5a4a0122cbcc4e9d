"""`cdmp verify` on a DMP composition spec: certificate tree by composition."""

from __future__ import annotations

import json
import math
import sys
from fractions import Fraction
from pathlib import Path

from certificates.atomic import write_text_atomic
from certificates.binding import binding_hash, dmp_binding
from certificates.output import (
    FORMAT,
    FORMAT_VERSION,
    file_sha256,
    jsonable,
    progress_bar,
    want_progress,
)
from certificates.promise import promise_text, windows_text
from certificates.selfcheck import independently_checked
from certificates.spec import cross_check_budget, load_dmp_spec, options_from_spec
from contraction.exact import decimal_above
from dmp.certify import certify
from dmp.combine import Sequence
from dmp.compose import build
from dmp.periodic_promise import periodic_promise


def tree(cert) -> dict:
    """The composition tree: each node's rule, status and rate (for --json and reports)."""
    node = {"label": cert.extra.get("label", ""), "method": cert.method, "status": cert.status,
            "property": cert.property, "rate": None if cert.rate is None else float(cert.rate),
            "cond": cert.cond}
    if cert.reason:
        node["reason"] = cert.reason
    if "coupling_bound" in cert.extra:
        node["coupling_bound"] = float(Fraction(cert.extra["coupling_bound"]))
    kids = [c for c in cert.children if c.method.startswith(("theorem:", "primitive:"))
            or c.extra.get("label")]
    if kids:
        node["children"] = [tree(c) for c in kids]
    return node


def summarize(cert, spec, system) -> dict:
    chart = cert.children[0] if spec.orientation is not None else cert
    region = {"states": list(system.system.names),
              "transformation": "all of R^n (linear)",
              "phases": [p.region for p in chart.extra.get("phases", [])]}
    if spec.orientation is not None:  # where the chart, and so the claim, means something
        region["so3"] = dict(cert.region["so3"])
        region["so3"]["invariance_bound"] = float(Fraction(cert.extra["invariance_bound"]))
    return {"spec": spec.source, "status": cert.status, "property": cert.property,
            "rate": None if cert.rate is None else float(cert.rate),
            "rate_exact": None if cert.rate is None else
            f"{cert.rate.numerator}/{cert.rate.denominator}",
            "region": region, "cond": cert.cond, "method": cert.method,
            "checks": list(cert.checks), "reason": cert.reason, "tree": tree(cert),
            "system_hash": system.system.hash(), "ok": cert.certified}


def verify_dmp_spec(path: Path, args) -> int:
    spec = load_dmp_spec(path)  # a violated precondition is bad input: exit 2, as rollout
    opts = options_from_spec(path)
    info = spec.orientation
    with progress_bar(enabled=want_progress()) as progress:
        if info is not None:  # issue #16: the chart's certificate plus a proven ball
            from dmp.orientation_certify import certify_orientation

            cert = certify_orientation(spec.plan, info.radius, opts, progress=progress)
        else:
            cert = certify(spec.plan, opts, progress=progress)
    chart = spec.plan if info is None else spec.plan.chart_node()
    system = build(chart) if cert.certified else None
    if system is None:
        summary = {"spec": spec.source, "status": cert.status, "property": cert.property,
                   "rate": None, "region": {}, "cond": None, "method": cert.method,
                   "checks": list(cert.checks), "reason": cert.reason, "tree": tree(cert),
                   "ok": False}
    else:
        summary = summarize(cert, spec, system)
    if getattr(args, "cross_check", False) and cert.certified:
        budget = getattr(args, "cross_check_budget", None) or cross_check_budget(path)
        summary["cross_check"] = _cross_check(spec.plan, opts, cert, budget, args)
    doc = cert.to_json()
    binding = dmp_binding(spec, opts)
    doc.update({"format": FORMAT, "version": FORMAT_VERSION, "kind": "dmp",
                "spec": spec.source, "spec_sha256": file_sha256(path),
                "system_hash": summary.get("system_hash"), "binding": binding,
                "binding_hash": binding_hash(binding)})
    doc = independently_checked(jsonable(_strip(doc)), str(path), args.output, summary)
    cert_ok = doc["status"] == "certified"
    if cert_ok and cert.property == "transverse_contraction":  # paper Remark 1
        summary["periodic"] = periodic_promise(
            chart, cert if info is None else cert.children[0], system).to_json()
    if cert_ok:  # issue #17: the guarantee in the movement's own units
        from dmp.phase_envelope import phase_envelope

        push, phase = _push_envelope(system, opts, spec.dt), phase_envelope(chart)
        summary["envelopes"] = {"push": push.to_json(), "phase": phase.to_json()}
    if args.output:
        write_text_atomic(args.output, json.dumps(doc, indent=1) + "\n")
    if args.report:
        from certificates.report import write_verify_report

        write_verify_report(doc, args)
    if args.json:
        print(json.dumps(jsonable(summary), indent=2, allow_nan=False))
    else:
        print(_headline(summary))
        if cert_ok and info is not None:
            print("  region: " + _ball_text(summary["region"]["so3"], info.n_position))
        if cert_ok:
            if "envelopes" in summary:
                print("  push: " + push.text())
                print("  phase: " + phase.text())
            print("  promise: " + promise_text(cert.property, float(cert.rate), cert.cond,
                                               dmp=True))
            if _has_sequence(chart):
                print("  windows: " + windows_text())
            if "periodic" in summary:
                p = summary["periodic"]
                print("  periodic (Remark 1): " + (p["promise"] or f"no promise: {p['reason']}"))
        _print_tree(summary["tree"], "  ")
        if summary["reason"]:
            print(f"  reason: {summary['reason']}", file=sys.stdout)
        if "cross_check" in summary:
            _print_cross_check(summary["cross_check"])
    return 0 if summary["ok"] else 1


def _push_envelope(system, opts, dt):
    """The push envelope, for the ODE and for the spec's RK4 rollout step (`rollout.dt`)."""
    from dmp.certify import transformation_certificate
    from dmp.envelope import push_envelope

    trans = transformation_certificate(system.alpha_z, system.beta_z, system.tau,
                                       system.n_dims, opts.cond_bound)
    return push_envelope(system.alpha_z, system.beta_z, system.tau, trans, dt=dt)


def _ball_text(so3: dict, n_position: int) -> str:
    c = ", ".join(f"{x:.6g}" for x in so3["centre"])
    what = "the orientation" if n_position == 0 else "the orientation of the pose"
    return (f"{what} stays in the geodesic ball of {so3['geodesic_radius']:.6g} rad "
            f"({math.degrees(so3['geodesic_radius']):.4g} deg) around [{c}] (w, x, y, z), "
            f"proven for the motion (the ODE's solution): at most "
            f"{decimal_above(so3['invariance_bound'], 6)} rad; the chart Log is a "
            "diffeomorphism there (radius < pi); cdmp rollout refuses RK4 samples outside it")


def _has_sequence(node) -> bool:
    return isinstance(node, Sequence) or any(_has_sequence(c) for c in getattr(node, "nodes", ()))


def _cross_check(plan, opts, cert, budget, args) -> dict:
    """The monolithic cross-check (`dmp.crosscheck`) as a summary entry, announced first
    (it takes seconds to minutes) with its budget, and with a progress bar on a terminal."""
    from dmp.crosscheck import beyond, default_budget, monolithic_crosscheck

    budget = budget or default_budget(plan)
    if beyond(plan) is None:  # else said once, in the result
        print(f"cross-check: proving the whole system with the general verifier, budget "
              f"{budget} cell evaluations (one letter at N = 50 takes minutes)",
              file=sys.stderr if args.json else sys.stdout, flush=True)
    with progress_bar(enabled=want_progress()) as progress:
        r = monolithic_crosscheck(plan, opts, composed=cert, budget=budget, progress=progress)
    mono = r.monolithic
    return {"ran": mono is not None, "agrees": r.agrees, "tight": r.tight,
            "reason": r.reason, "budget": budget,
            "composed_rate": float(cert.rate),
            "composed_metric_rate": (None if r.composed_metric_rate is None
                                     else float(r.composed_metric_rate)),
            "monolithic_rate": float(mono.rate) if mono is not None and mono.certified
            else None,
            "spectral_bound": r.spectral_bound, "seconds": r.seconds, "covers": r.covers}


def _print_cross_check(c: dict) -> None:
    def num(v):
        return "-" if v is None else f"{v:.4g}"

    if not c["ran"]:
        print(f"  cross-check (whole system, general verifier): not run: {c['reason']}")
        return
    head = "agrees" if c["agrees"] else f"does not agree: {c['reason']}"
    print(f"  cross-check (whole system, general verifier): {head}")
    print(f"    composed metric re-proven: rate {num(c['composed_metric_rate'])}; own metric "
          f"searched: rate {num(c['monolithic_rate'])}; sampled spectral bound "
          f"{num(c['spectral_bound'])}; {'tight' if c['tight'] else 'not tight'}")


def _strip(doc):
    """Drop the in-memory helper list ``extra.phases`` of every node (the phase
    certificates are already children)."""
    if isinstance(doc, dict):
        out = {k: _strip(w) for k, w in doc.items()}
        if isinstance(out.get("extra"), dict):
            out["extra"] = {k: w for k, w in out["extra"].items() if k != "phases"}
        return out
    if isinstance(doc, list):
        return [_strip(w) for w in doc]
    return doc


def _headline(s) -> str:
    text = f"{s['spec']}: {s['status']} ({s['property']})"
    if s["rate"] is not None:  # cond(M) is in the promise line (#17: not the headline)
        text += f", rate {s['rate']:.6g}"
    return text


def _print_tree(node, indent):
    rate = "-" if node["rate"] is None else f"{node['rate']:.4g}"
    print(f"{indent}{node['label'] or '?'}: {node['method']} -> {node['status']}, rate {rate}")
    for c in node.get("children", []):
        _print_tree(c, indent + "  ")
