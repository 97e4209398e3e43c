"""What the schema cannot say about a scenario's sections: names that must exist (models, files, groups, FMUs,
signals) and values that depend on other sections. Each builder reads one section of a scenario whose types
are already checked and appends "where: problem" lines; a section that refers to one with problems of its own
is not checked against it (one root cause, one line)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import excitation as exc
from .errors import suggest
from .master import Connection, Interlock
from .safe_stop import SafeStop


COLLECTIONS = ("fmus", "excitations", "connections", "interlocks")  # an entry with problems spoils only itself


@dataclass
class Context:
    data: dict
    base_dir: Path
    problems: list                             # the schema's, then the builders' "where: problem" lines
    bad: set = field(default_factory=set)      # sections (and entries of COLLECTIONS) with problems of their own
    aliases: dict = field(default_factory=dict)  # FMU -> {name the scenario uses: the FMU's variable}

    def __post_init__(self):
        for line in self.problems:
            where = line.split(": ", 1)[0]
            entry = re.match(r"^[^.\[]+(\.[^.\[]+|\[\d+\])?", where).group(0)
            section = re.split(r"[.\[]", where, maxsplit=1)[0]
            self.bad.add(entry if section in COLLECTIONS and entry != section else section)

    def section(self, key: str, default):
        """A top-level section whose types are right, else ``default`` (its problems are reported already)."""
        value = self.data.get(key)
        return default if key in self.bad or value is None else value

    def entries(self, key: str):
        """(name or index, entry) of a collection's entries whose types are right."""
        value = self.section(key, {})
        items = value.items() if isinstance(value, dict) else enumerate(value)
        label = (lambda k: f"{key}.{k}") if isinstance(value, dict) else (lambda k: f"{key}[{k}]")
        return [(k, v) for k, v in items if label(k) not in self.bad]

    def names(self, key: str) -> set:
        """The names a section declares, even with problems in their entries (no knock-on problems)."""
        value = self.data.get(key)
        return set(value) if isinstance(value, dict) else set()

    def problem(self, where: str, text: str) -> None:
        self.problems.append(f"{where}: {text}")

    def rename(self, ref):
        """plant.x_m -> plant.lvdt where the plant's map says so (a drop-in FMU with its own names)."""
        if not isinstance(ref, str):
            return ref
        fmu, dot, var = ref.partition(".")
        return f"{fmu}.{self.aliases[fmu].get(var, var)}" if dot and fmu in self.aliases else ref


def _resolve_refs(value: Any, values: dict, where: str, ctx: Context) -> Any:
    """'$group.key' strings take the value of values.group.key."""
    if isinstance(value, str) and value.startswith("$"):
        node: Any = values
        for key in value[1:].split("."):
            if not isinstance(node, dict) or key not in node:
                ctx.problem(where, f"'{value}' does not name an entry of 'values'")
                return value
            node = node[key]
        return node
    if isinstance(value, dict):
        return {k: _resolve_refs(v, values, f"{where}.{k}", ctx) for k, v in value.items()}
    return value


def _flatten(name: str, value: Any, where: str, ctx: Context) -> dict[str, Any]:
    """M: [[..],[..]] -> M[1,1], M[1,2], ... (FMI structured names)."""
    if not isinstance(value, list):
        return {name: value}
    try:
        arr = np.asarray(value, dtype=float)
    except ValueError:
        ctx.problem(where, "expected a rectangular (nested) list of numbers: every row of the same length")
        return {}
    return {f"{name}[{','.join(str(i + 1) for i in idx)}]": float(arr[idx]) for idx in np.ndindex(arr.shape)}


def fmus(ctx: Context, builtin_fmu) -> dict[str, tuple[Path, dict]]:
    """name -> (FMU file, flat parameters)."""
    values = ctx.section("values", {})
    if "fmus" in ctx.bad or "values" in ctx.bad:
        return {}
    if not ctx.names("fmus"):
        ctx.problem("fmus", "expected at least one FMU (or a benchmark block)")
    out = {}
    for name, entry in ctx.entries("fmus"):
        where = f"fmus.{name}"
        params: dict[str, Any] = {}
        for group in entry.get("use") or []:
            if group not in values:
                ctx.problem(f"{where}.use", f"'{group}' is not a group in 'values'{suggest(group, values)}")
            else:
                params.update(values[group])
        params.update(_resolve_refs(entry.get("parameters") or {}, values, f"{where}.parameters", ctx))
        flat: dict[str, Any] = {}
        for pname, pvalue in params.items():
            flat.update(_flatten(pname, pvalue, f"{where}.parameters.{pname}", ctx))
        ctx.aliases[name] = entry.get("map") or {}
        path = _fmu_file(ctx, name, entry, builtin_fmu)
        if path is not None:
            out[name] = (path, flat)
    _unused_group_values(ctx, values)
    return out


