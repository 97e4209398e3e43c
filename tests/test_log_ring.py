"""The one log (orchestrator/log_ring.py): a bounded ring the loop fills and a writer drains to disk as the run
goes. The drained file is the results; a slow writer holds an unpaced loop back without changing a bit; a paced
loop whose writer stalls stops with the reason; a log the disk refuses stops the run; a log the disk cannot
hold is refused up front; the monitor reads the ring."""

import errno
import gc
import json
import shutil
import warnings

import numpy as np
import pandas as pd
import pytest

from conftest import REPO
from fmus.build import build_model
from fmus.model import load_model
from orchestrator import drivers, log_ring, realtime, recover, stop
from orchestrator.runner import load_scenario, run_scenario
from orchestrator.scenario import ScenarioError

DEFAULT = REPO / "scenarios" / "default.yaml"
FLAT_MIB = 4  # the bound on the growth of the FMU process's peak memory from a 10 s to a 160 s run
MODES = pytest.mark.parametrize("isolate", [False, True], ids=["in process", "child"])


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    path, _, warnings = build_model(load_model(REPO / "tests" / "data" / "faulty"), tmp_path_factory.mktemp("faulty"))
    assert warnings == ""
    return path


def small_ring(monkeypatch, rows: int) -> None:
    """A ring of ``rows`` rows at the benchmark's 4096 rows per second."""
    monkeypatch.setattr(log_ring, "RING_SECONDS", rows / 4096)


def timeseries(folder):
    return pd.read_parquet(folder / "timeseries.parquet")


@pytest.mark.parametrize("n_rows, columns, dt", [(10, 3, 1 / 4096), (655361, 5, 1 / 4096), (10**7, 4000, 1 / 4096),
                                                 (100, 1, 1.0), (1, 0, 0.5)])
def test_the_ring_is_a_power_of_two_worth_its_seconds_and_bounded_in_bytes(n_rows, columns, dt):
    rows = log_ring.ring_rows(n_rows, columns, dt)
    wanted = min(n_rows, int(np.ceil(log_ring.RING_SECONDS / dt)))
    assert rows & (rows - 1) == 0
    assert rows * columns * 8 <= max(log_ring.RING_MAX_BYTES, columns * 8)
    assert rows >= wanted or rows * 2 * columns * 8 > log_ring.RING_MAX_BYTES  # as many as the bytes allow
    assert rows < 2 * wanted  # never more than the run (rounded up) or the time span asks


@MODES
def test_the_drained_file_is_the_time_history(tmp_path, monkeypatch, isolate):
    """The log file the writer drained, read back with numpy, equals timeseries.parquet bit for bit."""
    kept = tmp_path / "drained.f64"
    remove = recover.remove_parts

    def keep(folder):
        shutil.copy(folder / recover.LOG_FILE, kept)
        remove(folder)
    monkeypatch.setattr(recover, "remove_parts", keep)
    scenario = load_scenario(DEFAULT, ["stop_time=0.5"])
    run_scenario(scenario, tmp_path / "run", isolate=isolate)
    columns = scenario.wiring.log_columns()
    drained = np.fromfile(kept, dtype=np.float64).reshape(-1, len(columns))
    saved = timeseries(tmp_path / "run")
    assert len(drained) == len(saved) == scenario.system.n_points
    for j, ref in enumerate(columns):
        assert np.array_equal(saved[ref].to_numpy(), drained[:, j]), ref
    assert not (tmp_path / "run" / recover.LOG_FILE).exists()


@MODES
def test_a_slow_writer_holds_the_loop_back_and_changes_nothing(tmp_path, monkeypatch, isolate):
    """A ring of 64 rows and a writer that takes a millisecond per write: the unpaced loop waits for it (in the
    compiled code: it returns at the point before anything of it ran, and goes on there), and the
    time history is bit-identical to the default ring's, for the compiled loop and the Python driver."""
    scenario = load_scenario(DEFAULT, ["stop_time=0.5"])
    run_scenario(scenario, tmp_path / "default", isolate=isolate)
    small_ring(monkeypatch, 64)
    write, waits = log_ring._write_all, []

    def slow(fd, rows):
        import time
        time.sleep(0.001)
        write(fd, rows)
    wait = log_ring.wait_for_writer

    def counted(*args):
        waits.append(1)
        wait(*args)
    monkeypatch.setattr(log_ring, "_write_all", slow)
    monkeypatch.setattr(log_ring, "wait_for_writer", counted)
    for driver in ("numba", "python"):
        record, _ = run_scenario(load_scenario(DEFAULT, ["stop_time=0.5"]), tmp_path / driver, driver=driver,
                                 isolate=isolate)
        assert record["status"] == "complete"
        assert timeseries(tmp_path / driver).equals(timeseries(tmp_path / "default")), driver
    if not isolate:  # the child's waits happen in the child
        assert len(waits) > 0


