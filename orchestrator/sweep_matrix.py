"""A sweep file read: its matrix expanded into runs (the product of each block's values, Monte Carlo plants
drawn from a seed sequence), every run checked before any starts."""

from __future__ import annotations

import copy
import itertools
import math
from pathlib import Path

from .errors import ScenarioError
from .scenario import resolve
from .schema import SCENARIO, SWEEP
from .sweep_folders import coordinates_text, run_id
from .yamlio import read_yaml

DEFAULT_LOG_EVERY = 16  # sweeps store decimated histories; criteria are computed at full rate
MAX_RUNS = 100_000  # runs of one sweep (its matrix and perturbations): more is a mistake in the matrix


def load_sweep(path: Path) -> tuple[list[str], list[dict]]:
    """(coordinate names, runs); each run is {"coords": {...}, "scenario": {...}}. Every run of the matrix is
    checked (types, ranges, combinations the benchmark refuses) before any starts. Problems: one line each."""
    data = read_yaml(path, kind="sweep")
    problems: list[str] = []
    SWEEP.check(data, "", problems)
    if problems:
        raise ScenarioError([f"{path}: {p}" for p in problems])
    blocks = data["matrix"] if isinstance(data["matrix"], list) else [data["matrix"]]
    fixed, shared = data.get("benchmark") or {}, data.get("scenario") or {}
    drawn = _perturbation_seeds(data.get("perturbations"))
    if drawn is not None:  # Monte Carlo: every block's plants are the nominal one (if listed) and the drawn ones
        blocks = [dict(b, plant=[p for p in b.get("plant", []) if p == "nominal"] + drawn) for b in blocks]
    names: list[str] = list(dict.fromkeys(k for block in blocks for k in block))
    count = sum(math.prod(len(values) for values in block.values()) for block in blocks)
    if count > MAX_RUNS:
        raise ScenarioError([f"{path}: matrix: {count:,} runs, more than {MAX_RUNS:,}: split the sweep"])
    runs: list[dict] = []
    for block in blocks:
        for combo in itertools.product(*block.values()):
            coords = {**dict(zip(block, combo)), **{k: v for k, v in fixed.items() if k not in block
                                                     and isinstance(v, (str, int, float))}}
            bench = {**fixed, **{k: _benchmark_value(k, v) for k, v in coords.items()}}
            scenario = {**copy.deepcopy(shared), "benchmark": bench}
            scenario.setdefault("log", {}).setdefault("every", DEFAULT_LOG_EVERY)
            runs.append({"coords": coords, "scenario": scenario})
    names += [k for k, v in fixed.items() if k not in names and isinstance(v, (str, int, float))]
    ids = [run_id(r["coords"]) for r in runs]
    if len(set(ids)) != len(ids):
        dup = next(r["coords"] for r, i in zip(runs, ids) if ids.count(i) > 1)
        raise ScenarioError([f"{path}: matrix: the run {coordinates_text(dup)} appears twice (blocks overlap)"])
    _check_runs(path, runs)
    _load_first(path, runs)
    return names, runs


def _check_runs(path: Path, runs: list[dict]) -> None:
    """Each run's scenario, expanded and checked against the schema (not its FMUs: that is each run's own
    load); the first problem of each distinct kind is reported with the run that has it."""
    problems: dict[str, str] = {}
    for r in runs:
        lines: list[str] = []
        try:
            SCENARIO.check(resolve(r["scenario"], (), path), "", lines)
        except ScenarioError as e:
            lines = [p.split(": ", 1)[1] if p.startswith(f"{path}: ") else p for p in e.problems]
        for line in lines:
            label = ", ".join(f"{k}={v}" for k, v in r["coords"].items())
            problems.setdefault(line, f"{path}: run {label}: {line}")
    if problems:
        raise ScenarioError(list(problems.values()))


def _load_first(path: Path, runs: list[dict]) -> None:
    """The first run loaded whole, as its run will be: what the runs share (the ``scenario:`` section, files,
    FMUs) is refused before any run starts."""
    from .runner import load_scenario
    try:
        if runs:
            load_scenario(runs[0]["scenario"])  # as sweep_workers.run_one loads it
    except ScenarioError as e:
        label = ", ".join(f"{k}={v}" for k, v in runs[0]["coords"].items())
        raise ScenarioError([f"{path}: run {label}: {p.removeprefix('<scenario>: ')}" for p in e.problems]) from None


def _perturbation_seeds(spec) -> list[int] | None:
    """perturbations: {count: N, seed: S} -> N perturbation seeds drawn from numpy's SeedSequence(S)."""
    if spec is None:
        return None
    import numpy as np
    return [int(x) for x in np.random.SeedSequence(spec["seed"]).generate_state(spec["count"], dtype=np.uint32)]


def _benchmark_value(key: str, value):
    if key == "plant" and isinstance(value, int) and not isinstance(value, bool):
        return {"perturbation_seed": value}
    return value


def has_perturbations(path: Path) -> bool:
    return "perturbations" in read_yaml(path, kind="sweep")
