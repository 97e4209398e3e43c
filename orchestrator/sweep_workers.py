"""The worker processes of a sweep (and of ``rths map``): the stop path of ``rths run`` (``stop.py``) for a pool.

SIGINT, SIGTERM or SIGHUP to the sweep (to the rths process or to its whole process group) stops it as it stops
a run: the sweep's stop flag is set, the runs not started are cancelled, the signal is passed on to every
worker, whose run in progress stops at its next step and keeps its results so far (``rths run``'s own
handling), the tables keep every run that finished, and rths exits 130 / 143 / 129 (``stop.Stopped``).
An idle worker ignores the signals: the sweep decides.

A worker never outlives the sweep: the kernel sends it ``stop.PARENT_DIED_SIGNAL`` when the rths process dies,
even by SIGKILL. Idle, it dies of it; in a run, the run stops at its next step, writes what it has and the
worker leaves. (A dask LocalCluster's workers watch their parent themselves: distributed's process.py.)
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np

from . import recover, stop
from .errors import ScenarioError

POLL_S = 0.25  # how often the waiting sweep looks at its stop flag
NOT_RUN = "not run"  # a run that the stop reached before it started: no row

_sweep_control: np.ndarray | None = None  # in a worker: the sweep's stop flag (shared memory)
_sweep_pid = 0


def _worker_started(sweep_pid: int, sweep_control: np.ndarray) -> None:
    global _sweep_control, _sweep_pid
    _sweep_control, _sweep_pid = sweep_control, sweep_pid
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # between runs: the sweep decides
        signal.signal(s, signal.SIG_IGN)
    signal.signal(stop.PARENT_DIED_SIGNAL, signal.SIG_DFL)  # idle when the sweep dies: die with it
    stop.die_with_parent(sweep_pid)


def run_one(scenario: dict, folder: str) -> tuple[str, dict | None, str]:
    """In a worker process: (status, criteria, reason) of one run; a stop signal that arrives while the run
    loads or runs stops it as it stops ``rths run``."""
    from .runner import load_scenario, run_scenario
    block = recover.state_block()
    control = block[recover.OUTCOME_SLOTS:]
    # handlers first, then the sweep's flag: a stop the flag does not show yet reaches the handlers
    with stop.python_signals_stop(control, (*stop.STOP_SIGNALS,)):
        try:
            if _sweep_control is not None and _sweep_control[stop.STOP]:
                return NOT_RUN, None, ""
            loaded = load_scenario(scenario)
            loaded.output["plots"] = False
            record, criteria = run_scenario(loaded, Path(folder), state=block)
            result = record["status"], dict(criteria or {}, validity=record["validity"]), record.get("reason", "")
        except ScenarioError as e:
            result = "invalid", None, "; ".join(e.problems)
    if _sweep_pid and os.getppid() != _sweep_pid:  # the sweep died meanwhile: the results are written, leave
        os._exit(0)
    return result


def run_on_pool(tasks: dict, jobs: int, finish, control: np.ndarray) -> None:
    """tasks: index -> (scenario, folder), run on ``jobs`` worker processes; finish(i, status, criteria,
    reason) as each ends. A stop (``control[stop.STOP]``, set by the sweep's signal handlers) cancels what has
    not started, passes the signal on to the workers, waits for the runs in progress, and raises
    ``stop.Stopped`` (KeyboardInterrupt for SIGINT)."""
    context = mp.get_context("fork")  # the workers start with the sweep's state, its shared stop flag included
    with ProcessPoolExecutor(max_workers=min(jobs, max(1, len(tasks))), mp_context=context,
                             initializer=_worker_started, initargs=(os.getpid(), control)) as pool:
        futures = {pool.submit(run_one, *task): i for i, task in tasks.items()}
        passed_on = False
        while futures:
            done, _ = wait(futures, timeout=POLL_S, return_when=FIRST_COMPLETED)
            if control[stop.STOP] and not passed_on:
                passed_on = True
                for future in futures:
                    future.cancel()
                for worker in mp.active_children():  # this process's children: the pool's workers
                    os.kill(worker.pid, int(control[stop.STOP]))
            for future in done:
                i = futures.pop(future)
                if future.cancelled():
                    continue
                try:
                    result = future.result()
                except Exception as e:  # a worker that died: the run is recorded as failed, the sweep goes on
                    result = "failed", None, f"worker failed: {e}"
                if result[0] != NOT_RUN:
                    finish(i, *result)
    raise_if_stopped(control)


def raise_if_stopped(control: np.ndarray) -> None:
    code = int(control[stop.STOP])
    if code == signal.SIGINT:
        raise KeyboardInterrupt
    if code:
        raise stop.Stopped(code)


def sweep_control() -> np.ndarray:
    """The sweep's stop flag, in memory its forked workers share."""
    return recover.shared_array((stop.CONTROL_SLOTS,), np.int64)
