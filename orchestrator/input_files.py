"""Reading an input file (scenario, sweep, map, record, criteria table, SSP, run.json) the one way: it must be
a regular file (not a folder, a FIFO that would block for ever, or a device such as /dev/zero that never
ends) of bounded size, read at most ``limit`` bytes, so no input can hang rths or take the machine's memory."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ScenarioError


class InputFileError(ScenarioError):
    """An input file that cannot be read; one line naming the file."""

    def __init__(self, line: str):
        super().__init__([line])


def checked(path: Path | str, what: str, limit: int, suffixes: tuple = ()) -> Path:
    """``path`` if it is a regular file of at most ``limit`` bytes (and, if ``suffixes`` are given, with one of
    them, in any case), else InputFileError naming it as ``what``."""
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputFileError(f"{path}: {what} not found") from None
    except OSError as e:
        raise InputFileError(f"{path}: cannot read the {what} ({e.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(f"{path}: a folder, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise InputFileError(f"{path}: not a regular file (a pipe or a device?); a {what} must be a file")
    if info.st_size > limit:
        raise InputFileError(f"{path}: refused: {info.st_size:,} bytes, more than a {what}'s {limit:,}")
    if suffixes and path.suffix.lower() not in suffixes:
        raise InputFileError(f"{path}: a {what} is a {', '.join(suffixes)} file, not "
                             f"{path.suffix or 'one without a suffix'}")
    return path


def read_bytes(path: Path | str, what: str, limit: int, suffixes: tuple = ()) -> bytes:
    """The bytes of a checked input file (at most ``limit``, even if it grows while read)."""
    path = checked(path, what, limit, suffixes)
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as e:
        raise InputFileError(f"{path}: cannot read the {what} ({e.strerror})") from None
    if len(data) > limit:
        raise InputFileError(f"{path}: refused: more than a {what}'s {limit:,} bytes")
    return data


def read_text(path: Path | str, what: str, limit: int, suffixes: tuple = ()) -> str:
    """The UTF-8 text of a checked input file."""
    try:
        return read_bytes(path, what, limit, suffixes).decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputFileError(f"{path}: cannot read the {what} (not UTF-8 text: {e.reason} at byte {e.start})") \
            from None
