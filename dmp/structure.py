"""Structural facts of a built composition that the combination theorems rely on.

Checked on the CasADi graph itself, symbolically: no solver, no search. Used by
`dmp.certify` before it combines certificates and by the independent checker.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import casadi as ca
import numpy as np

from contraction.as_written import exact_jacobian
from contraction.system import System
from dmp.canonical import hopf_rate


@dataclass
class Structure:
    """Facts read off the built graph, exactly.

    checks : what was verified (for the certificate)
    A : the constant (y, z) Jacobian block, exactly (the Jacobian of the proven
        one-dimensional system's graph with its float constants unfolded)
    discrete_rates : leaf label -> ``-d(ds/dt)/ds`` (exact rational of the graph's float)
    own_A : leaf label -> the constant Jacobian block of a re-timed leaf's own
        transformation system (`dmp.compose.retiming`), exactly, as A
    """

    checks: list
    A: list
    discrete_rates: dict
    own_A: dict = None  # label -> a re-timed leaf's own transformation block, exactly


def transformation_1d(alpha_z: float, beta_z: float, tau: float) -> System:
    """One dimension of the transformation system, built with the same operations as
    the composed graph so that its Jacobian entries are the same floats."""
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    u = ca.SX.sym("u")  # an input term, as in the composed graph, then set to zero
    f = ca.vertcat(x[1] / tau, (-alpha_z * beta_z * x[0] - alpha_z * x[1] + u) / tau)
    f = ca.substitute(f, u, ca.SX(0))
    return System(x=x, f=f, t=t, names=("y", "z"))


def structure_checks(dsys) -> Structure | str:
    """Check, on the built graph itself, the structure the theorems rely on.

    Exact (symbolic) checks: the (y, z) block of the Jacobian is constant and equal,
    float for float, to ``I_n (x)`` the Jacobian of `transformation_1d` (the system
    whose contraction is proven); no canonical state depends on y, z or on another
    leaf's canonical state (a hierarchy of independent phases); every discrete phase
    has a constant Jacobian, every oscillator is identical to the proven Hopf form.
    Returns the facts, or the reason it fails.
    """
    sysm = dsys.system
    n = dsys.n_dims
    fn = ca.Function("f", [sysm.x, sysm.t], [sysm.f])
    if any(fn.instruction_id(k) == ca.OP_CONST
           and not np.isfinite(fn.instruction_constant(k)) for k in range(fn.n_instructions())):
        return "the vector field holds a non-finite constant (an input beyond the float range)"
    J = sysm.jacobian()
    yz = slice(0, 2 * n)
    A = _transformation_block(J, yz, n, dsys.alpha_z, dsys.beta_z, dsys.tau)
    if isinstance(A, str):
        return A
    own_A, own_slices = {}, [own[0] for own in dsys.retimed.values()]
    for label, (sl, tau_l, _coef) in dsys.retimed.items():
        leaf = next(lf for lab, lf, *_ in dsys.leaves if lab == label)
        a_l = _transformation_block(J, sl, n, leaf.primitive.alpha_z, leaf.primitive.beta_z,
                                    tau_l)
        if isinstance(a_l, str):
            return f"leaf {label}'s own transformation system: {a_l}"
        own_A[label] = a_l
        phase_sl = next(psl for lab, _, psl, _ in dsys.leaves if lab == label)
        others = [yz] + [o for o in own_slices if o != sl] + \
            [psl for lab, _, psl, _ in dsys.leaves if lab != label]
        for o in others:
            if ca.depends_on(sysm.f[sl], sysm.x[o]):
                return (f"leaf {label}'s own transformation system reads a state other than "
                        "its own and its phase")
        # what the shared system reads of it enters linearly: a Jacobian free of the state
        if ca.depends_on(J[yz, sl], sysm.x):
            return f"the shared system reads leaf {label}'s own transformation nonlinearly"
        if phase_sl.start != sl.stop:  # the certificate's block order
            return f"leaf {label}'s own transformation states do not precede its phase"
    rates = {}
    for label, leaf, sl, _start in dsys.leaves:
        rows = J[sl, :]
        for lab2, _, sl2, _ in dsys.leaves:
            if lab2 != label and ca.depends_on(sysm.f[sl], sysm.x[sl2]):
                return f"canonical system {label} depends on {lab2}"
        if ca.depends_on(sysm.f[sl], sysm.x[yz]) or \
                any(ca.depends_on(sysm.f[sl], sysm.x[o]) for o in own_slices):
            return f"canonical system {label} depends on the transformation state"
        prim = leaf.primitive
        if prim.kind == "rhythmic":
            want_f = hopf_rate(sysm.x[sl], prim.gamma, prim.tau * leaf.time_scale)
            if not all(ca.is_equal(sysm.f[sl][i], want_f[i], 32) for i in range(2)):
                return f"oscillator {label} is not the Andronov-Hopf form that was proven"
            why = _reads_angle_only(dsys, label, sl)
            if why:
                return why
        else:
            d = rows[:, sl]
            if not d.is_constant() or not float(ca.DM(d)) < 0:
                return f"discrete phase {label} has no constant negative Jacobian"
            # exactly, from the phase's own graph with its constants unfolded: CasADi's
            # Jacobian rounds alpha_s/(tau k) once more than the system computes it
            phase = System(x=sysm.x[sl], f=sysm.f[sl], t=sysm.t, names=(label,))
            exact = exact_jacobian(phase)
            if exact is None or not exact[0][0] < 0:
                return f"discrete phase {label} has no exact constant negative Jacobian"
            rates[label] = -exact[0][0]
    checks = ["graph structure (exact, symbolic): constant transformation block equal, float "
              "for float, to the proven system; canonical systems depend only on their own "
              "state (and t)",
              "discrete phases: constant Jacobian on the built graph (its exact value, with "
              "the graph's constants unfolded, is the rate)",
              "rhythmic phases: graph identical (casadi.is_equal) to the proven Hopf "
              "form; the rest of the system reads each oscillator only through its unit "
              "vector (x1, x2)/r (graph identical to it), which does not change with the "
              "radius: zero coupling from the radius"]
    if own_A:
        checks.append(f"{len(own_A)} re-timed leaf(s): own transformation block constant and "
                      "equal, float for float, to the proven system at its tau; it reads only "
                      "its own state and its phase; the shared system reads it linearly")
    return Structure(checks, A, rates, own_A)


def _transformation_block(J, sl, n, alpha_z, beta_z, tau):
    """The exact constant Jacobian block ``J[sl, sl]`` of a transformation system, if it is,
    float for float, ``I_n (x)`` the Jacobian of `transformation_1d`; else why not."""
    Jyz = J[sl, sl]
    if not Jyz.is_constant():
        return "the transformation block of the Jacobian is not constant"
    one_d = transformation_1d(alpha_z, beta_z, tau)
    one = one_d.jacobian()
    if not one.is_constant():
        return "the one-dimensional transformation system is not linear"
    # exactly, from the graph with its constants unfolded (CasADi's Jacobian holds
    # alpha_z beta_z / tau rounded once more than the system computes it)
    a1_exact = exact_jacobian(one_d)
    if a1_exact is None:
        return "the one-dimensional transformation system has no exact Jacobian"
    a1 = np.asarray(ca.DM(one))
    got = np.asarray(ca.DM(Jyz))
    want = np.zeros((2 * n, 2 * n))
    for d in range(n):
        for i in range(2):
            for j in range(2):
                want[i * n + d, j * n + d] = a1[i, j]
    if not np.array_equal(got, want):
        return "the transformation block differs from the proven one-dimensional system"
    A = [[Fraction(0)] * (2 * n) for _ in range(2 * n)]
    for d in range(n):
        for i in range(2):
            for j in range(2):
                A[i * n + d][j * n + d] = a1_exact[i][j]
    return A


def _reads_angle_only(dsys, label, sl) -> str | None:
    """None if every state's rate but the oscillator's own reads its state (x1, x2) only
    through ``(x1, x2)/sqrt(x1^2 + x2^2)``; else why not.

    Checked on the rolled-out graph's construction (`dmp.compose.build`): the vector
    field before substituting the unit vector must not depend on (x1, x2) outside the
    oscillator's own rows, and the substituted expression must be, node for node, the
    unit vector written here independently (degree-0 homogeneous: the coupling from the
    radius is zero, whatever the weights, modulation and windows).
    """
    reads = [a for a in dsys.angle_reads if a[0] == label]
    f_pre, x = dsys.unsubstituted, dsys.system.x
    if len(reads) != 1 or f_pre is None:
        return f"oscillator {label}: the forcing is not built on its unit vector"
    _, sym, definition = reads[0]
    x1, x2 = x[sl][0], x[sl][1]
    r = ca.sqrt(x1**2 + x2**2)
    want = ca.vertcat(x1 / r, x2 / r)
    if sym.numel() != 2 or not all(ca.is_equal(definition[i], want[i], 16) for i in range(2)):
        return f"oscillator {label}: the forcing reads something else than (x1, x2)/r"
    if ca.depends_on(dsys.system.f, sym):
        return f"oscillator {label}: the unit-vector symbols were not substituted"
    for i in range(f_pre.numel()):
        if not sl.start <= i < sl.stop and ca.depends_on(f_pre[i], x[sl]):
            return (f"state {dsys.system.names[i]} reads oscillator {label} other than "
                    "through its unit vector")
    return None


def hopf_radial_rate(gamma: float, r_in: float, r_out: float) -> tuple[Fraction, list[str]]:
    """Exact contraction rate of the oscillator's radius on ``[r_in, r_out]``, and why.

    In polar coordinates the Andronov-Hopf form of `dmp.canonical.hopf_rate` is
    ``dr/dt = r (g - r^2)``, ``dtheta/dt = 1/(tau k)`` with ``g`` the float ``gamma**2``
    the graph uses. The angle's rate depends on no state, so the angle is a clock. The
    radius is written in the coordinate ``v = 1/r^2`` (the Bernoulli substitution), in
    which it is linear: ``dv/dt = -2 r^-3 dr/dt = 2 - 2 g v``, Jacobian ``-2 g`` for every
    r > 0. With metric 1 on v (the metric ``4 r^-6`` on r) it contracts at ``2 g``,
    exactly and on any annulus; no radial metric does better, since at the cycle r = gamma
    the flow vanishes and every metric's rate is ``-(g - 3 gamma^2) = 2 g`` there
    (docs/certify.md, "Oscillators"). The annulus is the region stated; it is forward
    invariant when ``0 < r_in^2 < g < r_out^2`` (dr/dt > 0 at r_in, < 0 at r_out).
    Returns (rate, checks); the rate is 0 when the annulus is not one around the cycle.
    """
    g = Fraction(float(gamma) ** 2)
    lo, hi = Fraction(float(r_in)), Fraction(float(r_out))
    if not (0 < lo and lo * lo < g < hi * hi):
        return Fraction(0), [f"annulus [{r_in:g}, {r_out:g}] does not contain the limit "
                             f"cycle r = {gamma:g} strictly inside, with r_in > 0"]
    rate = 2 * g
    return rate, ["polar form: dr/dt = r (gamma^2 - r^2), dtheta/dt = 1/(tau k) (the angle "
                  "is a clock: its rate depends on no state)",
                  "radius coordinate v = 1/r^2: dv/dt = 2 - 2 gamma^2 v, Jacobian "
                  f"-2 gamma^2 = -{float(rate):.6g} for every r > 0, exact (rationals)",
                  "annulus forward invariant: 0 < r_in^2 < gamma^2 < r_out^2, exact"]


def radius_coordinate(r_in: float, r_out: float) -> list[float]:
    """The box of ``v = 1/r^2`` over the annulus ``[r_in, r_out]``, rounded outward."""
    import math

    lo, hi = 1 / Fraction(float(r_out)) ** 2, 1 / Fraction(float(r_in)) ** 2
    a, b = float(lo), float(hi)  # nearest; then step outward if rounding went inward
    if Fraction(a) > lo:
        a = math.nextafter(a, 0.0)
    if Fraction(b) < hi:
        b = math.nextafter(b, math.inf)
    return [a, b]


OSCILLATOR_METHOD = "exact:inverse-square-radius"


def oscillator_region(label: str, r_in: float, r_out: float) -> dict:
    """What an oscillator's certificate covers: its radius in the annulus, written as the
    state ``v = 1/r^2`` (the coordinate of its metric), its angle a clock."""
    return {"annulus": [r_in, r_out], "states": [f"{label}.v"], "coordinate": "v = 1/r^2",
            "box": [radius_coordinate(r_in, r_out)], "clock": f"{label}.theta"}


def node_region(phases) -> dict:
    """The region a composition node's certificate covers: (y, z) anywhere (the system
    is linear there), each canonical state in its own region."""
    return {"transformation": "all (y, z): linear", "phases": [p.region for p in phases]}
