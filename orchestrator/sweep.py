"""Sweeps: a matrix of benchmark runs, run on a process pool, one folder per run, one criteria table.

    description: ...
    benchmark: {controller: adaptive_smc}    # keys every run shares (benchmark layer, see expand.py)
    scenario: {log: {every: 16}}             # scenario keys every run shares (merged over the expansion)
    matrix:                                  # coordinate -> values; the runs are the product of the values,
      - structure: [intact_without_damper, damaged_with_damper]     # a list of blocks is their union
        case: [1, 2, 3, 4]
        plant: [nominal, 1, 2, 3, 4, 5]      # nominal or a perturbation seed
        configuration: [paper, paper_calibrated]

Coordinates are benchmark keys. Each run's folder is named after its coordinates; a run whose folder holds
a complete run.json and criteria.json is not run again. ``criteria.csv`` (one row per run: the coordinates,
``status``, J1..J9 of x_hat, J1_measured.., J1_true..) and ``criteria.md`` (tables laid out like the paper's)
are rewritten as runs finish, so an interrupted sweep keeps everything it finished.
"""

from __future__ import annotations

import csv
import itertools
import json
import os
import re
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from .benchmark.criteria import NAMES
from .benchmark.expand import KEYS as BENCHMARK_KEYS
from .scenario import ScenarioError, _suggest, read_yaml

SWEEP_KEYS = {"description", "benchmark", "scenario", "matrix"}
CHOICES = ("estimated", "measured", "true")
DEFAULT_LOG_EVERY = 16  # sweeps store decimated histories; criteria are computed at full rate


def criteria_columns() -> list[str]:
    return [f"{n}{'' if choice == 'estimated' else '_' + choice}" for choice in CHOICES for n in NAMES]


def load_sweep(path: Path) -> tuple[list[str], list[dict]]:
    """(coordinate names, runs); each run is {"coords": {...}, "scenario": {...}}. Problems: one line each."""
    data = read_yaml(path)
    problems = [f"{path}: {k}: unknown key{_suggest(k, SWEEP_KEYS)}" for k in data if k not in SWEEP_KEYS]
    blocks = data.get("matrix")
    blocks = [blocks] if isinstance(blocks, dict) else blocks
    if not isinstance(blocks, list) or not blocks or not all(isinstance(b, dict) and b for b in blocks):
        raise ScenarioError(problems + [f"{path}: matrix: expected a mapping coordinate: [values] (or a list of them)"])
    fixed = data.get("benchmark") or {}
    shared = data.get("scenario") or {}
    names: list[str] = []
    runs: list[dict] = []
    for b, block in enumerate(blocks):
        for key, values in block.items():
            if key not in BENCHMARK_KEYS:
                problems.append(f"{path}: matrix[{b}].{key}: not a benchmark key{_suggest(key, BENCHMARK_KEYS)}")
            if not isinstance(values, list) or not values:
                problems.append(f"{path}: matrix[{b}].{key}: expected a non-empty list of values")
            if key not in names:
                names.append(key)
        if problems:
            continue
        for combo in itertools.product(*block.values()):
            coords = {**dict(zip(block, combo)), **{k: v for k, v in fixed.items() if k not in block
                                                     and isinstance(v, (str, int, float))}}
            bench = {**fixed, **{k: _benchmark_value(k, v) for k, v in coords.items()}}
            scenario = {**shared, "benchmark": bench}
            scenario.setdefault("log", {}).setdefault("every", DEFAULT_LOG_EVERY)
            runs.append({"coords": coords, "scenario": scenario})
    names += [k for k, v in fixed.items() if k not in names and isinstance(v, (str, int, float))]
    if problems:
        raise ScenarioError(problems)
    if not runs:
        raise ScenarioError([f"{path}: matrix: the matrix is empty"])
    ids = [run_id(r["coords"]) for r in runs]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})[0]
        raise ScenarioError([f"{path}: matrix: run {dup} appears twice (blocks overlap)"])
    return names, runs


def _benchmark_value(key: str, value):
    if key == "plant" and isinstance(value, int) and not isinstance(value, bool):
        return {"perturbation_seed": value}
    return value


def run_id(coords: dict) -> str:
    """A folder name from the coordinates, e.g. structure=damaged_with_damper,case=4,plant=nominal."""
    text = ",".join(f"{k}={v}" for k, v in coords.items())
    return re.sub(r"[^A-Za-z0-9_.,=+-]", "_", text)


