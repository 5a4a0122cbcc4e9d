"""Cell evaluators: rigorous lower bounds of a metric's rate on one box.

Three forms are used, all pointwise conditions on x (and t):

* contraction with metric M(x, t):
  ``Mdot + J^T M + M J + 2 lambda M <= 0``; the rate at x is the largest such
  lambda, i.e. ``-lambda_max(S, M) / 2`` with ``S = Mdot + J^T M + M J``.
* transverse contraction in 2-D: the directions dx with ``dx^T M f = 0`` are
  spanned by ``v = R M f`` (R the 90 degree rotation), so the condition is the
  scalar ``v^T S v + 2 lambda v^T M v <= 0`` and the rate at x is
  ``-v^T S v / (2 v^T M v)`` (requires ``f != 0``, enforced by the enclosure:
  a denominator interval containing 0 gives no bound).
* transverse contraction in n-D: the projected form of `TransverseRateProjected`.

A constant metric enters the graphs as symbolic parameters evaluated at exact
point intervals, so no CasADi constant folding touches the rational entries; so
does every constant of f and of a state-dependent metric (`contraction.as_written`:
enclosures of what each constant stands for, nothing folded before differentiation).
"""

from __future__ import annotations

from fractions import Fraction

import casadi as ca
import numpy as np
import scipy.linalg as sla
from flint import arb

from contraction.as_written import lift
from contraction.exact import to_dyadic
from contraction.imatrix import ball_ldl_positive, negative_definite
from contraction.interval_graph import MeanValueFunction, box_args
from contraction.intervals import exact_interval, iadd, idiv, imul, ineg, point
from contraction.system import System


def arb_to_fraction(a: arb) -> Fraction:
    """Exact value of an exact arb point."""
    man, exp = a.mid().man_exp()
    man, exp = int(man), int(exp)
    return Fraction(man) * Fraction(2) ** exp


def fraction_floor(v: Fraction, bits: int = 40) -> Fraction:
    """Dyadic rational <= v with about `bits` significant bits."""
    if v == 0:
        return Fraction(0)
    e = abs(v.numerator).bit_length() - abs(v.denominator).bit_length() - bits
    q = Fraction(2) ** e
    return Fraction((v / q).__floor__()) * q


def metric_derivative(system: System, metric: ca.SX, f: ca.SX | None = None) -> ca.SX:
    """Mdot = sum_i dM/dx_i f_i + dM/dt, shape (n, n) (f: the vector field to use,
    default ``system.f``)."""
    n = system.n
    vec = ca.reshape(metric, n * n, 1)
    d = ca.mtimes(ca.jacobian(vec, system.x), system.f if f is None else f) + \
        ca.jacobian(vec, system.t)
    return ca.reshape(d, n, n)


