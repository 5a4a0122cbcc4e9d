"""DMP composition specs (YAML): validated into a tree of `dmp` nodes.

Schema (DESIGN.md "Spec shapes"; full reference in docs/spec-dmp.md)::

    dmp: {alpha_z, beta_z, alpha_s, n_basis, gamma}      # shared, all optional
    primitives: {NAME: {kind, demo | learned, period, t_key, y_key}}
    plan: NODE
    rollout: {dt, t_end}

    NODE = {primitive: NAME, MOD...} | {parallel: [NODE...], MOD...} | {sequence: [NODE...], MOD...}
    MOD  = scale, rotation_deg (2-D) | rotation (nxn), time_scale, offset   (every node)
           weight (children of a parallel), t_offset, window (children of a sequence)

Relative paths are resolved against the spec file's folder.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

import dmp
from certificates import validate as v
from certificates.errors import InputError
from certificates.orientation_spec import is_orientation_spec, load_orientation_plan
from contraction.errors import PreconditionError
from dmp.combine import as_node, check_rotation, check_window, rotation_2d
from dmp.io import demo_dims, load_demo, load_primitive
from dmp.options import Options
from dmp.orientation import FORMAT as ORIENTATION_FORMAT

TOP_KEYS = {"dmp", "primitives", "plan", "rollout", "verify"}
ORIENTATION_TOP_KEYS = TOP_KEYS | {"region"}
DMP_KEYS = {"alpha_z", "beta_z", "alpha_s", "n_basis", "gamma"}
PRIM_KEYS = {"kind", "demo", "learned", "period", "t_key", "y_key"}
MOD_KEYS = {"scale", "rotation_deg", "rotation", "time_scale", "offset"}
PLACE_KEYS = {"weight", "t_offset", "window"}
ROLLOUT_KEYS = {"dt", "t_end"}
VERIFY_KEYS = {"cond_bound", "annulus", "rate_fraction", "cross_check_budget"}
DEFAULTS = {"alpha_z": 100.0, "beta_z": 25.0, "alpha_s": 1.0, "n_basis": 50, "gamma": 1.0}


@dataclass
class DMPSpec:
    """A validated composition spec."""

    source: str
    plan: object
    primitives: dict = field(default_factory=dict)
    # name -> {"demo": path, "period": p} or {"learned": path}
    sources: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    dt: float = 1e-3
    t_end: float | None = None
    # an orientation or pose spec (`certificates.orientation_spec`): its chart and ball;
    # `plan` is then an `OrientationPlan` or `OrientationNode`, not a positional node
    orientation: object = None


def load_dmp_spec(path) -> DMPSpec:
    """Read and validate a composition spec; raises InputError naming the bad field.

    A primitive file (``cdmp learn`` output, JSON) is accepted too: it stands for the
    plan ``{primitive: NAME}`` of that one primitive, unmodulated.
    """
    path = Path(path)
    if path.suffix.lower() == ".json" and _is_orientation_file(path):
        return _orientation_primitive_spec(path)
    if path.suffix.lower() == ".json":
        prim = load_primitive(path)
        name = prim.name if prim.name.isidentifier() else "primitive"
        object.__setattr__(prim, "name", name)
        return DMPSpec(str(path), prim.modulate(), {name: prim}, {name: {"learned": str(path)}})
    data = v.load_mapping(path)
    src = str(path)
    if "system" in data and "plan" not in data:
        raise InputError(src, "", "expected a DMP composition spec (keys 'primitives', "
                         "'plan'); this is a general ODE spec (key 'system'), which cdmp "
                         "verify proves but which has no plan to roll out")
    orientation = is_orientation_spec(data)
    v.check_keys(src, "", data, ORIENTATION_TOP_KEYS if orientation else TOP_KEYS,
                 {"primitives", "plan"})
    params = dict(DEFAULTS)
    if "dmp" in data:
        v.check_keys(src, "dmp", data["dmp"], DMP_KEYS)
        for k, val in data["dmp"].items():
            params[k] = v.number(src, f"dmp.{k}", val, lo=0, lo_open=True,
                                 integer=(k == "n_basis"))
        if params["n_basis"] < 2:
            raise InputError(src, "dmp.n_basis", f"expected an integer >= 2, got "
                             f"{params['n_basis']}")
    if orientation:
        plan, prims, sources, info = load_orientation_plan(src, path.parent, data, params)
        spec = DMPSpec(src, plan, prims, sources, params, orientation=info)
    else:
        sources: dict = {}
        prims = _primitives(src, path.parent, data["primitives"], params, sources)
        plan = _node(src, "plan", data["plan"], prims, place=None)
        # one resolved tree for every consumer (build, certify, check, binding, report); each
        # value passed its own check, but nested modulations multiply
        with _composing(src, "plan"):
            plan = as_node(plan, src)
        spec = DMPSpec(src, plan, prims, sources, params)
    if "rollout" in data:
        v.check_keys(src, "rollout", data["rollout"], ROLLOUT_KEYS)
        r = data["rollout"]
        if "dt" in r:
            spec.dt = v.number(src, "rollout.dt", r["dt"], lo=0, lo_open=True)
        if "t_end" in r:
            spec.t_end = v.number(src, "rollout.t_end", r["t_end"], lo=0, lo_open=True)
    return spec


def _is_orientation_file(path: Path) -> bool:
    import json

    try:
        return json.loads(path.read_text(encoding="utf-8")).get("format") == \
            ORIENTATION_FORMAT
    except (OSError, UnicodeDecodeError, ValueError, AttributeError, RecursionError):
        return False  # load_primitive says what is wrong with it


def _orientation_primitive_spec(path: Path) -> DMPSpec:
    """An orientation or pose primitive file as the plan of that one primitive."""
    from certificates.orientation_spec import OrientationSpec
    from dmp.orientation_io import load_orientation_primitive

    prim = load_orientation_primitive(path)
    name = prim.name if prim.name.isidentifier() else "primitive"
    object.__setattr__(prim.chart, "name", name)
    node = prim.modulate()
    info = OrientationSpec(node.centre, prim.n_position, None,
                           {"centre": None, "n_position": prim.n_position, "radius": None,
                            "plan": {"primitive": name}})
    return DMPSpec(str(path), node, {name: prim}, {name: {"learned": str(path)}},
                   orientation=info)


def _primitives(src, base: Path, block, params, sources: dict) -> dict:
    if not isinstance(block, dict) or not block:
        raise InputError(src, "primitives", "expected a non-empty mapping name -> primitive")
    out = {}
    for name, entry in block.items():
        f = f"primitives.{name}"
        if not isinstance(name, str) or not name.isidentifier():
            raise InputError(src, f, "expected a primitive name made of letters, digits, _")
        v.check_keys(src, f, entry, PRIM_KEYS, {"kind"})
        kind = v.string(src, f"{f}.kind", entry["kind"], ("discrete", "rhythmic"))
        has_demo, has_learned = "demo" in entry, "learned" in entry
        if has_demo == has_learned:
            raise InputError(src, f, "expected exactly one of 'demo' (a demo file) or "
                             "'learned' (a primitive file)")
        if has_learned:
            for k in ("period", "t_key", "y_key"):
                if k in entry:
                    raise InputError(src, f"{f}.{k}", "only applies to 'demo' primitives")
            file = base / v.string(src, f"{f}.learned", entry["learned"])
            if not file.is_file():
                raise InputError(src, f"{f}.learned", f"file not found: {file}")
            prim = load_primitive(file)
            if prim.kind != kind:
                raise InputError(src, f"{f}.kind", f"{file} holds a {prim.kind} primitive")
            sources[name] = {"learned": str(file)}
        else:
            file = base / v.string(src, f"{f}.demo", entry["demo"])
            if not file.is_file():
                raise InputError(src, f"{f}.demo", f"file not found: {file}")
            keys = {k: v.string(src, f"{f}.{k}", entry[k]) for k in ("t_key", "y_key")
                    if k in entry}
            t, y = load_demo(file, **keys)
            period = None
            if "period" in entry:
                if kind != "rhythmic":
                    raise InputError(src, f"{f}.period", "only applies to rhythmic primitives")
                period = v.number(src, f"{f}.period", entry["period"], lo=0, lo_open=True)
            sources[name] = {"demo": str(file), "period": period}
            prim = dmp.learn(t, y, kind, params["alpha_z"], params["beta_z"],
                             params["alpha_s"], params["n_basis"], period=period,
                             gamma=params["gamma"], name=name, source=str(file),
                             dims=demo_dims(file) or None)
        object.__setattr__(prim, "name", name)
        out[name] = prim
    dims = {p.n_dims for p in out.values()}
    if len(dims) > 1:
        raise InputError(src, "primitives", f"expected primitives of one dimension, got "
                         f"{ {n: p.n_dims for n, p in out.items()} }")
    return out


def node_kind(src, f, node) -> str:
    """"primitive", "parallel" or "sequence": the one a plan node's mapping names."""
    kinds = [k for k in ("primitive", "parallel", "sequence") if isinstance(node, dict)
             and k in node]
    if not isinstance(node, dict) or len(kinds) != 1:
        raise InputError(src, f, "expected a mapping with exactly one of 'primitive', "
                         "'parallel', 'sequence'")
    return kinds[0]


