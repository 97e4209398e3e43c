"""Faults: an FMU returning fmi2Error or fmi2Fatal, a NaN output, an FMU that crashes the process, a full disk,
Ctrl-C, SIGTERM, SIGHUP, the rths process killed, criteria that cannot be computed. Each stops the run cleanly,
keeps the results up to the last completed step, marks run.json incomplete (never "running") and names what
happened and where; no process is left running and no temporary file stays."""

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from conftest import REPO, TOLERANT_PACING
from fmus.build import build_model
from fmus.model import load_model
from orchestrator import drivers, recover, stop
from orchestrator.runner import load_scenario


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


@pytest.mark.parametrize("fault, message, stopped_by", [
    (1, "output y is nan", "fmu error"),  # the runtime refuses its own NaN output: fmi2Error
    (3, "[Error] the faulty model fails as asked", "fmu error"),
    (4, "[Fatal] the faulty model fails fatally as asked", "fmu error"),
])
def test_an_fmu_failure_stops_the_run_cleanly(tmp_path, faulty, fault, message, stopped_by):
    out, record = run(tmp_path, faulty, fault)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "FMU 'f'" in lines[0] and "step 2047" in lines[0]
    assert record["status"] == "incomplete" and record["completed_points"] == 2047
    assert record["stopped_by"] == stopped_by
    assert len(pd.read_parquet(tmp_path / "run" / "timeseries.parquet")) == 2047


@pytest.mark.parametrize("mode", [[], ["--in-process"]], ids=["child", "in process"])
def test_an_fmu_that_refuses_its_parameters_says_so_in_one_line_and_nothing_is_written(tmp_path, faulty, mode):
    """fault 6: the model refuses its parameters when initialised (in the forked child by default): one line
    with the FMU's own message, exit 2, no traceback from the child, no results folder."""
    scenario = tmp_path / "refused.yaml"
    scenario.write_text(json.dumps({"stop_time": 1.0, "fmus": {"f": {"fmu": str(faulty), "parameters": {"fault": 6}}},
                                    "log": {"signals": ["f.y"]}}))
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out",
                          str(tmp_path / "runs" / "latest"), "--quiet", *mode], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "FMU 'f'" in lines[0] and "the faulty model refuses its parameters as asked" in lines[0]
    assert str(scenario) in lines[0] and not (tmp_path / "runs").exists()  # nor the folder above the results'
    # a results folder inside an existing one: that one stays
    (tmp_path / "runs").mkdir()
    subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out",
                    str(tmp_path / "runs" / "a" / "b"), "--quiet", *mode], capture_output=True, cwd=REPO)
    assert list((tmp_path / "runs").iterdir()) == []


def test_a_crashing_fmu_takes_the_process_down_in_process_and_rths_recover_keeps_what_was_drained(tmp_path, faulty):
    """In process nothing survives the crash but the rows the log writer had drained to the folder."""
    import numpy as np
    scenario = tmp_path / "crash.yaml"
    scenario.write_text(json.dumps({"stop_time": 200.0, "log": {"signals": ["f.y"]},
                                    "fmus": {"f": {"fmu": str(faulty), "parameters": {"fault": 2, "t_fault": 100.0}}}}))
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out", str(tmp_path / "run"),
                          "--quiet", "--no-plots", "--in-process"], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == -signal.SIGSEGV
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "running"  # not complete
    recovered = subprocess.run([sys.executable, "-m", "orchestrator.cli", "recover", str(tmp_path / "run")],
                               capture_output=True, text=True, cwd=REPO)
    assert recovered.returncode == 0, recovered.stderr
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["status"] == "incomplete" and record["stopped_by"] == "killed" and "saving no state" in record["reason"]
    saved = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    assert 0 < len(saved) <= 100 * 4096 and len(saved) == record["completed_points"]
    assert np.allclose(saved["f.y"], np.arange(len(saved)) / 4096, rtol=0, atol=1e-9)  # the model's y is its time
    assert not list((tmp_path / "run").glob("*.part*"))