def _unused_group_values(ctx: Context, values: dict) -> None:
    """A group, or a group's value, that reaches no FMU (none takes it; each sets it itself): unused, refused."""
    entries = dict(ctx.entries("fmus"))
    if len(entries) < len(ctx.names("fmus")):  # an entry with problems of its own may take the group too
        return
    referenced = {v for e in entries.values() for v in (e.get("parameters") or {}).values() if isinstance(v, str)}
    for group, keys in values.items():
        takers = [name for name, e in entries.items() if group in (e.get("use") or [])]
        if not takers and not any(r.startswith(f"${group}.") for r in referenced):
            ctx.problem(f"values.{group}", f"never used: no FMU takes the group (use: [{group}]) or one of its values")
        for key in keys if takers else ():
            if f"${group}.{key}" not in referenced and all(key in (entries[n].get("parameters") or {}) for n in takers):
                ctx.problem(f"values.{group}.{key}", f"never used: every FMU that takes the group sets {key} "
                            f"itself ({', '.join(f'fmus.{n}.parameters.{key}' for n in takers)}); remove one of them")


def _fmu_file(ctx: Context, name: str, entry: dict, builtin_fmu) -> Path | None:
    where = f"fmus.{name}"
    if ("model" in entry) == ("fmu" in entry):
        ctx.problem(where, "give exactly one of 'model' (a built-in model) or 'fmu' (a path to a .fmu)")
        return None
    if "fmu" in entry:
        path = (ctx.base_dir / entry["fmu"]).resolve()
        if not path.is_file():
            ctx.problem(f"{where}.fmu", f"{path} is a folder (an unzipped FMU?): give the .fmu archive"
                        if path.is_dir() else f"file not found: {path}")
            return None
        return path
    try:
        return builtin_fmu(entry["model"]) if builtin_fmu else Path(entry["model"])
    except KeyError:
        from fmus.build import builtin_names
        ctx.problem(f"{where}.model", f"'{entry['model']}' is not a built-in model"
                                      f"{suggest(entry['model'], builtin_names())}")
        return None


def array_shapes(ctx: Context, fmu_files: dict[str, tuple[Path, dict]], variables_of) -> None:
    """A list given for an array parameter has the FMU's shape (M[i,j] names tell it): no partial array."""
    for name, entry in ctx.entries("fmus"):
        if name not in fmu_files:
            continue
        params: dict = {}
        for group in entry.get("use") or []:
            params.update(ctx.section("values", {}).get(group, {}))
        params.update(entry.get("parameters") or {})
        names = variables_of(fmu_files[name][0])
        for pname, value in params.items():
            if not isinstance(value, list):
                continue
            pattern = re.compile(rf"^{re.escape(pname)}\[(\d+(?:,\d+)*)\]$")
            indices = [tuple(int(i) for i in m.group(1).split(",")) for m in map(pattern.match, names) if m]
            if not indices:
                continue
            declared = tuple(max(ix[d] for ix in indices) for d in range(len(indices[0])))
            given = np.shape(value)
            if given != declared:
                ctx.problem(f"fmus.{name}.parameters.{pname}", f"a {'x'.join(map(str, given))} array; the FMU's "
                            f"{pname} is {'x'.join(map(str, declared))}: give every element")


def excitations(ctx: Context) -> tuple[dict[str, tuple[str, dict]], dict[str, float]]:
    """(name -> (kind, parameters), name -> natural duration)."""
    out, durations = {}, {}
    for name, entry in ctx.entries("excitations"):
        where = f"excitations.{name}"
        if name in ctx.names("fmus"):
            ctx.problem(where, f"'{name}' is also an FMU name; names must be unique")
            continue
        kind = entry["type"]
        params = {k: v for k, v in entry.items() if k != "type"}
        if kind == "record":
            params["file"] = entry["file"] = str((ctx.base_dir / entry["file"]).resolve())
        try:
            duration = exc.natural_duration(kind, params)
        except exc.ExcitationError as e:
            ctx.problem(f"{where}.file", str(e))
            continue
        if duration is not None:
            durations[name] = duration
        out[name] = (kind, params)
    return out, durations


