"""Human reports of a certificate: one self-contained HTML page and its Markdown twin.

Input is the certificate JSON as `cdmp verify -o` writes it (or the same dict in
memory). The report states what was proven (status, property, rate, region,
cond(M) and the overshoot bound sqrt(cond M), the composition tree with the rule
of each node, the checks and timings) and shows sampled simulations
(`certificates.report_plots`), always labelled as evidence, never as proof.

The HTML embeds its images as base64 PNG and references nothing external; the
Markdown twin links PNG files written into a ``<stem>_files`` folder beside it.
"""

from __future__ import annotations

import base64
import html
import math
from dataclasses import dataclass, field
from pathlib import Path

from certificates import check
from certificates.atomic import atomic_path, write_text_atomic
from certificates.errors import InputError

STATUSES = ("certified", "not certified", "refuted")
PROPERTIES = ("contraction", "transverse_contraction")

# What each rule says (docs/certify.md; paper Sec. IV): shown beside every tree node.
RULES = {
    "theorem:parallel_combination": "parallel combination: f = sum w_i f_i with one common "
                                    "metric, rate sum w_i lambda_i",
    "theorem:time_varying_parallel_combination": "a sequence: parallel combination with "
                                                 "time-varying weights sigma_i(t) in [0, 1] "
                                                 "(activations)",
    "theorem:sequential_combination": "sequential combination (Wang-Slotine): x2' = f(x2) + "
                                      "u(x1) - u(x2), f - u contracting: x2 -> x1",
    "theorem:hierarchical_combination": "hierarchical combination: driven system and driver, "
                                        "metric diag(M1, c M2)",
    "primitive:hierarchical_combination": "hierarchical combination of the transformation "
                                          "system (driven) with this primitive's canonical "
                                          "system (driver) through the bounded coupling",
    "theorem:independent_combination": "independent parts: block-diagonal metric, min rate",
    "theorem:preconditions": "preconditions of the composition theorems",
    "constant-lmi": "constant metric from an LMI, re-checked exactly (rationals) and by "
                    "interval arithmetic",
    "exact:linear-scalar": "scalar linear system: constant Jacobian, exact rate",
    "exact:scaled-metric": "the metric of an earlier search for these gains (the Jacobian "
                           "scales with 1/tau), its rate decided exactly on this tau's graph",
    "exact:inverse-square-radius": "oscillator in polar coordinates: the angle a clock, the "
                                   "radius as v = 1/r^2 linear, contracting at 2 gamma^2, "
                                   "exact",
    "given-metric": "given metric checked by interval arithmetic over the region",
    "sos": "polynomial metric by sum of squares, identities checked exactly",
}


@dataclass
class Report:
    """Everything a rendered report shows (built by `build_report`)."""

    doc: dict
    title: str
    summary: list  # [(label, text)]
    tree: dict
    checks: list
    timings: list  # [(node, phase, seconds)]
    notes: list = field(default_factory=list)
    figures: list = field(default_factory=list)
    system_rows: list = field(default_factory=list)  # [(state, dynamics, region)]
    metric_text: list | None = None
    parameters: str = ""


# ------------------------------------------------------------------ loading


def load_certificate(path) -> dict:
    """Read a certificate (`certificates.check.load_certificate`) and check what a report
    relies on; InputError (one line) for anything else."""
    doc = check.load_certificate(path)
    check_certificate(doc, Path(path))
    return doc


def check_certificate(doc, source) -> None:
    """The fields a report relies on, with their types; InputError naming the first bad one.

    Format, version and kind are `certificates.check.load_certificate`'s to check.
    """
    if not isinstance(doc.get("spec"), str | None):
        raise InputError(source, "spec", "expected the spec path as a string")
    _check_node(doc, source, "")


