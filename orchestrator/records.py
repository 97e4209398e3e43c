"""Ground-motion records: a CSV (time, value), a PEER NGA .AT2 file (in g) or the benchmark's 2xN .mat, read
and checked (finite, time increasing on a uniform grid); every problem names the file."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np


class ExcitationError(ValueError):
    """A record that cannot be read or used; the message names the file and the problem."""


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
            try:
                data = [v for k, v in loadmat(path).items() if not k.startswith("__")]
            except Exception as exc:  # scipy raises several kinds for a file that is not a MATLAB file
                raise ExcitationError(f"{path}: cannot read the record ({exc})") from None
            if not data or np.asarray(data[0]).shape[0] != 2:
                raise ExcitationError(f"{path}: expected one 2xN matrix (time; acceleration)")
            t, a = np.asarray(data[0], dtype=float)
        else:
            with warnings.catch_warnings():  # an empty file: numpy warns, the check below says it in one line
                warnings.simplefilter("ignore")
                raw = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=float)
            if raw.ndim == 1 and raw.size == 2:  # a single row
                raw = raw[None, :]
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
