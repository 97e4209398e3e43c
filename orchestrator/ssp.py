"""SSP 1.0 export and import: a scenario as a System Structure Package that other co-simulation tools load.

The package holds SystemStructure.ssd (components, connectors, connections, parameter values) and every FMU in
resources/, the excitations included: each excitation signal becomes a `signal_table` FMU whose resources hold
the values and slopes the master would have fed (17 digits: the same bits). What SSP has no words for travels
as annotations of type ``org.rths``: the coupling of each connection, the rate of each component, and the
scenario's step, logging, evaluation, interlocks and output. Re-running an exported package with this master
reproduces the original run bit for bit.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET
from xml.sax.saxutils import escape, quoteattr

from .input_files import checked
from .schema import SECTIONS

OUTPUT_KEYS = tuple(SECTIONS["output"].fields)  # what of the scenario's output settings a package carries
MAX_PACKAGE_BYTES = 4 << 30  # its FMUs included
CHUNK_POINTS = 1 << 16  # an excitation is written to its signal table this many points at a time

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
RTHS = "org.rths"
NS = {"ssd": SSD, "ssc": SSC, "ssv": SSV}


def _component_name(excitation: str) -> str:
    return excitation.replace(".", "_")


def export_ssp(scenario, out: Path) -> Path:
    """Write the scenario's system as an .ssp file."""
    from fmus.build import fmu_path
    from .check import describe
    from .errors import ScenarioError
    from .fmi3 import is_fmi3
    system = scenario.system
    label = str(scenario.path) if scenario.path else "<scenario>"
    newer = [f"{label}: fmus.{name}.fmu: FMU '{name}' is FMI 3.0; export-ssp writes SSP 1.0 systems of "
             f"FMI 2.0 FMUs"
             for name, (path, _) in system.fmus.items() if describe(path)[0] is not None and is_fmi3(describe(path)[0])]
    if newer:
        raise ScenarioError(newer)
    excitation_fmu = fmu_path("signal_table")
    out = Path(out)
    components, connections = [], []
    renamed = {name: f"{_component_name(name)}.y" for name in system.excitations}
    with tempfile.TemporaryDirectory(prefix="rths-ssp-") as tmp:
        tmp = Path(tmp)
        with zipfile.ZipFile(out.with_suffix(".ssp.part"), "w", zipfile.ZIP_DEFLATED) as z:
            for name, (path, parameters) in system.fmus.items():
                z.write(path, f"resources/{name}.fmu")
                md, _ = describe(path)
                components.append((name, md, parameters, system.rates.get(name, 1)))
            for name, signal in system.excitations.items():
                table = tmp / "signal.csv"
                with open(table, "w") as f:
                    f.write("t,value,slope\n")
                    k = 0
                    for chunk in signal.source.chunks(CHUNK_POINTS):  # chunk by chunk: memory stays flat
                        for v, s in zip(*chunk[signal.channel]):
                            f.write(f"{k * system.tau!r},{float(v)!r},{float(s)!r}\n")
                            k += 1
                packed = tmp / f"{name}.fmu"
                shutil.copy(excitation_fmu, packed)
                with zipfile.ZipFile(packed, "a") as fz:
                    fz.write(table, "resources/signal.csv")
                z.write(packed, f"resources/{_component_name(name)}.fmu")
                md, _ = describe(excitation_fmu)
                components.append((_component_name(name), md, {}, 1))
            for c in system.connections:
                connections.append((renamed.get(c.source, c.source), c.target, c.coupling))
            z.writestr("SystemStructure.ssd", _ssd(scenario, components, connections, renamed))
    out.with_suffix(".ssp.part").replace(out)
    return out