def _check_node(node, source, where, depth=0) -> None:
    if depth > 50:
        raise InputError(source, where, "expected a composition tree at most 50 deep")
    if not isinstance(node, dict):
        raise InputError(source, where or "", "expected a certificate object")
    p = f"{where}." if where else ""
    if node.get("status") not in STATUSES:
        raise InputError(source, f"{p}status", f"expected one of {', '.join(STATUSES)}, got "
                         f"{node.get('status')!r}")
    if node.get("property") not in PROPERTIES:
        raise InputError(source, f"{p}property", f"expected one of {', '.join(PROPERTIES)}, "
                         f"got {node.get('property')!r}")
    rate = node.get("rate")
    if rate is not None and _rate(rate) is None:
        raise InputError(source, f"{p}rate", "expected null, a number or {\"exact\", \"float\"}")
    if node.get("status") == "certified" and rate is None:
        raise InputError(source, f"{p}rate", "expected a rate for a certified certificate")
    if not isinstance(node.get("method", ""), str):
        raise InputError(source, f"{p}method", "expected a string")
    label = (node.get("extra") or {}).get("label") if isinstance(node.get("extra"), dict) else None
    if label is not None and not isinstance(label, str):
        raise InputError(source, f"{p}extra.label", "expected a string")
    timings = node.get("timings")
    if isinstance(timings, dict) and any(isinstance(v, bool) or not isinstance(v, int | float)
                                         for v in timings.values()):
        raise InputError(source, f"{p}timings", "expected an object of numbers (seconds)")
    cond = node.get("cond")
    if cond is not None and (isinstance(cond, bool) or not isinstance(cond, int | float)):
        raise InputError(source, f"{p}cond", "expected null or a number")
    for key, typ, name in (("checks", list, "a list"), ("timings", dict, "an object"),
                           ("children", list, "a list"), ("extra", dict, "an object"),
                           ("region", dict, "an object")):
        if key in node and node[key] is not None and not isinstance(node[key], typ):
            raise InputError(source, f"{p}{key}", f"expected {name}")
    for i, c in enumerate(node.get("children") or []):
        _check_node(c, source, f"{p}children[{i}]", depth + 1)


def _rate(v) -> float | None:
    if isinstance(v, dict):
        v = v.get("float")
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return None
    return float(v)


def _exact(v) -> str | None:
    return v.get("exact") if isinstance(v, dict) else None


def resolve_spec(doc, cert_path=None) -> Path | None:
    """The spec file a certificate names: relative to the cwd, then to its folder."""
    spec = doc.get("spec")
    if not spec:
        return None
    p = Path(spec)
    if p.is_file():
        return p
    if cert_path is not None and not p.is_absolute():
        q = Path(cert_path).parent / p
        if q.is_file():
            return q
    return None


# ------------------------------------------------------------------ the model


def certificate_tree(node) -> dict:
    """Composition tree of a certificate JSON (the JSON twin of `dmp_verify.tree`)."""
    extra = node.get("extra") or {}
    out = {"label": extra.get("label", ""), "method": node.get("method", ""),
           "status": node["status"], "property": node["property"],
           "rate": _rate(node.get("rate")), "cond": node.get("cond"),
           "reason": node.get("reason"), "checks": list(node.get("checks") or []),
           "rule": RULES.get(node.get("method", ""), "")}
    if "coupling_bound" in extra:
        out["coupling_bound"] = _fraction_float(extra["coupling_bound"])
    kids = [c for c in node.get("children") or []
            if str(c.get("method", "")).startswith(("theorem:", "primitive:"))
            or (c.get("extra") or {}).get("label")]
    out["children"] = [certificate_tree(c) for c in kids]
    return out


def _fraction_float(v):
    from fractions import Fraction

    try:
        return float(Fraction(str(v)))
    except (ValueError, ZeroDivisionError):
        return None


def all_nodes(node) -> list:
    """Every node of a certificate JSON, depth first."""
    out = [node]
    for c in node.get("children") or []:
        out.extend(all_nodes(c))
    return out


