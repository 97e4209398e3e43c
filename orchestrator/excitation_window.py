"""The excitations' window: the loop reads a bounded window of the excitations, a feeder fills it ahead.

The loop (``drivers._loop``) reads signal i at communication point k from ``values[i, k % W]`` and
``slopes[i, k % W]``, and never before the feeder has filled point k (``outcome[drivers.FILLED]``, the points
filled). The feeder generates the excitations block after block (``excitation.Source.chunks``, bit-identical
to computing the whole run at once) and never overwrites a point the loop has not passed (``outcome[0]``), so
the memory of the excitations does not grow with the run's length. Unpaced, the master fills the window
between calls of the loop; paced, a thread fills it while the loop runs (the compiled loop releases the GIL):
W holds seconds of the run, the time the feeder may stall. A loop that catches up with the feeder waits for
it (unpaced) or stops through the stop path (paced, ``stop.EXCITATIONS_BEHIND``; it never should).
"""

from __future__ import annotations

import contextlib
import threading

import numpy as np

from . import drivers, stop
from .periodic import periodic

WINDOW_SECONDS = 8.0       # the window holds this much of the run: what the paced feeder may fall behind
MIN_POINTS = 1 << 14       # ... and at least this many points (four calls of the unpaced loop)
FILL_PERIOD_S = 0.01       # the paced feeder fills this often


def window_points(n_points: int, tau: float) -> int:
    """W: a power of two, WINDOW_SECONDS (at least MIN_POINTS), no more than the run (rounded up)."""
    wanted = min(n_points, max(MIN_POINTS, int(WINDOW_SECONDS / tau)))
    return 1 << (max(wanted, 4) - 1).bit_length()


class Window:
    """The window of a system's excitations (``System.excitations``: ref -> ``excitation.Signal``), filled in
    blocks of W/4 points; row i holds the i-th signal, in the order of the mapping. width: W (default
    ``window_points``; a benchmark that reads the whole run gives n_points)."""

    def __init__(self, signals: dict, n_points: int, tau: float, outcome: np.ndarray, control: np.ndarray,
                 width: int | None = None):
        width = width or window_points(n_points, tau)
        self.values, self.slopes = np.zeros((len(signals), width)), np.zeros((len(signals), width))
        self.n_points, self.block, self.outcome, self.control = n_points, width // 4, outcome, control
        sources: dict[int, tuple] = {}  # one generator per source, its channels' rows
        for row, signal in enumerate(signals.values()):
            sources.setdefault(id(signal.source), (signal.source, []))[1].append((signal.channel, row))
        self.feeds = [(source.chunks(self.block), rows) for source, rows in sources.values()]
        self.error = ""
        self._lock = threading.Lock()
        outcome[drivers.FILLED] = 0 if self.feeds else n_points

    def fill(self) -> None:
        """Fill every block the loop has freed (all of the window before the loop starts)."""
        with self._lock, np.errstate(all="ignore"):  # the loader checked the values: no warning from this copy
            filled, width = int(self.outcome[drivers.FILLED]), self.values.shape[1]
            try:
                while filled < self.n_points and filled + min(self.block, self.n_points - filled) <= \
                        int(self.outcome[0]) + width:
                    slot, count = filled % width, min(self.block, self.n_points - filled)
                    for chunks, rows in self.feeds:
                        chunk = next(chunks)
                        for channel, row in rows:
                            self.values[row, slot:slot + count], self.slopes[row, slot:slot + count] = chunk[channel]
                    filled += count
                    self.outcome[drivers.FILLED] = filled  # after the values: the loop may read them
            except Exception as e:  # a source that fails mid-run (it was checked whole when it was built)
                self.error = f"{type(e).__name__}: {e}"
                self.feeds = []
                stop.request_stop(self.control, stop.EXCITATIONS_BEHIND)

    def in_thread(self):
        """Fill from a thread while the body runs (a paced loop: one call for the whole run), until the run is
        filled (a run the window holds whole starts no thread)."""
        if self.outcome[drivers.FILLED] >= self.n_points:
            return contextlib.nullcontext()
        return periodic(lambda: self.fill() or self.outcome[drivers.FILLED] < self.n_points, FILL_PERIOD_S,
                        "rths excitation feeder")


def describe(k: int, tau: float, error: str) -> str:
    where = f"at t = {k * tau:.6f} s (step {k})"
    if error:
        return f"the excitations could not be computed ({error}) {where}"
    return f"the excitation feeder fell behind by the whole window {where}"
