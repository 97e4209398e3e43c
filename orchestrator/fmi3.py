"""FMI 3.0 co-simulation FMUs behind the FMI 2.0 calls of the master's loop.

The loop calls an FMU's per-step functions through C addresses with the FMI 2.0 signatures
(``fmu.STEP_FUNCTIONS``). For an FMI 3.0 FMU those addresses are the functions of a small C adapter
(``fmi3_adapter.c``, compiled once into the FMU cache) whose "component" is an ``Adapter``: the fmi3 instance
and the addresses of its fmi3 functions. The compiled loop and its cost for FMI 2.0 FMUs are unchanged.

Mapped: Float64 = Real, Int32 = Integer, Boolean = Boolean (connected, logged, watched); parameters may be
of any scalar type but Binary and Clock. Instances are created without event mode and without early return
(fixed-step co-simulation: no clocks, no intermediate update). This module knows no FMU of the scenario:
``fmu.py`` calls it and names the FMU in its errors.
"""

from __future__ import annotations

import ctypes
import itertools
import os
from functools import lru_cache
from pathlib import Path

import fmpy
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

ADAPTER_SOURCE = Path(__file__).with_name("fmi3_adapter.c")
HEADERS = Path(fmpy.__file__).parent / "c-code"
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra"]
# the fields of the Adapter after the instance: the fmi3 functions the adapter forwards to
FORWARDS = ("fmi3SetFloat64", "fmi3GetFloat64", "fmi3SetInt32", "fmi3GetInt32", "fmi3SetBoolean", "fmi3GetBoolean",
            "fmi3DoStep", "fmi3GetOutputDerivatives")
LOOP_TYPES = ("Float64", "Int32", "Boolean")  # what the loop moves; other types are parameters only
PARAMETER_TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
                   "Boolean", "String", "Enumeration")
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal"]


class Adapter(ctypes.Structure):
    _fields_ = [("instance", ctypes.c_void_p)] + [(name, ctypes.c_void_p) for name in FORWARDS] + \
        [("terminated", ctypes.c_int)]


def is_fmi3(description) -> bool:
    return str(description.fmiVersion).startswith("3.")


def unsupported(v) -> str | None:
    """Why an FMI 3.0 variable cannot be connected or logged (None: it can)."""
    if v.dimensions:
        return "an array (FMI 3.0 arrays are not connected, logged or set)"
    if v.type not in LOOP_TYPES:
        return f"{v.type}; the FMI 3.0 variables connected, logged and watched are {', '.join(LOOP_TYPES)}"
    return None


@lru_cache(maxsize=1)
def adapter_library() -> ctypes.CDLL:
    """The adapter, compiled once per source version into the FMU cache (``c_library.compiled``)."""
    from .c_library import compiled
    return compiled(ADAPTER_SOURCE, CFLAGS + [f"-I{HEADERS}"], "the FMI 3.0 adapter",
                    (HEADERS / "fmi3FunctionTypes.h").read_bytes() + (HEADERS / "fmi3PlatformTypes.h").read_bytes())


def function_addresses(step_functions) -> list[int]:
    """The adapter's functions, in the order of the FMI 2.0 names the loop's table has."""
    lib = adapter_library()
    return [ctypes.cast(getattr(lib, f"adapter_{name}"), ctypes.c_void_p).value for name in step_functions]


# one logger for the process (fmpy keeps no FMI 3.0 logger per instance): the instance environment is a key
# to the list of the instance's messages
_ROUTES: dict[int, list[str]] = {}
_KEYS = itertools.count(1)


def _log(environment, status, category, message):
    text = f"[{STATUS[status] if 0 <= status < len(STATUS) else status}] " \
           f"{message.decode('utf-8', 'replace') if message else ''}"
    target = _ROUTES.get(environment or 0)
    if target is None:
        print(text)
    else:
        target.append(text)


_LOGGER = fmi3LogMessageCallback(_log)
_NO_UPDATE = fmi3IntermediateUpdateCallback()


def instantiate(name: str, description, unzipped: Path, messages: list[str],
                logging_on: bool) -> tuple[FMU3Slave, Adapter, int]:
    """(slave, adapter, logger key): fmi3InstantiateCoSimulation without event mode or early return."""
    adapter_library()  # built (or found) now: a missing compiler is this FMU's instantiation error
    slave = FMU3Slave(guid=description.guid, unzipDirectory=str(unzipped),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
    key = next(_KEYS)
    _ROUTES[key] = messages
    resources = (str(Path(unzipped) / "resources") + os.sep).encode()
    slave.component = slave.fmi3InstantiateCoSimulation(name.encode(), description.guid.encode(), resources, False,
                                                        logging_on, False, False, None, 0, ctypes.c_void_p(key),
                                                        _LOGGER, _NO_UPDATE)
    if not slave.component:
        _ROUTES.pop(key, None)
        slave.freeLibrary()
        raise RuntimeError("fmi3InstantiateCoSimulation returned NULL")
    adapter = Adapter(instance=slave.component,
                      **{f: ctypes.cast(getattr(slave.dll, f), ctypes.c_void_p).value for f in FORWARDS})
    return slave, adapter, key


def forget(key: int) -> None:
    _ROUTES.pop(key, None)


def accessor(slave: FMU3Slave, v, operation: str):
    """fmpy's get/set method for an FMI 3.0 variable's type (an Enumeration is an Int64)."""
    if v.dimensions or v.type not in PARAMETER_TYPES:
        raise TypeError(f"{v.type}{' array' if v.dimensions else ''} variables are not set or read by the master")
    return getattr(slave, operation + ("Int64" if v.type == "Enumeration" else v.type))