def _ssd(scenario, components, connections, renamed) -> str:
    system = scenario.system
    rename = lambda ref: renamed.get(ref, ref)  # noqa: E731
    evaluation = json.loads(json.dumps(scenario.evaluation), object_hook=None)
    for key in ("designated", "reference"):
        evaluation[key] = [rename(x) for x in evaluation.get(key, [])]
    evaluation["experimental"] = {k: rename(v) if v else v for k, v in (evaluation.get("experimental") or {}).items()}
    evaluation["tracking"] = {k: [rename(x) for x in v] for k, v in (evaluation.get("tracking") or {}).items()}
    settings = {"tau": system.tau, "stop_time": (system.n_points - 1) * system.tau,
                "log": {"signals": [rename(x) for x in system.log], "every": scenario.output["every"]},
                "evaluation": evaluation, "output": {k: v for k, v in scenario.output.items() if k in OUTPUT_KEYS},
                "interlocks": [{"signal": i.signal, "minus": i.minus, "limit": i.limit, "action": i.action,
                                "for": i.window or None, "label": i.label or None}
                               for i in system.interlocks],
                "safe_stop": vars(system.safe_stop) if system.safe_stop else None}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription xmlns:ssd="{SSD}" xmlns:ssc="{SSC}" xmlns:ssv="{SSV}" version="1.0" '
             f'name={quoteattr(scenario.data.get("description") or "rths system")} generationTool="rths">',
             '  <ssd:System name="hybrid_test">', "    <ssd:Elements>"]
    for name, md, parameters, rate in components:
        lines.append(f'      <ssd:Component name={quoteattr(name)} type="application/x-fmu-sharedlibrary" '
                     f'source="resources/{escape(name)}.fmu">')
        lines.append("        <ssd:Connectors>")
        for v in md.modelVariables:
            if v.causality in ("input", "output") and v.type == "Real":
                lines.append(f'          <ssd:Connector name={quoteattr(v.name)} kind="{v.causality}"><ssc:Real/>'
                             "</ssd:Connector>")
        lines.append("        </ssd:Connectors>")
        if parameters:
            types = {v.name: v.type for v in md.modelVariables}
            lines += ["        <ssd:ParameterBindings>", "          <ssd:ParameterBinding>",
                      "            <ssd:ParameterValues>", '              <ssv:ParameterSet version="1.0" name="values">',
                      "                <ssv:Parameters>"]
            for key, value in parameters.items():
                kind = types.get(key, "Real")
                text = quoteattr(str(value).lower() if kind == "Boolean" else repr(int(value)) if kind == "Integer"
                                 else str(value) if kind == "String" else repr(float(value)))
                lines.append(f"                  <ssv:Parameter name={quoteattr(key)}><ssv:{kind} value={text}/>"
                             "</ssv:Parameter>")
            lines += ["                </ssv:Parameters>", "              </ssv:ParameterSet>",
                      "            </ssd:ParameterValues>", "          </ssd:ParameterBinding>",
                      "        </ssd:ParameterBindings>"]
        if rate != 1:
            lines += ["        <ssd:Annotations>", f'          <ssc:Annotation type="{RTHS}">{{"rate": {rate}}}'
                      "</ssc:Annotation>", "        </ssd:Annotations>"]
        lines.append("      </ssd:Component>")
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for source, target, coupling in connections:
        (se, sc), (ee, ec) = source.split(".", 1), target.split(".", 1)
        lines.append(f"      <ssd:Connection startElement={quoteattr(se)} startConnector={quoteattr(sc)} "
                     f"endElement={quoteattr(ee)} endConnector={quoteattr(ec)}>")
        if coupling:
            lines += ["        <ssd:Annotations>", f'          <ssc:Annotation type="{RTHS}">'
                      f'{escape(json.dumps({"coupling": coupling}))}</ssc:Annotation>', "        </ssd:Annotations>"]
        lines.append("      </ssd:Connection>")
    lines += ["    </ssd:Connections>", "  </ssd:System>",
              f'  <ssd:DefaultExperiment startTime="0" stopTime="{settings["stop_time"]!r}">',
              "    <ssd:Annotations>", f'      <ssc:Annotation type="{RTHS}">{escape(json.dumps(settings))}'
              "</ssc:Annotation>", "    </ssd:Annotations>", "  </ssd:DefaultExperiment>",
              "</ssd:SystemStructureDescription>", ""]
    return "\n".join(lines)


def _annotation(element, path: Path) -> dict:
    from .errors import ScenarioError
    node = element.find(f"./ssd:Annotations/ssc:Annotation[@type='{RTHS}']", NS) if element is not None else None
    try:
        data = json.loads(node.text) if node is not None and node.text else {}
    except ValueError:
        data = None
    if not isinstance(data, dict):
        raise ScenarioError([f"{path}: SystemStructure.ssd: an {RTHS} annotation is not a JSON object"])
    return data


def _parameter(p, path: Path):
    """An ssv:Parameter's value, or one line naming it."""
    from .errors import ScenarioError
    value = next(iter(p), None)
    kind, text = (value.tag.split("}")[-1], value.get("value")) if value is not None else (None, None)
    try:
        if kind == "Boolean" and text in ("true", "false"):
            return text == "true"
        if kind in ("Integer", "Real"):
            return int(text) if kind == "Integer" else float(text)
    except (TypeError, ValueError):
        pass
    raise ScenarioError([f"{path}: parameter {p.get('name')!r}: expected an ssv:Real, ssv:Integer or ssv:Boolean "
                         f"with a value, got {kind} {text!r}"])


def load_ssp(path: Path, load):
    """The Scenario of an .ssp package; ``load`` validates the mapping (scenario.load with the --set values).

    The package is read and checked in memory, its files extracted to a temporary folder (under the FMU
    temporary root, extracted.root(): removed when this process ends, left alone by the forked FMU process that
    runs from it) and the scenario validated. Nothing is ever written beside the package; on a problem the
    folder goes at once, and the problems name the package and its member (resources/plant.fmu), not the
    temporary folder."""
    from . import extracted
    from .errors import ScenarioError
    path = Path(path)
    folder = Path(tempfile.mkdtemp(prefix="ssp-", dir=extracted.root()))
    try:
        data = import_ssp(path, folder)  # it extracts the files only once the package reads well
        _check_fmus(data, path)
        scenario = load(data)
    except ScenarioError as e:
        shutil.rmtree(folder, ignore_errors=True)
        raise ScenarioError([_in_package(line, path, folder) for line in e.problems]) from None
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    scenario.path = path
    return scenario


