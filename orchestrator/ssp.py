"""SSP 1.0 import: the scenario of a System Structure Package (one rths export-ssp wrote, ssp_export.py, or
another tool's). The standard's elements give the components, parameter values and connections with their
ssc:LinearTransformation; the ``org.rths`` annotations, where present, the rest of an rths scenario.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from .input_files import checked

MAX_PACKAGE_BYTES = 4 << 30  # its FMUs included

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
RTHS = "org.rths"
NS = {"ssd": SSD, "ssc": SSC, "ssv": SSV}


def excitation_component(excitation: str) -> str:
    """The package's component that plays an excitation (trajectory.x_d -> trajectory_x_d)."""
    return excitation.replace(".", "_")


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
    raise ScenarioError([f"{path}: parameter {p.get('name')!r}: expected an ssv:Real, ssv:Integer, ssv:Boolean or "
                         f"ssv:String with a value, got {kind} {text!r}"])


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
        own = _annotation(comp, path)
        entry.update({key: own[key] for key in ("rate", "step", "tolerance") if own.get(key)})
        fmus[name] = entry
    connections = []
    for c in system.iterfind("./ssd:Connections/ssd:Connection", NS):
        conn = {"from": f"{c.get('startElement')}.{c.get('startConnector')}",
                "to": f"{c.get('endElement')}.{c.get('endConnector')}"}
        own = _annotation(c, path)
        conn.update({key: own[key] for key in ("coupling", "delay", "convert") if own.get(key)})
        linear = c.find("ssc:LinearTransformation", NS)
        if linear is not None:
            conn.update(_linear(linear, conn, path))
        connections.append(conn)
    scenario = {"description": root.get("name", ""), "fmus": fmus, "connections": connections,
                "stop_time": _stop_time(experiment, settings, path), "provenance": {"ssp": str(path)}}
    if settings.get("signal_names"):  # the signal_table components' outputs, stored under the excitations' names
        scenario["provenance"]["signal_names"] = settings["signal_names"]
    for key in ("tau", "log", "evaluation", "interlocks", "output", "safe_stop", "algebraic_loops"):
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


def _linear(element, conn: dict, path: Path) -> dict:
    """scale and offset of an ssc:LinearTransformation (target = factor * source + offset)."""
    from .errors import ScenarioError
    try:
        return {"scale": float(element.get("factor", 1.0)), "offset": float(element.get("offset", 0.0))}
    except ValueError:
        raise ScenarioError([f"{path}: connection {conn['from']} -> {conn['to']}: LinearTransformation factor "
                             f"{element.get('factor')!r} / offset {element.get('offset')!r} is not a number"]) from None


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
