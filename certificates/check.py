"""The independent checker: re-prove a stored certificate without trusting its search.

A small trusted core. It imports no solver and none of the search code (the
`cvxpy`/LMI/SOS modules); it rebuilds the system from the spec, re-derives the
Jacobian structure, and re-proves every stored number with exact rational
arithmetic or interval (arb) enclosures:

- DMP certificates: the transformation system's metric and rate exactly (its
  Jacobian is constant); discrete phase rates exactly; oscillator radius rates (linear
  in v = 1/r^2) and the annulus' forward invariance exactly (polar form), and the zero
  coupling from an oscillator radius symbolically on the rebuilt graph; discrete
  coupling bounds recomputed by ball arithmetic; each hierarchical node's 2x2
  condition and block metric exactly.
- General certificates: constant or state-dependent metrics re-proven on the
  stored region by interval bisection (`contraction.rate_cells`), the metric's
  positive definiteness included.

Verdicts: "valid" (everything re-proves, and the claim re-read from the spec
holds), "not certified" (the file honestly says it certifies nothing: refuted or
not proven), "invalid" (something does not re-prove, a field contradicts what is
re-proven, or the file was edited), "stale" (the spec or a primitive changed
after certification). The verdict is derived from what is re-proven; the file's
own `status`, `claim_rate` and `claim_holds` are only compared with it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

from certificates.binding import binding_hash, dmp_binding, general_binding, sealed
from certificates.output import FORMAT, FORMAT_VERSION, jsonable
from contraction.errors import InputError
from contraction.exact import eigen_bounds, is_positive_definite, rate_text, to_float
from dmp.options import annulus_of

VERSION = FORMAT_VERSION
VALID, INVALID, STALE, NOT_CERTIFIED = "valid", "invalid", "stale", "not certified"
STATUSES = ("certified", "not certified", "refuted")  # what `cdmp verify` writes


@dataclass
class Verdict:
    status: str
    reasons: list[str] = field(default_factory=list)
    checks: list[str] = field(default_factory=list)
    spec: str | None = None  # the spec file the certificate was checked against

    @property
    def ok(self) -> bool:
        return self.status == VALID


class _Invalid(Exception):
    pass


def _frac(v) -> Fraction:
    """A stored exact number: {"exact": "p/q", ...}, "p/q", or an int."""
    if isinstance(v, dict) and "exact" in v:
        v = v["exact"]
    if isinstance(v, bool) or not isinstance(v, str | int):
        raise _Invalid(f"expected an exact number, got {str(v)[:40]}")
    try:
        return Fraction(v)
    except (ValueError, ZeroDivisionError):
        raise _Invalid(f"not an exact number: {str(v)[:40]}") from None


def _fmat(m) -> list[list[Fraction]]:
    if not isinstance(m, list) or not m or not all(isinstance(r, list) for r in m):
        raise _Invalid("metric is not a matrix")
    out = [[_frac(v) for v in row] for row in m]
    if any(len(r) != len(out) for r in out):
        raise _Invalid("metric is not square")
    return out


MAX_BYTES = 50_000_000


def load_certificate(path) -> dict:
    """Read a certificate file: JSON, format, version and kind; InputError (one line) else."""
    path = Path(path)
    try:
        if path.stat().st_size > MAX_BYTES:
            raise InputError(path, "", f"expected a certificate of at most {MAX_BYTES} bytes")
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, "", "certificate file not found") from None
    except IsADirectoryError:
        raise InputError(path, "", "is a directory, expected a certificate JSON file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, "", f"cannot read file ({err.__class__.__name__})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(path, "", f"not a JSON certificate: malformed at line {err.lineno} "
                         f"column {err.colno} ({err.msg})") from None
    except RecursionError:
        raise InputError(path, "", "not a JSON certificate: nested too deeply") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(path, "format", f"expected a cdmp certificate (\"format\": "
                         f"\"{FORMAT}\", as written by cdmp verify -o)")
    if doc.get("version") != VERSION or isinstance(doc.get("version"), bool):
        old = isinstance(doc.get("version"), int) and 0 < doc["version"] < VERSION
        raise InputError(path, "version", f"expected certificate format version {VERSION}, "
                         f"got {doc.get('version')!r}" + (" (written by an older cdmp: run "
                                                          "cdmp verify again)" if old else ""))
    if doc.get("kind") not in ("dmp", "general"):
        raise InputError(path, "kind", "expected 'dmp' or 'general'")
    return doc


def _spec_path(doc, cert_path: Path, spec) -> Path:
    if spec is not None:
        return Path(spec)
    stored = Path(str(doc.get("spec", "")))
    for cand in (stored, cert_path.parent / stored):
        if cand.is_file():
            return cand
    raise _Invalid(f"the certified spec {stored} is not found (pass it as SPEC)")


def check_file(cert_path, spec=None) -> Verdict:
    """Check a certificate file (and, optionally, against a given spec file)."""
    cert_path = Path(cert_path)
    return check_document(load_certificate(cert_path), cert_path, spec)


def check_document(doc: dict, cert_path, spec=None) -> Verdict:
    """Check a loaded certificate; `cert_path` is where it lives (or would), for finding
    its spec when `spec` is not given. `cdmp verify` runs this on what it is about to
    write, so that what it calls certified is what `cdmp check` accepts."""
    cert_path = Path(cert_path)
    v = Verdict(VALID)
    try:
        if not sealed(doc):
            raise _Invalid("the certificate was edited after it was written (certificate_hash)")
        binding = doc.get("binding")
        if not isinstance(binding, dict) or binding_hash(binding) != doc.get("binding_hash"):
            raise _Invalid("the binding or its hash was edited")
        status = doc.get("status")
        if status not in STATUSES:
            raise _Invalid(f"unknown status {str(status)[:40]!r}")
        if status != "certified":
            # nothing is claimed, so nothing needs re-proving: an honest refusal, which
            # `cdmp verify` always writes with its reason and never with a holding claim
            if not isinstance(doc.get("reason"), str) or not doc["reason"].strip() or \
                    doc.get("claim_holds") is True:
                raise _Invalid(f"status {status!r} without a reason, or with a claim that "
                               "holds: not as cdmp verify writes it")
            v.status = NOT_CERTIFIED
            v.reasons.append(f"the certificate says {status!r}: {str(doc.get('reason'))[:300]}")
            return v
        path = _spec_path(doc, cert_path, spec)
        v.spec = str(path)
        if doc["kind"] == "dmp":
            _check_dmp(doc, path, v)
        else:
            _check_general(doc, path, v)
    except _Invalid as err:
        v.status = INVALID
        v.reasons.append(str(err))
    except InputError as err:  # the spec (or a demo) no longer loads: changed since
        v.status = STALE
        v.reasons.append(f"the spec or a file it names changed: {err}")
    except (ArithmeticError, ValueError, TypeError, KeyError, IndexError, AttributeError,
            RecursionError, MemoryError, NotImplementedError, RuntimeError) as err:
        # a file that makes the re-proof fail in an unforeseen way proves nothing; the
        # gate goes on with the next certificate
        v.status = INVALID
        v.reasons.append(f"could not be re-checked ({type(err).__name__}: "
                         f"{' '.join(str(err).split())[:200]})")
    return v


# --- DMP ----------------------------------------------------------------------------------
def _check_dmp(doc, spec_path: Path, v: Verdict) -> None:
    from certificates.spec import load_dmp_spec, options_from_spec
    from dmp.compose import build, transformation_tau
    from dmp.structure import structure_checks

    spec = load_dmp_spec(spec_path)
    opts = options_from_spec(spec_path)
    now = dmp_binding(spec, opts)
    if now != doc["binding"]:
        changed = [k for k in ("plan", "primitives", "options", "orientation") if now.get(k)
                   != doc["binding"].get(k)]
        if ("plan" in changed or "options" in changed or "orientation" in changed) and \
                _sha256(spec_path) == doc.get("spec_sha256"):
            raise _Invalid("the certificate's binding does not match its unchanged spec "
                           f"({', '.join(changed)} edited)")
        prims = [n for n in set(now["primitives"]) | set(doc["binding"]["primitives"])
                 if now["primitives"].get(n) != doc["binding"]["primitives"].get(n)]
        v.status = STALE
        v.reasons.append("changed since certification: " + ", ".join(changed) +
                         (f" (primitives {sorted(prims)})" if prims else ""))
        return
    if doc.get("claim_rate") is not None or doc.get("claim_holds") is not None:
        raise _Invalid("a DMP certificate carries no claim (claim_rate, claim_holds)")
    plan, stored = spec.plan, doc
    if spec.orientation is not None:  # the ball first (cheap to refuse), then the chart
        stored = _check_so3(doc, spec, v)
        plan = spec.plan.chart_node()
    dsys = build(plan)
    _note_system_hash(doc, dsys.system, v)
    st = structure_checks(dsys)
    if isinstance(st, str):
        raise _Invalid(f"structure: {st}")
    v.checks += st.checks
    tau = transformation_tau(plan)
    ctx = _DMPContext(dsys, tau, opts, v, st)
    ctx.node(plan, stored)
    v.checks.append(f"{ctx.n_nodes} composition node(s) and {ctx.n_oscillators} oscillator "
                    "radius rate(s) re-proven exactly")


def _check_so3(doc, spec, v: Verdict) -> dict:
    """An orientation certificate (issue #16): its ball re-proven, its claims the chart's.

    The root says: the chart certificate (its one child, re-proven as any DMP tree by the
    caller) holds on the geodesic ball of the stated radius around the plan's centre,
    because the radius is below the cut locus and the motion provably stays within it.
    Returns the chart certificate.
    """
    import math

    import numpy as np

    from dmp.orientation import CUT_MARGIN
    from dmp.orientation_certify import METHOD, invariance_bound
    from dmp.orientation_plan import SAME_CENTRE

    info = spec.orientation
    kids = doc.get("children") or []
    if doc.get("method") != METHOD or len(kids) != 1 or not isinstance(kids[0], dict):
        raise _Invalid(f"an orientation spec needs a {METHOD} certificate with one child (the "
                       "chart's)")
    chart = kids[0]
    region = doc.get("region")
    so3 = region.get("so3") if isinstance(region, dict) else None
    if not isinstance(so3, dict) or set(so3) != {"centre", "geodesic_radius"}:
        raise _Invalid("region.so3 must hold exactly the centre and the geodesic radius")
    rho = so3["geodesic_radius"]
    # the centre is a computed float (a rhythmic one a Karcher mean, through libm): another
    # machine may differ in the last bits. The stated ball around the stated centre holds
    # if the motion stays within rho - d of the rebuilt centre, d their angle (padded)
    centre = so3["centre"]
    if not isinstance(centre, list) or len(centre) != 4 or not all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
            for x in centre) or abs(math.fsum(x * x for x in centre) - 1) > 1e-9:
        raise _Invalid("region.so3.centre is not a unit quaternion")
    from dmp import quaternion as qt

    d = float(qt.angle(qt.multiply(np.asarray(centre, float), qt.conjugate(info.centre))))
    if not d <= SAME_CENTRE:
        raise _Invalid(f"region.so3.centre is {d:.3g} rad from the plan's chart centre")
    d = Fraction(d) + Fraction(1, 10**12)
    if isinstance(rho, bool) or not isinstance(rho, int | float) or not 0 < rho < math.pi - \
            CUT_MARGIN:
        raise _Invalid(f"geodesic radius {str(rho)[:40]} is not in (0, pi - {CUT_MARGIN:g}): the "
                       "chart Log is a diffeomorphism only below the cut locus")
    if info.radius is not None and rho != info.radius:
        raise _Invalid(f"geodesic radius {rho} is not the spec's region.geodesic_radius "
                       f"{info.radius}")
    if {k: w for k, w in region.items() if k != "so3"} != chart.get("region"):
        raise _Invalid("the orientation certificate's region is not its chart's")
    for key in ("property", "rate", "metric", "cond"):
        if doc.get(key) != chart.get(key):
            raise _Invalid(f"the orientation certificate's {key} is not its chart's")
    bound, how = invariance_bound(spec.plan)
    if bound is None:
        raise _Invalid(f"forward invariance of the ball does not re-prove: {how}")
    if not bound + d <= Fraction(rho):
        raise _Invalid(f"the motion is proven to stay within {float(bound):.9g} rad of the "
                       f"centre, not within the stated radius {rho}")
    stored = (doc.get("extra") or {}).get("invariance_bound")
    if not isinstance(stored, str) or _frac(stored) < bound * (1 - Fraction(1, 10**6)):
        raise _Invalid("the stored invariance bound is below the re-proven one")
    if _frac(stored) > Fraction(rho):
        raise _Invalid("the stored invariance bound is beyond the stated ball")
    if chart.get("status") != "certified":
        raise _Invalid("the chart certificate does not say certified")
    v.checks.append(f"geodesic ball of {rho:.6g} rad < pi around the chart centre: the motion "
                    f"stays within {float(bound):.6g} rad, re-proven ({how.split(':')[0]})")
    return chart


# A pure function of its inputs, recomputed here (never read from the search's cache);
# memoised within one process so that a gate over many certificates pays once.
@lru_cache(maxsize=512)
def _coupling(weights: bytes, shape, alpha_s, cells) -> Fraction:
    import numpy as np

    from dmp.coupling import discrete_coupling_bound

    return discrete_coupling_bound(np.frombuffer(weights).reshape(shape), alpha_s, cells)


class _DMPContext:
    def __init__(self, dsys, tau, opts, v, structure):
        self.dsys, self.tau, self.opts, self.v = dsys, Fraction(float(tau)), opts, v
        self.structure = structure
        self.counter = 0
        self.trans = {}  # which transformation system -> (metric, rate) once verified
        self.n_oscillators = 0
        self.n_nodes = 0

    # each node returns (phase metrics+rates, couplings) recomputed here
    def node(self, node, stored: dict):
        from dmp.combine import Modulated, Parallel

        self.n_nodes += 1
        if stored.get("status") != "certified":  # a certified tree says so at every node
            raise _Invalid(f"a node of the tree says {str(stored.get('status'))[:40]!r}")
        kids = stored.get("children") or []
        shared = ("shared", self.structure.A, self.tau)
        if isinstance(node, Modulated):
            label = f"{self.counter}:{node.primitive.name or node.primitive.kind}"
            self.counter += 1
            own = self.dsys.retimed.get(label)
            want = "retimed" if own is not None else "primitive"
            if stored.get("method") != f"{want}:hierarchical_combination" or len(kids) != 2:
                raise _Invalid(f"a primitive node's certificate has the wrong shape (leaf "
                               f"{label} needs {want}:hierarchical_combination)")
            self.transformation(kids[0], shared)
            coupling = self.coupling(node)
            if own is None:
                phases, couplings = [self.phase(node, kids[1], label)], [coupling]
            else:
                from dmp.coupling import retimed_coupling

                block = kids[1]
                inner = block.get("children") or []
                if block.get("method") != "primitive:hierarchical_combination" or \
                        len(inner) != 2:
                    raise _Invalid(f"leaf {label}'s own system has the wrong shape")
                _sl, tau_l, coef = own
                own_trans = self.transformation(inner[0], (label, self.structure.own_A[label],
                                                           Fraction(float(tau_l))))
                phase = self.phase(node, inner[1], label)
                metric = self.hierarchical(block, [phase], [coupling], own_trans,
                                           Fraction(float(tau_l)))
                self.n_nodes += 1
                phases = [(metric, _frac(block.get("rate")), phase[2], block.get("region"))]
                couplings = [retimed_coupling(coupling, coef)]
        else:
            want = ("theorem:parallel_combination" if isinstance(node, Parallel) else
                    "theorem:time_varying_parallel_combination")
            if stored.get("method") != want or len(kids) != len(node.nodes):
                raise _Invalid(f"node {stored.get('method')!r} does not match the plan ({want})")
            factors = ([Fraction(w) for w in node.weights] if isinstance(node, Parallel)
                       else [Fraction(1)] * len(node.nodes))
            phases, couplings = [], []
            for child, kid, f in zip(node.nodes, kids, factors, strict=True):
                p, c = self.node(child, kid)
                phases += p
                couplings += [f * x for x in c]
        self.hierarchical(stored, phases, couplings, self.trans["shared"], self.tau)
        return phases, couplings

    def transformation(self, stored, which):
        """The stored transformation certificate re-proven on A (one per tau)."""
        key, A, tau = which
        m, rate = _fmat(stored.get("metric")), _frac(stored.get("rate"))
        if key in self.trans:
            if (m, rate) != self.trans[key]:
                raise _Invalid("two certificates of one transformation system differ")
            return self.trans[key]
        n = self.dsys.n_dims
        if stored.get("region") != {"states": "all (y, z): the system is linear"}:
            raise _Invalid("transformation certificate region edited")
        if len(m) != 2 * n or not is_positive_definite(m):
            raise _Invalid("transformation metric is not positive definite")
        if rate <= 0:
            raise _Invalid("transformation rate is not positive")
        # -(A^T M + M A + 2 rate M) must be positive semidefinite: check it is PD after
        # adding nothing (the search solves with a margin, so strictness is expected)
        q = [[-(sum(A[k][i] * m[k][j] + m[i][k] * A[k][j] for k in range(2 * n))
                + 2 * rate * m[i][j]) for j in range(2 * n)] for i in range(2 * n)]
        if not is_positive_definite(q):
            raise _Invalid("the transformation system's metric does not prove its rate")
        _cond_at_least(stored, [(m, Fraction(1))], "transformation system")
        _cond_within(m, self.opts.cond_bound, "the transformation system's metric")
        self.trans[key] = (m, rate)
        self.v.checks.append(f"transformation system (tau = {float(tau):.6g}): A^T M + M A "
                             f"<= -2*{float(rate):.6g} M exactly (rational LDL^T)")
        return self.trans[key]

    def phase(self, leaf, stored, label):
        p = leaf.primitive
        rate = _frac(stored.get("rate"))
        if stored.get("cond") != 1.0:
            raise _Invalid(f"phase {label}: cond of the identity metric must be 1")
        if p.kind == "discrete":
            want = self.structure.discrete_rates.get(label)
            if rate != want or _fmat(stored.get("metric")) != [[1]]:
                raise _Invalid(f"discrete phase {label}: rate {rate_text(rate)} is not the "
                               "graph's alpha_s/(tau k) = "
                               f"{None if want is None else rate_text(want)}")
            region = {"box": [[0.0, 1.0]], "states": [f"{label}.s"]}
            if stored.get("region") != region:
                raise _Invalid(f"discrete phase {label}: region edited (must be s in [0, 1])")
            return ([[Fraction(1)]], rate, False, region)
        from dmp.structure import OSCILLATOR_METHOD, hopf_radial_rate, oscillator_region

        # the annulus is the options' (the spec's), not one the file chose
        r_in, r_out = annulus_of(self.opts.annulus, p.gamma)
        if stored.get("region") != jsonable(oscillator_region(label, r_in, r_out)):
            raise _Invalid(f"oscillator {label}: region is not the options' annulus "
                           f"{[r_in, r_out]} in the coordinate v = 1/r^2")
        if stored.get("method") != OSCILLATOR_METHOD:
            raise _Invalid(f"oscillator {label}: method {stored.get('method')!r}, expected "
                           f"{OSCILLATOR_METHOD!r}")
        if _fmat(stored.get("metric")) != [[1]]:
            raise _Invalid(f"oscillator {label}: the metric on v = 1/r^2 is not 1")
        region = stored["region"]
        # exact: the graph is the Hopf form (structure check), whose radius in v = 1/r^2
        # is dv/dt = 2 - 2 gamma^2 v
        want, why = hopf_radial_rate(p.gamma, r_in, r_out)
        if not 0 < rate <= want:
            raise _Invalid(f"oscillator {label}: rate {float(rate):.6g} is not proven by the "
                           f"radius (exact 2 gamma^2 = {float(want):.6g}; {why[0]})")
        self.n_oscillators += 1
        return ([[Fraction(1)]], rate, True, region)

    def coupling(self, leaf):
        p = leaf.primitive
        if p.kind == "rhythmic":
            return Fraction(0)  # reads the unit vector only: checked by structure_checks
        from dmp.coupling import rotation_norm_bound

        w = p.weights.astype(float)
        b = _coupling(w.tobytes(), w.shape, p.alpha_s, self.opts.coupling_cells)
        # ||R|| may exceed 1 by the rotation tolerance: bounded exactly, as in the search
        return Fraction(float(leaf.scale)) * rotation_norm_bound(leaf.rotation) * b

    def hierarchical(self, stored, phases, couplings, trans, tau):
        """Re-prove a node: `trans` = (M_T, l1) driven by `phases` (metric, rate,
        transverse, region) through `couplings`; returns the node's metric."""
        extra = stored.get("extra") or {}
        lam = _frac(stored.get("rate"))
        c = _frac(extra.get("block_weight"))
        k_stored = _frac(extra.get("coupling_bound"))
        m_t, l1 = trans
        l2 = min(r for _, r, _, _ in phases)
        need = sum((x * x for x in couplings), Fraction(0)) / tau**2  # k^2, recomputed
        # the minimum itself is proven only without coupling (independent parts)
        if not (0 < lam < min(l1, l2) or (need == 0 == k_stored and lam == min(l1, l2) > 0)):
            raise _Invalid(f"node rate {float(lam)} not in (0, min of its parts' rates)")
        # the stored bound must agree with ours (to round-off of a re-learned primitive);
        # the condition itself is checked with the larger of the two, so it stays sound
        if k_stored < 0 or k_stored * k_stored < need * (1 - Fraction(1, 10**6)):
            raise _Invalid("stored coupling bound is below the recomputed one")
        k2 = max(k_stored * k_stored, need)
        _, hi1 = eigen_bounds(m_t)
        driver = _block_diagonal([m for m, _, _, _ in phases])
        lo2, _ = eigen_bounds(driver)
        if not lo2 > 0:
            raise _Invalid("a part's metric is not positive definite")
        if not (c > 0 and 4 * c * (l1 - lam) * (l2 - lam) * lo2 >= hi1 * k2):
            raise _Invalid("hierarchical condition 4 c (l1 - l)(l2 - l) >= k^2 fails")
        want = _block_diagonal([m_t, [[c * x for x in row] for row in driver]])
        if _fmat(stored.get("metric")) != want:
            raise _Invalid("stored block metric is not diag(M_T, c M_parts)")
        prop = "transverse_contraction" if any(t for _, _, t, _ in phases) else "contraction"
        if stored.get("property") != prop:
            raise _Invalid(f"stored property {stored.get('property')!r}, expected {prop!r}")
        region = {"transformation": "all (y, z): linear", "phases": [r for *_, r in phases]}
        if stored.get("region") != region:
            raise _Invalid("node region edited")
        _cond_at_least(stored, [(m_t, Fraction(1))] + [(m, c) for m, _, _, _ in phases],
                       "node")
        return want


def _block_diagonal(blocks):
    n = sum(len(b) for b in blocks)
    out = [[Fraction(0)] * n for _ in range(n)]
    k = 0
    for b in blocks:
        for i, row in enumerate(b):
            for j, x in enumerate(row):
                out[k + i][k + j] = Fraction(x)
        k += len(b)
    return out


def _cond_at_least(stored, blocks, what) -> None:
    """The stored cond(M) must be at least the rigorous bound recomputed here from
    the blocks (metric, scale) of a block-diagonal metric."""
    los, his = [], []
    for b, scale in blocks:
        lo, hi = eigen_bounds(b)
        if lo <= 0:
            raise _Invalid(f"{what}: metric not positive definite")
        los.append(scale * lo)
        his.append(scale * hi)
    bound = to_float(max(his) / min(los))
    cond = stored.get("cond")
    if isinstance(cond, bool) or not isinstance(cond, int | float) or cond < bound:
        raise _Invalid(f"{what}: stored cond(M) {cond} is below the recomputed bound {bound:.6g}")


def _sos_cond(doc, sos: dict, region, bound) -> None:
    """The cond(M) an SOS certificate proves, recomputed: eps I <= M_u <= kappa I holds
    for the metric in the unit box's coordinates u = S^-1 (x - c) (derived here from
    the region, never read from the file), so cond(M) <= kappa/eps (max s / min s)^2.
    The stored cond must be at least that, and the spec's cond_bound must hold."""
    from contraction._sos_coords import box_coordinates

    kappa, eps = sos.get("kappa"), sos.get("eps_metric")
    if kappa is None:
        if bound is not None:
            raise _Invalid("the SOS certificate bounds no cond(M), but the spec asks for "
                           f"cond_bound {bound:g}")
        if doc.get("cond") is not None:
            raise _Invalid("a stored cond(M) that the SOS certificate does not prove")
        return
    ce = _frac(kappa) / _frac(eps)
    coords = box_coordinates(region)
    if coords is not None:
        ce *= (max(coords[1]) / min(coords[1])) ** 2
    cond = doc.get("cond")
    if isinstance(cond, bool) or not isinstance(cond, int | float) or cond < to_float(ce):
        raise _Invalid(f"stored cond(M) {cond} is below what the SOS certificate proves "
                       f"({to_float(ce):.6g})")
    if bound is not None and not ce <= Fraction(bound):
        raise _Invalid(f"the SOS metric's cond(M) <= {to_float(ce):.6g} is not within the "
                       f"spec's cond_bound {bound:g}")


def _cond_within(m, bound, what) -> None:
    """A searched metric must meet the spec's cond_bound, rigorously (as the search does)."""
    if bound is None:
        return
    from contraction.exact import condition_bound

    c = condition_bound(m)
    if c is None or not c <= bound:
        raise _Invalid(f"{what}: cond(M) <= {c} is not within the spec's cond_bound {bound:g}")


def _note_system_hash(doc, system, v: Verdict) -> None:
    """The certificate is about its binding (spec, primitives, options), and everything
    is re-proven on the system rebuilt from it; the stored hash of CasADi's
    serialisation is only compared, because another CasADi release serialises the same
    system differently (and must not make a true certificate stale)."""
    if doc.get("system_hash") != system.hash():
        v.checks.append("the stored system_hash is not this CasADi's serialisation of the "
                        "rebuilt system (another release, or an edit): every number was "
                        "re-proven on the rebuilt system")


def _sha256(path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --- general systems ----------------------------------------------------------------------
def _claim_matches(doc, claim: Fraction | None, rate: Fraction) -> None:
    """The claim is the spec's (re-read), never the file's: it must be reached by the
    stored rate, which is then re-proven; the file's claim fields must agree."""
    if claim is None:
        if doc.get("claim_rate") is not None or doc.get("claim_holds") is not None:
            raise _Invalid("the certificate states a claim the spec does not make")
        return
    if rate < claim:
        a, b = rate_text(claim), rate_text(rate)
        if a == b:
            a, b = f"{claim.numerator}/{claim.denominator}", f"{rate.numerator}/{rate.denominator}"
        raise _Invalid(f"the spec claims rate {a}, but the certificate's "
                       f"rate {b} is below it: the claim is "
                       "not proven, whatever the file's status says")
    stored = doc.get("claim_rate")
    if stored is None or _frac(stored) != claim or doc.get("claim_holds") is not True:
        raise _Invalid("the certificate's claim fields differ from the spec's claim "
                       f"{claim}")


def _check_general(doc, spec_path: Path, v: Verdict) -> None:
    from certificates.general import load_general_spec

    problem = load_general_spec(spec_path)
    if general_binding(problem) != doc["binding"]:
        v.status = STALE
        v.reasons.append("the spec changed since certification")
        return
    from contraction.fixed_metric import certify_fixed_metric, exact_constant_rate

    rate = _frac(doc.get("rate"))
    _claim_matches(doc, problem.rate, rate)
    metric = doc.get("metric")
    sysm, region = problem.system, problem.region
    if doc.get("region") != region.to_dict():
        raise _Invalid("stored region differs from the spec's region")
    _note_system_hash(doc, sysm, v)
    if rate <= 0:
        raise _Invalid("stored rate is not positive")
    from contraction.wellposed import field_problem

    why = field_problem(sysm, region, problem.t_range)
    if why is not None:
        raise _Invalid(why)
    prop = doc.get("property")
    if prop != problem.property:
        raise _Invalid("stored property differs from the spec's")
    sos = (doc.get("extra") or {}).get("sos")
    from contraction.wellposed import property_problem

    why = property_problem(sysm, prop)
    if why is not None:
        raise _Invalid(why)
    if problem.metric is not None:
        M = problem.metric_written  # a claim about the spec's own metric: re-prove that one
        if metric != sysm.expression_strings(M):
            raise _Invalid("stored metric differs from the spec's metric")
        from contraction.wellposed import metric_problem

        why = metric_problem(sysm, region, M, prop, problem.t_range)
        if why is not None:
            raise _Invalid(why)
    elif doc.get("method") == "sos" and isinstance(sos, dict):
        # polynomial identities re-proven exactly (rational Gram matrices, LDL^T): exact
        # where intervals could only approach a tight rate. The metric is exact rational
        # text, read by the SOS checker's own exact parser (no spec-literal limits).
        from contraction._sos_check import check_sos_certificate

        ok, checks, reason = check_sos_certificate(sysm, region, metric, rate, sos,
                                                   property=prop)
        if not ok:
            raise _Invalid(f"SOS certificate does not re-check exactly: {reason}")
        _sos_cond(doc, sos, region, problem.cond_bound)
        v.checks += list(checks)
        return
    elif isinstance(metric, list) and metric and isinstance(metric[0], list) and \
            isinstance(metric[0][0], dict):
        M = _fmat(metric)
        if not is_positive_definite(M):
            raise _Invalid("stored metric is not positive definite")
        _cond_at_least(doc, [(M, Fraction(1))], "metric")
        _cond_within(M, problem.cond_bound, "the metric")
    else:
        # cdmp verify writes a state-dependent metric only with its SOS proof, or as the
        # spec's own metric; anything else is not something this checker re-proves
        raise _Invalid("certificate has no metric this checker re-proves (a constant "
                       "rational matrix, the spec's metric, or an SOS certificate)")
    exact = exact_constant_rate(sysm, M, rate) if prop == "contraction" else None
    if exact is True:
        v.checks.append(f"rate {float(rate):.6g} re-proven exactly (constant J and M)")
        return
    import casadi as ca

    if isinstance(M, ca.SX):
        M = (M + M.T) / 2  # the symmetric part, as the verifier proves it
    # Bisection is a search for a cell partition: aim at the stored rate first; then the
    # verifier's own run (no target: the same deterministic computation for a given
    # metric); then a larger budget. Each attempt is a rigorous proof on its own.
    budget = problem.budget or 4096
    best = None
    for kw in ({"budget": budget, "target": float(rate)}, {"budget": budget},
               {"budget": 4 * budget, "target": float(rate)}):
        res, _ = certify_fixed_metric(sysm, region, M, prop, t_range=problem.t_range, **kw)
        if res.bound is not None and (best is None or res.bound > best):
            best = res.bound
        if best is not None and best >= rate:
            break
    if best is None or best < rate:
        raise _Invalid(f"stored rate {float(rate):.6g} does not re-prove on the region "
                       f"(bound {None if best is None else float(best)})")
    v.checks.append(f"rate {float(rate):.6g} re-proven by intervals on {res.n_cells} cells")