def build_report(doc: dict, cert_path=None, progress=None, verdict=None) -> Report:
    """Collect the report's content and render its figures (simulations included).

    `verdict` is the independent checker's (`certificates.check.Verdict`) on the file:
    the report shows it first, and a file whose "certified" the checker rejects is
    reported as rejected, never with the file's own word alone.
    """
    spec_name = doc.get("spec") or "(no spec named)"
    rate, cond = _rate(doc.get("rate")), doc.get("cond")
    rep = Report(doc=doc, title=f"cdmp certificate: {spec_name}", summary=[],
                 tree=certificate_tree(doc), checks=list(doc.get("checks") or []),
                 timings=_timings(doc))
    status = doc["status"]
    if verdict is not None and not verdict.ok and status == "certified":
        status = f"rejected by cdmp check ({verdict.status}; the file says certified)"
    rep.summary = [("status", status), ("property", doc["property"]),
                   ("rate", _rate_text(doc.get("rate")))]
    if verdict is not None:
        rep.summary.insert(0, ("independent check (cdmp check)", verdict.status + (
            ": " + "; ".join(verdict.reasons) if verdict.reasons else "")))
    if doc.get("claim_rate") is not None:
        holds = doc.get("claim_holds")
        rep.summary.append(("claim", f"rate {_fmt(_rate(doc['claim_rate']))} "
                            f"{'holds' if holds else 'is not proven'}"))
    rep.summary += [("method", doc.get("method") or "-"),
                    ("cond(M)", _fmt(cond)),
                    ("overshoot bound sqrt(cond M)",
                     _fmt(math.sqrt(cond)) if isinstance(cond, int | float) and cond >= 0
                     else "-")]
    if doc.get("reason"):
        rep.summary.append(("reason", str(doc["reason"])))
    if doc.get("sampled_rate") is not None:
        rep.summary.append(("sampled rate (evidence only, not a proof)",
                            _fmt(_rate(doc["sampled_rate"]))))
    spec_path = resolve_spec(doc, cert_path)
    is_dmp = _is_dmp(doc)
    problem = None
    if spec_path is None:
        rep.notes.append(f"The spec {spec_name!r} was not found (relative to the current "
                         "directory or to the certificate's folder): no simulations are shown.")
    else:
        _note_stale(rep, doc, spec_path)
        problem = _load_problem(rep, spec_path, is_dmp)
    rep.summary.append(("region", "; ".join(_region_lines(doc, problem, is_dmp)) or "-"))
    rep.summary += [("spec", spec_name), ("system hash", str(doc.get("system_hash") or "-"))]
    if problem is not None and not is_dmp:
        regions = _general_region_lines(doc, problem)
        rep.system_rows = [(n, problem.dynamics_text.get(n, ""), regions[i]
                            if i < len(regions) else "") for i, n in enumerate(problem.names)]
        rep.metric_text = problem.metric_text
        rep.parameters = ", ".join(f"{k} = {v:g}" for k, v in problem.parameters.items())
    if problem is not None:
        shown = rate if doc["status"] == "certified" and (verdict is None or verdict.ok) \
            else None
        if is_dmp and shown is not None:
            _push_row(rep, problem)
        _figures(rep, problem, spec_path, is_dmp, shown, cond, progress)
    return rep


def _push_row(rep, spec) -> None:
    """The push and phase envelopes (#17) next to the rate: what the certificate promises
    in the movement's units (`dmp.envelope`, `dmp.phase_envelope`)."""
    from dmp.compose import build
    from dmp.envelope import push_envelope
    from dmp.phase_envelope import phase_envelope

    plan = spec.plan if spec.orientation is None else spec.plan.chart_node()
    try:
        d = build(plan)
        env = push_envelope(d.alpha_z, d.beta_z, d.tau, dt=spec.dt)
        phase = phase_envelope(plan)
    except (InputError, ValueError) as err:
        rep.notes.append(f"No push envelope: {_first_line(err)}")
        return
    at = next(i for i, (k, _) in enumerate(rep.summary) if k == "rate") + 1
    rep.summary.insert(at, ("push (position and velocity bumped)", env.text()))
    rep.summary.insert(at + 1, ("phase (a delay, or an oscillator's phase jump)",
                                phase.text()))


def _is_dmp(doc) -> bool:
    return any(str(n.get("method", "")).startswith(("theorem:", "primitive:"))
               for n in all_nodes(doc))


def _note_stale(rep, doc, spec_path) -> None:
    import hashlib

    want = doc.get("spec_sha256")
    try:
        have = hashlib.sha256(Path(spec_path).read_bytes()).hexdigest()
    except OSError:
        return
    if want and want != have:
        rep.notes.append(f"The spec {str(spec_path)!r} has changed since this certificate was "
                         "made (sha256 differs): the plots show the current spec, which the "
                         "certificate does not cover. Run `cdmp check`.")


def _load_problem(rep, spec_path, is_dmp):
    try:
        if is_dmp:
            from certificates.spec import load_dmp_spec

            return load_dmp_spec(spec_path)
        from certificates.general import load_general_spec

        return load_general_spec(spec_path)
    except (InputError, ValueError, OSError) as err:
        rep.notes.append(f"The spec could not be loaded ({_first_line(err)}): no simulations "
                         "are shown.")
        return None


