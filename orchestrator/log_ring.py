"""The one log: a bounded ring the loop fills, drained to a file on disk as the run goes.

The loop (``drivers._loop``) writes the row of communication point k (every ``every``-th point) into slot
row % R of a ring of R rows and publishes the points it has done in ``outcome[0]``; a writer copies the
finished rows to the log file with plain writes and publishes how many it has drained in
``outcome[drivers.DRAINED]``. The loop never overwrites a row that is not drained: at a full ring an unpaced
loop returns and the master waits for the writer before it calls the loop again at the same point; a paced
loop stops through the stop path (``stop.LOG_BEHIND``; with R worth seconds it never should).

The ring is anonymous memory (shared with the forked FMU process; the writer runs in the rths process, or
in a thread for a run in process): the loop's memory is never file-backed, its size does not grow with the
run, and it is what the pacing faults in and locks before the clock. The log file holds the rows as raw
float64 (row after row, the columns of ``wiring.log_columns()``: every logged signal, excitations included);
the results are read from it memory-mapped, read-only. The live monitor reads the ring (``monitor/feed.py``).
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from . import drivers, rings, stop
from .periodic import periodic

RING_SECONDS = 16.0         # the ring holds this much of the log: the writer may stall that long (the monitor shows 10 s)
RING_MAX_BYTES = 32 << 20   # ... but no more memory than this (a log of many signals holds fewer seconds)
DRAIN_PERIOD_S = 0.01       # the writer drains this often (and at once when the loop waits for it)


def ring_rows(n_rows: int, n_columns: int, log_dt: float) -> int:
    """R: a power of two, RING_SECONDS at the log's rate (log_dt s per row), at most RING_MAX_BYTES, no more
    rows than the run logs (rounded up to a power of two)."""
    wanted = max(1, min(n_rows, math.ceil(RING_SECONDS / log_dt)))
    rows = 1 << (wanted - 1).bit_length()
    while rows > 1 and rows * n_columns * 8 > RING_MAX_BYTES:
        rows //= 2
    return rows


def shape(system, n_columns: int) -> tuple[int, int]:
    """The ring's (rows, columns) for this system's log."""
    n_rows = (system.n_points - 1) // system.log_every + 1
    return ring_rows(n_rows, n_columns, system.tau * system.log_every), n_columns


def rows_done(outcome: np.ndarray, every: int) -> int:
    """Rows of the communication points that completed (each is logged before its step)."""
    return (int(outcome[0]) + every - 1) // every


def describe(code: int, k: int, tau: float, ring_rows_: int, error: str = "") -> str:
    where = f"at t = {k * tau:.6f} s (step {k})"
    if code == stop.LOG_BEHIND:
        return f"the log writer fell behind by {ring_rows_} rows (the whole log ring) {where}"
    return f"the log could not be written to disk ({error or 'write failed'}) {where}"


class Writer:
    """Drains the ring into the log file (``path``; None: a temporary file, gone when closed). ``drain`` is
    called by the rths process as it watches the forked FMU process, or by ``in_thread`` for a run in
    process. A write that fails (a full disk) stops the run through the stop path (``stop.LOG_FAILED``)."""

    def __init__(self, ring: np.ndarray, outcome: np.ndarray, control: np.ndarray, every: int,
                 path: Path | None = None):
        self.ring, self.outcome, self.control, self.every = ring, outcome, control, every
        self.file = open(path, "w+b") if path else tempfile.TemporaryFile(prefix="rths-log-")
        self.error = ""
        self.wake = threading.Event()
        self._lock = threading.Lock()

    def drain(self) -> None:
        """Write the rows the loop has finished since the last drain, then publish them as drained."""
        with self._lock:
            if self.error:
                return
            drained = int(self.outcome[drivers.DRAINED])
            try:
                for rows in rings.pending(self.ring, drained, rows_done(self.outcome, self.every)):
                    _write_all(self.file.fileno(), rows)
                    drained += len(rows)
                    self.outcome[drivers.DRAINED] = drained  # after the write: the loop may reuse the slots
            except Exception as e:  # a full disk (OSError), or any failure: the run stops, nothing hangs on it
                self.error = (e.strerror or str(e)) if isinstance(e, OSError) else f"{type(e).__name__}: {e}"
                stop.request_stop(self.control, stop.LOG_FAILED)

    @contextlib.contextmanager
    def in_thread(self):
        """Drain from a thread while the body runs (the loop releases the GIL: numba's nogil), then once more."""
        with periodic(self.drain, DRAIN_PERIOD_S, "rths log writer", self.wake):
            yield self
        self.drain()

    def drained(self) -> np.ndarray:
        """The rows drained so far, memory-mapped read-only from the log file."""
        rows, columns = int(self.outcome[drivers.DRAINED]), self.ring.shape[1]
        if rows == 0 or columns == 0:
            return np.zeros((rows, columns))
        return np.memmap(self.file, dtype=np.float64, mode="r", shape=(rows, columns))

    def close(self) -> None:
        self.file.close()


def _write_all(fd: int, rows: np.ndarray) -> None:
    if rows.size == 0:  # a run that logs no signal: rows of no column
        return
    view = memoryview(np.ascontiguousarray(rows)).cast("B")
    while view:
        view = view[os.write(fd, view):]


def wait_for_writer(outcome: np.ndarray, control: np.ndarray, writer: Writer | None, ring_rows_: int,
                    every: int) -> None:
    """The ring is full (an unpaced loop returned WAIT at point outcome[0], whose row is a ring ahead of the
    drained ones): until the writer has drained that row's slot, or a stop. The loop's own condition, read
    afresh: a drain between the loop's return and this call leaves nothing to wait for."""
    row = int(outcome[0]) // every
    while row - int(outcome[drivers.DRAINED]) >= ring_rows_ and control[stop.STOP] == 0:
        if writer is not None:
            writer.wake.set()
        time.sleep(DRAIN_PERIOD_S / 10)


def save_undrained(path: Path, ring: np.ndarray, outcome: np.ndarray, every: int) -> None:
    """In the FMU process whose writer (the rths process) died: the rows the ring still holds go after the
    drained ones in the log file (a write the writer did not finish is cut off first)."""
    drained, done = int(outcome[drivers.DRAINED]), rows_done(outcome, every)
    with open(path, "r+b" if path.exists() else "w+b") as f:
        f.truncate(drained * ring.shape[1] * 8)
        f.seek(0, os.SEEK_END)
        for rows in rings.pending(ring, drained, done):  # never more than R rows: the loop waits for the writer
            f.write(rows.tobytes())
    outcome[drivers.DRAINED] = done


def signals(system, wiring, log: np.ndarray, completed: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(time, signals) of the communication points that completed, from the drained log (each point is logged
    before its step; a log the disk refused holds fewer rows)."""
    rows = min(len(log), (completed + system.log_every - 1) // system.log_every)
    return time_axis(rows, system.log_every, system.tau), wiring.typed_columns(log, rows, copy=False)


def time_axis(rows: int, every: int, tau: float, chunk: int = 1 << 17) -> np.ndarray:
    """t = k every tau of each row, in a memory-mapped temporary file written chunk by chunk: like the log's
    columns, file pages the kernel can drop, not memory that grows with the run."""
    if rows <= chunk:
        return np.arange(rows) * every * tau
    with tempfile.TemporaryFile(prefix="rths-time-") as file:  # the map keeps the pages; the file can close
        time_ = np.memmap(file, dtype=np.float64, mode="w+", shape=(rows,))
    for first in range(0, rows, chunk):
        time_[first:first + chunk] = np.arange(first, min(first + chunk, rows)) * every * tau
    return time_


def read_log(path: Path, n_columns: int) -> np.ndarray:
    """A log file's whole rows, memory-mapped read-only (rths recover)."""
    size = path.stat().st_size if path.exists() else 0
    rows = size // (8 * n_columns) if n_columns else 0
    if rows == 0:
        return np.zeros((0, n_columns))
    return np.memmap(path, dtype=np.float64, mode="r", shape=(rows, n_columns))
