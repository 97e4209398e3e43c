"""Chunked reductions (orchestrator/chunked.py) and the criteria built on them, against numpy's whole-array
computations: the same values (bit for bit where the summation order is numpy's) with chunk boundaries at
awkward places, on contiguous arrays and on the strided columns of a memory-mapped log."""

import numpy as np
import pytest

from orchestrator import chunked
from orchestrator.benchmark.criteria import MAX_LAG, NAMES, correlation_by_lag, unrounded

TAU = 1 / 4096
LENGTHS = [1, 7, 8, 9, 127, 129, 1000, 4097, 65539]
ROWS = [1, 8, 13, 1024, 1 << 17]


def signal(n, seed=0):
    rng = np.random.default_rng(seed)
    return 1e-3 * rng.standard_normal(n) + 2e-2 * np.sin(np.arange(n) / 300.0) + 1e-4


@pytest.mark.parametrize("n", LENGTHS)
@pytest.mark.parametrize("rows", ROWS)
def test_sums_and_spreads_equal_numpy_bit_for_bit(n, rows):
    a, b = signal(n, 1), signal(n, 2)
    assert chunked.total(chunked.column(a), n, rows) == np.sum(a)
    assert chunked.mean(chunked.column(a), n, rows) == np.mean(a)
    assert chunked.peak(chunked.difference(a, b), n, rows) == np.max(np.abs(a - b))
    if n > 1:
        assert chunked.std(chunked.difference(a, b), n, 1, rows) == np.std(a - b, ddof=1)
    at = sorted({0, 1, n // 3, n - 1, n})
    assert np.array_equal(chunked.running_sums(chunked.column(a), n, at, rows), np.concatenate([[0], np.cumsum(a)])[at])


@pytest.mark.parametrize("rows", [5, 49, 50, 51, 1000])
def test_lagged_dot_products_equal_numpy_to_the_last_ulps(rows):
    n, lags = 4099, MAX_LAG
    x, y = signal(n, 3), signal(n, 4)
    expected = [np.dot(x[j:], y[:n - j]) for j in range(lags)]
    np.testing.assert_allclose(chunked.lagged_dots(chunked.column(x), chunked.column(y), n, lags, rows), expected,
                               rtol=1e-13, atol=0)


def test_a_peak_keeps_numpys_nan_and_refuses_no_rows():
    a = np.ones(100)
    a[57] = np.nan
    assert np.isnan(chunked.peak(chunked.column(a), 100, 8))
    assert not chunked.all_finite(a, 8) and chunked.all_finite(np.ones(100), 8)
    with pytest.raises(ValueError, match="zero-size array"):
        chunked.peak(chunked.column(a), 0)


def whole_array_criteria(x_exp, designated, reference, tau):
    """J1-J9 as whole-array numpy expressions (np.corrcoef for the lag search)."""
    x_exp, (xd1, xd2, xd3), (r1, r2, r3) = (np.ascontiguousarray(x_exp), [np.ascontiguousarray(x) for x in designated],
                                            [np.ascontiguousarray(x) for x in reference])
    n = len(x_exp)
    rho = [np.corrcoef(x_exp[j:], xd1[:n - j])[0, 1] for j in range(MAX_LAG)]

    def std_ratio(a, b):
        return np.std(a - b, ddof=1) / np.std(b, ddof=1)

    def peak_ratio(a, b):
        return np.max(np.abs(a - b)) / np.max(np.abs(b))
    return rho, [1000.0 * int(np.argmax(rho)) * tau, 100 * std_ratio(x_exp, xd1), 100 * peak_ratio(x_exp, xd1),
                 100 * std_ratio(x_exp, r1), 100 * peak_ratio(x_exp, r1), 100 * std_ratio(xd2, r2),
                 100 * std_ratio(xd3, r3), 100 * peak_ratio(xd2, r2), 100 * peak_ratio(xd3, r3)]


def test_criteria_over_a_memory_mapped_log_of_several_chunks_equal_the_whole_array_computation(tmp_path):
    """Seven columns of a log file of 3 chunks and an odd remainder, read as strided memory-mapped views."""
    n = 3 * chunked.CHUNK_ROWS + 4099
    t = np.arange(n) * TAU
    xd1 = 1e-2 * np.sin(2 * np.pi * 1.1 * t) + 3e-3 * np.sin(2 * np.pi * 6.3 * t)
    log = np.column_stack([np.roll(xd1, 5) + 1e-5 * signal(n, 5), xd1, 2 * xd1 + 1e-4 * signal(n, 6),
                           3 * xd1 + 1e-4 * signal(n, 7), xd1 + 1e-4 * signal(n, 8), 2 * xd1, 3 * xd1])
    log.tofile(tmp_path / "log.f64")
    mapped = np.memmap(tmp_path / "log.f64", dtype=np.float64, mode="r", shape=log.shape)
    columns = [mapped[:, j] for j in range(log.shape[1])]
    rho, expected = whole_array_criteria(columns[0], columns[1:4], columns[4:], TAU)
    got = unrounded(columns[0], columns[1:4], columns[4:], TAU)
    np.testing.assert_allclose(correlation_by_lag(columns[0], columns[1]), rho, rtol=0, atol=1e-12)
    assert got["J1"] == expected[0] == 1000.0 * 5 * TAU
    assert [got[name] for name in NAMES[1:]] == expected[1:]  # J2-J9: bit for bit


def test_the_lag_search_refuses_a_record_shorter_than_its_lags():
    with pytest.raises(ValueError, match="too few for the lag search"):
        correlation_by_lag(np.ones(MAX_LAG), np.ones(MAX_LAG))


def test_criteria_verdict_and_time_history_allocate_less_than_one_column_of_the_run(tmp_path, monkeypatch):
    """tracemalloc sees every numpy allocation: over a memory-mapped log of 2^21 rows, J1-J9, the validity
    verdict and the Parquet writer together never hold half a column (a whole-array temporary is one)."""
    import tracemalloc

    from orchestrator import results
    from orchestrator.master import RunResult
    from orchestrator.validity import verdict
    monkeypatch.setattr(results, "CHUNK_BYTES", 1 << 20)
    n = (1 << 21) + 123
    t = np.arange(n) * TAU
    np.column_stack([np.sin(t + 0.001), np.sin(t), np.sin(2 * t), np.sin(3 * t)]).tofile(tmp_path / "log.f64")
    log = np.memmap(tmp_path / "log.f64", dtype=np.float64, mode="r", shape=(n, 4))
    signals = {name: log[:, j] for j, name in enumerate(["plant.x_m", "ns.x[1]", "ns.x[2]", "ns.x[3]"])}
    run = RunResult(time=t, signals=signals, completed_points=n, status="complete", reason="", interlocks=[])
    del t
    tracemalloc.start()
    try:
        J = unrounded(signals["plant.x_m"], [signals["ns.x[1]"], signals["ns.x[2]"], signals["ns.x[3]"]],
                      [signals["ns.x[2]"], signals["ns.x[3]"], signals["ns.x[1]"]], TAU)
        valid = verdict(run, {"tracking": {"x": ["plant.x_m", "ns.x[1]"]}})["valid"]
        results.write_timeseries(tmp_path, {"time": run.time, **signals}, "parquet")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert valid and J["J3"] > 0
    assert peak < 8 * n / 2


@pytest.mark.parametrize("rows", [1, 8, 13, 1024])
def test_the_first_peak_is_numpys_argmax(rows):
    a = signal(4099, 9)
    a[[100, 3000]] = 5.0  # two equal peaks: the first one
    assert chunked.argmax_abs(a, rows) == int(np.argmax(np.abs(a))) == 100
    a[2000] = np.nan
    assert chunked.argmax_abs(a, rows) == int(np.argmax(np.abs(a))) == 2000
