"""FMU archives unzipped once per file version, not at every instantiation.

Every process tree (the process that first needs a folder, and the runs it forks) shares one temporary root;
an FMU file version (path, modification time, size) gets a folder there the first time it is instantiated, and
every later run or sweep run reuses it. Two instances of one FMU alive at once in a process get a folder each,
as before (an FMU's shared library keeps its globals per loaded copy). The root is removed when the process
that made it exits.
"""

from __future__ import annotations

import atexit
import hashlib
import itertools
import os
import shutil
import tempfile
from pathlib import Path

from fmpy import extract

_ROOT: tuple[int, Path] | None = None  # (pid of the process that made it, folder)
_IN_USE: set[Path] = set()             # folders held by a live instance of this process


def root() -> Path:
    global _ROOT
    if _ROOT is None:
        _ROOT = (os.getpid(), Path(tempfile.mkdtemp(prefix="rths-fmus-")))
        atexit.register(_remove, *_ROOT)
    return _ROOT[1]


def _remove(owner: int, folder: Path) -> None:
    if os.getpid() == owner:  # a forked child that exits normally leaves its parent's folders alone
        shutil.rmtree(folder, ignore_errors=True)


def take(path: Path) -> Path:
    """The unzipped folder of an FMU file for one instance; give it back with ``release``."""
    path = Path(path).resolve()
    stat = path.stat()
    version = hashlib.sha256(f"{path}|{stat.st_mtime_ns}|{stat.st_size}".encode()).hexdigest()[:16]
    folder = next(f for f in (root() / f"{path.stem}-{version}-{n}" for n in itertools.count()) if f not in _IN_USE)
    if not folder.is_dir():
        stage = Path(tempfile.mkdtemp(dir=root()))
        extract(str(path), str(stage))
        try:
            stage.rename(folder)  # atomic: a process extracting the same version at once keeps its own
        except OSError:
            shutil.rmtree(stage, ignore_errors=True)
    _IN_USE.add(folder)
    return folder


def release(folder: Path | None) -> None:
    _IN_USE.discard(folder)
