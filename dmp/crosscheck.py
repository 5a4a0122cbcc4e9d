"""Monolithic cross-check: prove a small composition as ONE system, with the general verifier.

`dmp.certify` proves a composition from its parts by the combination theorems. This
module proves the same motion again without them: `contraction.verify` (LMI search,
interval branch and bound, exact re-check) on the whole composed system, and compares.
Agreement is evidence that the composition theorems and their bookkeeping are right;
it is not part of any certificate.

The system proven is `dmp.compose.build(node, form="interval")`: the same dynamics as
the rolled-out graph, written for intervals (features without the max shift; each
oscillator in polar coordinates, its radius a state in the coordinate v = 1/r^2 and its
angle a clock). What the proof covers:

- (y, z): everything. The Jacobian does not depend on (y, z) (checked symbolically),
  so a proof on the slice (y, z) = 0 holds at every (y, z).
- discrete phases: s in [0, 1] (forward invariant).
- oscillator radii: the annulus the composition proved (or the default one), as a box
  of v = 1/r^2.
- time: t in [0, t_end + P], with t_end the last window edge or delayed start and P
  the common oscillator period (0 without oscillators). Past t_end every activation
  and start switch is constant (windows are clamped smoothsteps), and the angle
  clock repeats with period P, so this interval covers every t >= 0.

Two oscillators of the same period keep their phase difference; the clock covers the
phase pairs on that relation (the ones the motion visits), not the whole torus the
composition's certificate covers. Oscillators of different periods are not supported.

Agreement means, all of: the composition's own block metric proves the composed rate
on the whole system (re-proven here by intervals, without the theorems, to within half
of `rel_tol`: intervals approach a rate that is an infimum over the region from below);
the general verifier, searching its own metric, proves contraction of the whole system;
and the composed rate is at most the sampled spectral bound ``min_x -max Re eig J(x)``
of the interval form, which no constant metric of that system can beat.

The composition's certificate is stated in these same coordinates (an oscillator's
phase state is v = 1/r^2, its angle a clock), so its metric applies unchanged. What
the cross-check cannot test for oscillators is the zero coupling itself: it is built
into the interval form (the forcing reads the clock). `dmp.certify` and the checker
check it on the rolled-out graph (`dmp.structure.structure_checks`: the forcing reads
each oscillator only through its unit vector).

Tightness is reported next to it: the composition claims ``rate_fraction`` times its
slowest part's rate (all of it when no discrete phase couples in), and no metric of
the whole beats that part, so a monolithic rate above ``composed / rate_fraction``
(plus a tolerance) means a part's certificate is conservative.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np

from contraction.certificate import Certificate
from contraction.fixed_metric import certify_fixed_metric
from contraction.region import Box
from dmp.combine import Modulated, Sequence, as_node
from dmp.compose import build, has_retimed_leaf
from dmp.options import Options, annulus_of
from dmp.structure import radius_coordinate


@dataclass
class CrossCheck:
    """Outcome of `monolithic_crosscheck`.

    agrees : the composed metric, the monolithic search and the spectral bound all
        confirm the composed rate (see module)
    tight : the monolithic rate is at most composed / rate_fraction (+ tolerance)
    composed : the composition's certificate (`dmp.certify.certify`)
    monolithic : the general verifier's certificate on the whole system (or None)
    spectral_bound : sampled ``min_x -max Re eig J(x)`` (evidence, float)
    reason : why not, when it does not agree
    seconds : wall time of the monolithic proof
    covers : what the monolithic proof's region means for the motion
    """

    agrees: bool
    composed: Certificate
    monolithic: Certificate | None
    spectral_bound: float | None
    reason: str = ""
    seconds: float = 0.0
    covers: list = field(default_factory=list)
    composed_metric_rate: Fraction | None = None
    tight: bool = False

    @property
    def ratio(self) -> float | None:
        """Monolithic rate over composed rate."""
        ok = self.monolithic is not None and self.monolithic.certified and self.composed.rate
        return float(self.monolithic.rate / self.composed.rate) if ok else None


def interval_form_metric(composed: Certificate, dsys) -> list[list[Fraction]] | None:
    """The composition's block metric in the states of the interval form.

    The certificate is stated in the interval form's own coordinates (y, z, s_j, r_k),
    in the same order, so this is its metric; None without one of that size.
    """
    m = composed.metric
    if not composed.certified or not m or len(m) != dsys.system.n:
        return None
    return [[Fraction(v) for v in row] for row in m]


def switch_times(node, start: float = 0.0) -> list[float]:
    """Absolute times at which an activation or a delayed start switches, as in
    `dmp.compose.build` (window edges of sequences, starts of leaves)."""
    start = start + node.t_offset
    if isinstance(node, Modulated):
        return [start] if start > 0 else []
    out = []
    if isinstance(node, Sequence):
        for nd, off, win in zip(node.nodes, node.t_offsets, node.windows, strict=True):
            out += [start + v for v in win if math.isfinite(v)]
            out += switch_times(nd.shifted(off), start)
    else:
        for nd in node.nodes:
            out += switch_times(nd, start)
    return out


def _region(dsys, composed: Certificate, opts: Options):
    """Box over the interval-form states: (y, z) = 0, s in [0, 1], v = 1/r^2 over the
    radius' annulus."""
    n2 = 2 * dsys.n_dims
    lo, hi = [0.0] * n2, [0.0] * n2
    annuli = [p.get("annulus") for p in (composed.region or {}).get("phases", [])
              if isinstance(p, dict) and "annulus" in p] if composed.certified else []
    k = 0
    for _label, leaf, _sl, _start in dsys.leaves:
        p = leaf.primitive
        if p.kind == "discrete":
            lo.append(0.0)
            hi.append(1.0)
        else:
            a = annuli[k] if k < len(annuli) else annulus_of(opts.annulus, p.gamma)
            k += 1
            v_lo, v_hi = radius_coordinate(*a)
            lo.append(v_lo)
            hi.append(v_hi)
    return Box(tuple(lo), tuple(hi))


