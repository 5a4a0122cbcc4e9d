"""How far a plan's position ever gets from a point: a proven ``sup_{t >= 0} ||y(t) - c||``.

An orientation primitive (issue #16) is a positional DMP on the rotation vector
``v = Log(R R_goal^T)``; its certificate on SO(3) needs ``||v(t)||`` below a radius < pi
for all t >= 0, the forward invariance of a geodesic ball. `position_bound` proves such a
radius for the ODE solution of ``dmp.compose.build(node)`` started at its own ``x0``.

Scope: a discrete leaf (a `Primitive` or `Modulated`, any n, scale, rotation, time scale),
an oscillator leaf, or a parallel / sequence tree of such leaves, with delayed starts,
sequence windows, children's and groups' time offsets and group offsets, and the
critically damped transformation system (``c^2 = 4 a b`` exactly on the graph's
Jacobian); discrete leaves may be re-timed (`dmp.compose.retiming`: their own
transformation system). Not covered, with the reason: a re-timed oscillator, oscillators
whose taus differ (in the last bits), other damping.

The argument
------------
`dmp.structure.structure_checks` proves on the graph that the (y, z) block of the
Jacobian is the constant ``I_n (x) A1``, ``A1 = [[0, a], [-b, -2l]]`` (exact rationals,
``l^2 = a b``), and that every discrete phase has the constant Jacobian ``-r_j``. So,
with x the 2 x n matrix of rows y and z,

    x' = A1 x + e2 phi(t)^T,   phi(t) = f_z(t, 0, 0, s(t)),
    s_j(t) = e^{-r_j max(0, t - t0_j)}

(f affine in (y, z) with that constant block). The phases: each row is affine in s_j
with slope -r_j, and on the graph (interval enclosures that are exact zeros)
``f_s(t, 1) = 0`` for t in [0, t0^-] (the float below t0), ``f_s(t, 0) = 0`` for
t >= t0 and ``f_s(t, 0)`` in [0, r] on the gap [t0^-, t0]; with s(0) = 1 this gives
``e^{-r (t - t0^-)} <= s(t) <= e^{-r max(0, t - t0)}``, the enclosure used. A leaf not
started at t = 0 contributes its start position at rest to ``x0``, which is the build's
own initial state. The input is

    phi(t) = sum_l act_l(t) (w_l (a_l/tau) R_l F_l(s_l) + c_l) + sum_g act_g(t) c_g

with the leaf's scale a, rotation R, parallel weight product w, ``F(s) = s sum_i w_i
q_i(s)`` the forcing (normalised Gaussians, `dmp.basis`), its constant ``c_l = (w/tau)
(a R fl(K g) + fl(K b))`` (the graph's float constants, enclosed), each group offset
``c_g = (w/tau) fl(K b_g)`` (`dmp.combine.group_offset`), and act the product of the
sequence windows above (`dmp.combine.window` of t minus the sequence's start): every edge
is nondecreasing in t (an affine map of t, clamped, then the cubic smoothstep, or a step),
so its values at a step's two ends, in outward-rounded intervals, enclose it on the step.
That form is how `dmp.compose._input` builds the graph (real arithmetic distributes over
its float constants); it is compared with the graph's enclosure at a few phases and times
(a consistency check, not the proof). Its limit ``phi0`` is the graph's own value at
s = 0 and t = t_last (after every finite edge and every start, where every window is a
constant), enclosed with arb over the graph; the rest state is ``y* = phi0 / b``.

On ``[0, T]``, ``T = K h`` (h dyadic), split x into three parts:

1. the *nominal* xh: the exact response to the piecewise constant input ``w_k`` on step
   k, with ``w_k`` the float midpoint of an enclosure of ``phi(s_hat_k)``, ``s_hat_k``
   inside the step's phase interval ``[s(t_{k+1}), s(t_k)]`` (arb). Its step map is exact:
   ``xh_{k+1} = E xh_k + g w_k^T`` with ``E = e^{A1 h} = e^{-l h} (I + h N)`` (N
   nilpotent) and ``g = int_0^h e^{A1 u} e2 du``, enclosed in arb. Float centres C_k
   (computed any way) carry a rigorous error D_k = xh_k - C_k: ``D_{k+1} = E D_k + R_k``
   with the residual ``R_k = E C_k + g w_k^T - C_{k+1}`` enclosed by outward-rounded float
   intervals. In the coordinates ``p = l y, q = a z + l y`` the system is
   ``[[-l, l], [0, -l]]``, whose logarithmic norm is ``-l/2``, so ``|E|_T <= e^{-l h/2}``
   there and ``|D_k|_T <= max_j |R_j|_T / (1 - e^{-l h/2})``: no wrapping effect (the
   interval enclosure of E is used only for the one-step residuals).
2. the *Lipschitz* part: the response to ``phi(t) - w_k``, of norm at most
   ``rho_k = |enclosure radius| + sum_l [|act_hat| n_l L_l |s_l - s_hat_l|
   + |act_l - act_hat_l| (||G_l(s_hat_l)|| + n_l L_l |s_l - s_hat_l|)]
   + sum_g |act_g - act_hat_g| ||c_g||`` (``G = w (a/tau) R F + c``, ``n_l = |w a/tau| ||R||``)
   on step k, with ``L_l = sup ||F_l'||`` (`dmp.slope_bound.forcing_slope_bound`,
   rigorous). Its position is ``int_0^t k_y(t - u) delta(u) du`` with the kernel
   ``k_y(u) = a u e^{-l u} >= 0`` (critical damping), so its norm at any time of step k is
   at most ``sum_m max(rho_{k-m-1}, rho_{k-m}) int_{m h}^{(m+1) h} k_y`` (closed forms in
   arb, the sum a convolution of nonnegative floats rounded up; kernel mass beyond ~40/l
   is bounded with ``max rho``). The same with ``|k_z(u)| = |1 - l u| e^{-l u}`` bounds
   its z at T.
3. between samples: the nominal position is C^2 on each step, so
   ``||yh(t) - c|| <= max(||yh_k - c||, ||yh_{k+1} - c||) + h^2/8 sup_step ||yh''||``
   (linear interpolation error; its Green's function is >= 0). The input is constant on
   the step, so x' solves ``x'' = A1 x'`` there and ``||yh''|| = a ||zh'|| <= a (a b h
   ||zh_k|| + ||zh'_k||)`` (h <= 1/l), with ``zh'_k = -b yh_k - 2 l zh_k + w_k`` enclosed.

For ``t >= T >= t_last`` (every activation constant): the state at T is enclosed (all
three parts); its free motion towards ``y*`` is bounded by the push envelope's rate-0
gains (`dmp.envelope.push_envelope`: ``||dy(t)|| <= g_y ||dy|| + g ||z||``), and the
remaining input ``||phi - phi0|| <= sum_l |act_l| K_l s_l(T) e^{-r_l (t - T)}``
(``F(0) = 0``, ``K_l = w_l |a_l/tau| ||R_l|| L_l`` with ``L_l`` bounded on
``[0, s_l(T)]``) moves the position by at most
``sum_l |act_l| a K_l s_l(T) / (l - r_l)^2`` (`dmp.phase_envelope`'s kernel integral). So

    sup_t ||y(t) - c|| <= max( max_k [step k's bound], ||y* - c|| + tail ).

Every number is an exact rational, an arb ball or an outward-rounded float; the result is
rounded up. h and T are chosen automatically: a coarse pass measures the movement, then h
is set so that the Lipschitz part is about `tolerance` of the largest distance and T so
that the tail is (the bound is sound for any h <= 1/(4 l) and any T; these only make it
tight).

Oscillator leaves. `structure_checks` proves that an oscillator's rows are the Hopf form
of `dmp.canonical.hopf_rate` (casadi.is_equal) and that nothing else reads its state but
through ``(x1, x2)/r``. In polar coordinates ``dtheta/dt = 1/fl(tau k)`` =: omega for every
r > 0 and ``dr/dt = r (g - r^2)`` keeps r > 0 (checked: the start is not the origin), so
the forcing sees the clock ``theta(t) = theta0 + omega t`` exactly, theta0 the arb atan2
of the float start state, whatever the radius does (on the cycle or not). Its term is
``act (gain R F(theta) + c)`` with ``F = sum_i w_i q_i(theta)``, ``q`` the softmax of
``h_i (C_i cos theta + S_i sin theta - 1)`` (the graph's float C_i, S_i, h_i), enclosed at
``theta_hat_k = theta0 + omega h (k + 1/2)`` (cos and sin from arb at block starts times
a table of offsets); on step k ``|theta - theta_hat_k| <= omega h / 2``, so it moves by at
most ``norm L_theta omega h / 2`` (``L_theta = sup ||dF/dtheta||``, `dmp.slope_bound`):
parts 1-3 apply unchanged. The limit input is read from the graph with every discrete
phase at 0, every own system (below) at its rest and every oscillator at angle 0; call it
phi0, ``y* = phi0 / b``. For t >= t_last the oscillators' part moves within
``swing = 2 sum |act| norm max_i ||w_i||`` of it (F lies in the hull of the w_i).

Periodic tail (some oscillator; all share omega, else refused). Let T >= t_last (every
window constant), ``P = 2 pi / omega``. For t >= T write ``phi = phi_per + r`` with
``phi_per`` the input at discrete phases 0 and own systems at rest (P-periodic: act and
the group offsets are constant, every oscillator term is a function of theta) and r what
is left of the discrete and re-timed leaves, ``||r(t)|| <= sum Q_l e^{-mu_l (t - T)}``.
Then ``x = x_per + e^{A1 (t - T)} (x(T) - x_per(T)) + xi`` with x_per the periodic solution
for phi_per and xi the response to r from 0 at T: ``||xi_y|| <= sum a Q_l / (l - mu_l)^2
=: forced`` (positive kernel). In ``p = l y, q = a z + l y`` (the metric of part 1,
``|e^{A1 t}|_T <= e^{-l t/2}``) ``||x(T) - x*||_T <= ||(l e_T, a z_T + l e_T)||`` from the
enclosure at T and ``||x_per - x*||_T <= int_0^inf a e^{-l u/2} du swing = 2 a swing / l``
(x* = (y*, 0), the rest for phi0); with T' = T + PERIODIC_SPAN/l rounded down to the
grid, the free term's y is at most ``free = e^{-l (T' - T)/2} d_T / l`` for t >= T'. Since
y_per is P-periodic, for s >= T' with s' in [T', T' + P], s' = s mod P:
``||y(s) - c|| <= ||y_per(s') - c|| + free + forced <= ||y(s') - c|| + 2 (free + forced)``.
So the stepped part runs on [0, T' + P_up] (P_up an arb upper bound of P: the stepped
window holds a full period) and

    sup_t ||y(t) - c|| <= max( max_k [step k], max_{k >= T'/h} [step k] + 2 (free + forced) ).

Re-timed discrete leaves. `structure_checks` proves the leaf's own block constant and
equal to the proven system at its tau_l (``A_l``, critically damped, checked here), that
it reads only its own state and phase, and that the shared system reads it linearly. Its
own system ``x_l' = A_l x_l + e2 phi_l(s)^T``, ``phi_l = p_l / tau_l`` (a discrete leaf's
input, no windows, compared with the own graph rows at sampled phases), is enclosed on the
same steps by parts 1-2 (float nominal C_l, rounding d, Lipschitz parts of y and z by the
kernels k_y and |k_z|). On step k: ``||y_l - C_l,y,k|| <= d_y + eps_k + h a_l (||zh_k|| +
h zacc_k)`` and ``||z_l - C_l,z,k|| <= d_z + epsz_k + h zacc_k`` (zacc the bound of
``||zh'||`` on the step of part 3). Its term in the shared input is ``act (cp phi_l + cy
y_l + cz z_l)``, ``cp = w c_p a / a_l``, ``cy = w c_y a``, ``cz = w c_z a`` (the graph's
float coefficients, compared with the graph at sampled states): enclosed at
``(s_hat_k, C_l,k)``, it moves on the step by at most ``|cp| norm_l L half_k + |cy| dy_k +
|cz| dz_k``, which is all parts 1-3 need. Its rest ``y_l* = phi_l0 / b_l`` is read from the
own graph (s = 0). For t >= T (own state enclosed: ``N0 = ||x_l(T) - x_l*||_T`` in its own
metric) and ``mu = min(r_l, l_l/4) < l_l/2``: the free part is ``<= N0 e^{-l_l (t-T)/2}/l_l``
(y) and ``sqrt(2) N0 e^{...}/a_l`` (z); the input left, ``||phi_l - phi_l0|| <= K_f
e^{-r_l (t-T)}`` (``K_f = norm L s_l(T)``, F(0) = 0), moves y_l by at most ``a_l K_f
e^{-mu (t-T)} / (l_l - mu)^2`` (positive kernel) and z_l by ``K_f e^{-mu (t-T)} / (l_l/2 -
mu)`` (``|k_z(u)| = |1 - l u| e^{-l u} <= e^{-l u/2}``). So the term's deviation from its
limit is at most ``Q e^{-mu (t - T)}``, ``Q = |act| (|cp| K_f + |cy| A_y + |cz| A_z)``,
and adds ``a Q / (l - mu)^2`` to ``forced`` (both tails).

Why this way: a plain interval (or arb) propagation of the 2 x 2 step wraps, and with the
Jordan block of critical damping the entrywise |E| has spectral radius ``e^{-l h} (1 +
sqrt(2) l h) > 1``: enclosures grow exponentially. Separating a float centre with a
norm-contracting error (rounding only, ~1e-12) from the input's Lipschitz part, bounded
through the positive kernel without any norm (no factor lost to a metric's condition
number), leaves one loss that matters, about ``|scale| a^2 L r h s(t) / (2 l^2)`` at time
t (a = 1/tau), linear in h.

Weak points: the leaves' constants and the windows are the construction's formulas
(for oscillators and own systems too: the forcing form, omega read from the Hopf form's
tau, the re-timing coefficients)
(compared with the graph at sampled (t, s) only), and the windows' constancy after t_last
is read from their formula, not from the graph; a hard switch inside a step costs that
step a jump of the whole leaf input (small: one step's kernel mass). The Lipschitz part
uses one slope bound L for the whole phase (local slope
bounds on fine cells would allow larger steps, but cost ~0.25 ms a cell); the input's
form is the construction's (`dmp.combine.Modulated.input`), compared with the graph at a
few phases only; the bound is for the ODE, not for the RK4 rollout (which follows it to
O(dt^4)); float evaluation of the forcing is not the graph's own (the graph's constants
are the same floats: centres, widths, weights, scale, rotation, parallel weights).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np
from flint import arb
from scipy.signal import lfilter

from contraction import float_intervals as fi
from contraction.errors import BeyondRange, InputError, PreconditionError
from contraction.exact import float_above
from contraction.float_intervals import down, point, up
from contraction.interval_graph import IntervalFunction, box_args, to_float_bounds
from dmp import basis
from dmp.combine import Modulated, Parallel, Sequence, as_node, group_offset
from dmp.compose import build
from dmp.coupling import rotation_norm_bound
from dmp.envelope import push_envelope
from dmp.phase_envelope import forcing_slope
from dmp.structure import structure_checks

# Private helpers of other modules (they should become public): imported guarded, so that a
# rename makes `position_bound` answer with a reason (or a looser bound), never fail to import.
try:
    from dmp.phase_envelope import _critically_damped
except ImportError:  # pragma: no cover - the same rule, kept here
    _critically_damped = None
try:
    from dmp.slope_bound import _cell_bounds
except ImportError:  # pragma: no cover - the tail then uses the global slope bound
    _cell_bounds = None

#: Default relative size of the Lipschitz part and of the tail excess (of the bound).
TOLERANCE = 1e-2
#: Kernel mass beyond KERNEL_SPAN / l is below 41 e^-40 of the total: bounded crudely.
KERNEL_SPAN = 40.0
#: At most this many steps (the step is not refined beyond it; the bound stays sound).
MAX_STEPS = 60000
#: The first, coarse pass is refused beyond this many steps (its step is the largest
#: allowed, so a longer span means a start or a window edge far out in time).
FIRST_PASS_STEPS = 4 * MAX_STEPS
#: Below this size of the nominal motion (in the plan's units) steps are not refined.
ABSOLUTE_FLOOR = 1e-12
#: The tail's slope bound on [0, s(T)] is taken over this many cells (min with the global).
TAIL_CELLS = 64
#: The model's input is compared with the graph's at these phases (consistency only).
CHECK_PHASES = (1.0, 0.6, 0.25, 0.03)
_U = 2.0**-53
#: Exponents below -CUT are bounded by e^-CUT (an upper bound, from arb).
CUT = 60.0
_EXP_CUT = math.nextafter(float(arb(-CUT).exp().upper()), math.inf)


@dataclass
class InvarianceBound:
    """``sup_{t >= 0} ||y(t) - centre||_2 <= bound`` for the plan's ODE solution from its
    own initial state, or the reason there is no bound (`bound` None).

    Attributes
    ----------
    bound : Fraction or None
        Rounded up.
    horizon : float
        T: stepped on [0, T], the tail bounded in closed form beyond.
    step : float
        h, the step on [0, T] (a dyadic rational).
    centre : ndarray, shape (n,)
    checks : list of str
        What was proven (and the one consistency check, so labelled).
    parts : dict
        float upper bounds of the pieces: ``stepped`` (max over the steps), ``tail``,
        ``lipschitz`` (the largest Lipschitz part), ``rounding`` (the nominal's float
        error, position), ``between`` (the largest between-samples term), ``rest``
        (``||y* - centre||``), and ``nominal`` (the largest sampled nominal distance, a
        float, no bound).
    reason : str or None
    """

    bound: Fraction | None = None
    horizon: float | None = None
    step: float | None = None
    centre: np.ndarray | None = None
    checks: list = field(default_factory=list)
    parts: dict = field(default_factory=dict)
    reason: str | None = None

    def __bool__(self) -> bool:
        return self.bound is not None

    def to_json(self) -> dict:
        if self.bound is None:
            return {"bound": None, "reason": self.reason}
        return {"bound": float_above(self.bound), "horizon": self.horizon, "step": self.step,
                "centre": [float(v) for v in self.centre], "checks": list(self.checks),
                "parts": dict(self.parts)}


def _none(reason: str) -> InvarianceBound:
    return InvarianceBound(reason=reason)


@dataclass
class _Leaf:
    """One directly driving leaf's input ``act(t) (gain R F(theta) + const)`` (gain = w a /
    tau, enclosed). Discrete: theta = s, phase rate r, start t0 (s held at 1 until then).
    Rhythmic: theta the oscillator's angle ``theta0 + omega t`` (a clock), F the von Mises
    forcing (no factor s), `slope` sup ||dF/dtheta||."""

    label: str
    weights: np.ndarray  # (N, n)
    centres: np.ndarray  # (N,)
    widths: np.ndarray  # (N,)
    gain: tuple  # float interval of w a / tau
    rotation: np.ndarray  # (n, n)
    norm: float  # upper bound of |w a / tau| ||R||
    rate: Fraction  # discrete: the phase rate; rhythmic: 0 (unused)
    slope: Fraction  # sup ||F'|| on [0, 1] (discrete) or over the angle (rhythmic)
    alpha_s: float
    t0: float = 0.0  # max(start, 0): s = 1 on [0, t0], e^{-r (t - t0)} after
    const: tuple = None  # float interval vector (n,): (w / tau) (a R fl(K g) + fl(K b))
    windows: tuple = ()  # ((sequence start, (t1, t2, t3, t4)), ...) above the leaf
    kind: str = "discrete"
    theta0: arb = None  # rhythmic: the angle at t = 0 (arb atan2 of the float start state)
    omega: Fraction = None  # rhythmic: d theta / dt = 1 / fl(tau k), exactly
    cos_c: np.ndarray = None  # rhythmic: the graph's float cos and sin of the centres
    sin_c: np.ndarray = None
    reach: float = 0.0  # rhythmic: an upper bound of max_i ||w_i|| (F is in their hull)


@dataclass
class _Own:
    """A re-timed leaf (`dmp.compose.retiming`): its own critically damped transformation
    system ``x_l' = A_l x_l + e2 phi_l(s)^T`` (phi_l = its leaf input p_l / tau_l, the
    discrete `leaf`), and its term in the shared input, ``act (cp phi_l + cy y_l + cz
    z_l)`` (cp = w c_p a / a_l, cy = w c_y a, cz = w c_z a: float intervals)."""

    label: str
    a: Fraction
    b: Fraction
    lam: Fraction
    x0: np.ndarray  # (2, n)
    leaf: _Leaf  # its input phi_l, no windows
    rest: tuple  # y_l* = phi_l0 / b_l, float interval vector
    cp: tuple
    cy: tuple
    cz: tuple
    windows: tuple = ()


@dataclass
class _Group:
    """A group's offset: the constant input ``act(t) (w / tau) fl(K b)``."""

    const: tuple  # float interval vector (n,)
    windows: tuple


