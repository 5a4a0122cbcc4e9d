"""Sec. II-B-1 with time-varying weights, and Remark 2 with a transverse driven part.

- A DMP sequence's windows weight the inputs of one contracting transformation system,
  not vector fields: its certificate holds at every t, also in a gap where every
  activation is 0. Checked by rolling out two solutions and measuring their distance in
  the certificate's own metric and coordinates (y, z, s, 1/r^2), step by step.
- Remark 2 ("either part transverse contracting") is refused by
  `hierarchical_combination` when the driven part is the transverse one, with a
  counterexample rolled out: each part transverse contracting, the coupling bounded,
  and yet a continuum of distinct periodic orbits, so no solution approaches another's.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

import dmp
from contraction.compose import hierarchical_combination
from dmp.certify import certify, discrete_phase_certificate, rhythmic_phase_certificate
from dmp.combine import window
from dmp.integrate import cached_rollout_function

DT = 1e-3
WINDOWS = [(0.0, 0.0, 0.8, 1.0), (1.5, 1.8, math.inf, math.inf)]  # a gap on (1.0, 1.5)


@pytest.fixture(scope="module")
def gap(prims):
    node = dmp.sequence([prims["A"].modulate(), prims["circle"].modulate(scale=0.5)],
                        [0.0, 1.5], WINDOWS)
    cert = certify(node)
    assert cert.certified and cert.method == "theorem:time_varying_parallel_combination"
    return node, cert, dmp.build(node)


def roll(dsys, x0, k0, n_steps):
    """RK4 (the rollout's own step) from sample k0 (t = k0 DT): states (n_steps + 1, n)."""
    fn, _ = cached_rollout_function(dsys.system, DT, n_steps, compiled=False)
    times = (k0 + np.arange(n_steps)) * DT
    X = np.asarray(fn(x0, times.reshape(1, -1))).T
    return np.vstack([x0, X])


def certificate_coordinates(dsys, X):
    """(y, z, s_j, v_k = 1/r_k^2) from rolled-out states (the oscillators Cartesian)."""
    cols = [X[:, :2 * dsys.n_dims]]
    for _, leaf, sl, _ in dsys.leaves:
        if leaf.primitive.kind == "discrete":
            cols.append(X[:, sl])
        else:
            cols.append(1 / (X[:, sl.start] ** 2 + X[:, sl.start + 1] ** 2)[:, None])
    return np.hstack(cols)


def metric_distance(cert, dsys, Xa, Xb, yz_only=False):
    """|Xb - Xa| in the certificate's metric diag(M_T, c I), formed block by block (cond(M)
    is 1e15: one Cholesky factor of the whole would lose the small block)."""
    n2 = 2 * dsys.n_dims
    M = np.array([[float(v) for v in row] for row in cert.metric])
    D = certificate_coordinates(dsys, Xb) - certificate_coordinates(dsys, Xa)
    assert np.allclose(M[:n2, n2:], 0) and np.allclose(M[n2:, n2:], np.diag(np.diag(M)[n2:]))
    L = np.linalg.cholesky(M[:n2, :n2]).T
    d2 = np.linalg.norm(D[:, :n2] @ L.T, axis=1) ** 2
    if not yz_only:
        d2 = d2 + (D[:, n2:] ** 2 * np.diag(M)[n2:]).sum(axis=1)
    return np.sqrt(d2)


def step_rates(d, ok=None):
    """-d/dt log d from sample to sample (where both samples are `ok`, else nan)."""
    ok = d > 0 if ok is None else ok & (d > 0)
    both = ok[1:] & ok[:-1]
    out = np.full(d.size - 1, np.nan)
    out[both] = -np.log(d[1:][both] / d[:-1][both]) / DT
    return out


def test_a_window_gap_keeps_the_certified_rate(gap):
    """Positions (and velocities) perturbed just before the gap: the two solutions' phases
    are the same, their (y, z) distance in M_T shrinks at the transformation system's rate
    at every step, in the gap as where a window is open. Then every state perturbed (the
    letter's phase, the circle's radius too) from t = 0: the whole metric distance
    shrinks at the certificate's rate at every step."""
    node, cert, d = gap
    n_steps = 3000
    Xa = roll(d, d.x0, 0, n_steps)
    t = np.arange(n_steps + 1) * DT
    act = np.array([[window(tk, w) for w in WINDOWS] for tk in t])
    in_gap = act.sum(axis=1) == 0
    assert in_gap.sum() > 400 and t[in_gap].min() >= 1.0 and t[in_gap].max() <= 1.5
    rate_t = float(Fraction(cert.extra["rates"]["driven"]))

    k0 = 980  # t = 0.98: the letter's window closing, then the gap
    xb = Xa[k0].copy()
    xb[:2 * d.n_dims] += [5.0, -3.0, 40.0, 25.0]
    Xb = roll(d, xb, k0, n_steps - k0)
    dyz = metric_distance(cert, d, Xa[k0:], Xb, yz_only=True)
    assert np.array_equal(certificate_coordinates(d, Xb)[:, 2 * d.n_dims:],
                          certificate_coordinates(d, Xa[k0:])[:, 2 * d.n_dims:])
    r = step_rates(dyz, dyz > 1e-7 * dyz[0])  # far above the rounding floor (0 by t = 3)
    gap_steps = in_gap[k0 + 1:] & ~np.isnan(r)
    assert gap_steps.sum() > 300  # the gap is measured
    assert np.nanmin(r) >= rate_t * (1 - 1e-6) >= float(cert.rate)
    assert r[gap_steps].min() >= rate_t * (1 - 1e-6)
    print(f"(y, z) only: slowest step {np.nanmin(r):.6g}, in the gap {r[gap_steps].min():.6g} "
          f"({gap_steps.sum()} steps), certified {rate_t:.6g} (transformation) and "
          f"{float(cert.rate):.6g} (whole)")

    xb = d.x0.copy()
    xb[:2 * d.n_dims] += [5.0, -3.0, 40.0, 25.0]
    (_, _, s_sl, _), (_, _, c_sl, _) = d.leaves
    xb[s_sl] = 0.8  # the letter's phase, in [0, 1]
    xb[c_sl] *= 1.2  # the circle's radius, in its annulus, at the same angle
    Xb = roll(d, xb, 0, n_steps)
    dist = metric_distance(cert, d, Xa, Xb)
    r = step_rates(dist)
    assert r.min() >= float(cert.rate) and r[in_gap[1:]].min() >= float(cert.rate)
    assert dist[-1] <= math.exp(-float(cert.rate) * t[-1]) * dist[0]
    print(f"all perturbed: slowest step {r.min():.6g}, in the gap {r[in_gap[1:]].min():.6g}, "
          f"certified {float(cert.rate):.6g}")


def test_a_transverse_driven_part_is_refused(gap):
    """Remark 2 as cdmp applies it: a transverse driver (an oscillator driving the
    transformation system) is allowed; a transverse DRIVEN part is refused, with the
    reason, whatever the driver."""
    osc = rhythmic_phase_certificate(1.0, "driven oscillator")
    letter = discrete_phase_certificate(Fraction(1), "driver phase")
    for driver in (letter, rhythmic_phase_certificate(1.0, "driver oscillator")):
        got = hierarchical_combination(osc, driver, Fraction(1, 3))
        assert not got.certified
        assert got.reason == "the driven part must be contracting (not only transversally)"
    _, cert, _ = gap  # the other way round, as every DMP with a rhythmic leaf
    assert cert.certified and cert.property == "transverse_contraction"
    assert hierarchical_combination(letter, osc, Fraction(1, 3)).certified


def hopf_pair(x, k):
    """Driver p: Hopf, radius 1, angular speed 1. Driven q: for each fixed p a Hopf
    oscillator of radius sqrt(1 + k p_0), angular speed 1; coupling dq/dp = k q e_1^T."""
    p, q = x[..., :2], x[..., 2:]
    rot = lambda v: np.stack([-v[..., 1], v[..., 0]], axis=-1)  # noqa: E731
    dp = (1 - (p**2).sum(-1, keepdims=True)) * p + rot(p)
    dq = (1 + k * p[..., :1] - (q**2).sum(-1, keepdims=True)) * q + rot(q)
    return np.concatenate([dp, dq], axis=-1)


def rk4(x, h, n, k):
    out = [x]
    for _ in range(n):
        k1 = hopf_pair(x, k)
        k2 = hopf_pair(x + h / 2 * k1, k)
        k3 = hopf_pair(x + h / 2 * k2, k)
        k4 = hopf_pair(x + h * k3, k)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x)
    return np.array(out)


