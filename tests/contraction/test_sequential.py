"""The paper's sequential combination (Wang and Slotine, Sec. II-B-3):
x2' = f(x2, t) + u(x1) - u(x2) converges to x1 when f - u contracts."""

from __future__ import annotations

from fractions import Fraction

import casadi as ca
import numpy as np
import pytest

from contraction.region import Box
from contraction.sequential import sequential_combination
from contraction.system import System

x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
# f alone does not contract (x1' = x1 - x1^3 + ... is unstable at 0); f - u does for u = 3 x
F = ca.vertcat(x[0] - x[0] ** 3 + 0.5 * x[1] + 0.3 * ca.sin(t), -x[1] + 0.2 * x[0] ** 2)
LEADER = System(x=x, f=F, t=t, names=("a", "b"))
BOX = Box((-1.5, -1.5), (1.5, 1.5))


def rollout(u_gain, x1, x2, t_end=6.0, dt=1e-3):
    f = ca.Function("f", [x, t], [F])
    out = []
    for k in range(int(t_end / dt)):
        tk = k * dt
        def rhs1(y, s):
            return np.array(f(y, s)).ravel()
        def rhs2(y, s, lead):
            return rhs1(y, s) + u_gain * (lead - y)
        # RK4 on the pair (the follower reads the leader at the same stages)
        k1a, k1b = rhs1(x1, tk), rhs2(x2, tk, x1)
        m1a, m1b = x1 + dt / 2 * k1a, x2 + dt / 2 * k1b
        k2a, k2b = rhs1(m1a, tk + dt / 2), rhs2(m1b, tk + dt / 2, m1a)
        m2a, m2b = x1 + dt / 2 * k2a, x2 + dt / 2 * k2b
        k3a, k3b = rhs1(m2a, tk + dt / 2), rhs2(m2b, tk + dt / 2, m2a)
        m3a, m3b = x1 + dt * k3a, x2 + dt * k3b
        k4a, k4b = rhs1(m3a, tk + dt), rhs2(m3b, tk + dt, m3a)
        x1 = x1 + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        x2 = x2 + dt / 6 * (k1b + 2 * k2b + 2 * k3b + k4b)
        out.append((tk + dt, x1.copy(), x2.copy()))
    return out


def test_a_follower_that_contracts_with_f_minus_u_converges_at_the_certified_rate():
    cert = sequential_combination(LEADER, 3 * x, BOX, t_range=(0.0, 2 * np.pi))
    assert cert.certified, cert.reason
    assert cert.method == "theorem:sequential_combination"
    assert cert.children[0].certified and cert.children[0].extra["label"] == "f - u"
    rate = float(cert.rate)
    assert rate > 1.0
    M = np.array([[float(v) for v in row] for row in cert.metric])

    def dist(d):
        return float(np.sqrt(d @ M @ d))

    x1, x2 = np.array([0.4, -0.3]), np.array([-0.9, 0.8])
    d0 = dist(x2 - x1)
    for tk, a, b in rollout(3.0, x1, x2):
        assert np.all(np.abs(a) <= 1.5) and np.all(np.abs(b) <= 1.5)  # the hypothesis
        assert dist(b - a) <= d0 * np.exp(-rate * tk) * (1 + 1e-6) + 1e-12


def test_f_minus_u_that_does_not_contract_is_refused_with_the_reason():
    cert = sequential_combination(LEADER, 0.2 * x, BOX, t_range=(0.0, 2 * np.pi))
    assert not cert.certified
    assert cert.reason.startswith("f - u is not proven contracting")


def test_a_claimed_rate_is_proven_or_refused_exactly():
    ok = sequential_combination(LEADER, 3 * x, BOX, rate=Fraction(1), metric=ca.SX.eye(2),
                                t_range=(0.0, 2 * np.pi))
    assert ok.certified and ok.claim_holds and ok.metric == [[1, 0], [0, 1]]
    too_much = sequential_combination(LEADER, 3 * x, BOX, rate=Fraction(5), metric=ca.SX.eye(2),
                                      t_range=(0.0, 2 * np.pi))
    assert not too_much.certified


@pytest.mark.parametrize("u,metric,why", [
    (3 * x * t, None, "u reads t"),
    (3 * x[0], None, "shape"),
    (3 * x + ca.SX.sym("k"), None, "not states"),
    (3 * x, ca.SX.eye(2) * (1 + x[0] ** 2), "constant"),
    (3 * x, ca.SX.eye(2) * ca.SX.sym("p"), "constant"),
])
def test_preconditions_are_refused_by_name(u, metric, why):
    cert = sequential_combination(LEADER, u, BOX, metric=metric, t_range=(0.0, 1.0))
    assert not cert.certified and "precondition failed" in cert.reason and why in cert.reason
