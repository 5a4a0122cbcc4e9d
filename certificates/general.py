"""General-system specs: any ``dx/dt = f(x, t)`` written in YAML, checked field by field.

Schema (see docs/spec-general.md)::

    description: free text                     # optional
    system:
      states: [r, theta]                       # unique identifiers, order = state order
      parameters: {gamma: 1.0, tau: 1.0}       # optional, substituted as numbers
      dynamics: {r: "r*(gamma**2 - r**2)", theta: "1/tau"}   # every state exactly once
    region:
      box: {r: [0.5, 2.0], theta: [0, 6.283185307179586]}    # every state exactly once
      periodic: [theta]                        # optional: angle-like states
      time: [0, 10]                            # optional, only if the dynamics use t
    property: transverse_contraction           # or contraction (default)
    metric: [["1/r**2", 0], [0, 1]]            # optional, symmetric, in states/parameters
    rate: 0.4                                  # optional claim, > 0
    options: {method: auto, cond_bound: 1.0e+4, budget: 200, degree: 2}   # optional

The name ``t`` is reserved for time: dynamics that use it are time-varying.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import sympy

from certificates.errors import InputError
from certificates.exact_constants import ConstantPool
from certificates.expr import check_name, parse_expression, to_sympy
from certificates.validate import (
    check_keys,
    exact_number,
    exact_value,
    join,
    key_text,
    load_mapping,
    number,
    number_list,
    show,
    string,
)
from contraction import Box, System
from contraction.exact import float_above, float_below

PROPERTIES = ("contraction", "transverse_contraction")
METHODS = ("auto", "constant", "sos", "given")
TIME = "t"
MAX_STATES = 100  # beyond this every proof method is hopeless; almost surely a generated typo
MAX_PARAMETERS = 1000
MAX_DEGREE = 20
MAX_SYMMETRY_OPS = 400  # size of M[i][j] - M[j][i] beyond which no symbolic proof is tried

TOP_KEYS = {"description", "system", "region", "property", "metric", "rate", "options"}
SYSTEM_KEYS = {"states", "parameters", "dynamics"}
REGION_KEYS = {"box", "periodic", "time"}
OPTION_KEYS = {"method", "cond_bound", "budget", "degree"}


@dataclass
class GeneralProblem:
    """A parsed general-system spec, ready for `contraction.verify`.

    Attributes
    ----------
    system : contraction.System
        States in the order of ``system.states``; parameters already substituted.
    region : contraction.Box
        Box over the states (same order), periodic state indices.
    property : {"contraction", "transverse_contraction"}
    metric : casadi.SX of shape (n, n) or None
        Given metric, symmetric, an expression in ``system.x`` only (its constants
        as floats).
    metric_written : casadi.SX of shape (n, n) or None
        The same metric as written: its constants are the symbols
        ``system.as_written.p`` (exact values, nothing folded). Proofs use this one.
    rate : Fraction or None
        Claimed rate (> 0), exactly the decimal the spec wrote (never rounded: a
        claim 1e-13 above the truth is a different, false, claim).
    source : str
        Spec file path.
    names : tuple of str, length n
        State names.
    parameters : dict of str -> float
    parameters_exact : dict of str -> str
        Each parameter as the exact rational it was written as ("1/10").
    t_range : tuple of (float, float) or None
        Time interval for time-varying systems (None: all t >= 0 / not time-varying).
    method : str
        One of "auto", "constant", "sos", "given".
    cond_bound, budget, degree : float, int, int or None
        Options, None when not set (the verifier's defaults apply).
    metric_text : list of list of str or None
        The metric entries as written (for reports).
    dynamics_text : dict of str -> str
        The dynamics as written.
    description : str
    """

    system: System
    region: Box
    property: str
    metric: ca.SX | None
    rate: Fraction | None
    source: str
    names: tuple[str, ...]
    parameters: dict[str, float]
    t_range: tuple[float, float] | None = None
    method: str = "auto"
    cond_bound: float | None = None
    budget: int | None = None
    degree: int | None = None
    metric_text: list[list[str]] | None = None
    dynamics_text: dict[str, str] = field(default_factory=dict)
    description: str = ""
    metric_written: ca.SX | None = None
    parameters_exact: dict[str, str] = field(default_factory=dict)


def load_general_spec(path: str | Path) -> GeneralProblem:
    """Read and check a general-system spec file (YAML or JSON).

    Raises
    ------
    InputError
        For every bad input (missing file, malformed YAML, duplicate or unknown
        keys, wrong types, non-finite numbers, bad expressions, ...).
    """
    return general_problem_from_mapping(load_mapping(path), str(path))


def general_problem_from_mapping(data: dict, source: str) -> GeneralProblem:
    """Check an already loaded spec mapping; `source` names it in error messages."""
    check_keys(source, "", data, TOP_KEYS, required={"system", "region"})
    description = ""
    if "description" in data:
        description = string(source, "description", data["description"])
    states, params, exact_params, dyn_raw = _system_fields(source, data["system"])
    x = ca.vertcat(*[ca.SX.sym(s) for s in states])
    t = ca.SX.sym(TIME)
    symbols = {s: x[i] for i, s in enumerate(states)}
    symbols.update({p: ca.SX(v) for p, v in params.items()})
    symbols[TIME] = t
    # one pool for dynamics and metric: each constant one symbol, nothing folded
    pool = ConstantPool()
    exact_names = {p: sympy.Rational(q.numerator, q.denominator)
                   for p, q in exact_params.items()}
    f_written = ca.vertcat(*[parse_expression(dyn_raw[s], symbols, source=source,
                                              field=f"system.dynamics.{s}", pool=pool,
                                              exact_names=exact_names) for s in states])
    region, t_range = _region(source, data["region"], states,
                              uses_time=ca.depends_on(f_written, t))

    prop = string(source, "property", data.get("property", "contraction"), PROPERTIES)
    metric, metric_text = None, None
    if "metric" in data:
        metric, metric_text = _metric(source, data["metric"], states, params, x, region,
                                      pool, exact_names)
    written, numeric = pool.as_written(x, t, [f_written] + ([metric] if metric is not None
                                                            else []))
    f, metric_written = numeric[0], metric
    metric = numeric[1] if metric is not None else None
    system = System(x=x, f=f, t=t, names=tuple(states),
                    info={"parameters": dict(params), "source": source,
                          "dynamics": {s: str(dyn_raw[s]) for s in states}},
                    as_written=written)
    rate = None
    if "rate" in data:
        rate = exact_number(source, "rate", data["rate"], lo=0.0, lo_open=True)
    opts = _options(source, data.get("options", {}), has_metric=metric is not None)
    return GeneralProblem(
        system=system, region=region, property=prop, metric=metric, rate=rate, source=source,
        names=tuple(states), parameters=dict(params), t_range=t_range,
        parameters_exact={k: f"{q.numerator}/{q.denominator}" for k, q in exact_params.items()},
        metric_text=metric_text, dynamics_text=dict(system.info["dynamics"]),
        description=description, metric_written=metric_written, **opts)


def _system_fields(src: str, raw: Any) -> tuple[list[str], dict[str, float], dict]:
    check_keys(src, "system", raw, SYSTEM_KEYS, required={"states", "dynamics"})
    states_raw = raw["states"]
    if not isinstance(states_raw, list) or not states_raw:
        raise InputError(src, "system.states", "expected a non-empty list of state names")
    if len(states_raw) > MAX_STATES:
        raise InputError(src, "system.states", f"expected at most {MAX_STATES} states, "
                         f"got {len(states_raw)}")
    states: list[str] = []
    for i, s in enumerate(states_raw):
        fld = join("system.states", i)
        check_name(src, fld, s)
        if s == TIME:
            raise InputError(src, fld, f"name {TIME!r} is reserved for time")
        if s in states:
            raise InputError(src, fld, f"duplicate state name {s!r}")
        states.append(s)

    params_raw = raw.get("parameters", {})
    if params_raw is None:
        params_raw = {}
    if not isinstance(params_raw, dict):
        raise InputError(src, "system.parameters", "expected a mapping name -> number")
    if len(params_raw) > MAX_PARAMETERS:
        raise InputError(src, "system.parameters", f"expected at most {MAX_PARAMETERS}")
    params: dict[str, float] = {}
    exact: dict[str, Fraction] = {}
    for name, value in params_raw.items():
        fld = join("system.parameters", key_text(name))
        check_name(src, fld, name)
        if name == TIME:
            raise InputError(src, fld, f"name {TIME!r} is reserved for time")
        if name in states:
            raise InputError(src, fld, f"name {name!r} is already a state")
        params[name] = number(src, fld, value)
        exact[name] = exact_value(value)

    dyn = raw["dynamics"]
    if not isinstance(dyn, dict):
        raise InputError(src, "system.dynamics", "expected a mapping state -> expression")
    for key in dyn:
        if key not in states:
            raise InputError(src, join("system.dynamics", key_text(key)),
                             f"not a declared state; expected one of {states}")
    for s in states:
        if s not in dyn:
            raise InputError(src, join("system.dynamics", s), "missing dynamics for this state")
    return states, params, exact, dyn


def _region(src: str, raw: Any, states: list[str], uses_time: bool):
    check_keys(src, "region", raw, REGION_KEYS, required={"box"})
    box = raw["box"]
    if not isinstance(box, dict):
        raise InputError(src, "region.box", "expected a mapping state -> [lo, hi]")
    for key in box:
        if key not in states:
            raise InputError(src, join("region.box", key_text(key)),
                             f"not a declared state; expected one of {states}")
    lower, upper = [], []
    for s in states:
        fld = join("region.box", s)
        if s not in box:
            raise InputError(src, fld, "missing bounds [lo, hi] for this state")
        lo, hi = number_list(src, fld, box[s], length=2)
        if lo > hi:
            raise InputError(src, fld, f"expected lo <= hi, got [{lo:g}, {hi:g}]")
        # the proven box contains the decimals as written: floats rounded outward
        lower.append(float_below(exact_value(box[s][0])))
        upper.append(float_above(exact_value(box[s][1])))

    periodic: list[int] = []
    per = raw.get("periodic", [])
    if not isinstance(per, list):
        raise InputError(src, "region.periodic", "expected a list of state names")
    for j, name in enumerate(per):
        fld = join("region.periodic", j)
        if not isinstance(name, str) or name not in states:
            raise InputError(src, fld, f"expected a declared state name, got {show(name)}")
        i = states.index(name)
        if i in periodic:
            raise InputError(src, fld, f"state {name!r} listed twice")
        if not lower[i] < upper[i]:
            raise InputError(src, fld, f"periodic state {name!r} needs a non-empty range in "
                             "region.box (one period)")
        periodic.append(i)
        upper[i] = _one_period(lower[i], upper[i])

    t_range = None
    if "time" in raw:
        if not uses_time:
            raise InputError(src, "region.time",
                             f"given, but the dynamics do not depend on {TIME!r}")
        t0, t1 = number_list(src, "region.time", raw["time"], length=2, lo=0.0)
        if t0 > t1:
            raise InputError(src, "region.time", f"expected t0 <= t1, got [{t0:g}, {t1:g}]")
        t_range = (max(0.0, float_below(exact_value(raw["time"][0]))),
                   float_above(exact_value(raw["time"][1])))
    return Box(tuple(lower), tuple(upper), periodic=tuple(periodic)), t_range


def _one_period(lo: float, hi: float) -> float:
    """The upper bound of a periodic state's box: a width within 1e-12 of k 2 pi (as
    [0, 6.283185307179586] is) is read as k 2 pi and rounded up to cover it, so that
    the proofs see all of one period (the float 2 pi is below 2 pi)."""
    from flint import arb

    from contraction.periodic import turns_of

    q = turns_of(hi - lo)
    if q is None:
        return hi
    end = arb(lo) + 2 * arb.pi() * arb(q.numerator) / arb(q.denominator)
    man, exp = end.upper().man_exp()
    return max(hi, float_above(Fraction(int(man)) * Fraction(2) ** int(exp)))


def _metric(src: str, raw: Any, states: list[str], params: dict[str, float], x: ca.SX,
            region: Box, pool: ConstantPool, exact_names: dict):
    """The metric as written, in x and the pool's constant symbols, and its text."""
    n = len(states)
    if not isinstance(raw, list) or len(raw) != n:
        raise InputError(src, "metric", f"expected a {n}x{n} matrix (list of {n} rows)")
    symbols = {s: x[i] for i, s in enumerate(states)}
    symbols.update({p: ca.SX(v) for p, v in params.items()})
    entries = [[None] * n for _ in range(n)]
    for i, row in enumerate(raw):
        if not isinstance(row, list) or len(row) != n:
            raise InputError(src, join("metric", i), f"expected a row of {n} expressions")
        for j, text in enumerate(row):
            entries[i][j] = parse_expression(text, symbols, source=src,
                                             field=f"metric[{i}][{j}]", pool=pool,
                                             exact_names=exact_names)
    numeric = [[pool.numeric(e) for e in row] for row in entries]
    for i in range(n):
        for j in range(i + 1, n):
            _check_symmetric_entry(src, raw, i, j, numeric, states, params, x, region)
    metric = ca.SX(n, n)
    for i in range(n):
        for j in range(n):
            metric[i, j] = entries[i][j]
    return metric, [[str(v) for v in row] for row in raw]


