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

The rollout is RK4, not the ODE, and at a large step RK4 damps far less than the ODE (at
``l dt = 2.5``, still stable, a step shrinks a deviation by 0.65 where the ODE's shrinks it
by 0.08). Given the rollout's step dt, the bound is also proven for RK4's samples: on a
linear system RK4 is ``x_{k+1} = S x_k``, ``S = T4(dt A)`` with T4 the degree-4 Taylor
polynomial of exp, and with ``A = -l I + N``, ``N^2 = 0`` (critical damping),
``S = rho I + sigma N``, ``rho = T4(-l dt)``, ``sigma = dt T4'(-l dt)``, so
``S^k = rho^k I + k rho^(k-1) sigma N`` exactly. The gains at rate r are then the suprema
over integers k of ``|q^k (1 + k sigma l / rho)|`` and ``|sigma / rho| k q^k``,
``q = rho e^{r dt}`` (each unimodal in k: checked at 0 and around its real maximiser);
a rate with ``q >= 1`` is not reached by RK4 at that step and its pair is dropped. The
pairs stated hold for both (the larger gain). Floating-point rounding adds about 1e-16 of
the state per step on top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

from flint import arb

from contraction.as_written import exact_jacobian
from contraction.exact import decimal_above, decimal_below, float_above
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
    dt: float | None = None  # the RK4 step the pairs also hold for (None: the ODE only)

    def headline(self) -> tuple[Fraction, Fraction] | None:
        """(rate, gain) of the pair with the shortest recovery to 1/10, or None when no
        decay is proven (an RK4 step too large for the rollout to damp a push)."""
        decaying = [(r, g) for r, g, _ in self.pairs if r > 0]
        if not decaying:
            return None
        return min(decaying, key=lambda p: _recovery_time(p[1], p[0], RECOVERY_FRACTIONS[0]))

    def to_json(self) -> dict:
        if self.headline() is None:
            return {"rate": None, "gain": None, "tau": float(self.tau), "dt": self.dt,
                    "method": self.method, "pairs": [], "reason": self.text()}
        rate, gain = self.headline()
        return {"rate": float(rate), "gain": float_above(gain), "tau": float(self.tau),
                "dt": self.dt,
                "form": "||dy(t)|| <= gain exp(-rate (t - t_push)) (||dy|| + tau ||dyd||)",
                "method": self.method,
                "pairs": [{"rate": float(r), "gain": float_above(g),
                           "position_gain": float_above(gy)}
                          for r, g, gy in self.pairs],
                "position_recovery_s": {f"{float(f):g}": t for f, t in self.recovery.items()}}

    def text(self) -> str:
        if self.headline() is None:
            return (f"no push envelope: RK4 at dt = {self.dt:g} s is not proven to damp a push "
                    "(take a smaller step)")
        rate, gain = self.headline()
        # every printed bound rounded to its safe side: gains, tau and times up, rates down
        rec = ", ".join(f"to {float(f):.0%} of its size after {decimal_above(t)} s"
                        for f, t in self.recovery.items())
        at = "" if self.dt is None else f" (and so does its RK4 rollout at dt = {self.dt:g} s)"
        return (f"a push (dy, dyd) stays within {decimal_above(gain)} exp(-"
                f"{decimal_below(rate, 4)} t) (|dy| + {decimal_above(self.tau)} |dyd|) of the "
                f"plan{at}; a position push shrinks {rec}, whatever its size and direction")