@pytest.mark.parametrize("drained_before_the_wait", [True, False])
def test_the_wait_for_the_writer_ends_on_the_loop_s_own_condition(drained_before_the_wait):
    """The loop returned WAIT at point 640 (row 640 // 10 = 64, a ring of 64 rows ahead of row 0). A writer that
    drained the ring before the wait began leaves nothing to wait for (the wait used to wait for the next drain,
    which never came: a run hung); otherwise the wait ends at the drain of row 0, or at a stop."""
    import threading
    outcome, control = np.zeros(recover.OUTCOME_SLOTS), stop.new_control()

    def wait(then):
        waiting = threading.Thread(target=log_ring.wait_for_writer, args=(outcome, control, None, 64, 10), daemon=True)
        waiting.start()
        waiting.join(0.2)
        still = waiting.is_alive()
        then()
        waiting.join(10)
        assert not waiting.is_alive()
        return still
    outcome[0], outcome[drivers.DRAINED] = 640, 64 if drained_before_the_wait else 0
    assert wait(then=lambda: outcome.__setitem__(drivers.DRAINED, max(outcome[drivers.DRAINED], 1))) \
        != drained_before_the_wait  # ... ended by the drain of row 0
    outcome[drivers.DRAINED] = 0
    assert wait(then=lambda: stop.request_stop(control))  # ... ended by a stop


def test_a_paced_loop_whose_writer_stalls_stops_with_the_reason(tmp_path, monkeypatch):
    """A paced loop cannot wait: when the writer falls a whole ring behind, it stops through the stop path."""
    small_ring(monkeypatch, 64)
    monkeypatch.setattr(log_ring.Writer, "drain", lambda self: None)  # a writer that never writes
    options = dict(realtime.DEFAULTS, max_misses=10**9, max_lateness=1e3)
    record, _ = run_scenario(load_scenario(DEFAULT, ["stop_time=0.5"]), tmp_path / "run", realtime=options)
    assert record["status"] == "incomplete" and record["stopped_by"] == "log writer behind"
    assert record["completed_points"] == 64  # rows 0..63 filled the ring; point 64 found no room
    assert "the log writer fell behind by 64 rows" in record["reason"] and "step 64" in record["reason"]


@MODES
def test_a_log_the_disk_refuses_stops_the_run_and_keeps_what_was_written(tmp_path, monkeypatch, isolate):
    small_ring(monkeypatch, 256)
    write, calls = log_ring._write_all, []

    def full_after_two(fd, rows):
        calls.append(len(rows))
        if len(calls) > 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        write(fd, rows)
    monkeypatch.setattr(log_ring, "_write_all", full_after_two)
    record, _ = run_scenario(load_scenario(DEFAULT, ["stop_time=2"]), tmp_path / "run", isolate=isolate)
    assert record["status"] == "incomplete" and record["stopped_by"] == "log not written"
    assert "the log could not be written to disk (No space left on device)" in record["reason"]
    assert len(timeseries(tmp_path / "run")) == sum(calls[:2]) < record["completed_points"] < record["points"]


def test_a_log_the_disk_cannot_hold_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage._replace(free=10**6))
    scenario = load_scenario(DEFAULT, ["stop_time=8"])
    rows = scenario.system.n_points
    with pytest.raises(ScenarioError, match=f"logs {rows:,} points of .* GiB free on this disk") as caught:
        run_scenario(scenario, tmp_path / "run")
    assert len(str(caught.value).splitlines()) == 1 and not (tmp_path / "run").exists()


def test_the_documented_figures_are_the_code_s(monkeypatch):
    """docs/reliability.md: the ring's size, the memory bound of the test below, the refusal's example."""
    doc = (REPO / "docs" / "reliability.md").read_text()
    assert f"**{log_ring.RING_SECONDS:g} s of log** at the log's rate, **at most {log_ring.RING_MAX_BYTES >> 20} MiB**" in doc
    assert f"differs by **less than {FLAT_MIB:g} MiB**" in doc
    usage = shutil.disk_usage(REPO)
    monkeypatch.setattr(shutil, "disk_usage", lambda path: usage._replace(free=10**8))
    from pathlib import Path

    from orchestrator import runner
    assert f"rths: {runner._no_room(Path('DIR'), load_scenario(DEFAULT))}\n" in doc


def test_the_monitor_reads_the_ring(faulty):
    """The live feed reads row r from slot r % R and never a slot the loop may be writing."""
    from orchestrator.monitor.feed import LiveFeed
    scenario = load_scenario({"stop_time": 1.0, "fmus": {"f": {"fmu": str(faulty)}}, "log": {"signals": ["f.y"]}})
    feed = LiveFeed(scenario.system, {"y": ["f.y"]})
    ring, done = np.zeros((64, 1)), 1000
    for row in range(done):  # what the loop leaves: the newest 64 rows
        ring[row % 64, 0] = row * scenario.system.tau
    state = np.zeros(drivers.OUTCOME_SLOTS, dtype=np.int64)
    state[0] = done
    feed.attach(ring, state, lambda: None)
    assert feed.first_row(done) == done - 63
    rows = np.arange(done - 63, done)
    assert np.array_equal(feed.signal("f.y", rows[0], done), rows * scenario.system.tau)
    frame = feed.frame()
    assert frame["rows"] == done and frame["t"] == pytest.approx((done - 1) * scenario.system.tau)