def _figures(rep, problem, spec_path, is_dmp, rate, cond, progress) -> None:
    from certificates import report_plots as rp

    try:
        if is_dmp:
            figs, notes = rp.dmp_figures(spec_path, all_nodes(rep.doc), rate, cond, progress)
        else:
            figs, notes = rp.general_figures(problem, rate, cond, progress)
    except (InputError, ValueError, TypeError, KeyError, IndexError, OSError, ArithmeticError,
            RuntimeError) as err:
        # the report of a proof must not fail because a simulation did
        rep.notes.append(f"Simulations failed ({_first_line(err)}): no figures are shown.")
        return
    rep.figures.extend(figs)
    rep.notes.extend(notes)
    rep.notes.append("Figures are sampled simulations (evidence, not proof): what is certified "
                     "is stated above.")


def _first_line(err) -> str:
    s = str(err).strip()
    return s.splitlines()[0] if s else type(err).__name__


def _timings(doc) -> list:
    rows, seen = [], set()
    for node in all_nodes(doc):
        label = (node.get("extra") or {}).get("label") or node.get("method") or "?"
        for phase, sec in (node.get("timings") or {}).items():
            key = (phase, sec)
            if key in seen or not isinstance(sec, int | float):
                # a shared part (the transformation system) appears under each leaf, and
                # a wrapper node repeats its inner proof's timings: count each run once
                continue
            seen.add(key)
            rows.append((label, str(phase), float(sec)))
    return rows


def _rate_text(v) -> str:
    r = _rate(v)
    if r is None:
        return "-"
    ex = _exact(v)
    return f"{r:.6g}" + (f" (exact {ex})" if ex else "")


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _region_lines(doc, problem, is_dmp) -> list:
    if not is_dmp:
        return _general_region_lines(doc, problem)
    try:
        return _dmp_region_lines(doc)
    except (TypeError, ValueError, KeyError):  # an odd region is shown as stored, not fatal
        return [str(doc.get("region"))[:200]]


def _dmp_region_lines(doc) -> list:
    out, seen = ["transformation system (y, z): all of R^n (linear)"], set()
    so3 = (doc.get("region") or {}).get("so3")
    if isinstance(so3, dict):  # issue #16: where the chart, and so the claim, holds
        c = ", ".join(f"{float(x):.6g}" for x in so3["centre"])
        out.insert(0, f"orientation: the geodesic ball of {float(so3['geodesic_radius']):.6g} "
                      f"rad around [{c}] (w, x, y, z), proven forward invariant; the chart "
                      "(y, z) is the rotation vector to that centre (and a pose's positions)")
    for node in all_nodes(doc):
        reg, label = node.get("region") or {}, (node.get("extra") or {}).get("label")
        if not label or label in seen:
            continue
        if "annulus" in reg:
            lo, hi = reg["annulus"]
            out.append(f"{label} oscillator: {lo:g} <= r <= {hi:g}")
            seen.add(label)
        elif "box" in reg and isinstance(reg.get("states"), list):
            for name, (lo, hi) in zip(reg["states"], reg["box"], strict=False):
                out.append(f"{name} in [{lo:g}, {hi:g}]")
            seen.add(label)
    return out


def _general_region_lines(doc, problem) -> list:
    reg = doc.get("region") or {}
    box = reg.get("box") or []
    names = list(problem.names) if problem is not None else [f"x{i + 1}" for i in range(len(box))]
    out = []
    try:
        per = set(reg.get("periodic") or [])
        for i, (name, (lo, hi)) in enumerate(zip(names, box, strict=False)):
            out.append(f"{name} in [{lo:g}, {hi:g}]" + (" (periodic)" if i in per else ""))
    except (TypeError, ValueError):
        return [str(reg)[:200]]
    if problem is not None and problem.t_range:
        out.append(f"t in [{problem.t_range[0]:g}, {problem.t_range[1]:g}]")
    return out


