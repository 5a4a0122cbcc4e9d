"""DMP compositions certified by the theorems; the explicit metric is sanity-checked on
the real composed system at sampled states and times (evidence, independent of the proof)."""

from __future__ import annotations

import json
from fractions import Fraction as Fr

import numpy as np
import pytest

import dmp
from certificates.cli import main
from dmp.certify import certify
from dmp.structure import radius_coordinate


def sampled_worst(node, cert, n=400, seed=0):
    """max over samples of lambda_max(sym(T J T^-1)) + rate (should be <= 0).

    J is the Jacobian of the system in the certificate's coordinates: with oscillators,
    the polar form (`build(node, form="interval")`: each oscillator's radius a state, as
    v = 1/r^2, its angle the clock phi0 + t/(tau k)); without, the rolled-out graph (its max-shifted
    features do not underflow). T = diag(chol(M_T)^T, sqrt(c) I) is the metric's square root,
    formed per block to keep the check well conditioned (cond(M) is huge).
    """
    polar = any(lf.primitive.kind == "rhythmic" for lf in node.leaves())
    d = dmp.build(node, form="interval" if polar else "rollout")
    sysm = d.system
    nyz = 2 * d.n_dims
    M = np.array([[float(v) for v in row] for row in cert.metric])
    assert M.shape == (sysm.n, sysm.n)
    c = float(Fr(cert.extra["block_weight"]))
    L = np.linalg.cholesky(M[:nyz, :nyz]).T
    m2 = M[nyz:, nyz:] / c
    L2 = np.linalg.cholesky(m2).T * np.sqrt(c)
    T = np.block([[L, np.zeros((nyz, len(m2)))], [np.zeros((len(m2), nyz)), L2]])
    Tinv = np.linalg.inv(T)
    jf = sysm.jacobian_function()
    rng = np.random.default_rng(seed)
    worst, finite = -np.inf, 0
    for _ in range(n):
        x = np.zeros(sysm.n)
        x[:nyz] = rng.normal(size=nyz) * 10
        for _, leaf, sl, _ in d.leaves:
            x[sl] = rng.uniform(0, 1) if leaf.primitive.kind == "discrete" else \
                1 / rng.uniform(0.8, 1.5) ** 2  # v = 1/r^2
        t = rng.uniform(0, 20)
        J = np.asarray(jf(t, x))
        if not np.all(np.isfinite(J)):  # the unshifted features underflow far below s = c_i
            continue
        finite += 1
        S = T @ J @ Tinv
        worst = max(worst, np.linalg.eigvalsh((S + S.T) / 2).max() + float(cert.rate))
    assert finite > n // 2
    return worst


def test_single_letter(prims):
    node = prims["A"].modulate(scale=2.0, rotation=dmp.rotation_2d(40))
    cert = certify(node)
    assert cert.certified and cert.property == "contraction"
    assert cert.rate == Fr(9, 10) * min(cert.children[0].rate, Fr(1) / Fr(prims["A"].tau))
    assert sampled_worst(node, cert) <= 1e-9


def test_parallel_and_sequence_of_letters(prims):
    par = dmp.parallel([prims["A"].modulate(time_scale=2.0), prims["B"].modulate()], [0.3, 0.7])
    seq = dmp.sequence([prims["R"].modulate(), par, prims["L"].modulate(offset=[20, 0])],
                       [0.0, 1.0, 2.5], [(0, 0, 1, 1.2), (1, 1.2, 2.4, 2.6),
                                         (2.4, 2.6, np.inf, np.inf)])
    for node in (par, seq):
        cert = certify(node)
        assert cert.certified, cert.reason
        assert sampled_worst(node, cert) <= 1e-9
    assert cert.method == "theorem:time_varying_parallel_combination"
    assert [c.method for c in cert.children] == ["primitive:hierarchical_combination",
                                                 "theorem:parallel_combination",
                                                 "primitive:hierarchical_combination"]


def test_rhythmic_parts_are_transverse(prims):
    node = dmp.parallel([prims["A"].modulate(), prims["heart"].modulate(scale=0.3)], [0.5, 0.5])
    cert = certify(node)
    assert cert.certified and cert.property == "transverse_contraction"
    heart = cert.children[1].children[1]
    # the radius of the oscillator, as v = 1/r^2, contracts at 2 gamma^2, exactly
    assert heart.method == "exact:inverse-square-radius"
    assert heart.rate == 2 and heart.metric == [[1]]
    assert heart.region == {"annulus": [0.8, 1.5], "states": ["1:heart.v"],
                            "coordinate": "v = 1/r^2", "box": [radius_coordinate(0.8, 1.5)],
                            "clock": "1:heart.theta"}
    lo, hi = (Fr(b) for b in radius_coordinate(0.8, 1.5))  # outward: contains [1/1.5^2, 1/0.8^2]
    assert lo <= 1 / Fr(1.5) ** 2 and hi >= 1 / Fr(0.8) ** 2
    # the heart's coupling is zero: only the letter's enters k
    assert cert.extra["couplings"][1] == 0 < cert.extra["couplings"][0]
    assert sampled_worst(node, cert) <= 1e-9


