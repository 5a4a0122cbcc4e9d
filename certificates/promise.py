"""What a certificate promises, in plain words (verify's output, reports, README)."""

from __future__ import annotations

import math
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal, localcontext
from fractions import Fraction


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
    text = f"{what} shrinks at least like exp(-{_rounded(rate, up=False, digits=4)} t)"
    if cond is not None and math.isfinite(cond) and cond >= 1:
        text += (f", after growing by at most sqrt(cond(M)) = "
                 f"{_rounded(math.sqrt(cond), up=True, digits=3)} "
                 "(a proven upper bound, often much larger than what happens)")
    return text


def windows_text() -> str:
    """What a DMP sequence's windows do to the promise (paper Sec. II-B-1, Application 2):
    nothing. They weight the inputs of the one transformation system, not vector fields."""
    return ("the rate above holds at every t >= 0 whatever the activations, also where they "
            "are all 0 (a gap) or overlap: they weight the inputs of the one contracting "
            "transformation system, not its vector field, and enter the proof only through "
            "their bound 1 on the coupling")


def _rounded(x: float, up: bool, digits: int) -> str:
    """`x` to `digits` significant digits, rounded up or down: a printed rate is never above
    the proven one, a printed overshoot bound never below it."""
    q = Fraction(x)
    with localcontext() as ctx:
        ctx.prec, ctx.rounding = digits, ROUND_CEILING if up else ROUND_FLOOR
        v = Decimal(q.numerator) / Decimal(q.denominator)
    return f"{float(v):.{digits}g}"  # v has at most `digits` digits: printed back exactly
