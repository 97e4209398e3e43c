"""A sweep folder: one short-named folder per run, ``runs.csv`` naming each folder's coordinates, and which
runs are finished (a rerun skips them)."""

from __future__ import annotations

import csv
import hashlib
import json
import os
from pathlib import Path


def coordinates_text(coords: dict) -> str:
    """e.g. structure=damaged_with_damper, case=4, plant=nominal"""
    return ", ".join(f"{k}={v}" for k, v in coords.items())


def run_id(coords: dict) -> str:
    """A short, shell-safe folder name that depends only on the coordinates (in any order), e.g. run-3f2a9c1e."""
    key = json.dumps({str(k): v for k, v in coords.items()}, sort_keys=True, default=str)
    return "run-" + hashlib.sha256(key.encode()).hexdigest()[:8]


def write_index(out: Path, names: list[str], runs: list[dict]) -> None:
    """runs.csv: the folder of every run of the matrix and its coordinates, in matrix order."""
    tmp = out / "runs.csv.part"
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["folder"] + names)
        writer.writeheader()
        writer.writerows({"folder": run_id(r["coords"]), **r["coords"]} for r in runs)
    os.replace(tmp, out / "runs.csv")


def finished_criteria(folder: Path) -> dict | None:
    """The criteria (and the run's validity verdict) of a run folder whose run.json says complete, else None."""
    try:
        run = json.loads((folder / "run.json").read_text())
        if run.get("status") == "complete":
            return dict(json.loads((folder / "criteria.json").read_text()), validity=run.get("validity"))
    except (OSError, ValueError):
        pass
    return None