def _check_symmetric_entry(src, raw, i, j, entries, states, params, x, region: Box):
    """M[i][j] - M[j][i] must be identically zero over the states.

    A cheap numeric look first (finds most typos with a point to show), then a
    symbolic proof with SymPy, parameters as exact rationals. Symmetry that
    cannot be proven symbolically is rejected: the metric must be unambiguous.
    """
    fld = f"metric[{i}][{j}]"
    diff = entries[i][j] - entries[j][i]
    if diff.is_zero() or str(raw[i][j]).strip() == str(raw[j][i]).strip():
        return
    fn = ca.Function("d", [x], [diff, entries[i][j], entries[j][i]])
    rng = random.Random(0)  # reproducible messages
    for _ in range(8):
        p = [rng.uniform(lo, hi) for lo, hi in zip(region.lower, region.upper, strict=True)]
        v, a, b = (float(w) for w in fn(np.array(p)))
        if np.isfinite(v) and abs(v) > 1e-9 * (1 + abs(a) + abs(b)):
            point = ", ".join(f"{s}={c:.4g}" for s, c in zip(states, p, strict=True))
            raise InputError(src, fld, f"metric must be symmetric: metric[{i}][{j}] - "
                             f"metric[{j}][{i}] = {v:.3g} at {point}")
    names = list(states) + list(params)
    subs = {sympy.Symbol(p, real=True): sympy.Rational(repr(v)) for p, v in params.items()}
    # the sign of a state that keeps its sign over the box helps SymPy (sqrt(r**2) == r)
    for s, lo, hi in zip(states, region.lower, region.upper, strict=True):
        if lo >= 0 or hi <= 0:
            signed = sympy.Symbol(s, nonnegative=True)
            subs[sympy.Symbol(s, real=True)] = signed if lo >= 0 else -signed
    a = to_sympy(raw[i][j], names, source=src, field=fld, rational=True).subs(subs)
    b = to_sympy(raw[j][i], names, source=src, field=f"metric[{j}][{i}]",
                 rational=True).subs(subs)
    d = a - b
    if d == 0:
        return
    if sympy.count_ops(d) > MAX_SYMMETRY_OPS:  # simplify() can take unbounded time
        raise InputError(src, fld, f"metric must be symmetric: metric[{i}][{j}] and "
                         f"metric[{j}][{i}] are too large to compare; write the same "
                         "expression in both")
    if sympy.simplify(d) == 0:
        return
    raise InputError(src, fld, f"metric must be symmetric: cannot show that metric[{i}][{j}] "
                     f"equals metric[{j}][{i}]; write the same expression in both")


def _options(src: str, raw: Any, has_metric: bool) -> dict:
    if raw is None:
        raw = {}
    check_keys(src, "options", raw, OPTION_KEYS)
    out: dict[str, Any] = {"method": "auto"}
    if "method" in raw:
        out["method"] = string(src, "options.method", raw["method"], METHODS)
        if out["method"] == "given" and not has_metric:
            raise InputError(src, "options.method", "method 'given' needs a metric")
        if has_metric and out["method"] in ("constant", "sos"):
            raise InputError(src, "options.method", "a given metric is checked with method "
                             f"'given' (or 'auto'), got {out['method']!r}")
    if "cond_bound" in raw:
        out["cond_bound"] = number(src, "options.cond_bound", raw["cond_bound"], lo=0.0,
                                   lo_open=True)
    if "budget" in raw:
        out["budget"] = number(src, "options.budget", raw["budget"], lo=1, integer=True)
    if "degree" in raw:
        out["degree"] = number(src, "options.degree", raw["degree"], lo=0, hi=MAX_DEGREE,
                               integer=True)
    return out
