"""General-system specs: valid ones load; every bad one is one InputError naming its field."""

import copy
import math
from fractions import Fraction
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml

from certificates.errors import InputError
from certificates.general import GeneralProblem, load_general_spec

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "systems"

HOPF = {
    "system": {
        "states": ["r", "theta"],
        "parameters": {"gamma": 1.5, "tau": 2.0},
        "dynamics": {"r": "r*(gamma**2 - r**2)", "theta": "1/tau"},
    },
    "region": {"box": {"r": [0.5, 2.0], "theta": [0, 6.283185307179586]},
               "periodic": ["theta"]},
    "property": "transverse_contraction",
    "metric": [["1/r**2", 0], [0, 1]],
    "rate": 0.4,
    "options": {"method": "given", "cond_bound": 100.0, "budget": 50, "degree": 2},
}


def write(tmp_path, spec, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(spec if isinstance(spec, str) else yaml.safe_dump(spec), encoding="utf-8")
    return path


def bad(tmp_path, spec, field, contains=""):
    """Loading `spec` raises one InputError naming the file and `field`."""
    path = write(tmp_path, spec)
    with pytest.raises(InputError) as info:
        load_general_spec(path)
    err = info.value
    assert err.source == str(path)
    assert err.field == field, str(err)
    assert contains in err.expected, str(err)
    assert "\n" not in str(err)


def mutate(path_keys, value, base=HOPF):
    spec = copy.deepcopy(base)
    node = spec
    for k in path_keys[:-1]:
        node = node[k]
    if value is DELETE:
        del node[path_keys[-1]]
    else:
        node[path_keys[-1]] = value
    return spec


DELETE = object()


def f_at(problem: GeneralProblem, x, t=0.0):
    return np.asarray(problem.system.function()(t, np.asarray(x, float))).ravel()


# ---------------------------------------------------------------- valid specs

def test_hopf_spec_loads_with_states_in_order_and_parameters_substituted(tmp_path):
    p = load_general_spec(write(tmp_path, HOPF))
    assert p.names == ("r", "theta") and p.system.names == ("r", "theta")
    assert [str(v) for v in ca.symvar(p.system.x)] == ["r", "theta"]
    # parameters are numbers now: f depends only on the states
    assert {str(v) for v in ca.symvar(p.system.f)} == {"r"}
    assert f_at(p, [1.0, 0.3]) == pytest.approx([1.0 * (1.5**2 - 1.0), 0.5])
    assert p.parameters == {"gamma": 1.5, "tau": 2.0}
    assert p.system.info["parameters"] == {"gamma": 1.5, "tau": 2.0}
    assert p.system.info["source"] == p.source == str(tmp_path / "spec.yaml")
    # one turn: the float 2 pi is below 2 pi, so the periodic bound is rounded up past it
    assert p.region.lower == (0.5, 0.0) and p.region.upper == (2.0, 6.283185307179587)
    assert p.region.periodic == (1,)
    assert p.property == "transverse_contraction"
    assert p.rate == Fraction(2, 5)  # exactly the decimal written, not the float 0.4
    assert (p.method, p.cond_bound, p.budget, p.degree) == ("given", 100.0, 50, 2)
    assert p.t_range is None and p.system.is_autonomous


def test_metric_is_symmetric_sx_in_the_states(tmp_path):
    p = load_general_spec(write(tmp_path, HOPF))
    assert p.metric.shape == (2, 2)
    m = ca.Function("m", [p.system.x], [p.metric])
    val = np.array(m([0.5, 1.0]))
    assert val == pytest.approx(np.array([[4.0, 0.0], [0.0, 1.0]]))
    assert p.metric_text == [["1/r**2", "0"], ["0", "1"]]


def test_symbolically_symmetric_metric_written_differently_is_accepted(tmp_path):
    spec = mutate(["metric"], [["2", "r*theta + gamma"], ["theta*r + 1.5", "1 + r**2"]])
    p = load_general_spec(write(tmp_path, spec))
    m = np.array(ca.Function("m", [p.system.x], [p.metric])([0.7, 0.2]))
    assert m == pytest.approx(m.T)
    spec = mutate(["metric"], [["1", "sin(r)**2"], ["1 - cos(r)**2", "1"]])
    assert load_general_spec(write(tmp_path, spec)).metric.shape == (2, 2)


def test_state_order_follows_the_states_list_not_the_dynamics_mapping(tmp_path):
    spec = {"system": {"states": ["b", "a"], "dynamics": {"a": "1", "b": "-b"}},
            "region": {"box": {"a": [0, 1], "b": [-1, 2]}}}
    p = load_general_spec(write(tmp_path, spec))
    assert p.names == ("b", "a")
    assert p.region.lower == (-1.0, 0.0)
    assert f_at(p, [3.0, 0.0]) == pytest.approx([-3.0, 1.0])
    assert p.property == "contraction" and p.metric is None and p.rate is None
    assert p.method == "auto"


def test_time_varying_dynamics_and_time_range(tmp_path):
    spec = {"system": {"states": ["x"], "dynamics": {"x": "-x + sin(t)"}},
            "region": {"box": {"x": [-1, 1]}, "time": [0, 5]}}
    p = load_general_spec(write(tmp_path, spec))
    assert not p.system.is_autonomous and p.t_range == (0.0, 5.0)
    assert f_at(p, [0.5], t=1.0) == pytest.approx([-0.5 + math.sin(1.0)])
    spec["region"].pop("time")
    assert load_general_spec(write(tmp_path, spec)).t_range is None


def test_json_specs_load_too(tmp_path):
    import json
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(HOPF))
    assert load_general_spec(path).names == ("r", "theta")


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.yaml")), ids=lambda p: p.name)
def test_every_example_loads(path):
    p = load_general_spec(path)
    assert p.system.n == len(p.names) == p.region.n
    assert np.all(np.isfinite(f_at(p, p.region.center)))


