"""How far a phase perturbation (a delay, an oscillator's phase jump) moves a plan.

A perturbation of leaf l's canonical state changes nothing but that phase: the phases
are independent of each other and of (y, z) (`dmp.structure.structure_checks` proves it
on the graph), so the perturbed and the nominal motion differ only through the leaf's
input. A discrete phase obeys ``ds/dt = -r (s - h(t))`` with r exact and constant, so
its deviation is ``ds(t) = ds0 e^{-r (t - t0)}`` exactly; an oscillator's angle advances
at 1/(tau k) whatever its radius, so an angle jump ``dphi`` stays, and a radius change
moves nothing (the forcing reads the unit vector only). The input then deviates by

    ||du(t)|| <= P_l |dtheta(t)|,   P_l = w_l a_l ||R_l|| sup ||dF_l/dtheta||

(w_l the product of the parallel weights above the leaf, sequence activations <= 1; the
slope proven tightly by `dmp.slope_bound`). The shared transformation system is linear
and, critically damped (the default beta_z = alpha_z / 4, checked exactly on the
graph's Jacobian ``[[0, a], [-b, -c]]``, ``c^2 = 4 a b``), its position answers an
input with the kernel ``h(t) = a^2 t e^{-l t}``, ``l = c / 2``, which is positive, so

    ||dy(t)|| <= int_t0^t h(t - x) P_l |dtheta| e^{-r (x - t0)} dx
              <= P_l a^2 / (l - r)^2  e^{-r (t - t0)} |dtheta|          (r < l).

With r = 0 (an oscillator) the gain is ``P_l a^2 / l^2 = P_l / (alpha_z beta_z)``: the
plan is shifted by at most that for as long as it runs (a clock keeps its shift). A
re-timed leaf (`dmp.compose.retiming`) drives the shared system through its own
transformation system (constants a', l'), whose response to the same input is bounded
the same way, ``||dy_l|| <= P a'^2/(l' - r)^2``, ``||dz_l|| <= P a' I(l', l' - r)`` with
``I(l, m) = int |1 - l x| e^{-m x} dx = 2 l e^{-m/l}/m^2 + 1/m - l/m^2`` (the kernel of z
is ``a' (1 - l' t) e^{-l' t}``), and its input to the shared one is ``c_p p + c_y y_l +
c_z z_l``: the three bounds, weighted by the graph's coefficients, enter the same
integral. Everything is exact rational or arb arithmetic, rounded up.

These bound the ODE; the RK4 rollout follows it to O(dt^4) (measured in
scripts/phase_tightness.py, where the bound holds on every sampled perturbation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache

import numpy as np
from flint import arb

from contraction.errors import BeyondRange
from contraction.exact import decimal_above, decimal_below, float_above
from dmp import cache
from dmp.combine import Modulated, Parallel, Sequence, as_node
from dmp.compose import build
from dmp.coupling import rotation_norm_bound
from dmp.envelope import _q, _upper
from dmp.structure import structure_checks

#: The delay the text states the envelope for, in seconds.
DELAY_S = 0.1


@dataclass
class LeafPhaseBound:
    """``||dy(t)|| <= gain e^{-rate (t - t0)} |dtheta|`` for a change dtheta of one leaf's
    phase s (discrete) or angle phi in rad (rhythmic, rate 0) at t0."""

    label: str
    kind: str
    gain: Fraction
    rate: Fraction
    slope: Fraction  # P_l: the bound of ||du / dtheta||
    clock: float  # d theta / dt of the nominal phase's clock: an oscillator's 1/(tau k)
    retimed: bool = False

    def delay_change(self, d: float) -> float:
        """Largest |dtheta| a delay of d seconds makes: ``1 - e^{-r d}`` for a discrete
        phase (s(t0 - d) <= 1 and s decays at rate r), ``d / (tau k)`` for an angle."""
        if self.kind == "discrete":
            return -math.expm1(-float(self.rate) * d)
        return self.clock * d

    def to_json(self) -> dict:
        return {"label": self.label, "kind": self.kind, "gain": float_above(self.gain),
                "rate": float(self.rate), "slope": float_above(self.slope),
                "retimed": self.retimed}


@dataclass
class PhaseEnvelope:
    """Per-leaf phase bounds of a plan, or the reason there are none."""

    leaves: list = field(default_factory=list)
    reason: str | None = None

    def headline(self) -> tuple[Fraction, Fraction] | None:
        """(rate, gain): ``||dy(t)|| <= gain e^{-rate (t - t0)} max_l |dtheta_l|`` for any
        change of any of the phases at t0 (gains add; the slowest rate)."""
        if not self.leaves:
            return None
        return (min(lf.rate for lf in self.leaves), sum((lf.gain for lf in self.leaves),
                                                        Fraction(0)))

    def to_json(self) -> dict:
        if self.headline() is None:
            return {"gain": None, "rate": None, "leaves": [], "reason": self.reason}
        rate, gain = self.headline()
        return {"gain": float_above(gain), "rate": float(rate),
                "form": "||dy(t)|| <= gain exp(-rate (t - t_push)) max_l |dtheta_l| (dtheta_l: "
                        "the change of leaf l's phase s, or of an oscillator's angle in rad)",
                "leaves": [lf.to_json() for lf in self.leaves],
                f"delay_{DELAY_S:g}s": self._delay_bounds(DELAY_S)}

    def _delay_bounds(self, d: float) -> dict:
        out = {}
        for kind in ("discrete", "rhythmic"):
            mine = [lf for lf in self.leaves if lf.kind == kind]
            if mine:
                # float products and expm1, padded well past their rounding
                moves = sum(float_above(lf.gain) * lf.delay_change(d) for lf in mine)
                out[kind] = {"moves_at_most": moves * (1 + 1e-12),
                             "rate": float(min(lf.rate for lf in mine))}
        return out

    def text(self) -> str:
        if self.headline() is None:
            return f"no phase envelope: {self.reason}"
        parts = []
        b = self._delay_bounds(DELAY_S)
        if "discrete" in b:
            parts.append(f"delaying the discrete phases by {DELAY_S:g} s moves the position by at "
                         f"most {decimal_above(b['discrete']['moves_at_most'])}, shrinking "
                         f"like exp(-{decimal_below(b['discrete']['rate'], 4)} t)")
        if "rhythmic" in b:
            parts.append(f"delaying the oscillators by {DELAY_S:g} s shifts it by at most "
                         f"{decimal_above(b['rhythmic']['moves_at_most'])} for as long as they "
                         "run (a "
                         "clock keeps its shift; a change of their radius moves nothing)")
        return "; ".join(parts)


def phase_envelope(node) -> PhaseEnvelope:
    """The proven phase envelope of a plan (module docstring), or the reason it has none.

    Parameters
    ----------
    node : Primitive, Modulated, Parallel or Sequence
    """
    node = as_node(node, "dmp.phase_envelope")
    dsys = build(node)
    structure = structure_checks(dsys)
    if isinstance(structure, str):
        return PhaseEnvelope(reason=f"structure: {structure}")
    shared = _critically_damped(structure.A, dsys.n_dims)
    if shared is None:
        return PhaseEnvelope(reason="the transformation system is not critically damped "
                                    "(beta_z != alpha_z / 4): no closed-form kernel")
    factors = list(_leaf_factors(node, Fraction(1)))
    out = []
    for (label, leaf, _sl, _start), (leaf2, w) in zip(dsys.leaves, factors, strict=True):
        if not (leaf2 is leaf or leaf2.primitive is leaf.primitive):  # never: one order
            return PhaseEnvelope(reason=f"leaf {label}: the tree and the built system disagree")
        p = leaf.primitive
        try:
            slope = (Fraction(abs(float(leaf.scale))) * rotation_norm_bound(leaf.rotation) *
                     forcing_slope(p))
        except BeyondRange as err:
            return PhaseEnvelope(reason=f"leaf {label}: {err}")
        rate = structure.discrete_rates[label] if p.kind == "discrete" else Fraction(0)
        clock = 1.0 / (p.tau * leaf.time_scale)
        if label in dsys.retimed:
            own = _critically_damped(structure.own_A[label], dsys.n_dims)
            if own is None:
                return PhaseEnvelope(reason=f"leaf {label}'s own transformation system is not "
                                            "critically damped")
            per_unit = _retimed_input(own, rate, dsys.retimed[label][2])
            if per_unit is None:
                return PhaseEnvelope(reason=f"leaf {label}'s phase is not slower than its own "
                                            "transformation system")
            u_slope = w * slope * per_unit
        else:
            u_slope = w * slope
        gain = _position_gain(shared, rate)
        if gain is None:
            return PhaseEnvelope(reason=f"leaf {label}'s phase is not slower than the "
                                        "transformation system")
        out.append(LeafPhaseBound(label, p.kind, _rational_above(u_slope * gain), rate,
                                  _rational_above(w * slope), clock, label in dsys.retimed))
    return PhaseEnvelope(out)


def _leaf_factors(node, w: Fraction):
    """(leaf, product of the parallel weights above it), leaves in build order; a sequence's
    activations lie in [0, 1] and count as 1."""
    if isinstance(node, Modulated):
        yield node, w
    elif isinstance(node, Parallel):
        for nd, wi in zip(node.nodes, node.weights, strict=True):
            yield from _leaf_factors(nd, w * abs(Fraction(float(wi))))
    elif isinstance(node, Sequence):
        for nd in node.nodes:
            yield from _leaf_factors(nd, w)
    else:
        raise TypeError(f"not a combination node: {type(node).__name__}")


def _critically_damped(A, n: int) -> tuple[Fraction, Fraction] | None:
    """(a, l) of an exact block ``I_n (x) [[0, a], [-b, -c]]`` (states y_1..y_n, z_1..z_n;
    `dmp.structure.structure_checks` proved that form) with ``c^2 = 4 a b``, else None."""
    a00, a, mb, mc = A[0][0], A[0][n], A[n][0], A[n][n]
    b, c = -Fraction(mb), -Fraction(mc)
    a = Fraction(a)
    if a00 != 0 or a <= 0 or c <= 0 or c * c != 4 * a * b:
        return None
    return a, c / 2


def _position_gain(system, rate: Fraction) -> Fraction | None:
    """``int_0^inf a^2 x e^{-(l - r) x} dx = a^2 / (l - r)^2``, or None unless r < l."""
    a, lam = system
    if not rate < lam:
        return None
    return a * a / ((lam - rate) ** 2)


def _retimed_input(own, rate: Fraction, coef) -> Fraction | None:
    """Bound of ``||c_p dp + c_y dy_l + c_z dz_l|| / (P |dtheta| e^{-r t})`` for a re-timed
    leaf whose own system has constants `own` (module docstring), or None unless r < l'."""
    a, lam = own
    if not rate < lam:
        return None
    m = lam - rate
    y_gain = a * a / (m * m)
    # I(l, m) = 2 l e^{-m/l}/m^2 + 1/m - l/m^2, in arb, rounded up
    i = (2 * arb(_q(lam)) * (-arb(_q(m / lam))).exp() / arb(_q(m * m)) + 1 / arb(_q(m))
         - arb(_q(lam / (m * m))))
    z_gain = a * _upper(i)
    c_p, c_y, c_z = (abs(Fraction(float(c))) for c in coef)
    return c_p + c_y * y_gain + c_z * z_gain


def forcing_slope(p) -> Fraction:
    """`dmp.slope_bound.forcing_slope_bound` of a primitive, kept on disk by content."""
    w = np.ascontiguousarray(p.weights, float)
    return _slope(p.content_hash(), p.kind, w.tobytes(), w.shape, float(p.alpha_s))


@lru_cache(maxsize=256)
def _slope(prim_hash, kind, weights_key, shape, alpha_s) -> Fraction:
    from dmp.slope_bound import forcing_slope_bound

    code = cache.code_version("dmp.slope_bound", "dmp.coupling", "dmp.basis",
                              "contraction.float_intervals")
    key = f"{prim_hash}|{kind}|{alpha_s!r}|{code}"
    hit = cache.get("slope", key)
    if hit is not None:
        try:
            return Fraction(hit)
        except (TypeError, ValueError, ZeroDivisionError):
            pass  # an unreadable entry is a miss
    b = forcing_slope_bound(kind, np.frombuffer(weights_key).reshape(shape), alpha_s)
    cache.put("slope", key, f"{b.numerator}/{b.denominator}")
    return b


def _rational_above(x: Fraction) -> Fraction:
    """A float-valued rational >= x (keeps the numbers short; never below x)."""
    return Fraction(float_above(Fraction(x)))
