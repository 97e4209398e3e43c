"""``rths run --in-process``: what the process says when an FMU ends it (``in_process_guard.c``).

In process, an FMU that crashes (SIGSEGV ...) or calls exit() takes rths with it: no result is written past
what the log writer had drained, and no Python code runs again. The guard, armed around the loop, writes one
line naming the FMUs, what ended the process and after how many communication points, and what is left
(``rths recover``); a crash then goes on as the signal (exit 128 + n: 139 for SIGSEGV), an exit() becomes exit
code 1 ("run failed", never the FMU's own code). The default (the FMUs in a forked child) keeps the results
instead: the parent reports the child's end (``isolate.py``).
"""

from __future__ import annotations

import contextlib
import ctypes
from functools import lru_cache
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("in_process_guard.c")


@lru_cache(maxsize=1)
def _library():
    from .c_library import compiled
    library = compiled(SOURCE, ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra"], "the in-process guard")
    library.rths_guard_arm.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p]
    library.rths_guard_disarm.argtypes = []
    return library


@contextlib.contextmanager
def guarded(fmu_names, folder: Path, outcome: np.ndarray):
    """While inside: an FMU ending the process says so in one line first (outcome[0]: the points done)."""
    try:
        library = _library()
    except RuntimeError:  # no C compiler: the run goes on unguarded, as before
        yield
        return
    names = list(fmu_names)
    which = f"the FMU {names[0]}" if len(names) == 1 else f"one of the FMUs ({', '.join(names)})"
    before = f"rths: {which} ended the rths process, which ran the FMUs in process (--in-process): "
    after = (f" communication points; no results were written: rths recover {folder} keeps the rows its log "
             f"writer had written (without --in-process the results so far are kept)\n")
    library.rths_guard_arm(before.encode(errors="replace"), after.encode(errors="replace"), outcome.ctypes.data)
    try:
        yield
    finally:
        library.rths_guard_disarm()
