"""What a killed run leaves in its folder, and turning it into results.

The log is drained to ``log.part.f64`` in the results folder as the run goes (``log_ring.py``). In the
default child process, the log ring and the state (the loop's outcome and the stop path's control block)
live in memory shared by the rths process and the FMU process. If the rths process is killed (SIGKILL, a
closed terminal), the kernel tells the FMU process, which stops at its next step, appends what the ring
still holds to the log file and saves the state, ``state.part.npy``; ``rths recover DIR`` (or the next
``rths run`` on that folder, which says so) turns them into the results of an incomplete run.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from . import drivers, log_ring, stop

LOG_FILE, STATE_FILE = "log.part.f64", "state.part.npy"
OUTCOME_SLOTS = drivers.OUTCOME_SLOTS  # the state: outcome (drivers.py) then the control block (stop.py)


class RecoverError(ValueError):
    """The folder holds nothing to recover; the message says why."""


def shared_array(shape, dtype=np.float64) -> np.ndarray:
    """Zeros in anonymous memory shared with the child processes forked afterwards."""
    import mmap
    n = int(np.prod(shape)) * np.dtype(dtype).itemsize
    return np.frombuffer(mmap.mmap(-1, max(n, 1)), dtype=dtype, count=int(np.prod(shape))).reshape(shape)


def state_block() -> np.ndarray:
    """Outcome and control block, shared with the FMU process: a monitor holding it may stop the run
    (``stop.request_stop(block[OUTCOME_SLOTS:])``)."""
    return shared_array((OUTCOME_SLOTS + stop.CONTROL_SLOTS,), np.int64)


def save_for_recovery(folder: Path, block: np.ndarray, ring: np.ndarray, every: int) -> None:
    """In the FMU process whose parent (the log's writer) died: what rths recover needs, into the folder."""
    log_ring.save_undrained(folder / LOG_FILE, ring, block[:OUTCOME_SLOTS], every)
    np.save(folder / STATE_FILE, block)


def remove_parts(folder: Path) -> None:
    for name in (LOG_FILE, STATE_FILE):
        (folder / name).unlink(missing_ok=True)


def alive(pid) -> bool:
    if not isinstance(pid, int) or pid <= 0 or pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
        return True
    except ProcessLookupError:
        return False
    except PermissionError:
        return True


def _record(folder: Path) -> dict | None:
    try:
        record = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def running_record(folder: Path) -> dict | None:
    record = _record(folder)
    return record if record and record.get("status") == "running" else None


def recoverable_record(folder: Path) -> dict | None:
    """run.json of a run whose log waits for rths recover, or None: "running" (its rths process was killed),
    or "incomplete" with the log kept (its results could not be written: a full disk; or rths failed)."""
    record = _record(folder)
    if record is None:
        return None
    status = record.get("status")
    return record if status == "running" or status == "incomplete" and (folder / LOG_FILE).exists() else None


def leftover(folder: Path) -> str | None:
    """Why a new run must not start in this folder, or None: a run in progress, or a log left for rths recover."""
    record = recoverable_record(folder)
    if record is None:
        return None
    if alive(record.get("pid")):
        return f"{folder}: a run is in progress in this folder (process {record['pid']}); use another --out"
    if (folder / LOG_FILE).exists():
        what = "was killed" if record["status"] == "running" else "could not write its results"
        return (f"{folder}: holds the log of a run whose rths process {what}; `rths recover {folder}` turns it "
                f"into results (or remove the folder)")
    return None


def rebuild_result(system, log: np.ndarray | None, completed: int, reason: str, wiring=None):
    """The run's result from its drained log (memory-mapped): the rows of the communication points that
    completed."""
    from .master import RunResult, Wiring, load_fmus
    wiring = wiring or Wiring(system, load_fmus(system))
    log = np.zeros((0, len(wiring.log_columns()))) if log is None else log  # the loop never started
    time, signals = log_ring.signals(system, wiring, log, completed)
    return RunResult(time=time, signals=signals, completed_points=completed, status="incomplete", reason=reason,
                     coupling=wiring.describe())


def reason_from_state(block: np.ndarray, tau: float) -> str:
    """Why the killed run's loop ended, from its state."""
    outcome = block[:OUTCOME_SLOTS]
    k = int(outcome[0])
    if outcome[1] == drivers.STOPPED:
        return stop.describe(int(outcome[2]), k, tau)
    if outcome[1] == drivers.DONE and k > 0:
        return f"the run ended at t = {k * tau:.6f} s (step {k}) but its results could not be written then"
    return f"the rths process was killed; the FMU process stopped at t = {k * tau:.6f} s (step {k})"
