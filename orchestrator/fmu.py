"""Loading any FMI 2.0 or 3.0 co-simulation FMU with fmpy: instantiate, set parameters, initialise.

Only the per-step calls go through the compiled loop (``drivers.py``); everything else uses fmpy. An FMI 3.0
FMU is called through the adapter of ``fmi3.py``, behind the same FMI 2.0 functions.
"""

from __future__ import annotations

import ctypes
import hashlib
from collections import Counter, deque
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
    fmi2CallbackFreeMemoryTYPE

from . import extracted, fmi3

STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]
# the per-step functions, in the column order of the driver's function table
STEP_FUNCTIONS = ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep", "fmi2SetRealInputDerivatives",
                  "fmi2GetRealOutputDerivatives", "fmi2SetInteger", "fmi2GetInteger", "fmi2SetBoolean",
                  "fmi2GetBoolean", "fmi2GetBooleanStatus")


class FMUError(RuntimeError):
    """An FMU could not be loaded or refused a call; the message names the FMU."""


SEVERE = ("Warning", "Error", "Fatal")  # what an FMU logs that reaches the user whatever its call returned
KEPT_MESSAGES = 20  # the last messages of an FMU kept: a chatty FMU cannot grow the memory of a long run


class Messages(deque):
    """An FMU's logged messages ("[Status] text"): the last KEPT_MESSAGES, and every one counted by status."""

    def __init__(self):
        super().__init__(maxlen=KEPT_MESSAGES)
        self.counts: Counter = Counter()
        self.last_severe: deque = deque(maxlen=5)
        self.last_error = ""

    def append(self, text: str) -> None:
        super().append(text)
        status = text[1:text.find("]")] if text.startswith("[") else ""
        self.counts[status] += 1
        if status in SEVERE:
            self.last_severe.append(text)
        if status in ("Error", "Fatal"):
            self.last_error = text

    def clear(self) -> None:
        super().clear()
        self.counts.clear()
        self.last_severe.clear()
        self.last_error = ""


def reported(fmus: dict, warning_returns) -> dict:
    """FMU -> what it reported in a run (run.json fmu_warnings): ``count``, ``last``: its fmi2Warning returns of
    fmi2DoStep; ``logged``: the messages it logged with status Warning, Error or Fatal (counted by status,
    whatever the call returned), ``logged_last``: the last five of them, ``last_error``: its last error."""
    out = {}
    for (name, fmu), n in zip(fmus.items(), warning_returns):
        entry = {"count": int(n), "last": next((m for m in reversed(fmu.messages) if "Warning" in m), "")} if n else {}
        logged = {status: fmu.messages.counts[status] for status in SEVERE if fmu.messages.counts[status]}
        if logged:
            entry.update(logged=logged, logged_last=list(fmu.messages.last_severe),
                         **({"last_error": fmu.messages.last_error} if fmu.messages.last_error else {}))
        if entry:
            out[name] = entry
    return out