def _node(src, f, node, prims, place):
    """One plan node. `place` is "parallel", "sequence" or None (the root)."""
    kind = node_kind(src, f, node)
    allowed = {kind} | PLACE_KEYS | MOD_KEYS
    v.check_keys(src, f, node, allowed)
    if "weight" in node and place != "parallel":
        raise InputError(src, f"{f}.weight", "only applies to children of a parallel node")
    if "window" in node and place != "sequence":
        raise InputError(src, f"{f}.window", "only applies to children of a sequence node")
    if kind == "primitive":
        name = node["primitive"]
        if not isinstance(name, str) or name not in prims:
            raise InputError(src, f"{f}.primitive", f"expected one of {sorted(prims)}, got "
                             f"{name!r}")
        out = _modulated(src, f, node, prims[name].modulate(), f"primitive {name!r}")
    else:
        children = node[kind]
        if not isinstance(children, list) or not children:
            raise InputError(src, f"{f}.{kind}", "expected a non-empty list of nodes")
        subs = [_node(src, f"{f}.{kind}[{i}]", c, prims, kind) for i, c in enumerate(children)]
        if kind == "parallel":
            weights = [v.number(src, f"{f}.{kind}[{i}].weight", c.get("weight", 1.0))
                       for i, c in enumerate(children)]
            for i, w in enumerate(weights):  # a theorem's precondition, not a malformed value
                if w < 0:
                    who = children[i].get("primitive", "a combination")
                    raise PreconditionError(src, f"{f}.{kind}[{i}].weight",
                                            f"expected a weight >= 0, got {w:g} ({who!r})")
        with _composing(src, f"{f}.{kind}"):  # the children's modulations are resolved here
            if kind == "parallel":
                out = dmp.parallel([s.shifted(t) for s, t in subs], weights)
            else:
                out = _sequence(src, f"{f}.{kind}", children, [s for s, _ in subs])
        out = _modulated(src, f, node, out, f"the {kind} at {f}")
    t_off = v.number(src, f"{f}.t_offset", node.get("t_offset", 0.0))
    return (out, t_off) if place is not None else out.shifted(t_off)


