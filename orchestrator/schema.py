"""The scenario schema, one declaration per section: what the loader checks every key against (type, range,
unknown keys with "did you mean"), the JSON Schema that editors use (``rths schema``), and the Markdown
reference (``docs/reference/scenario.md``), all generated from the same objects.

Version 2 is this schema; a file without ``version:`` is version 1 (the files before the key existed), read
as it is. ``RENAMED`` lists keys whose name changed between versions: an old name in a newer file is refused
with the new name.
"""

from __future__ import annotations

import json

from fmus.model import TAU

from .benchmark.schema import BENCHMARK, MATRIX_BLOCK
from .errors import ScenarioError
from .safe_stop import RAMPS
from .excitation import KINDS
from .drivers import COUPLINGS
from .schema_types import MISSING, Choice, Flag, ListOf, Mapping, Null, Number, NumberArray, OneOf, Tagged, Text, Type

VERSION = 2
RENAMED: dict[int, dict[str, str]] = {2: {}}  # version -> {old top-level key: its name from that version on}
SIGNAL_NAME = r"[^\s.]+(\.\S+)?"  # fmu.variable, an excitation or excitation.channel
SIGNAL = Text(meaning="a signal fmu.variable or an excitation name", pattern=f"^{SIGNAL_NAME}$")
# a monitor chart's line: a signal, or the difference of two, 'a - b' (one space either side of the minus)
CHART_LINE = Text(meaning="a signal fmu.variable (or an excitation name), or a difference 'a - b' of two",
                  pattern=f"^{SIGNAL_NAME}( - {SIGNAL_NAME})?$")
REFERENCE = Text(meaning="a $group.key reference", pattern=r"^\$[^.\s]+(\.[^.\s]+)+$")
NUMBER = Number(finite=False)  # inf or nan: the FMU's declared type and range decide (check.py says why)
PARAMETER = OneOf(description="a number, true/false, a text, a (nested) list of numbers for an array "
                  "parameter such as M (M[i,j] in the FMU), or a $group.key reference into values",
                  alternatives=(NUMBER, Flag(), REFERENCE, Text(), NumberArray()),
                  meaning="a number, true or false, a text or a (nested) list of numbers")
PARAMETERS = Mapping(description="parameter (or unconnected input) name: value", values=PARAMETER,
                     key_meaning="parameter name")
POSITIVE = {"exclusive_minimum": 0}

FMU = Mapping(description="one FMU: a built-in model or an .fmu file, and its parameter values", noun="an FMU",
              fields={
                  "model": Text(description="a built-in model (rths fmus list)", meaning="a model name"),
                  "fmu": Text(description="path to an FMI 2.0 or 3.0 co-simulation .fmu, relative to the scenario file",
                              meaning="a path to an .fmu"),
                  "parameters": PARAMETERS,
                  "use": ListOf(description="groups of values whose entries this FMU takes as parameters (its own "
                                "parameters win)", item=Text(meaning="a group name of values")),
                  "rate": Number(description="steps per tau: the FMU steps at tau/rate (one inner group per run)",
                                 integer=True, minimum=1, default=1),
                  "step": Number(description="own communication step (s): an integer multiple or divisor of tau",
                                 **POSITIVE),
                  "tolerance": Number(description="tolerance passed to fmi2SetupExperiment", **POSITIVE),
                  "map": Mapping(description="names the scenario uses -> this FMU's variables, e.g. {x_m: lvdt} "
                                 "(a drop-in FMU with its own names)", values=Text(meaning="a variable name"),
                                 key_meaning="signal name"),
              })
