"""Orientation and pose specs (issue #16): `kind: orientation | pose` primitives and plans.

Schema (docs/spec-dmp.md "Orientation and pose specs")::

    primitives: {NAME: {kind: orientation | pose, motion: discrete | rhythmic,
                        demo | learned, period, centre}}
    plan: NODE                                   # as a positional plan, plus `centre`
    region: {geodesic_radius: RHO}               # optional: the ball to certify (rad)

Every primitive of a spec is an orientation or every one a pose (a pose primitive is
learned from one pose demo: its positions and orientations share one phase). A plan is
written in one chart ``v = Log(R R_c^T)`` (`dmp.orientation_plan`): its centre R_c is the
root's `centre` (a unit quaternion w, x, y, z) or, by default, the last leaf's centre
(where a sequence ends); a leaf about another centre is re-learned in that chart.
Modulation keys, on a leaf:
`rotation` (3x3 or a unit quaternion: a left rotation of the movement, positions and
orientations alike), `time_scale`, `scale` (orientation primitives: the rotation vectors
about the leaf's centre), `offset` (poses: the positions); on a group: `time_scale`,
`scale` (about the plan's centre), `offset` (poses), and `rotation` at the root only (it
turns the whole plan and its centre; an inner group's rotation would need another chart).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import dmp
from certificates import validate as v
from certificates.binding import _num
from certificates.errors import InputError, warning_line
from certificates.output import file_sha256
from contraction.errors import PreconditionError
from dmp import quaternion as qt
from dmp.primitive import Primitive

KINDS = ("orientation", "pose")
MOTIONS = ("discrete", "rhythmic")
PRIM_KEYS = {"kind", "motion", "demo", "learned", "period", "centre"}
STACK_KEYS = {"kind", "position", "orientation"}
MOD_KEYS = {"scale", "rotation", "time_scale", "offset"}
PLACE_KEYS = {"weight", "t_offset", "window"}
REGION_KEYS = {"geodesic_radius"}


@dataclass(frozen=True)
class OrientationSpec:
    """What an orientation spec adds to `DMPSpec`: the plan's chart and the claimed ball."""

    centre: np.ndarray  # (4,) the chart centre of the plan as rolled out
    n_position: int  # 0 (orientation) or 3 (pose)
    radius: float | None  # region.geodesic_radius, if the spec states one
    binding: dict  # the plan as the spec states it (leaves before any re-learning)


def is_orientation_spec(data: dict) -> bool:
    block = data.get("primitives")
    return isinstance(block, dict) and any(
        isinstance(e, dict) and e.get("kind") in KINDS for e in block.values())


def load_orientation_plan(src: str, base: Path, data: dict, params: dict):
    """(plan, primitives, sources, OrientationSpec) of a validated orientation spec."""
    sources: dict = {}
    prims = _primitives(src, base, data["primitives"], params, sources)
    n_pos = {p.n_position for n, p in prims.items() if n in _used(data["plan"])
             and not isinstance(p, Primitive)}
    if len(n_pos) > 1:
        raise InputError(src, "primitives", "expected a plan of only orientation or only pose "
                         "primitives (a pose holds both: learned from one pose demo, or "
                         "{kind: pose, position: P, orientation: O})")
    n_pos = n_pos.pop() if n_pos else 0  # none: the plan's leaves are refused below
    root = data["plan"]
    leaves: list = []
    tree = _tree(src, "plan", root, prims, None, leaves, n_pos)
    if isinstance(root, dict) and "centre" in root:
        centre = _quaternion(src, "plan.centre", root["centre"])
    else:
        centre = leaves[-1].centre
    chart, binding = _chart(src, tree, centre)
    rot = tree["mods"].get("rotation")
    if tree["kind"] != "primitive" and rot is not None:  # the whole plan turns, centre too
        R = np.kron(np.eye(1 + (n_pos > 0)), rot)
        with np.errstate(over="ignore", invalid="ignore"):
            chart = chart.modulate(rotation=R)
        centre = qt.multiply(qt.from_matrix(rot), centre)
    if tree["t_offset"]:  # the root starts late (a leaf, or a group)
        chart = chart.shifted(tree["t_offset"])
    from dmp.orientation_plan import OrientationPlan

    plan = OrientationPlan(chart, centre if centre[0] >= 0 else -centre, n_pos,
                           tuple(b for b in _relearned(binding)))
    radius = None
    if "region" in data:
        v.check_keys(src, "region", data["region"], REGION_KEYS, REGION_KEYS)
        radius = v.number(src, "region.geodesic_radius", data["region"]["geodesic_radius"],
                          lo=0, lo_open=True)
    # the centre as the spec gives it (a computed one is derived from what is bound)
    given = [float(x) for x in _quaternion(src, "plan.centre", root["centre"])] \
        if isinstance(root, dict) and "centre" in root else None
    info = OrientationSpec(plan.centre, n_pos, radius,
                           {"centre": given, "n_position": n_pos, "plan": binding,
                            "radius": radius})
    return plan, prims, sources, info


