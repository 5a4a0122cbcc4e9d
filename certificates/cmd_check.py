"""`cdmp check CERT.json [SPEC.yaml]`: the independent re-check (exit 0 valid, 1 not)."""

from __future__ import annotations

import json

from certificates.check import check_file

NAME = "check"
HELP = ("re-prove a certificate without the search code; detects tampering and stale "
        "certificates (exit 0 valid; 1 not certified, invalid or stale)")


def add_arguments(p):
    p.add_argument("certificate", metavar="CERT.json")
    p.add_argument("spec", metavar="SPEC.yaml", nargs="?",
                   help="spec to check against (default: the one named in the certificate)")
    p.add_argument("--json", action="store_true", help="machine-readable verdict on stdout")


def run(args) -> int:
    v = check_file(args.certificate, args.spec)
    if args.json:
        print(json.dumps({"certificate": args.certificate, "spec": v.spec, "status": v.status,
                          "reasons": v.reasons, "checks": v.checks}, indent=2))
    else:
        print(f"{args.certificate}: {v.status}" + (f" (against {v.spec})" if v.spec else ""))
        for r in v.reasons:
            print(f"  reason: {r}")
    return 0 if v.ok else 1
