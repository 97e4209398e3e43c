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


def mark_incomplete(folder: Path, scenario, reason: str) -> None:
    """Best effort (the disk may be full): run.json says the folder is incomplete, and why; the temporary
    files of the writers go (the run's memory-mapped log stays, for rths recover)."""
    for part in folder.glob("*.part"):
        part.unlink(missing_ok=True)
    try:
        _write_json(folder / "run.json", {"status": "incomplete", "reason": reason, "scenario": scenario.data})
    except OSError:
        pass


def start(folder: Path, scenario) -> bool:
    """run.json says "running", with what ``rths recover`` needs if this process is killed: the process, the
    scenario and its file (relative paths), the output options. True if the folder was created."""
    created = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    _write_json(folder / "run.json", {"status": "running", "pid": os.getpid(), "scenario": scenario.data,
                                      "scenario_file": str(scenario.path) if scenario.path else None,
                                      "output": scenario.output})
    return created


def discard(folder: Path, created: bool) -> None:
    """Undo ``start`` for input that turned out not to run: nothing written."""
    for name in ("run.json", "log.part.f64", "state.part.npy"):  # recover.LOG_FILE, STATE_FILE
        (folder / name).unlink(missing_ok=True)
    if created:
        try:
            folder.rmdir()
        except OSError:
            pass


TIMESERIES_FILES = {"parquet": "timeseries.parquet", "csv": "timeseries.csv", "mat": "timeseries.mat"}
MATLAB_NAME_LENGTH = 63  # MATLAB's namelengthmax


def write_timeseries(folder: Path, columns: dict[str, np.ndarray], fmt: str, precision: str = "float64") -> str:
    """The time histories as Parquet, CSV with every digit, or a MATLAB .mat file, the signals in float64 or
    float32 (time stays float64: float32 would blur tau at 90 s); written to a .part file and renamed, so a
    file that exists is whole. Returns the file name."""
    name = TIMESERIES_FILES[fmt]
    tmp = folder / (name + ".part")
    arrays = {k: np.ascontiguousarray(v, dtype="float64" if k == "time" else precision if v.dtype.kind == "f" else None)
              for k, v in columns.items()}  # Integer and Boolean signals keep their type
    {"parquet": _write_parquet, "csv": _write_csv, "mat": _write_mat}[fmt](tmp, arrays)
    os.replace(tmp, folder / name)
    return name


def _write_parquet(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """zstd over byte-stream-split floats (the bytes of each significance together compress well); no
    dictionary encoding: floats rarely repeat and encoding them costs 10x the write."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    # from_buffers: pa.array(ndarray) would import pandas, a third of a second for nothing; Arrow's Booleans are bits
    table = pa.Table.from_arrays([pa.Array.from_buffers(pa.bool_(), len(a), [None, pa.py_buffer(np.packbits(
        a, bitorder="little"))]) if a.dtype == np.bool_ else pa.Array.from_buffers(pa.from_numpy_dtype(a.dtype), len(a),
        [None, pa.py_buffer(a)]) for a in arrays.values()], names=list(arrays))
    pq.write_table(table, path, compression="zstd", use_dictionary=False,
                   use_byte_stream_split=[k for k, a in arrays.items() if a.dtype.kind == "f"])


def _write_csv(path: Path, arrays: dict[str, np.ndarray]) -> None:
    digits = ["%d" if a.dtype.kind in "biu" else "%.9g" if a.dtype == np.float32 else "%.17g"  # enough to round-trip
              for a in arrays.values()]
    np.savetxt(path, np.column_stack(list(arrays.values())) if arrays else np.empty((0, 0)), delimiter=",",
               fmt=digits or "%.17g", header=",".join(arrays), comments="")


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


def _write_mat(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """One column vector per signal and ``signal_names``, an N x 2 cell {MATLAB name, signal name}."""
    from scipy.io import savemat
    names = matlab_names(arrays)
    table = np.array([[m, s] for s, m in names.items()], dtype=object).reshape(-1, 2)
    with open(path, "wb") as f:
        savemat(f, {**{names[k]: v for k, v in arrays.items()}, "signal_names": table}, do_compression=True,
                oned_as="column")


def write(folder: Path, scenario, result, criteria: dict | None, fmus_info: dict) -> dict:
    every = scenario.output["every"]
    columns = {"time": result.time[::every], **{k: v[::every] for k, v in result.signals.items()}}
    name = write_timeseries(folder, columns, scenario.output["format"], scenario.output.get("precision", "float64"))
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
    _write_csv(folder / "safe_stop.csv", {k: np.asarray(v, dtype=np.float64) for k, v in record["signals"].items()})
    return dict({k: v for k, v in record.items() if k != "signals"}, file="safe_stop.csv")