def test_by_default_a_crashing_fmu_leaves_the_results_so_far(tmp_path, faulty):
    out, record = run(tmp_path, faulty, 2)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "the FMU process died (signal SIGSEGV)" in lines[0] and "step 2047" in lines[0]
    assert record["status"] == "incomplete" and record["completed_points"] == 2047
    assert record["stopped_by"] == "fmu process died"
    saved = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    assert len(saved) == 2047 and saved["f.y"].iloc[-1] == pytest.approx(2046 / 4096)
    assert not (tmp_path / "run" / "log.part.f64").exists()


def test_the_child_process_gives_the_same_results_as_in_process(tmp_path, faulty):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    a, _ = run(tmp_path / "a", faulty, 0, "--in-process")
    b, _ = run(tmp_path / "b", faulty, 0)
    assert a.returncode == b.returncode == 0
    assert pd.read_parquet(tmp_path / "a" / "run" / "timeseries.parquet").equals(
        pd.read_parquet(tmp_path / "b" / "run" / "timeseries.parquet"))


@pytest.mark.parametrize("fault", [0, 3], ids=["complete", "FMU error"])
@pytest.mark.parametrize("isolate", [False, True], ids=["in process", "child"])
def test_a_full_disk_keeps_the_log_and_rths_recover_writes_the_results_once_there_is_room(tmp_path, faulty,
                                                                                          monkeypatch, isolate, fault):
    """The time history cannot be written: run.json says incomplete, why and what to do, the writer's .part file
    goes, the log drained to the folder stays (a new run there is refused); once there is room, rths recover (as
    the reason says) writes the results the run would have written: the same rows as a run on a free disk, the
    same status and stopped_by, and the disk named in the reason."""
    from orchestrator import results
    from orchestrator.runner import ResultsError, load_scenario, run_scenario
    from orchestrator.scenario import ScenarioError
    write_timeseries = results.write_timeseries

    def full(folder, *args, **kwargs):
        (folder / "timeseries.parquet.part").write_bytes(b"half")
        raise OSError(errno.ENOSPC, "No space left on device")
    scenario = tmp_path / "faulty.yaml"
    scenario.write_text(json.dumps({"stop_time": 1.0, "log": {"signals": ["f.y"]},
                                    "fmus": {"f": {"fmu": str(faulty), "parameters": {"fault": fault}}}}))
    free_record, _ = run_scenario(load_scenario(scenario), tmp_path / "free", isolate=isolate)
    monkeypatch.setattr(results, "write_timeseries", full)
    with pytest.raises(ResultsError, match="No space left on device"):
        run_scenario(load_scenario(scenario), tmp_path / "run", isolate=isolate)
    folder = tmp_path / "run"
    record = json.loads((folder / "run.json").read_text())
    assert record["status"] == "incomplete" and record["stopped_by"] == "results not written"
    assert "No space left on device" in record["reason"] and f"rths recover {folder}" in record["reason"]
    assert not list(folder.glob("*.part")) and (folder / "log.part.f64").exists()
    with pytest.raises(ScenarioError, match="could not write its results; `rths recover"):
        run_scenario(load_scenario(scenario), folder, isolate=isolate)
    monkeypatch.setattr(results, "write_timeseries", write_timeseries)
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "recover", str(folder)], capture_output=True,
                         text=True, cwd=REPO)
    assert out.returncode == 0, out.stderr
    record = json.loads((folder / "run.json").read_text())
    assert (record["status"], record["stopped_by"], record["completed_points"]) == (
        free_record["status"], free_record["stopped_by"], free_record["completed_points"])
    assert "could not be written at first (No space left on device)" in record["reason"]
    assert free_record["reason"] in record["reason"]
    assert pd.read_parquet(folder / "timeseries.parquet").equals(pd.read_parquet(tmp_path / "free" / "timeseries.parquet"))
    assert not list(folder.glob("*.part*"))


