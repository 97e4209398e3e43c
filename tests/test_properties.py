"""Property-based tests (hypothesis) of the scenario loader and the criteria functions: random documents, random
mutations of a valid scenario (against the JSON Schema as an oracle), alias bombs, --set values and sweep
matrices."""

import copy
import json
import os

import jsonschema
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator.benchmark.criteria import MAX_LAG, matlab_round, tracking_lag, unrounded
from conftest import REPO
from orchestrator.benchmark.schema import BENCHMARK
from orchestrator.runner import load_scenario
from orchestrator.scenario import ScenarioError, apply_set, load
from orchestrator.schema import json_schema
from orchestrator.sweep import load_sweep
from orchestrator.yamlio import MAX_VALUES, parse, read_yaml

FINITE = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
KEYS = st.sampled_from(["tau", "stop_time", "fmus", "excitations", "connections", "log", "evaluation", "output",
                        "values", "interlocks", "model", "type", "from", "to", "signals", "every", "x", "plant"])
LEAVES = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), FINITE, st.text(max_size=8),
                   st.sampled_from(["van_der_pol_plant", "chirp", "record", "plant.x", "$a.b", "hold"]))
DOCUMENTS = st.recursive(LEAVES, lambda children: st.one_of(st.lists(children, max_size=4),
                                                            st.dictionaries(KEYS, children, max_size=5)), max_leaves=25)


# derandomized: CI sees the same 150 documents every time; RTHS_FUZZ=10000 explores further, at random
@settings(max_examples=int(os.environ.get("RTHS_FUZZ", 150)), deadline=None, derandomize="RTHS_FUZZ" not in os.environ,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(KEYS, DOCUMENTS, max_size=6))
def test_any_document_is_a_scenario_or_a_list_of_problems(document):
    try:
        load(document)
    except ScenarioError as e:
        assert e.problems and all(isinstance(p, str) and p for p in e.problems)


def _paths(node, prefix=()):
    """Every path into a document: the places a mutation can hit."""
    yield prefix
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in items:
        yield from _paths(child, prefix + (key,))


VDP = read_yaml(REPO / "scenarios" / "van_der_pol.yaml")
VDP_PATHS = [p for p in _paths(VDP) if p]
WRONG = st.one_of(st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True),
                  st.text(max_size=6), st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=4),
                                                                                        st.integers(), max_size=2))
VALIDATOR = jsonschema.Draft202012Validator(json_schema())


@settings(max_examples=int(os.environ.get("RTHS_FUZZ", 120)), deadline=None, derandomize="RTHS_FUZZ" not in os.environ,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(VDP_PATHS), WRONG), min_size=1, max_size=3))
def test_a_mutated_scenario_is_refused_whenever_the_json_schema_refuses_it(mutations):
    """Any value anywhere in a valid scenario replaced by any other: the loader gives a scenario or one line
    per problem naming a key, and it refuses every document the (independent) jsonschema package refuses."""
    document = copy.deepcopy(VDP)
    for path, value in mutations:
        node = document
        try:
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed this path
    rejected = any(True for _ in VALIDATOR.iter_errors(json.loads(json.dumps(document, default=str))))
    try:
        load_scenario(document)
    except ScenarioError as e:
        assert e.problems and all(p.startswith("<scenario>: ") and len(p.splitlines()) == 1 for p in e.problems)
        return
    assert not rejected, "the loader accepted a document the JSON Schema refuses"


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(1, 12), st.integers(1, 9), st.sampled_from(["description", "parameter"]))
def test_alias_expansion_is_bounded(width, depth, where):
    """A document of aliases of aliases: refused in one line exactly when it expands past the limit."""
    lines = ["a0: &a0 [" + ", ".join(["lol"] * width) + "]"]
    lines += [f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * width) + "]" for k in range(1, depth)]
    target = f"*a{depth - 1}"
    lines.append(f"description: {target}" if where == "description" else
                 f"fmus: {{plant: {{model: x, parameters: {{mu: {target}}}}}}}")
    size = sum(width ** k for k in range(1, depth + 1))  # values the last anchor expands to, and its parents
    try:
        parse("\n".join(lines), "doc")
    except ScenarioError as e:
        assert len(e.problems) == 1 and "expands to more than" in e.problems[0]
        assert size > MAX_VALUES // 2
        return
    assert size <= 2 * MAX_VALUES


