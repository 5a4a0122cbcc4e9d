"""Certificates for primitives and their combinations, by composition (paper Sec. IV-V).

A composition is one transformation system driven by the phases of its leaves:

    d(y, z)/dt = A (y, z) + B u(t, phases),     d(phase_j)/dt = g_j(phase_j, t)

so the whole system is a hierarchy (phases drive the transformation system). We
prove each part once and combine:

- transformation system: linear, constant metric with the best rate under a bound
  on cond(M) (`contraction.prove.prove_contraction`, exact re-check);
- discrete phase: ``tau k ds = -alpha_s s`` (or the hold form before a delayed
  start), Jacobian ``-alpha_s/(tau k)`` for all s and t: rate ``alpha_s/(tau k)``
  exactly, metric 1, on [0, 1] which is forward invariant;
- rhythmic phase: the Andronov-Hopf oscillator in polar coordinates, its angle a
  clock (its rate ``1/(tau k)`` depends on no state) and its radius, in the coordinate
  ``v = 1/r^2``, linear and contracting at ``2 gamma^2`` on an annulus ``[r_in, r_out]``,
  exactly (transverse contraction: the certificate is stated in the coordinates
  (y, z, s_j, v_k), for every value of the oscillator angles);
- coupling: a rigorous bound of ``||dF/ds||`` for a discrete phase (`dmp.coupling`),
  times the modulation scale and the weights (parallel) or the activation bound 1
  (sequence: activations lie in [0, 1] for all t); zero for an oscillator, whose
  forcing reads it only through its unit vector ``(x1, x2)/r`` (checked on the
  rolled-out graph, `dmp.structure.structure_checks`);
- the phases are independent of each other (block-diagonal), and the hierarchical
  combination builds the explicit block metric and its rate.
"""

from __future__ import annotations

import time
from fractions import Fraction
from functools import lru_cache

import numpy as np

from contraction import compose
from contraction.certificate import CERTIFIED, NOT_CERTIFIED, Certificate
from contraction.errors import BeyondRange, InputError
from contraction.exact import sqrt_up
from contraction.region import Box
from dmp import cache
from dmp.combine import Modulated, Parallel, Sequence, as_node
from dmp.compose import build, shared_constants, transformation_tau
from dmp.coupling import discrete_coupling_bound, retimed_coupling, rotation_norm_bound
from dmp.options import Options, annulus_of
from dmp.structure import (
    OSCILLATOR_METHOD,
    hopf_radial_rate,
    node_region,
    oscillator_region,
    structure_checks,
    transformation_1d,
)


def _fraction(v: float) -> Fraction:
    return Fraction(float(v))


@lru_cache(maxsize=64)
def transformation_certificate(alpha_z: float, beta_z: float, tau: float, n: int,
                               cond_bound: float) -> Certificate:
    """Contraction of ``tau dy = z, tau dz = -alpha_z beta_z y - alpha_z z (+ input)``.

    Proven on one dimension (2 states) and extended exactly to n decoupled
    dimensions with the metric ``I_n (x) M`` (same rate, same cond).

    The Jacobian scales with 1/tau, so a metric searched once for (alpha_z, beta_z,
    cond_bound) serves every tau: its rate at tau = 1 divided by tau is proposed and
    decided exactly (rational LDL^T on the exact Jacobian of this tau's graph), its
    cond recomputed exactly. The search (an LMI and interval proof, with the SDP
    solver) runs only when nothing proposed holds; what it finds is kept, on disk too,
    as a proposal (never believed: decided again every time).
    """
    one = transformation_1d(alpha_z, beta_z, tau)
    proposal = _scaled_proposal(alpha_z, beta_z, cond_bound)
    cert = _exactly(one, proposal, tau, cond_bound) if proposal is not None else None
    if cert is None:
        from contraction.prove import prove_contraction  # the SDP solver: only here

        cert = prove_contraction(one, Box((-1.0, -1.0), (1.0, 1.0)), cond_bound=cond_bound)
        if not cert.certified:
            return cert
        _keep_proposal(alpha_z, beta_z, cond_bound, cert.metric, Fraction(cert.rate) *
                       _fraction(tau))
    m2 = [[Fraction(v) for v in row] for row in cert.metric]
    # state order of the composed system is (y_1..y_n, z_1..z_n)
    m = [[Fraction(0)] * (2 * n) for _ in range(2 * n)]
    for d in range(n):
        for i in range(2):
            for j in range(2):
                m[i * n + d][j * n + d] = m2[i][j]
    out = Certificate(property="contraction", status=CERTIFIED, rate=cert.rate, metric=m,
                      cond=cert.cond, region={"states": "all (y, z): the system is linear"},
                      method=cert.method, checks=cert.checks + [
                          f"extended to {n} decoupled dimensions: metric I_{n} (x) M, exact"],
                      timings=cert.timings, children=[cert],
                      extra={"label": "transformation system", "alpha_z": alpha_z,
                             "beta_z": beta_z, "tau": tau})
    return out


