"""Sweeps: a matrix of benchmark runs, run on a process pool, one folder per run, one criteria table.

    description: ...
    benchmark: {controller: adaptive_smc}    # keys every run shares (benchmark layer, see expand.py)
    scenario: {log: {every: 16}}             # scenario keys every run shares (merged over the expansion)
    matrix:                                  # coordinate -> values; the runs are the product of the values,
      - structure: [intact_without_damper, damaged_with_damper]     # a list of blocks is their union
        case: [1, 2, 3, 4]
        plant: [nominal, 1, 2, 3, 4, 5]      # nominal or a perturbation seed
        configuration: [paper, paper_calibrated]

Coordinates are benchmark keys. Each run's folder has a short name made from its coordinates (``run-`` and
a hash of them, so the same coordinates always get the same folder) and ``runs.csv`` maps every folder to
its coordinates; a run whose folder holds a complete run.json and criteria.json is not run again. ``criteria.csv`` (one row per run: the coordinates,
``status``, J1..J9 of x_hat, J1_measured.., J1_true..) and ``criteria.md`` (tables laid out like the paper's)
are rewritten as runs finish, so an interrupted sweep keeps everything it finished.
"""

from __future__ import annotations

import csv
import os
import time
from pathlib import Path

from . import stop, sweep_workers
from .benchmark.criteria import NAMES
from .sweep_folders import finished_criteria, run_id, write_index
from .sweep_matrix import has_perturbations, load_sweep  # noqa: F401  (load_sweep: part of this module's API)

CHOICES = ("estimated", "measured", "true")


def criteria_columns() -> list[str]:
    return [f"{n}{'' if choice == 'estimated' else '_' + choice}" for choice in CHOICES for n in NAMES]


def statistics(names: list[str], rows: list[dict]) -> list[dict]:
    """Per group of the other coordinates, the perturbed plants' criteria: mean, std, percentiles, range."""
    import numpy as np
    others = [k for k in names if k != "plant"]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r["status"] == "complete" and r.get("valid") != "no" and r.get("plant") != "nominal":
            groups.setdefault(tuple(r[k] for k in others), []).append(r)
    out = []
    for key, members in groups.items():
        for column in criteria_columns():
            values = np.array([float(m[column]) for m in members if m[column] not in ("", None)])
            if len(values):
                p5, p50, p95 = np.percentile(values, [5, 50, 95])
                out.append({**dict(zip(others, key)), "criterion": column, "plants": len(values),
                            "mean": values.mean(), "std": values.std(ddof=1) if len(values) > 1 else 0.0,
                            "p5": p5, "p50": p50, "p95": p95, "min": values.min(), "max": values.max()})
    return out


