"""Faults: an FMU returning fmi2Error or fmi2Fatal, a NaN output, an FMU that crashes the process, a full disk,
Ctrl-C. Each stops the run cleanly, keeps the results up to the last completed step, marks run.json
incomplete and names what happened and where."""

import errno
import json
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from conftest import REPO
from fmus.build import build_model
from fmus.model import load_model


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    """tests/data/faulty: a model that fails at t_fault in the way its parameter `fault` says."""
    path, _, warnings = build_model(load_model(REPO / "tests" / "data" / "faulty"), tmp_path_factory.mktemp("faulty"))
    assert warnings == ""
    return path


def run(tmp_path, faulty, fault, *args):
    scenario = tmp_path / "faulty.yaml"
    scenario.write_text(json.dumps({"stop_time": 1.0, "fmus": {"f": {"fmu": str(faulty), "parameters": {"fault": fault}}},
                                    "log": {"signals": ["f.y"]}}))
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out", str(tmp_path / "run"),
                          "--quiet", "--no-plots", *args], capture_output=True, text=True, cwd=REPO)
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    return out, record


@pytest.mark.parametrize("fault, message", [
    (1, "output y is nan"),
    (3, "[Error] the faulty model fails as asked"),
    (4, "[Fatal] the faulty model fails fatally as asked"),
])
def test_an_fmu_failure_stops_the_run_cleanly(tmp_path, faulty, fault, message):
    out, record = run(tmp_path, faulty, fault)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "FMU 'f'" in lines[0] and "step 2047" in lines[0]
    assert record["status"] == "incomplete" and record["completed_points"] == 2047
    assert len(pd.read_parquet(tmp_path / "run" / "timeseries.parquet")) == 2047


def test_a_crashing_fmu_takes_the_process_down_in_process(tmp_path, faulty):
    out, record = run(tmp_path, faulty, 2, "--in-process")
    assert out.returncode == -signal.SIGSEGV
    assert record["status"] == "running"  # what it wrote does not look complete


def test_by_default_a_crashing_fmu_leaves_the_results_so_far(tmp_path, faulty):
    out, record = run(tmp_path, faulty, 2)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "the FMU process died (signal SIGSEGV)" in lines[0] and "step 2047" in lines[0]
    assert record["status"] == "incomplete" and record["completed_points"] == 2047
    saved = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    assert len(saved) == 2047 and saved["f.y"].iloc[-1] == pytest.approx(2046 / 4096)
    assert not (tmp_path / "run" / "log.part.npy").exists()


def test_the_child_process_gives_the_same_results_as_in_process(tmp_path, faulty):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    a, _ = run(tmp_path / "a", faulty, 0, "--in-process")
    b, _ = run(tmp_path / "b", faulty, 0)
    assert a.returncode == b.returncode == 0
    assert pd.read_parquet(tmp_path / "a" / "run" / "timeseries.parquet").equals(
        pd.read_parquet(tmp_path / "b" / "run" / "timeseries.parquet"))


def test_a_full_disk_is_reported_and_leaves_run_json_incomplete(tmp_path, faulty, monkeypatch):
    from orchestrator import results
    from orchestrator.runner import ResultsError, load_scenario, run_scenario

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(results, "write_timeseries", full)
    scenario = load_scenario({"stop_time": 0.125, "fmus": {"f": {"fmu": str(faulty)}}, "log": {"signals": ["f.y"]}})
    with pytest.raises(ResultsError, match="No space left on device") as e:
        run_scenario(scenario, tmp_path / "run")
    assert str(tmp_path / "run") in str(e.value)
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["status"] == "incomplete" and "No space left on device" in record["reason"]


@pytest.mark.parametrize("whole_group", [False, True], ids=["to the process", "at a terminal (process group)"])
def test_ctrl_c_stops_cleanly_with_partial_results(tmp_path, whole_group):
    import os
    folder = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "default.yaml"),
                             "--out", str(folder), "--quiet", "--no-plots", "--realtime", "--max-misses", "100000"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    started = time.monotonic()
    while not (folder / "run.json").exists() and time.monotonic() - started < 60:
        time.sleep(0.05)
    time.sleep(1.0)  # paced to the clock: the 90 s chirp cannot be over
    if whole_group:
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the FMUs' child process gets it too
    else:
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "interrupted (Ctrl-C)" in err
    record = json.loads((folder / "run.json").read_text())
    assert record["status"] == "incomplete" and 0 < record["completed_points"] < record["points"]
    assert len(pd.read_parquet(folder / "timeseries.parquet")) == record["completed_points"]


def test_a_long_run_in_the_child_matches_the_in_process_run(tmp_path):
    """A run whose report does not fit a pipe buffer: the parent must read while the child writes."""
    def rths(folder, *args):
        return subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "default.yaml"),
                               "--set", "stop_time=20", "--out", str(folder), "--quiet", "--no-plots", *args],
                              capture_output=True, text=True, cwd=REPO, timeout=120)
    assert rths(tmp_path / "a", "--in-process").returncode == 0
    assert rths(tmp_path / "b").returncode == 0
    assert pd.read_parquet(tmp_path / "a" / "timeseries.parquet").equals(pd.read_parquet(tmp_path / "b" / "timeseries.parquet"))
    assert (tmp_path / "a" / "criteria.json").read_text() == (tmp_path / "b" / "criteria.json").read_text()