@dataclass
class _Model:
    n: int
    a: Fraction  # A1 = [[0, a], [-b, -2 l]]
    b: Fraction
    lam: Fraction
    x0: np.ndarray  # (2, n): y and z rows
    phi0: tuple  # float interval vectors (n,): the graph's input at s = 0 for t >= t_last
    rest: tuple  # float interval vectors (n,): y* = phi0 / b
    leaves: list
    push: tuple  # (g_y, g): the push envelope's rate-0 gains
    checks: list
    groups: list = field(default_factory=list)
    t_last: float = 0.0  # every window edge and every start is at or before it
    owns: list = field(default_factory=list)  # re-timed leaves
    swing: float = 0.0  # rhythmic: an upper bound of sup_t ||phi_per(t) - phi0||


def position_bound(node, centre=None, horizon: float | None = None, *,
                   step: float | None = None,
                   tolerance: float = TOLERANCE) -> InvarianceBound:
    """A proven upper bound of ``sup_{t >= 0} ||y(t) - centre||_2`` (module docstring).

    Parameters
    ----------
    node : Primitive, Modulated, Parallel or Sequence (scope: module docstring)
    centre : array_like, shape (n,), optional
        Default: the plan's goal (`dmp.runner.plan_goal`), where it comes to rest.
    horizon : float, optional
        T, the end of the stepped part (default: chosen so that the tail is negligible);
        raised to the last window edge or start when it is before it.
    step : float, optional
        h (rounded down to a dyadic rational, at most 1/(4 l)); default: chosen so that
        the Lipschitz part is about `tolerance` of the bound.
    tolerance : float
        Relative target of the two losses when h and T are chosen automatically.

    Returns
    -------
    InvarianceBound
        ``bound`` a Fraction, or None with ``reason``.
    """
    from dmp.runner import plan_goal

    try:
        node = as_node(node, "dmp.invariance")
    except TypeError as err:
        return _none(str(err))
    model = _model(node)
    if isinstance(model, str):
        return _none(model)
    c = np.asarray(plan_goal(node) if centre is None else centre, float).ravel()
    if c.shape != (model.n,) or not np.all(np.isfinite(c)):
        return _none(f"centre: expected {model.n} finite numbers")
    for name, v in (("horizon", horizon), ("step", step)):
        if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            return _none(f"{name}: expected a time > 0, got {v!r}")
    h_max = _dyadic_below(1.0 / (4.0 * float(model.lam)))
    # the tail's slowest decay, of the terms still switched on after the last edge
    last = np.array([model.t_last])
    live = [(lf.rate, lf.windows) for lf in model.leaves if lf.kind == "discrete"] + \
        [(min(o.leaf.rate, o.lam / 4), o.windows) for o in model.owns]
    rates = [r for r, wins in live  # (only a heuristic for T: any T is sound)
             if float(np.max(np.abs(np.concatenate(_activation(wins, last, last))))) > 1e-9]
    r_min = min(rates) if rates else None
    # first pass: coarse, to measure the movement (its bound is sound too)
    h = h_max if step is None else min(h_max, _dyadic_below(step))
    T = horizon if horizon is not None else \
        model.t_last + (math.log(1e2) / float(r_min) if r_min else 0.0)
    T = max(T, model.t_last)
    span = T + (float(PERIODIC_SPAN / model.lam) + 2 * math.pi / min(
        (lf.omega for lf in model.leaves if lf.kind == "rhythmic"), default=math.inf)
        if any(lf.kind == "rhythmic" for lf in model.leaves) else 0.0)
    if span / h > FIRST_PASS_STEPS:  # e.g. a leaf started at t = 1e6: memory, not proof
        return _none(f"the stepped span ({span:.6g} s at steps of {h:.3g} s) needs more "
                     f"than {FIRST_PASS_STEPS} steps")
    try:
        best = _pass(model, c, h, T)
    except BeyondRange as err:
        return _none(str(err))
    for _ in range(3 if step is None or horizon is None else 0):
        # refine: the Lipschitz part grows like h, the tail excess like s(T) = e^{-r T}
        # a motion of (nearly) zero size needs no relative refinement: below 1e-12 (m or
        # rad) the floor keeps the passes from chasing rounding with ever smaller steps
        scale = max(best.parts["nominal"], ABSOLUTE_FLOOR)
        h2, T2 = h, T
        if step is None and best.parts["lipschitz"] > tolerance * scale:
            h2 = _dyadic_below(h * tolerance * scale / best.parts["lipschitz"])
        excess = best.parts["excess"]
        if horizon is None and r_min and best.parts["tail"] > best.parts["stepped"] * \
                (1 - tolerance) and excess > tolerance * scale:
            T2 = T + math.log(excess / (tolerance * scale)) / float(r_min)
        end = best.parts["end"] + (T2 - T)  # the stepped span follows T
        h2 = min(h_max, max(h2, _dyadic_above(end / MAX_STEPS)))
        if h2 >= h and T2 <= T:
            break
        h, T = h2, T2
        try:
            got = _pass(model, c, h, T)
        except BeyondRange:
            break  # the bound in hand stands
        if got.bound < best.bound:  # each pass's bound is proven: keep the smallest
            best = got
    best.checks = model.checks + best.checks
    return best


