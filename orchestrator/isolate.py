"""The FMUs in a forked child process (the default of ``rths run``): an FMU that crashes the process leaves the
results so far, and the child never outlives the rths process that started it.

Parent and child share the state block (the loop's outcome and the stop path's control block) and the log
ring (``log_ring.py``), in memory (``recover.shared_array``): the child's loop fills the ring, the parent
drains it to the log file in the results folder as it watches. The parent stops the child by setting the
stop flag (its signal handlers do, ``stop.python_signals_stop``); the child's signals set it too
(``stop.signals_stop``), and the kernel signals the child when the parent dies, even by SIGKILL, which stops
it at its next step and saves what the ring still holds.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import time

import numpy as np

from . import log_ring, recover, stop
from .fmu import FMUError
from .master import RunResult, run
from .realtime import loop_cpu


def run_isolated(system, driver: str, progress, realtime, folder, block: np.ndarray, on_log=None,
                 wiring=None) -> RunResult:
    """master.run in a forked child; the log is drained to ``folder / recover.LOG_FILE``; on_log(ring):
    called with the shared log ring before the child starts (e.g. a monitor reading it)."""
    import multiprocessing as mp

    from .master import Wiring, load_fmus
    wiring = wiring or Wiring(system, load_fmus(system))
    ring = recover.shared_array(log_ring.shape(system, len(wiring.log_columns())))
    outcome, control = block[:recover.OUTCOME_SLOTS], block[recover.OUTCOME_SLOTS:]
    outcome[:] = 0
    writer = log_ring.Writer(ring, outcome, control, system.log_every, folder / recover.LOG_FILE)
    if on_log:
        on_log(ring)
    ctx = mp.get_context("fork")  # the child starts with this process's state: nothing to import again
    reader, sender = ctx.Pipe(duplex=False)
    parent = os.getpid()

    def child():
        for s in stop.STOP_SIGNALS:  # after the loop: ignored (the child only reports how the run ended)
            signal.signal(s, signal.SIG_IGN)
        try:
            with stop.signals_stop(control):  # before and during the loop: a stop lands at the next step
                stop.die_with_parent(parent)
                result = run(system, driver=driver, realtime=realtime, ring=ring, outcome=outcome, wiring=wiring,
                             control=control)
        except FMUError as e:  # an FMU that refuses its parameters or its start: the parent reports it
            sender.send_bytes(pickle.dumps(FMUError(str(e))))
            os._exit(0)
        if os.getppid() != parent:  # the parent is gone: what was computed goes to the folder, for rths recover
            recover.save_for_recovery(folder, block, ring, system.log_every)
            os._exit(0)
        sender.send_bytes(pickle.dumps(result))
        os._exit(0)

    process = ctx.Process(target=child, daemon=True)
    process.start()
    sender.close()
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
    watch = _Watch(process, control, stop.grace_seconds(system))
    try:
        while process.is_alive():
            receive()
            writer.drain()
            process.join(log_ring.DRAIN_PERIOD_S)
            if progress:
                progress(int(outcome[0]), system.n_points)
            watch()
    finally:
        os.sched_setaffinity(0, affinity)
    receive()
    writer.drain()  # what the child logged after the last drain (the shared ring outlives it)
    log = writer.drained()
    writer.close()
    hung = watch.grace if watch.stop_seen is not None and payload is None else None
    return _result(system, payload, process.exitcode, log, outcome, writer.error, wiring, hung, control)


class _Watch:
    """The rths process's watch over the FMU process, between drains: it says once that the process is
    stopped (SIGSTOP: the run waits for SIGCONT), and ends it when it has not ended ``grace`` s after a stop
    (an FMU call that does not return never sees the stop flag)."""

    def __init__(self, process, control: np.ndarray, grace: int):
        self.process, self.control, self.grace = process, control, grace
        self.stop_seen, self.told, self.next_look = None, set(), 0.0

    def __call__(self) -> None:
        now = time.monotonic()
        if self.control[stop.STOP] and self.stop_seen is None:
            self.stop_seen = now
        waited = now - self.stop_seen if self.stop_seen is not None else 0.0
        if waited > 1.0:
            self._tell("hung", f"the FMU process has not reached its next step since the stop; it is ended "
                               f"{self.grace} s after it")
        if waited > self.grace and self.process.is_alive():
            self.process.kill()
            self.process.join()
        if now >= self.next_look:  # twice a second
            self.next_look = now + 0.5
            if _process_state(self.process.pid) in ("T", "t"):
                self._tell("stopped", f"the FMU process (pid {self.process.pid}) is stopped; the run goes on "
                                      f"when it gets SIGCONT (Ctrl-C ends the run)")

    def _tell(self, what: str, message: str) -> None:
        if what not in self.told:
            self.told.add(what)
            print(f"rths: {message}", file=sys.stderr, flush=True)


def _process_state(pid: int) -> str:
    """The state letter of /proc/PID/stat (R, S, D, T stopped, t traced, Z ...; '' if gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rpartition(")")[2].split()[0]
    except (OSError, IndexError):
        return ""


def _result(system, payload, exitcode, log, outcome, log_error: str, wiring, hung: int | None,
            control) -> RunResult:
    """What the child reported (or, if it died, what its outcome says), with the signals of the drained log;
    hung: the grace (s) of a child that had not ended its FMU calls after a stop, and was ended."""
    if payload is not None:
        result = pickle.loads(payload)
        if isinstance(result, FMUError):
            raise result
        if result.stopped_by == stop.cause_name(stop.LOG_FAILED):  # the child does not know the writer's error
            result.reason = log_ring.describe(stop.LOG_FAILED, result.completed_points, system.tau, 0, log_error)
        rebuilt = recover.rebuild_result(system, log, result.completed_points, result.reason, wiring)
        result.time, result.signals = rebuilt.time, rebuilt.signals
        return result
    completed = int(outcome[0])
    if hung is not None and exitcode in (-signal.SIGKILL, -signal.SIGALRM):
        code = int(control[stop.STOP])
        result = recover.rebuild_result(system, log, completed, f"{stop.describe(code, completed, system.tau)}; the FMU "
                                        f"process had not ended {hung} s after the stop (a hung FMU call, or a stopped "
                                        f"process) and was ended; the results up to that step are kept", wiring)
        result.stopped_by = stop.cause_name(code)
        return result
    cause = f"signal {signal.Signals(-exitcode).name}" if exitcode and exitcode < 0 else f"exit code {exitcode}"
    result = recover.rebuild_result(system, log, completed, f"the FMU process died ({cause}) after t = "
                                    f"{completed * system.tau:.6f} s (step {completed}); the results up to that "
                                    f"step are kept", wiring)
    result.stopped_by = FMU_PROCESS_DIED
    return result


FMU_PROCESS_DIED = "fmu process died"