def push_envelope(alpha_z: float, beta_z: float, tau: float, transformation=None,
                  dt: float | None = None) -> PushEnvelope:
    """The proven push envelope of a plan whose shared transformation system has these
    constants (`dmp.compose.DMPSystem.alpha_z`, ``.beta_z``, ``.tau``).

    `transformation` (its certificate, `dmp.certify.transformation_certificate`) serves
    the fallback for damping ratios other than critical. With `dt`, every pair also holds
    for the RK4 rollout's samples at that step (pairs RK4 does not reach are dropped).
    """
    A = exact_jacobian(transformation_1d(alpha_z, beta_z, tau))
    if A is None:
        raise ValueError("the transformation system has no exact Jacobian")
    a, b, c = A[0][1], -A[1][0], -A[1][1]
    tau_q = 1 / a
    if A[0][0] == 0 and c > 0 and c * c == 4 * a * b:
        lam = c / 2
        pairs = []
        rates = [f * lam for f in RATE_FRACTIONS]
        if dt is not None:  # and 9/10 of RK4's own decay rate -ln(rho)/dt at this step
            rho = _taylor4(-lam * Fraction(float(dt)))[0]
            if 0 < rho < 1:
                own = -arb(_q(rho)).log() / arb(_q(Fraction(float(dt))))
                low = Fraction(math.nextafter(float(own.mid() - own.rad()), 0.0))
                if Fraction(9, 10) * low < Fraction(9, 10) * lam * Fraction(999, 1000):
                    rates.append(Fraction(9, 10) * low)
        for r in sorted(set(rates)):
            gy = _upper(arb(_q(lam / (lam - r))) * (-arb(_q(r / lam))).exp())
            gz = _upper(1 / (arb(_q(tau_q * (lam - r))) * arb(1).exp()))
            if dt is not None:
                rk = _rk4_gains(lam, Fraction(float(dt)), r)
                if rk is None:
                    continue  # RK4 at this step does not decay this fast
                gy, gz = max(gy, rk[0]), max(gz, rk[1])
            pairs.append((r, max(gy, gz), gy))
        method = "exact: critically damped closed form, suprema in arb" + (
            "" if dt is None else f"; RK4 at dt = {float(dt):g}: step-matrix powers, exact")
        env = PushEnvelope(tau_q, method, pairs, dt=None if dt is None else float(dt))
    else:
        if transformation is None or not transformation.certified:
            raise ValueError("not critically damped, and no transformation certificate given")
        g = Fraction(math.nextafter(math.sqrt(transformation.cond), math.inf))
        env = PushEnvelope(tau_q, "contraction: sqrt(cond M) of the transformation system's "
                           "certificate, its rate", [(Fraction(transformation.rate), g, g)])
    for frac in RECOVERY_FRACTIONS:
        times = [_recovery_time(gy, r, frac) for r, _, gy in env.pairs if r > 0]
        if times:
            env.recovery[frac] = min(times)
    return env


def _taylor4(z: Fraction) -> tuple[Fraction, Fraction]:
    """(T4(z), T4'(z)) for RK4's stability polynomial ``T4 = 1 + z + z^2/2 + z^3/6 + z^4/24``."""
    return (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24, 1 + z + z**2 / 2 + z**3 / 6)


def _rk4_gains(lam: Fraction, h: Fraction, r: Fraction) -> tuple[Fraction, Fraction] | None:
    """Suprema over k >= 0 of RK4's ``|phi11_k| e^{r k h}`` and ``tau |phi12_k| e^{r k h}``
    (module docstring), rounded up; None when ``q = rho e^{r h} >= 1``."""
    t4, d4 = _taylor4(-lam * h)
    rho, sigma = t4, h * d4
    if not 0 < rho < 1:
        return None
    q = arb(_q(rho)) * arb(_q(r * h)).exp()
    if not q < 1:  # arb: certainly below 1
        return None
    beta = sigma * lam / rho
    lnq = float((q.mid()).log())

    def around(k_real):
        if not math.isfinite(k_real) or k_real < 0:
            return [0]
        k = int(k_real)
        return [j for j in range(k - 1, k + 3) if j >= 0]

    ks_y = {0, *around(-1 / lnq - (1 / float(beta) if beta != 0 else 0.0))}
    gy = max(_upper(abs(q**k * (1 + k * arb(_q(beta)))) if k else arb(1)) for k in ks_y)
    ks_z = {0, *around(-1 / lnq)}
    gz = max(_upper(abs(arb(_q(sigma / rho))) * k * q**k) if k else Fraction(0)
             for k in ks_z)
    return gy, gz


def _recovery_time(gain: Fraction, rate: Fraction, frac: Fraction) -> float:
    """Seconds after which ``gain e^{-rate t} <= frac``, rounded up (0 if it holds at once)."""
    x = arb(_q(gain / frac)).log() / arb(_q(rate))
    return max(0.0, float_above(Fraction(_upper(x))))


def _q(x: Fraction) -> str:
    return f"{x.numerator}/{x.denominator}"


def _upper(x: arb) -> Fraction:
    """A rational >= every point of the ball x."""
    return Fraction(math.nextafter(float(x.mid() + x.rad()), math.inf))

