"""J1-J9 against values computed by hand on small signals."""

import re

import numpy as np
import pytest

from orchestrator.benchmark.criteria import matlab_round, rounded, tracking_lag, unrounded

TAU = 1 / 4096


def test_matlab_rounding_is_half_away_from_zero():
    assert matlab_round(0.125, 2) == 0.13 and round(0.125, 2) == 0.12
    assert matlab_round(-0.125, 2) == -0.13
    assert matlab_round(2.5, 0) == 3.0


def test_lag_of_a_delayed_copy():
    t = np.arange(2000) * TAU
    xd = np.sin(2 * np.pi * 5 * t)
    delayed = np.concatenate([np.zeros(7), xd[:-7]])
    assert tracking_lag(delayed, xd) == 7
    assert tracking_lag(xd, xd) == 0
    J = rounded(unrounded(delayed, [xd, xd, xd], [xd, xd, xd], TAU))
    assert J["J1"] == matlab_round(1000 * 7 * TAU, 1) == 1.7


def test_lag_ties_take_the_first_maximum():
    xd = np.tile([0.0, 1.0, 0.0, -1.0], 25)
    assert tracking_lag(xd, xd) == 0  # lags 0, 4, 8 ... correlate perfectly


def test_small_signals_by_hand():
    """A period-4 pattern repeated 25 times; one sample of x_exp is off by 0.1."""
    base = np.array([0.0, 1.0, 0.0, -1.0])
    xd1, xd2, xd3 = np.tile(base, 25), np.tile(2 * base, 25), np.tile(3 * base, 25)
    x_exp = xd1.copy()
    x_exp[1] += 0.1
    r2 = xd2.copy()
    r2[3] = -1.8                                   # xd2 - r2 is -0.2 at one sample
    J = unrounded(x_exp, [xd1, xd2, xd3], [xd1, r2, xd3], TAU)
    # (J1 of a periodic pattern is decided by rounding among equal correlations; see the lag tests)
    # std(e) with one 0.1 in 100 samples: sqrt(0.01 * (1 - 1/100) / 99) = 0.01; std(xd1) = sqrt(50/99)
    assert J["J2"] == pytest.approx(100 * 0.01 / np.sqrt(50 / 99))
    assert J["J3"] == pytest.approx(10.0)          # 0.1 / 1
    assert J["J4"] == pytest.approx(J["J2"]) and J["J5"] == pytest.approx(10.0)
    std_r2 = np.std(r2, ddof=1)
    assert J["J6"] == pytest.approx(100 * 0.02 / std_r2)  # std of one -0.2 in 100 samples is 0.02
    assert J["J8"] == pytest.approx(10.0)          # 0.2 / 2
    assert J["J7"] == 0.0 and J["J9"] == 0.0
    R = rounded(J)
    assert R["J2"] == matlab_round(J["J2"], 2) and R["J3"] == 10.0


def test_lag_correlations_equal_numpy_corrcoef():
    from orchestrator.benchmark.criteria import MAX_LAG, correlation_by_lag
    rng = np.random.default_rng(5)
    t = np.arange(20000) / 4096
    x_d = 2e-3 * np.sin(2 * np.pi * 1.3 * t) + 1e-3 * np.sin(2 * np.pi * 7 * t) + 1e-2
    x_exp = np.roll(x_d, 3) + 1e-5 * rng.standard_normal(len(t))
    n = len(x_d)
    expected = [np.corrcoef(x_exp[j:], x_d[: n - j])[0, 1] for j in range(MAX_LAG)]
    np.testing.assert_allclose(correlation_by_lag(x_exp, x_d), expected, rtol=0, atol=1e-12)
    assert int(np.argmax(expected)) == int(np.argmax(correlation_by_lag(x_exp, x_d))) == 3


NAMES3 = ("plant.x_m", ["ns.x[1]", "ns.x[2]", "ns.x[3]"], ["ref.x[1]", "ref.x[2]", "ref.x[3]"])