CONNECTION = Mapping(description="source -> target input", noun="a connection", mergeable=False,
                     required=("from", "to"), fields={
                         "from": Text(description="fmu.output or an excitation (name or name.channel)",
                                      meaning="a signal fmu.variable or an excitation name"),
                         "to": Text(description="fmu.input", meaning="fmu.variable"),
                         "coupling": Choice(description="the input over a step: held, extrapolated linearly from the "
                                            "last two values, or exact from the source's output derivatives; "
                                            "default: the best both ends support", options=tuple(COUPLINGS)),
                         "delay": Flag(description="take the source's value from the previous communication point "
                                       "(breaks an algebraic loop)", default=False),
                         "scale": Number(description="target = scale * source + offset", default=1.0),
                         "offset": Number(description="target = scale * source + offset", default=0.0),
                         "convert": Flag(description="allow a Real <-> Integer/Boolean connection", default=False),
                         "units": Choice(description="convert: scale and offset from the two ends' declared units",
                                         options=("convert",)),
                     })
INTERLOCK = Mapping(description="|signal (- minus)| >= limit at a communication point", noun="an interlock",
                    mergeable=False, required=("signal", "limit"), fields={
                        "signal": SIGNAL, "minus": Text(description="subtracted from signal (a tracking error)",
                                                        meaning=SIGNAL.meaning, pattern=SIGNAL.pattern),
                        "limit": Number(description="the threshold, in the signal's unit", **POSITIVE),
                        "action": Choice(description="abort: stop the run there; warn: count", options=("abort", "warn"),
                                         default="abort"),
                        "for": Number(description="trip only once the condition has held this long (s, rounded to "
                                      "whole steps of tau; 0: at the first point)", minimum=0, default=0.0),
                        "label": Text(description="what the interlock guards, shown in run.json and the summary"),
                        "optional": Flag(description="drop it where an FMU lacks the signal (a drop-in plant)",
                                         default=False)})
