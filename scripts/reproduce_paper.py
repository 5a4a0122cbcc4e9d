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
COMBINED = "tab:green"  # sequences: a third colour beside discrete blue, rhythmic orange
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


def _weight_panel(key, title, a, b, mod_a, mod_b, t_end, note, verify=None):
    out = []
    for w in WEIGHTS:
        plan = {"parallel": [{"primitive": a, "weight": w, **mod_a},
                             {"primitive": b, "weight": round(1 - w, 1), **mod_b}]}
        out.append(Variant(f"{key}_{a}_{b}_w{_tag(w)}", w, _spec(plan, [a, b], t_end, verify),
                           f"Fig. 2: {a} (weight {w:g}) + {b} (weight {1 - w:g}); {note}"))
    return Panel(key, title, "weights", out, [0.0, 0.5, 1.0])


def _sequence_panels() -> list[Panel]:
    """Fig. 3 (R-A-L, R-B-circle) and Fig. 4 (R-B-circle with parallel rhythmic parts)."""
    # Each letter gets 1.2 s at full activation (the demos last 1 s; the shared
    # transformation system lags a little), then a 0.3 s smoothstep blend during which
    # the next child, still held at its start, pulls the pen there; the next child
    # starts at the end of that blend.
    on, blend = 1.2, 0.3
    t1, t2 = on + blend, 2 * on + 2 * blend  # starts of the 2nd and 3rd child

    def win(i):
        lo = [0.0, 0.0] if i == 0 else [(t1, t2)[i - 1] - blend, (t1, t2)[i - 1]]
        hi = [math.inf, math.inf] if i == 2 else [(t1, t2)[i] - blend, (t1, t2)[i]]
        return {"t_offset": lo[1], "window": lo + hi}

    ral = {"sequence": [{"primitive": "R", **win(0)},
                        {"primitive": "A", "offset": [9, 0], **win(1)},
                        {"primitive": "L", "offset": [19, 0], **win(2)}]}
    # the circle (radius 4, turned by 180 deg so that it starts at its left point) sits
    # right of B and is entered from B's last point
    circle = {"primitive": "circle", "scale": 0.5, "rotation_deg": 180, "offset": [24, 5]}
    r = {"primitive": "R", **win(0)}
    b = {"primitive": "B", "offset": [9, 0]}
    rbc = {"sequence": [r, {**b, **win(1)}, {**circle, **win(2)}]}
    # Fig. 4: a fast figure eight rides on B and a fast, small heart on the circle
    # (time scale 0.25: four times faster than their demos)
    eight = {"primitive": "eight", "scale": 0.3, "time_scale": 0.25, "weight": 1.0}
    heart = {"primitive": "heart", "scale": 0.08, "time_scale": 0.25, "weight": 1.0}
    fig4 = {"sequence": [
        r,
        {"parallel": [{**b, "weight": 1.0}, eight], **win(1)},
        {"parallel": [{**circle, "weight": 1.0}, heart], **win(2)}]}
    t_seq = t2 + 1.25 * PERIOD
    return [
        Panel("fig3a", "sequence R-A-L", "single",
              [Variant("fig3a_R_A_L", None, _spec(ral, ["R", "A", "L"], t2 + 1.5),
                       "Fig. 3A: R, then A, then L, blended by smoothstep windows")], [None],
              COMBINED),
        Panel("fig3b", "sequence R-B-circle", "single",
              [Variant("fig3b_R_B_circle", None, _spec(rbc, ["R", "B", "circle"], t_seq),
                       "Fig. 3B: R, then B, then a circle")], [None], COMBINED),
        Panel("fig4", "R-B-circle with eight on B and heart on the circle", "single",
              [Variant("fig4_R_Beight_circleheart", None,
                       _spec(fig4, ["R", "B", "circle", "eight", "heart"], t_seq),
                       "Fig. 4: Fig. 3B with a figure eight in parallel with B and a heart "
                       "in parallel with the circle")], [None], COMBINED,
              extra={"reference": "fig3b"}),
    ]


