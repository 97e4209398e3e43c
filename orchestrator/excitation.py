"""Excitations, computed up front on the step grid t_k = k tau with their exact slopes.

Every excitation is multiplied by one ``scale`` (0.4 in the benchmark). The slope over [t_k, t_k+1) is what
the master passes as the input derivative, so a piecewise-linear record is reproduced exactly inside a step.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


class ExcitationError(ValueError):
    """A record that cannot be read or used; the message names the file and the problem."""


@dataclass
class Signal:
    values: np.ndarray
    slopes: np.ndarray
    duration: float  # the excitation's natural end (record t_end, chirp T)


def read_record(path: Path | str) -> tuple[np.ndarray, np.ndarray]:
    """(time, acceleration) from a CSV (time, value), a PEER NGA .AT2 file or the benchmark's .mat."""
    path = Path(path)
    if not path.is_file():
        raise ExcitationError(f"{path}: record file not found")
    suffix = path.suffix.lower()
    try:
        if suffix == ".at2":
            t, a = _read_at2(path)
        elif suffix == ".mat":
            from scipy.io import loadmat
            data = [v for k, v in loadmat(path).items() if not k.startswith("__")]
            if not data or np.asarray(data[0]).shape[0] != 2:
                raise ExcitationError(f"{path}: expected one 2xN matrix (time; acceleration)")
            t, a = np.asarray(data[0], dtype=float)
        else:
            raw = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=float)
            if raw.ndim != 2 or raw.shape[1] < 2:
                raise ExcitationError(f"{path}: expected a header line and two columns time,value")
            t, a = raw[:, 0], raw[:, 1]
    except ExcitationError:
        raise
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ExcitationError(f"{path}: cannot read the record ({exc})") from None
    _check_record(path, t, a)
    return t, a


def _read_at2(path: Path) -> tuple[np.ndarray, np.ndarray]:
    lines = path.read_text(errors="replace").splitlines()
    if len(lines) < 5:
        raise ExcitationError(f"{path}: a PEER .AT2 file has four header lines, then data")
    header = lines[3].upper().replace(",", " ").split()
    try:
        npts = int(header[header.index("NPTS") + 1 if "NPTS" in header else header.index("NPTS=") + 1])
        dt = float(header[header.index("DT") + 1 if "DT" in header else header.index("DT=") + 1])
    except (ValueError, IndexError):
        raise ExcitationError(f"{path}: line 4 must give NPTS and DT, e.g. 'NPTS=  4000, DT= .0050 SEC'") from None
    values = np.array([float(x) for line in lines[4:] for x in line.split()])
    if len(values) != npts:
        raise ExcitationError(f"{path}: header says NPTS={npts}, the file has {len(values)} values")
    return np.arange(npts) * dt, values * 9.80665  # AT2 is in g


def _check_record(path, t: np.ndarray, a: np.ndarray) -> None:
    if len(t) < 2:
        raise ExcitationError(f"{path}: a record needs at least two samples")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))):
        bad = int(np.flatnonzero(~(np.isfinite(t) & np.isfinite(a)))[0])
        raise ExcitationError(f"{path}: non-finite value in row {bad + 2}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        bad = int(np.flatnonzero(dt <= 0)[0])
        raise ExcitationError(f"{path}: time does not increase at row {bad + 3} (t = {t[bad + 1]})")
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean():
        raise ExcitationError(f"{path}: the time grid is not uniform (steps from {dt.min()} to {dt.max()} s)")


def record(path, t_grid: np.ndarray, scale: float = 1.0) -> Signal:
    t, a = read_record(path)
    values = np.interp(t_grid, t, a)
    seg = np.clip(np.searchsorted(t, t_grid, side="right") - 1, 0, len(t) - 2)
    slopes = (a[seg + 1] - a[seg]) / (t[seg + 1] - t[seg])
    slopes[t_grid >= t[-1]] = 0.0
    return Signal(scale * values, scale * slopes, float(t[-1]))


def record_duration(path) -> float:
    return float(read_record(path)[0][-1])


def chirp(t_grid: np.ndarray, f1: float, f2: float, T: float, scale: float = 1.0) -> Signal:
    """sin(2 pi (f1 t + (f2 - f1) t^2 / (2 T))), the Simulink Chirp Signal block."""
    phase = 2 * np.pi * (f1 * t_grid + (f2 - f1) * t_grid**2 / (2 * T))
    rate = 2 * np.pi * (f1 + (f2 - f1) * t_grid / T)
    return Signal(scale * np.sin(phase), scale * np.cos(phase) * rate, float(T))