def _proposal_key(alpha_z, beta_z, cond_bound) -> str:
    return (f"{float(alpha_z)!r}|{float(beta_z)!r}|{float(cond_bound)!r}|"
            f"{cache.code_version('contraction.prove', 'contraction.lmi')}")


_proposals: dict = {}


def _scaled_proposal(alpha_z, beta_z, cond_bound):
    """(metric, rate at tau = 1) found before for these gains, or None."""
    key = _proposal_key(alpha_z, beta_z, cond_bound)
    if key not in _proposals:
        hit = cache.get("transformation", key)
        try:
            _proposals[key] = None if hit is None else (
                [[Fraction(v) for v in row] for row in hit["metric"]], Fraction(hit["rate"]))
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            _proposals[key] = None  # an unreadable entry is a miss
    return _proposals[key]


def _keep_proposal(alpha_z, beta_z, cond_bound, metric, rate1: Fraction) -> None:
    key = _proposal_key(alpha_z, beta_z, cond_bound)
    m = [[Fraction(v) for v in row] for row in metric]
    _proposals[key] = (m, rate1)
    cache.put("transformation", key, {"metric": [[str(v) for v in row] for row in m],
                                      "rate": str(rate1)})


def _exactly(one, proposal, tau, cond_bound) -> Certificate | None:
    """The proposed metric at rate (rate at tau = 1) / tau, decided exactly on this tau's
    graph, or None when it does not hold (then the search runs)."""
    from contraction.as_written import exact_jacobian
    from contraction.exact import condition_bound, dyadic_above, is_positive_definite

    t0 = time.perf_counter()
    metric, rate1 = proposal
    A = exact_jacobian(one)
    if A is None or len(metric) != 2 or not is_positive_definite(metric):
        return None
    cond = condition_bound(metric)
    if cond is None or not cond <= cond_bound:
        return None
    rate = rate1 / _fraction(tau)
    for _ in range(3):  # the float Jacobian is A(1)/tau only to rounding: shave, retry
        rate = rate - dyadic_above(rate * Fraction(1, 2**30), 8)
        neg = [[-(sum(A[k][i] * metric[k][j] + metric[i][k] * A[k][j] for k in range(2))
                  + 2 * rate * metric[i][j]) for j in range(2)] for i in range(2)]
        if rate > 0 and is_positive_definite(neg):
            return Certificate(
                property="contraction", status=CERTIFIED, rate=rate, metric=metric,
                cond=cond, region={"states": "all (y, z): the system is linear"},
                method="exact:scaled-metric",
                checks=["metric of an earlier search for these gains (the Jacobian scales "
                        "with 1/tau), re-decided here",
                        "A^T M + M A + 2 rate M < 0 exactly (rational LDL^T, on the exact "
                        "Jacobian of this tau's graph)",
                        f"cond(M) <= {cond:.6g} from exact eigenvalue bounds"],
                timings={"exact_decision": time.perf_counter() - t0})
    return None


def discrete_phase_certificate(rate: Fraction, label: str) -> Certificate:
    """``ds/dt = -(alpha_s/(tau k)) (s - h(t))``, h in {0, 1}: metric 1 and, exactly, the rate
    read off the built graph (`dmp.structure.structure_checks`)."""
    return Certificate(property="contraction", status=CERTIFIED, rate=rate, metric=[[Fraction(1)]],
                       cond=1.0, region={"box": [[0.0, 1.0]], "states": [f"{label}.s"]},
                       method="exact:linear-scalar",
                       checks=["Jacobian -alpha_s/(tau k) is constant in s and t (before and "
                               "after a delayed start)", "metric 1, rate alpha_s/(tau k) exact",
                               "[0, 1] forward invariant: ds/dt >= 0 at s = 0, <= 0 at s = 1"],
                       extra={"label": label})