def sources_of(exc_params: dict) -> set[str]:
    return {f"{name}.{ch}" if ch else name for name, (kind, _) in exc_params.items()
            for ch in exc.KINDS[kind].channels}


def _parameters_of(ctx: Context, fmu: str) -> dict:
    """The values the scenario gives FMU ``fmu`` (none where that part of the file has problems of its own)."""
    fmus = ctx.data.get("fmus")
    entry = fmus.get(fmu) if isinstance(fmus, dict) else None
    values = entry.get("parameters") if isinstance(entry, dict) else None
    return values if isinstance(values, dict) else {}


def connections(ctx: Context) -> list[Connection]:
    fmu_names, exc_names = ctx.names("fmus"), ctx.names("excitations")
    # whole sections with problems, or no FMU at all: the names are unknown (that is the one problem)
    check_refs = not ({"fmus", "excitations"} & ctx.bad) and bool(fmu_names)
    # an excitation's signals follow from its type, even where its other keys have problems
    typed = {name: (e["type"], {}) for name, e in (ctx.data.get("excitations") or {}).items()
             if isinstance(e, dict) and e.get("type") in exc.KINDS and name not in fmu_names} if check_refs else {}
    sources = sources_of(typed)
    out = []
    for k, c in ctx.entries("connections"):
        where = f"connections[{k}]"
        src, dst = c["from"], c["to"]
        head = src.partition(".")[0]
        # an FMU or an excitation of unknown type is still a name connections may use (no knock-on problem)
        if check_refs and src not in sources and (head in typed or head not in fmu_names | exc_names):
            ctx.problem(f"{where}.from", f"'{src}' is neither an excitation signal nor fmu.variable of a known FMU"
                                         f"{suggest(src, sorted(sources | fmu_names))}")
        if check_refs and dst.partition(".")[0] not in fmu_names:
            ctx.problem(f"{where}.to", f"'{dst}' is not fmu.variable of a known FMU{suggest(dst, fmu_names)}")
        fmu, _, variable = dst.partition(".")
        if variable in _parameters_of(ctx, fmu):
            ctx.problem(f"{where}.to", f"'{dst}' is connected and also given under fmus.{fmu}.parameters: give one")
        options = {key: c[key] for key in ("delay", "scale", "offset", "convert", "units") if key in c}
        out.append(Connection(ctx.rename(src), ctx.rename(dst), c.get("coupling"), **options))
    return out


def monitor(ctx: Context) -> dict[str, list[str]]:
    """The live monitor's charts, in the FMUs' own names (each part of a difference 'a - b' renamed)."""
    charts = ctx.section("log", {}).get("monitor") or {}
    return {label: [" - ".join(ctx.rename(part.strip()) for part in ref.split(" - ")) for ref in refs]
            for label, refs in charts.items()}


def _monitor_names(ctx: Context) -> None:
    """Each signal of a chart names an FMU or an excitation (a typo would silently never be drawn; a variable
    the FMU lacks is left out, as the benchmark's charts name some that a drop-in plant may not have)."""
    known = set() if {"fmus", "excitations"} & ctx.bad else ctx.names("fmus") | ctx.names("excitations")  # no knock-on
    for label, refs in (ctx.section("log", {}).get("monitor") or {}).items():
        for i, part in ((i, part) for i, ref in enumerate(refs) for part in ref.split(" - ")):
            owner = part.partition(".")[0]
            if known and owner not in known:
                ctx.problem(f"log.monitor.{label}[{i}]", f"'{part}' names neither an FMU nor an excitation"
                            f"{suggest(owner, known)}")