def _used(node) -> set:
    """The primitive names a plan's leaves name (whatever else is wrong with it)."""
    if not isinstance(node, dict):
        return set()
    if isinstance(node.get("primitive"), str):
        return {node["primitive"]}
    kids = node.get("parallel", node.get("sequence"))
    return set().union(*(_used(c) for c in kids)) if isinstance(kids, list) else set()


def _primitives(src, base: Path, block, params, sources: dict) -> dict:
    from dmp.orientation import learn_orientation
    from dmp.orientation_io import load_orientation_demo, load_orientation_primitive

    if not isinstance(block, dict) or not block:
        raise InputError(src, "primitives", "expected a non-empty mapping name -> primitive")
    parts = {n: e for n, e in block.items() if isinstance(e, dict) and e.get("kind") in MOTIONS}
    positions = {}
    if parts:  # position primitives: the parts of stacked poses (their own loader)
        from certificates.spec import _primitives as position_primitives

        positions = position_primitives(src, base, parts, params, sources)
    out, stacked = {}, []
    for name, entry in block.items():
        f = f"primitives.{name}"
        if name in positions:
            continue
        if not isinstance(name, str) or not name.isidentifier():
            raise InputError(src, f, "expected a primitive name made of letters, digits, _")
        if isinstance(entry, dict) and ("position" in entry or "orientation" in entry):
            stacked.append((name, entry))
            continue
        v.check_keys(src, f, entry, PRIM_KEYS, {"kind"})
        kind = v.string(src, f"{f}.kind", entry["kind"], KINDS)
        motion = v.string(src, f"{f}.motion", entry.get("motion", "discrete"), MOTIONS)
        if ("demo" in entry) == ("learned" in entry):
            raise InputError(src, f, "expected exactly one of 'demo' (an orientation or pose "
                             "demo file) or 'learned' (a primitive file)")
        if "learned" in entry:
            for k in ("period", "centre", "motion"):
                if k in entry:
                    raise InputError(src, f"{f}.{k}", "only applies to 'demo' primitives "
                                     "(a primitive file holds it)")
            file = base / v.string(src, f"{f}.learned", entry["learned"])
            if not file.is_file():
                raise InputError(src, f"{f}.learned", f"file not found: {file}")
            prim = load_orientation_primitive(file)
            if (prim.n_position > 0) != (kind == "pose"):
                raise InputError(src, f"{f}.kind", f"{file} holds "
                                 f"{'a pose' if prim.n_position else 'an orientation'} "
                                 "primitive")
            sources[name] = {"learned": str(file)}
        else:
            file = base / v.string(src, f"{f}.demo", entry["demo"])
            if not file.is_file():
                raise InputError(src, f"{f}.demo", f"file not found: {file}")
            t, q, p = load_orientation_demo(  # said once on stderr, as a bad value is
                file, warn=lambda msg: print(warning_line(msg), file=sys.stderr))
            if kind == "pose" and p is None:
                raise InputError(src, f"{f}.demo", f"{file} has no positions: a pose demo "
                                 "needs columns x, y, z (or the NPZ array p)")
            period = None
            if "period" in entry:
                if motion != "rhythmic":
                    raise InputError(src, f"{f}.period", "only applies to rhythmic motions")
                period = v.number(src, f"{f}.period", entry["period"], lo=0, lo_open=True)
            centre = None
            if "centre" in entry:
                centre = _quaternion(src, f"{f}.centre", entry["centre"])
            prim = learn_orientation(t, q, motion, centre, p=p if kind == "pose" else None,
                                     name=name, source=str(file), period=period,
                                     alpha_z=params["alpha_z"], beta_z=params["beta_z"],
                                     alpha_s=params["alpha_s"], n_basis=params["n_basis"],
                                     gamma=params["gamma"])
            # the file's bytes, not the fitted floats: they may differ in the last bit
            # between BLAS and libm builds
            sources[name] = {"demo": str(file), "demo_sha256": file_sha256(file),
                             "period": period,
                             "centre": None if centre is None else [float(x) for x in centre]}
        object.__setattr__(prim.chart, "name", name)
        out[name] = prim
    for name, entry in stacked:  # after the orientations they name
        out[name] = _stacked_pose(src, name, entry, positions, out, sources)
    return {**positions, **out}


