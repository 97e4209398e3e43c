"""A run folder: time histories, criteria.json, run.json (provenance and the validity verdict), plots
(orchestrator.plots) and report.md + report.html (orchestrator.report).

run.json is written first with status "running" and rewritten last, so a folder whose run.json does not say
"complete" never looks complete.
"""

from __future__ import annotations

import json
import os
import platform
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
    tmp.write_text(json.dumps(data, indent=2, default=_jsonable) + "\n")
    os.replace(tmp, path)


def _jsonable(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x)}")


def mark_incomplete(folder: Path, scenario, reason: str) -> None:
    """Best effort (the disk may be full): run.json says the folder is incomplete, and why."""
    try:
        _write_json(folder / "run.json", {"status": "incomplete", "reason": reason, "scenario": scenario.data})
    except OSError:
        pass


def start(folder: Path, scenario) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    _write_json(folder / "run.json", {"status": "running", "scenario": scenario.data})


def write_timeseries(folder: Path, columns: dict[str, np.ndarray], fmt: str) -> str:
    """Parquet (pyarrow, no dictionary encoding: floats rarely repeat and encoding them costs 10x the write)
    or CSV with every digit; written to a .part file and renamed, so a file that exists is whole."""
    name = "timeseries.parquet" if fmt == "parquet" else "timeseries.csv"
    tmp = folder / (name + ".part")
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq
        arrays = [np.ascontiguousarray(v, dtype=float) for v in columns.values()]
        # from_buffers: pa.array(ndarray) would import pandas, a third of a second for nothing
        table = pa.Table.from_arrays([pa.Array.from_buffers(pa.float64(), len(a), [None, pa.py_buffer(a)])
                                      for a in arrays], names=list(columns))
        pq.write_table(table, tmp, compression="zstd", use_dictionary=False)
    else:
        np.savetxt(tmp, np.column_stack(list(columns.values())) if columns else np.empty((0, 0)), delimiter=",",
                   fmt="%.17g", header=",".join(columns), comments="")
    os.replace(tmp, folder / name)
    return name


def write(folder: Path, scenario, result, criteria: dict | None, fmus_info: dict) -> dict:
    every = scenario.output["every"]
    columns = {"time": result.time[::every], **{k: v[::every] for k, v in result.signals.items()}}
    name = write_timeseries(folder, columns, scenario.output["format"])
    if criteria is not None:
        _write_json(folder / "criteria.json", criteria)
    plots = plot_run(folder, result, scenario) if scenario.output.get("plots", True) else []
    run = {
        "status": result.status,
        "reason": result.reason,
        "validity": verdict(result, scenario.evaluation),
        "completed_points": result.completed_points,
        "points": scenario.system.n_points,
        "tau": scenario.system.tau,
        "timeseries": name,
        "log_every": every,
        "scenario": scenario.data,
        "coupling": result.coupling,
        "interlocks": result.interlocks,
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
