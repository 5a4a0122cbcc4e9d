"""The SOS program for a polynomial contraction metric, as a cvxpy problem.

Unknowns: the coefficients c of M(x) (or M fixed), Gram matrices for the
three conditions of `contraction._sos_exact` (metric lower bound, rate,
upper bound kappa), and the margins. The rate lambda is a cvxpy Parameter,
so bisection over lambda re-solves the same compiled problem.

Coefficient matching is exact: every linear map below is built from exact
rational polynomial arithmetic and only converted to floats for the solver.
"""

from __future__ import annotations

import warnings
from fractions import Fraction

import cvxpy as cp
import numpy as np
import scipy.sparse as sps

from contraction._sos_poly import add_exp, degree, monomials, pdiff, pmul
from contraction.deadline import solver_options

#: Gram matrices are kept this far inside the PSD cone while searching
#: (the "margin" that absorbs rounding); the verified certificate only
#: needs exact PSD.
GRAM_MARGIN_SEARCH = 1e-4
GRAM_MARGIN_FIXED = 1e-5
EPS_RATE_SEARCH = 1e-3
EPS_RATE_FIXED = 5e-4
#: Bound on the Finsler multiplier's coefficients (units of the normalised metric).
RHO_BOUND = 1e6
#: Objective weight of |rho| (see `SOSProgram`).
RHO_WEIGHT = 1e-4


class Keys:
    """Index of coefficients (i, j, exponent) of a symmetric polynomial matrix."""

    def __init__(self):
        self.index: dict = {}

    def __call__(self, key) -> int:
        if key not in self.index:
            self.index[key] = len(self.index)
        return self.index[key]

    def __len__(self):
        return len(self.index)


class Triplets:
    """Sparse matrix under construction (rows are Keys, fixed column count)."""

    def __init__(self, ncols: int):
        self.ncols = ncols
        self.rows: list[int] = []
        self.cols: list[int] = []
        self.vals: list[float] = []

    def add(self, row: int, col: int, val):
        self.rows.append(row)
        self.cols.append(col)
        self.vals.append(float(val))

    def matrix(self, nrows: int) -> sps.csr_matrix:
        return sps.csr_matrix((self.vals, (self.rows, self.cols)), shape=(nrows, self.ncols))


def metric_parameters(n: int, deg: int, exclude=()) -> list[tuple[int, int, tuple[int, ...]]]:
    """Parameters of a symmetric polynomial metric: (i, j, exponent), i <= j.

    States in `exclude` (periodic ones) do not appear in the metric.
    """
    mons = [e for e in monomials(n, deg) if all(e[k] == 0 for k in exclude)]
    return [(i, j, e) for i in range(n) for j in range(i, n) for e in mons]


def lie_operator(fdicts: list[dict], i: int, j: int, e: tuple[int, ...],
                 dual: bool = False) -> dict:
    """L(B) = Bdot + J^T B + B J for B = x^e (E_ij + E_ji) (or E_ii x^e).

    With `dual`, the operator of the dual metric W = M^-1 instead:
    L*(B) = -Bdot + J B + B J^T (W L(M) W = L*(W) for W = M^-1).

    Returns
    -------
    dict (p, q) -> polynomial, p <= q
    """
    n = len(fdicts)
    mono = {e: Fraction(1)}
    b = {}
    b[(i, j)] = mono
    b[(j, i)] = mono
    jac = [[pdiff(fdicts[k], p) for p in range(n)] for k in range(n)]
    bdot = {}
    for k in range(n):
        bdot = _padd(bdot, pmul(pdiff(mono, k), fdicts[k]))
    out = {}
    for p in range(n):
        for q in range(p, n):
            acc = {}
            if (p, q) in b:
                acc = {ex: -v for ex, v in bdot.items()} if dual else dict(bdot)
            for k in range(n):
                if dual:
                    if (k, q) in b:  # (J B)_pq = sum_k J_pk B_kq
                        acc = _padd(acc, pmul(jac[p][k], b[(k, q)]))
                    if (p, k) in b:  # (B J^T)_pq = sum_k B_pk J_qk
                        acc = _padd(acc, pmul(b[(p, k)], jac[q][k]))
                    continue
                if (k, q) in b:  # (J^T B)_pq = sum_k J_kp B_kq
                    acc = _padd(acc, pmul(jac[k][p], b[(k, q)]))
                if (p, k) in b:  # (B J)_pq = sum_k B_pk J_kq
                    acc = _padd(acc, pmul(b[(p, k)], jac[k][q]))
            if acc:
                out[(p, q)] = acc
    return out