def _probe_points(lo, hi) -> list[np.ndarray]:
    """Centre and corners (all for d <= 3, else the two extreme ones) of a cell."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    pts = [(lo + hi) / 2]
    d = lo.size
    if d <= 3:
        for k in range(2**d):
            pts.append(np.where([(k >> i) & 1 for i in range(d)], hi, lo))
    else:
        pts += [lo, hi]
    return pts


def sampled_min(evaluator, lo, hi) -> tuple[float, np.ndarray]:
    """Smallest float rate at the probe points of a cell (evidence only)."""
    best, where = np.inf, None
    for p in _probe_points(lo, hi):
        v = evaluator.sampled(p)
        if where is None or v < best:
            best, where = v, p
    return best, where


class _Base:
    """Common input handling: state box, optional time interval, constant metric."""

    def __init__(self, system: System, metric, t_range):
        self.system, self.n = system, system.n
        self.t_range = t_range
        self.time_varying = not system.is_autonomous
        if isinstance(metric, ca.SX):
            self.const = None
            self.param = None
            self.lifted = lift(system, metric)
            self.metric_sx = self.lifted.exprs[0]
        else:
            self.const = [[Fraction(v) for v in row] for row in metric]
            self._const_args = [exact_interval(self.const[i][j], self.const[i][j])
                                for j in range(self.n) for i in range(self.n)]
            self.param = ca.SX.sym("M", self.n, self.n)
            self.lifted = lift(system)
            self.metric_sx = self.param
        # the graphs below are built from these: every constant a parameter
        self.f = self.lifted.f
        self.jac = self.lifted.jacobian(system.x)
        self._p_intervals = self.lifted.interval_args()
        self._p_values = self.lifted.values()
        if self.time_varying and t_range is None:
            raise ValueError("time-varying system needs t_range")

    def relevance(self, graph: ca.SX) -> np.ndarray:
        """Which box coordinates (states, then time) `graph` depends on, shape (d,)."""
        z = ca.vertcat(*self._box_inputs())
        return np.array([bool(ca.depends_on(graph, z[k])) for k in range(z.numel())])

    def _box_inputs(self):
        return [self.system.x] + ([self.system.t] if self.time_varying else [])

    def _inputs(self):
        return self._box_inputs() + self._fixed()

    def _enclose(self, lo, hi):
        c = (np.asarray(lo, float) + np.asarray(hi, float)) / 2
        out = self.ifun(self._args(lo, hi), self._args(c, c))
        spread = getattr(self.ifun, "spread", None)
        self.last_split = int(np.argmax(spread)) if spread and max(spread) > 0 else None
        return out

    def split_hint(self):
        """Coordinate that caused most of the last cell's enclosure width, or None."""
        return getattr(self, "last_split", None)

    def _fixed(self):
        return ([self.param] if self.param is not None else []) + [self.lifted.p]

    def _args(self, lo, hi):
        """lo, hi of shape (n,) or (n+1,) with time last."""
        args = box_args(lo, hi)
        if self.param is not None:
            # column-major, as CasADi flattens the symbol; an enclosure of the exact entry
            # (a point for the dyadic entries of a searched metric)
            args += self._const_args
        return args + self._p_intervals

    def _point_args(self, p):
        p = np.asarray(p, float)
        x = p[: self.n]
        t = p[self.n] if self.time_varying else 0.0
        extra = [np.array(self.const, float)] if self.param is not None else []
        return [x] + ([t] if self.time_varying else []) + extra + [self._p_values]


def _balanced(s_iv, m_iv):
    """The pencil (S, M) under the congruence D^-1 . D^-1, D a power-of-two diagonal
    with D_ii^2 close to M_ii.

    Congruence keeps the generalized eigenvalues and every definiteness fact, and a
    power of two scales an arb endpoint exactly; but the midpoint-radius bounds below
    are not scale invariant, and without it a metric with cond 1e9 (a cascade with a
    strong coupling) has its rate swamped by the radii of its large rows.
    """
    n = len(m_iv)
    d = []
    for i in range(n):
        mid = (float(m_iv[i][i][0]) + float(m_iv[i][i][1])) / 2
        d.append(int(round(np.log2(mid) / 2)) if np.isfinite(mid) and mid > 0 else 0)
    if not any(d):
        return s_iv, m_iv

    def scaled(q):
        out = []
        for i in range(n):
            row = []
            for j in range(n):
                k = arb(2) ** (-(d[i] + d[j]))
                row.append((q[i][j][0] * k, q[i][j][1] * k))
            out.append(row)
        return out

    return scaled(s_iv), scaled(m_iv)


