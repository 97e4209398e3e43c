"""J1-J9 against values computed by hand on small signals."""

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