def _walk(node, start: float, w: Fraction, wins: tuple):
    """("leaf", leaf, w, windows, start) and ("group", offset, w, windows) in the order
    `dmp.compose._input` builds them, with its float arithmetic on the start times: w the
    product of the parallel weights above, windows the (sequence start, window) pairs."""
    start = start + node.t_offset
    if isinstance(node, Modulated):
        yield "leaf", node, w, wins, start
        return
    b = group_offset(node)
    if b is not None:
        yield "group", np.asarray(b, float), w, wins
    if isinstance(node, Parallel):
        for nd, wi in zip(node.nodes, node.weights, strict=True):
            yield from _walk(nd, start, w * Fraction(float(wi)), wins)
    elif isinstance(node, Sequence):
        for nd, off, win in zip(node.nodes, node.t_offsets, node.windows, strict=True):
            yield from _walk(nd.shifted(off), start, w, (*wins, (start, tuple(win))))
    else:
        raise TypeError(f"not a combination node: {type(node).__name__}")


def _shared_block(A, n: int):
    """(a, l) of the critically damped block (`dmp.phase_envelope._critically_damped`,
    re-checked here: ``A = I_n (x) [[0, a], [-b, -2 l]]`` with ``l^2 = a b``), or None."""
    got = _critically_damped(A, n) if _critically_damped is not None else None
    a00, a, mb, mc = A[0][0], A[0][n], A[n][0], A[n][n]
    try:
        a, b, c = Fraction(a), -Fraction(mb), -Fraction(mc)
    except (TypeError, ValueError):
        return None
    if a00 != 0 or a <= 0 or c <= 0 or c * c != 4 * a * b:
        return None
    if got is not None and tuple(got) != (a, c / 2):
        return None  # the helper disagrees with its documented rule: no bound
    return a, c / 2


