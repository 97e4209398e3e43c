"""Ring arithmetic shared by the loop's rings (the log ring, the paced run's step record): row k of a run is
slot k % R of a ring of R rows."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np


def pending(ring: np.ndarray, first_row: int, end_row: int) -> Iterator[np.ndarray]:
    """Rows first_row .. end_row - 1 of the run (at most R of them), as one or two contiguous views of the ring:
    up to the ring's end, then from its start."""
    rows = len(ring)
    while first_row < end_row:
        first = first_row % rows
        last = min(rows, first + end_row - first_row)
        yield ring[first:last]
        first_row += last - first
