"""Property-based tests (hypothesis) of the scenario loader and the criteria functions."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator.benchmark.criteria import MAX_LAG, matlab_round, tracking_lag, unrounded
from orchestrator.scenario import ScenarioError, apply_set, load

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