@dataclass
class LoadedFMU:
    name: str                      # instance name in the scenario
    path: Path
    description: object            # fmpy ModelDescription
    slave: FMU2Slave | fmi3.FMU3Slave | None = None
    messages: Messages = field(default_factory=Messages)
    variables: dict = field(default_factory=dict)  # FMI name -> fmpy ScalarVariable
    unzipped: Path | None = None   # the extracted archive while instantiated (``extracted.py``)
    adapter: fmi3.Adapter | None = None  # FMI 3.0: the loop's component (``fmi3.py``)
    logger_key: int = 0                  # FMI 3.0: the instance environment its messages are routed by

    @property
    def is_fmi3(self) -> bool:
        return fmi3.is_fmi3(self.description)

    @property
    def guid(self) -> str:
        return self.description.guid

    def sha256(self) -> str:
        return hashlib.sha256(self.path.read_bytes()).hexdigest()

    def variable(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            raise FMUError(f"FMU '{self.name}' ({self.path.name}) has no variable '{name}'") from None

    @property
    def max_output_derivative_order(self) -> int:
        return int(self.description.coSimulation.maxOutputDerivativeOrder or 0)

    @property
    def can_interpolate_inputs(self) -> bool:
        """FMI 3.0 co-simulation has no input derivatives (fmi3SetInputDerivatives does not exist)."""
        return not self.is_fmi3 and bool(self.description.coSimulation.canInterpolateInputs)

    def feedthrough(self) -> dict[str, set[str]]:
        """output name -> names of the inputs it depends on directly (all inputs where undeclared)."""
        inputs = {v.name for v in self.description.modelVariables if v.causality == "input"}
        result = {}
        for unknown in self.description.outputs:
            if unknown.dependencies is None:
                result[unknown.variable.name] = set(inputs)
            else:
                result[unknown.variable.name] = {d.name for d in unknown.dependencies if d.causality == "input"}
        return result

    def function_addresses(self) -> list[int]:
        if self.is_fmi3:
            return fmi3.function_addresses(STEP_FUNCTIONS)
        dll = self.slave.dll
        return [ctypes.cast(getattr(dll, f), ctypes.c_void_p).value for f in STEP_FUNCTIONS]

    @property
    def component(self) -> int:
        return ctypes.addressof(self.adapter) if self.is_fmi3 else int(self.slave.component)

    def last_error(self) -> str:
        return self.messages[-1] if self.messages else "no message from the FMU"


_LIBC = ctypes.CDLL(None)
_LIBC.calloc.restype = ctypes.c_void_p
_LIBC.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_LIBC.free.argtypes = [ctypes.c_void_p]

# fmpy's C logger proxy (which formats the variadic message) forwards to one Python logger per process, so
# there is one logger, alive for the whole process, routing messages by instance name.
_MESSAGES: dict[str, list[str]] = {}


def _logger(env, instance, status, category, message):
    name = instance.decode("utf-8", "replace") if instance else ""
    severity = STATUS[status] if 0 <= status < 6 else status
    kind = (category or b"").decode("utf-8", "replace").lower()  # logged as OK in an error category: an error
    severity = "Error" if "error" in kind and status < 3 else \
        "Warning" if "warning" in kind and status < 1 else severity
    text = f"[{severity}] {message.decode('utf-8', 'replace') if message else ''}"
    target = _MESSAGES.get(name)
    if target is None:
        print(text)  # an instance that is not ours: behave like fmpy
    else:
        target.append(text)


_CALLBACKS = fmi2CallbackFunctions()
_CALLBACKS.logger = fmi2CallbackLoggerTYPE(_logger)
_CALLBACKS.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_LIBC.calloc)
_CALLBACKS.freeMemory = fmi2CallbackFreeMemoryTYPE(_LIBC.free)
try:
    from fmpy.logging import addLoggerProxy
    addLoggerProxy(ctypes.byref(_CALLBACKS))
except Exception:  # pragma: no cover - the proxy ships with fmpy's wheels
    pass


def model_description(path: Path):
    """The FMU's parsed modelDescription.xml, read once per file version (the check, the wiring, the
    provenance and the run all need it)."""
    path = Path(path)
    return _model_description(str(path), path.stat().st_mtime_ns)


@lru_cache(maxsize=64)
def _model_description(file: str, stamp: int):
    return read_model_description(file, validate=False)


def read_fmu(name: str, path: Path) -> LoadedFMU:
    try:
        description = model_description(path)
    except Exception as exc:
        raise FMUError(f"FMU '{name}': {path} is not a readable FMU ({exc})") from None
    fmu = LoadedFMU(name=name, path=Path(path), description=description)
    extracted.root()  # made here, before a run forks: every forked run then extracts into (and reuses) it
    fmu.variables = {v.name: v for v in description.modelVariables}
    return fmu