class ContractionRate(_Base):
    """Lower bound of ``-lambda_max(S(x), M(x)) / 2`` over a cell.

    Parameters
    ----------
    system : System
    metric : casadi.SX (n, n) in system.x (and t), or nested lists of Fraction (n, n)
    t_range : (float, float) or None
    """

    def __init__(self, system: System, metric, t_range=None):
        super().__init__(system, metric, t_range)
        m = self.metric_sx
        jac = self.jac
        s = metric_derivative(system, m, self.f) if self.const is None else \
            ca.SX.zeros(self.n, self.n)
        s = s + ca.mtimes(jac.T, m) + ca.mtimes(m, jac)
        out = ca.vertcat(s, m)
        self.ifun = MeanValueFunction(out, self._box_inputs(), self._fixed())
        if self.const is not None:
            # judge S_ij on the scale of sqrt(M_ii M_jj) (the balanced pencil that
            # `_bound` tests), and M (constant) not at all
            d = [abs(float(self.const[i][i])) ** 0.5 or 1.0 for i in range(self.n)]
            wts = np.zeros((2 * self.n, self.n))
            for i in range(self.n):
                for j in range(self.n):
                    wts[i, j] = 1.0 / (d[i] * d[j])
            self.ifun.row_weights = list(wts.ravel(order="F"))
        self.ffun = ca.Function("SM", self._inputs(), [s, m])
        self.n_instructions = self.ifun.n_instructions
        self.relevant = self.relevance(out)
        self.tfun = None
        if self.const is None:
            # a state/time-dependent M: enclose S + 2 lambda M as ONE graph (lambda a
            # point parameter) so its forms keep the correlation between S and M
            self.lam = ca.SX.sym("lam")
            self.tfun = MeanValueFunction(s + 2 * self.lam * m, self._box_inputs(),
                                          self._fixed() + [self.lam])

    def sampled(self, p) -> float:
        """Float rate at one point p (state, then time if time-varying)."""
        s, m = (np.array(v) for v in self.ffun(*self._point_args(p)))
        try:
            mu = sla.eigh((s + s.T) / 2, (m + m.T) / 2, eigvals_only=True)[-1]
        except (np.linalg.LinAlgError, ValueError):
            return -np.inf
        return float(-mu / 2)

    def __call__(self, lo, hi):
        n = self.n
        iv = self._enclose(lo, hi)
        s_iv, m_iv = iv[:n], iv[n:]
        samp, centre = sampled_min(self, lo, hi)
        # M positive definite on the whole cell (ball LDL^T of the enclosure)
        try:
            balls = [[arb.union(*m_iv[i][j]) for j in range(n)] for i in range(n)]
        except Exception:  # noqa: BLE001 - nan enclosures
            return None, samp, centre
        if any(not b.is_finite() for row in balls for b in row) or not ball_ldl_positive(balls):
            return None, samp, centre
        if self.tfun is not None:
            b = self._bound_joint(lo, hi, samp)
            if b is not None:
                return b, samp, centre
        return self._bound(s_iv, m_iv), samp, centre

    def _bound_joint(self, lo, hi, samp: float) -> Fraction | None:
        """State-dependent M: try rates just below the cell's sampled minimum on the
        joint graph S + 2 lambda M (one evaluation per candidate)."""
        if not np.isfinite(samp):
            return None
        c = (np.asarray(lo, float) + np.asarray(hi, float)) / 2
        cell, centre = self._args(lo, hi), self._args(c, c)
        for k in (0.002, 0.01, 0.03, 0.1, 0.3):
            lam = to_dyadic(samp - k * (abs(samp) + 1e-9), bits=40)
            p = [point(float(lam))]
            if negative_definite(self.tfun(cell + p, centre + p)):
                return lam
        return None

    def refutes(self, p, claim: Fraction) -> bool:
        """Rigorous: the condition with rate `claim` fails at the point p.

        With v the float top generalized eigenvector at p (exact as floats),
        proves ``v^T (S + 2 claim M) v > 0`` by interval arithmetic at p.
        """
        n = self.n
        p = np.asarray(p, float)
        iv = self._enclose(p, p)
        s, m = (np.array(v) for v in self.ffun(*self._point_args(p)))
        try:
            _, vecs = sla.eigh((s + s.T) / 2 + 2 * float(claim) * (m + m.T) / 2)
        except (np.linalg.LinAlgError, ValueError):
            return False
        v = [point(float(c)) for c in vecs[:, -1]]
        c2 = (arb(2) * arb(claim.numerator) / arb(claim.denominator))
        c2 = (c2.lower(), c2.upper())
        total = (arb(0), arb(0))
        for i in range(n):
            for j in range(n):
                e = iadd(iv[i][j], imul(c2, iv[n + i][j]))
                total = iadd(total, imul(imul(v[i], v[j]), e))
        return bool(total[0] > 0)

    def _bound(self, s_iv, m_iv) -> Fraction | None:
        n = self.n
        s_iv, m_iv = _balanced(s_iv, m_iv)
        f = np.array([[[float(a), float(b)] for a, b in row] for row in s_iv + m_iv])
        if not np.all(np.isfinite(f)):
            return None
        mid, rad = f.mean(axis=2), (f[..., 1] - f[..., 0]) / 2
        cs, cm, rs, rm = mid[:n], mid[n:], rad[:n], rad[n:]
        try:
            ev = sla.eigh((cs + cs.T) / 2, (cm + cm.T) / 2, eigvals_only=True)
            lmin_m = np.linalg.eigvalsh((cm + cm.T) / 2)[0]
        except (np.linalg.LinAlgError, ValueError):
            return None
        lam0 = -ev[-1] / 2
        if lmin_m <= 0:
            return None
        spread = (rs.sum(axis=1).max() + 2 * abs(lam0) * rm.sum(axis=1).max()) / (2 * lmin_m)
        tiny = 1e-9 * (abs(lam0) + np.abs(cs).max() / lmin_m + 1e-300)
        # candidates from high to low; the first one proven is the cell's bound. The
        # radius correction `spread` is global (max row sum over lambda_min(M)) and can
        # be far too pessimistic when one decoupled state has a wide entry, so rates
        # just below the midpoint's are tried first (each try is one small LDL^T).
        near = [lam0 - d * (abs(lam0) + tiny) for d in (0.003, 0.02, 0.1)]
        far = [lam0 - mult * spread - tiny * mult for mult in (1.02, 1.5, 3.0, 10.0)]
        for cand in sorted({*near, *far}, reverse=True):
            lam = to_dyadic(cand, bits=40)
            la = (arb(float(2 * lam)), arb(float(2 * lam)))
            t = [[iadd(s_iv[i][j], imul(la, m_iv[i][j])) for j in range(n)] for i in range(n)]
            if negative_definite(t):
                return lam
        return None