def test_rhythmic_only_composition_keeps_its_parts_rate(prims):
    """No discrete phase couples in: the rate is min(transformation, radius) itself, the
    metric diag(M_T, I), and cond(M) that of the transformation system."""
    for node in (prims["circle"].modulate(time_scale=6.0),
                 dmp.parallel([prims["circle"].modulate(), prims["heart"].modulate(scale=0.3)],
                              [0.5, 0.5])):
        cert = certify(node)
        assert cert.certified and cert.property == "transverse_contraction", cert.reason
        trans = cert.children[0] if len(cert.children) == 2 and \
            cert.children[0].extra.get("label") == "transformation system" else None
        radius = 2 * Fr(prims["circle"].gamma) ** 2
        lt = Fr(cert.extra["rates"]["driven"])
        assert cert.rate == min(lt, radius)
        assert Fr(cert.extra["block_weight"]) == 1
        if trans is not None:
            assert cert.cond == pytest.approx(max(trans.cond, 1.0), rel=1e-9)
        assert sampled_worst(node, cert) <= 1e-9


def test_the_radius_rate_is_the_same_on_every_annulus_around_the_cycle(prims):
    """In v = 1/r^2 the radius is linear: 2 gamma^2 on a wide annulus as on a narrow one
    (the old metric 1 on r proved nothing for r_in <= gamma/sqrt(3)); an annulus that
    does not surround the cycle is refused with the reason."""
    from dmp.certify import rhythmic_phase_certificate
    from dmp.options import Options

    for annulus in ((0.3, 1.5), (0.05, 3.0), (0.95, 1.05)):
        cert = certify(prims["circle"].modulate(), Options(annulus=annulus))
        radius = cert.children[1]
        assert cert.certified and radius.region["annulus"] == list(annulus)
        assert radius.rate == 2
    bad = rhythmic_phase_certificate(1.0, "0:circle", (1.1, 1.5))
    assert not bad.certified and "does not contain the limit cycle" in bad.reason
    assert rhythmic_phase_certificate(2.0, "0:c").rate == 2 * 4  # 2 gamma^2


def test_forcing_that_reads_the_radius_is_not_certified(prims, monkeypatch):
    """If the rolled-out forcing read an oscillator's radius, the zero coupling would be
    false: the structure check must refuse it (and so must the checker, which runs it)."""
    import casadi as ca

    import dmp.compose as comp

    real = comp._Context.new_phase

    def reads_radius(self, leaf, start):
        at = real(self, leaf, start)
        if self.form == "rollout" and leaf.primitive.kind == "rhythmic":
            x = self.phases[-1]
            return at * ca.sqrt(x[0] ** 2 + x[1] ** 2)  # F scaled by r
        return at

    monkeypatch.setattr(comp._Context, "new_phase", reads_radius)
    cert = certify(prims["circle"].modulate())
    assert not cert.certified and "other than through its unit vector" in cert.reason


def test_a_unit_vector_that_is_not_one_is_not_certified(prims, monkeypatch):
    import casadi as ca

    import dmp.compose as comp

    monkeypatch.setattr(comp, "unit_vector", lambda x1, x2: ca.vertcat(x1, x2))
    cert = certify(prims["heart"].modulate())
    assert not cert.certified and "something else than (x1, x2)/r" in cert.reason


def test_precondition_failure_names_primitives_and_values(demos, prims):
    t, y = demos["A"]
    other = dmp.learn(t, y, alpha_z=50.0, beta_z=12.5, name="softA")
    cert = certify(dmp.parallel([prims["A"].modulate(), other.modulate()], [0.5, 0.5]))
    assert not cert.certified
    assert "alpha_z" in cert.reason and "'A'" in cert.reason and "'softA'" in cert.reason
    slow = dmp.learn(2 * t, y, name="slowA")  # another demo duration combines (re-timed)
    assert certify(dmp.parallel([prims["A"].modulate(), slow.modulate()], [0.5, 0.5])).certified


@pytest.mark.parametrize("spec", ["reach_A.yaml", "sequence_RAL.yaml"])
def test_cli_verify_dmp_spec(capsys, spec):
    from conftest import ROOT

    code = main(["verify", str(ROOT / "examples" / spec), "--json"])
    out = capsys.readouterr().out
    import json

    s = json.loads(out)
    assert code == 0 and s["status"] == "certified" and s["rate"] > 0
    assert s["tree"]["method"].startswith(("theorem:", "primitive:"))