@pytest.mark.parametrize("still, criterion, message", [
    ("reference floor 2", "J6", "J6 (RMS error floor 2 vs reference (%)) is normalised by the standard deviation "
                                "of ref.x[2], which is 0: ref.x[2] does not move in this run"),
    ("reference floor 1", "J4", "J4 (RMS error floor 1, x_exp − reference (%)) is normalised by the standard "
                                "deviation of ref.x[1], which is 0"),
    ("designated floor 1", "J1", "J1 (tracking delay x_exp vs x_d (ms)) correlates plant.x_m with ns.x[1]: ns.x[1] "
                                 "is constant over the run"),
    ("x_exp", "J1", "plant.x_m is constant over the run"),
])
def test_a_criterion_whose_normaliser_is_zero_names_the_signal(still, criterion, message):
    """A signal that does not move (numpy's own std and peak are 0: the oracle) normalises nothing: the message
    names it and the criterion, never a Python exception."""
    from orchestrator.benchmark.criteria import CriteriaError
    t = np.arange(4096) * TAU
    moving = [np.sin(2 * np.pi * f * t) for f in (1.0, 2.0, 3.0)]
    x_exp, designated, reference = moving[0] * 1.01, list(moving), list(moving)
    zero = np.zeros_like(t)
    if still == "x_exp":
        x_exp = zero
    else:
        which, floor = still.split(" floor ")
        (reference if which == "reference" else designated)[int(floor) - 1] = zero
    assert np.std(zero, ddof=1) == 0 and np.max(np.abs(zero)) == 0
    with pytest.raises(CriteriaError, match=re.escape(message)):
        unrounded(x_exp, designated, reference, TAU, NAMES3)


def test_a_zero_desired_signal_names_itself_in_the_peak_tracking_error():
    from orchestrator.benchmark.criteria import CriteriaError
    from orchestrator.benchmark.tracking import evaluate
    signals = {"plant.x": np.ones(100), "trajectory.x_d": np.zeros(100)}
    with pytest.raises(CriteriaError, match=re.escape("tracking.displacement is normalised by the peak of "
                                                      "trajectory.x_d, which is 0")):
        evaluate(signals, {"displacement": ["plant.x", "trajectory.x_d"]})


def test_a_white_noise_of_zero_bandwidth_says_which_signal_does_not_move(tmp_path):
    """cutoff 1e-300 Hz: the ground does not move, nor does the reference structure; the run is kept."""
    import json
    from conftest import REPO
    from orchestrator.runner import load_scenario, run_scenario
    scenario = tmp_path / "s.yaml"
    scenario.write_text(json.dumps({"extends": str(REPO / "scenarios" / "default.yaml"), "stop_time": 0.5,
                                    "benchmark": {"excitation": {"type": "white_noise", "power": 1e-3,
                                                                 "cutoff": 1e-300, "seed": 3}}}))
    record, criteria = run_scenario(load_scenario(scenario), tmp_path / "run", isolate=False)
    assert criteria is None and record["status"] == "complete"
    assert "Error" not in record["reason"] and "reference.x[1], which is 0" in record["reason"]


def test_a_ratio_that_overflows_is_named_too():
    """A desired signal whose peak is about 1e-310 (numpy: the ratio overflows to inf): not a number to report."""
    from orchestrator.benchmark.criteria import CriteriaError
    from orchestrator.benchmark.tracking import evaluate
    signals = {"plant.x": np.ones(100), "trajectory.x_d": np.full(100, 1e-310)}
    with np.errstate(over="ignore", divide="ignore"):
        assert np.isinf(np.max(np.abs(signals["plant.x"] - signals["trajectory.x_d"])) / 1e-310)
    with pytest.raises(CriteriaError, match=r"tracking\.displacement: 1 normalised by the peak of trajectory\.x_d, "
                                            r"1e-310, is inf"):
        evaluate(signals, {"displacement": ["plant.x", "trajectory.x_d"]})