def rhythmic_phase_certificate(gamma: float, label: str, annulus=(0.8, 1.5)) -> Certificate:
    """Transverse contraction of the oscillator: its radius contracts, its angle is a clock.

    In polar coordinates (`dmp.structure.hopf_radial_rate`) the angle advances at
    ``1/(tau k)`` whatever the state, so the direction transverse to the limit cycle is
    the radius. In the coordinate ``v = 1/r^2`` it is linear and contracts with metric 1
    at ``2 gamma^2``, exactly, the best rate any radial metric proves. The rate depends
    neither on the period nor on the annulus ``annulus`` (fractions of gamma), which is
    the region stated and must lie around the cycle.
    """
    r_in, r_out = annulus_of(annulus, gamma)
    rate, checks = hopf_radial_rate(gamma, r_in, r_out)
    region = oscillator_region(label, r_in, r_out)
    if rate <= 0:
        return Certificate(property="transverse_contraction", status=NOT_CERTIFIED,
                           region=region, method=OSCILLATOR_METHOD,
                           reason=f"oscillator {label}: {checks[0]}")
    return Certificate(property="transverse_contraction", status=CERTIFIED, rate=rate,
                       metric=[[Fraction(1)]], cond=1.0, region=region,
                       method=OSCILLATOR_METHOD, checks=checks, extra={"label": label})


@lru_cache(maxsize=256)
def _coupling(prim_hash: str, weights_key: bytes, shape, alpha_s, cells) -> Fraction:
    code = cache.code_version("dmp.coupling", "dmp.basis", "contraction.exact",
                              "contraction.float_intervals")
    key = f"{prim_hash}|discrete|{alpha_s!r}|{cells}|{code}"
    hit = cache.get("coupling", key)
    if hit is not None:
        return Fraction(hit)
    w = np.frombuffer(weights_key).reshape(shape)
    b = discrete_coupling_bound(w, alpha_s, cells)
    cache.put("coupling", key, f"{b.numerator}/{b.denominator}")
    return b


def leaf_coupling(leaf: Modulated, opts: Options) -> Fraction:
    """Rigorous bound of ``||d(a R p)/dphase||_2 = a ||dF/dphase||_2``.

    Zero for a rhythmic leaf: in the certificate's coordinates its phase state is the
    radius, which the forcing does not read (`dmp.structure.structure_checks`).
    """
    p = leaf.primitive
    if p.kind == "rhythmic":
        return Fraction(0)
    w = np.ascontiguousarray(p.weights, float)
    b = _coupling(p.content_hash(), w.tobytes(), w.shape, p.alpha_s, opts.coupling_cells)
    return _fraction(leaf.scale) * rotation_norm_bound(leaf.rotation) * b


def certify(node, opts: Options | None = None, progress=None) -> Certificate:
    """Certificate tree for a combination node (or a single modulated primitive).

    Each node's certificate covers the transformation system driven by that
    node's leaves: the rate and block metric of the hierarchical combination, its
    children the certificates of the child nodes, its method the rule used.
    `progress`, if given, is called as ``progress(done, total, label)`` per primitive.
    """
    opts = opts or Options()
    node = as_node(node, "dmp.certify.certify")
    try:
        alpha_z, beta_z = shared_constants(node)
        dsys = build(node)
    except InputError as err:
        return Certificate(property="contraction", status=NOT_CERTIFIED, region={},
                           reason=f"precondition failed: {err.expected}",
                           method="theorem:preconditions")
    tau = transformation_tau(node)
    structure = structure_checks(dsys)
    if isinstance(structure, str):
        return Certificate(property="contraction", status=NOT_CERTIFIED, region={},
                           reason=f"structure: {structure}", method="theorem:preconditions")
    trans = transformation_certificate(alpha_z, beta_z, tau, node.n_dims, opts.cond_bound)
    if not trans.certified:
        return Certificate(property="contraction", status=NOT_CERTIFIED, region={},
                           reason=f"transformation system: {trans.reason}", children=[trans],
                           method="theorem:hierarchical_combination")
    total = sum(1 for _ in node.leaves())

    def tick(done, label):
        if progress is not None:
            progress(done, total, label)

    try:
        cert = _node(node, trans, tau, opts, iter(range(10**9)), tick,
                     structure.discrete_rates, dsys.retimed)
    except BeyondRange as err:
        return Certificate(property="contraction", status=NOT_CERTIFIED, region={},
                           reason=f"a bound of the proof is out of range: {err}",
                           children=[trans], method="theorem:hierarchical_combination")
    cert.checks = structure.checks + cert.checks
    return cert


