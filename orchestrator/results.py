"""A run folder: time histories, criteria.json, run.json (provenance and the validity verdict), plots
(orchestrator.plots) and report.md + report.html (orchestrator.report).

run.json is written first with status "running" and rewritten last, so a folder whose run.json does not say
"complete" never looks complete.
"""

from __future__ import annotations

import json
import os
import platform
import re
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from . import chunked
from .plots import plot_run
from .report import write as write_report
from .validity import verdict

PACKAGES = ("fmpy", "numpy", "scipy", "pandas", "numba", "pyarrow", "PyYAML", "matplotlib", "rths")


def _versions() -> dict[str, str | None]:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _write_json(path: Path, data) -> None:
    tmp = path.with_suffix(path.suffix + ".part")
    try:
        tmp.write_text(json.dumps(data, indent=2, default=_jsonable) + "\n")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a full disk leaves no temporary file behind
        raise


def _jsonable(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x)}")


def mark_incomplete(folder: Path, scenario, reason: str, stopped_by: str, ended: dict | None = None) -> None:
    """Best effort (the disk may be full): run.json says the folder is incomplete, why, and what stopped it;
    the temporary files of the writers go. The run's memory-mapped log stays, and with it what rths recover
    needs: the scenario, its file and output options, and (ended) how the loop itself ended."""
    for part in folder.glob("*.part"):
        part.unlink(missing_ok=True)
    try:
        _write_json(folder / "run.json", {"status": "incomplete", "reason": reason, "stopped_by": stopped_by,
                                          **_recovery_inputs(scenario), **({"ended": ended} if ended else {})})
    except OSError:
        pass


def _recovery_inputs(scenario) -> dict:
    return {"scenario": scenario.data, "scenario_file": str(scenario.path) if scenario.path else None,
            "output": scenario.output}


def start(folder: Path, scenario) -> Path | None:
    """run.json says "running", with what ``rths recover`` needs if this process is killed: the process, the
    scenario and its file (relative paths), the output options. The outermost folder it created (``runs`` of
    ``runs/latest``), or None."""
    folder = folder.absolute()
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    created = existing / folder.relative_to(existing).parts[0] if existing != folder else None
    folder.mkdir(parents=True, exist_ok=True)
    _write_json(folder / "run.json", {"status": "running", "pid": os.getpid(), **_recovery_inputs(scenario)})
    return created


def discard(folder: Path, created: Path | None) -> None:
    """Undo ``start`` for input that turned out not to run: nothing written, no folder left that it made."""
    for name in ("run.json", "log.part.f64", "state.part.npy"):  # recover.LOG_FILE, STATE_FILE
        (folder / name).unlink(missing_ok=True)
    if created is None:
        return
    for made in (folder.absolute(), *folder.absolute().parents):
        try:
            made.rmdir()
        except OSError:
            return
        if made == created:
            return


TIMESERIES_FILES = {"parquet": "timeseries.parquet", "csv": "timeseries.csv", "mat": "timeseries.mat"}
MATLAB_NAME_LENGTH = 63  # MATLAB's namelengthmax
CHUNK_BYTES = 2 << 20  # the rows the writers hold at a time (a Parquet row group), at least CHUNK_MIN_ROWS
CHUNK_MIN_ROWS = 1 << 12


