"""The FMUs in a forked child process (the default of ``rths run``): an FMU that crashes the process leaves the
results so far, and the child never outlives the rths process that started it.

Parent and child share the state block (the loop's outcome and the stop path's control block) and the log,
in memory (``recover.shared_array``) or, for a log too big for memory, a memory-mapped file. The parent stops the child by setting the stop flag (its signal
handlers do, ``stop.python_signals_stop``); the child's signals set it too (``stop.signals_stop``), and the
kernel signals the child when the parent dies, even by SIGKILL, which stops it at its next step.
"""

from __future__ import annotations

import os
import pickle
import signal

import numpy as np

from . import recover, stop
from .master import RunResult, run
from .realtime import loop_cpu


def run_isolated(system, driver: str, progress, realtime, folder, block: np.ndarray, big: bool,
                 on_log=None, wiring=None) -> RunResult:
    """master.run in a forked child; big: the log is the memory-mapped ``folder / recover.LOG_FILE``;
    on_log(log): called with the shared log before the child starts (e.g. a monitor reading it)."""
    import multiprocessing as mp

    from .master import Wiring, load_fmus
    wiring = wiring or Wiring(system, load_fmus(system))
    shape = ((system.n_points - 1) // system.log_every + 1, len(wiring.fmu_log()))
    log = np.lib.format.open_memmap(folder / recover.LOG_FILE, mode="w+", dtype=np.float64, shape=shape) if big \
        else recover.shared_array(shape)
    outcome, control = block[:recover.OUTCOME_SLOTS], block[recover.OUTCOME_SLOTS:]
    if on_log:
        on_log(log)
    ctx = mp.get_context("fork")  # the child starts with this process's state: nothing to import again
    reader, writer = ctx.Pipe(duplex=False)
    parent = os.getpid()

    def child():
        for s in stop.STOP_SIGNALS:  # after the loop: ignored (the child only reports how the run ended)
            signal.signal(s, signal.SIG_IGN)
        with stop.signals_stop(control):  # before and during the loop: a stop lands at the next step
            stop.die_with_parent(parent)
            result = run(system, driver=driver, realtime=realtime, log_buffer=log, outcome=outcome, wiring=wiring,
                         control=control)
        result.signals, result.time = {}, None  # the parent reads the shared log
        if os.getppid() != parent:  # the parent is gone: what was computed goes to the folder, for rths recover
            recover.save_for_recovery(folder, block, log)
            os._exit(0)
        writer.send_bytes(pickle.dumps(result))
        os._exit(0)

    process = ctx.Process(target=child, daemon=True)
    process.start()
    writer.close()
    payload = None

    def receive():  # read as soon as the child writes: a full pipe would keep it from exiting
        nonlocal payload
        try:
            if payload is None and reader.poll():
                payload = reader.recv_bytes()
        except EOFError:  # the child died before it could say how it ended
            pass

    affinity = os.sched_getaffinity(0)
    others = affinity - {loop_cpu((realtime or {}).get("cpu"))}
    if realtime is not None and others:  # this process keeps off the paced child's CPU while it watches
        os.sched_setaffinity(0, others)
    try:
        while process.is_alive():
            receive()
            process.join(0.05)
            if progress:
                progress(int(outcome[0]), system.n_points)
    finally:
        os.sched_setaffinity(0, affinity)
    receive()
    if payload is not None:
        result = pickle.loads(payload)
        rebuilt = recover.rebuild_result(system, log, result.completed_points, result.reason, wiring)
        result.time, result.signals = rebuilt.time, rebuilt.signals
        return result
    completed = int(outcome[0])
    cause = (f"signal {signal.Signals(-process.exitcode).name}" if process.exitcode and process.exitcode < 0
             else f"exit code {process.exitcode}")
    return recover.rebuild_result(system, log, completed, f"the FMU process died ({cause}) after t = "
                                  f"{completed * system.tau:.6f} s (step {completed}); the results up to that "
                                  f"step are kept", wiring)