@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.text(alphabet="[]{}\"',: ab1.-", max_size=12))
def test_any_set_value_is_set_or_one_line(value):
    """Unbalanced brackets and quotes in --set: the value is set, or one line naming --set."""
    data: dict = {}
    try:
        apply_set(data, "description=" + value)
    except ScenarioError as e:
        assert len(e.problems) == 1 and e.problems[0].startswith("--set description") and "\n" not in e.problems[0]


COORDINATE_VALUES = st.one_of(st.integers(-2, 6), st.sampled_from(["nominal", "paper", "smc", "pi_p", "elcentro",
                                                                   "damaged_with_damper", "x"]),
                              st.lists(st.integers(0, 4), max_size=2), st.none(), st.floats(-1, 5))


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(["case", "plant", "controller", "configuration", "structure", "excitation",
                                        "inner_rate", "cas"]), st.lists(COORDINATE_VALUES, max_size=3), max_size=3))
def test_any_sweep_matrix_gives_runs_or_problems_before_any_run(tmp_path_factory, matrix):
    path = tmp_path_factory.mktemp("sweep") / "s.yaml"
    path.write_text(json.dumps({"matrix": matrix}))
    try:
        _, runs = load_sweep(path)
    except ScenarioError as e:
        assert e.problems and all(p.startswith(str(path)) for p in e.problems)
        return
    for run in runs:  # every run the loader accepted is a benchmark block the schema accepts
        problems: list[str] = []
        BENCHMARK.check(run["scenario"]["benchmark"], "benchmark", problems)
        assert problems == []


@settings(derandomize=True)
@given(st.lists(st.sampled_from(["a", "b", "c"]), min_size=1, max_size=4), st.one_of(st.integers(), FINITE,
                                                                                    st.booleans()))
def test_set_writes_the_value_at_its_path(path, value):
    data: dict = {}
    apply_set(data, ".".join(path) + "=" + repr(value).lower() if isinstance(value, bool) else
              ".".join(path) + "=" + repr(value))
    node = data
    for key in path:
        node = node[key]
    assert node == value


@settings(derandomize=True)
@given(FINITE, st.integers(0, 4))
def test_matlab_rounding_is_symmetric_and_half_away_from_zero(x, decimals):
    assert matlab_round(-x, decimals) == -matlab_round(x, decimals)
    assert abs(matlab_round(x, decimals) - x) <= 0.5 * 10.0**-decimals * (1 + 1e-9) + 1e-9 * abs(x)


SIGNAL = st.builds(lambda seed, n: np.cumsum(np.random.default_rng(seed).standard_normal(n)),
                   st.integers(0, 10_000), st.integers(200, 600))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(SIGNAL, st.floats(0.1, 100.0), st.integers(0, 3))
def test_criteria_are_scale_invariant_and_zero_for_perfect_tracking(x, scale, seed):
    rng = np.random.default_rng(seed)
    floors = [x, 0.8 * x + 0.1 * rng.standard_normal(len(x)), 0.5 * x]
    reference = [f + 0.05 * rng.standard_normal(len(x)) for f in floors]
    base = unrounded(floors[0], floors, reference, 1 / 4096)
    scaled = unrounded(scale * floors[0], [scale * f for f in floors], [scale * r for r in reference], 1 / 4096)
    for name in base:
        assert scaled[name] == pytest.approx(base[name], rel=1e-9, abs=1e-9)
    assert base["J1"] == 0 and base["J2"] == 0 and base["J3"] == 0  # x_exp is x_d itself
    assert all(v >= 0 for v in base.values())


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(0, 10_000), st.integers(0, MAX_LAG - 1))
def test_the_lag_search_finds_a_pure_delay(seed, lag):
    smooth = np.convolve(np.random.default_rng(seed).standard_normal(3000), np.ones(40) / 40, mode="same")
    delayed = np.concatenate([np.full(lag, smooth[0]), smooth[:len(smooth) - lag]])
    assert tracking_lag(delayed, smooth) == lag