class StoredRows:
    """The rows of the time history: every ``every``-th row of the columns (views of the memory-mapped log),
    the signals in float64 or float32 (time stays float64: float32 would blur tau at 90 s), Integer and Boolean
    signals in their type; read in chunks of about CHUNK_BYTES, so that no copy grows with the run."""

    def __init__(self, columns: dict[str, np.ndarray], every: int = 1, precision: str = "float64"):
        self.columns, self.every = columns, every
        self.dtypes = {k: np.dtype("float64" if k == "time" else precision if v.dtype.kind == "f" else v.dtype)
                       for k, v in columns.items()}
        self.n = (len(next(iter(columns.values()))) + every - 1) // every if columns else 0
        self.chunk_rows = max(CHUNK_MIN_ROWS, CHUNK_BYTES // (8 * max(len(columns), 1)))

    def rows(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        return {k: np.array(v[lo * self.every:hi * self.every:self.every], dtype=self.dtypes[k])
                for k, v in self.columns.items()}

    def chunks(self):
        """Each chunk's rows; one empty chunk for no rows (the writers write the columns all the same)."""
        for lo, hi in chunked.spans(self.n, self.chunk_rows) if self.n else [(0, 0)]:
            yield self.rows(lo, hi)

    def column(self, name: str) -> np.ndarray:
        return np.array(self.columns[name][::self.every], dtype=self.dtypes[name])


def write_timeseries(folder: Path, columns: dict[str, np.ndarray], fmt: str, precision: str = "float64",
                     every: int = 1) -> str:
    """The time histories (every ``every``-th row of ``columns``) as Parquet, CSV with every digit, or a MATLAB
    .mat file (StoredRows); written to a .part file and renamed, so a file that exists is whole. Returns the
    file name."""
    name = TIMESERIES_FILES[fmt]
    tmp = folder / (name + ".part")
    {"parquet": _write_parquet, "csv": _write_csv, "mat": _write_mat}[fmt](tmp, StoredRows(columns, every, precision))
    os.replace(tmp, folder / name)
    return name


def _arrow_table(arrays: dict[str, np.ndarray]):
    import pyarrow as pa
    # from_buffers: pa.array(ndarray) would import pandas, a third of a second for nothing; Arrow's Booleans are bits
    return pa.Table.from_arrays([pa.Array.from_buffers(pa.bool_(), len(a), [None, pa.py_buffer(np.packbits(
        a, bitorder="little"))]) if a.dtype == np.bool_ else pa.Array.from_buffers(pa.from_numpy_dtype(a.dtype), len(a),
        [None, pa.py_buffer(a)]) for a in arrays.values()], names=list(arrays))


def _write_parquet(path: Path, stored: StoredRows) -> None:
    """One row group per chunk; zstd over byte-stream-split floats (the bytes of each significance together
    compress well); no dictionary encoding: floats rarely repeat and encoding them costs 10x the write."""
    import pyarrow.parquet as pq
    writer = None
    try:
        for arrays in stored.chunks():
            table = _arrow_table(arrays)
            if writer is None:
                writer = pq.ParquetWriter(path, table.schema, compression="zstd", use_dictionary=False,
                                          use_byte_stream_split=[k for k, t in stored.dtypes.items() if t.kind == "f"])
            writer.write_table(table)
    finally:
        if writer is not None:
            writer.close()


def _write_csv(path: Path, stored: StoredRows) -> None:
    digits = ["%d" if t.kind in "biu" else "%.9g" if t == np.float32 else "%.17g"  # enough to round-trip
              for t in stored.dtypes.values()]
    with open(path, "w") as f:
        f.write(",".join(stored.columns) + "\n")
        for arrays in stored.chunks():
            np.savetxt(f, np.column_stack(list(arrays.values())) if arrays else np.empty((0, 0)), delimiter=",",
                       fmt=digits or "%.17g")


def matlab_names(signals) -> dict[str, str]:
    """signal -> a unique valid MATLAB variable name: numerical_substructure.x[1] -> numerical_substructure_x_1."""
    out: dict[str, str] = {}
    for signal in signals:
        base = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", signal)).strip("_") or "signal"
        base = base if base[0].isalpha() else "s_" + base
        candidate, n = base[:MATLAB_NAME_LENGTH], 1
        while candidate in out.values():
            n += 1
            candidate = f"{base[:MATLAB_NAME_LENGTH - len(str(n)) - 1]}_{n}"
        out[signal] = candidate
    return out


def _write_mat(path: Path, stored: StoredRows) -> None:
    """One column vector per signal and ``signal_names``, an N x 2 cell {MATLAB name, signal name}. A MAT v5
    variable is one compressed block: the signals are written one at a time (savemat appends to an open
    file), so the writer holds one signal's stored history (and scipy its uncompressed bytes), not all."""
    from scipy.io import savemat
    names = matlab_names(stored.columns)
    table = np.array([[m, s] for s, m in names.items()], dtype=object).reshape(-1, 2)
    with open(path, "wb") as f:
        for signal, matlab in names.items():
            savemat(f, {matlab: stored.column(signal)}, do_compression=True, oned_as="column")
        savemat(f, {"signal_names": table}, do_compression=True, oned_as="column")


def write(folder: Path, scenario, result, criteria: dict | None, fmus_info: dict) -> dict:
    every = scenario.output["every"]
    names = (scenario.data.get("provenance") or {}).get("signal_names") or {}  # an SSP's excitations: own names
    name = write_timeseries(folder, {"time": result.time, **{names.get(k, k): v for k, v in result.signals.items()}},
                            scenario.output["format"],
                            scenario.output.get("precision", "float64"), every)
    if criteria is not None:
        _write_json(folder / "criteria.json", criteria)
    safe_stop = _write_safe_stop(folder, result.safe_stop)
    plots = plot_run(folder, result, scenario) if scenario.output.get("plots", True) else []
    run = {
        "status": result.status,
        "reason": result.reason,
        "validity": verdict(result, scenario.evaluation),
        "stopped_by": result.stopped_by,
        **({"ended_by": result.ended_by} if result.ended_by else {}),  # the FMU that ended the run, and when
        **({"fmu_warnings": result.warnings} if result.warnings else {}),  # fmi2Warning returns of fmi2DoStep
        "completed_points": result.completed_points,
        "points": scenario.system.n_points,
        "tau": scenario.system.tau,
        "timeseries": name,
        "log_every": every,
        "scenario": scenario.data,
        "coupling": result.coupling,
        "interlocks": result.interlocks,
        **({"safe_stop": safe_stop} if safe_stop else {}),
        "fmus": fmus_info,
        "packages": _versions(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "timings": result.timings,
        "plots": plots,
    }
    write_report(folder, run, criteria)
    _write_json(folder / "run.json", run)
    return run


def _write_safe_stop(folder: Path, record: dict | None) -> dict | None:
    """The plant's ramp after a stop (safe_stop.py): its steps in safe_stop.csv, the rest for run.json."""
    if not record or "signals" not in record:
        return record
    _write_csv(folder / "safe_stop.csv", StoredRows({k: np.asarray(v, dtype=np.float64) for k, v in record["signals"].items()}))
    return dict({k: v for k, v in record.items() if k != "signals"}, file="safe_stop.csv")