def test_hopf_example_matches_the_design(tmp_path):
    p = load_general_spec(EXAMPLES / "hopf_polar.yaml")
    assert p.names == ("r", "theta") and p.region.periodic == (1,)
    assert p.property == "transverse_contraction"
    assert f_at(p, [2.0, 0.0]) == pytest.approx([2.0 * (1 - 4), 1.0])


# ---------------------------------------------------------------- bad files

def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        load_general_spec(tmp_path / "nope.yaml")


def test_malformed_yaml(tmp_path):
    bad(tmp_path, "system: [unclosed\n", "", "malformed")
    bad(tmp_path, "system: {a: 1\n", "", "malformed")
    bad(tmp_path, "? [a, b]\n: 1\n", "", "malformed")
    bad(tmp_path, "- just\n- a list\n", "", "mapping")
    bad(tmp_path, "", "", "mapping")
    bad(tmp_path, "a: !!python/object/apply:os.system ['true']\n", "", "malformed")


def test_duplicate_key(tmp_path):
    text = yaml.safe_dump(HOPF) + "rate: 0.3\n"
    bad(tmp_path, text, "", "duplicate key 'rate'")
    text = ("system:\n  states: [x]\n  dynamics: {x: -x, x: x}\n"
            "region: {box: {x: [0, 1]}}\n")
    bad(tmp_path, text, "", "duplicate key 'x'")


