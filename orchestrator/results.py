"""A run folder: time histories, criteria.json, run.json (provenance), plots and report.md.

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
    for name in ("run.json", "log.part.npy", "state.part.npy"):
        (folder / name).unlink(missing_ok=True)
    if created:
        try:
            folder.rmdir()
        except OSError:
            pass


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
    plots = plot(folder, result, scenario) if scenario.output.get("plots", True) else []
    run = {
        "status": result.status,
        "reason": result.reason,
        "stopped_by": result.stopped_by,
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
    report(folder, run, criteria)
    _write_json(folder / "run.json", run)
    return run


def plot(folder: Path, result, scenario) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s, t, ev = result.signals, result.time, scenario.evaluation
    made = []
    if ev.get("criteria") and all(k in s for k in ev["designated"] + ev["reference"]):
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
        for floor, (ax, d, r) in enumerate(zip(axes[::-1], ev["designated"], ev["reference"]), start=1):
            ax.plot(t, 1e3 * s[r], "k-", lw=1.2, label="reference")
            ax.plot(t, 1e3 * s[d], "C1--", lw=0.9, label="RTHS")
            ax.set_ylabel(f"floor {floor} (mm)")
        axes[0].legend(loc="upper right")
        axes[-1].set_xlabel("time (s)")
        fig.suptitle("Floor displacements: hybrid test vs reference structure")
        fig.tight_layout()
        fig.savefig(folder / "floors.png", dpi=110)
        plt.close(fig)
        made.append("floors.png")
        xd = s[ev["designated"][0]]
        fig, ax = plt.subplots(figsize=(9, 3.5))
        for choice, style in (("measured", "C0-"), ("true", "C2-"), ("estimated", "C3-")):
            name = (ev.get("experimental") or {}).get(choice)
            if name in s:
                ax.plot(t, 1e3 * (s[name] - xd), style, lw=0.7, label=f"{choice} - x_d")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("tracking error (mm)")
        ax.legend(loc="upper right")
        ax.set_title("Interface tracking error")
        fig.tight_layout()
        fig.savefig(folder / "tracking.png", dpi=110)
        plt.close(fig)
        made.append("tracking.png")
    adaptive = [k for k in s if k.endswith((".alpha_hat1", ".alpha_hat2", ".Phi"))]
    if adaptive:
        fig, axes = plt.subplots(len(adaptive), 1, sharex=True, figsize=(9, 2.2 * len(adaptive)))
        for ax, k in zip(np.atleast_1d(axes), adaptive):
            ax.plot(t, s[k], lw=0.9)
            ax.set_ylabel(k.split(".")[-1])
        np.atleast_1d(axes)[-1].set_xlabel("time (s)")
        fig.suptitle("Estimates and boundary layer")
        fig.tight_layout()
        fig.savefig(folder / "adaptation.png", dpi=110)
        plt.close(fig)
        made.append("adaptation.png")
    return made


def report(folder: Path, run: dict, criteria: dict | None) -> None:
    from .benchmark import criteria as j_criteria, tracking
    lines = ["# Run report", "", f"Status: **{run['status']}**" + (f" — {run['reason']}" if run["reason"] else ""),
             "", f"{run['completed_points']} of {run['points']} communication points at τ = {run['tau']} s.", ""]
    prov = run["scenario"].get("provenance") or {}
    if "benchmark" in prov:
        lines += ["Benchmark: " + ", ".join(f"{k} = {v}" for k, v in prov["benchmark"].items()),
                  f"Plant: {prov['perturbation']}", ""]
    if "ssp" in prov:
        lines += [f"System: the SSP package {prov['ssp']}", ""]
    if criteria and "measured" in criteria:
        lines += ["## Criteria (J1 in ms, J2–J9 in %)", "", j_criteria.table(criteria), ""]
    if criteria and "tracking" in criteria:
        lines += ["## Peak tracking errors (seed-method.md Eq. 64)", "", tracking.table(criteria["tracking"]), ""]
    for png in run["plots"]:
        lines += [f"![{png}]({png})", ""]
    if run.get("interlocks"):
        lines += ["## Interlocks", "", "| signal | limit | action | points reached | first at (s) |", "|---|---|---|---|---|"]
        for i in run["interlocks"]:
            first = "–" if i["first_time"] is None else f"{i['first_time']:.4f}"
            lines.append(f"| {i['signal']} | {i['limit']:g} | {i['action']} | {i['count']} | {first} |")
        lines.append("")
    lines += ["## Coupling", "", "| from | to | coupling |", "|---|---|---|"]
    lines += [f"| {c['from']} | {c['to']} | {c['coupling']}" + (f" (order {c['order']})" if c["order"] else "") + " |"
              for c in run["coupling"]]
    lines += ["", "## FMUs", "", "| name | GUID | sha256 |", "|---|---|---|"]
    lines += [f"| {n} | {f['guid']} | {f['sha256'][:16]}… |" for n, f in run["fmus"].items()]
    (folder / "report.md").write_text("\n".join(lines) + "\n")