def test_a_full_disk_while_writing_run_json_leaves_no_part_file(tmp_path, monkeypatch):
    from orchestrator import results
    real = Path.write_text

    def full(self, text, *args, **kwargs):
        if self.name.endswith(".part"):
            real(self, text[:10])
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, text, *args, **kwargs)
    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OSError, match="No space left"):
        results._write_json(tmp_path / "run.json", {"status": "running"})
    assert list(tmp_path.iterdir()) == []


def start_run(folder, *args, scenario=REPO / "scenarios" / "default.yaml"):
    """rths run --realtime in its own session; returns once its clock has run for half a second."""
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out", str(folder),
                             "--quiet", "--no-plots", "--realtime", *TOLERANT_PACING, *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    line = proc.stdout.readline()  # said just before the clock starts
    assert line.startswith("real time: "), proc.communicate()
    time.sleep(0.5)
    return proc


def children(pid) -> list[int]:
    path = f"/proc/{pid}/task/{pid}/children"
    try:
        return [int(c) for c in open(path).read().split()]
    except OSError:
        return []


def wait_gone(pid, seconds=60) -> bool:
    for _ in range(int(seconds / 0.05)):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        try:  # a zombie is gone too
            if open(f"/proc/{pid}/stat").read().split()[2] == "Z":
                return True
        except OSError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("sig, code, reason", [
    (signal.SIGINT, 130, "interrupted (Ctrl-C)"),
    (signal.SIGTERM, 143, "stopped by SIGTERM"),
    (signal.SIGHUP, 129, "stopped by SIGHUP"),
], ids=["SIGINT", "SIGTERM", "SIGHUP"])
@pytest.mark.parametrize("whole_group", [False, True], ids=["to the process", "to the process group"])
def test_a_signal_stops_cleanly_with_partial_results(tmp_path, sig, code, reason, whole_group):
    """Ctrl-C at a terminal, or kill of the group, reaches the FMUs' child process too: one stop all the same."""
    folder = tmp_path / "run"
    proc = start_run(folder)
    child = children(proc.pid)
    if whole_group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code and "Traceback" not in err, err
    assert err.strip().splitlines() == [err.strip().splitlines()[0]] and reason in err
    record = json.loads((folder / "run.json").read_text())
    assert record["status"] == "incomplete" and 0 < record["completed_points"] < record["points"]
    assert record["stopped_by"] == sig.name and reason in record["reason"]
    assert len(pd.read_parquet(folder / "timeseries.parquet")) == record["completed_points"]
    assert all(wait_gone(c, 5) for c in child)  # nothing left running
    assert not list(folder.glob("*.part*"))  # nor any temporary file


def test_sigterm_in_process_stops_cleanly(tmp_path):
    folder = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "default.yaml"),
                             "--out", str(folder), "--quiet", "--no-plots", "--in-process", "--realtime",
                             *TOLERANT_PACING], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for _ in range(1200):
        if proc.stdout.readline().startswith("real time: "):  # the line said before the clock starts
            break
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143 and "stopped by SIGTERM" in err and "Traceback" not in err, err
    record = json.loads((folder / "run.json").read_text())
    assert record["status"] == "incomplete" and record["stopped_by"] == "SIGTERM"
    assert len(pd.read_parquet(folder / "timeseries.parquet")) == record["completed_points"]


@pytest.mark.parametrize("mode", [[], ["--realtime"], ["--in-process"], ["--in-process", "--realtime"]],
                         ids=["child", "child real time", "in process", "in process real time"])
def test_a_signal_while_an_fmu_steps_stops_the_run_at_the_next_step(tmp_path, faulty, mode):
    """The faulty FMU sends its own process SIGTERM inside fmi2DoStep of step 2047 (t_fault = 0.5 s): the stop
    flag is set there, and the loop stops at communication point 2048, not at the end of a chunk."""
    out, record = run(tmp_path, faulty, 5, *mode, *(TOLERANT_PACING if "--realtime" in mode else []))
    assert out.returncode == 143 and "Traceback" not in out.stderr, out.stderr
    assert record["status"] == "incomplete" and record["stopped_by"] == "SIGTERM"
    assert record["completed_points"] == 2048 and "step 2048" in record["reason"]
    assert len(pd.read_parquet(tmp_path / "run" / "timeseries.parquet")) == 2048