def test_remark2_with_a_transverse_driven_part_is_false():
    """The counterexample of docs/certify.md ("The rules"). Each part is transverse
    contracting (the driver; the driven one for every fixed driver state, cdmp's own
    oscillator certificate at radius sqrt(1 + k p_0)) and the coupling is bounded. But the
    driven part's phase is free: rotating q maps solutions to solutions, so every rotation
    angle gives its own periodic orbit, and a solution started eps away from another's
    orbit stays there. A transverse-contracting system on this compact, forward-invariant
    set without equilibria would have ONE limit cycle (Manchester and Slotine 2014)."""
    k, eps, per = 0.3, 0.1, 200
    h = 2 * math.pi / per
    for p0 in (-1.5, 0.0, 1.5):  # the driven part alone, at fixed driver states
        assert rhythmic_phase_certificate(math.sqrt(1 + k * p0), "q").certified
    a = rk4(np.array([1.0, 0.0, 1.0, 0.0]), h, 4 * per, k)[-1]  # onto its periodic orbit
    c, s = math.cos(eps), math.sin(eps)
    b = np.array([a[0], a[1], c * a[2] - s * a[3], s * a[2] + c * a[3]])
    both = rk4(np.stack([a, b]), h, 10 * per, k)
    A, B = both[:, 0], both[:, 1]
    assert np.abs(A[per] - A[0]).max() < 1e-6  # a is periodic (period 2 pi)
    # b is a rotated by eps for ever: another periodic orbit
    rotated = np.stack([c * A[:, 2] - s * A[:, 3], s * A[:, 2] + c * A[:, 3]], axis=-1)
    assert np.abs(B[:, 2:] - rotated).max() < 1e-9 and np.abs(B[:, :2] - A[:, :2]).max() == 0
    # the distance of b to a's orbit (sampled finely over one period) does not shrink
    orbit = rk4(A[0], h / 10, 10 * per, k)
    dist = np.array([np.linalg.norm(orbit - x, axis=1).min() for x in B[::per // 4]])
    assert dist.min() > 0.5 * eps / math.sqrt(2) and dist[-1] >= 0.95 * dist[0], dist