def _node(node, trans, tau, opts, counter, tick, rates, retimed):
    """Certificate of `node`: the transformation system driven by its leaves."""
    if isinstance(node, Modulated):
        idx = next(counter)
        p = node.primitive
        label = f"{idx}:{p.name or p.kind}"
        if p.kind == "discrete":
            phase = discrete_phase_certificate(rates[label], label)
        else:
            phase = rhythmic_phase_certificate(p.gamma, label, opts.annulus)
        coupling = leaf_coupling(node, opts)
        tick(idx + 1, label)
        if label in retimed:
            return _retimed_leaf(node, label, phase, coupling, trans, tau, opts, retimed[label])
        return _combine(trans, [phase], [coupling], tau, opts, "primitive", label, [phase])
    if isinstance(node, Parallel):
        rule, factors = "theorem:parallel_combination", [Fraction(w) for w in node.weights]
    elif isinstance(node, Sequence):
        # activations are in [0, 1] at every t, whatever the windows and offsets
        # a sequence is a parallel combination whose weights are the activations sigma_i(t)
        rule = "theorem:time_varying_parallel_combination"
        factors = [Fraction(1)] * len(node.nodes)
    else:
        raise TypeError(type(node).__name__)
    kids = [_node(c, trans, tau, opts, counter, tick, rates, retimed) for c in node.nodes]
    phases, couplings = [], []
    for kid, f in zip(kids, factors, strict=True):
        if not kid.certified:
            return Certificate(property=kid.property, status=NOT_CERTIFIED, region={},
                               reason=kid.reason, children=kids, method=rule)
        phases.extend(kid.extra["phases"])
        couplings.extend(f * c for c in kid.extra["couplings"])
    return _combine(trans, phases, couplings, tau, opts, rule, rule.split(":")[1], kids)


def _retimed_leaf(leaf, label, phase, coupling, trans, tau, opts, own) -> Certificate:
    """A leaf with its own transformation system (tau_l): that system driven by its phase
    (the leaf's certificate as if alone), which drives the shared one (`retimed_coupling`)."""
    _sl, tau_l, coef = own
    p = leaf.primitive
    trans_l = transformation_certificate(p.alpha_z, p.beta_z, tau_l, leaf.n_dims,
                                         opts.cond_bound)
    if not trans_l.certified:
        return Certificate(property="contraction", status=NOT_CERTIFIED, region={},
                           reason=f"leaf {label}'s own transformation system: {trans_l.reason}",
                           children=[trans_l], method="retimed:hierarchical_combination")
    block = _combine(trans_l, [phase], [coupling], tau_l, opts, "primitive", label, [phase])
    if not block.certified:
        return block
    return _combine(trans, [block], [retimed_coupling(coupling, coef)], tau, opts, "retimed",
                    label, [block])


def _combine(trans, phases, couplings, tau, opts, method, label, children):
    """Hierarchical combination of the transformation system and these phases.

    The input enters ``dz/dt`` divided by tau; the coupling block is
    ``J12 = [c_1 B_1, c_2 B_2, ...] / tau`` and ``||J12|| <= sqrt(sum c_j^2 b_j^2) / tau``.
    """
    block = compose.independent_combination(phases)
    k2 = sum((c * c for c in couplings), Fraction(0)) / (_fraction(tau) ** 2)
    k = sqrt_up(k2)
    cert = compose.hierarchical_combination(trans, block, k, rate_fraction=opts.rate_fraction)
    leaf = method in ("primitive", "retimed")  # a leaf's node: the transformation system too
    cert.method = f"{method}:hierarchical_combination" if leaf else method
    cert.children = [trans, *children] if leaf else list(children)
    cert.extra.update({"label": label, "phases": phases, "couplings": couplings,
                       "coupling_bound": str(k)})
    cert.region = node_region(phases)
    cert.checks.insert(0, f"{len(phases)} canonical system(s), independent of each other")
    return cert
