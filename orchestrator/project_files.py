"""The scenarios, sweeps and baselines that ship with rths (``scenarios/`` of the repository, package data in
a wheel), found by name: ``rths run default``, ``rths sweep sweeps/ci``, ``rths compare ... baselines/...``."""

from __future__ import annotations

import shutil
from pathlib import Path

from fmus.project import project_path

SUFFIXES = ("", ".yaml", ".csv")


def scenarios_dir() -> Path:
    return project_path("scenarios")


def file_or_builtin(text: str) -> Path:
    """A file as given if there is one (a folder of that name, e.g. a run's results, does not count); else
    the built-in file of that name (suffix optional; a leading ``scenarios/`` as in the repository is allowed,
    so that ``rths run scenarios/default.yaml`` also works from a wheel); else the path as given (whose reader
    then says it is not found)."""
    path = Path(text)
    if path.is_file():
        return path
    name = text.removeprefix("scenarios/")
    for suffix in SUFFIXES:
        candidate = scenarios_dir() / f"{name}{suffix}"
        if candidate.is_file():
            return candidate
    return path


def builtin_files() -> list[tuple[str, str]]:
    """(name, description) of every built-in scenario and sweep, then of every baseline table."""
    import yaml
    out = []
    for path in sorted(scenarios_dir().rglob("*.yaml")):
        text = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        out.append((path.relative_to(scenarios_dir()).with_suffix("").as_posix(), str(text.get("description", ""))))
    return out + [(p.relative_to(scenarios_dir()).with_suffix("").as_posix(), "baseline criteria table (rths compare)")
                  for p in sorted(scenarios_dir().rglob("*.csv"))]


def copy_builtin(destination: Path) -> Path:
    """Copy the built-in scenarios, sweeps and baselines into a new folder, to edit them."""
    shutil.copytree(scenarios_dir(), destination, ignore=shutil.ignore_patterns("__pycache__"))
    return destination
