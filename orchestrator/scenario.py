"""Scenario YAML: load, override (--set), expand the benchmark layer, resolve shared values, validate.

Every problem is reported on one line naming the file and the key; all problems are collected before the
run is refused. See docs/scenarios.md and docs/reference/scenario.md.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from . import excitation as exc
from .benchmark.expand import BenchmarkError, expand
from .benchmark.reference import mismatch as reference_mismatch
from .master import Connection, Interlock, System

TAU = 1.0 / 4096.0
TOP_KEYS = {"extends", "description", "tau", "stop_time", "benchmark", "values", "fmus", "excitations", "connections", "log",
            "evaluation", "output", "provenance", "interlocks", "coupling_scheme", "algebraic_loops"}
INTERLOCK_KEYS = {"signal", "minus", "limit", "action", "optional"}
FMU_KEYS = {"model", "fmu", "parameters", "use", "rate", "map", "step", "tolerance"}
CONNECTION_OPTIONS = ("delay", "scale", "offset", "convert", "units")  # any-FMU keys, see _any_fmu_keys
OUTPUT_KEYS = {"folder", "format", "precision", "plots"}
LOG_KEYS = {"signals", "optional", "every", "monitor"}
EVALUATION_KEYS = {"criteria", "designated", "reference", "experimental", "tracking"}


class ScenarioError(ValueError):
    """Bad input; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


@dataclass
class Scenario:
    path: Path | None
    data: dict          # the fully resolved scenario (what run.json stores)
    system: System
    evaluation: dict
    output: dict


def _suggest(key: str, known) -> str:
    close = difflib.get_close_matches(str(key), sorted(known), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """YAML 1.1 reads 1e-9 (no dot) as a string; engineers write it everywhere: read it as the number."""


def _mapping_without_duplicates(loader, node, deep=False):
    keys = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in keys:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key '{key}' (line {mark.line + 1})", mark)
        keys.add(key)
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_without_duplicates)
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", re.compile(
    r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?|[0-9][0-9_]*[eE][-+]?[0-9]+|\.[0-9_]+(?:[eE][-+]?[0-9]+)?)$"),
    list("-+0123456789."))


def _parse_scalar(text: str) -> Any:
    return yaml.load(text, Loader=_Loader) if text.strip() else ""


def apply_set(data: dict, assignment: str) -> None:
    """``a.b.c=value``: set a scalar at a dotted path (list items by index), creating mappings as needed."""
    path, eq, value = assignment.partition("=")
    if not eq or not path:
        raise ScenarioError([f"--set {assignment!r}: expected dotted.path=value"])
    keys = path.split(".")
    node: Any = data
    for depth, key in enumerate(keys[:-1]):
        if isinstance(node, list):
            try:
                node = node[int(key)]
            except (ValueError, IndexError):
                raise ScenarioError([f"--set {path}: '{key}' is not an index of the list at "
                                     f"{'.'.join(keys[:depth]) or 'top'}"]) from None
        else:
            node = node.setdefault(key, {})
            if not isinstance(node, (dict, list)):
                raise ScenarioError([f"--set {path}: {'.'.join(keys[:depth + 1])} is a scalar"])
    last = keys[-1]
    parsed = _parse_scalar(value)
    if isinstance(node, list):
        try:
            node[int(last)] = parsed
        except (ValueError, IndexError):
            raise ScenarioError([f"--set {path}: '{last}' is not an index of the list"]) from None
    else:
        node[last] = parsed