def write_statistics(out: Path, names: list[str], rows: list[dict]) -> None:
    """statistics.csv, statistics.md and one histogram PNG of J1-J9 (x_hat) per group."""
    stats = statistics(names, rows)
    if not stats:
        return
    fields = list(stats[0])
    with open(out / "statistics.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(stats)
    others = [k for k in names if k != "plant"]
    lines = ["# Perturbed plants: statistics of the criteria (x_exp = x_hat)", ""]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups: dict[tuple, list[dict]] = {}
    for st in stats:
        groups.setdefault(tuple(st[k] for k in others), []).append(st)
    for g, (key, members) in enumerate(groups.items()):
        label = ", ".join(f"{k} = {v}" for k, v in zip(others, key))
        lines += [f"## {label}", "", f"{members[0]['plants']} plants", "",
                  "| J | mean | std | p5 | p50 | p95 | min | max |", "|---|---|---|---|---|---|---|---|"]
        lines += [f"| {m['criterion']} | {m['mean']:.3f} | {m['std']:.3f} | {m['p5']:.3f} | {m['p50']:.3f} | "
                  f"{m['p95']:.3f} | {m['min']:.3f} | {m['max']:.3f} |" for m in members if m["criterion"] in NAMES]
        png = f"histograms_{g + 1}.png"
        fig, axes = plt.subplots(3, 3, figsize=(10, 7.5))
        member_rows = [r for r in rows if r["status"] == "complete" and r.get("valid") != "no" and r.get("plant") != "nominal"
                       and tuple(r[k] for k in others) == key]
        for ax, n in zip(axes.flat, NAMES):
            ax.hist([float(r[n]) for r in member_rows], bins=20, color="C0")
            ax.set_title(f"{n} ({'ms' if n == 'J1' else '%'})", fontsize=9)
        fig.suptitle(label, fontsize=10)
        fig.tight_layout()
        fig.savefig(out / png, dpi=90)
        plt.close(fig)
        lines += ["", f"![{label}]({png})", ""]
    (out / "statistics.md").write_text("\n".join(lines) + "\n")


def _row(coords: dict, status: str, criteria: dict | None, reason: str = "") -> dict:
    row = {**{k: v for k, v in coords.items()}, "status": status}
    for choice in CHOICES:
        values = (criteria or {}).get(choice) or {}
        for n in NAMES:
            row[f"{n}{'' if choice == 'estimated' else '_' + choice}"] = values.get(n, "")
    validity = (criteria or {}).get("validity") or {}
    row["valid"] = {True: "yes", False: "no"}.get(validity.get("valid"), "")  # empty: the run did not complete
    row["reason"] = reason or "; ".join(validity.get("failed", []))
    return row


def write_tables(out: Path, names: list[str], rows: list[dict]) -> None:
    fields = names + ["status", "valid"] + criteria_columns() + ["reason"]
    tmp = out / "criteria.csv.part"
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, out / "criteria.csv")
    (out / "criteria.md").write_text(markdown(names, rows))


def markdown(names: list[str], rows: list[dict], choice: str = "estimated") -> str:
    """Per combination of the other coordinates a table (rows case x plant, as in the paper); invalid runs apart."""
    row_keys = [k for k in ("case", "plant") if k in names]
    group_keys = [k for k in names if k not in row_keys]
    suffix = "" if choice == "estimated" else "_" + choice
    groups: dict[tuple, list[dict]] = {}
    for r in filter(lambda r: r.get("valid") != "no", rows):  # invalid runs are listed apart, at the end
        groups.setdefault(tuple(r[k] for k in group_keys), []).append(r)
    lines = [f"# Criteria (x_exp = {choice}; J1 in ms, J2–J9 in %)", ""]
    for key, members in groups.items():
        if group_keys:
            lines += ["## " + ", ".join(f"{k} = {v}" for k, v in zip(group_keys, key)), ""]
        lines += ["| " + " | ".join(row_keys + NAMES) + " |", "|" + "---|" * (len(row_keys) + len(NAMES))]
        for r in members:
            cells = [str(r[k]) for k in row_keys] + [_cell(r.get(n + suffix), n) if r["status"] == "complete"
                                                     else r["status"] for n in NAMES]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    invalid = [f"- {', '.join(f'{k}={r[k]}' for k in names)}: {r['reason']}" for r in rows if r.get("valid") == "no"]
    return "\n".join(lines + ([f"## Invalid runs ({len(invalid)}): not results", "", *invalid, ""] if invalid else []))


def _cell(value, name: str) -> str:
    if value in ("", None):
        return "–"
    return f"{float(value):.1f}" if name == "J1" else f"{float(value):.2f}"


def _run_packed(scenario: dict) -> tuple[str, dict | None, str, dict[str, bytes]]:
    """On a Dask worker, any machine: run in a private folder and send the folder's files back, so that only
    the client writes the sweep folder (a worker that dies leaves nothing half-written there)."""
    import tempfile
    with tempfile.TemporaryDirectory(prefix="rths-run-") as tmp:
        status, criteria, reason = sweep_workers.run_one(scenario, tmp)
        files = {p.name: p.read_bytes() for p in Path(tmp).iterdir() if p.is_file()}
    return status, criteria, reason, files


