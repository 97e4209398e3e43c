"""Pre-run check of every FMU a scenario names, against what the scenario asks of it.

FMI version, co-simulation support, a binary for this platform, the variables the scenario connects, logs and
sets (present, right causality and type), the units of connected variables where both ends declare one, and
the communication step where an FMU cannot vary it. Every mismatch is one line; nothing runs while any
remains.
"""

from __future__ import annotations

import math
import re
import zipfile
from functools import lru_cache
from pathlib import Path

import fmpy

from .errors import suggest
from .fmi3 import is_fmi3, unsupported

# binary file extension per platform folder (FMI 2.0 names, FMI 3.0 platform tuples)
EXTENSIONS = {"linux64": "so", "darwin64": "dylib", "win64": "dll", "x86_64-linux": "so", "aarch64-linux": "so",
              "x86_64-darwin": "dylib", "aarch64-darwin": "dylib", "x86_64-windows": "dll"}


def describe(path: Path):
    """(model description, problems) of an FMU file, without extracting it (read once per file version)."""
    path = Path(path)
    if path.is_dir():
        return None, [f"{path}: is a folder (an unzipped FMU?): give the .fmu archive"]
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        return None, [f"{path}: file not found"]
    md, problems, _ = _describe(str(path), stamp)
    return md, list(problems)


def optional_inputs(path: Path) -> frozenset:
    path = Path(path)
    return _describe(str(path), path.stat().st_mtime_ns)[2]


@lru_cache(maxsize=64)
def _describe(file: str, stamp: int):
    from fmus.build import fmi_platform

    from .fmu import model_description
    path = Path(file)
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
    except (OSError, zipfile.BadZipFile):
        return None, (f"{path}: not an FMU (not a zip archive)",), frozenset()
    if "modelDescription.xml" not in names:
        return None, (f"{path}: not an FMU (no modelDescription.xml in the archive)",), frozenset()
    malformed = _malformed(path)
    if malformed:
        return None, (f"{path}: {malformed}",), frozenset()
    try:
        md = model_description(path)
        optional = frozenset(_optional_inputs(path))
    except Exception as e:  # fmpy raises several kinds for a broken XML
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        return None, (f"{path}: unreadable modelDescription.xml ({first})",), frozenset()
    problems = []
    if md.fmiVersion != "2.0" and not is_fmi3(md):
        problems.append(f"{path}: FMI {md.fmiVersion}, but the master runs FMI 2.0 and 3.0 co-simulation FMUs")
    elif md.coSimulation is None:
        others = " and ".join(k for k, i in (("Model Exchange", md.modelExchange),
                                             ("Scheduled Execution", getattr(md, "scheduledExecution", None))) if i)
        problems.append(f"{path}: supports {others or 'no interface'} only; the master needs Co-Simulation")
    elif not md.coSimulation.modelIdentifier:
        problems.append(f"{path}: its CoSimulation element has no modelIdentifier (the name of the binary)")
    else:
        platform = fmpy.platform_tuple if is_fmi3(md) else fmi_platform()
        binary = f"binaries/{platform}/{md.coSimulation.modelIdentifier}.{EXTENSIONS.get(platform, 'so')}"
        if binary not in names:
            have = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2})
            problems.append(f"{path}: no binary for this platform ({binary} missing; has: {', '.join(have) or 'none'})")
        else:
            problems += _guid_mismatch(path, binary, md.guid)
    return md, tuple(problems), optional


GUID = re.compile(rb"\{[0-9a-fA-F]{8}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{12}\}")


def _guid_mismatch(path: Path, binary: str, guid: str) -> list[str]:
    """A binary that holds GUIDs (most exporters compile theirs in), none of them the XML's, was built for
    another modelDescription.xml; one that holds none is checked by the FMU itself at instantiation, and so is
    a token that is no GUID (FMI 3.0's instantiationToken may be any string)."""
    if not GUID.fullmatch(guid.encode()):
        return []
    with zipfile.ZipFile(path) as z:
        found = {g.decode() for g in GUID.findall(z.read(binary))}
    if found and guid not in found:
        return [f"{path}: GUID mismatch: modelDescription.xml says {guid}, the binary was built for "
                f"{', '.join(sorted(found))}"]
    return []