def _model(node) -> _Model | str:
    """The linear model of the plan, checked on its graph, or the reason it has none."""
    try:
        dsys = build(node)
    except (PreconditionError, InputError) as err:  # e.g. leaves of different alpha_z
        return f"composition: {err}"
    structure = structure_checks(dsys)
    if isinstance(structure, str):
        return f"structure: {structure}"
    n = dsys.n_dims
    shared = _shared_block(structure.A, n)
    if shared is None:
        return ("the transformation system is not critically damped (beta_z != alpha_z / 4): "
                "no positive position kernel")
    a, lam = shared
    b = lam * lam / a
    sysm = dsys.system
    if ca.depends_on(sysm.f[0:n], sysm.x[2 * n:]) or ca.depends_on(sysm.f[0:n], sysm.t):
        return "the position rows read a phase or the time"
    tau = 1 / a
    items = list(_walk(node, 0.0, Fraction(1), ()))
    leaf_items = [it for it in items if it[0] == "leaf"]
    K = float(dsys.alpha_z) * float(dsys.beta_z)  # the graph's az_bz of group offsets
    groups = []
    for _, off, w, wins in (it for it in items if it[0] == "group"):
        groups.append(_Group(fi.mul(_frac_iv(w * a), point(K * off)), wins))
    out, owns, taus = [], [], set()
    t_last = 0.0
    # the state at which the graph's limit input is read: every discrete phase at 0, every
    # re-timed leaf's own system at its rest (a box), every oscillator at angle 0
    rest_lo, rest_hi = np.zeros(sysm.x.numel()), np.zeros(sysm.x.numel())
    for (label, leaf, sl, start), (_, leaf2, w, wins, start2) in zip(dsys.leaves, leaf_items,
                                                                      strict=True):
        if leaf2.primitive is not leaf.primitive or start2 != start:
            return f"leaf {label}: the tree walk does not match the build (start {start:g})"
        p = leaf.primitive
        own = dsys.retimed.get(label)
        if p.kind == "rhythmic":
            if own is not None:
                return (f"leaf {label} is rhythmic and re-timed (its own transformation "
                        "system driven by an oscillator): not covered")
            got = _rhythmic_leaf(label, leaf, Fraction(w), a, dsys, sl, wins)
            if isinstance(got, str):
                return got
            out.append(got)
            taus.add(float(p.tau * leaf.time_scale))
            rest_lo[sl.start], rest_hi[sl.start] = 1.0, 1.0
            continue
        if float(dsys.x0[sl][0]) != 1.0:
            return f"leaf {label} does not start with s = 1"
        rate = structure.discrete_rates[label]
        t0 = max(float(start), 0.0)
        why = _phase_is_held_then_free(sysm, sl, rate, t0)
        if why:
            return f"leaf {label}: {why}"
        t_last = max(t_last, t0)
        cen, wid = basis.gaussian_centres(p.n_basis, p.alpha_s)
        R = np.asarray(leaf.rotation, float)
        ab = p.alpha_z * p.beta_z  # the graph's constants fl(ab g) and fl(ab b)
        cg, cb = ab * np.asarray(p.goal, float), ab * np.asarray(leaf.offset, float)
        Rg = fi.sum_interval(fi.mul(point(R), point(cg[None, :])), axis=1)
        if own is not None:
            got = _own_system(label, leaf, Fraction(w), a, structure, dsys, own, rate, t0,
                              cen, wid, R, Rg, cb, wins)
            if isinstance(got, str):
                return got
            owns.append(got)
            osl = own[0]
            rest_lo[osl.start:osl.start + n], rest_hi[osl.start:osl.start + n] = got.rest
            continue
        if not rate < lam:
            return f"leaf {label}'s phase is not slower than the transformation system"
        gain = Fraction(w) * Fraction(float(leaf.scale)) / tau
        norm = abs(gain) * rotation_norm_bound(leaf.rotation)
        const = fi.add(fi.mul(_frac_iv(gain), Rg), fi.mul(_frac_iv(w * a), point(cb)))
        out.append(_Leaf(label, np.asarray(p.weights, float), cen, wid, _frac_iv(gain), R,
                         float_above(norm), rate, forcing_slope(p), float(p.alpha_s), t0,
                         const, wins))
    if len(taus) > 1:
        return ("the oscillators run at different rates (their taus differ in the last bits):"
                " the input is not periodic with one period: not covered")
    for wins in [lf.windows for lf in out] + [g.windows for g in groups] + \
            [o.windows for o in owns]:
        for s0, win in wins:
            finite = [v for v in win if math.isfinite(v)]
            t_last = max(t_last, float(up(s0 + max(finite))))
    # the graph at the rest of every phase at t_last: f_z = phi0, the same for every
    # t >= t_last (every finite window edge is done: the windows are constants there)
    graph = IntervalFunction(sysm.f, [sysm.x, sysm.t])
    late = box_args(np.r_[rest_lo, t_last], np.r_[rest_hi, t_last])
    lo, hi = (v.ravel() for v in to_float_bounds(graph(late)))
    if not np.all(np.isfinite(lo[n:2 * n])) or not np.all(np.isfinite(hi[n:2 * n])):
        return "the graph has no finite enclosure at s = 0"
    # the y rows vanish at z = 0 exactly: the substituted graph is the structural zero
    at_rest = ca.substitute(sysm.f[0:n], sysm.x, ca.DM.zeros(sysm.x.numel()))
    if not all(at_rest[i].is_zero() for i in range(n)):
        return "the graph's y rows are not exactly 0 at z = 0"
    phi0 = (lo[n:2 * n], hi[n:2 * n])
    rest = _divide(phi0, b)
    times = _check_times(out + owns, groups, t_last)
    why = _consistent(graph, sysm.x.numel(), n, out, groups, [lf[2] for lf in dsys.leaves],
                      times, owns, dsys)
    if why:
        return why
    # rhythmic: with every window constant (t >= t_last) the oscillators' part of the input
    # moves within sum |act| |gain| ||R|| diam(hull of the w_i) <= 2 sum |act| norm reach of
    # its value phi0 at angle 0 (F is a convex combination of the rows w_i)
    swing = 0.0
    for lf in out:
        if lf.kind == "rhythmic":
            lo_a, hi_a = _activation(lf.windows, np.array([t_last]), np.array([t_last]))
            on = float(max(abs(lo_a[0]), abs(hi_a[0])))
            swing = up(swing + up(on * up(2.0 * up(lf.norm * lf.reach))))
    env = push_envelope(dsys.alpha_z, dsys.beta_z, dsys.tau)
    r0 = [(g, gy) for r, g, gy in env.pairs if r == 0]
    if not r0:
        return "no rate-0 push envelope"
    x0 = np.vstack([dsys.x0[:n], dsys.x0[n:2 * n]])
    delayed = [lf.label for lf in out if lf.t0 > 0]
    windowed = any(lf.windows for lf in out) or bool(groups) or any(o.windows for o in owns)
    rhythmic = [lf.label for lf in out if lf.kind == "rhythmic"]
    checks = structure.checks + [
        f"critically damped: c^2 = 4 a b exactly, l = {float(lam):.6g}/s; phases "
        "s_j = e^(-r_j max(0, t - t0_j)) (r_j < l, s_j(0) = 1): the phase rows are affine "
        "in s with the constant slope -r_j, and on the graph (interval, exact zeros) "
        "f_s(t, 1) = 0 before t0_j, f_s(t, 0) = 0 from t0_j on"
        + (f" (delayed: {', '.join(delayed)})" if delayed else ""),
        "input phi = sum_l act_l(t) (w_l (a_l/tau) R_l F_l(theta_l) + c_l) + group offsets"
        + (" (act_l: products of the smoothstep windows, enclosed on every step from "
           "their formula)" if windowed else "")
        + "; its limit phi0 enclosed over the graph (arb, t >= the last edge, s = 0); the "
        "form agrees with the graph's enclosure at phases "
        f"{', '.join(f'{v:g}' for v in CHECK_PHASES)} and {len(times)} times "
        "(consistency check, sampled)",
        "slopes sup ||F_l'|| proven (dmp.slope_bound, Taylor form on cells)",
        "tail: push envelope at rate 0 (exact) and the kernel integral a K s(T)/(l - r)^2"]
    if rhythmic:
        checks.append(f"oscillators {', '.join(rhythmic)}: angle theta0 + t / fl(tau k) (a "
                      "clock, the Hopf form proven on the graph), one period for all; tail: "
                      "one stepped period after the transient, deviation from the periodic "
                      "solution by the contraction of the transformation system")
    if owns:
        checks.append(f"re-timed leaves {', '.join(o.label for o in owns)}: own critically "
                      "damped systems enclosed on the same steps (nominal, rounding, "
                      "Lipschitz part for y and z), their shared input cp phi_l + cy y_l + "
                      "cz z_l compared with the graph (sampled); tail: exponential envelopes")
    return _Model(n, a, b, lam, x0, phi0, rest, out, (r0[0][1], r0[0][0]), checks, groups,
                  t_last, owns, swing)


def _rhythmic_leaf(label, leaf, w: Fraction, a: Fraction, dsys, sl, wins) -> _Leaf | str:
    """The model of a directly driving oscillator leaf. Its rows are the Hopf form (proven
    on the graph by `structure_checks`, casadi.is_equal): in polar coordinates ``dtheta/dt =
    1/fl(tau k)`` exactly for every radius r > 0 and r stays > 0, so ``theta(t) = theta0 +
    t/fl(tau k)``; the forcing reads (x1, x2)/r only (also proven there)."""
    p = leaf.primitive
    x1, x2 = (float(v) for v in dsys.x0[sl])
    if not (x1 != 0.0 or x2 != 0.0):
        return f"oscillator {label} starts at radius 0 (no angle)"
    tau_k = float(p.tau * leaf.time_scale)  # the graph's constant (`dmp.canonical.hopf_rate`)
    gain = w * Fraction(float(leaf.scale)) * a
    norm = abs(gain) * rotation_norm_bound(leaf.rotation)
    cen, wid = basis.von_mises_centres(p.n_basis)
    cos_c, sin_c = basis.von_mises_cos_sin(cen)
    W = np.asarray(p.weights, float)
    R = np.asarray(leaf.rotation, float)
    ab = p.alpha_z * p.beta_z
    cg, cb = ab * np.asarray(p.goal, float), ab * np.asarray(leaf.offset, float)
    Rg = fi.sum_interval(fi.mul(point(R), point(cg[None, :])), axis=1)
    const = fi.add(fi.mul(_frac_iv(gain), Rg), fi.mul(_frac_iv(w * a), point(cb)))
    slope = forcing_slope(p)  # `dmp.slope_bound.forcing_slope_bound`, cached by content
    reach = float(_norm_rows(np.abs(W)).max())
    return _Leaf(label, W, cen, wid, _frac_iv(gain), R, float_above(norm), Fraction(0), slope,
                 float(p.alpha_s), 0.0, const, wins, "rhythmic", arb.atan2(arb(x2), arb(x1)),
                 1 / Fraction(tau_k), cos_c, sin_c, reach)


