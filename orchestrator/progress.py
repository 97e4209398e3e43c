"""The progress display of ``rths run`` and ``rths sweep``: a bar on a terminal; elsewhere (a CI log, a file,
a pipe) one line each time another tenth is done, instead of a bar redrawn into the log."""

from __future__ import annotations

import contextlib
import sys
import threading
import time

STEPS_PER_LINE = 10  # lines per run when not on a terminal: one every 10 %
QUIET_AT_MOST_S = 60  # ... and one at least every minute of a long run (with the time left)
# FMU steps (doStep calls) of a run far beyond normal: the built-in scenarios make 6.6e4 to 1.5e6 (the
# default: 6 FMUs at 4096 Hz for 60 s); at a few microseconds a step, 1e8 is minutes, 1e9 an hour
LONG_RUN_FMU_STEPS = 10 ** 8


def steps_per_tau(rate: float, step: float | None, tau: float) -> float:
    """An FMU's doStep calls per communication step: its ``rate``, or tau / a ``step`` shorter than tau; one,
    an upper bound, for a step of tau or longer (it steps at most once a point)."""
    return rate if step is None or step >= tau else tau / step


def fmu_steps(system) -> dict[str, int]:
    """FMU -> its doStep calls over the run, as the size check counts them (scenario._sub_steps): the
    communication points times its steps per tau."""
    return {name: round(system.n_points * steps_per_tau(system.rates.get(name, 1), system.steps.get(name),
                                                         system.tau)) for name in system.fmus}


def long_run_notice(system) -> str | None:
    """One line, said before a run whose FMU steps are far beyond normal (``LONG_RUN_FMU_STEPS``): how many,
    and which FMU makes most of them; None for a run of normal size."""
    counts = fmu_steps(system)
    total = sum(counts.values())
    if total < LONG_RUN_FMU_STEPS:
        return None
    name = max(counts, key=counts.get)
    return (f"this run makes {_count(total)} FMU steps ({name}: {_count(counts[name])}, "
            f"{counts[name] / system.n_points:,.0f} per communication point), far more than a benchmark run (about "
            f"1e6): it may take minutes to hours; the progress shows the time left once the loop runs (Ctrl-C stops "
            f"it and keeps the results so far)")


def progress_display(label: str, unit: str = "step", delay: float = 2.0, stream=None):
    """update(done, total), to call as work completes; nothing is shown for the first ``delay`` seconds."""
    stream = stream or sys.stderr
    if stream.isatty():
        return _bar(label, unit, delay, stream)
    start, shown, said = time.monotonic(), 0, time.monotonic()

    def update(done: int, total: int) -> None:
        nonlocal shown, said
        tenth = STEPS_PER_LINE * done // max(total, 1)
        elapsed = time.monotonic() - start
        if (tenth > shown or time.monotonic() - said >= QUIET_AT_MOST_S and done < total) and elapsed >= delay:
            shown, said = tenth, time.monotonic()
            left = f", about {_duration(elapsed * (total - done) / done)} left" if 0 < done < total else ""
            print(f"{label}: {100 * done // max(total, 1)} % ({done} of {total} {unit}s{left})", file=stream,
                  flush=True)

    return update


def say_later(what: str, delay: float = 2.0, stream=None):
    """On a terminal: say what rths is doing once it has taken ``delay`` seconds (a long load or preparation is
    not a silent terminal); elsewhere nothing (a log keeps only what it needs). Returns the call that cancels."""
    stream = stream or sys.stderr
    if not stream.isatty():
        return lambda: None
    timer = threading.Timer(delay, lambda: print(f"rths: {what} ...", file=stream, flush=True))
    timer.daemon = True
    timer.start()
    return timer.cancel


@contextlib.contextmanager
def saying(what: str, delay: float = 2.0, stream=None):
    """say_later while inside."""
    cancel = say_later(what, delay, stream)
    try:
        yield
    finally:
        cancel()


def _count(n: float) -> str:
    return f"{n:.3g}".replace("e+0", "e").replace("e+", "e")


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def _bar(label: str, unit: str, delay: float, stream):
    from tqdm import tqdm
    bar = None
    preparing = say_later(f"{label}: preparing the run (the FMUs, the excitations, the compiled loop)", delay,
                          stream) if unit == "step" else lambda: None  # until the first update: the FMUs step

    def update(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            preparing()
            bar = tqdm(total=total, desc=label, unit=unit, unit_scale=unit == "step", delay=delay,
                       leave=unit != "step", file=stream)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update