def _unpack(folder: Path, files: dict[str, bytes]) -> None:
    """A run's files into its folder, atomically: a .part folder renamed over any earlier attempt."""
    import shutil
    part = folder.with_name(folder.name + ".part")
    shutil.rmtree(part, ignore_errors=True)
    part.mkdir(parents=True)
    for name, data in files.items():
        (part / name).write_bytes(data)
    shutil.rmtree(folder, ignore_errors=True)
    part.rename(folder)


def run_sweep(path: Path, out: Path, jobs: int | None = None, progress=None, executor: str = "local",
              address: str | None = None) -> tuple[list[dict], int]:
    """Run every unfinished run; returns (rows in matrix order, number that did not complete).

    executor "local": a process pool on this machine; "dask": a dask.distributed cluster at ``address`` (a
    LocalCluster of ``jobs`` single-threaded worker processes when none is given). Workers build the
    built-in FMUs they need themselves; a run whose worker dies is retried elsewhere."""
    from fmus.build import build_all
    names, runs = load_sweep(path)
    out.mkdir(parents=True, exist_ok=True)
    write_index(out, names, runs)
    for _ in build_all():  # build once here, not racing in the workers
        pass
    rows: list[dict | None] = [None] * len(runs)
    pending = []
    for i, r in enumerate(runs):
        done = finished_criteria(out / run_id(r["coords"]))
        if done is not None:
            rows[i] = _row(r["coords"], "complete", done)
        else:
            pending.append(i)
    finished = len(runs) - len(pending)
    if progress:
        progress(finished, len(runs))
    jobs = jobs or os.cpu_count() or 1

    def finish(i: int, status: str, criteria, reason: str) -> None:
        nonlocal finished
        rows[i] = _row(runs[i]["coords"], status, criteria, reason)
        finished += 1
        if progress:
            progress(finished, len(runs))
        write_tables(out, names, [r for r in rows if r is not None])

    try:
        if executor == "dask":
            _run_on_dask(runs, pending, out, jobs, address, finish)
        else:
            _run_on_pool(runs, pending, out, jobs, finish)
    except KeyboardInterrupt:
        write_tables(out, names, [r for r in rows if r is not None])
        raise
    complete = [r for r in rows if r is not None]
    write_tables(out, names, complete)
    if has_perturbations(path):
        write_statistics(out, names, complete)
    return complete, sum(r["status"] != "complete" for r in complete)


def _run_on_pool(runs, pending, out: Path, jobs: int, finish) -> None:
    """On this machine's worker processes; a stop signal stops them all (``sweep_workers.py``)."""
    control = sweep_workers.sweep_control()
    with stop.python_signals_stop(control):
        sweep_workers.run_on_pool({i: (runs[i]["scenario"], str(out / run_id(runs[i]["coords"]))) for i in pending},
                                  jobs, finish, control)


def _run_on_dask(runs, pending, out: Path, jobs: int, address: str | None, finish) -> None:
    from distributed import Client, LocalCluster, as_completed
    import logging
    cluster = None if address else LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                                dashboard_address=None,  # the sweep reports each failed run:
                                                silence_logs=logging.CRITICAL)  # not dask's closing noise too
    control = sweep_workers.sweep_control()
    with stop.python_signals_stop(control), Client(address or cluster) as client:
        futures = {client.submit(_run_packed, runs[i]["scenario"], key=f"rths-{run_id(runs[i]['coords'])}",
                                 retries=3, pure=False): i for i in pending}
        completed = as_completed(futures)
        while not completed.is_empty() and not control[stop.STOP]:  # a stop: the runs in progress are dropped
            batch = completed.next_batch(block=False)
            if not batch:
                time.sleep(sweep_workers.POLL_S)
            for future in batch:
                i = futures[future]
                try:
                    status, criteria, reason, files = future.result()
                    _unpack(out / run_id(runs[i]["coords"]), files)
                    finish(i, status, criteria, reason)
                except Exception as e:
                    finish(i, "failed", None, f"the run failed on the cluster: {e}")
        client.cancel(list(futures))
    if cluster is not None:
        cluster.close()
    sweep_workers.raise_if_stopped(control)
