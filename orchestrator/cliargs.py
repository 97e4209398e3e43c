"""Command-line values checked before anything runs: counts, output paths (bad input, exit 2, not a failure
after the run)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from .errors import ScenarioError


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (a count of workers, of misses)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def positive_seconds(text: str) -> float:
    """argparse type: a finite duration > 0 (s)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds > 0, got {text!r}") from None
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number of seconds > 0, got {text}")
    return value


def _writable_parent(path: Path, option: str) -> None:
    parent = path.absolute().parent
    while not parent.exists() and parent != parent.parent:  # folders that do not exist yet are created
        parent = parent.parent
    if not parent.is_dir():
        raise ScenarioError([f"{option} {path}: {parent} is not a folder"])
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ScenarioError([f"{option} {path}: cannot write in {parent} (permission denied)"])


def output_folder(path: Path | str | None, option: str = "--out") -> None:
    """A results folder that can be created or written: not a file, in a writable place."""
    if path is None:
        return
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ScenarioError([f"{option} {path}: is a file, not a folder"])
    if path.is_dir() and not os.access(path, os.W_OK | os.X_OK):
        raise ScenarioError([f"{option} {path}: cannot write in this folder (permission denied)"])
    _writable_parent(path, option)


def output_file(path: Path | str | None, option: str, must_have_parent: bool = True) -> None:
    """A file to write: its folder exists (or, without must_have_parent, can be created) and is writable."""
    if path is None:
        return
    path = Path(path)
    if path.is_dir():
        raise ScenarioError([f"{option} {path}: is a folder, not a file"])
    if must_have_parent and not path.absolute().parent.is_dir():
        raise ScenarioError([f"{option} {path}: the folder {path.absolute().parent} does not exist"])
    if path.exists() and not os.access(path, os.W_OK):
        raise ScenarioError([f"{option} {path}: cannot overwrite (permission denied)"])
    _writable_parent(path, option)
