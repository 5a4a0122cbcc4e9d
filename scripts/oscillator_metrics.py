"""The oscillator's radius rate with each radial metric, side by side (docs/certify.md).

    python scripts/oscillator_metrics.py              # the Markdown table
    python scripts/oscillator_metrics.py --quick      # three inner radii only

For each inner radius r_in (outer radius 1.5, gamma = 1, tau = 1) the radius rate is
proven three ways, each by `cdmp verify` on a general-system spec (intervals, no theorem):

- metric 1 on r (certificates up to version 2): exact value ``3 r_in^2 - gamma^2``;
- Remark 3's metric, corrected (m_thth = tau^2 (gamma^2 - r^2)^2 + 1, transverse
  contraction in (r, theta)): exact value ``2 r_in^2``;
- metric 1 on v = 1/r^2, i.e. 4 r^-6 on r (what compositions use, version 3): exact value
  ``2 gamma^2``, claimed and decided exactly on the linear v-system, and by `dmp.certify` for a
  rhythmic primitive on the annulus ``verify: {annulus: [r_in, 1.5]}``.

The last column is the price of the v metric in r: its cond over the annulus,
``(r_out / r_in)^6``, so perturbations of r are bounded by ``(r_out / r_in)^3`` times
the exponential.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import tempfile
from contextlib import redirect_stdout
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from certificates.cli import main  # noqa: E402
from dmp.certify import rhythmic_phase_certificate  # noqa: E402

R_OUT = 1.5
INNER = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95]

METRIC_1 = """system: {{states: [r], dynamics: {{r: "r*(1 - r**2)"}}}}
region: {{box: {{r: [{r_in}, {r_out}]}}}}
metric: [[1]]
"""
REMARK_3 = """system: {{states: [r, theta], dynamics: {{r: "r*(1 - r**2)", theta: "1"}}}}
region: {{box: {{r: [{r_in}, {r_out}], theta: [0, 6.283185307179586]}}, periodic: [theta]}}
property: transverse_contraction
metric: [["1/r**2", "-(1 - r**2)/r"], ["-(1 - r**2)/r", "(1 - r**2)**2 + 1"]]
"""
INVERSE_SQUARE = """system: {{states: [v], dynamics: {{v: "2 - 2*v"}}}}
region: {{box: {{v: [{v_lo!r}, {v_hi!r}]}}}}
metric: [[1]]
rate: 2
"""


def proven_rate(folder: Path, name: str, text: str) -> str:
    """The rate `cdmp verify` proves for this spec, or why none."""
    spec = folder / f"{name}.yaml"
    spec.write_text(text)
    out = io.StringIO()
    with redirect_stdout(out):
        main(["verify", str(spec), "--json"])
    s = json.loads(out.getvalue())
    if s["status"] != "certified":
        return "none"
    return f"{s['rate']:.4g}"


def rows(inner):
    from dmp.structure import radius_coordinate

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for r_in in inner:
            fill = {"r_in": r_in, "r_out": R_OUT}
            m1 = proven_rate(folder, f"m1_{r_in}", METRIC_1.format(**fill))
            r3 = proven_rate(folder, f"r3_{r_in}", REMARK_3.format(**fill))
            v_lo, v_hi = radius_coordinate(r_in, R_OUT)
            inv = proven_rate(folder, f"v_{r_in}", INVERSE_SQUARE.format(v_lo=v_lo, v_hi=v_hi))
            dmp_rate = rhythmic_phase_certificate(1.0, "0:circle", (r_in, R_OUT)).rate
            exact1 = 3 * r_in**2 - 1
            yield (f"| {r_in:g} | {exact1:.4g} | {m1} | {2 * r_in**2:.4g} | {r3} | 2 | {inv} "
                   f"| {float(dmp_rate):g} | {(R_OUT / r_in) ** 6:.3g} |")


def main_(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="three inner radii only")
    args = ap.parse_args(argv)
    inner = [0.3, 0.8, 0.95] if args.quick else INNER
    print("| r_in | metric 1 on r: 3 r_in^2 - 1 | proven | Remark 3 corrected: 2 r_in^2 "
          "| proven | 1 on v = 1/r^2: 2 gamma^2 | proven | `dmp.certify` | cond in r "
          "(r_out/r_in)^6 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows(inner):
        print(row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main_())
