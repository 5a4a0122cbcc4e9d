"""Reproduce Figures 1-4 of Nah, Lachner, Hogan, Slotine (arXiv 2501.09198), each panel
from composition specs that `cdmp verify` certifies.

Every movement drawn is the rollout of one spec in examples/paper/. The script proves
each spec first (`certificates.spec.load_dmp_spec` + `dmp.certify.certify`, the code
path of `cdmp verify`), rolls out only certified specs, and writes one PNG per panel
plus a table of the certificates (`certificates.md`). Any spec that is not certified
is named on stderr and makes the script exit 1 (its panel is not drawn).

    python scripts/reproduce_paper.py [--out docs/figures] [--quick]
    python scripts/reproduce_paper.py --write-specs      # regenerate examples/paper/*.yaml

`--quick`: fewer variants per panel, dt = 5 ms, rollouts on CasADi's virtual machine
(no gcc compile per spec); otherwise dt = 1 ms and compiled C, as `cdmp rollout`.
Exit codes: 0 every panel certified and drawn, 1 some spec not certified, 2 bad input
(a spec file missing or unreadable).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a plain script from anywhere
    sys.path.insert(0, str(ROOT))

SPEC_DIR = ROOT / "examples" / "paper"
PERIOD = 2 * math.pi  # the shipped closed curves; letters last 1 s
WEIGHTS = [round(0.1 * i, 1) for i in range(11)]
DISCRETE, RHYTHMIC = "tab:blue", "tab:orange"
COMBINED = "k"  # Fig. 3's caption: the sequence black, each child alone dotted blue / orange
QUICK_DT, FULL_DT = 5e-3, 1e-3

PRIMS = {name: ("discrete" if name in "ABRL" else "rhythmic")
         for name in ("A", "B", "R", "L", "circle", "heart", "eight")}


# --- specs ---------------------------------------------------------------------------------

@dataclass
class Variant:
    """One spec of a panel: its file stem, the value it varies and the spec itself."""

    stem: str
    value: float | None
    spec: dict
    comment: str


@dataclass
class Panel:
    """A figure panel: the specs it is drawn from and how to draw them."""

    key: str
    title: str
    kind: str  # "variants", "snapshots", "weights" or "single"
    variants: list
    quick: list  # values (or stems) kept in --quick mode
    color: str = "tab:blue"
    snapshots: tuple = ()
    extra: dict = field(default_factory=dict)
    # a sequence's children, each rolled out alone from its own spec (Fig. 3: dotted)
    children: list = field(default_factory=list)


def _spec(plan, names, t_end, verify=None):
    prims = {n: {"kind": PRIMS[n], "demo": f"../demos/{n}.csv"} for n in names}
    out = {"dmp": {"alpha_z": 100, "beta_z": 25, "alpha_s": 1.0, "n_basis": 50},
           "primitives": prims, "plan": plan, "rollout": {"dt": FULL_DT, "t_end": t_end}}
    if verify:
        out["verify"] = verify
    return out


def _tag(v: float) -> str:
    return f"{v:g}".replace(".", "p").replace("-", "m")


# Fig. 1's values, as its caption gives them
FIG1_SCALES = [0.1, 0.2, 0.3, 0.5, 0.8, 1.0, 1.5, 2.0]
FIG1_ROTATIONS = [0, 60, 120, 180, 240, 300]
FIG1_TIME_SCALES = [0.5, 1.0, 2.0]
FIG1_SNAPSHOTS = [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]  # times tau_d (A) or T (heart)


def _modulation_panels(name: str, color: str, letter: bool) -> list[Panel]:
    """Fig. 1: one primitive alone, then its spatial scales, rotations and time scales.

    A-D for the letter A (discrete), E-H for the heart (rhythmic). The "alone" panel is
    its own spec, the primitive unmodulated (scale 1, rotation 0, time scale 1).
    """
    sub = "abcd" if letter else "efgh"
    unit = 1.0 if letter else PERIOD  # tau_d = 1 s for the letter, T = 2 pi for the heart
    snaps = tuple(f * unit for f in FIG1_SNAPSHOTS)
    # alone, scales, rotations: the letter (1 s demo) and its settling, two heart periods;
    # time scales: the letter stretched by the slowest time scale, and for the heart the
    # last snapshot, 2 T, by which the slowest (time scale 2) has drawn one whole heart
    t_end = 1.5 if letter else 2 * PERIOD
    t_slow = 1.5 * max(FIG1_TIME_SCALES) if letter else max(snaps)
    what = "letter A" if letter else "heart"
    # the caption's diamonds mark the discrete goal only; a rhythmic centre is not marked
    marks = {"goal_marker": letter}

    def var(key, mod, v, t):
        stem = f"fig1{key}_{name}_{_tag(v)}"
        return Variant(stem, v, _spec({"primitive": name, **mod}, [name], t),
                       f"Fig. 1{key[0].upper()}: {what}, {key.split('_')[1]} {v:g}")

    alone = Variant(f"fig1{sub[0]}_{name}", None, _spec({"primitive": name}, [name], t_end),
                    f"Fig. 1{sub[0].upper()}: {what} alone (scale 1, rotation 0, time scale 1)")
    return [
        Panel(f"fig1{sub[0]}", f"{what}", "single", [alone], [None], color, extra=marks),
        Panel(f"fig1{sub[1]}", f"{what}: spatial scale 0.1 ... 2.0", "variants",
              [var(f"{sub[1]}_scale", {"scale": s}, s, t_end) for s in FIG1_SCALES],
              [0.5, 2.0], color, extra={"legend": "scale", **marks}),
        Panel(f"fig1{sub[2]}", f"{what}: rotation 0, 60, ..., 300 deg", "variants",
              [var(f"{sub[2]}_rotation", {"rotation_deg": r}, r, t_end)
               for r in FIG1_ROTATIONS],
              [0, 180], color, extra={"legend": "rotation [deg]", **marks}),
        Panel(f"fig1{sub[3]}", f"{what}: time scale 0.5, 1, 2 "
              + (r"($\tau_d$ = 1 s)" if letter else r"($T = 2\pi$ s)"), "snapshots",
              [var(f"{sub[3]}_timescale", {"time_scale": k}, k, t_slow)
               for k in FIG1_TIME_SCALES],
              FIG1_TIME_SCALES, color, snapshots=snaps,
              extra={"unit": r"$\tau_d$" if letter else "$T$", "unit_s": unit, **marks}),
    ]


def _demo_y1_range(name: str) -> tuple[float, float]:
    """(min, max) of y1 over a shipped demo (examples/demos/NAME.csv)."""
    y1 = np.loadtxt(ROOT / "examples" / "demos" / f"{name}.csv", delimiter=",", skiprows=1,
                    usecols=1)
    return float(y1.min()), float(y1.max())


def _row_offsets(a: str, b: str, gap: float = 0.15) -> list[float]:
    """y1 offsets that stand the 11 weights of a Fig. 2 panel left to right (w = 0 left).

    The transformation system is linear, so the combination w p_a + (1 - w) p_b moves as
    w y_a + (1 - w) y_b: its y1 lies in [w lo_a + (1 - w) lo_b, w hi_a + (1 - w) hi_b]
    (lo, hi from the demos). Consecutive weights are placed that far apart plus a gap of
    `gap` times the wider of the two.
    """
    (lo_a, hi_a), (lo_b, hi_b) = _demo_y1_range(a), _demo_y1_range(b)
    out, right, width = [], None, None
    for w in WEIGHTS:
        lo, hi = w * lo_a + (1 - w) * lo_b, w * hi_a + (1 - w) * hi_b
        space = 0.0 if width is None else gap * max(width, hi - lo)
        off = 0.0 if right is None else round(right + space - lo, 1)
        out.append(off)
        right, width = off + hi, hi - lo
    return out


def _offset(dx: float) -> dict:
    """The offset key [dx, 0], a fresh list each time (no YAML anchors in the spec)."""
    return {"offset": [dx, 0.0]} if dx else {}


def _weight_panel(key, title, a, b, mod_a, mod_b, t_end, note, verify=None):
    """Fig. 2: one spec per weight w of `a` (1 - w of `b`), standing left to right.

    Both children carry the same offset [dx, 0], so the combination's input gains
    alpha_z beta_z [dx, 0] and its movement is shifted by exactly dx (Remark 5).
    """
    out = []
    for w, dx in zip(WEIGHTS, _row_offsets(a, b), strict=True):
        plan = {"parallel": [{"primitive": a, "weight": w, **mod_a, **_offset(dx)},
                             {"primitive": b, "weight": round(1 - w, 1), **mod_b,
                              **_offset(dx)}]}
        where = f"; shifted by y1 + {dx:g} (left to right by weight)" if dx else ""
        out.append(Variant(f"{key}_{a}_{b}_w{_tag(w)}", w, _spec(plan, [a, b], t_end, verify),
                           f"Fig. 2: {a} (weight {w:g}) + {b} (weight {1 - w:g}); {note}{where}"))
    return Panel(key, title, "weights", out, [0.0, 0.5, 1.0])


# Fig. 3's caption: the time offsets of the three children, (A) R-A-L and (B) R-B-circle
FIG3A_OFFSETS = (0.0, 0.969, 1.939)
FIG3B_OFFSETS = (0.0, 0.970, 4.499)
# half-width [s] of each smoothstep blend, centred on the next child's time offset: short
# enough that no letter is cut short (the offsets are 0.97 s apart, the letters last 1 s),
# long enough that the pen crosses each gap about as fast as it writes (both measured:
# certificates.md, "Sequences")
BLEND = 0.1


def sequence_windows(offsets, blend: float = BLEND) -> list[dict]:
    """t_offset and window of each child: child i is on from its own offset to the next.

    Each hand-over is one smoothstep blend over [t_off - blend, t_off + blend] around the
    next child's offset, the falling edge of one child the rising edge of the next, so
    the activations sum to 1 at every t. The first child is on from t = 0, the last for
    good.
    """
    out = []
    for i, o in enumerate(offsets):
        lo = [0.0, 0.0] if i == 0 else [round(o - blend, 6), round(o + blend, 6)]
        if i == len(offsets) - 1:
            hi = [math.inf, math.inf]
        else:
            hi = [round(offsets[i + 1] - blend, 6), round(offsets[i + 1] + blend, 6)]
        out.append({"t_offset": o, "window": lo + hi})
    return out


def _children(key, nodes, offsets, t_end) -> list[Variant]:
    """A sequence's children as their own specs: the node with its modulation and its
    time offset, alone (Fig. 3's dotted curves). A letter is rolled out until 1.5 s after
    its offset, a rhythmic child as long as the sequence."""
    out = []
    for i, (nd, o) in enumerate(zip(nodes, offsets, strict=True)):
        name = nd["primitive"]
        rhythmic = PRIMS[name] == "rhythmic"
        plan = {**nd, "t_offset": o}
        out.append(Variant(f"{key}_{i + 1}_{name}", o,
                           _spec(plan, [name], t_end if rhythmic else round(o + 1.5, 6)),
                           f"Fig. {key[3]}{key[4].upper()}: child {i + 1} of the sequence, "
                           f"{name} alone with its modulation and time offset {o:g} s"))
    return out


def _sequence_panels() -> list[Panel]:
    """Fig. 3 (R-A-L, R-B-circle) and Fig. 4 (R-B-circle with parallel rhythmic parts)."""
    wa, wb = sequence_windows(FIG3A_OFFSETS), sequence_windows(FIG3B_OFFSETS)
    ral_nodes = [{"primitive": "R"}, {"primitive": "A", "offset": [9, 0]},
                 {"primitive": "L", "offset": [19, 0]}]
    ral = {"sequence": [{**nd, **w} for nd, w in zip(ral_nodes, wa, strict=True)]}
    # the circle (radius 4, turned by 180 deg so that it starts at its left point) sits
    # right of B and is entered from B's last point
    circle = {"primitive": "circle", "scale": 0.5, "rotation_deg": 180, "offset": [24, 5]}
    r, b = {"primitive": "R"}, {"primitive": "B", "offset": [9, 0]}
    rbc_nodes = [r, b, circle]
    rbc = {"sequence": [{**nd, **w} for nd, w in zip(rbc_nodes, wb, strict=True)]}
    # Fig. 4: a fast figure eight (the caption's infinity symbol) rides on B and a fast,
    # small heart on the circle (time scale 0.25: four times faster than their demos)
    eight = {"primitive": "eight", "scale": 0.3, "time_scale": 0.25, "weight": 1.0}
    heart = {"primitive": "heart", "scale": 0.08, "time_scale": 0.25, "weight": 1.0}
    fig4 = {"sequence": [
        {**r, **wb[0]},
        {"parallel": [{**b, "weight": 1.0}, eight], **wb[1]},
        {"parallel": [{**circle, "weight": 1.0}, heart], **wb[2]}]}
    t_ral = round(FIG3A_OFFSETS[-1] + 1.5, 6)  # L and its settling
    t_seq = FIG3B_OFFSETS[-1] + 1.25 * PERIOD  # the circle once round, and a quarter
    return [
        Panel("fig3a", "sequence R-A-L", "single",
              [Variant("fig3a_R_A_L", None, _spec(ral, ["R", "A", "L"], t_ral),
                       "Fig. 3A: R, then A, then L (time offsets 0, 0.969, 1.939 s), "
                       "blended by smoothstep windows")], [None], COMBINED,
              extra={"leaf_marks": True, "offsets": FIG3A_OFFSETS},
              children=_children("fig3a", ral_nodes, FIG3A_OFFSETS, t_ral)),
        Panel("fig3b", "sequence R-B-circle", "single",
              [Variant("fig3b_R_B_circle", None, _spec(rbc, ["R", "B", "circle"], t_seq),
                       "Fig. 3B: R, then B, then a circle (time offsets 0, 0.970, 4.499 s)")],
              [None], COMBINED, extra={"leaf_marks": True, "offsets": FIG3B_OFFSETS},
              children=_children("fig3b", rbc_nodes, FIG3B_OFFSETS, t_seq)),
        Panel("fig4", "R-B-circle with eight on B and heart on the circle", "single",
              [Variant("fig4_R_Beight_circleheart", None,
                       _spec(fig4, ["R", "B", "circle", "eight", "heart"], t_seq),
                       "Fig. 4: Fig. 3B with a figure eight in parallel with B and a heart "
                       "in parallel with the circle")], [None], COMBINED,
              extra={"reference": "fig3b", "leaf_marks": True}),
    ]


def panels() -> list[Panel]:
    """Every panel of Figures 1-4, in order."""
    out = _modulation_panels("A", "tab:blue", True) + _modulation_panels("heart",
                                                                         "tab:orange", False)
    out += [
        _weight_panel("fig2a", "parallel A + B", "A", "B", {}, {}, 1.5,
                      "same time scale"),
        _weight_panel("fig2b", "parallel A (time scale 0.25) + heart (time scale 6)", "A",
                      "heart", {"time_scale": 0.25}, {"time_scale": 6.0}, 6 * PERIOD,
                      "mixed time scales (A 0.25, heart 6)"),
        _weight_panel("fig2c", "parallel heart + circle", "heart",
                      "circle", {}, {}, 2 * PERIOD, "same time scale"),
    ]
    return out + _sequence_panels()


def spec_text(v: Variant) -> str:
    """The YAML of a variant, with a comment saying what it draws."""
    body = yaml.safe_dump(v.spec, sort_keys=False, default_flow_style=None, width=100)
    return (f"# {v.comment}\n# generated by scripts/reproduce_paper.py --write-specs\n"
            f"{body}")


def write_specs(spec_dir: Path) -> list[Path]:
    """Write every panel's specs (full set) into `spec_dir`; returns the paths."""
    spec_dir.mkdir(parents=True, exist_ok=True)
    out = []
    for p in panels():
        for v in p.variants + p.children:
            path = spec_dir / f"{v.stem}.yaml"
            path.write_text(spec_text(v))
            out.append(path)
    return out


def selected(panel: Panel, quick: bool) -> list[Variant]:
    return [v for v in panel.variants if not quick or v.value in panel.quick]


# --- verify and roll out --------------------------------------------------------------------

@dataclass
class Result:
    """A spec's certificate summary and, when certified, its rollout."""

    variant: Variant
    path: Path
    status: str
    property: str
    rate: float | None
    cond: float | None
    reason: str
    t_verify: float
    t_rollout: float = 0.0
    traj: object = None
    goal: np.ndarray | None = None
    plan: object = None


def verify_and_roll(path: Path, v: Variant, quick: bool) -> Result:
    """Prove the spec at `path` as `cdmp verify` does, roll it out if certified."""
    import dmp
    from certificates.dmp_verify import options_from_spec
    from certificates.spec import load_dmp_spec
    from dmp.certify import certify

    t0 = time.perf_counter()
    spec = load_dmp_spec(path)
    cert = certify(spec.plan, options_from_spec(path))
    res = Result(v, path, cert.status, cert.property,
                 None if cert.rate is None else float(cert.rate), cert.cond,
                 cert.reason or "", time.perf_counter() - t0, plan=spec.plan)
    if not cert.certified:
        return res
    t0 = time.perf_counter()
    dt = QUICK_DT if quick else spec.dt
    res.traj = dmp.rollout(spec.plan, dt=dt, t_end=spec.t_end, compiled=not quick)
    res.t_rollout = time.perf_counter() - t0
    res.goal = attractor(spec.plan)
    return res


def attractor(node) -> np.ndarray:
    """Goal (discrete) or centre (rhythmic) the node's movement ends at, shape (n,).

    Parallel: the weighted sum of the children's; sequence: the last child's.
    """
    from dmp.combine import Modulated, Parallel

    if isinstance(node, Modulated):
        return node.map_position(node.primitive.goal)
    if isinstance(node, Parallel):
        return sum(w * attractor(c) for c, w in zip(node.nodes, node.weights, strict=True))
    return attractor(node.nodes[-1])


def active_kinds(node, weight: float = 1.0) -> set:
    """Kinds ("discrete", "rhythmic") of the leaves that drive the movement: a leaf whose
    weight (the product of the parallel weights above it) is 0 does not."""
    from dmp.combine import Modulated, Parallel

    if isinstance(node, Modulated):
        return {node.primitive.kind} if weight > 0 else set()
    ws = node.weights if isinstance(node, Parallel) else [1.0] * len(node.nodes)
    return set().union(*(active_kinds(c, weight * w) for c, w in zip(node.nodes, ws,
                                                                      strict=True)))


def has_goal(node) -> bool:
    """The movement ends at a goal: every leaf that drives it is discrete (the captions'
    diamonds mark the goal of a discrete movement only)."""
    return active_kinds(node) == {"discrete"}


def discrete_ends(node) -> list:
    """(start, goal) of every discrete leaf of a tree, each shape (n,), in the movement's
    coordinates (its modulation applied): Fig. 3's circles and diamonds."""
    return [(lf.map_position(lf.primitive.y0), lf.map_position(lf.primitive.goal))
            for lf in node.leaves() if lf.primitive.kind == "discrete"]


# --- how much of each child a sequence reproduces -------------------------------------------

COVER_TOL = 0.1  # movement units: 1 % of the letters' height (about 10)


def _speed(traj) -> np.ndarray:
    """Pen speed |dy/dt| between samples, shape (T - 1,)."""
    return np.hypot(*np.diff(traj.y[:, :2], axis=0).T) / np.diff(traj.t)


def coverage(seq, child, t_off: float, tol: float = COVER_TOL) -> dict:
    """How much of a child's own movement the sequence reproduces, in time with it.

    From the child's time offset on, the share of the child's arc length (its rollout
    alone) along which the sequence is within `tol` of it at the same t, and where on
    that arc (as fractions of its length) the first and last such points are; how close
    the sequence's path comes to the child's start (at its offset) and to its end (at the
    end of its rollout); and the child's own peak speed over the same times.
    """
    keep = child.t >= t_off - 1e-9
    t, y = child.t[keep], child.y[keep, :2]
    ys = np.column_stack([np.interp(t, seq.t, seq.y[:, i]) for i in range(2)])
    close = np.hypot(*(ys - y).T) <= tol
    seg = np.hypot(*np.diff(y, axis=0).T)
    arc = np.r_[0.0, np.cumsum(seg)] / seg.sum()
    idx = np.nonzero(close)[0]
    def gap(p):  # how close the sequence's path comes to the point p
        return float(np.hypot(*(seq.y[:, :2] - p).T).min())

    return {"kept": float(seg[close[1:] & close[:-1]].sum() / seg.sum()),
            "from": float(arc[idx[0]]) if len(idx) else None,
            "to": float(arc[idx[-1]]) if len(idx) else None,
            "start_gap": gap(y[0]), "end_gap": gap(y[-1]),
            "peak_speed": float((seg / np.diff(t)).max())}


def handover_speeds(seq, offsets, blend: float = BLEND) -> list[float]:
    """Peak pen speed of the sequence during each hand-over [t_off - blend, t_off + blend]."""
    sp, tm = _speed(seq), 0.5 * (seq.t[1:] + seq.t[:-1])
    return [float(sp[(tm >= o - blend) & (tm <= o + blend)].max()) for o in offsets[1:]]


# --- plots ----------------------------------------------------------------------------------

def _shades(color: str, n: int):
    """n shades of a base colour, light to full, shape (n, 4)."""
    from matplotlib.colors import to_rgba

    base = np.array(to_rgba(color))
    return [tuple(np.r_[1 - (1 - base[:3]) * f, 1.0]) for f in np.linspace(0.35, 1.0, n)]


def _markers(ax, y, goal, color, ms=7, goal_marker=True):
    ax.plot(*y[0, :2], "o", color=color, mec="k", ms=ms, zorder=5)
    if goal_marker:
        ax.plot(*goal[:2], "D", color=color, mec="k", ms=ms, zorder=5)


def _finish(ax, title):
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("y1")
    ax.set_ylabel("y2")
    ax.grid(alpha=0.3)


def plot_panel(panel: Panel, results: list[Result], path: Path, reference=None,
               children=None):
    """One PNG per panel, equal axes.

    Markers as the captions give them: circles the start of each movement, diamonds the
    goal of a discrete movement only (Fig. 1: by panel, `extra["goal_marker"]`; Fig. 2: a
    combination whose driving leaves are all discrete); with `extra["leaf_marks"]` (Figs.
    3-4) the start and goal of each discrete leaf instead.

    `reference`: results of another panel drawn in grey underneath (Fig. 4 over Fig. 3B).
    `children`: results of a sequence's children rolled out alone, drawn dotted from
    their time offsets on, blue (discrete) or orange (rhythmic) (Fig. 3).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    from dmp.io import atomic_path

    goal_marker = panel.extra.get("goal_marker", True)
    if panel.kind == "snapshots":
        # rows: time scales; columns: snapshot times (the same t in every row), one scale
        # for all cells so that the rows compare
        nr, nc = len(results), len(panel.snapshots)
        fig, axes = plt.subplots(nr, nc, figsize=(2.2 * nc + 0.6, 2.3 * nr + 0.5),
                                 squeeze=False, sharex=True, sharey=True)
        unit, unit_s = panel.extra.get("unit", "s"), panel.extra.get("unit_s", 1.0)
        for i, (row, r, c) in enumerate(zip(axes, results, _shades(panel.color, nr),
                                            strict=True)):
            y = r.traj.y
            for j, (ax, ts) in enumerate(zip(row, panel.snapshots, strict=True)):
                upto = r.traj.t <= ts + 1e-9
                ax.plot(y[:, 0], y[:, 1], color="0.82", lw=0.8, zorder=1)
                ax.plot(y[upto, 0], y[upto, 1], color=panel.color, lw=1.6)
                ax.plot(*y[0, :2], "o", color=panel.color, mec="k", ms=5, zorder=5)
                if goal_marker:
                    ax.plot(*r.goal[:2], "D", color=panel.color, mec="k", ms=5, zorder=5)
                ax.plot(*y[upto][-1, :2], ">", color=c, mec="k", ms=6, zorder=6)
                ax.set_aspect("equal", adjustable="box")
                ax.grid(alpha=0.3)
                ax.tick_params(labelsize=7)
                if i == 0:
                    ax.set_title(f"t = {ts / unit_s:g} {unit}"
                                 + (f" = {ts:.3g} s" if unit_s != 1 else ""), fontsize=8)
                if j == 0:
                    ax.set_ylabel(f"time scale {r.variant.value:g}\ny2", fontsize=8)
                if i == nr - 1:
                    ax.set_xlabel("y1", fontsize=8)
        fig.suptitle(f"{panel.key}: {panel.title}; rows: time scale, columns: t  (grey: "
                     f"whole rollout, > : position at t)", fontsize=10)
    elif panel.kind == "weights":
        # the caption's 11 trajectories, alpha_1 = 0.0 ... 1.0 from left to right (each
        # spec is placed by its offset); the colour is alpha_1 as well
        fig, ax = plt.subplots(figsize=(16, 3.9))
        cmap, norm = matplotlib.colormaps["viridis"], Normalize(0.0, 1.0)
        a_name, b_name = (c["primitive"] for c in results[0].variant.spec["plan"]["parallel"])
        low = min(r.traj.y[:, 1].min() for r in results)
        low -= 0.04 * (max(r.traj.y[:, 1].max() for r in results) - low)
        for r in results:
            c = cmap(norm(r.variant.value))
            ax.plot(r.traj.y[:, 0], r.traj.y[:, 1], color=c, lw=1.5)
            _markers(ax, r.traj.y, r.goal, c, ms=5, goal_marker=has_goal(r.plan))
            mid = 0.5 * (r.traj.y[:, 0].min() + r.traj.y[:, 0].max())
            ax.text(mid, low, f"{r.variant.value:.1f}", ha="center", va="top", fontsize=8)
        ax.margins(y=0.12)
        _finish(ax, f"{panel.key}: {panel.title}; left to right: "
                    f"$\\alpha_1$ = 0.0 ... 1.0 ({a_name}), $\\alpha_2 = 1 - \\alpha_1$ "
                    f"({b_name})")
    else:
        fig, ax = plt.subplots(figsize=(6.4, 5.6) if not panel.extra.get("leaf_marks")
                               else (9.0, 4.6))
        if panel.kind == "variants":
            for r, c in zip(results, _shades(panel.color, len(results)), strict=True):
                ax.plot(r.traj.y[:, 0], r.traj.y[:, 1], color=c, lw=1.8,
                        label=f"{r.variant.value:g}")
                _markers(ax, r.traj.y, r.goal, c, ms=6, goal_marker=goal_marker)
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      title=panel.extra.get("legend"))
        else:
            (r,) = results
            for ref in reference or []:
                ax.plot(ref.traj.y[:, 0], ref.traj.y[:, 1], color="0.75", lw=1.2,
                        label=f"{panel.extra['reference']} (without the rhythmic parts)")
            ax.plot(r.traj.y[:, 0], r.traj.y[:, 1], color=panel.color,
                    lw=1.6 if panel.extra.get("leaf_marks") else 1.8,
                    label="sequence" if children else panel.key if reference else None)
            for c in children or []:
                name = c.variant.spec["plan"]["primitive"]
                t_off = c.variant.value
                on = c.traj.t >= t_off - 1e-9
                ax.plot(c.traj.y[on, 0], c.traj.y[on, 1], ":", lw=2.4, zorder=3,
                        color=DISCRETE if PRIMS[name] == "discrete" else RHYTHMIC,
                        label=f"{name} alone, $t_{{off}}$ = {t_off:g} s")
            if reference or children:
                ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
            if panel.extra.get("leaf_marks"):
                for y0, g in discrete_ends(r.plan):
                    ax.plot(*y0[:2], "o", color=DISCRETE, mec="k", ms=7, zorder=5)
                    ax.plot(*g[:2], "D", color=DISCRETE, mec="k", ms=7, zorder=5)
            else:
                _markers(ax, r.traj.y, r.goal, panel.color, goal_marker=goal_marker)
        _finish(ax, f"{panel.key}: {panel.title}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


# --- table ----------------------------------------------------------------------------------

def panel_line(panel: Panel, results: list[Result], what: str | None = None) -> str:
    """One line: the property, the range of certified rates and the largest cond(M)."""
    rates = [r.rate for r in results if r.rate is not None]
    conds = [r.cond for r in results if r.cond is not None]
    props = sorted({r.property for r in results})
    ok = all(r.status == "certified" for r in results)
    rate = (f"{min(rates):.4g}" if min(rates) == max(rates) else
            f"{min(rates):.4g} ... {max(rates):.4g}") if rates else "-"
    cond = f"{max(conds):.2g}" if conds else "-"
    status = "certified" if ok else "NOT certified"
    return (f"**{what or panel.key}** ({len(results)} spec{'s' * (len(results) > 1)}): "
            f"{status}, {' / '.join(props)}, rate {rate}, cond(M) <= {cond}")


def sequence_stats(panel: Panel, seq: Result, children: list[Result]) -> dict:
    """Fig. 3: per child, how much of it the sequence keeps (`coverage`), and the
    sequence's peak speed during each hand-over."""
    rows = []
    for c in children:
        cov = coverage(seq.traj, c.traj, c.variant.value)
        rows.append({"child": c.variant.spec["plan"]["primitive"], "spec": c.path.name,
                     "t_offset": c.variant.value, **cov})
    return {"tol": COVER_TOL, "children": rows,
            "handover_peak_speeds": handover_speeds(seq.traj, panel.extra["offsets"])}


def _pct(v):
    return "-" if v is None else f"{100 * v:.1f} %"


def table(panels_results, quick: bool, elapsed: float) -> str:
    out = ["# Certificates behind the paper figures", "",
           f"Written by `scripts/reproduce_paper.py{' --quick' if quick else ''}` "
           f"({elapsed:.0f} s). One row per spec in examples/paper/.", ""]
    for panel, results, children, _ in panels_results:
        out.append(f"- {panel_line(panel, results)}")
        if children:
            out.append(f"  - {panel_line(panel, children, f'{panel.key} children alone')}")
    out += ["", "| panel | spec | status | property | rate | cond(M) | verify [s] | "
            "rollout [s] |", "|---|---|---|---|---|---|---|---|"]
    for panel, results, children, _ in panels_results:
        for r in results + children:
            rate = "-" if r.rate is None else f"{r.rate:.6g}"
            cond = "-" if r.cond is None else f"{r.cond:.3g}"
            out.append(f"| {panel.key} | `{r.path.name}` | {r.status} | {r.property} | {rate} "
                       f"| {cond} | {r.t_verify:.2f} | {r.t_rollout:.2f} |")
    stats = [(p, st) for p, _, _, st in panels_results if st]
    if stats:
        tol = stats[0][1]["tol"]
        out += ["", "## Sequences: how much of each child the sequence keeps", "",
                f"Each child rolled out alone (its own spec, dotted in the figure) against "
                f"the sequence at the same t, from the child's time offset on: the share of "
                f"the child's arc length along which the sequence is within {tol:g} of it "
                f"(about 1 % of a letter's height), and where on the child's arc the first "
                f"and last such points lie; the closest the sequence's path comes to the "
                f"child's start and end points. Peak speeds in units/s (the child's from "
                f"its time offset on).", "",
                "| panel | child | t_off [s] | kept | kept from | kept to | gap to start | "
                "gap to end | peak speed alone |", "|---|---|---|---|---|---|---|---|---|"]
        for p, st in stats:
            for c in st["children"]:
                out.append(f"| {p.key} | {c['child']} | {c['t_offset']:g} | {_pct(c['kept'])} "
                           f"| {_pct(c['from'])} | {_pct(c['to'])} | {c['start_gap']:.2f} "
                           f"| {c['end_gap']:.2f} | {c['peak_speed']:.1f} |")
        out.append("")
        for p, st in stats:
            sp = ", ".join(f"{v:.1f}" for v in st["handover_peak_speeds"])
            out.append(f"- {p.key}: peak speed of the sequence during the hand-overs at "
                       f"t_off = {', '.join(f'{o:g}' for o in p.extra['offsets'][1:])} s: "
                       f"{sp}")
    return "\n".join(out) + "\n"


# --- main -----------------------------------------------------------------------------------

def run(out: Path, quick: bool, spec_dir: Path = SPEC_DIR, summary: Path | None = None) -> int:
    """Verify, roll out and plot every panel; returns the exit code."""
    from certificates.atomic import write_text_atomic
    from certificates.errors import InputError

    t_start = time.perf_counter()
    done, failed, summary_rows, by_key = [], [], [], {}
    for panel in panels():
        results, children = [], []
        todo = [(v, False) for v in selected(panel, quick)] + [(v, True) for v in
                                                                panel.children]
        for v, is_child in todo:
            path = spec_dir / f"{v.stem}.yaml"
            if not path.is_file():
                print(f"error: {path}: missing (run with --write-specs)", file=sys.stderr)
                return 2
            try:
                res = verify_and_roll(path, v, quick)
            except InputError as err:
                print(f"error: {err}", file=sys.stderr)
                return 2
            (children if is_child else results).append(res)
            print(f"{panel.key} {path.name}: {res.status} ({res.property}), rate "
                  f"{res.rate if res.rate is None else f'{res.rate:.4g}'}, verify "
                  f"{res.t_verify:.2f} s, rollout {res.t_rollout:.2f} s", flush=True)
        bad = [r for r in results + children if r.status != "certified"]
        png = out / f"{panel.key}.png"
        stats = None
        if bad:
            for r in bad:
                print(f"NOT CERTIFIED: panel {panel.key}: {r.path}: {r.reason}",
                      file=sys.stderr)
            failed.append(panel.key)
        else:
            ref = by_key.get(panel.extra.get("reference"))
            if children:
                stats = sequence_stats(panel, results[0], children)
            plot_panel(panel, results, png, ref, children)

        def rows(rs):
            return [{"spec": str(r.path), "status": r.status, "property": r.property,
                     "rate": r.rate, "cond": r.cond, "reason": r.reason,
                     "verify_s": r.t_verify, "rollout_s": r.t_rollout,
                     "y1_range": None if r.traj is None else
                     [float(r.traj.y[:, 0].min()), float(r.traj.y[:, 0].max())]} for r in rs]

        summary_rows.append({"panel": panel.key, "png": None if bad else str(png),
                             "specs": rows(results), "children": rows(children),
                             "sequence": stats})
        done.append((panel, results, children, stats))
        by_key[panel.key] = results
    elapsed = time.perf_counter() - t_start
    write_text_atomic(out / "certificates.md", table(done, quick, elapsed))
    if summary is not None:
        write_text_atomic(summary, json.dumps({"quick": quick, "seconds": elapsed,
                                               "panels": summary_rows}, indent=1) + "\n")
    n_specs = sum(len(r) + len(c) for _, r, c, _ in done)
    print(f"{n_specs} specs, {len(done) - len(failed)} of {len(done)} panels drawn into "
          f"{out} in {elapsed:.1f} s")
    if failed:
        print(f"not certified: panels {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"), help="folder for PNGs")
    ap.add_argument("--quick", action="store_true",
                    help="fewer variants, dt = 5 ms, no C compilation")
    ap.add_argument("--specs", default=str(SPEC_DIR), help="folder of the panel specs")
    ap.add_argument("--summary-json", default=None, help="also write a JSON summary here")
    ap.add_argument("--write-specs", action="store_true",
                    help="(re)generate the specs into --specs and stop")
    args = ap.parse_args(argv)
    if args.write_specs:
        paths = write_specs(Path(args.specs))
        print(f"wrote {len(paths)} specs into {args.specs}")
        return 0
    return run(Path(args.out), args.quick, Path(args.specs),
               Path(args.summary_json) if args.summary_json else None)


if __name__ == "__main__":
    sys.exit(main())