def panels() -> list[Panel]:
    """Every panel of Figures 1-4, in order."""
    out = _modulation_panels("A", "tab:blue", True) + _modulation_panels("heart",
                                                                         "tab:orange", False)
    out += [
        _weight_panel("fig2a", "parallel A + B, weights w and 1 - w", "A", "B", {}, {}, 1.5,
                      "same time scale"),
        _weight_panel("fig2b", "parallel A (time scale 0.25) + heart (time scale 6)", "A",
                      "heart", {"time_scale": 0.25}, {"time_scale": 6.0}, 6 * PERIOD,
                      "mixed time scales (A 0.25, heart 6)"),
        _weight_panel("fig2c", "parallel heart + circle, weights w and 1 - w", "heart",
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
        for v in p.variants:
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
                 cert.reason or "", time.perf_counter() - t0)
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


def plot_panel(panel: Panel, results: list[Result], path: Path, reference=None):
    """One PNG per panel: starts as circles, goals (centres) as diamonds, equal axes.

    A panel with `extra["goal_marker"]` false marks no goal (Fig. 1's heart: the caption's
    diamonds mark the discrete goal only).

    `reference`: results of another panel drawn in grey underneath (Fig. 4 over Fig. 3B).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm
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
    else:
        fig, ax = plt.subplots(figsize=(6.4, 5.6))
        if panel.kind == "weights":
            cmap, norm = matplotlib.colormaps["viridis"], Normalize(0.0, 1.0)
            for r in results:
                c = cmap(norm(r.variant.value))
                ax.plot(r.traj.y[:, 0], r.traj.y[:, 1], color=c, lw=1.6)
                _markers(ax, r.traj.y, r.goal, c, ms=6)
            sm = cm.ScalarMappable(norm=norm, cmap=cmap)
            a_name = results[0].variant.spec["plan"]["parallel"][0]["primitive"]
            fig.colorbar(sm, ax=ax, label=f"weight w of {a_name} (other: 1 - w)")
        elif panel.kind == "variants":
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
            ax.plot(r.traj.y[:, 0], r.traj.y[:, 1], color=panel.color, lw=1.8,
                    label=panel.key if reference else None)
            if reference:
                ax.legend(fontsize=8, loc="upper left")
            _markers(ax, r.traj.y, r.goal, panel.color, goal_marker=goal_marker)
        _finish(ax, f"{panel.key}: {panel.title}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


# --- table ----------------------------------------------------------------------------------

def panel_line(panel: Panel, results: list[Result]) -> str:
    """One line: the property, the range of certified rates and the largest cond(M)."""
    rates = [r.rate for r in results if r.rate is not None]
    conds = [r.cond for r in results if r.cond is not None]
    props = sorted({r.property for r in results})
    ok = all(r.status == "certified" for r in results)
    rate = (f"{min(rates):.4g}" if min(rates) == max(rates) else
            f"{min(rates):.4g} ... {max(rates):.4g}") if rates else "-"
    cond = f"{max(conds):.2g}" if conds else "-"
    status = "certified" if ok else "NOT certified"
    return (f"**{panel.key}** ({len(results)} spec{'s' * (len(results) > 1)}): {status}, "
            f"{' / '.join(props)}, rate {rate}, cond(M) <= {cond}")


def table(panels_results, quick: bool, elapsed: float) -> str:
    out = ["# Certificates behind the paper figures", "",
           f"Written by `scripts/reproduce_paper.py{' --quick' if quick else ''}` "
           f"({elapsed:.0f} s). One row per spec in examples/paper/.", ""]
    for panel, results in panels_results:
        out.append(f"- {panel_line(panel, results)}")
    out += ["", "| panel | spec | status | property | rate | cond(M) | verify [s] | "
            "rollout [s] |", "|---|---|---|---|---|---|---|---|"]
    for panel, results in panels_results:
        for r in results:
            rate = "-" if r.rate is None else f"{r.rate:.6g}"
            cond = "-" if r.cond is None else f"{r.cond:.3g}"
            out.append(f"| {panel.key} | `{r.path.name}` | {r.status} | {r.property} | {rate} "
                       f"| {cond} | {r.t_verify:.2f} | {r.t_rollout:.2f} |")
    return "\n".join(out) + "\n"


# --- main -----------------------------------------------------------------------------------

def run(out: Path, quick: bool, spec_dir: Path = SPEC_DIR, summary: Path | None = None) -> int:
    """Verify, roll out and plot every panel; returns the exit code."""
    from certificates.atomic import write_text_atomic
    from certificates.errors import InputError

    t_start = time.perf_counter()
    done, failed, summary_rows, by_key = [], [], [], {}
    for panel in panels():
        results = []
        for v in selected(panel, quick):
            path = spec_dir / f"{v.stem}.yaml"
            if not path.is_file():
                print(f"error: {path}: missing (run with --write-specs)", file=sys.stderr)
                return 2
            try:
                res = verify_and_roll(path, v, quick)
            except InputError as err:
                print(f"error: {err}", file=sys.stderr)
                return 2
            results.append(res)
            print(f"{panel.key} {path.name}: {res.status} ({res.property}), rate "
                  f"{res.rate if res.rate is None else f'{res.rate:.4g}'}, verify "
                  f"{res.t_verify:.2f} s, rollout {res.t_rollout:.2f} s", flush=True)
        bad = [r for r in results if r.status != "certified"]
        png = out / f"{panel.key}.png"
        if bad:
            for r in bad:
                print(f"NOT CERTIFIED: panel {panel.key}: {r.path}: {r.reason}",
                      file=sys.stderr)
            failed.append(panel.key)
        else:
            ref = by_key.get(panel.extra.get("reference"))
            plot_panel(panel, results, png, ref)
        summary_rows.append({
            "panel": panel.key, "png": None if bad else str(png),
            "specs": [{"spec": str(r.path), "status": r.status, "property": r.property,
                       "rate": r.rate, "cond": r.cond, "reason": r.reason,
                       "verify_s": r.t_verify, "rollout_s": r.t_rollout} for r in results]})
        done.append((panel, results))
        by_key[panel.key] = results
    elapsed = time.perf_counter() - t_start
    write_text_atomic(out / "certificates.md", table(done, quick, elapsed))
    if summary is not None:
        write_text_atomic(summary, json.dumps({"quick": quick, "seconds": elapsed,
                                               "panels": summary_rows}, indent=1) + "\n")
    print(f"{sum(len(r) for _, r in done)} specs, {len(done) - len(failed)} of {len(done)} "
          f"panels drawn into {out} in {elapsed:.1f} s")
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