def _own_system(label, leaf, w: Fraction, a: Fraction, structure, dsys, own, rate, t0, cen,
                wid, R, Rg, cb, wins) -> _Own | str:
    """The model of a re-timed discrete leaf: its own system (checked on the graph) and its
    term in the shared input."""
    n = dsys.n_dims
    osl, tau_l, coef = own
    sysm = dsys.system
    got = _shared_block(structure.own_A[label], n)
    if got is None:
        return f"leaf {label}'s own transformation system is not critically damped"
    a_l, lam_l = got
    if not rate < lam_l:
        return f"leaf {label}'s phase is not slower than its own transformation system"
    if ca.depends_on(sysm.f[osl], sysm.t):
        return f"leaf {label}'s own transformation system reads the time"
    p = leaf.primitive
    gain = Fraction(float(leaf.scale)) * a_l
    norm = abs(gain) * rotation_norm_bound(leaf.rotation)
    const = fi.add(fi.mul(_frac_iv(gain), Rg), fi.mul(_frac_iv(a_l), point(cb)))
    lf = _Leaf(label, np.asarray(p.weights, float), cen, wid, _frac_iv(gain), R,
               float_above(norm), rate, forcing_slope(p), float(p.alpha_s), t0, const, ())
    # its rest: the own graph's z rows at s = 0 and (y_l, z_l) = 0 are phi_l0 (t >= t0)
    graph = IntervalFunction(sysm.f[osl.start + n:osl.stop], [sysm.x, sysm.t])
    x = np.zeros(sysm.x.numel())
    lo, hi = (v.ravel() for v in to_float_bounds(graph(box_args(np.r_[x, t0],
                                                                np.r_[x, math.inf]))))
    if not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
        return f"leaf {label}'s own system has no finite enclosure at rest"
    b_l = lam_l * lam_l / a_l
    rest = _divide((lo, hi), b_l)
    c_p, c_y, c_z = (Fraction(float(v)) for v in coef)
    x0 = np.vstack([dsys.x0[osl][:n], dsys.x0[osl][n:]])
    return _Own(label, a_l, b_l, lam_l, x0, lf, rest, _frac_iv(w * c_p * a / a_l),
                _frac_iv(w * c_y * a), _frac_iv(w * c_z * a), wins)


def _phase_is_held_then_free(sysm, sl, rate: Fraction, t0: float) -> str | None:
    """None if the graph's phase row (affine in s with slope -r, `structure_checks`) has
    ``f_s(t, 1) = 0`` for t in [0, t0^-] and ``f_s(t, 0) = 0`` for t >= t0 (exact zero
    enclosures), and ``f_s(t, 0)`` in [0, r] on the float gap [t0^-, t0]: then s = 1 up to
    t0^- and ``e^{-r (t - t0^-)} <= s(t) <= e^{-r max(0, t - t0)}`` (how `_pass` encloses
    it)."""
    k = sl.start
    f = IntervalFunction(sysm.f[k], [sysm.x, sysm.t])
    x = np.zeros(sysm.x.numel())

    def at(s, t_lo, t_hi):
        x[k] = s
        return f(box_args(np.r_[x, t_lo], np.r_[x, t_hi]))[0][0]

    def zero(v):
        return v[0] == 0 and v[1] == 0

    if not zero(at(0.0, t0, math.inf)):
        return "its phase does not rest at s = 0 after its start (graph)"
    if t0 > 0:
        before = math.nextafter(t0, -math.inf)
        if not zero(at(1.0, 0.0, before)):
            return "its phase is not held at s = 1 before its start (graph)"
        gap = at(0.0, before, t0)
        r_up = _upper(_arb(rate))
        if not (gap[0] >= 0 and float(gap[1]) <= r_up):
            return "its phase's start switch is not a step in [0, r] (graph)"
    return None


def _check_times(leaves, groups, t_last: float) -> list:
    """Times of the consistency check: 0, each finite edge's midpoint, and after t_last."""
    times = {0.0, t_last + 1.0}
    for wins in [lf.windows for lf in leaves] + [g.windows for g in groups]:
        for s0, (t1, t2, t3, t4) in wins:
            times.add(max(0.0, s0 + 0.5 * (t1 + t2)))
            if math.isfinite(t4):
                times.add(max(0.0, s0 + 0.5 * (t3 + t4)))
    return sorted(times)[:12]


#: Oscillator states of the consistency check, one per CHECK_PHASES entry: exact unit
#: vectors (cos, sin) of the angles 0, pi/2, pi, 3 pi/2.
CHECK_ANGLES = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))
#: Own-system states (y_l, z_l) of the consistency check (the shared input reads them).
CHECK_OWN = (0.25, -0.5)


def _consistent(graph, n_states, n, leaves, groups, slices, times, owns=(),
                dsys=None) -> str | None:
    """None if the model's input encloses values that meet the graph's at CHECK_PHASES
    (oscillators at CHECK_ANGLES, own systems at CHECK_OWN) and the given times; the own
    systems' inputs phi_l are compared with their own graph rows too."""
    x = np.zeros(n_states)
    kinds = {lf.label: lf.kind for lf in leaves}
    labels = [lab for lab, *_ in dsys.leaves] if dsys is not None else []
    own_sl = {lab: dsys.retimed[lab][0] for lab in dsys.retimed} if dsys is not None else {}
    for t in times:
        tt = np.array([t])
        acts = [_activation(lf.windows, tt, tt) for lf in leaves]
        gacts = [_activation(g.windows, tt, tt) for g in groups]
        oacts = [_activation(o.windows, tt, tt) for o in owns]
        for j, s in enumerate(CHECK_PHASES):
            cs = CHECK_ANGLES[j % len(CHECK_ANGLES)]
            for k, sl in enumerate(slices):
                lab = labels[k] if labels else None
                x[sl] = cs if kinds.get(lab) == "rhythmic" else s
            for osl in own_sl.values():
                x[osl.start:osl.start + n], x[osl.start + n:osl.stop] = CHECK_OWN
            lo, hi = (v.ravel()
                      for v in to_float_bounds(graph(box_args(np.r_[x, t], np.r_[x, t]))))
            pts = [_check_point(lf, s, cs) for lf in leaves]
            model = _input_at(leaves, groups, pts, acts, gacts)
            for o, ac in zip(owns, oacts, strict=True):
                G = _own_term(o, np.array([s]), np.full((1, n), CHECK_OWN[0]),
                              np.full((1, n), CHECK_OWN[1]))
                model = fi.add(model, fi.mul((ac[0][:, None], ac[1][:, None]), G))
                # its own rows: -b_l y_l - 2 l_l z_l + phi_l(s)
                osl = own_sl[o.label]
                own = _input_at([o.leaf], [], [np.array([s])], [point(np.ones(1))], [])
                own = fi.add(own, fi.sub(fi.mul(_frac_iv(o.b), point(-CHECK_OWN[0])),
                                         fi.mul(_frac_iv(2 * o.lam), point(CHECK_OWN[1]))))
                glo, ghi = lo[osl.start + n:osl.stop], hi[osl.start + n:osl.stop]
                if np.any(own[0][0] > ghi) or np.any(own[1][0] < glo):
                    return (f"the graph's own system of leaf {o.label} at s = {s:g} is not "
                            "the one modelled (-b y - 2 l z + phi_l)")
            if np.any(model[0][0] > hi[n:2 * n]) or np.any(model[1][0] < lo[n:2 * n]):
                return (f"the graph's input at s = {s:g}, t = {t:g} is not the one modelled "
                        "(sum act (w a R F(s) / tau + c) + group offsets)")
    return None


def _check_point(lf: _Leaf, s: float, cs):
    """The model's phase point of the consistency check: s, or the exact (cos, sin)."""
    if lf.kind == "rhythmic":
        return (point(np.array([cs[0]])), point(np.array([cs[1]])))
    return np.array([s])


def _own_term(o: _Own, s, y, z):
    """Enclosure (P, n) of a re-timed leaf's shared-input term ``cp phi_l(s) + cy y + cz z``
    at float phases s (P,) and float states y, z (P, n)."""
    G = _input_at([o.leaf], [], [s], [point(np.ones(len(s)))], [])
    return fi.add(fi.mul(o.cp, G), fi.add(fi.mul(o.cy, point(y)), fi.mul(o.cz, point(z))))


def _edge(t_lo, t_hi, s0: float, a: float, b: float):
    """Enclosure (lo, hi) of the graph's edge (`dmp.combine._edge` of ``t - s0``) over
    [t_lo, t_hi] (arrays): nondecreasing in t, so its values at the two ends bound it."""
    def value(t, low):
        d = _sub_exact(_sub_exact(point(t), s0), a)  # (t - s0) - a, exact reals
        if b > a:
            wdt = b - a  # the graph's constant fl(b - a)
            u = fi.mul(d, (down(1.0 / wdt), up(1.0 / wdt)))
            c = np.clip(u[0] if low else u[1], 0.0, 1.0)  # clamp: monotone
            S = fi.mul(fi.sq(point(c)), fi.sub(point(3.0), fi.mul(point(2.0), point(c))))
            return np.clip(S[0] if low else S[1], 0.0, 1.0)  # the clamped cubic is in [0, 1]
        # a step at a: 1 where t - s0 >= a
        return np.where(d[0] >= 0, 1.0, 0.0) if low else np.where(d[1] >= 0, 1.0, 0.0)
    return value(np.asarray(t_lo, float), True), value(np.asarray(t_hi, float), False)


def _sub_exact(x, c: float):
    """Enclosure of the interval x minus the float c, rounded outward only where the float
    difference is inexact (TwoSum: in round-to-nearest, s = fl(v - c) and its error
    ``(v - (s - bb)) + (-c - bb)``, ``bb = s - v``, are exact; error 0 means s is the exact
    difference). A window's step edge at an exact float time then reads exactly."""
    out = []
    for v, go in ((np.asarray(x[0], float), down), (np.asarray(x[1], float), up)):
        with np.errstate(invalid="ignore", over="ignore"):
            s = v - c
            bb = s - v
            err = (v - (s - bb)) + (-c - bb)
        out.append(np.where(np.isfinite(s) & (err == 0), s, go(s)))
    return out[0], out[1]


def _activation(windows, t_lo, t_hi):
    """Enclosure (lo, hi) of the product of the windows over [t_lo, t_hi] (arrays)."""
    t_lo = np.asarray(t_lo, float)
    acc = (np.ones(t_lo.shape), np.ones(t_lo.shape))
    for s0, (t1, t2, t3, t4) in windows:
        w = _edge(t_lo, t_hi, s0, t1, t2)
        if not math.isinf(t3):
            w = fi.sub(w, _edge(t_lo, t_hi, s0, t3, t4))
        acc = fi.mul(acc, w)
    if not windows:
        return np.ones(t_lo.shape), np.ones(t_lo.shape)
    return acc