def _padd(p, q):
    out = dict(p)
    for e, c in q.items():
        out[e] = out.get(e, 0) + c
    return {e: c for e, c in out.items() if c}


def half_degrees(d: int, fdeg: int, boxed: bool, multiplier_degree: int | None,
                 rho_degree: int | None = None, w_degree: int = 0) -> dict:
    """Gram and multiplier half-degrees per condition.

    The rate condition has x-degree d + fdeg - 1 (Mdot and J^T M), the others d;
    with a Finsler term rho(x) w w^T at least deg rho + 2 deg w.
    On a box the Gram basis goes up to ceil(D/2) and the multipliers
    (times g_k of degree 2) one lower; globally floor(D/2), no multipliers.
    """
    out = {}
    drate = max(d, d + fdeg - 1)
    if rho_degree is not None:
        drate = max(drate, rho_degree + 2 * w_degree)
    for name, dd in (("metric", d), ("rate", drate), ("upper", d)):
        h = -(-dd // 2) if boxed else dd // 2
        hm = (h - 1 if multiplier_degree is None else multiplier_degree) if boxed else -1
        out[name] = (h, hm)
    return out


#: Memory the solver may use; a larger program is refused before it is built.
MEMORY_LIMIT = 4e9


def program_size(n: int, deg: int, fdeg: int, boxed: bool, *, with_upper: bool = True,
                 multiplier_degree: int | None = None, rho_degree: int | None = None,
                 dual: bool = False, used: int | None = None) -> tuple[list[int], float]:
    """Sizes of the PSD blocks of the SOS program and the solver's memory, estimated
    before anything is built (an upper bound: every state assumed used).

    Clarabel keeps, per PSD block of side N, a dense block of its scaling in the
    KKT system: (N (N + 1) / 2)^2 numbers, times about 3 for the factorisation.

    Returns
    -------
    sides : list of int
        Side of every Gram and multiplier matrix.
    bytes : float
        Estimated memory of the solve.
    """
    from math import comb

    halves = half_degrees(deg, fdeg, boxed, multiplier_degree, rho_degree,
                          fdeg if dual else deg + fdeg)
    names = ("metric", "rate", "upper") if with_upper else ("metric", "rate")
    k = n if used is None else used
    sides = []
    for name in names:
        h, hm = halves[name]
        sides.append(n * comb(n + h, h))
        if boxed and hm >= 0:
            sides += [n * comb(n + hm, hm)] * k
    return sides, 8.0 * 3 * sum((s * (s + 1) // 2) ** 2 for s in sides)


class SOSProgram:
    """cvxpy problem for one system, region and metric degree.

    Parameters
    ----------
    fdicts : list of dict, length n
        Exact vector field.
    gs : list of dict or None
        Box constraints g_k(x) >= 0 (None for global).
    deg : int
        Metric degree.
    metric : list of float or None
        Fixed metric coefficients (ordered as `metric_parameters`); None to
        search for M with normalisation M >= I.
    with_upper : bool
        Include kappa I - M >= 0 (gives a rigorous cond bound).
    cond_bound : float or None
        Require cond(M) <= cond_bound (needs `with_upper`).
    multiplier_degree : int or None
        Half-degree of the S-procedure multipliers (default: Gram degree - 1).
    rho_degree : int or None
        Transverse contraction: add the Finsler term rho(x) w w^T with a free
        polynomial rho of this degree to the rate condition, so it only needs
        to hold for dx orthogonal to w: w = M f (primal, fixed metric only,
        since the term is bilinear in M) or w = f (dual).
    exclude : tuple of int
        States the searched metric must not depend on (periodic states: a
        polynomial in an angle is not periodic).
    dual : bool
        The unknown is the dual metric W = M^-1 (operator `lie_operator` with
        dual=True); then the Finsler term is linear and W can be searched.
    """

    def __init__(self, fdicts, gs, deg, metric=None, with_upper=True, cond_bound=None,
                 multiplier_degree=None, rho_degree=None, dual=False, exclude=()):
        n = len(fdicts)
        self.n = n
        self.gs = gs
        self.fixed = metric is not None
        self.params = metric_parameters(n, deg, () if metric is not None else exclude)
        fdeg = max(degree(p) for p in fdicts)
        if rho_degree is not None and metric is None and not dual:
            raise ValueError("the primal Finsler term needs a fixed metric (bilinear in M)")
        self.dual = dual
        self.halves = half_degrees(deg, fdeg, gs is not None, multiplier_degree, rho_degree,
                                   fdeg if dual else deg + fdeg)
        # a fixed metric and f that ignore a state give identities free of it:
        # no monomials in it and no multiplier for its box constraint
        used = {k for p in fdicts for e in p for k in range(n) if e[k]}
        if metric is not None:
            used |= {k for (_, _, e), v in zip(self.params, metric, strict=True) if v
                     for k in range(n) if e[k]}
        else:
            used |= {k for (_, _, e) in self.params for k in range(n) if e[k]}
        self.used = used

        def mons(h):
            return [e for e in monomials(n, h) if all(e[k] == 0 or k in used for k in range(n))]

        self.rho_basis = mons(rho_degree) if rho_degree is not None else []
        self.rho = cp.Variable(len(self.rho_basis), name="rho") if self.rho_basis else None
        names = ("metric", "rate", "upper") if with_upper else ("metric", "rate")
        margin = GRAM_MARGIN_FIXED if self.fixed else GRAM_MARGIN_SEARCH
        self.eps_rate = EPS_RATE_FIXED if self.fixed else EPS_RATE_SEARCH
        self.lam = cp.Parameter(nonneg=True, name="lam")
        npar = len(self.params)
        if self.fixed:
            c = np.asarray(metric, float)
            self.eps_metric = cp.Variable(nonneg=True, name="eps_metric")
        else:
            c = cp.Variable(npar, name="c")
            self.eps_metric = 1.0
        self.c = c
        self.kappa = cp.Variable(nonneg=True, name="kappa") if with_upper else None
        lie = [lie_operator(fdicts, i, j, e, dual) for (i, j, e) in self.params]

        self.bases = {}
        self.grams = {}
        constraints = []
        for name in names:
            keys = Keys()
            h, hm = self.halves[name]
            basis = mons(h)
            mbasis = mons(hm)
            self.bases[name] = (basis, mbasis)
            N = n * len(basis)
            q = cp.Variable((N, N), symmetric=True, name=f"Q_{name}")
            constraints.append(q - margin * np.eye(N) >> 0)
            mults = []
            if gs is not None and mbasis:
                Nm = n * len(mbasis)
                for k in range(len(gs)):
                    if k not in used:
                        mults.append(None)
                        continue
                    s = cp.Variable((Nm, Nm), symmetric=True, name=f"S_{name}_{k}")
                    constraints.append(s - margin * np.eye(Nm) >> 0)
                    mults.append(s)
            self.grams[name] = (q, mults)
            # linear pieces: metric coefficients, identity, Grams
            tm = Triplets(npar)   # M itself
            tl = Triplets(npar)   # L(M) = Mdot + J^T M + M J
            for col, (i, j, e) in enumerate(self.params):
                tm.add(keys((i, j, e)), col, 1)
                if name == "rate":
                    for (p, qq), poly in lie[col].items():
                        for ee, val in poly.items():
                            tl.add(keys((p, qq, ee)), col, val)
            ident = [keys((i, i, (0,) * n)) for i in range(n)]
            tq = _gram_triplets(keys, basis, n, {(0,) * n: Fraction(1)})
            ts = [_gram_triplets(keys, mbasis, n, g) if s is not None else None
                  for g, s in zip((gs or [])[:len(mults)], mults, strict=True)]
            tr = None
            if name == "rate" and self.rho is not None:
                tr = _finsler_triplets(keys, fdicts, self.params,
                                       None if dual else c, self.rho_basis)
            nk = len(keys)
            eye = np.zeros(nk)
            eye[ident] = 1.0
            P = tm.matrix(nk)
            rhs = tq.matrix(nk) @ cp.vec(q, order="F")
            for t, s in zip(ts, mults, strict=True):
                if s is not None:
                    rhs = rhs + t.matrix(nk) @ cp.vec(s, order="F")
            if name == "metric":
                lhs = P @ c - self.eps_metric * eye
            elif name == "rate":
                L = tl.matrix(nk)
                lhs = -(L @ c) - 2 * self.lam * (P @ c) - self.eps_rate * eye
                if tr is not None:
                    lhs = lhs + tr.matrix(nk) @ self.rho
            else:
                lhs = self.kappa * eye - P @ c
            constraints.append(lhs == rhs)
        if self.rho is not None:
            # bounded multiplier: otherwise the solution set is unbounded in rho
            # (a large rho only helps) and interior-point iterates drift off
            constraints.append(cp.abs(self.rho) <= RHO_BOUND)
        if cond_bound is not None and self.kappa is not None:
            constraints.append(self.kappa <= cond_bound * self.eps_metric)
        if self.kappa is not None:
            cost = self.kappa - self.eps_metric if self.fixed else self.kappa
        elif self.fixed:
            cost = -self.eps_metric
        else:
            # keep an unbounded (global) search bounded: smallest M at the origin
            cost = sum(c[k] for k, (i, j, e) in enumerate(self.params)
                       if i == j and sum(e) == 0)
        if self.rho is not None:
            # a small price on rho picks the least multiplier that works, so the
            # optimal set is bounded (a larger rho always helps)
            cost = cost + RHO_WEIGHT * cp.sum(cp.abs(self.rho))
        obj = cp.Minimize(cost)
        self.problem = cp.Problem(obj, constraints)

    def solve(self, lam: float) -> str:
        """Solve at rate `lam` with CLARABEL; returns the cvxpy status.

        The fixed-metric solve (whose Grams get rounded) first tries tighter
        tolerances, so the margins are not eaten by solver inaccuracy, and
        falls back to the defaults if CLARABEL does not converge with them.
        """
        self.lam.value = float(lam)
        tight = {"tol_feas": 1e-10, "tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10}
        status = "not solved"
        for opts in ([tight, {}] if self.fixed else [{}]):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # inaccurate statuses are reported, not used
                    # warm_start=False: a reused CLARABEL instance keeps the old
                    # equilibration, which made re-solves at a new rate inaccurate
                    self.problem.solve(solver="CLARABEL", warm_start=False, **opts,
                                       **solver_options())
                status = self.problem.status
            except cp.error.SolverError as err:
                status = f"solver error: {err}"
            if status == "optimal":
                break
        return status

    def metric_values(self) -> np.ndarray:
        return np.asarray(self.c.value if not self.fixed else self.c, float)

    def gram_values(self) -> dict:
        """name -> (Q array, [S arrays]); unused multipliers are zero."""
        out = {}
        for name, (q, mults) in self.grams.items():
            nm = self.n * len(self.bases[name][1])
            out[name] = (np.asarray(q.value),
                         [np.asarray(s.value) if s is not None else np.zeros((nm, nm))
                          for s in mults])
        return out


def _finsler_triplets(keys: Keys, fdicts, params, coeffs, rho_basis) -> Triplets:
    """Map rho coefficients -> coefficients of rho(x) w w^T.

    w = M f for a fixed metric (coefficients `coeffs`, floats), w = f (exact)
    when `coeffs` is None (dual formulation).
    """
    n = len(fdicts)
    if coeffs is None:
        w = fdicts
    else:
        m = [[{} for _ in range(n)] for _ in range(n)]
        for (i, j, e), v in zip(params, coeffs, strict=True):
            if v:
                m[i][j][e] = float(v)
                m[j][i][e] = float(v)
        w = [{} for _ in range(n)]
        for i in range(n):
            for j in range(n):
                w[i] = _padd(w[i], pmul(m[i][j], fdicts[j]))
    t = Triplets(len(rho_basis))
    for i in range(n):
        for j in range(i, n):
            wij = pmul(w[i], w[j])
            for col, b in enumerate(rho_basis):
                for e, v in wij.items():
                    t.add(keys((i, j, add_exp(e, b))), col, v)
    return t


def _gram_triplets(keys: Keys, basis, n: int, g: dict) -> Triplets:
    """Map vec(Q) (column-major) -> coefficients of g(x) G(Q)."""
    nb = len(basis)
    N = n * nb
    t = Triplets(N * N)
    for i in range(n):
        for j in range(i, n):
            for a in range(nb):
                for b in range(nb):
                    r, col = i * nb + a, j * nb + b
                    e = add_exp(basis[a], basis[b])
                    for eg, cg in g.items():
                        t.add(keys((i, j, add_exp(e, eg))), r + col * N, cg)
    return t