def instantiate(fmu: LoadedFMU, parameters: dict, start_time: float, stop_time: float | None,
                logging_on: bool = False, tolerance: float | None = None, initialise: bool = True) -> None:
    """Instantiate (from the archive extracted once per file version), set up the experiment (the tolerance
    given, else the DefaultExperiment's; FMI 3.0: at fmi3EnterInitializationMode), set parameters and start
    values, enter initialisation mode and, unless ``initialise`` is False (the master then sets the connected
    inputs' t = 0 values and calls ``exit_initialisation``), leave it."""
    md = fmu.description
    fmu.messages.clear()  # a wiring's FMUs may run again (the loader's, reused): this run's messages only
    fmu.unzipped = extracted.take(fmu.path)
    try:
        if fmu.is_fmi3:
            fmu.slave, fmu.adapter, fmu.logger_key = fmi3.instantiate(fmu.name, md, fmu.unzipped, fmu.messages,
                                                                      logging_on)
        else:
            _MESSAGES[fmu.name] = fmu.messages
            slave = FMU2Slave(guid=md.guid, unzipDirectory=str(fmu.unzipped),
                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName=fmu.name)
            slave.instantiate(callbacks=_CALLBACKS, loggingOn=logging_on)
            fmu.slave = slave
    except Exception as exc:
        extracted.release(fmu.unzipped)
        raise FMUError(f"FMU '{fmu.name}' could not be instantiated: {fmu.last_error()} ({exc})") from None
    if tolerance is None and md.defaultExperiment is not None and md.defaultExperiment.tolerance:
        tolerance = float(md.defaultExperiment.tolerance)
    try:
        if fmu.is_fmi3:  # parameters in the Instantiated state, the experiment with initialisation mode
            set_values(fmu, parameters)
            fmu.slave.enterInitializationMode(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
        else:
            fmu.slave.setupExperiment(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
            set_values(fmu, parameters)
            fmu.slave.enterInitializationMode()
    except Exception as exc:
        free(fmu)
        if isinstance(exc, FMUError):
            raise
        raise FMUError(f"FMU '{fmu.name}' failed to initialise: {fmu.last_error()}") from None
    if initialise:
        exit_initialisation(fmu)


def exit_initialisation(fmu: LoadedFMU) -> None:
    try:
        fmu.slave.exitInitializationMode()
    except Exception:
        free(fmu)
        raise FMUError(f"FMU '{fmu.name}' failed to initialise: {fmu.last_error()}") from None


def _accessor(fmu: LoadedFMU, var, operation: str):
    """fmpy's get or set method for the variable's type (Enumeration: the Integer functions in FMI 2.0)."""
    if fmu.is_fmi3:
        return fmi3.accessor(fmu.slave, var, operation)
    return getattr(fmu.slave, operation + ("Integer" if var.type == "Enumeration" else var.type))


def get_value(fmu: LoadedFMU, var) -> float:
    """One variable of any connectable type, as a float (initialisation; the loop has its own readers)."""
    value = _accessor(fmu, var, "get")([var.valueReference])[0]
    return float(bool(value)) if var.type == "Boolean" else float(value)


def set_value(fmu: LoadedFMU, var, value: float) -> None:
    """Set one variable of any connectable type from a float, as the loop does (Integer: nearest, clipped to
    32 bits; Boolean: non-zero is true)."""
    if var.type in ("Real", "Float64"):
        converted = value
    elif var.type == "Boolean":
        converted = value != 0
    else:
        converted = int(round(min(max(value, -2 ** 31), 2 ** 31 - 1)))
    _accessor(fmu, var, "set")([var.valueReference], [converted])


def settable(var) -> bool:
    """Whether the scenario may give the variable a value: FMI 2.0 (section 4.2.4, as FMI 3.0) allows fmi2SetXXX
    in the Instantiated state on a non-constant variable with initial exact or approx (a parameter's default is
    exact) and, in initialisation mode, on an input. An output or local with a start value may so be given one."""
    initial = var.initial or ("exact" if var.causality == "parameter" else None)
    return var.variability != "constant" and (var.causality == "input" or initial in ("exact", "approx"))


def set_values(fmu: LoadedFMU, values: dict) -> None:
    """Parameters and start values, each by its declared type (checked before: ``check.value_problems``)."""
    for name, value in values.items():
        var = fmu.variable(name)
        convert = bool if var.type == "Boolean" else str if var.type == "String" else \
            float if var.type in ("Real", "Float64", "Float32") else int
        try:
            _accessor(fmu, var, "set")([var.valueReference], [convert(value)])
        except Exception:
            raise FMUError(f"FMU '{fmu.name}': cannot set {name} = {value!r}: {fmu.last_error()}") from None


def free(fmu: LoadedFMU) -> None:
    if fmu.slave is not None:
        try:
            fmu.slave.terminate()
        except Exception:
            pass
        try:
            fmu.slave.freeInstance()
        except Exception:
            pass
        fmu.slave = None
    fmi3.forget(fmu.logger_key)
    fmu.adapter = None
    extracted.release(fmu.unzipped)
    fmu.unzipped = None
