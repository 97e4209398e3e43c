"""Reductions over a run's signals in bounded chunks: the signals are columns of the memory-mapped log, and a
whole-array expression such as ``np.std(a - b)`` would allocate temporaries as long as the run.

A *segment* is a function ``(lo, hi) -> rows lo..hi`` of a signal or of an elementwise expression of signals
(``column``, ``difference``), computed into a new array of at most ``CHUNK_ROWS`` rows. Each reduction
returns what numpy returns for the whole contiguous array, bit for bit (sums: numpy's pairwise order,
``total``; running sums: its sequential order, ``running_sums``), except ``dot``, whose chunks sum in another
order than one BLAS call (equal to the last few ulps).
"""

from __future__ import annotations

from typing import Callable, Iterator

import numpy as np

CHUNK_ROWS = 1 << 17  # 1 MiB of float64 per temporary
PAIRWISE_BLOCK = 128  # numpy's pairwise summation adds at most this many values in one unrolled block
Segment = Callable[[int, int], np.ndarray]


def spans(n: int, rows: int = CHUNK_ROWS) -> Iterator[tuple[int, int]]:
    """(lo, hi) of consecutive chunks of at most ``rows`` rows covering 0..n."""
    for lo in range(0, n, rows):
        yield lo, min(n, lo + rows)


def column(a: np.ndarray) -> Segment:
    return lambda lo, hi: np.array(a[lo:hi], dtype=np.float64)


def difference(a: np.ndarray, b: np.ndarray) -> Segment:
    """a - b, as ``np.asarray(a, float) - b`` computes it."""
    return lambda lo, hi: np.subtract(np.asarray(a[lo:hi], dtype=np.float64), np.asarray(b[lo:hi], dtype=np.float64))


def total(segment: Segment, n: int, rows: int = CHUNK_ROWS, lo: int = 0) -> np.float64:
    """np.sum of the n rows, bit for bit: numpy sums a contiguous array pairwise, splitting it at half its
    length rounded down to a multiple of 8; the same split down to parts of at most ``rows`` rows, each
    summed by numpy, is the same sum."""
    if n <= max(rows, PAIRWISE_BLOCK):
        return np.add.reduce(segment(lo, lo + n))
    half = n // 2 - (n // 2) % 8
    return total(segment, half, rows, lo) + total(segment, n - half, rows, lo + half)


def mean(segment: Segment, n: int, rows: int = CHUNK_ROWS) -> np.float64:
    """np.mean, bit for bit."""
    return total(segment, n, rows) / n


def std(segment: Segment, n: int, ddof: int = 1, rows: int = CHUNK_ROWS) -> float:
    """np.std(..., ddof), bit for bit (numpy's two passes: the mean, then the sum of squared deviations)."""
    centre = mean(segment, n, rows)

    def squares(lo, hi):
        deviation = segment(lo, hi) - centre
        return np.multiply(deviation, deviation, out=deviation)
    return float(np.sqrt(total(squares, n, rows) / np.float64(max(n - ddof, 0))))


def peak(segment: Segment, n: int, rows: int = CHUNK_ROWS) -> float:
    """np.max(np.abs(...)), NaN included (order does not matter to a maximum)."""
    if n == 0:
        raise ValueError("zero-size array to reduction operation maximum which has no identity")
    return float(np.max([np.max(np.abs(segment(lo, hi))) for lo, hi in spans(n, rows)]))


def all_finite(a: np.ndarray, rows: int = CHUNK_ROWS) -> bool:
    return all(bool(np.all(np.isfinite(a[lo:hi]))) for lo, hi in spans(len(a), rows))


def running_sums(segment: Segment, n: int, at, rows: int = CHUNK_ROWS) -> np.ndarray:
    """The sums of the first k rows for each k of ``at`` (0..n), as ``np.concatenate([[0], np.cumsum(x)])[at]``
    computes them, bit for bit: a cumulative sum adds in order, so each chunk goes on from the last total."""
    at = np.asarray(at, dtype=np.int64)
    out = np.zeros(len(at))
    carry = None
    for lo, hi in spans(n, rows):
        chunk = segment(lo, hi)
        sums = np.cumsum(chunk) if carry is None else np.cumsum(np.concatenate([[carry], chunk]))[1:]
        inside = (at > lo) & (at <= hi)
        out[inside] = sums[at[inside] - lo - 1]
        carry = sums[-1]
    return out


def lagged_dots(x: Segment, y: Segment, n: int, lags: int, rows: int = CHUNK_ROWS) -> np.ndarray:
    """dot(x[j:], y[:n - j]) for j = 0 .. lags-1, the chunks' dot products summed in order."""
    dots = np.zeros(lags)
    for lo, hi in spans(n, rows):
        xs, ys = x(lo, min(n, hi + lags - 1)), y(lo, hi)
        for j in range(lags):
            top = min(hi, n - j)  # y's rows that have a partner j rows later in x
            if top > lo:
                dots[j] += np.dot(xs[j:j + top - lo], ys[:top - lo])
    return dots


def argmax_abs(a: np.ndarray, rows: int = CHUNK_ROWS) -> int:
    """np.argmax(np.abs(a)): the first peak of |a| (the first NaN, if any, as numpy's)."""
    best, where = -np.inf, 0
    for lo, hi in spans(len(a), rows):
        magnitude = np.abs(np.asarray(a[lo:hi], dtype=np.float64))
        k = int(np.argmax(magnitude))
        if np.isnan(magnitude[k]):
            return lo + k
        if magnitude[k] > best:
            best, where = magnitude[k], lo + k
    return where