def _malformed(path: Path) -> str | None:
    """What makes modelDescription.xml no FMI 2.0/3.0 description before fmpy reads it (fmpy's messages for
    these are Python's: "int() argument must be ... 'NoneType'"); None when fmpy may read it."""
    import xml.etree.ElementTree as ET
    try:
        with zipfile.ZipFile(path) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
    except ET.ParseError:
        return None  # fmpy names the XML syntax error
    version = root.get("fmiVersion")
    if version != "2.0" and not (version or "").startswith("3."):
        return f"FMI {version or '(no fmiVersion)'}, but the master runs FMI 2.0 and 3.0 co-simulation FMUs"
    for k, variable in enumerate(root.iterfind("./ModelVariables/*"), 1):
        missing = [a for a in ("name", "valueReference") if variable.get(a) is None]
        if missing:
            which = f"'{variable.get('name')}'" if variable.get("name") else f"#{k}"
            return f"variable {which} has no {' and no '.join(missing)} in modelDescription.xml"
    return None


def _optional_inputs(path: Path) -> set[str]:
    """Inputs the FMU declares optional (vendor annotation of the rths build tool); other FMUs declare none."""
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    node = root.find("./VendorAnnotations/Tool[@name='rths']/OptionalInputs")
    return set((node.get("names") or "").split()) if node is not None else set()


def variables_of(path: Path) -> set[str]:
    """The variable names of an FMU (empty if it cannot be read: check_system reports why)."""
    md, _ = describe(path)
    return {v.name for v in md.modelVariables} if md else set()


def check_fmu(name: str, path: Path, parameters: dict, uses: dict[str, set], tau: float) -> list[str]:
    """uses: variable -> the roles the scenario gives it: "input", "output", "any" (logged or watched)."""
    from .fmu import settable
    md, problems = describe(path)
    if md is None or problems:
        return [f"FMU '{name}': {p}" for p in problems]
    clocks = [v.name for v in md.modelVariables if v.type == "Clock"]
    if clocks:  # without event mode its clocked partitions would never run: the whole FMU, in one line
        return [f"FMU '{name}' has Clock variables ({', '.join(clocks)}); the master runs fixed-step "
                f"co-simulation without clocks"]
    variables = {v.name: v for v in md.modelVariables}
    for var, roles in uses.items():
        v = variables.get(var)
        wrong = sorted(r for r in roles if r != "any" and v is not None and v.causality != r)
        if v is None:
            problems.append(f"FMU '{name}' ({Path(path).name}) has no variable '{var}'{suggest(var, variables)}")
        elif wrong:
            problems.append(f"FMU '{name}': '{var}' is a{'n' if v.causality[0] in 'aeiou' else ''} {v.causality}; "
                            f"the scenario uses it as an {wrong[0]}")
        elif is_fmi3(md) and unsupported(v):
            problems.append(f"FMU '{name}': '{var}' is {unsupported(v)}")
        elif not is_fmi3(md) and v.type not in CONNECTABLE:
            problems.append(f"FMU '{name}': '{var}' is {v.type}; only {', '.join(CONNECTABLE)} variables are "
                            f"connected, logged and watched")
    for var, value in _lists_regrouped(parameters, variables).items():
        v = variables.get(var)
        if v is None:
            problems.append(f"FMU '{name}' ({Path(path).name}) has no parameter '{var}'{suggest(var, variables)}")
        elif not settable(v):  # FMI: inputs, and variables with initial exact or approx (docs/any-fmu.md)
            problems.append(f"FMU '{name}': '{var}' is a {v.variability} {v.causality} with no start value to set")
        else:
            problems += [f"FMU '{name}': parameter '{var}' {p}" for p in value_problems(v, value)]
    cs = md.coSimulation
    step = md.defaultExperiment.stepSize if md.defaultExperiment else None
    if not cs.canHandleVariableCommunicationStepSize and step and abs(float(step) - tau) > 1e-12 * tau:
        problems.append(f"FMU '{name}': needs a fixed communication step of {step} s, the scenario steps it at {tau} s")
    return problems


STRUCTURED = re.compile(r"(.+)\[[0-9,]+\]")


def unconnected_inputs(path: Path, parameters: dict, uses: dict[str, set]) -> list[str]:
    """The FMU's inputs the scenario neither connects nor sets (nor the FMU marks as optional)."""
    connected = {var for var, roles in uses.items() if "input" in roles}
    return [v.name for v in describe(path)[0].modelVariables if v.causality == "input" and v.name not in connected
            and v.name not in parameters and v.name not in optional_inputs(path)]