def _phases(lf: _Leaf, h: float, K: int):
    """Enclosures (lo, hi) of s(t_k), k = 0..K, ``t_k = k h`` (`_phase_is_held_then_free`:
    ``e^{-r (t - t0^-)} <= s <= e^{-r max(0, t - t0)}``)."""
    lo_k, hi_k = _powers(lf.rate * Fraction(h), K)
    if lf.t0 <= 0:
        return lo_k, hi_k
    tk = np.arange(K + 1) * h  # exact: h dyadic
    before = math.nextafter(lf.t0, -math.inf)
    up_f = _iv((_arb(lf.rate) * arb(lf.t0)).exp())[1]
    lo_f = _iv((_arb(lf.rate) * arb(before)).exp())[0]
    hi = np.where(tk <= lf.t0, 1.0, np.minimum(up(hi_k * up_f), 1.0))
    lo = np.where(tk <= before, 1.0, np.maximum(down(lo_k * lo_f), 0.0))
    return np.minimum(lo, hi), hi


#: The periodic tail starts this many 1/l after the transient's end T: the free motion of
#: the deviation from the periodic solution is then below e^-(PERIODIC_SPAN / 2) of it.
PERIODIC_SPAN = 40


def _pass(model: _Model, c: np.ndarray, h: float, T: float) -> InvarianceBound:
    """The bound for one step h and transient end T (module docstring: parts 1-3, the tail,
    the re-timed leaves and the periodic tail)."""
    n, lam, a, b = model.n, model.lam, model.a, model.b
    hq = Fraction(h)
    rhythmic = [lf for lf in model.leaves if lf.kind == "rhythmic"]
    kT = max(0, math.ceil(T / h))
    T = kT * h
    if rhythmic:
        span = float_above(Fraction(PERIODIC_SPAN) / lam)
        period = _upper(2 * arb.pi() / _arb(rhythmic[0].omega))
        # exact sums: (K - kS) h >= period must hold, not only to rounding
        K = max(1, math.ceil((Fraction(T) + Fraction(span) + Fraction(period)) / hq))
        kS = math.floor((Fraction(T) + Fraction(span)) / hq)  # the stepped period: kS..K-1
    else:
        K = max(1, kT)
        kS = K
    kT = min(kT, K)
    tk = np.arange(K + 1) * h  # exact: h dyadic
    # every term of the shared input: an enclosure G_k (K, n) at a point of step k, how far
    # it moves on the step (K,), its activation, and (discrete) s(t_k) from above
    terms = []
    for lf in model.leaves:
        if lf.kind == "rhythmic":
            pt = _angles(lf, h, K)
            moved = np.full(K, up(up(lf.norm * float_above(lf.slope)) *
                                  float_above(lf.omega * hq / 2)))
            s_hi = None
        else:
            s_hi, s_hat, half = _phase_points(lf, h, K)
            pt = s_hat
            moved = up(up(lf.norm * float_above(lf.slope)) * half)
        terms.append((_leaf_value(lf, pt), moved, _activation(lf.windows, tk[:-1], tk[1:]),
                      s_hi))
    owns = []
    for o in model.owns:
        lf = o.leaf
        s_hi, s_hat, half = _phase_points(lf, h, K)
        G = _leaf_value(lf, s_hat)
        wl = np.minimum(np.maximum(0.5 * (G[0] + G[1]), G[0]), G[1])
        box = _norm_rows(np.maximum(fi.sub(point(G[1]), point(wl))[1],
                                    fi.sub(point(wl), point(G[0]))[1]))
        moved_l = up(up(lf.norm * float_above(lf.slope)) * half)
        rsp = _respond(o.x0, wl, up(box + moved_l), o.a, o.lam, o.b, hq, K, o.rest)
        Cy, Cz = rsp["C"][0][:-1], rsp["C"][1][:-1]
        # sup over step k of ||y_l - Cy_k|| and ||z_l - Cz_k||: rounding, Lipschitz part and
        # the nominal's motion on the step (|yh'| = a |zh|, |zh'| <= zacc, module docstring)
        sup_z = up(rsp["ez"][:-1] + up(h * rsp["zacc"]))
        dy = up(up(rsp["d_y"] + rsp["eps"]) + up(up(h * float_above(o.a)) * sup_z))
        dz = up(up(rsp["d_z"] + rsp["epsz"]) + up(h * rsp["zacc"]))
        term = fi.add(fi.mul(o.cp, G), fi.add(fi.mul(o.cy, point(Cy)), fi.mul(o.cz, point(Cz))))
        cp, cy, cz = (max(abs(v[0]), abs(v[1])) for v in (o.cp, o.cy, o.cz))
        moved = up(up(up(cp * moved_l) + up(cy * dy)) + up(cz * dz))
        terms.append((term, moved, _activation(o.windows, tk[:-1], tk[1:]), s_hi))
        owns.append((o, rsp, s_hi))
    gact = [_activation(g.windows, tk[:-1], tk[1:]) for g in model.groups]
    acc = (np.zeros((K, n)), np.zeros((K, n)))
    hats = []
    for G, _, (lo, hi), _ in terms:
        ah = np.minimum(np.maximum(0.5 * (lo + hi), lo), hi)
        hats.append(ah)
        acc = fi.add(acc, fi.mul((ah[:, None], ah[:, None]), G))
    gact_hat = [np.minimum(np.maximum(0.5 * (lo + hi), lo), hi) for lo, hi in gact]
    for g, ah in zip(model.groups, gact_hat, strict=True):
        acc = fi.add(acc, fi.mul((ah[:, None], ah[:, None]),
                                 (g.const[0][None, :], g.const[1][None, :])))
    w_lo, w_hi = acc
    w = np.minimum(np.maximum(0.5 * (w_lo + w_hi), w_lo), w_hi)
    rho = _norm_rows(np.maximum(fi.sub(point(w_hi), point(w))[1],
                                fi.sub(point(w), point(w_lo))[1]))
    # |act G - act_hat G_hat| <= |act - act_hat| (|G_hat| + moved) + |act_hat| moved
    for (G, moved, (lo, hi), _), ah in zip(terms, hats, strict=True):
        d_act = np.maximum(fi.sub(point(hi), point(ah))[1], fi.sub(point(ah), point(lo))[1])
        size = _norm_rows(np.maximum(np.abs(G[0]), np.abs(G[1])))
        rho = up(rho + up(up(np.abs(ah) * moved) + up(d_act * up(size + moved))))
    for g, (lo, hi), ah in zip(model.groups, gact, gact_hat, strict=True):
        d_act = np.maximum(fi.sub(point(hi), point(ah))[1], fi.sub(point(ah), point(lo))[1])
        size = float(_norm_rows(np.maximum(np.abs(g.const[0]), np.abs(g.const[1]))[None, :])[0])
        rho = up(rho + up(d_act * size))
    rsp = _respond(model.x0, w, rho, a, lam, b, hq, K, model.rest)
    Ey = rsp["C"][0]
    eps, d_y, between = rsp["eps"], rsp["d_y"], rsp["between"]
    dist = _dist_rows(Ey, (c, c))
    stepped = up(up(up(np.maximum(dist[:-1], dist[1:]) + d_y) + between) + eps)
    # the state at T (index kT): nominal, rounding and Lipschitz parts (step kT - 1 holds T)
    e_T = up(rsp["ey"][kT] + (rsp["eps"][kT - 1] if kT > 0 else 0.0))
    z_T = up(rsp["ez"][kT] + (rsp["epsz"][kT - 1] if kT > 0 else 0.0))
    # what is left of the decaying inputs for t >= T moves the position by at most `forced`
    forced, rates = 0.0, []
    t_end = np.array([T])
    for lf, (_, _, _, s_hi) in zip(model.leaves, terms, strict=False):
        if lf.kind == "rhythmic":
            continue
        lo, hi = _activation(lf.windows, t_end, t_end)
        on = float(max(abs(lo[0]), abs(hi[0])))
        rates.append(lf.rate)
        if on == 0.0:
            continue
        s_T = float(s_hi[kT])
        slope = min(float_above(lf.slope), _slope_near_zero(lf, s_T))
        k_tail = up(up(up(lf.norm * slope) * s_T) * on)
        forced = up(forced + up(k_tail * float_above(a / (lam - lf.rate) ** 2)))
    for o, orsp, s_hi in owns:
        q, mu = _own_envelope(o, orsp, s_hi, kT)
        rates.append(mu)
        lo, hi = _activation(o.windows, t_end, t_end)
        on = float(max(abs(lo[0]), abs(hi[0])))
        forced = up(forced + up(up(on * q) * float_above(a / (lam - mu) ** 2)))
    g_y, g_all = (float_above(v) for v in model.push)
    rest = float(_dist_rows(np.zeros((1, n)), _shift(model.rest, c))[0])
    if rhythmic:
        # periodic tail: y = y_per + free(x(T) - x_per(T)) + xi for t >= T (docstring)
        lamf = float_above(lam)
        pT = up(lamf * e_T)
        qT = up(up(float_above(a) * z_T) + pT)
        d_T = up(up(math.sqrt(up(up(pT * pT) + up(qT * qT)))) +
                 up(float_above(2 * a / lam) * model.swing))
        decay = _upper((-_arb(lam * (Fraction(kS) * hq - Fraction(T))) / 2).exp())
        free = up(up(decay * d_T) / down(float(_frac_iv(lam)[0])))
        excess = up(2.0 * up(free + forced))
        tail = up(float(stepped[kS:].max()) + excess)
    else:
        tail = up(up(rest + up(up(g_y * e_T) + up(g_all * z_T))) + forced)
        excess = up(tail - rest)
    bound = max(float(stepped.max()), float(tail))
    if not math.isfinite(bound):
        raise BeyondRange("the position bound is beyond the float range")
    parts = {"stepped": float(stepped.max()), "tail": float(tail), "excess": float(excess),
             "lipschitz": float(eps.max()), "rounding": float(d_y),
             "between": float(between.max()), "rest": float(rest),
             "nominal": float(np.max(np.linalg.norm(Ey - c, axis=1))),
             "rates": rates, "end": K * h}
    checks = [f"stepped on [0, {K * h:.6g}] s with h = {h:.6g} s ({K} steps): exact step map "
              "(arb), float residuals enclosed, Lipschitz part by the positive kernel, "
              "between samples by the interpolation error"
              + (f"; transient to T = {T:.6g} s, the period stepped from {kS * h:.6g} s"
                 if rhythmic else "")]
    return InvarianceBound(Fraction(up(bound)), T, h, c, checks, parts)


