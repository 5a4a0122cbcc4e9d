"""Guarantees in the movement's own units: how far a pushed plan strays, and for how long.

A push changes the position and velocity of the shared transformation system and nothing
else: no canonical system, and no re-timed leaf's own transformation system, reads
(y, z) (`dmp.structure.structure_checks` proves it on the graph), so the nominal and the
pushed motion receive the same input u(t) forever, and their difference obeys the linear
system alone,

    d/dt (dy, dz) = A (dy, dz),   A = I_n (x) [[0, a], [-b, -c]],   a = 1/tau,
                                  b = alpha_z beta_z / tau,  c = alpha_z / tau

(z = tau dy/dt). Every dimension evolves alike: ``dy(t) = phi11(t) dy0 + phi12(t) dz0``.
Critically damped (c^2 = 4 a b, which the default beta_z = alpha_z / 4 is, exactly),
``phi11 = (1 + l t) e^{-l t}`` and ``phi12 = a t e^{-l t}`` with ``l = c / 2``, so for any
rate r in [0, l)

    ||dy(t)|| <= G(r) e^{-r t} (||dy0|| + tau ||dyd0||),
    G(r) = max( l/(l - r) e^{-r/l},  1/(tau (l - r) e) ),

the two suprema over t >= 0 of ``phi11 e^{r t}`` and ``tau phi12 e^{r t}`` (attained at
``t = r / (l (l - r))`` and ``t = 1/(l - r)``), and for a position push alone
``||dy(t)|| <= l/(l - r) e^{-r/l} e^{-r t} ||dy0||``. Both are the exact suprema, so no
smaller gain holds at that rate; they are evaluated with ball arithmetic (arb) and
rounded up. Other damping ratios fall back to the transformation system's own contraction
certificate (gain sqrt(cond M), its rate), which is rigorous and looser.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

from flint import arb

from contraction.as_written import exact_jacobian
from dmp.structure import transformation_1d

#: The rates of the trade-off, as fractions of the decay rate l.
RATE_FRACTIONS = (Fraction(0), Fraction(1, 4), Fraction(1, 2), Fraction(3, 4), Fraction(9, 10))
#: A push shrinks to this fraction of its size within the stated recovery time.
RECOVERY_FRACTIONS = (Fraction(1, 10), Fraction(1, 100))


@dataclass
class PushEnvelope:
    """Proven bounds of a pushed plan's deviation from the unpushed one.

    pairs : list of (rate, gain, position_gain): for each, ``||dy(t)|| <= gain
        e^{-rate (t - t_push)} (||dy|| + tau ||dyd||)`` and, for a position push,
        ``<= position_gain e^{-rate (t - t_push)} ||dy||`` (Fractions, rounded up)
    recovery : fraction -> seconds after which a position push is within that fraction of
        its size, for good (the best of the pairs)
    """

    tau: Fraction
    method: str
    pairs: list = field(default_factory=list)
    recovery: dict = field(default_factory=dict)

    def headline(self) -> tuple[Fraction, Fraction]:
        """(rate, gain) of the pair with the shortest recovery to 1/10."""
        return min(((r, g) for r, g, _ in self.pairs if r > 0),
                   key=lambda p: _recovery_time(p[1], p[0], RECOVERY_FRACTIONS[0]))

    def to_json(self) -> dict:
        rate, gain = self.headline()
        return {"rate": float(rate), "gain": _up(gain), "tau": float(self.tau),
                "form": "||dy(t)|| <= gain exp(-rate (t - t_push)) (||dy|| + tau ||dyd||)",
                "method": self.method,
                "pairs": [{"rate": float(r), "gain": _up(g), "position_gain": _up(gy)}
                          for r, g, gy in self.pairs],
                "position_recovery_s": {f"{float(f):g}": t for f, t in self.recovery.items()}}

    def text(self) -> str:
        rate, gain = self.headline()
        rec = ", ".join(f"to {float(f):.0%} of its size after {t:.3g} s"
                        for f, t in self.recovery.items())
        return (f"a push (dy, dyd) stays within {_up(gain):.3g} exp(-{float(rate):.4g} t) "
                f"(|dy| + {float(self.tau):.3g} |dyd|) of the plan; a position push shrinks "
                f"{rec}, whatever its size and direction")


def push_envelope(alpha_z: float, beta_z: float, tau: float, transformation=None
                  ) -> PushEnvelope:
    """The proven push envelope of a plan whose shared transformation system has these
    constants (`dmp.compose.DMPSystem.alpha_z`, ``.beta_z``, ``.tau``).

    `transformation` (its certificate, `dmp.certify.transformation_certificate`) serves
    the fallback for damping ratios other than critical.
    """
    A = exact_jacobian(transformation_1d(alpha_z, beta_z, tau))
    if A is None:
        raise ValueError("the transformation system has no exact Jacobian")
    a, b, c = A[0][1], -A[1][0], -A[1][1]
    tau_q = 1 / a
    if A[0][0] == 0 and c > 0 and c * c == 4 * a * b:
        lam = c / 2
        pairs = []
        for f in RATE_FRACTIONS:
            r = f * lam
            gy = _upper(arb(_q(lam / (lam - r))) * (-arb(_q(r / lam))).exp())
            gz = _upper(1 / (arb(_q(tau_q * (lam - r))) * arb(1).exp()))
            pairs.append((r, max(gy, gz), gy))
        env = PushEnvelope(tau_q, "exact: critically damped closed form, suprema in arb", pairs)
    else:
        if transformation is None or not transformation.certified:
            raise ValueError("not critically damped, and no transformation certificate given")
        g = Fraction(math.nextafter(math.sqrt(transformation.cond), math.inf))
        env = PushEnvelope(tau_q, "contraction: sqrt(cond M) of the transformation system's "
                           "certificate, its rate", [(Fraction(transformation.rate), g, g)])
    for frac in RECOVERY_FRACTIONS:
        env.recovery[frac] = min(_recovery_time(gy, r, frac) for r, _, gy in env.pairs if r > 0)
    return env


def _recovery_time(gain: Fraction, rate: Fraction, frac: Fraction) -> float:
    """Seconds after which ``gain e^{-rate t} <= frac``, rounded up (0 if it holds at once)."""
    x = arb(_q(gain / frac)).log() / arb(_q(rate))
    return max(0.0, _up(Fraction(_upper(x))))


def _q(x: Fraction) -> str:
    return f"{x.numerator}/{x.denominator}"


def _upper(x: arb) -> Fraction:
    """A rational >= every point of the ball x."""
    return Fraction(math.nextafter(float(x.mid() + x.rad()), math.inf))


def _up(x: Fraction) -> float:
    """A float >= x."""
    f = float(x)
    return f if Fraction(f) >= x else math.nextafter(f, math.inf)
