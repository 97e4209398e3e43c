"""The one stop path: a stop flag in a shared control block that the loop checks at every communication point.

Every cause of a stop writes its code into ``control[STOP]`` (the first cause wins): a signal (its number:
SIGINT, SIGTERM, SIGHUP, and ``PARENT_DIED_SIGNAL``, which the kernel sends a child process whose parent
died), lost real time (``LOST_MISSES``, ``LOST_LATENESS``, set by the pacing), or anyone holding the block
(``request_stop``: a monitor's Stop button). The loop then stops at the next communication point and the same
sequence follows whatever the cause: the plant's safe ramp (``safe_stop.ramp``, called by the master after the
loop: bring the actuator to rest before fmi2Terminate), terminate, write results.

Signals reach the flag through a compiled C signal handler, so a stop lands at the next step even while the
compiled loop runs (a Python handler would only run when the loop returns): ``_stop_handler.py``.
"""

from __future__ import annotations

import contextlib
import ctypes
import signal

import numpy as np

# control block layout (int64 slots); the pacing's slots are in realtime.py
STOP = 0
CONTROL_SLOTS = 32
PARENT_DIED_SIGNAL = signal.SIGUSR2
LOST_MISSES, LOST_LATENESS, REQUESTED, OPERATOR = 1001, 1002, 1003, 1004  # OPERATOR: the monitor's Stop
LOG_BEHIND, LOG_FAILED = 1005, 1006  # the log writer fell a whole ring behind (paced) / could not write (log_ring.py)
EXCITATIONS_BEHIND = 1007  # the excitation feeder fell a whole window behind (paced) or failed (excitation_window.py)
LOST = (LOST_MISSES, LOST_LATENESS)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, PARENT_DIED_SIGNAL)
STOP_GRACE_S = 10  # after a stop, the FMUs' calls have this long (and the safe ramp its own time) to return
EXIT_CODES = {"SIGINT": 130, "SIGTERM": 143, "SIGHUP": 129,  # 128 + the signal, as a shell reports it
              "operator": 130}  # the monitor's Stop button: as Ctrl-C


def new_control(buffer=None) -> np.ndarray:
    """A control block, in ``buffer`` (e.g. shared or memory-mapped) or private memory."""
    control = np.zeros(CONTROL_SLOTS, dtype=np.int64) if buffer is None else buffer
    control[:] = 0
    return control


def request_stop(control: np.ndarray, cause: int = REQUESTED) -> None:
    """Stop the run that uses this block at its next communication point (e.g. a monitor's Stop button)."""
    if control[STOP] == 0:
        control[STOP] = cause


def cause_name(code: int) -> str:
    if code == PARENT_DIED_SIGNAL:
        return "parent died"
    if 0 < code < 100:
        return signal.Signals(code).name
    return {LOST_MISSES: "real time lost", LOST_LATENESS: "real time lost", REQUESTED: "stop requested", OPERATOR: "operator",
            LOG_BEHIND: "log writer behind", LOG_FAILED: "log not written",
            EXCITATIONS_BEHIND: "excitations behind"}.get(
        code, f"cause {code}")


def describe(code: int, k: int, tau: float) -> str:
    """The reason recorded in run.json for a stop with this code at communication point k (real time lost:
    ``realtime.describe_loss``)."""
    where = f"at t = {k * tau:.6f} s, step {k}"
    if code == signal.SIGINT:
        return f"interrupted (Ctrl-C) {where}"
    if code == PARENT_DIED_SIGNAL:
        return f"the rths process that started the run died; the FMUs stopped {where}"
    if code in (signal.SIGTERM, signal.SIGHUP):
        return f"stopped by {signal.Signals(code).name} {where}"
    if code == OPERATOR:
        return f"interrupted by the operator (the monitor's Stop button) {where}"
    if code == REQUESTED:
        return f"stopped on request {where}"
    return f"stopped ({cause_name(code)}) {where}"


_libc = ctypes.CDLL(None, use_errno=True)
_libc.signal.restype = ctypes.c_void_p
_libc.signal.argtypes = [ctypes.c_int, ctypes.c_void_p]


@contextlib.contextmanager
def _handlers(signals, install):
    """install(s) for each signal; on exit the Python-level handlers are back (``signal.signal`` reinstalls
    Python's own C handler). Outside the main thread, where Python cannot set handlers, it does nothing."""
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in signals}
    for s in signals:
        install(s)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)


