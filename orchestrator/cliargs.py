"""Command-line values checked before anything runs: counts, output paths (bad input, exit 2, not a failure
after the run)."""

from __future__ import annotations

import argparse
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import ScenarioError


def _checked(convert, accept, expected: str, doc: str):
    """An argparse type: ``convert`` the text, then ``accept`` the value, else "expected ..." in one line."""
    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not accept(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value
    parse.__doc__ = doc
    return parse


positive_int = _checked(int, lambda v: v >= 1, "a positive integer", "an integer >= 1 (a count of workers, of misses)")
positive_seconds = _checked(float, lambda v: 0 < v < float("inf"), "a number of seconds > 0", "a finite duration > 0 (s)")
MAX_JOBS = 4 * (os.cpu_count() or 1)  # local worker processes (each holds a run: ~350 MB); more only thrash
worker_count = _checked(int, lambda v: 1 <= v <= MAX_JOBS, f"1..{MAX_JOBS} (4 x this machine's {MAX_JOBS // 4} "
                        f"cores)", "a count of local worker processes")
non_negative_int = _checked(int, lambda v: v >= 0, "an integer >= 0", "an integer >= 0 (a seed)")
port = _checked(int, lambda v: 0 <= v <= 65535, "a port 0..65535 (0: any free one)", "a TCP or UDP port")


def builtin_model(name: str) -> str:
    """The name of a built-in model (a folder of models/), else the known names, with "did you mean"."""
    from fmus.build import builtin_names

    from .errors import suggest
    known = builtin_names()
    if name not in known:
        raise argparse.ArgumentTypeError(f"no built-in model {name!r}{suggest(name, known)}; the models: "
                                         f"{', '.join(known)}")
    return name


def _cannot_create_in(folder: Path) -> str | None:
    """Why no file can be made in ``folder`` (None: it can). A temporary file made and removed at once is the
    only test that does not lie: os.access says yes to root, and /proc or a read-only mount refuse even root."""
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".rths-write-test-"):
            return None
    except OSError as e:
        return (e.strerror or str(e)).lower()


def _given(path: Path | str, option: str, kind: str) -> Path:
    if not str(path).strip():  # Path("") is the working folder: an empty text is never meant as one
        raise ScenarioError([f"{option} {str(path)!r}: expected the path of a {kind}, got an empty text"])
    return Path(path)


def _writable(folder: Path, path: Path, option: str) -> None:
    """Files can be made in ``folder``, or in the nearest existing folder above it (the rest is created)."""
    folder = folder.absolute()
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if not existing.is_dir():
        raise ScenarioError([f"{option} {path}: {existing} is not a folder"])
    why = _cannot_create_in(existing)
    if why:
        raise ScenarioError([f"{option} {path}: cannot write in {existing} ({why})"])


def output_folder(path: Path | str | None, option: str = "--out") -> None:
    """A results folder that can be created or written: not a file, in a writable place. Every command that
    writes a folder calls this before any work (bad input, exit 2)."""
    if path is None:
        return
    path = _given(path, option, "folder")
    with _os_errors_refused(path, option):
        if path.exists() and not path.is_dir():
            raise ScenarioError([f"{option} {path}: is a file, not a folder"])
        _writable(path, path, option)


def output_file(path: Path | str | None, option: str, must_have_parent: bool = True) -> None:
    """A file to write: its folder exists (or, without must_have_parent, can be created) and is writable, and
    an existing file can be overwritten. Every command that writes a file calls this before any work."""
    if path is None:
        return
    path = _given(path, option, "file")
    with _os_errors_refused(path, option):
        if path.is_dir():
            raise ScenarioError([f"{option} {path}: is a folder, not a file"])
        if must_have_parent and not path.absolute().parent.is_dir():
            raise ScenarioError([f"{option} {path}: the folder {path.absolute().parent} does not exist"])
        _writable(path.parent, path, option)
        if path.exists():
            open(path, "r+b").close()  # opened for writing, not changed: it can be overwritten


def figure_file(path: Path | str | None, option: str) -> None:
    """A figure to write (output_file) whose suffix names a format matplotlib writes (none: PNG)."""
    output_file(path, option)
    suffix = Path(path).suffix.lower().lstrip(".") if path is not None else ""
    if suffix:
        from matplotlib.backend_bases import FigureCanvasBase
        formats = FigureCanvasBase.get_supported_filetypes()
        if suffix not in formats:
            raise ScenarioError([f"{option} {path}: matplotlib cannot write .{suffix} figures (it writes "
                                 f"{', '.join('.' + f for f in sorted(formats))})"])


@contextmanager
def _os_errors_refused(path: Path, option: str):
    """A path the system refuses even to look at (a name too long, a folder that cannot be entered)."""
    try:
        yield
    except OSError as e:
        raise ScenarioError([f"{option} {path}: cannot write ({(e.strerror or str(e)).lower()})"]) from None