def _finished(folder: Path) -> dict | None:
    try:
        run = json.loads((folder / "run.json").read_text())
        if run.get("status") == "complete":
            return json.loads((folder / "criteria.json").read_text())
    except (OSError, ValueError):
        pass
    return None


def _run_one(scenario: dict, folder: str) -> tuple[str, dict | None, str]:
    """In a worker process: (status, criteria, reason)."""
    from .runner import load_scenario, run_scenario
    try:
        loaded = load_scenario(scenario)
        loaded.output["plots"] = False
        record, criteria = run_scenario(loaded, Path(folder))
        return record["status"], criteria, record.get("reason", "")
    except ScenarioError as e:
        return "invalid", None, "; ".join(e.problems)


def _row(coords: dict, status: str, criteria: dict | None, reason: str = "") -> dict:
    row = {**{k: v for k, v in coords.items()}, "status": status}
    for choice in CHOICES:
        values = (criteria or {}).get(choice) or {}
        for n in NAMES:
            row[f"{n}{'' if choice == 'estimated' else '_' + choice}"] = values.get(n, "")
    row["reason"] = reason
    return row


def write_tables(out: Path, names: list[str], rows: list[dict]) -> None:
    fields = names + ["status"] + criteria_columns() + ["reason"]
    tmp = out / "criteria.csv.part"
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, out / "criteria.csv")
    (out / "criteria.md").write_text(markdown(names, rows))


def markdown(names: list[str], rows: list[dict], choice: str = "estimated") -> str:
    """One table per combination of the other coordinates, rows case x plant, as the paper lays them out."""
    row_keys = [k for k in ("case", "plant") if k in names]
    group_keys = [k for k in names if k not in row_keys]
    suffix = "" if choice == "estimated" else "_" + choice
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in group_keys), []).append(r)
    lines = [f"# Criteria (x_exp = {choice}; J1 in ms, J2–J9 in %)", ""]
    for key, members in groups.items():
        if group_keys:
            lines += ["## " + ", ".join(f"{k} = {v}" for k, v in zip(group_keys, key)), ""]
        lines.append("| " + " | ".join(row_keys + NAMES) + " |")
        lines.append("|" + "---|" * (len(row_keys) + len(NAMES)))
        for r in members:
            cells = [str(r[k]) for k in row_keys] + [_cell(r.get(n + suffix), n) if r["status"] == "complete"
                                                     else r["status"] for n in NAMES]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _cell(value, name: str) -> str:
    if value in ("", None):
        return "–"
    return f"{float(value):.1f}" if name == "J1" else f"{float(value):.2f}"


def run_sweep(path: Path, out: Path, jobs: int | None = None, progress=None) -> tuple[list[dict], int]:
    """Run every unfinished run; returns (rows in matrix order, number that did not complete)."""
    from fmus.build import build_all
    names, runs = load_sweep(path)
    out.mkdir(parents=True, exist_ok=True)
    for _ in build_all():  # build once here, not racing in the workers
        pass
    rows: list[dict | None] = [None] * len(runs)
    pending = []
    for i, r in enumerate(runs):
        done = _finished(out / run_id(r["coords"]))
        if done is not None:
            rows[i] = _row(r["coords"], "complete", done)
        else:
            pending.append(i)
    finished = len(runs) - len(pending)
    if progress:
        progress(finished, len(runs))
    jobs = jobs or os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=min(jobs, max(1, len(pending)))) as pool:
        futures = {pool.submit(_run_one, runs[i]["scenario"], str(out / run_id(runs[i]["coords"]))): i for i in pending}
        try:
            while futures:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for future in done:
                    i = futures.pop(future)
                    try:
                        status, criteria, reason = future.result()
                    except Exception as e:  # a worker that died: the run is recorded as failed, the sweep goes on
                        status, criteria, reason = "failed", None, f"worker failed: {e}"
                    rows[i] = _row(runs[i]["coords"], status, criteria, reason)
                    finished += 1
                    if progress:
                        progress(finished, len(runs))
                write_tables(out, names, [r for r in rows if r is not None])
        except KeyboardInterrupt:
            for future in futures:
                future.cancel()
            write_tables(out, names, [r for r in rows if r is not None])
            raise
    complete = [r for r in rows if r is not None]
    write_tables(out, names, complete)
    return complete, sum(r["status"] != "complete" for r in complete)
