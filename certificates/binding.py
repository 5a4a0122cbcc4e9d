"""What a certificate is bound to: a canonical description of the proven system.

The binding lists everything that defines the claim (parameters, primitive
content hashes, weights, modulations, windows, region, property, options); its
sha256 over canonical JSON is stored in the certificate. Editing any of it, or a
primitive's demo or file, changes the hash: the checker then reports "stale".
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict

from dmp.combine import Modulated, Parallel, Sequence, as_node, group_offset


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else ("inf" if v > 0 else "-inf")


def _exact_text(q) -> str:
    """A claim as the exact rational it is ("1/10"): a float would round it."""
    return f"{q.numerator}/{q.denominator}"


def plan_binding(node) -> dict:
    """Canonical dict of a combination tree (floats exact via repr in JSON)."""
    if isinstance(node, Modulated):
        p = node.primitive
        return {"primitive": p.name, "scale": _num(node.scale),
                "rotation": [[_num(v) for v in row] for row in node.rotation],
                "time_scale": _num(node.time_scale), "offset": [_num(v) for v in node.offset],
                "t_offset": _num(node.t_offset)}
    node = as_node(node, "plan_binding")  # groups keep only their offsets
    if isinstance(node, Parallel):
        out = {"parallel": [plan_binding(c) for c in node.nodes],
               "weights": [_num(w) for w in node.weights], "t_offset": _num(node.t_offset)}
    elif isinstance(node, Sequence):
        out = {"sequence": [plan_binding(c) for c in node.nodes],
               "t_offsets": [_num(v) for v in node.t_offsets],
               "windows": [[_num(v) for v in w] for w in node.windows],
               "t_offset": _num(node.t_offset)}
    else:
        raise TypeError(type(node).__name__)
    b = group_offset(node)
    if b is not None:  # absent when zero: the bindings of plans without one are unchanged
        out["offset"] = [_num(v) for v in b]
    return out


def primitive_binding(prim, source: dict) -> dict:
    """A primitive learned from a demo is bound to the demo's hash and the learning
    parameters (deterministic inputs; the fitted floats may differ in the last bit
    between BLAS builds); a primitive file is bound to its content."""
    if "demo" in source:
        return {"demo_hash": prim.demo_hash, "kind": prim.kind,
                "params": {"alpha_z": prim.alpha_z, "beta_z": prim.beta_z,
                           "alpha_s": prim.alpha_s, "gamma": prim.gamma,
                           "n_basis": prim.n_basis, "period": source.get("period")}}
    return {"content": prim.content_hash()}


def orientation_primitive_binding(prim, source: dict) -> dict:
    """An orientation or pose primitive: its demo file's bytes and the learning parameters
    (the chart coordinates are computed floats), or a primitive file's content."""
    if not hasattr(prim, "chart"):  # a position primitive: a part of a stacked pose
        return primitive_binding(prim, source)
    if "stacked" in source:  # its parts are bound as primitives of their own
        return {"stacked": source["stacked"]}
    if "demo" in source:
        c = prim.chart
        return {"demo_sha256": source["demo_sha256"], "kind": c.kind,
                "n_position": prim.n_position, "centre": source.get("centre"),
                "params": {"alpha_z": c.alpha_z, "beta_z": c.beta_z, "alpha_s": c.alpha_s,
                           "gamma": c.gamma, "n_basis": c.n_basis,
                           "period": source.get("period")}}
    return {"content": prim.content_hash()}


def dmp_binding(spec, options) -> dict:
    opts = asdict(options)
    opts = {k: (str(v) if not isinstance(v, int | float | tuple | list) else v)
            for k, v in opts.items()}
    opts = json.loads(json.dumps(opts, default=str))
    info = getattr(spec, "orientation", None)
    if info is not None:  # the plan as the spec states it: re-learned leaves are derived
        prims = {name: orientation_primitive_binding(p, spec.sources.get(name, {}))
                 for name, p in sorted(spec.primitives.items())}
        rest = {k: w for k, w in info.binding.items() if k != "plan"}
        return {"kind": "dmp", "plan": info.binding["plan"], "orientation": rest,
                "primitives": prims, "options": opts}
    prims = {name: primitive_binding(p, spec.sources.get(name, {}))
             for name, p in sorted(spec.primitives.items())}
    return {"kind": "dmp", "plan": plan_binding(spec.plan), "primitives": prims,
            "options": opts}


def general_binding(problem) -> dict:
    return {"kind": "general", "states": list(problem.names),
            # exact, as written: 0.1 and 0.10000000000000001 are different systems
            "parameters": dict(sorted(problem.parameters_exact.items())),
            "dynamics": dict(problem.dynamics_text), "region": problem.region.to_dict(),
            "time": None if problem.t_range is None else [_num(v) for v in problem.t_range],
            "property": problem.property,
            "metric": problem.metric_text,
            "rate": None if problem.rate is None else _exact_text(problem.rate),
            "options": {k: getattr(problem, k) for k in ("method", "cond_bound", "budget",
                                                         "degree")}}


def binding_hash(binding: dict) -> str:
    text = json.dumps(binding, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def seal(doc: dict) -> dict:
    """`doc` (plain JSON values) with ``certificate_hash``: sha256 of everything else.

    Not a signature (anyone can recompute it): it makes any edit that leaves the
    file's claims still provable visible too; edits that break them are caught by
    re-proving.
    """
    body = {k: v for k, v in doc.items() if k != "certificate_hash"}
    return {**body, "certificate_hash": binding_hash(body)}


def sealed(doc: dict) -> bool:
    body = {k: v for k, v in doc.items() if k != "certificate_hash"}
    return doc.get("certificate_hash") == binding_hash(body)