@pytest.mark.parametrize("mode", [[], ["--in-process"]], ids=["child", "in process"])
def test_an_fmu_call_that_never_returns_after_a_stop_is_ended(tmp_path, faulty, mode):
    """The faulty FMU sends its process SIGTERM inside fmi2DoStep at t = 0.5 s and never returns: the stop flag
    cannot be seen. Its process is ended stop.STOP_GRACE_S after the stop (by the rths process, or, in process,
    by the alarm the stop armed) instead of running for ever."""
    assert f"every stop has a grace of {stop.STOP_GRACE_S} s" in (REPO / "docs" / "reliability.md").read_text()
    out, record = run(tmp_path, faulty, 8, *mode)
    assert "Traceback" not in out.stderr
    if mode:  # in process the process that hung is rths itself: SIGALRM ended it; rths recover says the rest
        assert out.returncode == -signal.SIGALRM and record["status"] == "running"
        return
    assert out.returncode == 143 and record["status"] == "incomplete" and record["stopped_by"] == "SIGTERM"
    assert f"the FMU process had not ended {stop.STOP_GRACE_S} s after the stop" in record["reason"]
    assert f"rths: the FMU process has not reached its next step since the stop; it is ended {stop.STOP_GRACE_S} s" \
        in out.stderr
    assert record["completed_points"] == 2047 and len(pd.read_parquet(tmp_path / "run" / "timeseries.parquet")) == 2047


def test_a_stopped_fmu_process_is_named_goes_on_after_sigcont_and_is_ended_after_a_stop(tmp_path):
    """SIGSTOP of the FMU process alone: rths says so and waits; SIGCONT, it goes on; stopped again and then
    Ctrl-C (SIGINT to rths), the stopped process is ended after the grace, and the results so far kept."""
    import os
    err = tmp_path / "stderr.txt"
    with open(err, "w") as stderr:
        proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "default.yaml"),
                                 "--out", str(tmp_path / "run"), "--quiet", "--no-plots", "--set", "stop_time=3600"],
                                cwd=REPO, stdout=subprocess.DEVNULL, stderr=stderr, text=True)
        try:
            def said(phrase, seconds=30):
                for _ in range(int(seconds / 0.1)):
                    if phrase in err.read_text():
                        return True
                    time.sleep(0.1)
                return False
            for _ in range(600):  # the FMU process, once it runs the loop (the log file grows)
                if children(proc.pid) and (tmp_path / "run" / recover.LOG_FILE).exists() and \
                        (tmp_path / "run" / recover.LOG_FILE).stat().st_size > 0:
                    break
                time.sleep(0.1)
            child = children(proc.pid)[0]
            os.kill(child, signal.SIGSTOP)
            assert said(f"rths: the FMU process (pid {child}) is stopped; the run goes on when it gets SIGCONT")
            size = (tmp_path / "run" / recover.LOG_FILE).stat().st_size
            os.kill(child, signal.SIGCONT)
            for _ in range(300):  # it goes on
                if (tmp_path / "run" / recover.LOG_FILE).stat().st_size > size:
                    break
                time.sleep(0.1)
            assert (tmp_path / "run" / recover.LOG_FILE).stat().st_size > size
            os.kill(child, signal.SIGSTOP)
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=60) == 130
        finally:  # a failed assertion leaves no process of a 3600 s run behind
            if proc.poll() is None:
                for pid in children(proc.pid):
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(pid, signal.SIGKILL)
                proc.kill()
    record = json.loads((tmp_path / "run" / "run.json").read_text())
    assert record["status"] == "incomplete" and record["stopped_by"] == "SIGINT"
    grace = stop.grace_seconds(load_scenario(REPO / "scenarios" / "default.yaml").system)
    assert f"had not ended {grace} s after the stop (a hung FMU call, or a stopped process)" in record["reason"]
    assert len(pd.read_parquet(tmp_path / "run" / "timeseries.parquet")) == record["completed_points"] > 0
    assert wait_gone(child, 1)