def _sequence(src, f, children, nodes):
    return dmp.sequence(nodes, *sequence_timing(src, f, children))


def sequence_timing(src, f, children) -> tuple[list, list]:
    """(t_offsets, windows) of a sequence's children (mappings with optional `t_offset`
    and `window`), validated, with the default windows."""
    offs = [v.number(src, f"{f}[{i}].t_offset", c.get("t_offset", 0.0))
            for i, c in enumerate(children)]
    wins = []
    for i, c in enumerate(children):
        if "window" in c:
            w = c["window"]
            if not isinstance(w, list):
                raise InputError(src, f"{f}[{i}].window", "expected a list [t1, t2, t3, t4]")
            wins.append(check_window(w, f"{f}[{i}].window", src))
        else:  # default: on from its own start until the next child starts
            end = offs[i + 1] if i + 1 < len(offs) else math.inf
            wins.append((offs[i], offs[i], end, end))
            if end < offs[i]:
                raise InputError(src, f"{f}[{i + 1}].t_offset", "expected t_offsets in "
                                 "increasing order when windows are not given")
    return offs, wins


def _modulated(src, f, node, target, who):
    """`target` (a leaf or a group) with the node's modulation keys applied."""
    try:
        return _modulated_checked(src, f, node, target)
    except PreconditionError as err:  # name the node too: which one, which value
        raise PreconditionError(err.source, err.field, f"{err.expected} ({who})") from None