def test_the_fmu_process_memory_stays_flat_in_the_run_length(tmp_path, faulty):
    """Peak resident memory of the FMUs' process (run.json timings.peak_rss_mib) for a 10 s and a 160 s run
    logging 5 signals: the whole-run log of the longer one would be 26 MB; the ring is the same for both."""
    import subprocess
    import sys
    peaks = {}
    for seconds in (10, 160):
        scenario = tmp_path / f"run{seconds}.yaml"
        scenario.write_text(json.dumps({"stop_time": seconds, "fmus": {"f": {"fmu": str(faulty)}},
                                        "log": {"signals": ["f.y", "f.u", "f.t_fault", "f.signalled", "f.fault"]}}))
        out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out",
                              str(tmp_path / str(seconds)), "--quiet", "--no-plots"], capture_output=True, text=True,
                             cwd=REPO)
        assert out.returncode == 0, out.stderr
        record = json.loads((tmp_path / str(seconds) / "run.json").read_text())
        assert record["completed_points"] == seconds * 4096 + 1
        peaks[seconds] = record["timings"]["peak_rss_mib"]
    whole_log_mib = 5 * (160 * 4096 + 1) * 8 / 2**20
    assert peaks[160] - peaks[10] < FLAT_MIB < whole_log_mib / 6, peaks


def test_the_time_axis_is_the_whole_run_s_bit_for_bit_and_file_backed():
    for rows, every in ((10, 1), (1 << 17, 3), ((1 << 17) * 3 + 4099, 64)):
        time = log_ring.time_axis(rows, every, 1 / 4096)
        assert time.tobytes() == (np.arange(rows) * every * (1 / 4096)).tobytes()
        assert isinstance(time, np.memmap) == (rows > 1 << 17)
    with warnings.catch_warnings(record=True) as caught:  # its temporary file is closed, not left to the collector
        warnings.simplefilter("always")
        del time
        gc.collect()
    assert [w for w in caught if issubclass(w.category, ResourceWarning)] == []


@MODES
def test_a_run_that_logs_no_signal_completes(tmp_path, isolate):
    """A log of no column: rows of nothing, drained and read back as such."""
    scenario = load_scenario({"stop_time": 0.0625, "fmus": {"p": {"model": "plant"}}})
    assert scenario.system.log == []
    record, _ = run_scenario(scenario, tmp_path / "run", isolate=isolate)
    assert record["status"] == "complete" and record["completed_points"] == 257
    assert not (tmp_path / "run" / recover.LOG_FILE).exists()


def test_a_failure_of_rths_itself_leaves_run_json_incomplete_with_the_reason_and_the_log_recoverable(tmp_path,
                                                                                                   monkeypatch):
    """rths recover writes the rows drained before the failure: those of a run that did not fail."""
    import pandas as pd
    from orchestrator.runner import recover_run
    reference, _ = run_scenario(load_scenario(DEFAULT, ["stop_time=0.0625"]), tmp_path / "reference")
    signals = log_ring.signals

    def broken(*args):
        raise RuntimeError("boom")
    monkeypatch.setattr(log_ring, "signals", broken)
    with pytest.raises(RuntimeError, match="boom"):
        run_scenario(load_scenario(DEFAULT, ["stop_time=0.0625"]), tmp_path / "run")
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["status"] == "incomplete" and record["stopped_by"] == "rths failed"
    assert record["reason"] == "rths failed during the run (RuntimeError: boom)"
    monkeypatch.setattr(log_ring, "signals", signals)
    recovered = recover_run(tmp_path / "run")
    assert recovered["stopped_by"] == "rths failed" and recovered["reason"].startswith(record["reason"])
    assert recovered["completed_points"] == reference["completed_points"]
    assert pd.read_parquet(tmp_path / "run" / "timeseries.parquet").equals(
        pd.read_parquet(tmp_path / "reference" / "timeseries.parquet"))


def test_a_writer_that_fails_in_any_way_stops_the_run_instead_of_hanging(tmp_path, monkeypatch):
    small_ring(monkeypatch, 64)

    def broken(fd, rows):
        raise RuntimeError("the writer broke")
    monkeypatch.setattr(log_ring, "_write_all", broken)
    record, _ = run_scenario(load_scenario(DEFAULT, ["stop_time=0.5"]), tmp_path / "run")
    assert record["status"] == "incomplete" and record["stopped_by"] == "log not written"
    assert "the log could not be written to disk (RuntimeError: the writer broke)" in record["reason"]