class TransverseRate2D(_Base):
    """Lower bound of ``-v^T S v / (2 v^T M v)``, ``v = R M f``, over a cell (n = 2)."""

    def __init__(self, system: System, metric, t_range=None):
        super().__init__(system, metric, t_range)
        if self.n != 2:
            raise ValueError("TransverseRate2D needs a 2-state system")
        m = self.metric_sx
        jac = self.jac
        s = metric_derivative(system, m, self.f) if self.const is None else ca.SX.zeros(2, 2)
        s = s + ca.mtimes(jac.T, m) + ca.mtimes(m, jac)
        g = ca.mtimes(m, self.f)
        v = ca.vertcat(-g[1], g[0])
        num, den = ca.dot(v, ca.mtimes(s, v)), 2 * ca.dot(v, ca.mtimes(m, v))
        rate = -num / den
        # numerator and denominator are enclosed separately: each is smooth, so its
        # mean-value form is tight, while the natural form of the ratio loses den > 0
        self.ifun = MeanValueFunction(ca.vertcat(num, den, ca.vec(m)), self._box_inputs(),
                                      self._fixed())
        self.ffun = ca.Function("rate", self._inputs(), [rate])
        self.n_instructions = self.ifun.n_instructions
        self.relevant = self.relevance(ca.vertcat(num, den, ca.vec(m)))

    def sampled(self, p) -> float:
        v = float(self.ffun(*self._point_args(p)))
        return v if np.isfinite(v) else -np.inf

    def refutes(self, p, claim: Fraction) -> bool:
        """Rigorous: the transverse rate at the point p is below `claim`."""
        p = np.asarray(p, float)
        iv = self._enclose(p, p)
        r = idiv(ineg(iv[0][0]), iv[1][0])
        if r[1].is_nan():
            return False
        return bool(r[1] < arb(claim.numerator) / arb(claim.denominator))

    def __call__(self, lo, hi):
        iv = self._enclose(lo, hi)
        samp, centre = sampled_min(self, lo, hi)
        r = idiv(ineg(iv[0][0]), iv[1][0])  # no enclosure if den may vanish
        if self.const is None:
            m = [[arb.union(*iv[2 + i + 2 * j][0]) for j in range(2)] for i in range(2)]
            if any(not b.is_finite() for row in m for b in row) or not ball_ldl_positive(m):
                return None, samp, centre
        if r[0].is_nan() or not r[0].is_finite():
            return None, samp, centre
        return fraction_floor(arb_to_fraction(r[0])), samp, centre


def _transverse_basis(g: np.ndarray) -> np.ndarray:
    """Orthonormal basis (n, n-1) of the Euclidean complement of g (n,)."""
    q, _ = np.linalg.qr(np.column_stack([g, np.eye(g.size)]))
    return q[:, 1:g.size]