def _own_envelope(o: _Own, rsp: dict, s_hi, kT: int):
    """(Q, mu): ``||cp (phi_l - phi_l0) + cy (y_l - y_l*) + cz z_l|| <= Q e^{-mu (t - T)}``
    for t >= T (module docstring, re-timed leaves), from the own state enclosed at T."""
    lf = o.leaf
    lam, a = o.lam, o.a
    mu = min(lf.rate, lam / 4)  # < l_l / 2: both kernels below integrate
    e = up(rsp["ey"][kT] + (rsp["eps"][kT - 1] if kT > 0 else 0.0))
    z = up(rsp["ez"][kT] + (rsp["epsz"][kT - 1] if kT > 0 else 0.0))
    lamf = float_above(lam)
    p = up(lamf * e)
    q = up(up(float_above(a) * z) + p)
    N0 = up(math.sqrt(up(up(p * p) + up(q * q))))  # ||x_l(T) - x_l*|| in its T-metric
    s_T = float(s_hi[kT])
    slope = min(float_above(lf.slope), _slope_near_zero(lf, s_T))
    Kf = up(up(lf.norm * slope) * s_T)  # ||phi_l - phi_l0|| <= Kf e^{-r (t - T)}
    inv_l = up(1.0 / down(float(_frac_iv(lam)[0])))
    inv_a = up(1.0 / down(float(_frac_iv(a)[0])))
    A_y = up(up(N0 * inv_l) + up(Kf * float_above(a / (lam - mu) ** 2)))
    A_z = up(up(up(up(math.sqrt(2.0)) * N0) * inv_a) + up(Kf * float_above(1 / (lam / 2 - mu))))
    cp, cy, cz = (max(abs(v[0]), abs(v[1])) for v in (o.cp, o.cy, o.cz))
    return up(up(up(cp * Kf) + up(cy * A_y)) + up(cz * A_z)), mu


def _phase_points(lf: _Leaf, h: float, K: int):
    """s(t_k) from above (K + 1,), a point s_hat_k inside step k's phase interval
    ``[s(t_{k+1}), s(t_k)]`` and an upper bound of its distance to either end (K,)."""
    lo_k, hi_k = _phases(lf, h, K)
    mid = np.minimum(np.maximum(0.5 * (lo_k[1:] + hi_k[:-1]), lo_k[1:]), hi_k[:-1])
    half = np.maximum(fi.sub(point(hi_k[:-1]), point(mid))[1],
                      fi.sub(point(mid), point(lo_k[1:]))[1])
    return hi_k, mid, half


