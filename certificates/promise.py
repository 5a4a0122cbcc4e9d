"""What a certificate promises, in plain words (verify's output, reports, README)."""

from __future__ import annotations

import math


def promise_text(prop: str, rate: float | None, cond: float | None, dmp: bool = False) -> str:
    """One sentence: what `prop` at `rate` with a metric of condition number `cond` means.

    The rate is proven; the overshoot factor sqrt(cond(M)) is a rigorous but usually
    loose upper bound of how much a deviation can grow (in the Euclidean norm of the
    state) before it decays.
    """
    if rate is None:
        return "nothing is promised (not certified)"
    what = ("a deviation of the position, velocity or phase" if dmp
            else "the distance between any two solutions in the region")
    if prop == "transverse_contraction":
        what = "the distance of a nearby solution to another one's orbit (phase aside)"
        if dmp:  # the certificate's coordinates: an oscillator's radius enters as 1/r^2
            what += " in the coordinates (y, z, s, 1/r^2)"
    text = f"{what} shrinks at least like exp(-{rate:.4g} t)"
    if cond is not None and math.isfinite(cond) and cond >= 1:
        text += (f", after growing by at most sqrt(cond(M)) = {math.sqrt(cond):.3g} "
                 "(a proven upper bound, often much larger than what happens)")
    return text