def test_the_child_never_outlives_its_parent_and_rths_recover_keeps_the_results(tmp_path):
    import numpy as np
    folder = tmp_path / "run"
    proc = start_run(folder)
    child = children(proc.pid)
    assert len(child) == 1
    proc.kill()  # SIGKILL: the parent cannot do anything about it
    proc.communicate(timeout=60)
    assert wait_gone(child[0])  # the kernel told the child, which stopped at its next step and left
    state = np.load(folder / "state.part.npy")
    assert state[1] == drivers.STOPPED and state[2] == signal.SIGUSR2  # stopped by stop.PARENT_DIED_SIGNAL
    assert json.loads((folder / "run.json").read_text())["status"] == "running"
    again = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "default.yaml"),
                            "--out", str(folder), "--quiet"], capture_output=True, text=True, cwd=REPO)
    assert again.returncode == 2 and f"rths recover {folder}" in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1
    recovered = subprocess.run([sys.executable, "-m", "orchestrator.cli", "recover", str(folder)],
                               capture_output=True, text=True, cwd=REPO)
    assert recovered.returncode == 0, recovered.stderr
    record = json.loads((folder / "run.json").read_text())
    assert record["status"] == "incomplete" and record["stopped_by"] == "parent died"
    assert "the rths process that started the run died" in record["reason"] and "rths recover" in record["reason"]
    saved = pd.read_parquet(folder / "timeseries.parquet")
    assert len(saved) == record["completed_points"] == state[0] > 0
    assert not list(folder.glob("*.part*"))
    # what was drained and what the ring still held: the first rows of a run that was not killed, bit for bit
    whole = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "default.yaml"),
                            "--out", str(tmp_path / "whole"), "--quiet", "--no-plots", "--in-process"],
                           capture_output=True, text=True, cwd=REPO)
    assert whole.returncode == 0, whole.stderr
    reference = pd.read_parquet(tmp_path / "whole" / "timeseries.parquet")
    assert len(reference) > len(saved) and saved.equals(reference.iloc[:len(saved)])
    twice = subprocess.run([sys.executable, "-m", "orchestrator.cli", "recover", str(folder)],
                           capture_output=True, text=True, cwd=REPO)
    assert twice.returncode == 2 and "no run to recover" in twice.stderr


def test_the_fmu_process_killed_with_sigkill_leaves_the_results_so_far_and_names_the_cause(tmp_path):
    """The kernel kills the FMU process (the OOM killer, kill -9): the rths process writes what was drained,
    run.json names the cause in stopped_by and the reason, exit code 1."""
    folder = tmp_path / "run"
    proc = start_run(folder)
    child = children(proc.pid)
    assert len(child) == 1
    os.kill(child[0], signal.SIGKILL)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1 and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and "the FMU process died (signal SIGKILL)" in err
    record = json.loads((folder / "run.json").read_text())
    assert record["status"] == "incomplete" and record["stopped_by"] == "fmu process died"
    assert "the FMU process died (signal SIGKILL)" in record["reason"]
    assert len(pd.read_parquet(folder / "timeseries.parquet")) == record["completed_points"] > 0
    assert not list(folder.glob("*.part*"))


def test_rths_recover_of_a_run_whose_saved_state_is_unreadable_keeps_what_was_drained(tmp_path):
    """Both processes killed, or the state cut short: recover from the rows the writer drained, in one go."""
    folder = tmp_path / "run"
    proc = start_run(folder)
    child = children(proc.pid)
    proc.kill()
    proc.communicate(timeout=60)
    assert wait_gone(child[0])
    (folder / "state.part.npy").write_bytes(b"\x93NUMPY garbage")
    recovered = subprocess.run([sys.executable, "-m", "orchestrator.cli", "recover", str(folder)],
                               capture_output=True, text=True, cwd=REPO)
    assert recovered.returncode == 0 and "Traceback" not in recovered.stderr, recovered.stderr
    record = json.loads((folder / "run.json").read_text())
    assert record["status"] == "incomplete" and record["stopped_by"] == "killed" and "saving no state" in record["reason"]
    assert len(pd.read_parquet(folder / "timeseries.parquet")) == record["completed_points"] > 0
    assert not list(folder.glob("*.part*"))