SIGNALS = ListOf(item=SIGNAL)
SECTIONS = {
    "version": Number(description="scenario schema version; a file without it is version 1", integer=True,
                      minimum=1, maximum=VERSION, default=1),
    "extends": Text(description="start from this scenario file (deep-merged, this file wins); relative to this "
                    "file", meaning="a path to a scenario file"),
    "description": Text(description="one line: what the scenario is"),
    "tau": Number(description="communication step (s); the default is 1/4096 s, the benchmark's", default=TAU,
                  **POSITIVE),
    "stop_time": Number(description="end time (s), a multiple of tau; default: the longest excitation's natural "
                        "duration, rounded down to the step grid", **POSITIVE),
    "benchmark": BENCHMARK,
    "values": Mapping(description="named groups of parameter values, taken by FMUs through use: [group] or by "
                      "one parameter through $group.key", values=PARAMETERS, key_meaning="group name"),
    "fmus": Mapping(description="name: FMU entry (at least one, after extends and the benchmark block)",
                    values=FMU, key_meaning="FMU name"),
    "excitations": Mapping(description="name: excitation (computed on the step grid with its slopes)",
                           values=Tagged(variants={k: v.schema(k) for k, v in KINDS.items()}),
                           key_meaning="excitation name"),
    "connections": ListOf(description="every input of every FMU is connected or given a value", item=CONNECTION),
    "coupling_scheme": Choice(description="gauss_seidel: ordered by direct feedthrough; jacobi: every connection "
                              "delayed one step", options=("gauss_seidel", "jacobi"), default="gauss_seidel"),
    "algebraic_loops": Mapping(description="fixed-point iteration of algebraic loops at each step",
                               required=("iterations", "tolerance"), fields={
                                   "iterations": Number(description="at most this many per step", integer=True,
                                                        minimum=1),
                                   "tolerance": Number(description="stop when no input changes more", **POSITIVE)}),
    "log": Mapping(description="what is stored", fields={
        "signals": ListOf(description="signals stored (every one must exist)", item=SIGNAL),
        "optional": ListOf(description="signals stored where the FMU has them", item=SIGNAL),
        "every": Number(description="store every N-th communication point", integer=True, minimum=1, default=1),
        "monitor": Mapping(description="the live monitor's strip charts (rths run --monitor): chart label -> "
                           "signals, or differences 'a - b'; signals an FMU lacks are left out",
                           values=ListOf(item=CHART_LINE),
                           key_meaning="chart label")}),
    "evaluation": Mapping(description="criteria computed after the run", fields={
        "criteria": Flag(description="compute the benchmark's J1-J9", default=False),
        "designated": ListOf(description="the three floor displacements of the hybrid test", item=SIGNAL),
        "reference": ListOf(description="the three floor displacements of the reference structure", item=SIGNAL),
        "experimental": Mapping(description="the experimental displacement each criteria row uses", fields={
            k: OneOf(alternatives=(SIGNAL, Null()), description=f"the {k} displacement (null: none)")
            for k in ("estimated", "measured", "true")}),
        "tracking": Mapping(description="label: [response signal, desired signal]; peak tracking errors",
                            values=ListOf(item=SIGNAL, exact=2), key_meaning="label"),
        "validity": Mapping(description="what the validity verdict checks besides the tracking pairs (the benchmark "
                            "block writes its own)", fields={
            "tracking": Mapping(description="label: a pair that must track (its peak error under the desired "
                                "signal's peak, or under floor)", key_meaning="label", values=Mapping(
                                    required=("response", "desired"), fields={
                                        "response": SIGNAL, "desired": SIGNAL,
                                        "floor": Number(description="an error below it passes (e.g. sensor noise)",
                                                        minimum=0, default=0.0)})),
            "saturations": ListOf(description="a warn interlock on signal at limit or above counts saturated points; "
                                  "they must stay under 1 % of the run", item=Mapping(
                                      required=("signal", "limit"), fields={
                                          "signal": SIGNAL, "limit": Number(description="the saturation's limit")}))})}),
    "interlocks": ListOf(description="limits watched at every communication point", item=INTERLOCK),
    "safe_stop": Mapping(description="after a stop of any cause (but a failure of the command's own FMU), that FMU "
                         "keeps stepping alone while its command is ramped or held, then the run terminates; the "
                         "benchmark layer sets it for a drop-in plant", required=("command",), fields={
                             "command": Text(description="the FMU input ramped or held (fmu.variable, a Real input of "
                                             "an FMU without a step of its own)", meaning="fmu.variable",
                                             pattern=r"^[^\s.]+\.\S+$"),
                             "ramp": Choice(description="zero: linearly from the last command to 0 over time; hold: "
                                            "the last command held for time; none: no ramp", options=RAMPS,
                                            default="zero"),
                             "time": Number(description="length of the ramp (s, rounded to whole steps of tau)",
                                            default=0.5, **POSITIVE)}),
    "output": Mapping(description="where and how results are written", fields={
        "folder": Text(description="results folder, relative to the working directory", default="runs/latest"),
        "format": Choice(description="time-history file format", options=("parquet", "csv", "mat"), default="parquet"),
        "precision": Choice(description="stored floating-point precision", options=("float64", "float32"),
                            default="float64"),
        "plots": Flag(description="write PNG plots", default=True)}),
    "provenance": Mapping(description="written by the loader (where an expansion or an SSP import came from)",
                          values=Type(), key_meaning="key"),
}
SCENARIO = Mapping(description="an rths scenario file", fields=SECTIONS)
SWEEP = Mapping(description="an rths sweep file", required=("matrix",), fields={
    "description": Text(description="one line: what the sweep is"),
    "benchmark": BENCHMARK,
    "scenario": Mapping(description="scenario keys every run shares (merged over the expansion)", fields={
        k: t for k, t in SECTIONS.items() if k not in ("benchmark", "extends", "version")}),
    "matrix": OneOf(description="coordinate: [values] (a mapping), or a list of them (their union)",
                    alternatives=(MATRIX_BLOCK, ListOf(item=MATRIX_BLOCK, min_items=1)),
                    meaning="a mapping coordinate: [values], or a non-empty list of them"),
    "perturbations": Mapping(description="Monte Carlo: count plants drawn with seeds from SeedSequence(seed)",
                             mergeable=False, required=("count", "seed"), fields={
                                 "count": Number(integer=True, minimum=1, maximum=100_000,
                                                 description="number of plants"),
                                 "seed": Number(integer=True, minimum=0, description="seed of the seed sequence")}),
})