def _stacked_pose(src, name, entry, positions, orientations, sources):
    """``{kind: pose, position: P, orientation: O}``: one pose primitive from a 3-D
    position primitive and an orientation primitive of the spec (`pose_primitive`)."""
    from dmp.orientation import pose_primitive

    f = f"primitives.{name}"
    v.check_keys(src, f, entry, STACK_KEYS, STACK_KEYS)
    v.string(src, f"{f}.kind", entry["kind"], ("pose",))
    p = v.string(src, f"{f}.position", entry["position"])
    o = v.string(src, f"{f}.orientation", entry["orientation"])
    if p not in positions:
        raise InputError(src, f"{f}.position", f"expected the name of a discrete or rhythmic "
                         f"primitive of this spec, one of {sorted(positions)}, got {p!r}")
    if o not in orientations or orientations[o].n_position:
        raise InputError(src, f"{f}.orientation", f"expected the name of an orientation "
                         f"primitive of this spec, got {o!r}")
    try:
        prim = pose_primitive(positions[p], orientations[o], name)
    except InputError as err:
        raise InputError(src, f"{f}.{err.field}", err.expected) from None
    sources[name] = {"stacked": {"position": p, "orientation": o}}
    return prim


def _tree(src, f, node, prims, place, leaves, n_pos) -> dict:
    """The plan as nested dicts with validated values; leaves as `OrientationNode`s."""
    from certificates.spec import node_kind

    kind = node_kind(src, f, node)
    allowed = {kind} | PLACE_KEYS | MOD_KEYS | ({"centre"} if place is None else set())
    if "rotation_deg" in node:
        raise InputError(src, f"{f}.rotation_deg", "only for 2-D movements: turn an "
                         "orientation with 'rotation' (a 3x3 matrix or a unit quaternion)")
    v.check_keys(src, f, node, allowed)
    if "weight" in node and place != "parallel":
        raise InputError(src, f"{f}.weight", "only applies to children of a parallel node")
    if "window" in node and place != "sequence":
        raise InputError(src, f"{f}.window", "only applies to children of a sequence node")
    mods = _mods(src, f, node, n_pos, leaf=kind == "primitive", root=place is None)
    out = {"kind": kind, "mods": mods,
           "t_offset": v.number(src, f"{f}.t_offset", node.get("t_offset", 0.0)),
           "weight": v.number(src, f"{f}.weight", node.get("weight", 1.0)), "field": f}
    if "window" in node:  # as written: `spec.sequence_timing` checks it
        out["window"] = node["window"]
    if kind == "primitive":
        name = node["primitive"]
        if isinstance(name, str) and isinstance(prims.get(name), Primitive):
            raise InputError(src, f"{f}.primitive", f"{name!r} is a position primitive: in an "
                             "orientation or pose plan it enters as part of a pose, "
                             "{kind: pose, position: " + name + ", orientation: ...}")
        if not isinstance(name, str) or name not in prims:
            raise InputError(src, f"{f}.primitive", f"expected one of {sorted(prims)}, got "
                             f"{name!r}")
        try:
            leaf = prims[name].modulate(**mods)
        except ValueError as err:
            raise InputError(src, f, f"{err} (primitive {name!r})") from None
        out.update(name=name, leaf=leaf)
        leaves.append(leaf)
        return out
    children = node[kind]
    if not isinstance(children, list) or not children:
        raise InputError(src, f"{f}.{kind}", "expected a non-empty list of nodes")
    out["children"] = [_tree(src, f"{f}.{kind}[{i}]", c, prims, kind, leaves, n_pos)
                       for i, c in enumerate(children)]
    if kind == "parallel":
        for i, c in enumerate(out["children"]):
            if c["weight"] < 0:
                raise PreconditionError(src, f"{f}.{kind}[{i}].weight",
                                        f"expected a weight >= 0, got {c['weight']:g}")
    return out


