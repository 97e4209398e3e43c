"""The progress display of ``rths run`` and ``rths sweep``: a bar on a terminal; elsewhere (a CI log, a file,
a pipe) one line each time another tenth is done, instead of a bar redrawn into the log."""

from __future__ import annotations

import sys
import time

STEPS_PER_LINE = 10  # lines per run when not on a terminal: one every 10 %


def progress_display(label: str, unit: str = "step", delay: float = 2.0, stream=None):
    """update(done, total), to call as work completes; nothing is shown for the first ``delay`` seconds."""
    stream = stream or sys.stderr
    if stream.isatty():
        return _bar(label, unit, delay, stream)
    start, shown = time.monotonic(), 0

    def update(done: int, total: int) -> None:
        nonlocal shown
        tenth = STEPS_PER_LINE * done // max(total, 1)
        if tenth > shown and time.monotonic() - start >= delay:
            shown = tenth
            print(f"{label}: {100 * done // max(total, 1)} % ({done} of {total} {unit}s)", file=stream, flush=True)

    return update


def _bar(label: str, unit: str, delay: float, stream):
    from tqdm import tqdm
    bar = None

    def update(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, desc=label, unit=unit, unit_scale=unit == "step", delay=delay,
                       leave=unit != "step", file=stream)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update