@pytest.mark.parametrize("keys, value, field, contains", [
    # unknown keys, top level and nested
    (["bogus"], 1, "bogus", "unknown key"),
    (["system", "bogus"], 1, "system.bogus", "unknown key"),
    (["region", "bogus"], 1, "region.bogus", "unknown key"),
    (["options", "bogus"], 1, "options.bogus", "unknown key"),
    (["system", "dynamics", "z"], "1", "system.dynamics.z", "not a declared state"),
    (["region", "box", "z"], [0, 1], "region.box.z", "not a declared state"),
    # missing keys
    (["system"], DELETE, "system", "missing"),
    (["region"], DELETE, "region", "missing"),
    (["system", "states"], DELETE, "system.states", "missing"),
    (["system", "dynamics"], DELETE, "system.dynamics", "missing"),
    (["system", "dynamics", "theta"], DELETE, "system.dynamics.theta", "missing"),
    (["region", "box"], DELETE, "region.box", "missing"),
    (["region", "box", "r"], DELETE, "region.box.r", "missing"),
    # wrong types
    (["system"], [1, 2], "system", "mapping"),
    (["system", "states"], "r theta", "system.states", "list"),
    (["system", "states"], [], "system.states", "non-empty"),
    (["system", "states"], ["r", 3], "system.states[1]", "identifier"),
    (["system", "states"], ["r", "r"], "system.states[1]", "duplicate"),
    (["system", "states"], ["r", "sin"], "system.states[1]", "reserved"),
    (["system", "states"], ["r", "t"], "system.states[1]", "time"),
    (["system", "states"], ["r", "__x"], "system.states[1]", "dunder"),
    (["system", "parameters"], [1], "system.parameters", "mapping"),
    (["system", "parameters", "gamma"], "1.0", "system.parameters.gamma", "number"),
    (["system", "parameters", "gamma"], True, "system.parameters.gamma", "number"),
    (["system", "parameters", "r"], 1.0, "system.parameters.r", "already a state"),
    (["system", "parameters", "pi"], 3.0, "system.parameters.pi", "reserved"),
    (["system", "dynamics"], ["r"], "system.dynamics", "mapping"),
    (["system", "dynamics", "r"], None, "system.dynamics.r", "expression"),
    (["system", "dynamics", "r"], ["r"], "system.dynamics.r", "expression"),
    (["region"], "everywhere", "region", "mapping"),
    (["region", "box"], [[0, 1], [0, 1]], "region.box", "mapping"),
    (["region", "box", "r"], [0.5], "region.box.r", "2 numbers"),
    (["region", "box", "r"], ["0", "1"], "region.box.r[0]", "number"),
    (["region", "box", "r"], 0.5, "region.box.r", "list"),
    (["region", "periodic"], "theta", "region.periodic", "list"),
    (["region", "periodic"], ["phi"], "region.periodic[0]", "declared state"),
    (["region", "periodic"], ["theta", "theta"], "region.periodic[1]", "twice"),
    (["region", "time"], [0, 1], "region.time", "do not depend on 't'"),
    (["property"], "stability", "property", "contraction"),
    (["property"], 1, "property", "string"),
    (["metric"], "identity", "metric", "2x2"),
    (["metric"], [[1, 0], [0, 1], [0, 0]], "metric", "2x2"),
    (["metric"], [[1, 0, 0], [0, 1, 0]], "metric[0]", "row of 2"),
    (["metric"], [[1, 0], 5], "metric[1]", "row of 2"),
    (["metric"], [[1, "0.1"], [0, 1]], "metric[0][1]", "symmetric"),
    (["metric"], [[1, "r"], ["theta", 1]], "metric[0][1]", "symmetric"),
    (["metric"], [[1, "t"], ["t", 1]], "metric[0][1]", "unknown name 't'"),
    (["metric"], [[1, True], [True, 1]], "metric[0][1]", "boolean"),
    (["rate"], -0.4, "rate", "> 0"),
    (["rate"], 0, "rate", "> 0"),
    (["rate"], "fast", "rate", "number"),
    (["options"], [1], "options", "mapping"),
    (["options", "method"], "magic", "options.method", "one of"),
    (["options", "cond_bound"], 0, "options.cond_bound", "> 0"),
    (["options", "budget"], 0, "options.budget", ">= 1"),
    (["options", "budget"], 2.5, "options.budget", "integer"),
    (["options", "degree"], -1, "options.degree", ">= 0"),
    (["options", "degree"], 1000, "options.degree", "<= 20"),
    (["description"], 5, "description", "string"),
])
def test_bad_field(tmp_path, keys, value, field, contains):
    bad(tmp_path, mutate(keys, value), field, contains)


def test_method_and_metric_must_agree(tmp_path):
    spec = mutate(["options", "method"], "sos")
    bad(tmp_path, spec, "options.method", "given metric")
    spec = mutate(["metric"], DELETE)
    bad(tmp_path, spec, "options.method", "needs a metric")


@pytest.mark.parametrize("where", [
    ["system", "parameters", "gamma"], ["region", "box", "r", 0], ["region", "box", "r", 1],
    ["rate"], ["options", "cond_bound"], ["system", "dynamics", "r"], ["metric", 0, 0],
    ["region", "time", 1],
])
@pytest.mark.parametrize("token", [".nan", ".inf", "-.inf", "1.0e+999", "1.0e+13"])
def test_non_finite_and_huge_numbers_anywhere(tmp_path, where, token):
    spec = copy.deepcopy(HOPF)
    if where[0] == "region" and where[1] == "time":
        spec["system"]["dynamics"]["r"] = "r*(gamma**2 - r**2) + 0.1*sin(t)"
        spec["region"]["time"] = [0, 1]
    node = spec
    for k in where[:-1]:
        node = node[k]
    node[where[-1]] = "__TOKEN__"
    text = yaml.safe_dump(spec)
    assert "__TOKEN__" in text
    path = write(tmp_path, text.replace("'__TOKEN__'", token).replace("__TOKEN__", token))
    with pytest.raises(InputError) as info:
        load_general_spec(path)
    field = where[0] + "".join(f"[{k}]" if isinstance(k, int) else f".{k}" for k in where[1:])
    assert info.value.field == field, str(info.value)
    # (check .expected, not str(err): the tmp path contains the test's own name)
    assert any(w in info.value.expected for w in ("finite", "larger", "<=")), str(info.value)