def _angles(lf: _Leaf, h: float, K: int):
    """Enclosures (cos, sin) of the angles ``theta0 + omega h (k + 1/2)``, k < K, each an
    interval (K,): arb at block starts times a table of the block's offsets."""
    B = max(1, int(math.isqrt(K)))
    wh = _arb(lf.omega * Fraction(h))
    base = lf.theta0 + wh / 2
    big = [base + wh * (B * m) for m in range(K // B + 1)]
    small = [wh * j for j in range(B)]
    bc, bs = (np.array([_iv(f(v)) for v in big]) for f in (arb.cos, arb.sin))
    sc, ss = (np.array([_iv(f(v)) for v in small]) for f in (arb.cos, arb.sin))
    BC, BS = (bc[:, None, 0], bc[:, None, 1]), (bs[:, None, 0], bs[:, None, 1])
    SC, SS = (sc[None, :, 0], sc[None, :, 1]), (ss[None, :, 0], ss[None, :, 1])
    cos = fi.sub(fi.mul(BC, SC), fi.mul(BS, SS))  # cos(A + s) = cA cs - sA ss
    sin = fi.add(fi.mul(BS, SC), fi.mul(BC, SS))
    out = []
    for iv in (cos, sin):
        lo, hi = (np.clip(v.ravel()[:K], -1.0, 1.0) for v in iv)
        out.append((lo, hi))
    return tuple(out)


def _respond(x0, w, rho, a: Fraction, lam: Fraction, b: Fraction, hq: Fraction, K: int,
             rest):
    """The response of ``x' = A1 x + e2 phi^T`` from x0 to an input within rho_k of the
    piecewise constant w_k (module docstring, parts 1-3): the float nominal C (2, K + 1,
    n), its rounding error (d_y, d_z), the Lipschitz parts of y and z at any time of step
    k (eps, epsz), ``||yh_k - y*||`` and ``||zh_k||`` from above (ey, ez), the bound zacc
    of ``||zh'||`` on step k and the between-samples term."""
    h = float(hq)
    lamf, af, bf = (_frac_iv(v) for v in (lam, a, b))
    E, g = _step_map(a, lam, hq)
    C = _nominal(x0, w, lam, a, hq)
    Ey, Ez = C[0], C[1]  # (K + 1, n)
    ry, rz = (fi.sub(fi.add(fi.add(fi.mul(E[2 * r], point(Ey[:-1])),
                                   fi.mul(E[2 * r + 1], point(Ez[:-1]))),
                            fi.mul(g[r], point(w))), point(C[r][1:])) for r in range(2))
    p = fi.mul(lamf, ry)
    q = fi.add(fi.mul(af, rz), p)
    res = up(np.sqrt(up(fi.sum_upper(fi.sq(p)[1], axis=1) + fi.sum_upper(fi.sq(q)[1], axis=1))))
    contraction = _upper((-_arb(lam * hq) / 2).exp())
    d_max = up(float(res.max()) / down(1.0 - contraction))
    d_y = up(d_max / down(float(lamf[0])))  # |y| = |p| / l
    d_z = up(up(up(math.sqrt(2.0)) * d_max) / down(float(af[0])))  # |z| <= (|p| + |q|) / a
    # the Lipschitz part: convolution of max(rho_{j-1}, rho_j) with the kernels
    M = math.ceil(KERNEL_SPAN / (float(lam) * h))
    ky, kz, ky_tail, kz_tail = _kernels(a, lam, hq, M)
    rho_bar = np.maximum(rho, np.r_[0.0, rho[:-1]])
    rho_max = float(rho.max())
    late = np.arange(K) >= M
    eps = up(np.convolve(rho_bar, ky)[:K] * (1.0 + 2.0 * (M + 3) * _U))
    eps = np.where(late, up(eps + up(rho_max * ky_tail)), eps)
    epsz = up(np.convolve(rho_bar, kz)[:K] * (1.0 + 2.0 * (M + 3) * _U))
    epsz = np.where(late, up(epsz + up(rho_max * kz_tail)), epsz)
    # between samples: h^2/8 sup ||yh''|| on each step. With the input constant on the
    # step, x' solves x'' = A1 x', so zh'(t_k + u) = E21(u) yh'_k + E22(u) zh'_k and
    # ||zh'|| <= b h a ||zh_k|| + ||zh'_k|| (=: zacc), ||yh''|| = a ||zh'||,
    # zh'_k = -b yh_k - 2 l zh_k + w_k
    ey = up(_dist_rows(Ey, rest) + d_y)  # ||yh_k - y*||
    ez = up(_norm_rows(np.abs(Ez)) + d_z)  # ||zh_k||
    bf2 = _frac_iv(2 * lam)
    dz = fi.add(fi.sub(point(w), fi.mul(bf, point(Ey[:-1]))), fi.mul(bf2, point(-Ez[:-1])))
    dz_norm = up(_norm_rows(np.maximum(np.abs(dz[0]), np.abs(dz[1]))) +
                 up(up(float(bf[1]) * d_y) + up(float(bf2[1]) * d_z)))
    zacc = up(up(float_above(b * hq * a) * ez[:-1]) + dz_norm)
    between = up(float_above(hq * hq / 8) * up(float(af[1]) * zacc))
    return {"C": C, "d_y": d_y, "d_z": d_z, "eps": eps, "epsz": epsz, "ey": ey, "ez": ez,
            "zacc": zacc, "between": between}


def _leaf_value(lf: _Leaf, pt):
    """Enclosure (P, n) of a leaf's ``gain R F(theta) + const`` at the points pt: phases s
    (P,) (discrete) or angles given by (cos, sin) intervals (rhythmic)."""
    F = _forcing_at(lf, pt)  # (P, n)
    # (R F)_i = sum_j R_ij F_j, as an interval (P, n, n) summed over j
    RF = fi.sum_interval(fi.mul(point(lf.rotation[None, :, :]),
                                (F[0][:, None, :], F[1][:, None, :])), axis=2)
    return fi.add(fi.mul(lf.gain, RF), (lf.const[0][None, :], lf.const[1][None, :]))


def _input_at(leaves, groups, s_points, acts, gacts, terms=None):
    """Enclosure (lo, hi), (P, n) each, of ``sum_l act_l (gain_l R_l F_l(theta_l) + c_l) +
    sum_g act_g c_g`` at the points s_points[l] (`_leaf_value`), activations acts[l] and
    gacts[g] (intervals (P,)); `terms` (a list) gets each leaf's value."""
    P, n = len(acts[0][0]), leaves[0].weights.shape[1]
    acc = (np.zeros((P, n)), np.zeros((P, n)))
    for lf, s, ac in zip(leaves, s_points, acts, strict=True):
        G = _leaf_value(lf, s)
        if terms is not None:
            terms.append(G)
        acc = fi.add(acc, fi.mul((ac[0][:, None], ac[1][:, None]), G))
    for g, ac in zip(groups, gacts, strict=True):
        acc = fi.add(acc, fi.mul((ac[0][:, None], ac[1][:, None]),
                                 (g.const[0][None, :], g.const[1][None, :])))
    return acc


def _forcing_at(lf: _Leaf, s):
    """Enclosure of the forcing at P points: ``F(s) = s sum_i w_i q_i(s)`` at float phases
    s (P,) (discrete), or ``sum_i w_i q_i(theta)`` at angles given by (cos, sin) interval
    pairs (rhythmic; ``a_i = h_i (C_i cos + S_i sin - 1)`` with the graph's float C_i, S_i);
    (P, n) each.

    ``q_i = e^{x_i} / sum_j e^{x_j}`` with ``x_i = a_i - max_j hi(a_j)`` (every exact
    ``x_i <= 0``, and q is unchanged). A basis with ``hi(x_i) < -CUT`` gets
    ``e^{x_i} in [0, e^-CUT]`` without an exponential: most of them, at every point.
    """
    if lf.kind == "rhythmic":
        cs, sn = s
        C, S = point(lf.cos_c[None, :]), point(lf.sin_c[None, :])
        proj = fi.add(fi.mul(C, (cs[0][:, None], cs[1][:, None])),
                      fi.mul(S, (sn[0][:, None], sn[1][:, None])))
        ex = fi.mul(point(lf.widths[None, :]), fi.sub(proj, point(1.0)))
    else:
        d = fi.sub(point(s[:, None]), point(lf.centres[None, :]))
        ex = fi.mul(point(-lf.widths[None, :]), fi.sq(d))
    x = fi.sub(ex, point(ex[1].max(axis=1, keepdims=True)))
    live = x[1] >= -CUT
    e_lo, e_hi = np.zeros(live.shape), np.full(live.shape, _EXP_CUT)
    e_lo[live] = fi.exp_lower(x[0][live])
    e_hi[live] = np.minimum(fi.exp_upper(np.minimum(x[1][live], 0.0)), 1.0)
    num = []
    for k in range(lf.weights.shape[1]):
        wk = lf.weights[None, :, k]
        # e >= 0, so the product's ends are e_lo w and e_hi w, ordered by w's sign
        a, b = e_lo * wk, e_hi * wk
        num.append(fi.sum_interval((down(np.minimum(a, b)), up(np.maximum(a, b))), axis=1))
    num = (np.stack([v[0] for v in num], axis=1), np.stack([v[1] for v in num], axis=1))
    den = (fi.sum_lower(e_lo, axis=1)[:, None], fi.sum_upper(e_hi, axis=1)[:, None])
    # num / den with den > 0: the ends are num / den_hi or num / den_lo, by num's sign
    with np.errstate(divide="ignore", invalid="ignore"):
        cand = np.stack([num[0] / den[0], num[0] / den[1], num[1] / den[0], num[1] / den[1]])
    ratio = (down(cand.min(axis=0)), up(cand.max(axis=0)))
    if lf.kind == "rhythmic":
        return ratio
    return fi.mul(point(s[:, None]), ratio)


def _slope_near_zero(lf: _Leaf, s_T: float) -> float:
    """An upper bound of ``||F'||`` on ``[0, s_T]`` (cells of `dmp.slope_bound`), or inf
    (also when that private helper is missing or answers out of shape)."""
    if _cell_bounds is None:
        return math.inf
    edges = np.linspace(0.0, s_T, TAIL_CELLS + 1)
    edges[-1] = s_T
    with np.errstate(all="ignore"):
        try:
            bound, _ = _cell_bounds("discrete", lf.weights, lf.alpha_s, edges[:-1], edges[1:])
            bound = np.asarray(bound, float)
        except (TypeError, ValueError):
            return math.inf
    if bound.shape != (TAIL_CELLS,) or np.any(np.isnan(bound)) or np.any(bound < 0):
        return math.inf
    top = float(bound.max())
    return top if math.isfinite(top) else math.inf


def _step_map(a: Fraction, lam: Fraction, h: Fraction):
    """Float enclosures of ``E = e^{A1 h}`` (4 entries) and ``g = int_0^h e^{A1 u} e2 du``."""
    b = lam * lam / a
    q = (-_arb(lam * h)).exp()
    e11 = q * _arb(1 + lam * h)
    e12 = q * _arb(a * h)
    e21 = -q * _arb(b * h)
    e22 = q * _arb(1 - lam * h)
    g1 = _arb(a) * (1 - _arb(1 + lam * h) * q) / _arb(lam * lam)
    g2 = _arb(h) * q
    return [_iv(v) for v in (e11, e12, e21, e22)], [_iv(v) for v in (g1, g2)]


def _nominal(x0, w, lam: Fraction, a: Fraction, h: Fraction) -> np.ndarray:
    """Float nominal states (2, K + 1, n) from the closed form ``E^m = q^m (I + m h N)``,
    ``xh_k = E^k x0 + sum_{j<k} E^{k-1-j} g w_j^T`` (any float approximation will do: the
    residuals are enclosed afterwards)."""
    lf, af, hf = float(lam), float(a), float(h)
    q = math.exp(-lf * hf)
    Nm = np.array([[lf, af], [-lf * lf / af, -lf]])
    g = np.array([af * (1 - (1 + lf * hf) * q) / lf**2, hf * q])
    K = w.shape[0]
    wp = np.vstack([w, np.zeros((1, w.shape[1]))])  # w_K never enters xh_0..xh_K
    P = lfilter([0.0, 1.0], [1.0, -q], wp, axis=0)  # sum_j q^{k-1-j} w_j
    Q = lfilter([0.0, 0.0, q], [1.0, -2 * q, q * q], wp, axis=0)  # sum (k-1-j) q^{k-1-j} w_j
    k = np.arange(K + 1)[:, None]
    qk = q ** k
    Nx0, Ng = Nm @ x0, Nm @ g
    out = np.empty((2, K + 1, x0.shape[1]))
    for r in range(2):
        out[r] = qk * (x0[r] + k * hf * Nx0[r]) + g[r] * P + hf * Ng[r] * Q
    out[:, 0] = x0  # exactly: the error recursion starts from D_0 = 0
    return out


def _kernels(a: Fraction, lam: Fraction, h: Fraction, M: int):
    """Upper bounds of ``int_{mh}^{(m+1)h} k_y`` and ``|k_z|`` for m < M, and of their
    masses beyond M h (arb closed forms)."""
    A, L, H = _arb(a), _arb(lam), _arb(h)
    inv_l2 = 1 / (L * L)

    def phi(u):  # int_u^inf a x e^{-l x} dx = a (1 + l u) e^{-l u} / l^2
        return A * (1 + L * u) * (-L * u).exp() * inv_l2

    def psi(u):  # u e^{-l u}: the antiderivative of (1 - l u) e^{-l u}
        return u * (-L * u).exp()

    ky, kz = np.empty(M), np.empty(M)
    peak = 1 / L
    prev_phi, prev_psi = phi(arb(0)), psi(arb(0))
    for m in range(M):
        u1 = H * (m + 1)
        nphi, npsi = phi(u1), psi(u1)
        ky[m] = _upper(prev_phi - nphi)
        u0 = H * m
        if u0 < peak < u1 or peak.overlaps(u0) or peak.overlaps(u1):
            top = psi(peak)
            kz[m] = _upper((top - prev_psi) + (top - npsi))
        else:
            kz[m] = _upper(abs(npsi - prev_psi))
        prev_phi, prev_psi = nphi, npsi
    u = H * M
    if not u > peak:
        raise ArithmeticError("the kernel span must pass the z kernel's sign change")
    return ky, kz, _upper(phi(u)), _upper(psi(u))


def _powers(x: Fraction, K: int):
    """Float enclosures (lo, hi) of ``e^{-x k}``, k = 0..K: blocks of q^i times (q^B)^j."""
    B = max(1, int(math.isqrt(K + 1)))
    q = (-_arb(x)).exp()
    small = [arb(1)]
    for _ in range(B - 1):
        small.append(small[-1] * q)
    qB = small[-1] * q
    big = [arb(1)]
    for _ in range(K // B):
        big.append(big[-1] * qB)
    s_iv = np.array([_iv(v) for v in small])
    b_iv = np.array([_iv(v) for v in big])
    lo = fi.mul((b_iv[:, None, 0], b_iv[:, None, 1]), (s_iv[None, :, 0], s_iv[None, :, 1]))
    lo_k, hi_k = lo[0].ravel()[:K + 1], lo[1].ravel()[:K + 1]
    return np.maximum(lo_k, 0.0), np.minimum(hi_k, 1.0)


def _divide(iv, b: Fraction):
    """Float enclosure of an interval vector divided by the exact b > 0."""
    B = _arb(b)
    lo = np.array([down(float((arb(v) / B).lower())) for v in iv[0]])
    hi = np.array([up(float((arb(v) / B).upper())) for v in iv[1]])
    return lo, hi


def _shift(iv, c):
    return fi.sub(iv, point(c))


def _dist_rows(X, iv):
    """Upper bounds of ``||X_k - v||`` over v in the interval vector iv, rows of X (P, n)."""
    d = fi.sub(point(X), (np.asarray(iv[0])[None, :], np.asarray(iv[1])[None, :]))
    return _norm_rows(np.maximum(np.abs(d[0]), np.abs(d[1])))


def _norm_rows(m):
    """Upper bounds of the Euclidean norms of the rows of a nonnegative array (P, n)."""
    return up(np.sqrt(fi.sum_upper(up(m * m), axis=1)))


def _dyadic_below(x: float) -> float:
    return 2.0 ** math.floor(math.log2(x))


def _dyadic_above(x: float) -> float:
    return 2.0 ** math.ceil(math.log2(x))


def _arb(x: Fraction) -> arb:
    x = Fraction(x)
    return arb(x.numerator) / arb(x.denominator)


def _iv(x: arb) -> tuple[float, float]:
    """Outward float bounds of an arb ball."""
    return down(float(x.lower())), up(float(x.upper()))


def _frac_iv(x: Fraction) -> tuple[float, float]:
    return _iv(_arb(x))


def _upper(x: arb) -> float:
    return up(float(x.upper()))