def _modulated_checked(src, f, node, target):
    if not MOD_KEYS & node.keys():
        return target
    n = target.n_dims
    scale = v.number(src, f"{f}.scale", node.get("scale", 1.0))
    k = v.number(src, f"{f}.time_scale", node.get("time_scale", 1.0))
    for name, val in (("scale", scale), ("time_scale", k)):
        if val <= 0:
            raise PreconditionError(src, f"{f}.{name}", f"expected a number > 0, got {val:g}")
    check_time_scale(src, f"{f}.time_scale", k)
    if "rotation_deg" in node and "rotation" in node:
        raise InputError(src, f"{f}.rotation", "give either rotation_deg (2-D) or rotation "
                         "(a matrix), not both")
    R = None
    if "rotation_deg" in node:
        if n != 2:
            raise InputError(src, f"{f}.rotation_deg", f"only for 2-D movements; this one is "
                             f"{n}-D: use 'rotation' ({n}x{n} matrix)")
        R = rotation_2d(v.number(src, f"{f}.rotation_deg", node["rotation_deg"]))
    elif "rotation" in node:
        R = check_rotation(np.array(v.matrix(src, f"{f}.rotation", node["rotation"], (n, n))),
                           n, f"{f}.rotation", src)
    offset = None
    if "offset" in node:
        offset = v.number_list(src, f"{f}.offset", node["offset"], length=n)
    with _composing(src, f):
        return target.modulate(scale=scale, rotation=R, time_scale=k, offset=offset)


#: A time scale outside this range is a typo (a 1 s movement lasting 11 days, or 1 us):
#: beyond it the proofs' exact arithmetic overflows floats.
TIME_SCALE_RANGE = (1e-6, 1e6)


def check_time_scale(src, field, k) -> None:
    lo, hi = TIME_SCALE_RANGE
    if not lo <= k <= hi:
        raise InputError(src, field, f"expected a time scale in [{lo:g}, {hi:g}], got {k:g}")


@contextmanager
def _composing(src, field):
    """Each modulation value passed its own check, but nested ones multiply: a product out
    of range is bad input naming the file and the node (`dmp.combine`'s error names
    neither), without numpy's overflow warnings on the way."""
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            yield
    except InputError as err:
        if err.source != "composition":
            raise
        raise InputError(src, field, f"nested modulations compose to an out-of-range "
                         f"{err.field}: {err.expected}") from None


def cross_check_budget(path: Path) -> int | None:
    """`verify.cross_check_budget` of a composition spec (cell evaluations of the
    monolithic cross-check), or None. Not a proof option: no certificate binds it."""
    if Path(path).suffix.lower() == ".json":
        return None
    block = v.load_mapping(path).get("verify", {})
    if not isinstance(block, dict) or "cross_check_budget" not in block:
        return None
    return v.number(str(path), "verify.cross_check_budget", block["cross_check_budget"],
                    lo=1, hi=10**7, integer=True)


def options_from_spec(path: Path) -> Options:
    """Optional `verify:` block of a DMP spec (cond_bound, annulus, rate_fraction)."""
    if Path(path).suffix.lower() == ".json":  # a primitive file: default options
        return Options()
    data = v.load_mapping(path)
    block = data.get("verify", {})
    src = str(path)
    v.check_keys(src, "verify", block, VERIFY_KEYS)
    opts = {}
    if "cond_bound" in block:
        opts["cond_bound"] = v.number(src, "verify.cond_bound", block["cond_bound"], lo=1.0,
                                      lo_open=True)
    if "annulus" in block:
        r_in, r_out = v.number_list(src, "verify.annulus", block["annulus"], length=2, lo=0.0,
                                    lo_open=True)
        if not r_in < 1.0 < r_out:
            raise InputError(src, "verify.annulus", f"expected r_in < 1 < r_out (fractions "
                               f"of gamma, around the limit cycle), got [{r_in}, {r_out}]")
        opts["annulus"] = (r_in, r_out)
    if "rate_fraction" in block:
        rf = v.number(src, "verify.rate_fraction", block["rate_fraction"], lo=0.0, lo_open=True)
        if not rf < 1.0:
            raise InputError(src, "verify.rate_fraction", f"expected a number in (0, 1), "
                               f"got {rf}")
        opts["rate_fraction"] = Fraction(repr(rf))
    return Options(**opts)
