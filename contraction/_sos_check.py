"""Solver-free exact re-check of SOS certificates (safe for a trusted checker).

Imports neither cvxpy nor the search code: only exact arithmetic (sympy,
fractions) and the exact conversion of the system (`contraction.symbolic`).
`check_sos_certificate` is re-exported by `contraction.sos`.
"""

from __future__ import annotations

from fractions import Fraction

import sympy as sp

from contraction._sos_coords import box_coordinates, field_to_unit, metric_to_unit
from contraction._sos_exact import verify_identities
from contraction._sos_poly import (
    box_constraints,
    fraction_str,
    padd,
    parse_polynomial,
    parse_rational,
    pmul,
    poly_from_sympy,
)
from contraction._sos_poly import degree as poly_degree
from contraction.periodic import periodicity_problem
from contraction.symbolic import polynomial_vector_field


def sos_to_json(data: dict) -> dict:
    """Certificate.extra form of the exact SOS data (strings for rationals)."""

    def mat(a):
        return [[fraction_str(v) for v in row] for row in a]

    out = {k: (fraction_str(v) if isinstance(v, Fraction) else v)
           for k, v in data.items() if k in ("eps_metric", "eps_rate", "kappa")}
    out["dual"] = bool(data.get("dual"))
    if data.get("rho") is not None:
        out["rho"] = [[list(e), fraction_str(v)] for e, v in data["rho"].items()]
    for name in ("metric", "rate", "upper"):
        if name in data:
            d = data[name]
            out[name] = {"basis": [list(e) for e in d["basis"]], "gram": mat(d["gram"]),
                         "mult_basis": [list(e) for e in d["mult_basis"]],
                         "mult_grams": [mat(s) for s in d["mult_grams"]]}
    return out


def sos_from_json(js: dict) -> dict:
    def mat(a):
        return [[Fraction(v) for v in row] for row in a]

    data = {"eps_metric": Fraction(js["eps_metric"]), "eps_rate": Fraction(js["eps_rate"]),
            "kappa": Fraction(js["kappa"]) if js.get("kappa") is not None else None,
            "dual": bool(js.get("dual", False))}
    if js.get("rho") is not None:
        data["rho"] = {tuple(e): Fraction(v) for e, v in js["rho"]}
    for name in ("metric", "rate", "upper"):
        if name in js:
            d = js[name]
            data[name] = {"basis": [tuple(e) for e in d["basis"]], "gram": mat(d["gram"]),
                          "mult_basis": [tuple(e) for e in d["mult_basis"]],
                          "mult_grams": [mat(s) for s in d["mult_grams"]]}
    return data


def check_sos_certificate(system, region, metric, rate, sos: dict,
                          property: str = "contraction") -> tuple[bool, list, str]:
    """Exact, solver-free re-check of a stored SOS certificate.

    Parameters
    ----------
    system : contraction.System
        Polynomial, autonomous.
    region : contraction.Box or None
        None for a global certificate.
    metric : list of list of str, shape (n, n)
        Metric entries (polynomials in the state names; parsed by a whitelist
        parser, never eval).
    rate : Fraction
    sos : dict
        ``Certificate.extra["sos"]``.
    property : {"contraction", "transverse_contraction"}
        A certificate with a Finsler multiplier only proves the latter.

    Returns
    -------
    ok : bool
    checks : list of str
    reason : str or None
    """
    pre: list[str] = []
    try:
        _, fpolys = polynomial_vector_field(system)
        data = sos_from_json(sos)
        if data["dual"]:  # identities are about W = M^-1; M must be its exact inverse
            m = [[parse_polynomial(e, system.names) for e in row] for row in sos["dual_metric"]]
            why = _inverse_error([[parse_rational(e, system.names) for e in row]
                                  for row in metric], m)
            if why:
                return False, [], f"metric is not the inverse of the dual metric: {why}"
            pre.append("metric is the exact inverse of the dual metric W; denominators are "
                       "multiples of det W > 0")
        else:
            m = [[parse_polynomial(e, system.names) for e in row] for row in metric]
    except (ValueError, KeyError, TypeError, ZeroDivisionError) as err:
        return False, [], f"cannot read certificate: {err}"
    if region is not None and region.periodic:
        why = periodicity_problem(system, region)
        if why is not None:
            return False, [], why
        # a polynomial metric periodic in a state does not read it
        for i in region.periodic:
            if any(e[i] for row in m for entry in row for e in entry):
                return False, [], (f"the metric reads the periodic state "
                                   f"{system.names[i]!r}: it is not periodic")
        pre.append("periodic states: f does not depend on them (a polynomial periodic in a "
                   "state is constant in it), nor does the metric")
    if property == "contraction" and data.get("rho") is not None:
        return False, [], "a Finsler multiplier only proves transverse contraction"
    if region is not None and region.n != system.n:
        return False, [], "region and system dimensions differ"
    # the identities are about the unit-box system; coordinates come from the
    # region itself, never from the certificate
    coords = box_coordinates(region)
    fpolys, gs = unit_problem(fpolys, coords)
    if coords is not None:
        m = metric_to_unit(m, *coords, dual=data["dual"])
    ok, checks, reason = verify_identities(fpolys, gs, m, Fraction(rate), data)
    return ok, pre + checks, reason


def _inverse_error(mr: list[list[tuple[dict, dict]]], w: list[list[dict]]) -> str | None:
    """Why the rational matrix `mr` (num, den) is not exactly W^-1 (None if it is).

    Every denominator must be a nonzero constant or a constant multiple of
    det W (positive on the region once W >= eps I is proven), so M is defined
    wherever W is invertible.
    """
    n = len(w)
    if len(mr) != n or any(len(r) != n for r in mr):
        return "wrong shape"
    syms = sp.symbols(f"z0:{n}")
    wm = sp.Matrix(n, n, lambda i, j: sp.Add(*[sp.Rational(v.numerator, v.denominator)
                                               * sp.Mul(*[z**k for z, k in zip(syms, e,
                                                                              strict=True)])
                                               for e, v in w[i][j].items()]))
    det = poly_from_sympy(sp.Poly(sp.expand(wm.det()), *syms, domain="QQ")) if n else {}
    for i in range(n):
        for j in range(n):
            num, den = mr[i][j]
            if not den:
                return f"zero denominator at ({i}, {j})"
            if poly_degree(den) > 0:
                e0 = next(iter(den))
                r = det.get(e0, Fraction(0)) / den[e0]
                if r == 0 or {e: v * r for e, v in den.items()} != det:
                    return f"denominator at ({i}, {j}) is not a multiple of det W"
    one = {(0,) * n: Fraction(1)}
    for i in range(n):
        for j in range(n):
            lhs: dict = {}
            common = one
            for k in range(n):
                common = pmul(common, mr[i][k][1])
            for k in range(n):
                term = pmul(mr[i][k][0], w[k][j])
                for kk in range(n):
                    if kk != k:
                        term = pmul(term, mr[i][kk][1])
                lhs = padd(lhs, term)
            if lhs != (common if i == j else {}):
                return f"(M W)[{i}][{j}] != {int(i == j)}"
    return None


def unit_problem(fpolys, coords):
    """Vector field and box constraints in unit-box coordinates (identity if global)."""
    if coords is None:
        return fpolys, None
    n = len(fpolys)
    return field_to_unit(fpolys, *coords), box_constraints([-1.0] * n, [1.0] * n)