def _check_fmus(data: dict, path: Path) -> None:
    """Every component's FMU is an FMU: the real problem of a package, before what follows from it (a
    duration its description cannot give, variables it cannot have)."""
    from .check import describe
    from .errors import ScenarioError
    problems = []
    for name, entry in data["fmus"].items():
        description, lines = describe(Path(entry["fmu"]))
        if description is None:
            problems += [f"<scenario>: component {name!r}: {line}" for line in lines]
    if problems:
        raise ScenarioError(problems)


def _in_package(line: str, path: Path, folder: Path) -> str:
    """A problem of the loaded mapping, told in the package's terms."""
    line = line.replace(f"{folder}{os.sep}", "")
    return f"{path}{line.removeprefix('<scenario>')}" if line.startswith("<scenario>") else line


def import_ssp(path: Path, folder: Path) -> dict:
    """A scenario (mapping) from an .ssp whose files go to ``folder`` (an empty folder). The package is read
    and checked in memory first; only then are its files extracted (nothing is written for a package that
    cannot be read)."""
    from .errors import ScenarioError
    path = checked(path, "SSP package", MAX_PACKAGE_BYTES)
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            root = ET.fromstring(z.read("SystemStructure.ssd"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as e:
        raise ScenarioError([f"{path}: not a readable SSP ({e})"]) from None
    system = root.find("ssd:System", NS)
    if system is None:
        raise ScenarioError([f"{path}: SystemStructure.ssd has no System"])
    experiment = root.find("ssd:DefaultExperiment", NS)
    settings = _annotation(experiment, path)
    fmus = {}
    for comp in system.iterfind("./ssd:Elements/ssd:Component", NS):
        source, name = comp.get("source"), comp.get("name")
        if not name or source not in names:
            raise ScenarioError([f"{path}: component {name!r}: its source {source!r} is not in the package"])
        entry = {"fmu": str(folder / source),
                 "parameters": {p.get("name"): _parameter(p, path) for p in comp.iterfind(".//ssv:Parameter", NS)}}
        rate = _annotation(comp, path).get("rate")
        if rate:
            entry["rate"] = rate
        fmus[name] = entry
    connections = []
    for c in system.iterfind("./ssd:Connections/ssd:Connection", NS):
        conn = {"from": f"{c.get('startElement')}.{c.get('startConnector')}",
                "to": f"{c.get('endElement')}.{c.get('endConnector')}"}
        coupling = _annotation(c, path).get("coupling")
        if coupling:
            conn["coupling"] = coupling
        connections.append(conn)
    scenario = {"description": root.get("name", ""), "fmus": fmus, "connections": connections,
                "stop_time": _stop_time(experiment, settings, path), "provenance": {"ssp": str(path)}}
    for key in ("tau", "log", "evaluation", "interlocks", "output", "safe_stop"):
        if settings.get(key) is not None:
            scenario[key] = settings[key]
    if not scenario.get("log"):  # a package from another tool: log every connected output
        scenario["log"] = {"signals": sorted({c["from"] for c in connections})}
    if not isinstance(scenario.get("interlocks", []), list) or \
            not all(isinstance(i, dict) for i in scenario.get("interlocks", [])):
        raise ScenarioError([f"{path}: the {RTHS} annotation's interlocks: expected a list of mappings"])
    scenario["interlocks"] = [{k: v for k, v in i.items() if v is not None} for i in scenario.get("interlocks", [])]
    _extract(path, folder)
    return scenario


def _stop_time(experiment, settings: dict, path: Path) -> float | None:
    """The package's DefaultExperiment (the standard's): it starts at 0 and its stopTime is the run's; the
    org.rths annotation's copy, if any, must agree with it (one package cannot mean two runs)."""
    from .errors import ScenarioError
    times = {}
    for key in ("startTime", "stopTime"):
        text = experiment.get(key) if experiment is not None else None
        try:
            times[key] = float(text) if text else None
        except ValueError:
            raise ScenarioError([f"{path}: DefaultExperiment {key} {text!r} is not a number"]) from None
    if times["startTime"] not in (None, 0.0):
        raise ScenarioError([f"{path}: DefaultExperiment startTime {times['startTime']:g}: rths runs from t = 0"])
    stop, annotated = times["stopTime"], settings.get("stop_time")
    if stop is not None and annotated is not None and stop != annotated:
        raise ScenarioError([f"{path}: DefaultExperiment stopTime {stop:g} disagrees with the {RTHS} annotation's "
                             f"stop_time {annotated!r}"])
    return stop if stop is not None else annotated


def _extract(path: Path, folder: Path) -> None:
    from .errors import ScenarioError
    try:
        with zipfile.ZipFile(path) as z:
            z.extractall(folder)
    except (OSError, zipfile.BadZipFile) as e:
        raise ScenarioError([f"{path}: cannot extract the package into {folder} "
                             f"({getattr(e, 'strerror', None) or e})"]) from None
