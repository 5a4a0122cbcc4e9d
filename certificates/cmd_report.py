"""`cdmp report CERT.json -o REPORT.html`: human report of a certificate, with plots.

Writes REPORT.html (self-contained: images inline), REPORT.md and REPORT_files/*.png.
Exit codes: 0 written, 2 bad input (one line on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from certificates.errors import InputError
from certificates.report import load_certificate, report_files

NAME = "report"
HELP = ("write a human report of a certificate: REPORT.html (self-contained, plots inline), "
        "REPORT.md and REPORT_files/*.png; exit 0 written, 2 bad input")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("certificate", metavar="CERT.json",
                        help="certificate written by `cdmp verify -o`")
    parser.add_argument("-o", "--output", metavar="REPORT.html", required=True,
                        help="HTML file to write; the Markdown twin goes beside it")


def run(args: argparse.Namespace) -> int:
    out = Path(args.output)
    if out.suffix.lower() not in (".html", ".htm"):
        raise InputError("command line", "-o", f"expected a file name ending in .html, got {out}")
    if out.is_dir():
        raise InputError("command line", "-o", f"{out} is a directory, expected a file")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError("command line", "-o", f"{parent} is not a directory")
            break
    doc = load_certificate(args.certificate)  # every input check before anything is written
    from certificates.check import check_file

    # the report says what the independent checker says, not only what the file says
    verdict = check_file(args.certificate)
    report_files(doc, out, out.with_suffix(".md"), args.certificate, verdict=verdict)
    if not verdict.ok:
        print(f"cdmp: warning: {args.certificate}: cdmp check says {verdict.status}"
              + (f": {verdict.reasons[0]}" if verdict.reasons else ""), file=sys.stderr)
    return 0
