"""Compile a function with numba's on-disk cache, keyed on every source file the compiled code depends on.

numba keys a cached function on its own source file only: a loop compiled with another file's intrinsics or
compiled helpers would keep stale machine code when only those files change (a changed ``pace`` inlined
into an unchanged ``_loop``). The compiled copy is therefore named with a digest of every file it depends
on: an edit of any one of them compiles it afresh.
"""

from __future__ import annotations

import hashlib
import types
from pathlib import Path


def cache_name(function, depends_on: tuple) -> str:
    """The compiled copy's name: the function's, and a digest of every file it depends on."""
    digest = hashlib.sha256(b"".join(Path(module.__file__).read_bytes() for module in depends_on)).hexdigest()
    return f"{function.__name__}_{digest[:16]}"


def compile_cached(function, namespace: dict, depends_on: tuple, **options):
    """``function``'s code compiled with the globals ``namespace`` (numba njit, cache=True, ``options``)."""
    from numba import njit
    copy = types.FunctionType(function.__code__, namespace, function.__name__)
    copy.__qualname__ = cache_name(function, depends_on)  # numba's cache files are named after it
    return njit(cache=True, **options)(copy)