def test_cli_verify_dmp_precondition_exit_1(tmp_path, capsys, demos):
    from conftest import DEMOS

    spec = tmp_path / "s.yaml"
    spec.write_text(f"primitives:\n  A: {{kind: discrete, demo: {DEMOS}/A.csv}}\n"
                    f"  S: {{kind: discrete, demo: {DEMOS}/B.csv}}\n"
                    "dmp: {alpha_z: 100}\n"
                    "plan:\n  parallel:\n    - {primitive: A}\n    - {primitive: S}\n")
    # one dmp block for the spec: gains that differ come from a primitive file
    other = dmp.learn(*demos["B"], alpha_z=50.0, beta_z=12.5, name="S")
    (tmp_path / "S.json").write_text(json.dumps(other.to_dict()))
    spec.write_text(spec.read_text().replace(f"demo: {DEMOS}/B.csv", "learned: S.json"))
    code = main(["verify", str(spec)])
    out = capsys.readouterr().out
    assert code == 1 and "precondition failed" in out and "alpha_z" in out


def test_certify_reports_progress_per_primitive(prims):
    calls = []
    node = dmp.parallel([prims["A"].modulate(), prims["B"].modulate()], [0.5, 0.5])
    certify(node, progress=lambda done, total, label: calls.append((done, total, label)))
    assert calls == [(1, 2, "0:A"), (2, 2, "1:B")]


def test_transformation_rate_grows_with_the_cond_bound():
    """Critically damped: the rate approaches alpha_z/(2 tau) = 50 only as cond(M) grows."""
    from dmp.certify import transformation_certificate

    rates = []
    for kappa in (1e3, 5e3, 1e4, 1e5):
        cert = transformation_certificate(100.0, 25.0, 1.0, 2, kappa)
        assert cert.certified, (kappa, cert.reason)
        assert cert.cond <= kappa * (1 + 1e-9)
        rates.append(float(cert.rate))
    assert rates == sorted(rates) and rates[-1] < 50.0
    assert not transformation_certificate(100.0, 25.0, 1.0, 2, 10.0).certified


def test_transformation_certificate_times_both_paths():
    """The search (first tau) and the re-decided scaled metric (second tau) both record how
    long they took: the report's Timings table must not depend on which ran first."""
    from dmp.certify import transformation_certificate

    searched = transformation_certificate(100.0, 27.0, 1.0, 2, 1e4)
    scaled = transformation_certificate(100.0, 27.0, 3.0, 2, 1e4)
    assert scaled.method == "exact:scaled-metric", scaled.method
    for cert in (searched, scaled):
        assert cert.certified and cert.timings and all(v >= 0 for v in cert.timings.values())


PRECONDITIONS = {
    "negative weight": ("weight: 0.6", "weight: -0.6", "parallel[0].weight"),
    "not orthonormal": ("rotation_deg: 30", "rotation: [[1, 1], [0, 1]]", "orthonormal"),
    "reflection": ("rotation_deg: 30", "rotation: [[1, 0], [0, -1]]", "det"),
    "scale": ("scale: 0.2", "scale: 0", "scale"),
    "time scale": ("scale: 0.2", "time_scale: -2", "time_scale"),
}


@pytest.mark.parametrize("case", sorted(PRECONDITIONS))
def test_failed_precondition_is_bad_input_everywhere(tmp_path, capsys, case):
    from conftest import DEMOS

    old, new, fragment = PRECONDITIONS[case]
    good = ("primitives:\n  A: {kind: discrete, demo: DEMOS/A.csv}\n"
            "  heart: {kind: rhythmic, demo: DEMOS/heart.csv}\n"
            "plan:\n  parallel:\n    - {primitive: A, weight: 0.6, rotation_deg: 30}\n"
            "    - {primitive: heart, weight: 0.4, scale: 0.2}\n").replace("DEMOS", str(DEMOS))
    spec = tmp_path / "s.yaml"
    spec.write_text(good.replace(old, new))
    code = main(["verify", str(spec), "-o", str(tmp_path / "c.json")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and fragment in err and len(err.splitlines()) == 1
    assert not (tmp_path / "c.json").exists()
    # the same value, the same line, the same exit code for every command
    assert main(["rollout", str(spec), "-o", str(tmp_path / "t.csv")]) == 2
    assert capsys.readouterr().err.strip() == err


def test_windows_out_of_order_is_bad_input(tmp_path, capsys):
    from conftest import DEMOS

    spec = tmp_path / "s.yaml"
    spec.write_text(f"primitives:\n  A: {{kind: discrete, demo: {DEMOS}/A.csv}}\nplan:\n"
                    "  sequence:\n    - {primitive: A, window: [0, 2, 1, 3]}\n")
    assert main(["verify", str(spec)]) == 2
    assert "t1 <= t2 <= t3 <= t4" in capsys.readouterr().err
