"""Signals to rths sweep (issue #12): SIGINT, SIGTERM and SIGHUP, to the rths process or to its whole process
group, stop it as they stop rths run (exit 130 / 143 / 129, one line): the runs in progress stop at their next
step and keep their results, the runs not started are not started, the table keeps every run that finished.
SIGKILL: the workers stop their runs and leave. No process is left running (/proc, as seen before the signal)."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import REPO

LONG = "benchmark: {excitation: chirp_0.1_40}\nscenario: {stop_time: 60, output: {plots: false}}\nmatrix: {case: %s}\n"


def descendants(pid: int) -> list[int]:
    """Every process below pid, from /proc (children of each of its threads, then theirs)."""
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            tasks = os.listdir(f"/proc/{p}/task")
        except OSError:
            continue
        for t in tasks:
            try:
                kids = [int(c) for c in open(f"/proc/{p}/task/{t}/children").read().split()]
            except OSError:
                kids = []
            found += kids
            todo += kids
    return found


def gone(pid: int, seconds: float = 60) -> bool:
    for _ in range(int(seconds / 0.05)):
        try:
            if open(f"/proc/{pid}/stat").read().split()[2] == "Z":  # a zombie is gone too
                return True
        except OSError:
            return True
        time.sleep(0.05)
    return False


def status(folder) -> str | None:
    try:
        return json.loads((folder / "run.json").read_text())["status"]
    except (OSError, ValueError, KeyError):
        return None


def sweep_running(tmp_path, cases="[1, 2, 3, 4]"):
    """rths sweep --jobs 2 of 60 s runs, in its own session, once both workers are inside a run; case 1 was
    finished beforehand (a short run in the same folder: the long sweep does not run it again)."""
    out = tmp_path / "out"
    (tmp_path / "short.yaml").write_text(LONG.replace("stop_time: 60", "stop_time: 0.25") % "[1]")
    (tmp_path / "long.yaml").write_text(LONG % cases)
    first = subprocess.run([sys.executable, "-m", "orchestrator.cli", "sweep", str(tmp_path / "short.yaml"),
                            "--out", str(out), "--quiet"], cwd=REPO, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "sweep", str(tmp_path / "long.yaml"), "--out",
                             str(out), "--jobs", "2", "--quiet"], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    for _ in range(2400):
        if sum(status(f) == "running" for f in out.glob("run-*")) == 2:
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    time.sleep(0.3)
    return proc, out, descendants(proc.pid)


def table(out) -> dict[str, dict]:
    with open(out / "criteria.csv", newline="") as f:
        return {row["case"]: row for row in csv.DictReader(f)}


@pytest.mark.parametrize("sig, code, reason, whole_group", [
    (signal.SIGTERM, 143, "stopped by SIGTERM", False),
    (signal.SIGHUP, 129, "stopped by SIGHUP", True),
    (signal.SIGINT, 130, "interrupted (Ctrl-C)", False),
], ids=["SIGTERM to the process", "SIGHUP to the process group", "SIGINT to the process"])
def test_a_signal_stops_a_sweep_as_it_stops_a_run(tmp_path, sig, code, reason, whole_group):
    proc, out, workers = sweep_running(tmp_path)
    assert len(workers) >= 2
    (os.killpg if whole_group else os.kill)(proc.pid, sig)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == code and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1 and str(out / "criteria.csv") in err
    assert all(gone(w) for w in workers)  # nothing left running
    rows = table(out)
    assert rows["1"]["status"] == "complete" and rows["1"]["J2"] != ""  # finished before: kept
    stopped = [case for case, row in rows.items() if case != "1"]
    assert len(stopped) == 2 and len(rows) == 3  # the two in progress; the fourth never started
    for case in stopped:
        assert rows[case]["status"] == "incomplete" and reason in rows[case]["reason"]
    records = [json.loads(f.read_text()) for f in out.glob("run-*/run.json")]
    assert sorted(r["status"] for r in records) == ["complete", "incomplete", "incomplete"]
    assert all(r["stopped_by"] == sig.name for r in records if r["status"] == "incomplete")
    assert not list(out.glob("**/*.part*"))


def test_a_killed_sweep_leaves_no_worker_and_the_runs_in_progress_keep_their_results(tmp_path):
    proc, out, workers = sweep_running(tmp_path)
    proc.kill()
    proc.communicate(timeout=60)
    assert all(gone(w) for w in workers)  # the kernel told the workers (stop.PARENT_DIED_SIGNAL)
    records = [json.loads(f.read_text()) for f in out.glob("run-*/run.json")]
    stopped = [r for r in records if r["status"] != "complete"]
    assert len(stopped) == 2
    for r in stopped:
        assert r["status"] == "incomplete" and r["stopped_by"] == "parent died" and 0 < r["completed_points"]
