"""Remark 1 of the paper, as far as a DMP certificate proves it: a periodic input, a
unique periodic motion.

The paper (Sec. II-B-1, Remark 1): if a T-periodic primitive input drives a contracting
system, ``x(t)`` converges to a unique T-periodic solution. A DMP certificate with
rhythmic parts (`dmp.certify`) states contraction in the coordinates ``X = (y, z, ...,
s_j, v_k = 1/r_k^2)`` with every oscillator angle the clock ``theta_k(0) + t/tau_k``, for
every value of the initial angles, on a convex forward-invariant region, at every t >= 0.
The vector field depends on t only through those angles (the forcing reads an oscillator
only through its unit vector, checked on the graph by `dmp.structure.structure_checks`),
the windows (each constant after its last finite edge: 1, or 0 once it has closed) and
the delayed starts of discrete phases (constant after the start). Let ``t_s`` be the last
of those times that matters, and suppose:

- some rhythmic leaf still drives the motion after t_s (its weights and window values
  all nonzero; a leaf weighted by exactly 0 adds exactly 0, and its angle does not enter);
- the periods ``P_j = 2 pi tau_j`` of the driving oscillators, ``tau_j`` the float
  ``tau * time_scale`` the graph divides by (the angle's rate is exactly ``1/tau_j``), have
  a common multiple ``T = 2 pi lcm(tau_j)`` as exact rationals, of at most `MAX_PERIODS`
  periods of each. The ratio of two floats is always rational, so this is a bound, not a
  tolerance: close ratios are never rounded to simple ones (time scales 1 and sqrt(2), or
  1 and 3 whenever ``fl(3 tau) != 3 tau``, get no promise).

Then the system is T-periodic in t for t >= t_s, so ``t -> X(t + T)`` solves the same
system as ``X(t)`` there (for the same initial angles), and contraction at rate l in M gives

    |X(t + T) - X(t)| <= sqrt(cond M) exp(-l (t - t_s)) |X(t_s + T) - X(t_s)|:

the period map is a contraction, so there is exactly one T-periodic solution for those
angles and every solution in the region converges to it at l (form "state"). Discrete
phases converge to 0 on it (their dynamics is autonomous after the start), so the
periodic motion is the oscillators' around the letters' final input.

Sharper, form "position": when no discrete leaf drives the motion after t_s and the
system has no states but ``(y, z)`` and one canonical system per leaf, ``x = (y, z)``
obeys ``dx/dt = A x + B u(t)`` with A the certified transformation system (rate l_T in
M_T) and u a T-periodic function of t alone for t >= t_s; the same argument gives the
bound with l_T and sqrt(cond M_T) for x, whatever the oscillators' radii (the input does
not read them; they converge to the cycle at 2 gamma^2 in 1/r^2 on their own). Here
t_s is the last window edge (the discrete phases, switched off, do not matter).

Two choices of initial angles with different relative phases give different periodic
motions: the periodic solution is unique for the given oscillator phases, as the
certificate's transverse contraction is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from decimal import ROUND_CEILING, ROUND_FLOOR, Decimal, localcontext
from fractions import Fraction

from contraction.exact import eigen_bounds, float_above
from dmp.combine import Modulated, Parallel, Sequence, as_node, window

#: A common period is stated only when it spans at most this many periods of every leaf.
MAX_PERIODS = 1000


@dataclass(frozen=True)
class PeriodicPromise:
    """What a DMP certificate promises under Remark 1, or why nothing.

    text : the promise sentence, or None
    reason : why there is no promise (None when there is one)
    form : "position" (x = (y, z), the transformation system's rate and metric) or
        "state" (the whole state in the certificate's coordinates, its rate and metric)
    period : T in seconds (float of ``2 pi`` times the exact rational `period_over_2pi`)
    period_over_2pi : exact ``lcm(tau_j)``
    start : t_s, from when the system is T-periodic (a float >= the exact time)
    rate : l, exact
    overshoot : sqrt(cond) of the metric of the bound, a rigorous upper bound
    multiples : leaf label -> T / P_j (integers)
    """

    text: str | None
    reason: str | None = None
    form: str | None = None
    period: float | None = None
    period_over_2pi: Fraction | None = None
    start: float | None = None
    rate: Fraction | None = None
    overshoot: float | None = None
    multiples: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"promise": self.text, "reason": self.reason, "form": self.form,
                "period": self.period, "from": self.start,
                "rate": None if self.rate is None else float(self.rate),
                "overshoot": self.overshoot, "multiples": dict(self.multiples)}


def _none(reason: str) -> PeriodicPromise:
    return PeriodicPromise(text=None, reason=reason)


@dataclass(frozen=True)
class Leaf:
    label: str  # as `dmp.compose.build` names it
    leaf: Modulated
    drives: bool  # after the last window edge
    start: Fraction  # absolute start time of its canonical system, exactly


def driving_leaves(node) -> tuple[list[Leaf], Fraction]:
    """Each leaf in build order, and the last finite window edge in absolute time (0
    without one), exactly.

    Mirrors `dmp.compose._input`: a node starts at its parent's start plus its own
    t_offset; a sequence's window j is read at ``t - start`` and its child j is shifted
    by ``t_offsets[j]``. The starts are the same float sums the graph holds.
    """
    out, edges = [], [Fraction(0)]

    def walk(nd, start: float, on: bool):
        start = start + nd.t_offset
        if isinstance(nd, Modulated):
            p = nd.primitive
            out.append(Leaf(f"{len(out)}:{p.name or p.kind}", nd, on, Fraction(start)))
        elif isinstance(nd, Parallel):
            for c, w in zip(nd.nodes, nd.weights, strict=True):
                walk(c, start, on and w != 0)
        elif isinstance(nd, Sequence):
            for c, off, win in zip(nd.nodes, nd.t_offsets, nd.windows, strict=True):
                finite = [e for e in win if math.isfinite(e)]
                edges.extend(Fraction(start) + Fraction(e) for e in finite)
                after = window(max(finite), win)  # constant from its last finite edge on
                if after not in (0.0, 1.0):
                    raise ValueError(f"window {win} is not constant after its last edge")
                walk(c.shifted(off), start, on and after != 0.0)
        else:
            raise TypeError(type(nd).__name__)

    walk(as_node(node, "periodic_promise"), 0.0, True)
    return out, max(edges)


def _lcm(values: list[Fraction]) -> Fraction:
    """Least common multiple of positive rationals (in lowest terms: lcm of numerators over
    gcd of denominators)."""
    num, den = values[0].numerator, values[0].denominator
    for v in values[1:]:
        num, den = math.lcm(num, v.numerator), math.gcd(den, v.denominator)
    return Fraction(num, den)


def periodic_promise(node, cert, dsys=None) -> PeriodicPromise:
    """Remark 1 for a certified DMP combination: the promise, or None with the reason.

    Parameters
    ----------
    node : a combination node (Primitive, Modulated, Parallel, Sequence)
    cert : its certificate (`dmp.certify.certify(node)`)
    dsys : `dmp.compose.build(node)`, built here if not given (its states decide whether
        the sharper form "position" applies)
    """
    if not cert.certified:
        return _none("not certified")
    if cert.property != "transverse_contraction":
        return _none("no rhythmic part: no periodic input (the certificate's contraction "
                     "already makes every solution converge to the one movement)")
    try:
        leaves, t_windows = driving_leaves(node)
    except (TypeError, ValueError) as err:
        return _none(f"the plan's windows could not be read: {err}")
    on = [lf for lf in leaves if lf.drives]
    rhythmic = [lf for lf in on if lf.leaf.primitive.kind == "rhythmic"]
    if not rhythmic:
        return _none(f"from t = {float_above(t_windows):g} s on no oscillator drives the motion: "
                     "there is no periodic input")
    taus = {lf.label: Fraction(lf.leaf.primitive.tau * lf.leaf.time_scale) for lf in rhythmic}
    lcm = _lcm(list(taus.values()))
    multiples = {label: lcm / t for label, t in taus.items()}
    assert all(q.denominator == 1 for q in multiples.values())
    if max(multiples.values()) > MAX_PERIODS:
        (la, ta), (lb, tb) = _worst_pair(taus)
        ratio = tb / ta
        near = ratio.limit_denominator(MAX_PERIODS)
        return _none(f"the periods of {la} and {lb} (2 pi tau k: {2 * math.pi * float(ta):.6g} "
                     f"s and {2 * math.pi * float(tb):.6g} s) have the exact ratio {ratio} "
                     f"(of the graph's constants; {near} {float(ratio - near):+.2g}), not one "
                     f"of integers up to {MAX_PERIODS}: no common period is stated (a nearly "
                     "rational ratio is not a proof: the input is then only nearly periodic)")
    n2 = 2 * as_node(node, "periodic_promise").n_dims
    if dsys is None:
        from dmp.compose import build

        dsys = build(node)
    phases = sum(lf.leaf.primitive.n_phase for lf in leaves)
    plain = [lab for lab, *_ in dsys.leaves] == [lf.label for lf in leaves] and \
        dsys.system.n == n2 + phases and len(cert.metric) == n2 + len(leaves)
    if plain and len(rhythmic) == len(on):
        got = _position_bound(cert, n2)
        if isinstance(got, str):
            return _none(got)
        form, start, (rate, overshoot) = "position", float_above(t_windows), got
    else:
        starts = [lf.start for lf in leaves if lf.leaf.primitive.kind == "discrete"]
        form, start = "state", float_above(max([t_windows, *starts]))
        rate, overshoot = Fraction(cert.rate), math.nextafter(math.sqrt(cert.cond), math.inf)
    return PeriodicPromise(text=_text(form, start, lcm, multiples, rate, overshoot), form=form,
                           period=2 * math.pi * float(lcm), period_over_2pi=lcm, start=start,
                           rate=rate, overshoot=overshoot,
                           multiples={k: int(v) for k, v in multiples.items()})


def _position_bound(cert, n2: int):
    """(l_T, sqrt(cond M_T)) of the transformation system in the certificate, or why not."""
    try:
        rate = Fraction(cert.extra["rates"]["driven"])
        m_t = [[Fraction(v) for v in row[:n2]] for row in cert.metric[:n2]]
        lo, hi = eigen_bounds(m_t)
    except (KeyError, TypeError, ValueError, ArithmeticError) as err:
        return f"the certificate names no usable transformation-system rate and metric ({err})"
    if not (lo > 0 and rate > 0):
        return "the transformation system's metric or rate is not positive"
    return rate, math.nextafter(math.sqrt(float(hi / lo)), math.inf)


def _text(form, start, lcm, multiples, rate, overshoot) -> str:
    period = 2 * math.pi * float(lcm)
    (lead, q0), *rest = ((label, int(q)) for label, q in multiples.items())
    counts = " and ".join([f"{q0} period{'s' if q0 != 1 else ''} of {lead}"] +
                          [f"{q} of {label}" for label, q in rest])
    ts = repr(start)  # the float >= t_s, which its shortest repr names exactly
    since, shift, initial = ((f"from t = {ts} s on", f"(t - {ts})", f"|X({ts} + T) - X({ts})|")
                             if start > 0 else ("at every t >= 0", "t", "|X(T) - X(0)|"))
    bound = (f"|X(t + T) - X(t)| <= {rounded(overshoot, up=True, digits=3)} "
             f"exp(-{rounded(rate, up=False)} {shift}) {initial}")
    head = (f"{since} the {'input' if form == 'position' else 'system'} is periodic with "
            f"period T = {period:.6g} s, exactly {counts} (T = 2 pi lcm(tau k) of the "
            f"graph's exact constants), so for given oscillator angles ")
    if form == "position":
        return (head + "the position and velocity X = (y, z) have exactly one T-periodic "
                f"solution and every solution converges to it: {bound} (the transformation "
                "system's rate and overshoot sqrt(cond M_T); the input reads the "
                "oscillators' angles only, so this holds whatever their radii)")
    return (head + "there is exactly one T-periodic solution and every solution in the "
            f"region converges to it: {bound} for the whole state X in the certificate's "
            "coordinates (its rate and overshoot sqrt(cond M); discrete phases go to 0 on it)")


def rounded(x, up: bool, digits: int = 4) -> str:
    """`x` (float or Fraction) to `digits` significant digits, rounded up or down (a bound
    that is printed stays a bound)."""
    q = Fraction(x)
    with localcontext() as ctx:
        ctx.prec, ctx.rounding = digits, ROUND_CEILING if up else ROUND_FLOOR
        v = Decimal(q.numerator) / Decimal(q.denominator)
    return f"{float(v):.{digits}g}"  # v has at most `digits` digits: printed back exactly


def _worst_pair(taus: dict):
    """The two leaves whose own common period is longest (the one to name)."""
    items = list(taus.items())
    best, worst = None, -1
    for i, (la, ta) in enumerate(items):
        for lb, tb in items[i + 1:]:
            r = tb / ta
            size = max(r.numerator, r.denominator)
            if size > worst:
                best, worst = ((la, ta), (lb, tb)), size
    return best