def _mods(src, f, node, n_pos, *, leaf: bool, root: bool) -> dict:
    out: dict = {}
    for key in ("scale", "time_scale"):
        if key in node:
            val = v.number(src, f"{f}.{key}", node[key])
            if val <= 0:
                raise PreconditionError(src, f"{f}.{key}", f"expected a number > 0, got {val:g}")
            if key == "time_scale":
                from certificates.spec import check_time_scale

                check_time_scale(src, f"{f}.{key}", val)
            out[key] = val
    if "scale" in out and n_pos:
        raise InputError(src, f"{f}.scale", "not on poses: positions and rotation angles "
                         "would scale alike")
    if "offset" in node:
        if not n_pos:
            raise InputError(src, f"{f}.offset", "only on poses (it moves the positions); "
                             "turn an orientation with 'rotation'")
        out["offset"] = np.array(v.number_list(src, f"{f}.offset", node["offset"], length=3))
    if "rotation" in node:
        if not (leaf or root):
            raise InputError(src, f"{f}.rotation", "only on a primitive or on the whole plan: "
                             "a group's rotation would turn its chart centre away from the "
                             "plan's (rotate its primitives instead)")
        out["rotation"] = _rotation(src, f"{f}.rotation", node["rotation"])
    return out


def _rotation(src, f, value) -> np.ndarray:
    from dmp.combine import check_rotation

    if isinstance(value, list) and len(value) == 4 and not any(isinstance(r, list)
                                                               for r in value):
        return qt.to_matrix(_quaternion(src, f, value))
    if not isinstance(value, list) or len(value) != 3:
        raise InputError(src, f, "expected a 3x3 rotation matrix or a unit quaternion "
                         "[w, x, y, z]")
    return check_rotation(np.array(v.matrix(src, f, value, (3, 3))), 3, f, src)


def _quaternion(src, f, value) -> np.ndarray:
    from dmp.orientation import _unit

    return _unit(v.number_list(src, f, value, length=4), src, f)


def _chart(src, tree, centre):
    """(positional chart node, binding) of a tree in the chart at `centre`."""
    from dmp.orientation_plan import SAME_CENTRE, relearned_in_chart

    mods = tree["mods"]
    if tree["kind"] == "primitive":
        leaf = tree["leaf"]
        same = qt.angle(qt.multiply(leaf.centre, qt.conjugate(centre))) <= SAME_CENTRE
        if same:
            node = leaf.chart_node()
        else:
            try:
                node = relearned_in_chart(leaf, centre).modulate().chart_node()
            except InputError as err:
                raise InputError(src, tree["field"], err.expected) from None
        return node, {"primitive": tree["name"], **_mods_binding(mods),
                      "t_offset": tree["t_offset"], "relearned": not same}
    kids = [_chart(src, c, centre) for c in tree["children"]]
    nodes = [k[0] for k in kids]
    f = f"{tree['field']}.{tree['kind']}"
    with _composing(src, f):
        if tree["kind"] == "parallel":
            weights = [c["weight"] for c in tree["children"]]
            out = dmp.parallel([nd.shifted(c["t_offset"]) for nd, c in
                                zip(nodes, tree["children"], strict=True)], weights)
            binding = {"parallel": [k[1] for k in kids], "weights": weights}
        else:
            from certificates.spec import sequence_timing

            offs, wins = sequence_timing(src, f, tree["children"])
            out = dmp.sequence(nodes, offs, wins)
            binding = {"sequence": [k[1] for k in kids],
                       "windows": [[_num(x) for x in w] for w in wins]}
        group = {k: mods[k] for k in ("scale", "time_scale") if k in mods}
        if "offset" in mods:
            group["offset"] = np.concatenate([mods["offset"], np.zeros(3)])
        if group:
            out = out.modulate(**group)
    return out, {**binding, **_mods_binding(mods), "t_offset": tree["t_offset"]}


def _mods_binding(mods) -> dict:
    out = {}
    for k, val in mods.items():
        out[k] = np.asarray(val).tolist() if isinstance(val, np.ndarray) else val
    return out


def _relearned(binding):
    if "primitive" in binding:
        if binding["relearned"]:
            yield binding["primitive"]
        return
    for c in binding.get("parallel", binding.get("sequence", [])):
        yield from _relearned(c)


def _composing(src, field):
    from certificates.spec import _composing as composing

    return composing(src, field)