def _merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def read_yaml(path: Path, _chain: tuple = ()) -> dict:
    """A scenario file; ``extends: other.yaml`` starts from that file (deep-merged, this file wins), so
    scenarios that differ in a few keys share the rest. Paths in a file are relative to that file."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError([f"{path}: cannot read the scenario ({e.strerror if isinstance(e, OSError) else e})"]) \
            from None
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError([f"{path}:{where}: malformed YAML: {getattr(e, 'problem', e)}"]) from None
    if not isinstance(data, dict):
        raise ScenarioError([f"{path}: a scenario is a mapping of keys (tau, fmus, connections, ...)"])
    if "extends" not in data:
        return data
    base_path = (path.parent / str(data.pop("extends"))).resolve()
    if base_path in _chain:
        raise ScenarioError([f"{path}: extends: {base_path} extends itself (through {', '.join(map(str, _chain))})"])
    if not base_path.is_file():
        raise ScenarioError([f"{path}: extends: file not found: {base_path}"])
    base = read_yaml(base_path, _chain + (path.resolve(),))
    for section, key in (("fmus", "fmu"), ("excitations", "file")):
        for entry in (base.get(section) or {}).values():
            if isinstance(entry, dict) and key in entry:
                entry[key] = str((base_path.parent / str(entry[key])).resolve())
    return _merge(base, data)


def resolve(data: dict, sets: list[str] = (), path: Path | None = None) -> dict:
    """Apply overrides and the benchmark layer; return the explicit scenario (still unvalidated)."""
    data = copy.deepcopy(data)
    for s in sets:
        if s.startswith("benchmark."):
            apply_set(data, s)
    if "benchmark" in data:
        if not isinstance(data["benchmark"], dict):
            raise ScenarioError([f"{path}: benchmark: expected a mapping"])
        try:
            expanded = expand(data["benchmark"], path.parent if path else None)
        except BenchmarkError as e:
            raise ScenarioError([f"{path}: {e}"]) from None
        own = {k: v for k, v in data.items() if k != "benchmark"}
        # an FMU entry naming its own model or file replaces the expanded one (a drop-in plant has its own
        # parameters); any other entry is merged into it
        replaced = {n: e for n, e in (own.get("fmus") or {}).items() if isinstance(e, dict) and ({"model", "fmu"} & set(e))}
        for name in replaced:
            expanded["fmus"].pop(name, None)
        data = _merge(expanded, own)
        data["provenance"] = expanded["provenance"]
        data["provenance"]["reference"].update(reference_mismatch(data))  # a drop-in plant: say which reference
    for s in sets:
        if not s.startswith("benchmark."):
            apply_set(data, s)
    return data


def _resolve_refs(value: Any, values: dict, where: str, problems: list[str]) -> Any:
    """'$group.key' strings take the value of values.group.key."""
    if isinstance(value, str) and value.startswith("$"):
        node: Any = values
        for key in value[1:].split("."):
            if not isinstance(node, dict) or key not in node:
                problems.append(f"{where}: '{value}' does not name an entry of 'values'")
                return value
            node = node[key]
        return node
    if isinstance(value, list):
        return [_resolve_refs(v, values, where, problems) for v in value]
    if isinstance(value, dict):
        return {k: _resolve_refs(v, values, f"{where}.{k}", problems) for k, v in value.items()}
    return value


def _flatten_parameter(name: str, value: Any) -> dict[str, Any]:
    """M: [[..],[..]] -> M[1,1], M[1,2], ... (FMI structured names)."""
    if not isinstance(value, list):
        return {name: value}
    arr = np.asarray(value, dtype=float)
    return {f"{name}[{','.join(str(i + 1) for i in idx)}]": float(arr[idx]) for idx in np.ndindex(arr.shape)}


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def load(source: Path | str | dict, sets: list[str] = (), builtin_fmu=None) -> Scenario:
    """Load and validate a scenario file (or mapping); every problem is listed before anything runs."""
    path = None if isinstance(source, dict) else Path(source)
    raw = copy.deepcopy(source) if isinstance(source, dict) else read_yaml(path)
    data = resolve(raw, sets, path)
    base_dir = path.parent if path else Path.cwd()
    label = str(path) if path else "<scenario>"
    problems: list[str] = []

    def problem(key: str, text: str) -> None:
        problems.append(f"{label}: {key}: {text}")

    def unknown_keys(mapping, known, where: str = "", kind: str = "") -> None:
        for key in mapping:
            if key not in known:
                problem(f"{where}.{key}" if where else key, f"unknown key{kind}{_suggest(key, known)}")

    unknown_keys(data, TOP_KEYS)
    tau = data.get("tau", TAU)
    if not _is_number(tau) or tau <= 0:
        problem("tau", f"expected a positive number of seconds, got {tau!r}")
        tau = TAU
    values = data.get("values", {}) or {}
    if not isinstance(values, dict):
        problem("values", "expected a mapping of named groups")
        values = {}

    # FMUs
    fmus_spec = data.get("fmus")
    fmus: dict[str, tuple[Path, dict]] = {}
    rates: dict[str, int] = {}
    aliases: dict[str, dict[str, str]] = {}  # FMU -> {name the scenario uses: the FMU's variable}
    if not isinstance(fmus_spec, dict) or not fmus_spec:
        problem("fmus", "expected a mapping of at least one FMU")
        fmus_spec = {}
    for name, spec in fmus_spec.items():
        where = f"fmus.{name}"
        if not isinstance(spec, dict):
            problem(where, "expected a mapping with 'model' or 'fmu'")
            continue
        unknown_keys(spec, FMU_KEYS, where)
        params: dict[str, Any] = {}
        use = spec.get("use", []) or []
        if not isinstance(use, list) or not all(isinstance(g, str) for g in use):
            problem(f"{where}.use", "expected a list of group names of 'values'")
            use = []
        for group in use:
            if group not in values or not isinstance(values[group], dict):
                problem(f"{where}.use", f"'{group}' is not a group in 'values'{_suggest(group, values)}")
            else:
                params.update(values[group])
        own = spec.get("parameters", {}) or {}
        if not isinstance(own, dict):
            problem(f"{where}.parameters", "expected a mapping name: value")
            own = {}
        params.update(_resolve_refs(own, values, f"{where}.parameters", problems))
        flat: dict[str, Any] = {}
        for pname, pvalue in params.items():
            if not isinstance(pvalue, (int, float, bool, str, list)):
                problem(f"{where}.parameters.{pname}", f"expected a number, boolean or list, got {pvalue!r}")
                continue
            try:
                flat.update(_flatten_parameter(pname, pvalue))
            except (TypeError, ValueError):
                problem(f"{where}.parameters.{pname}", "expected a number or a (nested) list of numbers")
        if ("model" in spec) == ("fmu" in spec):
            problem(where, "give exactly one of 'model' (a built-in model) or 'fmu' (a path to a .fmu)")
            continue
        if not isinstance(spec.get("model", spec.get("fmu")), str):
            problem(f"{where}.{'model' if 'model' in spec else 'fmu'}", "expected a name or a path")
            continue
        if "fmu" in spec:
            fmu_file = (base_dir / str(spec["fmu"])).resolve()
            if not fmu_file.is_file():
                problem(f"{where}.fmu", f"file not found: {fmu_file}")
                continue
        else:
            try:
                fmu_file = builtin_fmu(spec["model"]) if builtin_fmu else Path(spec["model"])
            except KeyError:
                from fmus.build import builtin_names
                problem(f"{where}.model", f"'{spec['model']}' is not a built-in model"
                                          f"{_suggest(spec['model'], builtin_names())}")
                continue
        mapping = spec.get("map") or {}
        if not (isinstance(mapping, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in mapping.items())):
            problem(f"{where}.map", "expected a mapping of names the scenario uses to this FMU's variables, "
                                    "e.g. {y_gc: cmd_m, x_m: lvdt}")
        else:
            aliases[name] = mapping
        rate = spec.get("rate", 1)
        if not (isinstance(rate, int) and not isinstance(rate, bool) and rate >= 1):
            problem(f"{where}.rate", f"expected a positive integer (steps per tau), got {rate!r}")
        else:
            rates[name] = rate
        fmus[name] = (fmu_file, flat)

    # excitations
    exc_spec = data.get("excitations", {}) or {}
    if not isinstance(exc_spec, dict):
        problem("excitations", "expected a mapping name: {type: ..., ...}")
        exc_spec = {}
    durations: dict[str, float] = {}
    exc_params: dict[str, tuple[str, dict]] = {}
    for name, spec in exc_spec.items():
        where = f"excitations.{name}"
        if name in fmus_spec:
            problem(where, f"'{name}' is also an FMU name; names must be unique")
            continue
        kind = spec.get("type") if isinstance(spec, dict) else None
        kind = kind if isinstance(kind, str) else None
        if kind not in exc.KINDS:
            problem(where, f"type must be one of {sorted(exc.KINDS)}{_suggest(kind, exc.KINDS) if kind else ''}")
            continue
        _, required, optional, integers = exc.KINDS[kind]
        known = required | optional | {"type"} | ({"file"} if kind == "record" else set())
        unknown_keys(spec, known, where, f" for a {kind}")
        params = {k: v for k, v in spec.items() if k in known - {"type"}}
        bad = False
        for key in sorted(required | optional):
            if key not in params:
                if key in required:
                    problem(f"{where}.{key}", f"a {kind} needs {key}")
                    bad = True
                continue
            value = params[key]
            if key in integers and not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
                problem(f"{where}.{key}", f"expected a non-negative integer, got {value!r}")
                bad = True
            elif not _is_number(value):
                problem(f"{where}.{key}", f"expected a number, got {value!r}")
                bad = True
            elif key in ("T", "duration", "power", "sample_time", "sample_rate") and value <= 0:
                problem(f"{where}.{key}", f"expected a positive number, got {value!r}")
                bad = True
        if kind == "record":
            if "file" not in spec:
                problem(f"{where}.file", "a record needs file")
                continue
            params["file"] = spec["file"] = str((base_dir / str(spec["file"])).resolve())
        if bad:
            continue
        try:
            duration = exc.natural_duration(kind, params)
        except exc.ExcitationError as e:
            problem(f"{where}.file", str(e))
            continue
        if duration is not None:
            durations[name] = duration
        exc_params[name] = (kind, params)
    sources = {f"{name}.{ch}" if ch else name for name, (kind, _) in exc_params.items()
               for ch in exc.CHANNELS.get(kind, ("",))}

    stop_time = data.get("stop_time", max(durations.values()) if durations else None)
    if stop_time is None and len(exc_params) < len(exc_spec):
        stop_time = tau  # an excitation with a problem of its own (reported) would have given it
    elif stop_time is None:
        problem("stop_time", "no excitation gives a duration: set stop_time")
    elif not _is_number(stop_time) or stop_time < tau:
        problem("stop_time", f"expected at least one step ({tau} s), got {stop_time!r}")

    def rename(ref):
        """plant.x_m -> plant.lvdt where the plant's map says so (a drop-in FMU with its own names)."""
        if not isinstance(ref, str):
            return ref
        fmu, dot, var = ref.partition(".")
        return f"{fmu}.{aliases[fmu].get(var, var)}" if dot and fmu in aliases else ref

    # connections
    connections = []
    conn_spec = data.get("connections", []) or []
    if not isinstance(conn_spec, list):
        problem("connections", "expected a list of {from, to, coupling}")
        conn_spec = []
    for k, c in enumerate(conn_spec):
        where = f"connections[{k}]"
        if not isinstance(c, dict) or "from" not in c or "to" not in c:
            problem(where, "expected {from: fmu.output or excitation, to: fmu.input}")
            continue
        unknown_keys(c, ("from", "to", "coupling", *CONNECTION_OPTIONS), where)
        src = str(c["from"])
        head = src.partition(".")[0]
        # an FMU or excitation entry with a problem of its own is still a name connections may use (no cascade)
        valid_excitation = head in exc_params
        if src not in sources and (head not in fmus_spec and head not in exc_spec or valid_excitation):
            problem(f"{where}.from", f"'{src}' is neither an excitation signal nor fmu.variable of a known FMU"
                                     f"{_suggest(src, list(sources) + list(fmus))}")
        if str(c["to"]).partition(".")[0] not in fmus_spec:
            problem(f"{where}.to", f"'{c['to']}' is not fmu.variable of a known FMU")
        if not isinstance(c.get("coupling"), (str, type(None))):
            problem(f"{where}.coupling", f"expected hold, extrapolate or exact, got {c['coupling']!r}")
            continue
        connections.append(Connection(rename(src), rename(str(c["to"])), c.get("coupling"),
                                      **{k: c[k] for k in CONNECTION_OPTIONS if k in c}))

    def section(key: str, kind: type, default):
        value = data.get(key, default)
        value = default if value is None else value
        if not isinstance(value, kind):
            problem(key, f"expected a {'mapping' if kind is dict else 'list'}, got {value!r}")
            return default
        return value

    def names(value, where: str) -> list[str]:
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            problem(where, "expected a list of signal names fmu.variable")
            return []
        return value

    log_spec = section("log", dict, {})
    unknown_keys(log_spec, LOG_KEYS, "log")
    every = log_spec.get("every", 1)
    if not isinstance(every, int) or isinstance(every, bool) or every < 1:
        problem("log.every", f"expected a positive integer, got {every!r}")
        every = 1
    evaluation = section("evaluation", dict, {}) or {"criteria": False}
    for key in ("designated", "reference"):
        evaluation[key] = names(evaluation.get(key, []), f"evaluation.{key}")
    if not isinstance(evaluation.get("experimental") or {}, dict) or \
            not all(isinstance(v, (str, type(None))) for v in (evaluation.get("experimental") or {}).values()):
        problem("evaluation.experimental", "expected {estimated: signal, measured: signal, true: signal}")
        evaluation["experimental"] = {}
    evaluation = {k: [rename(x) for x in v] if isinstance(v, list) else
                  {kk: [rename(x) for x in vv] if isinstance(vv, list) else rename(vv) for kk, vv in v.items()}
                  if isinstance(v, dict) else v for k, v in evaluation.items()}
    unknown_keys(evaluation, EVALUATION_KEYS, "evaluation")
    signals = [rename(x) for x in names(log_spec.get("signals", []), "log.signals")]
    optional = [rename(x) for x in names(log_spec.get("optional", []), "log.optional")]  # where the FMU has them
    monitor = log_spec.get("monitor") or {}
    if not (isinstance(monitor, dict) and all(isinstance(v, list) and all(isinstance(r, str) for r in v)
                                              for v in monitor.values())):
        problem("log.monitor", "expected a mapping chart label: [signal or 'a - b', ...]")
        monitor = {}
    monitor = {label: [" - ".join(rename(p.strip()) for p in r.split(" - ")) for r in refs]
               for label, refs in monitor.items()}
    optional += [p for refs in monitor.values() for r in refs for p in r.split(" - ")]
    if evaluation.get("criteria"):
        needed = list(evaluation.get("designated", [])) + list(evaluation.get("reference", []))
        optional += [v for v in (evaluation.get("experimental") or {}).values() if v]  # absent: that row is null
        if len(evaluation.get("designated", [])) != 3 or len(evaluation.get("reference", [])) != 3:
            problem("evaluation", "criteria need three 'designated' and three 'reference' floor displacements")
        signals += [s for s in needed if s not in signals]
    tracking = evaluation.get("tracking") or {}
    if not isinstance(tracking, dict) or not all(isinstance(v, list) and len(v) == 2 for v in tracking.values()):
        problem("evaluation.tracking", "expected a mapping label: [response signal, desired signal]")
    else:
        signals += [s for pair in tracking.values() for s in pair if s not in signals]
    interlocks = []
    il_spec = data.get("interlocks") or []
    if not isinstance(il_spec, list):
        problem("interlocks", "expected a list of {signal, limit, action}")
        il_spec = []
    for m, il in enumerate(il_spec):
        where = f"interlocks[{m}]"
        if not isinstance(il, dict):
            problem(where, "expected {signal: fmu.variable, limit: number, action: abort | warn}")
            continue
        unknown_keys(il, INTERLOCK_KEYS, where)
        refs = [rename(il.get("signal")), rename(il.get("minus"))]
        if not isinstance(refs[0], str) or refs[0].partition(".")[0] not in fmus_spec:
            problem(f"{where}.signal", f"expected fmu.variable of a known FMU, got {il.get('signal')!r}")
            continue
        if refs[1] is not None and (not isinstance(refs[1], str) or refs[1].partition(".")[0] not in fmus_spec):
            problem(f"{where}.minus", f"expected fmu.variable of a known FMU, got {il.get('minus')!r}")
            continue
        if not _is_number(il.get("limit")) or il["limit"] <= 0:
            problem(f"{where}.limit", f"expected a positive number, got {il.get('limit')!r}")
            continue
        if il.get("action", "abort") not in ("abort", "warn"):
            problem(f"{where}.action", f"expected abort or warn, got {il.get('action')!r}")
            continue
        interlocks.append((Interlock(refs[0], float(il["limit"]), il.get("action", "abort"), refs[1]),
                           bool(il.get("optional", False))))
    output = {"folder": "runs/latest", "format": "parquet", "precision": "float64", "plots": True,
              **section("output", dict, {})}
    unknown_keys(output, OUTPUT_KEYS, "output")
    for key, choices in (("format", ("parquet", "csv", "mat")), ("precision", ("float64", "float32"))):
        if output[key] not in choices:
            problem(f"output.{key}", f"expected {' or '.join(choices)}, got {output[key]!r}")

    if problems:
        raise ScenarioError(problems)
    from .check import variables_of
    signals += [x for x in optional if x.partition(".")[0] in fmus
                and x.partition(".")[2] in variables_of(fmus[x.partition(".")[0]][0])]
    signals = list(dict.fromkeys(signals))  # each logged once, in the order first named

    def present(ref):
        fmu, _, var = ref.partition(".")
        return var in variables_of(fmus[fmu][0])

    # an optional interlock watches a diagnostic where the FMU has it (a drop-in plant may not)
    interlocks = [il for il, optional in interlocks if not optional or (present(il.signal) and
                                                                       (il.minus is None or present(il.minus)))]

    n_points = int(math.floor(stop_time / tau + 1e-9)) + 1
    t_grid = np.arange(n_points) * tau
    excitations = {}
    for name, (kind, params) in exc_params.items():
        try:
            channels = exc.generate(kind, t_grid, params)
        except exc.ExcitationError as e:
            raise ScenarioError([f"{label}: excitations.{name}: {e}"]) from None
        for channel, signal in channels.items():
            excitations[f"{name}.{channel}" if channel else name] = (signal.values, signal.slopes)
    data = dict(data, tau=tau, stop_time=stop_time)
    system = System(fmus=fmus, excitations=excitations, connections=connections, log=signals, tau=tau,
                    n_points=n_points, log_every=1, rates={k: v for k, v in rates.items() if v > 1},
                    interlocks=interlocks, **_any_fmu_keys(data, fmus_spec))
    from .check import check_system  # every FMU against what the scenario asks of it, before anything runs
    fmu_problems = check_system(system)
    if fmu_problems:
        raise ScenarioError([f"{label}: {p}" for p in fmu_problems])
    from .master import Wiring, WiringError, load_fmus
    try:  # loops, doubly driven inputs, couplings the ends cannot do: before anything runs or is written
        Wiring(system, load_fmus(system))
    except WiringError as e:
        raise ScenarioError([f"{label}: {p}" for p in e.problems]) from None
    return Scenario(path=path, data=data, system=system, evaluation=evaluation,
                    output=dict(output, every=every, monitor=monitor))


def _any_fmu_keys(data: dict, fmus_spec: dict) -> dict:
    """Pass-through of the any-FMU keys into System (their validation belongs to the scenario schema)."""
    return {"steps": {n: s["step"] for n, s in fmus_spec.items() if isinstance(s, dict) and "step" in s},
            "tolerances": {n: s["tolerance"] for n, s in fmus_spec.items() if isinstance(s, dict) and "tolerance" in s},
            "coupling_scheme": data.get("coupling_scheme", "gauss_seidel"),
            "loop_solver": data.get("algebraic_loops")}
