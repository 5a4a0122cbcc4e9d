"""What `cdmp verify` calls certified is what `cdmp check` accepts: it runs the
independent checker on every certificate it is about to write or print as certified."""

from __future__ import annotations

import sys
from pathlib import Path


def independently_checked(doc: dict, spec, output, summary: dict) -> dict:
    """`doc` sealed, after the independent checker re-proved it: what `cdmp verify` calls
    certified is what `cdmp check` accepts. A certificate the checker does not accept
    becomes "not certified" with the checker's reason (and a warning says so)."""
    from certificates.binding import seal
    from certificates.check import check_document

    doc = seal(doc)
    if doc.get("status") != "certified":
        return doc
    verdict = check_document(doc, Path(output or spec), spec)
    if verdict.ok:
        return doc
    why = "; ".join(verdict.reasons) or verdict.status
    print(f"cdmp: warning: {spec}: the independent checker does not accept the search's "
          f"certificate ({why}); reported as not certified", file=sys.stderr)
    doc.update(status="not certified",
               reason=f"the independent checker does not re-prove it: {why}")
    if doc.get("claim_holds") is True:
        doc["claim_holds"] = False
    summary.update(status="not certified", reason=doc["reason"], ok=False)
    if summary.get("claim_holds") is True:
        summary["claim_holds"] = False
    return seal(doc)
