"""A C source of the orchestrator compiled once per source version into the FMU cache
(``fmus.build.cache_dir``) and loaded: the FMI 3.0 adapter, the in-process guard."""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
from pathlib import Path


def compiled(source: Path, flags: list[str], what: str, inputs: bytes = b"") -> ctypes.CDLL:
    """source built with ``$CC`` (default cc) and flags; what: its name in a message; inputs: what else the
    build depends on (headers)."""
    from fmus.build import cache_dir
    digest = hashlib.sha256(source.read_bytes() + inputs + " ".join(flags).encode()).hexdigest()
    library = cache_dir() / f"{source.stem}-{digest[:16]}" / f"{source.stem}.so"
    if not library.exists():
        library.parent.mkdir(parents=True, exist_ok=True)
        stage = library.with_name(f".{os.getpid()}.so")  # two processes compiling at once: each its own file
        compiler = os.environ.get("CC", "cc")
        try:
            done = subprocess.run([compiler, *flags, "-o", str(stage), str(source)], capture_output=True, text=True)
        except FileNotFoundError:
            raise RuntimeError(f"no C compiler '{compiler}' to build {what} (set CC)") from None
        if done.returncode != 0:
            raise RuntimeError(f"{what} did not compile: {done.stderr.strip()}")
        stage.replace(library)
    return ctypes.CDLL(str(library))