def log_and_evaluation(ctx: Context) -> tuple[list[str], list[str], dict]:
    """(signals, optional signals, evaluation); the monitor's signals are logged where the FMUs have them."""
    log, given = ctx.section("log", {}), ctx.section("evaluation", {})
    for key in ("designated", "reference"):  # the resolved scenario lists both (run.json has always had them)
        given.setdefault(key, [])
    evaluation = dict(given) or {"criteria": False}
    for key in ("designated", "reference"):
        evaluation[key] = [ctx.rename(x) for x in evaluation[key]]
    if "experimental" in evaluation:
        evaluation["experimental"] = {k: ctx.rename(v) for k, v in (evaluation["experimental"] or {}).items()}
    if evaluation.get("tracking"):
        evaluation["tracking"] = {k: [ctx.rename(x) for x in v] for k, v in evaluation["tracking"].items()}
    if evaluation.get("validity"):
        evaluation["validity"] = _validity(ctx, evaluation["validity"])
    signals = [ctx.rename(x) for x in log.get("signals", [])]
    optional = [ctx.rename(x) for x in log.get("optional", [])]  # where the FMU has them
    _monitor_names(ctx)
    optional += [part for refs in monitor(ctx).values() for ref in refs for part in ref.split(" - ")]
    if evaluation.get("criteria"):
        optional += [v for v in (evaluation.get("experimental") or {}).values() if v]  # absent: that row is null
        if len(evaluation["designated"]) != 3 or len(evaluation["reference"]) != 3:
            ctx.problem("evaluation", "criteria need three 'designated' and three 'reference' floor displacements")
        signals += [s for s in evaluation["designated"] + evaluation["reference"] if s not in signals]
    signals += [s for pair in (evaluation.get("tracking") or {}).values() for s in pair if s not in signals]
    optional += [pair[k] for pair in (evaluation.get("validity") or {}).get("tracking", {}).values()
                 for k in ("response", "desired")]  # the verdict skips a pair the FMUs lack
    return signals, optional, evaluation


def _validity(ctx: Context, validity: dict) -> dict:
    """evaluation.validity in the FMUs' own names."""
    return {"tracking": {label: dict(pair, response=ctx.rename(pair["response"]), desired=ctx.rename(pair["desired"]))
                         for label, pair in (validity.get("tracking") or {}).items()},
            "saturations": [dict(s, signal=ctx.rename(s["signal"])) for s in validity.get("saturations") or []]}


def interlocks(ctx: Context) -> list[tuple[Interlock, bool]]:
    """(interlock, optional) pairs."""
    fmu_names = ctx.names("fmus")
    out = []
    for m, il in ctx.entries("interlocks"):
        refs = {key: ctx.rename(il.get(key)) for key in ("signal", "minus")}
        unknown = [key for key, ref in refs.items() if ref is not None and ref.partition(".")[0] not in fmu_names]
        for key in unknown if "fmus" not in ctx.bad and fmu_names else ():
            ctx.problem(f"interlocks[{m}].{key}", f"expected fmu.variable of a known FMU, got {il[key]!r}")
        if not unknown:
            out.append((Interlock(refs["signal"], float(il["limit"]), il.get("action", "abort"), refs["minus"],
                                  float(il.get("for", 0.0)), il.get("label", "")), bool(il.get("optional", False))))
    return out


def safe_stop(ctx: Context) -> SafeStop | None:
    """The plant's ramp after a stop, its command in the FMU's own name."""
    entry = ctx.section("safe_stop", None)
    if entry is None:
        return None
    fmu_names = ctx.names("fmus")
    if entry["command"].partition(".")[0] not in fmu_names:
        if "fmus" not in ctx.bad and fmu_names:
            ctx.problem("safe_stop.command", f"expected fmu.input of a known FMU, got {entry['command']!r}"
                                             f"{suggest(entry['command'], fmu_names)}")
        return None
    return SafeStop(ctx.rename(entry["command"]), entry.get("ramp", "zero"), float(entry.get("time", 0.5)))


def system_options(ctx: Context, tau: float) -> dict:
    """The System fields of the FMU-step, tolerance, coupling-scheme and loop-solver keys (given ones only)."""
    options: dict = {}
    entries = dict(ctx.entries("fmus"))
    steps = {n: e["step"] for n, e in entries.items() if e.get("step") is not None}
    for name in steps.keys() & {n for n, e in entries.items() if e.get("rate", 1) != 1}:
        ctx.problem(f"fmus.{name}.step", "given together with rate (its shorthand for tau / rate): give one")
    for name, step in steps.items():
        ratio = step / tau if step >= tau else tau / step
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            ctx.problem(f"fmus.{name}.step", f"{step!r} s is neither a multiple nor a divisor of tau ({tau!r} s)")
    if steps:
        options["steps"] = steps
    tolerances = {n: e["tolerance"] for n, e in entries.items() if e.get("tolerance") is not None}
    if tolerances:
        options["tolerances"] = tolerances
    if ctx.section("coupling_scheme", None):
        options["coupling_scheme"] = ctx.data["coupling_scheme"]
    if ctx.section("algebraic_loops", None):
        options["loop_solver"] = dict(ctx.data["algebraic_loops"])
    return options