class TransverseRateProjected(_Base):
    """Lower bound of the transverse rate over a cell for any n (projected form).

    With g = M f, u = g / |g| and P = I - u u^T, the matrix
    ``T(x) = P (S + 2 lambda M) P - mu u u^T`` (mu > 0) is negative definite iff
    ``dx^T (S + 2 lambda M) dx < 0`` for every dx != 0 with ``dx^T M f = 0``:
    in the basis [u, u^perp], T = diag(-mu, transverse block). This is Finsler's
    condition with the multiplier eliminated, so no large multiplier amplifies
    enclosure widths. T is ONE graph (lambda, mu as point parameters), so the
    mean-value / Taylor forms keep the correlations inside the cell; requires
    f != 0 on the cell (else |g| has no positive enclosure and the cell fails).
    """

    def __init__(self, system: System, metric, t_range=None):
        super().__init__(system, metric, t_range)
        n, m = self.n, self.metric_sx
        jac = self.jac
        s = metric_derivative(system, m, self.f) if self.const is None else ca.SX.zeros(n, n)
        s = s + ca.mtimes(jac.T, m) + ca.mtimes(m, jac)
        g = ca.mtimes(m, self.f)
        self.lam, self.mu = ca.SX.sym("lam"), ca.SX.sym("mu")
        uu = ca.mtimes(g, g.T) / ca.dot(g, g)
        proj = ca.SX.eye(n) - uu
        tmat = ca.mtimes(ca.mtimes(proj, s + 2 * self.lam * m), proj) - self.mu * uu
        self.tfun = MeanValueFunction(tmat, self._box_inputs(),
                                      self._fixed() + [self.lam, self.mu])
        self.mfun = MeanValueFunction(m, self._box_inputs(), self._fixed())
        self.ffun = ca.Function("SMg", self._inputs(), [s, m, g])
        self.n_instructions = self.tfun.n_instructions
        self.relevant = self.relevance(ca.vertcat(ca.vec(tmat), ca.vec(m)))

    def _point(self, p):
        s, m, g = (np.array(v) for v in self.ffun(*self._point_args(p)))
        return (s + s.T) / 2, (m + m.T) / 2, g.ravel()

    def _transverse_eigs(self, p, lam=0.0):
        s, m, g = self._point(p)
        b = _transverse_basis(g)
        return np.linalg.eigvalsh(b.T @ (s + 2 * lam * m) @ b)

    def sampled(self, p) -> float:
        s, m, g = self._point(p)
        if not (np.all(np.isfinite(s)) and np.linalg.norm(g) > 0):
            return -np.inf
        b = _transverse_basis(g)
        try:
            mu = sla.eigh(b.T @ s @ b, b.T @ m @ b, eigvals_only=True)[-1]
        except (np.linalg.LinAlgError, ValueError):
            return -np.inf
        return float(-mu / 2)

    def refutes(self, p, claim: Fraction) -> bool:
        """Rigorous: the transverse condition with rate `claim` fails at the point p.

        z^T T z > 0 for T = P (S + 2 c M) P - mu u u^T at p (exact projector P in
        interval arithmetic) gives w = P z with w^T M f = 0 and
        w^T (S + 2 c M) w >= z^T T z > 0.
        """
        n = self.n
        p = np.asarray(p, float)
        lam = float(claim)
        c_ball = arb(claim.numerator) / arb(claim.denominator)
        extra = [(c_ball.lower(), c_ball.upper()), point(1.0)]  # encloses the claim
        t = self.tfun(self._args(p, p) + extra, self._args(p, p) + extra)
        s, m, g = self._point(p)
        if not np.linalg.norm(g) > 0:
            return False
        u = g / np.linalg.norm(g)
        proj = np.eye(n) - np.outer(u, u)
        tf = proj @ (s + 2 * lam * m) @ proj - np.outer(u, u)
        z = [point(float(c)) for c in np.linalg.eigh(tf)[1][:, -1]]
        total = (arb(0), arb(0))
        for i in range(n):
            for j in range(n):
                total = iadd(total, imul(imul(z[i], z[j]), t[i][j]))
        return bool(total[0] > 0)

    def __call__(self, lo, hi):
        n = self.n
        samp, where = sampled_min(self, lo, hi)
        centre = (np.asarray(lo, float) + np.asarray(hi, float)) / 2
        if self.const is None:
            m_iv = self.mfun(self._args(lo, hi), self._args(centre, centre))
            balls = [[arb.union(*m_iv[i][j]) for j in range(n)] for i in range(n)]
            if any(not b.is_finite() for row in balls for b in row) or \
                    not ball_ldl_positive(balls):
                return None, samp, where
        lam0 = self.sampled(centre)
        if not np.isfinite(lam0):
            return None, samp, where
        for shrink in (0.005, 0.05, 0.3, 1.0):
            lam = to_dyadic(lam0 - shrink * (abs(lam0) + 1e-9), bits=40)
            ev = self._transverse_eigs(centre, float(lam))
            mu = to_dyadic(max(float(np.mean(np.abs(ev))), 1e-9), bits=20)
            extra = [point(float(lam)), point(float(mu))]
            t = self.tfun(self._args(lo, hi) + extra, self._args(centre, centre) + extra)
            if negative_definite(t):
                return lam, samp, where
        return None, samp, where