def upgrade(data: dict, where: str) -> dict:
    """A file's data in the current version's names; a version this rths does not know, or a renamed key in a
    file of a newer version, is refused with what to change."""
    version = 1 if data.get("version") is None else data["version"]
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ScenarioError([f"{where}: version: expected a positive integer (the current is {VERSION}), "
                             f"got {version!r}"])
    if version > VERSION:
        raise ScenarioError([f"{where}: version: {version} is newer than this rths reads ({VERSION}): "
                             f"upgrade rths, or write version: {VERSION} and the keys of version {VERSION}"])
    problems = []
    for step in range(2, VERSION + 1):
        for old, new in RENAMED.get(step, {}).items():
            if old in data and version >= step:
                problems.append(f"{where}: {old}: renamed to '{new}' in version {step}: write {new}")
            elif old in data:
                data[new] = data.pop(old)
    if problems:
        raise ScenarioError(problems)
    data.pop("version", None)
    return data


def json_schema(kind: str = "scenario") -> dict:
    """The JSON Schema (draft 2020-12) of scenario (or sweep) files as users write them."""
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": f"rths {kind}",
            **(SCENARIO if kind == "scenario" else SWEEP).json()}


def json_text(kind: str = "scenario") -> str:
    return json.dumps(json_schema(kind), indent=1, ensure_ascii=False) + "\n"


def _rows(kind: Type, key: str, rows: list[str]) -> None:
    default = "" if kind.default is MISSING else f"`{json.dumps(kind.default)}`"
    where = key.replace("|", "\\|")
    rows.append(f"| `{where}` | {kind.expected()} | {default} | {kind.description} |")
    if isinstance(kind, Tagged):  # each variant's keys, labelled with the tag value that selects them
        for name, variant in kind.variants.items():
            for field, child in variant.fields.items():
                if field != kind.tag:
                    _rows(child, f"{key}.{field} ({kind.tag}: {name})", rows)
        return
    items = kind.item if isinstance(kind, ListOf) else kind.values if isinstance(kind, Mapping) else None
    for name, child in kind.children().items():
        _rows(child, f"{key}.{name}", rows)
    if isinstance(items, (Mapping, Tagged)) and items.children():
        _rows(items, f"{key}[i]" if isinstance(kind, ListOf) else f"{key}.NAME", rows)


def reference_markdown() -> str:
    """The scenario reference: every key with its type, default, range and meaning (generated)."""
    lines = ["# Scenario reference", "",
             "Generated from `orchestrator/schema.py` (`python -m orchestrator.schema --markdown`): the loader "
             "checks every scenario against these definitions, and `rths schema` prints the same as JSON Schema "
             "(also in [scenario.schema.json](scenario.schema.json); for sweep files `rths schema sweep` and "
             "[sweep.schema.json](sweep.schema.json)). NAME stands for a name you choose; `[i]` for an item of a "
             "list. A key left empty (null) is a key not given. Sweep files: see the table at the end.",
             "", "Editors: with the YAML language server (VS Code's YAML extension and others), a first line "
             "`# yaml-language-server: $schema=<path to>/scenario.schema.json` checks and completes a scenario "
             "as you type.", ""]
    for title, schema in (("Scenario file", SCENARIO), ("Sweep file", SWEEP)):
        rows: list[str] = []
        for key, kind in schema.fields.items():
            _rows(kind, key, rows)
        lines += [f"## {title}", "", "| key | type and range | default | meaning |", "|---|---|---|---|", *rows, ""]
    return "\n".join(lines)


if __name__ == "__main__":
    import sys
    print(reference_markdown() if "--markdown" in sys.argv else json_text(sys.argv[1] if sys.argv[1:] else
                                                                          "scenario"), end="")