def _t_range(node, dsys):
    """(t_range or None, reason-if-unsupported)."""
    periods = {2 * math.pi * lf.primitive.tau * lf.time_scale
               for _, lf, _, _ in dsys.leaves if lf.primitive.kind == "rhythmic"}
    if len(periods) > 1:
        return None, (f"oscillators of different periods {sorted(periods)}: one clock "
                      "cannot cover their phases")
    period = periods.pop() if periods else 0.0
    t_end = max(switch_times(node), default=0.0)
    if dsys.system.is_autonomous:
        return None, ""
    return (0.0, t_end + period), ""


def _claimed_fraction(composed: Certificate, opts: Options) -> Fraction:
    """The fraction of its slowest part's rate a composition claims: all of it without
    coupling (`contraction.compose.hierarchical_combination`), else `rate_fraction`."""
    k = (composed.extra or {}).get("coupling_bound")
    return Fraction(1) if k is not None and Fraction(k) == 0 else Fraction(opts.rate_fraction)


def spectral_bound(system, region: Box, t_range=None, n: int = 400, seed: int = 0) -> float:
    """Sampled ``min -max Re eig J``: no constant metric proves a higher rate there."""
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(region.lower, float), np.asarray(region.upper, float)
    jf = system.jacobian_function()
    best = math.inf
    for _ in range(n):
        x = lo + (hi - lo) * rng.random(lo.size)
        t = 0.0 if t_range is None else t_range[0] + (t_range[1] - t_range[0]) * rng.random()
        j = np.array(jf(t, x))
        if np.all(np.isfinite(j)):
            best = min(best, float(-np.max(np.linalg.eigvals(j).real)))
    return best


def default_budget(node) -> int:
    """Cell evaluations a cross-check gets unless told: its interval proofs refine the
    phases' cells, whose count grows with the sharpness of the basis (docs/certify.md:
    one letter at N = 10 needs about 4 000, at N = 50 about 16 000)."""
    n = max((leaf.primitive.n_basis for leaf in node.leaves()), default=10)
    return 4000 if n <= 10 else 16000 if n <= 50 else 32000


def beyond(node) -> str | None:
    """Why the monolithic proof of `node` is out of reach, said before it starts, or None.

    Its interval proofs refine a grid over the discrete phases (and time, with an
    oscillator), whose cells multiply with each phase and grow with the sharpness of the
    basis: measured (docs/certify.md), one letter at N = 50 needs 16 000 cell
    evaluations (minutes), two phases at N = 5 need 8 000, at N = 10 more than 12 000.
    """
    leaves = list(node.leaves())
    if has_retimed_leaf(node):
        return ("leaves of different tau (time scales or demo durations) run their own "
                "transformation systems (dmp.compose.retiming), which the interval form of the "
                "monolithic proof does not write")
    discrete = [leaf for leaf in leaves if leaf.primitive.kind == "discrete"]
    n = max((leaf.primitive.n_basis for leaf in discrete), default=0)
    coupled = len(discrete) + (1 if len(leaves) > len(discrete) and discrete else 0)
    if coupled >= 2 and n > 10:
        return (f"{len(discrete)} discrete phase(s)" + (" and an oscillator's clock" if
                len(leaves) > len(discrete) else "") + f" at N = {n} basis functions: the "
                "monolithic proof refines a grid over all of them, whose cell count is the "
                "product of theirs (two phases at N = 10 already need more than 12 000 cell "
                "evaluations); the cross-check is evidence for small compositions "
                "(N <= 10 for two phases; docs/certify.md)")
    return None


