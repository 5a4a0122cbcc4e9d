"""Fields no Jacobian-based proof speaks about are refused (soundness, found in review)."""

from __future__ import annotations

import casadi as ca
import pytest

from contraction.certificate import CERTIFIED
from contraction.given_metric import check_metric
from contraction.prove import prove_contraction, prove_transverse
from contraction.region import Box
from contraction.system import System
from contraction.verify import verify
from contraction.wellposed import field_problem, state_jump

x = ca.SX.sym("x", 1)
t = ca.SX.sym("t")
BOX = Box((-2.0,), (2.0,))

JUMPS = {
    # Jacobian -1 everywhere, yet trajectories split towards +-3: not contracting
    "sign": -x + 3 * ca.sign(x),
    "floor": -x + 4 * ca.floor(x),
    "if_else": -x + 2 * ca.if_else(x > 0, 1, -1),
}


@pytest.mark.parametrize("name", sorted(JUMPS))
def test_a_jump_in_the_state_is_never_certified(name):
    s = System(x=x, f=JUMPS[name], t=t, names=("x",))
    assert state_jump(s) is not None
    for cert in (prove_contraction(s, BOX, budget=64),
                 check_metric(s, BOX, ca.SX(1), claimed_rate=1, budget=64, n_samples=50),
                 verify(s, BOX, budget=64)):
        assert cert.status != CERTIFIED
        assert "discontinuous" in cert.reason


def test_a_jump_in_time_only_is_allowed():
    s = System(x=x, f=-x + ca.if_else(t > 1, 1, 0), t=t, names=("x",))
    assert state_jump(s) is None
    cert = verify(s, BOX, t_range=(0.0, 2.0), budget=64)
    assert cert.status == CERTIFIED and cert.rate > 0.97


def test_an_undefined_field_is_never_certified():
    z = ca.SX.sym("z", 2)
    s = System(x=z, f=ca.vertcat(-z[0] + ca.log(z[1]), -z[1]), t=t, names=("a", "b"))
    region = Box((-1.0, -1.0), (1.0, -0.5))  # log of a negative number: f is NaN
    assert "not proven finite" in field_problem(s, region)
    assert verify(s, region, budget=64).status != CERTIFIED


def test_transverse_search_refuses_a_jump_too():
    z = ca.SX.sym("z", 2)
    f = ca.vertcat(-z[1] + ca.sign(z[0]) * 0.1, z[0])
    s = System(x=z, f=f, t=t, names=("a", "b"))
    cert = prove_transverse(s, Box((0.5, -1.0), (1.5, 1.0)), budget=32)
    assert cert.status != CERTIFIED and "discontinuous" in cert.reason


def test_a_singular_or_negative_given_metric_proves_nothing():
    s = System(x=x, f=x, t=t, names=("x",))  # unstable
    for m in (ca.SX(-1), ca.SX(0)):
        cert = check_metric(s, Box((-1.0,), (1.0,)), m, claimed_rate=5, budget=64,
                            n_samples=50)
        assert cert.status != CERTIFIED and not cert.claim_holds