def load_handler() -> None:
    """Load the compiled handler now (a forked FMU process inherits it: its loop starts sooner)."""
    from . import _stop_handler  # noqa: F401


@contextlib.contextmanager
def signals_stop(control: np.ndarray, signals=STOP_SIGNALS):
    """While inside: these signals set the stop flag of ``control`` from C, at any moment (the compiled
    loop sees it at its next step)."""
    from . import _stop_handler
    _stop_handler.slot.value = control.ctypes.data
    try:
        with _handlers(signals, lambda s: _libc.signal(s, _stop_handler.handler.address)):
            yield control
    finally:
        _stop_handler.slot.value = 0


def grace_seconds(system) -> int:
    """How long after a stop the FMUs' process may take to end its calls: STOP_GRACE_S and the safe ramp."""
    ramp = system.safe_stop.time if system.safe_stop and system.safe_stop.ramp != "none" else 0.0
    return STOP_GRACE_S + int(np.ceil(ramp))


@contextlib.contextmanager
def fmu_calls_end_after_a_stop(seconds: int):
    """While inside, in the process that calls the FMUs: the first stop signal also arms alarm(seconds). An FMU
    call that does not return (a hung fmi2DoStep never sees the stop flag) then ends the process by SIGALRM
    rather than leaving it running, e.g. after the rths process died."""
    from . import _stop_handler
    _stop_handler.alarm_seconds.value = seconds
    try:
        yield
    finally:
        _stop_handler.alarm_seconds.value = 0
        signal.alarm(0)


def die_with_parent(parent_pid: int) -> None:
    """In a child process: the kernel sends PARENT_DIED_SIGNAL when the parent dies (even by SIGKILL)."""
    PR_SET_PDEATHSIG = 1
    _libc.prctl(PR_SET_PDEATHSIG, int(PARENT_DIED_SIGNAL), 0, 0, 0)
    import os
    if os.getppid() != parent_pid:  # it died before the request took effect
        signal.raise_signal(PARENT_DIED_SIGNAL)


@contextlib.contextmanager
def python_signals_stop(control: np.ndarray, signals=(signal.SIGINT, signal.SIGTERM, signal.SIGHUP)):
    """While inside, outside the compiled loop: these signals set the stop flag too (the loop, when it runs or
    starts, stops at its next communication point), instead of killing the process or raising
    KeyboardInterrupt."""
    def request(signum, frame):
        request_stop(control, signum)
    with _handlers(signals, lambda s: signal.signal(s, request)):
        yield control


class Stopped(KeyboardInterrupt):
    """SIGTERM or SIGHUP outside a run (loading, building, a sweep waiting for its runs): rths ends as on
    Ctrl-C, with the signal's exit code (``EXIT_CODES``)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signal_name = signal.Signals(signum).name


def signal_name(interrupt: KeyboardInterrupt) -> str:
    """The signal that ended rths: SIGINT for a plain KeyboardInterrupt (Ctrl-C)."""
    return getattr(interrupt, "signal_name", "SIGINT")


def interrupted(interrupt: KeyboardInterrupt) -> str:
    """What the command line says of it: "interrupted" (Ctrl-C) or "stopped by SIGTERM"."""
    name = signal_name(interrupt)
    return "interrupted" if name == "SIGINT" else f"stopped by {name}"


@contextlib.contextmanager
def interrupting_signals():
    """While inside, outside the runs (whose own handlers take over): SIGTERM and SIGHUP raise ``Stopped``,
    as SIGINT raises KeyboardInterrupt, instead of killing the process where it stands."""
    def interrupt(signum, frame):
        raise Stopped(signum)
    handlers = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: interrupt, signal.SIGHUP: interrupt}
    with _handlers(handlers, lambda s: signal.signal(s, handlers[s])):
        yield


def ignore_signals(signals=(signal.SIGINT, signal.SIGTERM, signal.SIGHUP)) -> None:
    """From now on these signals stop nothing (a run that has completed: its results and exit code stand)."""
    import threading
    if threading.current_thread() is threading.main_thread():
        for s in signals:
            signal.signal(s, signal.SIG_IGN)
