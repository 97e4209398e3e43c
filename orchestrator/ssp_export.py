"""SSP 1.0 export: a scenario as a System Structure Package that other co-simulation tools load.

The package holds SystemStructure.ssd and every FMU in resources/, the excitations included: each excitation
signal becomes a `signal_table` FMU whose resources hold the values and slopes the master would have fed (17
digits: the same bits). The standard's elements carry what SSP has words for: every input and output as a typed
connector, parameter values as a ParameterSet, a connection's scale and offset (its own and those its `units:
convert` gives) as an ssc:LinearTransformation. The rest travels as annotations of type ``org.rths``: a
connection's coupling, delay (coupling_scheme jacobi: on every FMU output) and convert; a component's rate,
step and tolerance; the scenario's step, loop solver, logging, evaluation, interlocks, safe stop and output,
and the excitations' own names of the signal_table outputs. Re-running an exported package with this master
reproduces the original run bit for bit (tests/test_ssp.py).
"""

from __future__ import annotations

import json
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from .schema import SECTIONS
from .ssp import RTHS, SSC, SSD, SSV, excitation_component

OUTPUT_KEYS = tuple(SECTIONS["output"].fields)  # what of the scenario's output settings a package carries
CHUNK_POINTS = 1 << 16  # an excitation is written to its signal table this many points at a time
CONNECTOR_TYPES = ("Real", "Integer", "Boolean", "String")  # SSP 1.0 ssc types with FMI 2.0 names


def export_ssp(scenario, out: Path) -> Path:
    """Write the scenario's system as an .ssp file (refused, one line per problem, if it cannot carry it)."""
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
    components = []
    with tempfile.TemporaryDirectory(prefix="rths-ssp-") as tmp:
        with zipfile.ZipFile(out.with_suffix(".ssp.part"), "w", zipfile.ZIP_DEFLATED) as z:
            for name, (path, parameters) in system.fmus.items():
                z.write(path, f"resources/{name}.fmu")
                own = {"rate": system.rates.get(name), "step": system.steps.get(name),
                       "tolerance": system.tolerances.get(name)}
                components.append((name, describe(path)[0], parameters, {k: v for k, v in own.items() if v}))
            for name, signal in system.excitations.items():
                packed = _signal_table(excitation_fmu, name, signal, system.tau, Path(tmp))
                z.write(packed, f"resources/{excitation_component(name)}.fmu")
                components.append((excitation_component(name), describe(excitation_fmu)[0], {}, {"excitation": name}))
            z.writestr("SystemStructure.ssd", _ssd(scenario, components))
    out.with_suffix(".ssp.part").replace(out)
    return out


def _signal_table(excitation_fmu: Path, name: str, signal, tau: float, tmp: Path) -> Path:
    """A copy of the signal_table FMU with the excitation's values and slopes in its resources."""
    table = tmp / "signal.csv"
    with open(table, "w") as f:
        f.write("t,value,slope\n")
        k = 0
        for chunk in signal.source.chunks(CHUNK_POINTS):  # chunk by chunk: memory stays flat
            for v, s in zip(*chunk[signal.channel]):
                f.write(f"{k * tau!r},{float(v)!r},{float(s)!r}\n")
                k += 1
    packed = tmp / f"{excitation_component(name)}.fmu"
    shutil.copy(excitation_fmu, packed)
    with zipfile.ZipFile(packed, "a") as fz:
        fz.write(table, "resources/signal.csv")
    return packed


def _rename(scenario):
    """An excitation's name -> the signal of its component in the package (s -> s.y)."""
    names = {name: f"{excitation_component(name)}.y" for name in scenario.system.excitations}
    return lambda ref: names.get(ref, ref) if isinstance(ref, str) else ref