def _lists_regrouped(parameters: dict, variables: dict) -> dict:
    """The scenario flattens a YAML list to FMI 2.0 structured names (M[1,1], ...); for an FMU that has no such
    names, the elements are one list value again, so that its problem is one line about the parameter."""
    regrouped = {}
    for var, value in parameters.items():
        base = STRUCTURED.fullmatch(var)
        if var in variables or base is None:
            regrouped[var] = value
        else:
            regrouped.setdefault(base[1], []).append(value)
    return regrouped


CONNECTABLE = ("Real", "Integer", "Boolean", "Enumeration")
INT32 = (-2 ** 31, 2 ** 31 - 1)
# the range of every integer type (an Enumeration, FMI 2.0 or 3.0: 32 bits)
INTEGERS = {"Integer": INT32, "Enumeration": INT32, "Int32": INT32, "Int8": (-2 ** 7, 2 ** 7 - 1),
            "UInt8": (0, 2 ** 8 - 1), "Int16": (-2 ** 15, 2 ** 15 - 1), "UInt16": (0, 2 ** 16 - 1),
            "UInt32": (0, 2 ** 32 - 1), "Int64": (-2 ** 63, 2 ** 63 - 1), "UInt64": (0, 2 ** 64 - 1)}
REALS = ("Real", "Float64", "Float32")
FLOAT32 = 3.4028234663852886e38  # the largest finite single-precision number
# the range of every numeric type narrower than the Python value (the integers, and single precision)
RANGES = {**INTEGERS, "Float32": (-FLOAT32, FLOAT32)}


def value_problems(v, value) -> list[str]:
    """What is wrong with setting an FMU variable (fmpy ScalarVariable) to a scenario value: its declared type,
    finite, within the declared min and max and the range of its type (integers, single precision)."""
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(value, list) and not getattr(v, "dimensions", None):
        return [f"is a scalar {v.type}; got a list (give one value)"]
    if getattr(v, "dimensions", None) or v.type in ("Binary", "Clock"):
        return [f"is {'an array' if v.dimensions else v.type}; the master sets scalar Float, Int, Boolean, "
                f"String and Enumeration parameters only"]
    if v.type == "Boolean":
        return [] if isinstance(value, bool) else [f"is Boolean; got {value!r} (use true or false)"]
    if v.type == "String":
        return [] if isinstance(value, str) else [f"is String; got {value!r} (quote it)"]
    items = _items(v)
    if items and (isinstance(value, bool) or value not in items.values()):
        return [f"= {value!r} is not an item of {v.declaredType.name}; give an item value: "
                + ", ".join(f"{k} ({n})" for n, k in items.items())]
    if v.type in INTEGERS and not (number and float(value).is_integer()):
        return [f"is {v.type}; got {value!r} (give an integer)"]
    if v.type in REALS and not number:
        return [f"is {v.type}; got {value!r} (give a number)"]
    if not math.isfinite(value):
        return [f"is {value!r}; it must be finite"]
    low, high = _limit(v, "min"), _limit(v, "max")
    if v.type in RANGES:
        lowest, highest = RANGES[v.type]
        low, high = max(low, lowest) if low is not None else lowest, min(high, highest) if high is not None \
            else highest
    if (low is not None and value < low) or (high is not None and value > high):
        def bound(x, infinite):  # an integer type's bounds whole (2147483647, not 2.14748e+09)
            return infinite if x is None else str(int(x)) if v.type in INTEGERS else f"{x:g}"
        return [f"= {value!r} is outside its declared range [{bound(low, '-inf')}, {bound(high, 'inf')}]"]
    return []


def _items(v) -> dict[str, int]:
    """An Enumeration's items, name -> value (empty for other types)."""
    if v.type != "Enumeration" or v.declaredType is None:
        return {}
    return {item.name: int(item.value) for item in getattr(v.declaredType, "items", [])}


def _limit(v, which: str) -> float | None:
    """The variable's own min/max, else its declared type's."""
    x = getattr(v, which, None)
    if x is None and v.declaredType is not None:
        x = getattr(v.declaredType, which, None)
    try:
        return None if x is None else float(x)
    except (TypeError, ValueError):
        return None


def _shape(v) -> str:
    """An FMI 3.0 array's dimensions, e.g. [3] or [n] (a dimension given by another variable)."""
    if not getattr(v, "dimensions", None):
        return ""
    return "[" + ",".join(str(d.start) if d.start is not None else getattr(d.variable, "name", "?")
                          for d in v.dimensions) + "]"