@pytest.mark.parametrize("expr, contains", [
    ("q*r", "unknown name 'q'"),
    ("r.__class__", "attribute"),
    ("__import__('os')", "unknown function"),
    ("r ^ 2", "**"),
    ("r if r else 1", "if-expression"),
    ("r ** 1000", "exponent"),
    ("1e13*r", "larger"),
    ("", "empty"),
])
def test_bad_expressions_in_dynamics_and_metric(tmp_path, expr, contains):
    bad(tmp_path, mutate(["system", "dynamics", "r"], expr), "system.dynamics.r", contains)
    bad(tmp_path, mutate(["metric"], [[expr, 0], [0, 1]]), "metric[0][0]", contains)


def test_empty_region_and_inverted_bounds(tmp_path):
    spec = mutate(["region", "box"], {})
    bad(tmp_path, spec, "region.box.r", "missing")
    spec = mutate(["region", "box", "r"], [2.0, 0.5])
    bad(tmp_path, spec, "region.box.r", "lo <= hi")
    spec = mutate(["region", "box", "theta"], [1.0, 1.0])
    bad(tmp_path, spec, "region.periodic[0]", "non-empty range")
    spec = mutate(["system", "states"], [])
    bad(tmp_path, spec, "system.states", "non-empty")


def test_too_many_states(tmp_path):
    names = [f"x{i}" for i in range(101)]
    spec = {"system": {"states": names, "dynamics": {n: f"-{n}" for n in names}},
            "region": {"box": {n: [0, 1] for n in names}}}
    bad(tmp_path, spec, "system.states", "at most")


def test_pinned_state_is_allowed(tmp_path):
    spec = mutate(["region", "box", "r"], [1.0, 1.0])
    assert load_general_spec(write(tmp_path, spec)).region.lower[0] == 1.0


def test_yaml_numbers_read_as_strings_get_a_hint(tmp_path):
    text = yaml.safe_dump(HOPF).replace("rate: 0.4", "rate: 1e5")
    bad(tmp_path, text, "rate", "write 1.0e+5")
    text = yaml.safe_dump(mutate(["region", "box", "r"], [0.5, "2e0"]))
    bad(tmp_path, text, "region.box.r[1]", "write 1.0e+5")


def test_metric_symmetry_by_identical_text_and_size_limit(tmp_path):
    big = " + ".join(f"sin({k}*r)*theta" for k in range(1, 120))
    spec = mutate(["metric"], [[1, big], [big, 1]])  # same text: accepted without SymPy
    assert load_general_spec(write(tmp_path, spec)).metric.shape == (2, 2)
    reordered = " + ".join(f"theta*sin({k}*r)" for k in range(119, 0, -1))
    spec = mutate(["metric"], [[1, big], [reordered + " + 0*r", 1]])
    path = write(tmp_path, spec)
    try:  # SymPy may see this as equal outright; if not, it must refuse, not hang
        load_general_spec(path)
    except InputError as err:
        assert err.field == "metric[0][1]" and "too large" in err.expected


# ---------------------------------------------------------------- hostile files

def test_yaml_alias_bomb_gives_a_short_message(tmp_path):
    inner = "&l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"
    for k in range(1, 8):  # 9**8 leaves if expanded
        inner = f"&l{k} [{inner}" + f", *l{k - 1}" * 8 + "]"
    text = (f'system:\n  states: [{inner}]\n  dynamics: {{x: "-x"}}\n'
            'region: {box: {x: [0, 1]}}\n')
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        load_general_spec(path)
    assert info.value.field == "system.states[0]" and len(str(info.value)) < 300


@pytest.mark.parametrize("text, field, contains", [
    ("rate: " + "1" * 5000 + "\n", "", "malformed YAML"),  # int() digit limit
    ("rate: 2001-13-45\n", "", "malformed YAML"),  # impossible date
    ('"a\\nb": 1\n', "'a\\nb'", "unknown key"),  # a newline in a key stays escaped
    ("x" * 60 + ": 1\n", "'" + "x" * 35 + "...'", "unknown key"),
])
def test_hostile_yaml_values(tmp_path, text, field, contains):
    bad(tmp_path, text, field, contains)


def test_huge_file_is_refused_before_parsing(tmp_path):
    path = tmp_path / "spec.yaml"
    path.write_text("#" * 10_000_001)
    with pytest.raises(InputError, match="larger than"):
        load_general_spec(path)


def test_metric_symmetry_uses_the_sign_of_states_over_the_box(tmp_path):
    # r in [0.5, 2] and theta in [0, 2 pi]: abs/sqrt of squares simplify
    spec = mutate(["metric"], [[1, "sqrt(r**2) + abs(theta)"], ["r + theta", 1]])
    assert load_general_spec(write(tmp_path, spec)).metric.shape == (2, 2)
    spec = mutate(["region", "box", "r"], [-1.0, 2.0], base=spec)  # r may be negative now
    bad(tmp_path, spec, "metric[0][1]", "symmetric")