def _settings(scenario) -> dict:
    """The DefaultExperiment's rths annotation: every scenario-wide key that affects a run, in package names."""
    system, rename = scenario.system, _rename(scenario)
    evaluation = json.loads(json.dumps(scenario.evaluation))
    for key in ("designated", "reference"):
        evaluation[key] = [rename(x) for x in evaluation.get(key, [])]
    evaluation["experimental"] = {k: rename(v) for k, v in (evaluation.get("experimental") or {}).items()}
    evaluation["tracking"] = {k: [rename(x) for x in v] for k, v in (evaluation.get("tracking") or {}).items()}
    if evaluation.get("validity"):
        validity = evaluation["validity"]
        validity["tracking"] = {k: dict(p, response=rename(p["response"]), desired=rename(p["desired"]))
                                for k, p in validity.get("tracking", {}).items()}
        validity["saturations"] = [dict(x, signal=rename(x["signal"])) for x in validity.get("saturations", [])]
    monitor = {label: [" - ".join(rename(p.strip()) for p in ref.split(" - ")) for ref in refs]
               for label, refs in (scenario.output.get("monitor") or {}).items()}
    settings = {"tau": system.tau, "stop_time": (system.n_points - 1) * system.tau,
                "log": {"signals": [rename(x) for x in system.log], "every": scenario.output["every"],
                        **({"monitor": monitor} if monitor else {})},
                "evaluation": evaluation, "output": {k: v for k, v in scenario.output.items() if k in OUTPUT_KEYS},
                "interlocks": [{"signal": i.signal, "minus": i.minus, "limit": i.limit, "action": i.action,
                                "for": i.window or None, "label": i.label or None}
                               for i in system.interlocks],
                "safe_stop": vars(system.safe_stop) if system.safe_stop else None,
                "algebraic_loops": system.loop_solver,
                "signal_names": {rename(name): name for name in system.excitations}}
    return settings


def _annotations(indent: str, data: dict) -> list[str]:
    if not data:
        return []
    return [f"{indent}<ssd:Annotations>", f'{indent}  <ssc:Annotation type="{RTHS}">{escape(json.dumps(data))}'
            "</ssc:Annotation>", f"{indent}</ssd:Annotations>"]


def _component(name: str, md, parameters: dict, annotation: dict) -> list[str]:
    lines = [f'      <ssd:Component name={quoteattr(name)} type="application/x-fmu-sharedlibrary" '
             f'source="resources/{escape(name)}.fmu">', "        <ssd:Connectors>"]
    for v in md.modelVariables:
        if v.causality in ("input", "output") and v.type in CONNECTOR_TYPES:
            lines.append(f'          <ssd:Connector name={quoteattr(v.name)} kind="{v.causality}"><ssc:{v.type}/>'
                         "</ssd:Connector>")
        elif v.causality in ("input", "output") and v.type == "Enumeration":
            lines.append(f'          <ssd:Connector name={quoteattr(v.name)} kind="{v.causality}">'
                         f"<ssc:Enumeration name={quoteattr(v.declaredType.name)}/></ssd:Connector>")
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
    return lines + _annotations("        ", annotation) + ["      </ssd:Component>"]


def _connection(c, resolved: dict, rename) -> list[str]:
    """One ssd:Connection: its scale and offset (after units: convert) as the standard's LinearTransformation."""
    (se, sc), (ee, ec) = rename(c.source).split(".", 1), c.target.split(".", 1)
    lines = [f"      <ssd:Connection startElement={quoteattr(se)} startConnector={quoteattr(sc)} "
             f"endElement={quoteattr(ee)} endConnector={quoteattr(ec)}>"]
    scale, offset = resolved["scale"], resolved["offset"]
    if (scale, offset) != (1.0, 0.0):
        lines.append(f'        <ssc:LinearTransformation factor="{scale!r}" offset="{offset!r}"/>')
    # the delay the wiring resolved: coupling_scheme jacobi is a delay on every FMU output (not an excitation's)
    own = {"coupling": c.coupling, "delay": resolved["delay"], "convert": c.convert}
    return lines + _annotations("        ", {k: v for k, v in own.items() if v}) + ["      </ssd:Connection>"]


def _ssd(scenario, components) -> str:
    settings = _settings(scenario)
    resolved = {r["target"]: r for r in scenario.wiring.order}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription xmlns:ssd="{SSD}" xmlns:ssc="{SSC}" xmlns:ssv="{SSV}" version="1.0" '
             f'name={quoteattr(scenario.data.get("description") or "rths system")} generationTool="rths">',
             '  <ssd:System name="hybrid_test">', "    <ssd:Elements>"]
    for component in components:
        lines += _component(*component)
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for c in scenario.system.connections:
        lines += _connection(c, resolved[c.target], _rename(scenario))
    lines += ["    </ssd:Connections>", "  </ssd:System>",
              f'  <ssd:DefaultExperiment startTime="0" stopTime="{settings["stop_time"]!r}">',
              *_annotations("    ", settings), "  </ssd:DefaultExperiment>",
              "</ssd:SystemStructureDescription>", ""]
    return "\n".join(lines)