# ------------------------------------------------------------------ rendering

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.5em}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #ddd;padding:.3em .6em;
text-align:left;vertical-align:top}th{background:#f5f5f5}
.badge{display:inline-block;padding:.1em .6em;border-radius:.8em;color:#fff;font-weight:600}
.certified{background:#2e7d32}.not-certified{background:#b26a00}.refuted{background:#c62828}
ul.tree{list-style:none;padding-left:1.2em;border-left:2px solid #e3e3e3}
ul.tree li{margin:.4em 0}.rule{color:#555;font-size:.92em}code{background:#f4f4f4;
padding:0 .25em;border-radius:3px}figure{margin:1.2em 0}img{max-width:100%;border:1px solid #eee}
figcaption{color:#444;font-size:.93em;max-width:900px}.note{background:#fff8e1;
border-left:4px solid #f0b400;padding:.4em .8em;margin:.5em 0}details{margin:.2em 0}
"""


def _badge(status) -> str:
    return f'<span class="badge {status.replace(" ", "-")}">{html.escape(status)}</span>'


def render_html(rep: Report) -> str:
    """A self-contained HTML page: inline CSS, images as data: URIs, no external asset."""
    e = html.escape
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{e(rep.title)}</title><style>{CSS}</style></head><body>",
           f"<h1>{e(rep.title)}</h1>", "<table>"]
    for label, text in rep.summary:
        cell = _badge(text) if label == "status" else e(text)
        out.append(f"<tr><th>{e(label)}</th><td>{cell}</td></tr>")
    out.append("</table>")
    out += [f'<p class="note">{e(n)}</p>' for n in rep.notes]
    if rep.system_rows:
        out += ["<h2>System</h2>", "<table><tr><th>state</th><th>dx/dt</th><th>region</th></tr>"]
        out += [f"<tr><td>{e(s)}</td><td><code>{e(d)}</code></td><td>{e(r)}</td></tr>"
                for s, d, r in rep.system_rows]
        out.append("</table>")
        if rep.parameters:
            out.append("<p>Parameters: " + e(rep.parameters) + "</p>")
        if rep.metric_text:
            out.append("<p>Given metric: " + "; ".join(
                "[" + ", ".join(f"<code>{e(str(x))}</code>" for x in row) + "]"
                for row in rep.metric_text) + "</p>")
    if rep.figures:
        out.append("<h2>Figures</h2>")
    for fig in rep.figures:
        data = base64.b64encode(fig.png).decode("ascii")
        out.append(f'<figure><img alt="{e(fig.title)}" src="data:image/png;base64,{data}">'
                   f"<figcaption><b>{e(fig.title)}.</b> {e(fig.caption)}</figcaption></figure>")
    out += ["<h2>Composition tree</h2>", '<ul class="tree">', _html_node(rep.tree), "</ul>"]
    if rep.checks:
        out += ["<h2>Checks</h2>", "<ul>"] + [f"<li>{e(str(c))}</li>" for c in rep.checks]
        out.append("</ul>")
    if rep.timings:
        out += ["<h2>Timings</h2>", "<table><tr><th>part</th><th>phase</th><th>s</th></tr>"]
        out += [f"<tr><td>{e(a)}</td><td>{e(b)}</td><td>{c:.3g}</td></tr>"
                for a, b, c in rep.timings]
        out.append("</table>")
    out += ["<p><small>Generated by <code>cdmp report</code>. Status, rates and bounds come "
            "from the certificate; figures are simulations.</small></p>", "</body></html>"]
    return "\n".join(out) + "\n"


def _node_line(node) -> str:
    bits = [f"{node['label'] or '(top)'}: {node['method'] or '?'}", node["status"],
            f"rate {_fmt(node['rate'])}"]
    if node.get("cond") is not None:
        bits.append(f"cond(M) {_fmt(node['cond'])}")
    if node.get("coupling_bound") is not None:
        bits.append(f"coupling bound {_fmt(node['coupling_bound'])}")
    return ", ".join(bits)


def _html_node(node) -> str:
    e = html.escape
    s = [f"<li>{_badge(node['status'])} <b>{e(node['label'] or '(top)')}</b> "
         f"<code>{e(node['method'] or '?')}</code>, {e(node['property'])}, "
         f"rate {e(_fmt(node['rate']))}"]
    if node.get("cond") is not None:
        s.append(f", cond(M) {e(_fmt(node['cond']))}")
    if node.get("coupling_bound") is not None:
        s.append(f", coupling bound {e(_fmt(node['coupling_bound']))}")
    if node["rule"]:
        s.append(f'<div class="rule">{e(node["rule"])}</div>')
    if node.get("reason"):
        s.append(f'<div class="rule">reason: {e(str(node["reason"]))}</div>')
    if node["checks"]:
        s.append(f"<details><summary>{len(node['checks'])} check(s)</summary><ul>"
                 + "".join(f"<li>{e(str(c))}</li>" for c in node["checks"]) + "</ul></details>")
    if node["children"]:
        s.append('<ul class="tree">' + "".join(_html_node(c) for c in node["children"]) + "</ul>")
    return "".join(s) + "</li>"


def render_markdown(rep: Report, files_dir: str) -> str:
    """The Markdown twin; images are linked as ``files_dir/<name>.png``."""
    out = [f"# {rep.title}", ""]
    out += [f"- **{label}**: {text}" for label, text in rep.summary]
    out += [""] + [f"> {n}\n" for n in rep.notes]
    if rep.system_rows:
        out += ["## System", "", "| state | dx/dt | region |", "|---|---|---|"]
        out += [f"| {s} | `{d.replace('|', chr(92) + '|')}` | {r} |"
                for s, d, r in rep.system_rows]
        if rep.parameters:
            out += ["", f"Parameters: {rep.parameters}"]
        if rep.metric_text:
            out += ["", "Given metric: " + "; ".join(
                "[" + ", ".join(f"`{x}`" for x in row) + "]" for row in rep.metric_text)]
        out.append("")
    if rep.figures:
        out += ["## Figures", ""]
    for fig in rep.figures:
        out += [f"![{fig.title}]({files_dir}/{fig.name}.png)", "",
                f"*{fig.title}.* {fig.caption}", ""]
    out += ["## Composition tree", ""]

    def walk(node, depth):
        line = f"{'  ' * depth}- {_node_line(node)}"
        if node["rule"]:
            line += f" — {node['rule']}"
        out.append(line)
        if node.get("reason"):
            out.append(f"{'  ' * (depth + 1)}- reason: {node['reason']}")
        for c in node["children"]:
            walk(c, depth + 1)

    walk(rep.tree, 0)
    if rep.checks:
        out += ["", "## Checks", ""] + [f"- {c}" for c in rep.checks]
    if rep.timings:
        out += ["", "## Timings", "", "| part | phase | s |", "|---|---|---|"]
        out += [f"| {a} | {b} | {c:.3g} |" for a, b, c in rep.timings]
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ writing


def write_report(rep: Report, html_path, md_path) -> list[Path]:
    """Write HTML, Markdown and ``<md stem>_files/*.png`` atomically; return the paths."""
    html_path, md_path = Path(html_path), Path(md_path)
    files = md_path.parent / f"{md_path.stem}_files"
    written = []
    for fig in rep.figures:
        png = files / f"{fig.name}.png"
        with atomic_path(png) as tmp:
            tmp.write_bytes(fig.png)
        written.append(png)
    write_text_atomic(md_path, render_markdown(rep, files.name))
    write_text_atomic(html_path, render_html(rep))
    return [html_path, md_path, *written]


def report_files(doc: dict, html_path, md_path, cert_path=None, *, announce=print,
                 verdict=None) -> list:
    """Build and write a report, with a progress bar on a terminal; announce the files.

    `announce` gets one line naming the files written (None: say nothing); `verdict`
    as in `build_report`.
    """
    from certificates.output import progress_bar, want_progress

    with progress_bar(enabled=want_progress()) as progress:
        rep = build_report(doc, cert_path, progress, verdict)
    paths = write_report(rep, html_path, md_path)
    if announce is not None:
        extra = f" (+ {len(paths) - 2} PNG in {paths[2].parent})" if len(paths) > 2 else ""
        announce(f"report: {paths[0]}, {paths[1]}{extra}")
    return paths


def write_verify_report(doc: dict, args) -> None:
    """DIR/report.html and DIR/report.md (+ DIR/report_files/*.png) by `certificates.report`.

    The line naming the files goes to stderr with --json (stdout is the JSON).
    """
    import sys

    rep = Path(args.report)
    announce = (lambda line: print(line, file=sys.stderr)) if args.json else print
    report_files(doc, rep / "report.html", rep / "report.md", announce=announce)
