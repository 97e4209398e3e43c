"""The per-step record of a paced run: a bounded ring the pacing writes, drained to a file as the run goes.

``realtime.pace`` writes step k's compute time and lateness (ns) into row k % R of the ring (R a power of
two: RING_SECONDS of steps, no more than the run); a thread drains the finished rows (``outcome[0]``: the
points done) to a temporary file every DRAIN_PERIOD_S, so that the record's memory, faulted in and locked
before the clock, does not grow with the run's length. The statistics are computed from the file,
memory-mapped. The pacing never waits for the drain: rows overwritten before a stalled thread drained them
(a stall of RING_SECONDS) are counted as not recorded.
"""

from __future__ import annotations

import tempfile
import threading

import numpy as np

from . import rings
from .periodic import periodic

RING_SECONDS = 16.0
DRAIN_PERIOD_S = 0.01


class StepRecord:
    def __init__(self, n_points: int, tau: float):
        wanted = max(1, min(n_points, int(RING_SECONDS / tau)))
        self.ring = np.ones((1 << (wanted - 1).bit_length(), 2), dtype=np.int64)  # written: its pages faulted in
        self.file = tempfile.TemporaryFile(prefix="rths-steps-")
        self.drained = self.not_recorded = 0
        self._lock = threading.Lock()

    def drain(self, done: int) -> None:
        """Write the rows of the steps done since the last drain (those still in the ring)."""
        with self._lock:
            rows = len(self.ring)
            if done - self.drained > rows:  # overwritten before they were drained
                self.not_recorded += done - rows - self.drained
                self.drained = done - rows
            for pending in rings.pending(self.ring, self.drained, done):
                self.file.write(pending.tobytes())
            self.drained = done
            self.file.flush()

    def in_thread(self, outcome: np.ndarray):
        """Drain from a thread while the body runs (the paced loop: one call for the whole run; outcome[0]: the
        points it has done)."""
        return periodic(lambda: self.drain(int(outcome[0])), DRAIN_PERIOD_S, "rths step record")

    def steps(self, done: int) -> np.ndarray:
        """(compute ns, lateness ns) of the steps recorded, after a last drain: memory-mapped, read-only."""
        self.drain(done)
        if self.drained - self.not_recorded == 0:
            return np.zeros((0, 2), dtype=np.int64)
        return np.memmap(self.file, dtype=np.int64, mode="r", shape=(self.drained - self.not_recorded, 2))