def unit_of(path: Path, var: str) -> str | None:
    md, _ = describe(path)
    v = next((v for v in md.modelVariables if v.name == var), None) if md else None
    return getattr(v, "unit", None) or (v.declaredType.unit if v is not None and v.declaredType is not None
                                         and hasattr(v.declaredType, "unit") else None)


def check_system(system) -> list[str]:
    """Every problem of every FMU of a System, one line each."""
    uses: dict[str, dict[str, set]] = {name: {} for name in system.fmus}

    def use(ref: str, role: str) -> None:
        fmu, _, var = ref.partition(".")
        if fmu in uses and var:
            uses[fmu].setdefault(var, set()).add(role)

    for c in system.connections:
        if c.source not in system.excitations:
            use(c.source, "output")
        use(c.target, "input")
    for ref in system.log:
        if ref not in system.excitations:
            use(ref, "any")
    for il in system.interlocks:
        for ref in (il.signal, il.minus):
            if ref:
                use(ref, "any")
    problems, loose = [], {}
    for name, (path, parameters) in system.fmus.items():
        step = system.steps.get(name, system.tau / system.rates.get(name, 1))
        fmu_problems = check_fmu(name, path, parameters, uses[name], step)
        problems += fmu_problems
        if not fmu_problems:
            loose[name] = unconnected_inputs(path, parameters, uses[name])
    loose = {name: inputs for name, inputs in loose.items() if inputs}
    if loose:  # one line however many: a connections list that replaced a whole one leaves inputs of every FMU
        n = sum(map(len, loose.values()))
        problems.append(f"input{'s' if n > 1 else ''} not connected: "
                        + "; ".join(f"FMU '{name}': {', '.join(map(repr, inputs))}" for name, inputs in loose.items())
                        + f" (connect {'them' if n > 1 else 'it'}, or give {'their values' if n > 1 else 'its value'} under the "
                           f"FMU's parameters)")
    if problems:
        return problems
    for c in system.connections:  # units, where both ends declare one
        if c.source in system.excitations or c.units == "convert" or (c.scale, c.offset) != (1.0, 0.0):
            continue  # converted or scaled on purpose
        (sf, sv), (df, dv) = c.source.split(".", 1), c.target.split(".", 1)
        a, b = unit_of(system.fmus[sf][0], sv), unit_of(system.fmus[df][0], dv)
        if a and b and a != b:
            problems.append(f"connection {c.source} -> {c.target}: unit {a} into unit {b}")
    return problems


def info(path: Path, brief: bool = False) -> tuple[list[str], list[str]]:
    """(lines, problems) of ``rths fmus info``: the FMU's capabilities and every variable (inputs and outputs
    only with ``brief``) with causality, variability, type, unit, start and description, names never cut."""
    md, problems = describe(path)
    if md is None or problems:
        return [], problems
    cs, de = md.coSimulation, md.defaultExperiment
    lines = [f"{md.modelName}  (FMI {md.fmiVersion} co-simulation, {md.generationTool or 'unknown tool'})",
             f"  {'instantiation token' if is_fmi3(md) else 'GUID'} {md.guid}",
             f"  variable step: {bool(cs.canHandleVariableCommunicationStepSize)}, interpolates inputs: "
             f"{'no (FMI 3.0 has no input derivatives)' if is_fmi3(md) else bool(cs.canInterpolateInputs)}, "
             f"output derivatives up to order {cs.maxOutputDerivativeOrder or 0}, "
             f"state get/set: {bool(cs.canGetAndSetFMUstate)}"]
    if de is not None:
        lines.append("  default experiment: " + ", ".join(f"{k} {getattr(de, k)}" for k in
                                                          ("startTime", "stopTime", "stepSize", "tolerance")
                                                          if getattr(de, k) is not None))
    shown = [v for v in md.modelVariables if not brief or v.causality in ("input", "output")]
    rows = [("name", "causality", "variability", "type", "unit", "start", "description")]
    rows += [(v.name, v.causality, v.variability, v.type + _shape(v), unit_of(path, v.name) or "",
              "" if v.start is None else str(v.start), v.description or "") for v in shown]
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]) - 1)]
    lines += [""] + ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)) + "  " + r[-1] for r in rows]
    return [line.rstrip() for line in lines], []