@pytest.mark.parametrize("isolate", [False, True], ids=["in process", "child"])
def test_a_stop_requested_on_the_state_block_ends_the_run(tmp_path, isolate):
    """What a monitor's Stop button does: stop.request_stop on the state block it handed to the run."""
    from orchestrator import recover, stop
    from orchestrator.runner import load_scenario, run_scenario
    state = recover.state_block()

    def progress(done, total):  # between chunks in process; every 50 ms from the parent of the child
        if done >= 1000:
            stop.request_stop(state[recover.OUTCOME_SLOTS:])
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", ["stop_time=20"])
    record, _ = run_scenario(scenario, tmp_path / "run", progress=progress, isolate=isolate, state=state)
    assert record["status"] == "incomplete" and record["stopped_by"] == "stop requested"
    assert 1000 <= record["completed_points"] < record["points"] and "stopped on request" in record["reason"]


def test_criteria_that_cannot_be_computed_say_why_and_the_results_stay(tmp_path, monkeypatch):
    from orchestrator.benchmark import criteria as j_criteria
    from orchestrator.runner import load_scenario, run_scenario

    def crash(*args, **kwargs):
        raise IndexError("index 3 is out of bounds")
    monkeypatch.setattr(j_criteria, "evaluate", crash)
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", ["stop_time=0.0625"])
    record, criteria = run_scenario(scenario, tmp_path / "run")
    assert criteria is None and record["status"] == "complete"
    saved = json.loads((tmp_path / "run" / "run.json").read_text())
    assert f"the criteria could not be computed from {saved['completed_points']} communication points (IndexError: " \
           "index 3 is out of bounds)" == saved["reason"]
    assert len(pd.read_parquet(tmp_path / "run" / "timeseries.parquet")) == record["points"]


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


def test_in_process_a_crashing_fmu_says_so_in_one_line_before_the_crash_goes_on(tmp_path, faulty):
    """No Python code runs after a SIGSEGV in process: the guard's C handler writes the one line, then the
    signal goes on (exit -11, a shell's 139); the line names the FMU, the signal and the points done (the
    model's y is its time: the drained log, recovered, says how many points there were at least)."""
    out, record = run(tmp_path, faulty, 2, "--in-process")  # t_fault: 0.5 s
    assert out.returncode == -signal.SIGSEGV and record["status"] == "running"
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rths: the FMU f ended the rths process"), out.stderr
    # t_fault = 0.5 s = 2048 tau: the step from point 2047 reaches it and crashes, 2047 points done
    assert "--in-process): SIGSEGV after 2047 communication points" in lines[0]
    assert f"rths recover {tmp_path / 'run'}" in lines[0]


@pytest.mark.parametrize("mode", [["--in-process"], []], ids=["in process", "child"])
def test_an_fmu_calling_exit_is_reported_as_the_fmu_ending_the_process_never_as_its_exit_code(tmp_path, faulty,
                                                                                               mode):
    """fault 7: exit(3) inside fmi2DoStep of step 2047 (2047 points done). In process the guard says so and rths exits 1 (never
    3, "comparison outside tolerance"); in the child the parent reports the child's exit code and keeps the
    results up to there."""
    out, record = run(tmp_path, faulty, 7, *mode)
    assert out.returncode == 1 and "Traceback" not in out.stderr, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    if mode:
        assert "ended the rths process, which ran the FMUs in process (--in-process): exit(3) after 2047" in lines[0]
        assert record["status"] == "running"  # nothing was written: rths recover keeps the drained rows
    else:
        assert "the FMU process died (exit code 3) after t = " in lines[0] and "(step 2047)" in lines[0]
        assert record["status"] == "incomplete" and record["completed_points"] == 2047
        assert len(pd.read_parquet(tmp_path / "run" / "timeseries.parquet")) == 2047