def monolithic_crosscheck(node, opts: Options | None = None, *, composed=None,
                          max_primitives: int = 3, budget: int | None = None,
                          rel_tol: float = 0.02, progress=None) -> CrossCheck:
    """Prove `node` as one system with `contraction.verify` and compare with the composition.

    Parameters
    ----------
    node : Modulated, Parallel or Sequence
    opts : Options, optional
    composed : Certificate, optional
        The composition's certificate (computed when not given).
    max_primitives : int
        Larger trees are refused: the monolithic cost grows steeply with the number of
        phases (see docs/performance.md), which is why composition exists.
    budget : int, optional
        Cell evaluations of each interval proof (default `default_budget`); a proof that
        spends it says so, with the budget to try.
    rel_tol : float
        Relative slack of the tightness comparison; half of it for the interval re-proof
        of the composed rate.

    Returns
    -------
    CrossCheck
    """
    from contraction.verify import verify
    from dmp.certify import certify

    opts = opts or Options()
    node = as_node(node, "monolithic_crosscheck")
    budget = default_budget(node) if budget is None else int(budget)
    leaves = list(node.leaves())
    if composed is None:
        composed = certify(node, opts)
    if len(leaves) > max_primitives:
        return CrossCheck(False, composed, None, None,
                          f"{len(leaves)} primitives > max_primitives = {max_primitives}")
    why = beyond(node)
    if why is not None:
        return CrossCheck(False, composed, None, None, f"beyond the cross-check: {why}")
    dsys = build(node, form="interval")
    sysm = dsys.system
    yz = sysm.x[: 2 * dsys.n_dims]
    if ca.depends_on(sysm.jacobian(), yz):
        return CrossCheck(False, composed, None, None,
                          "the Jacobian depends on (y, z): the slice (y, z) = 0 is not enough")
    t_range, why = _t_range(node, dsys)
    if why:
        return CrossCheck(False, composed, None, None, why)
    region = _region(dsys, composed, opts)
    covers = ["(y, z): all (the Jacobian does not depend on them; checked symbolically)",
              *(f"{nm} in [{a:g}, {b:g}]" for nm, a, b in
                zip(sysm.names[2 * dsys.n_dims:], region.lower[2 * dsys.n_dims:],
                    region.upper[2 * dsys.n_dims:], strict=True))]
    if t_range is not None:
        covers.append(f"t in [{t_range[0]:g}, {t_range[1]:g}]: every t >= 0 (constant "
                      "switches after the last edge, periodic clock)")
    # the composition's own metric and rate, re-proven on the whole system by intervals
    m_int = interval_form_metric(composed, dsys)
    given = None
    if m_int is not None:
        res, _ = certify_fixed_metric(sysm, region, m_int, "contraction", t_range=t_range,
                                      budget=budget, target=Fraction(composed.rate))
        given = res.bound
    t0 = time.perf_counter()
    mono = verify(sysm, region, "contraction", method="constant", t_range=t_range,
                  budget=budget, progress=progress)
    seconds = time.perf_counter() - t0
    spec = spectral_bound(sysm, region, t_range)
    out = CrossCheck(False, composed, mono, spec, seconds=seconds, covers=covers,
                     composed_metric_rate=given)
    if not composed.certified:
        out.reason = f"the composition is not certified: {composed.reason}"
    elif given is None or given < Fraction(composed.rate) * (1 - Fraction(rel_tol) / 2):
        out.reason = ("the composition's metric does not prove its rate on the whole "
                      f"system within budget {budget} (interval bound "
                      f"{None if given is None else float(given)}): try a larger "
                      "--cross-check-budget")
    elif not mono.certified:
        out.reason = (f"the monolithic proof failed within budget {budget}: {mono.reason} "
                      "(a larger --cross-check-budget may prove it)")
    elif float(composed.rate) > spec * (1 + 1e-9):
        out.reason = (f"composed rate {float(composed.rate):.6g} exceeds the sampled "
                      f"spectral bound {spec:.6g}: the composition claims too much")
    else:
        out.agrees = True
    if composed.certified and mono.certified:
        limit = Fraction(composed.rate) / _claimed_fraction(composed, opts) * \
            (1 + Fraction(rel_tol))
        out.tight = Fraction(mono.rate) <= limit
    return out


__all__ = ["CrossCheck", "beyond", "default_budget", "monolithic_crosscheck", "spectral_bound",
           "switch_times"]
