"""What a run leaves in its folder while it runs, and turning it into results when the rths process was killed.

A run whose log is memory-mapped (the default child process, or a long run) keeps two files in its results
folder until its results are written: ``log.part.npy`` (the logged signals, row by row) and ``state.part.npy``
(the loop's outcome and the stop path's control block, current at every step). If the rths process itself is
killed (SIGKILL, a power cut of the terminal), the FMU process stops within a step and both files stay;
``rths recover DIR`` turns them into the results of an incomplete run.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from . import drivers, stop

LOG_FILE, STATE_FILE = "log.part.npy", "state.part.npy"
OUTCOME_SLOTS = 4  # the state: outcome (drivers.py) then the control block (stop.py)


class RecoverError(ValueError):
    """The folder holds nothing to recover; the message says why."""


def state_block(folder: Path | None) -> np.ndarray:
    """Outcome and control block: memory-mapped in the folder (shared with the FMU process, kept if this
    process dies), or private memory without a folder."""
    shape = (OUTCOME_SLOTS + stop.CONTROL_SLOTS,)
    if folder is None:
        return np.zeros(shape, dtype=np.int64)
    block = np.lib.format.open_memmap(folder / STATE_FILE, mode="w+", dtype=np.int64, shape=shape)
    block[:] = 0
    return block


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


def running_record(folder: Path) -> dict | None:
    try:
        record = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and record.get("status") == "running" else None


def leftover(folder: Path) -> str | None:
    """Why a new run must not start in this folder, or None: a run in progress, or a killed run's log."""
    record = running_record(folder)
    if record is None:
        return None
    if alive(record.get("pid")):
        return f"{folder}: a run is in progress in this folder (process {record['pid']}); use another --out"
    if (folder / LOG_FILE).exists() and (folder / STATE_FILE).exists():
        return (f"{folder}: holds the log of a run whose rths process was killed; `rths recover {folder}` turns it "
                f"into results (or remove the folder)")
    return None


def rebuild_result(system, log: np.ndarray | None, completed: int, reason: str):
    """The run's result from its memory-mapped log: the rows of the communication points that completed (each
    is logged before its step), and the logged excitations (known up front)."""
    from .master import RunResult, Wiring, load_fmus
    wiring = Wiring(system, load_fmus(system))
    log = np.zeros((0, len(wiring.fmu_log()))) if log is None else log  # the loop never started
    rows = min(len(log), (completed + system.log_every - 1) // system.log_every)
    columns = {ref: log[:rows, j] for j, ref in enumerate(wiring.fmu_log())}
    signals = {ref: columns[ref] if ref in columns else system.excitations[ref][0][::system.log_every][:rows]
               for ref in system.log}
    return RunResult(time=np.arange(rows) * system.log_every * system.tau, signals=signals,
                     completed_points=completed, status="incomplete", reason=reason,
                     coupling=[{"from": r["source"], "to": r["target"], "coupling": r["coupling"], "order": r["order"]}
                               for r in wiring.order])


def reason_from_state(block: np.ndarray, tau: float) -> str:
    """Why the killed run's loop ended, from its state."""
    outcome = block[:OUTCOME_SLOTS]
    k = int(outcome[0])
    if outcome[1] == drivers.STOPPED:
        return stop.describe(int(outcome[2]), k, tau)
    return f"the rths process was killed; the FMU process stopped at t = {k * tau:.6f} s (step {k})"
