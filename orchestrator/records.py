"""Ground-motion records: a CSV (a header naming time and acceleration, with units where given), a PEER NGA
.AT2 file (in g) or the benchmark's 2xN .mat, read and checked; every problem names the file.

The rules (docs/scenarios.md, "Records"): a CSV's first line names its two columns, time then acceleration,
and their units where given (``time_s``, ``time_ms``, ``accel_m_s2``, ``acc_g``, ``a (cm/s^2)``; none given:
s and m/s^2); every row holds two numbers. Every record starts at t = 0 on a uniform grid, with finite values
within +-MAX_ACCELERATION; after its last sample the ground is at rest (excitation.Record)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .input_files import InputFileError, read_bytes
from .units import TABLE

MAX_BYTES = 256 << 20         # 8 million rows of CSV: a record is a few MB
MAX_ACCELERATION = 1000.0     # m/s^2 (about 100 g): more is a unit mistake (mm/s^2 read as m/s^2?)
G = TABLE["g_n"][1]
FORMATS = (".csv", ".txt", ".at2", ".mat")
TIME_UNITS = {"s": "s", "sec": "s", "ms": "ms"}
ACCELERATION_UNITS = {"m/s2": "m/s2", "mm/s2": "mm/s2", "cm/s2": "cm/s2", "gal": "cm/s2", "g": "g_n"}
_BRACKETED = re.compile(r"^(?P<name>.*?)\s*[(\[](?P<unit>[^)\]]*)[)\]]\s*$")


class ExcitationError(ValueError):
    """A record that cannot be read or used; the message names the file and the problem."""


def read_record(path: Path | str) -> tuple[np.ndarray, np.ndarray]:
    """(time in s, acceleration in m/s^2) from a CSV, a PEER NGA .AT2 file or the benchmark's .mat."""
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        data = read_bytes(path, "record file", MAX_BYTES, suffixes=FORMATS)
    except InputFileError as e:
        raise ExcitationError(str(e)) from None
    try:
        if suffix == ".mat":
            t, a = _read_mat(path, data)
        else:
            text = data.decode("utf-8-sig")
            t, a = _read_at2(path, text) if suffix == ".at2" else _read_csv(path, text)
    except ExcitationError:
        raise
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ExcitationError(f"{path}: cannot read the record ({exc})") from None
    _check_record(path, t, a)
    return t, a


def _read_mat(path: Path, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    import io
    from scipy.io import loadmat
    try:
        arrays = [v for k, v in loadmat(io.BytesIO(data)).items() if not k.startswith("__")]
    except Exception as exc:  # scipy raises several kinds for a file that is not a MATLAB file
        raise ExcitationError(f"{path}: cannot read the record ({exc})") from None
    if not arrays or np.asarray(arrays[0]).shape[0] != 2:
        raise ExcitationError(f"{path}: expected one 2xN matrix (time; acceleration)")
    t, a = np.asarray(arrays[0], dtype=float)
    return t, a


def _read_csv(path: Path, text: str) -> tuple[np.ndarray, np.ndarray]:
    lines = text.rstrip().splitlines()
    if not lines or not lines[0].strip():
        raise ExcitationError(f"{path}: empty; expected a header line (e.g. time_s,accel_m_s2), then time,value rows")
    time_factor, accel_factor = _header_factors(path, lines[0])
    values = np.empty((len(lines) - 1, 2))
    for row, line in enumerate(lines[1:]):
        fields = line.split(",")
        if len(fields) != 2:
            raise ExcitationError(f"{path}: line {row + 2} holds {len(fields)} values; the header names two columns")
        try:
            values[row] = float(fields[0]), float(fields[1])
        except ValueError:
            raise ExcitationError(f"{path}: line {row + 2}: {line.strip()!r} is not two numbers") from None
    t, a = values[:, 0], values[:, 1]
    # a factor of 1 is not applied, so that a record in s and m/s^2 is read bit for bit
    return (t if time_factor == 1 else t * time_factor), (a if accel_factor == 1 else a * accel_factor)


def _header_factors(path: Path, header: str) -> tuple[float, float]:
    """The SI factors of the time and acceleration columns a CSV header names."""
    names = [n.strip() for n in header.split(",")]
    if all(_is_number(n) for n in names):
        raise ExcitationError(f"{path}: line 1 is data ({header.strip()!r}): the first line names the columns, "
                              f"e.g. time_s,accel_m_s2")
    if len(names) != 2:
        raise ExcitationError(f"{path}: the header names {len(names)} column(s) ({header.strip()!r}); a record has "
                              f"two comma-separated columns: time, acceleration")
    (time_name, time_unit), (_, accel_unit) = (_name_and_unit(path, n, units) for n, units in
                                               ((names[0], TIME_UNITS), (names[1], ACCELERATION_UNITS)))
    if time_name.lower() not in ("t", "time"):
        raise ExcitationError(f"{path}: the first column is {names[0]!r}; it must be the time (t or time, with a unit "
                              f"where given: time_s, time_ms)")
    return TABLE[time_unit or "s"][1], TABLE[accel_unit or "m/s2"][1]


def _name_and_unit(path: Path, column: str, units: dict) -> tuple[str, str | None]:
    """A column's name and unit: ``name (unit)``, ``name [unit]`` or ``name_unit`` (``accel_m_s2``); None if none."""
    def spelled(unit: str) -> str:
        return unit.strip().lower().replace("^", "").replace(" ", "").replace("_", "/")
    bracketed = _BRACKETED.match(column)
    if bracketed:
        if spelled(bracketed["unit"]) not in units:
            raise ExcitationError(f"{path}: column {column!r}: unknown unit {bracketed['unit']!r} (known: "
                                  f"{', '.join(units)})")
        return bracketed["name"], units[spelled(bracketed["unit"])]
    for cut in (m.start() for m in re.finditer("_", column)):
        if spelled(column[cut + 1:]) in units:
            return column[:cut], units[spelled(column[cut + 1:])]
    return column, None


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _read_at2(path: Path, text: str) -> tuple[np.ndarray, np.ndarray]:
    lines = text.splitlines()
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
    return np.arange(npts) * dt, values * G  # AT2 is in g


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
    if abs(t[0]) > 1e-6 * dt.mean():
        raise ExcitationError(f"{path}: the record starts at t = {t[0]:g} s; a record starts at t = 0 (shift its "
                              f"time column by {-t[0]:g} s)")
    if np.max(np.abs(a)) > MAX_ACCELERATION:
        bad = int(np.argmax(np.abs(a)))
        raise ExcitationError(f"{path}: acceleration {a[bad]:g} m/s^2 in row {bad + 2} is beyond +-{MAX_ACCELERATION:g}"
                              f" m/s^2 (about 100 g): is its unit right? (name it in the header, e.g. accel_mm_s2)")
