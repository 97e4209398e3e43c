"""A model's declarative variable list (``models/<name>/variables.yaml``) and what is generated from it.

The list is the single source of truth: ``modelDescription.xml`` and the C header ``model_vars.h`` are both
written from it, so value references, start values, causalities and units can never drift apart.

Format::

    name: plant
    description: one line
    max_output_derivative_order: 1       # optional, default 0
    can_interpolate_inputs: false        # optional, default true (a model that samples its inputs once per step)
    variables:
      - {name: y_gc, causality: input, unit: m, start: 0, description: actuator command}
      - {name: M, shape: [3, 3], causality: parameter, unit: kg, start: [[...], ...]}
      - {name: x, causality: output, unit: m, start: 0, description: a continuous state}
      - {name: v, causality: output, unit: m/s, der: x, description: dx/dt}
      - {name: x_m, causality: output, unit: m, depends: [], description: no direct feedthrough}

``der: x`` marks a variable as the time derivative of the state ``x`` (element-wise for arrays). An output's
``depends`` lists the inputs it depends on directly (its direct feedthrough); the default is none.
Every model also gets the parameter ``hMax``, the largest internal integration step.
"""

from __future__ import annotations

import hashlib
import math
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import yaml

from .project import project_path

MODELS_DIR = project_path("models")
RUNTIME_DIR = MODELS_DIR / "runtime"
COMMON_DIR = MODELS_DIR / "common"  # equations shared by several models (header-only)
TAU = 1.0 / 4096.0  # s: the benchmark's step, the default of every built FMU and every scenario (the one definition)

CAUSALITIES = {"parameter": "p", "calculatedParameter": "c", "input": "i", "output": "o", "local": "l"}
TYPES = ("Real", "Integer", "Boolean")
KEYS = {"name", "causality", "variability", "type", "unit", "start", "min", "max", "description", "shape", "der",
        "depends", "optional"}

# SI base-unit exponents of the units the models use, for <UnitDefinitions>.
YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when PyYAML has it: 10x faster
UNITS: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "s/m": {"m": -1, "s": 1}, "m/s2": {"m": 1, "s": -2}, "m/s3": {"m": 1, "s": -3},
    "m2": {"m": 2}, "m/s4": {"m": 1, "s": -4},
    "N": {"kg": 1, "m": 1, "s": -2}, "N/s": {"kg": 1, "m": 1, "s": -3}, "kg": {"kg": 1},
    "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "s": {"s": 1}, "1/s": {"s": -1},
    "1/s2": {"s": -2}, "s2": {"s": 2}, "N/(m.s3)": {"kg": 1, "s": -5}, "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "rad": {"rad": 1}, "1/(m2.s)": {"m": -2, "s": -1}, "rad/s": {"rad": 1, "s": -1}, "Hz": {"s": -1}, "N2.s": {"kg": 2, "m": 2, "s": -3}, "m2.s": {"m": 2, "s": 1},
}


class ModelError(ValueError):
    """A problem in a model's variable list, with the file and the variable named."""


@dataclass
class Variable:
    name: str            # FMI name, e.g. "M[1,1]"
    base: str            # declared name, e.g. "M"
    causality: str
    variability: str
    type: str
    vr: int
    unit: str | None
    start: float | int | bool | None
    min: float | None
    max: float | None
    description: str
    der_of: str | None = None           # FMI name of the state this is the derivative of
    optional: bool = False              # an input a scenario may leave unconnected (it keeps its start value)
    depends: list[str] = field(default_factory=list)  # input FMI names (outputs only)

    @property
    def initial(self) -> str | None:
        if self.causality in ("parameter",):
            return "exact"
        if self.causality == "input":
            return None
        if self.causality == "calculatedParameter":
            return "calculated"
        return "exact" if self.start is not None else "calculated"


@dataclass
class Model:
    name: str
    description: str
    folder: Path
    variables: list[Variable]
    max_output_derivative_order: int
    can_interpolate_inputs: bool = True

    @property
    def guid(self) -> str:
        digest = hashlib.sha256(self.interface_text().encode()).hexdigest()
        return "{" + str(uuid.UUID(digest[:32])) + "}"

    def interface_text(self) -> str:
        rows = [repr((v.name, v.causality, v.variability, v.type, v.vr, v.unit, v.start, v.der_of, v.depends)
                     + ((True,) if v.optional else ())) for v in self.variables]
        return "\n".join(rows) + f"\n{self.max_output_derivative_order}" + \
            ("" if self.can_interpolate_inputs else "\nno input interpolation")

    def of_type(self, type_: str) -> list[Variable]:
        return [v for v in self.variables if v.type == type_]

    def by_name(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def states(self) -> list[tuple[Variable, Variable]]:
        """(state, derivative) pairs in value-reference order of the derivative."""
        return [(self.by_name(v.der_of), v) for v in self.variables if v.der_of]

    def source_files(self) -> list[Path]:
        return source_files(self.folder)

    def header_files(self) -> list[Path]:
        return header_files()


def source_files(folder: Path) -> list[Path]:
    return [RUNTIME_DIR / "runtime.c", folder / "model.c"]


def header_files() -> list[Path]:
    return sorted(RUNTIME_DIR.glob("*.h")) + sorted(COMMON_DIR.glob("*.h"))


def model_inputs(folder: Path) -> list[Path]:
    """Every file a model's FMU is generated from."""
    return source_files(folder) + header_files() + sorted(COMMON_DIR.glob("*.yaml")) + [folder / "variables.yaml"]


def _element_names(base: str, shape: list[int]) -> list[tuple[str, str]]:
    """FMI structured names and C suffixes of an array's elements, row-major."""
    if not shape:
        return [(base, "")]
    index_lists = [[]]
    for n in shape:
        index_lists = [idx + [k] for idx in index_lists for k in range(1, n + 1)]
    return [(f"{base}[{','.join(map(str, idx))}]", "_" + "_".join(map(str, idx))) for idx in index_lists]


def _flatten(value: Any, count: int, where: str) -> list:
    if value is None or not isinstance(value, list):
        return [value] * count
    flat: list = []

    def walk(x):
        if isinstance(x, list):
            for y in x:
                walk(y)
        else:
            flat.append(x)

    walk(value)
    if len(flat) != count:
        raise ModelError(f"{where}: {len(flat)} values given for {count} elements")
    return flat


def load_model(folder: Path | str) -> Model:
    folder = Path(folder)
    path = folder / "variables.yaml"
    try:
        spec = yaml.load(path.read_text(), Loader=YAML_LOADER)
    except (OSError, yaml.YAMLError) as exc:
        raise ModelError(f"{path}: {exc}") from None
    if not isinstance(spec, dict) or "name" not in spec or "variables" not in spec:
        raise ModelError(f"{path}: expected a mapping with 'name' and 'variables'")
    declared = _expand_includes(spec["variables"], path) + [
        {"name": "hMax", "causality": "parameter", "unit": "s", "start": TAU, "min": 1e-9,
         "description": "largest internal integration step (RK4 sub-steps within a communication step)"}]

    by_type: dict[str, list[tuple[dict, str, str, Any]]] = {t: [] for t in TYPES}
    for entry in declared:
        where = f"{path}: variable {entry.get('name', '?')!r}"
        unknown = set(entry) - KEYS
        if unknown:
            raise ModelError(f"{where}: unknown keys {sorted(unknown)}")
        if entry.get("causality") not in CAUSALITIES:
            raise ModelError(f"{where}: causality must be one of {list(CAUSALITIES)}")
        type_ = entry.get("type", "Real")
        if type_ not in TYPES:
            raise ModelError(f"{where}: type must be one of {TYPES}")
        if entry.get("unit") and entry["unit"] not in UNITS:
            raise ModelError(f"{where}: unit {entry['unit']!r} is not in fmus.model.UNITS")
        shape = entry.get("shape", [])
        elements = _element_names(entry["name"], shape)
        starts = _flatten(entry.get("start"), len(elements), where)
        if entry["causality"] in ("parameter", "input") and None in starts:
            raise ModelError(f"{where}: a {entry['causality']} needs a start value")
        ders = _element_names(entry["der"], shape) if entry.get("der") else [(None, None)] * len(elements)
        for (fmi_name, _), start, (der_name, _) in zip(elements, starts, ders):
            by_type[type_].append((entry, fmi_name, der_name, start))

    variables: list[Variable] = []
    vr = 0
    as_type = {"Real": float, "Integer": int, "Boolean": bool}

    def number(x, type_, where):  # PyYAML reads 1.19e6 (no dot-sign) as a string
        try:
            return None if x is None else as_type[type_](float(x) if type_ != "Boolean" else x)
        except (TypeError, ValueError):
            raise ModelError(f"{where}: {x!r} is not a {type_}") from None

    for type_ in TYPES:  # reals first, then integers, then booleans: one contiguous VR range per type
        for entry, fmi_name, der_name, start in by_type[type_]:
            causality = entry["causality"]
            default_var = ("fixed" if causality in ("parameter", "calculatedParameter")
                           else "continuous" if type_ == "Real" else "discrete")
            variables.append(Variable(
                name=fmi_name, base=entry["name"], causality=causality,
                variability=entry.get("variability", default_var), type=type_, vr=vr, unit=entry.get("unit"),
                start=number(start, type_, f"{path}: {fmi_name}"),
                min=number(entry.get("min"), type_, f"{path}: {fmi_name}"),
                max=number(entry.get("max"), type_, f"{path}: {fmi_name}"),
                description=entry.get("description", ""), der_of=der_name, optional=bool(entry.get("optional", False)),
                depends=[v for d in entry.get("depends", []) for v, _ in
                         _element_names(d, _shape_of(declared, d, path))]))
            vr += 1
    model = Model(name=spec["name"], description=spec.get("description", ""), folder=folder,
                  variables=variables, max_output_derivative_order=int(spec.get("max_output_derivative_order", 0)),
                  can_interpolate_inputs=bool(spec.get("can_interpolate_inputs", True)))
    _check(model, path)
    return model


def _expand_includes(entries: list, path: Path) -> list[dict]:
    """``- include: mr_damper`` inserts the variables of ``models/common/mr_damper.yaml``."""
    out: list[dict] = []
    for entry in entries:
        if isinstance(entry, dict) and set(entry) == {"include"}:
            included = COMMON_DIR / f"{entry['include']}.yaml"
            try:
                out += yaml.load(included.read_text(), Loader=YAML_LOADER)
            except (OSError, yaml.YAMLError) as exc:
                raise ModelError(f"{path}: include {entry['include']!r}: {exc}") from None
        else:
            out.append(entry)
    return out


def _shape_of(declared: list[dict], name: str, path: Path) -> list[int]:
    for entry in declared:
        if entry["name"] == name:
            if entry["causality"] != "input":
                raise ModelError(f"{path}: 'depends' names {name!r}, which is not an input")
            return entry.get("shape", [])
    raise ModelError(f"{path}: 'depends' names {name!r}, which is not a variable")


def _check(model: Model, path: Path) -> None:
    names = [v.name for v in model.variables]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ModelError(f"{path}: duplicate variable names {dup}")
    for v in model.variables:
        if not v.name.replace("[", "").replace("]", "").replace(",", "").replace("_", "").isalnum() \
                or not v.name.isascii():
            raise ModelError(f"{path}: variable name {v.name!r} is not ASCII letters, digits and _")
        if v.der_of is not None:
            if v.der_of not in names:
                raise ModelError(f"{path}: {v.name} is the derivative of unknown state {v.der_of!r}")
            state = model.by_name(v.der_of)
            if state.start is None:
                raise ModelError(f"{path}: state {state.name} needs a start value")
        if v.start is not None and v.min is not None and v.start < v.min or \
                v.start is not None and v.max is not None and v.start > v.max:
            raise ModelError(f"{path}: start of {v.name} is outside [min, max]")


# ---- generation ---------------------------------------------------------------------------------------

def _c_number(value: Any, type_: str) -> str:
    if type_ == "Real":
        x = float(value)
        if math.isinf(x):
            return "INFINITY" if x > 0 else "-INFINITY"
        return repr(x)
    if type_ == "Boolean":
        return "1" if value else "0"
    return str(int(value))


def _xml_number(value: Any, type_: str) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    return repr(float(value)) if type_ == "Real" else str(int(value))


def _c_ident(fmi_name: str) -> str:
    return fmi_name.replace("[", "_").replace("]", "").replace(",", "_")


def generate_header(model: Model) -> str:
    reals, ints, bools = model.of_type("Real"), model.of_type("Integer"), model.of_type("Boolean")
    lines = [
        f"/* Generated by fmus from {model.name}/variables.yaml: do not edit. */",
        "#ifndef MODEL_VARS_H", "#define MODEL_VARS_H", "",
        f'#define MODEL_IDENTIFIER_STR "{model.name}"',
        f'#define MODEL_GUID "{model.guid}"',
        f"#define N_REAL {len(reals)}", f"#define N_INTEGER {len(ints)}", f"#define N_BOOLEAN {len(bools)}",
        f"#define N_STATES {len(model.states)}",
        f"#define INTEGER_VR_OFFSET {len(reals)}", f"#define BOOLEAN_VR_OFFSET {len(reals) + len(ints)}",
        f"#define MAX_OUTPUT_DERIVATIVE_ORDER {model.max_output_derivative_order}", "",
        "/* value references; an array's macro is its first element, elements follow row-major */",
    ]
    seen: set[str] = set()
    for v in model.variables:
        if v.base not in seen:
            seen.add(v.base)
            lines.append(f"#define VR_{v.base} {v.vr}")
        if v.name != v.base:
            lines.append(f"#define VR_{_c_ident(v.name)} {v.vr}")
    lines += ["", "#ifdef RT_TABLES", "#include <math.h>"]

    def table(c_type: str, name: str, items: list[str]) -> None:
        body = ", ".join(items) if items else "0"
        lines.append(f"static const {c_type} {name}[] = {{{body}}};")

    for prefix, vars_, type_, lo, hi in (("REAL", reals, "Real", "-INFINITY", "INFINITY"),
                                         ("INTEGER", ints, "Integer", "-2147483647 - 1", "2147483647"),
                                         ("BOOLEAN", bools, "Boolean", "0", "1")):
        c_type = {"Real": "double", "Integer": "int", "Boolean": "int"}[type_]
        table("char *const", f"{prefix}_NAMES", [f'"{v.name}"' for v in vars_])
        table("char", f"{prefix}_CAUSALITY", [f"'{CAUSALITIES[v.causality]}'" for v in vars_])
        table(c_type, f"{prefix}_START", [_c_number(v.start if v.start is not None else 0, type_) for v in vars_])
        if type_ != "Boolean":
            table(c_type, f"{prefix}_MIN", [_c_number(v.min, type_) if v.min is not None else lo for v in vars_])
            table(c_type, f"{prefix}_MAX", [_c_number(v.max, type_) if v.max is not None else hi for v in vars_])
    table("int", "STATE_VR", [str(s.vr) for s, _ in model.states])
    table("int", "DERIVATIVE_VR", [str(d.vr) for _, d in model.states])
    lines += ["#endif", "", "#endif", ""]
    return "\n".join(lines)


def generate_model_description(model: Model) -> str:
    index = {v.name: k + 1 for k, v in enumerate(model.variables)}
    state_names = [s.name for s, _ in model.states]
    units = sorted({v.unit for v in model.variables if v.unit})
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName={quoteattr(model.name)} guid="{model.guid}"',
        f'  description={quoteattr(model.description)} generationTool="rths fmus"',
        '  variableNamingConvention="structured" numberOfEventIndicators="0">',
        f'  <CoSimulation modelIdentifier="{model.name}" canHandleVariableCommunicationStepSize="true"',
        f'    canInterpolateInputs="{str(model.can_interpolate_inputs).lower()}" '
        f'maxOutputDerivativeOrder="{model.max_output_derivative_order}" canGetAndSetFMUstate="true"',
        '    canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"'
        ' providesDirectionalDerivative="false">',
        "    <SourceFiles>",
        *[f'      <File name="{p.name}"/>' for p in model.source_files()],
        "    </SourceFiles>",
        "  </CoSimulation>",
        "  <UnitDefinitions>",
    ]
    for u in units:
        exps = " ".join(f'{k}="{e}"' for k, e in UNITS[u].items())
        out.append(f'    <Unit name={quoteattr(u)}><BaseUnit {exps}/></Unit>')
    out += ["  </UnitDefinitions>", "  <LogCategories>"]
    for cat, text in (("logEvents", "discrete events: damage, noise draws"),
                      ("logStatusWarning", "warnings"), ("logStatusError", "errors"),
                      ("logStatusFatal", "fatal errors"), ("logAll", "everything")):
        out.append(f'    <Category name="{cat}" description="{text}"/>')
    optional = " ".join(v.name for v in model.variables if v.causality == "input" and v.optional)
    out += ["  </LogCategories>", f'  <DefaultExperiment startTime="0" stepSize="{TAU!r}"/>',
            # which inputs may stay unconnected: every other input must be wired or given a value
            "  <VendorAnnotations>", '    <Tool name="rths">', f'      <OptionalInputs names="{optional}"/>',
            "    </Tool>", "  </VendorAnnotations>", "  <ModelVariables>"]
    for k, v in enumerate(model.variables, start=1):
        attrs = (f'name={quoteattr(v.name)} valueReference="{v.vr}" causality="{v.causality}" '
                 f'variability="{v.variability}"')
        if v.initial and v.causality not in ("parameter",):
            attrs += f' initial="{v.initial}"'
        attrs += f" description={quoteattr(v.description)}"
        inner = []
        if v.type == "Real" and v.unit:
            inner.append(f"unit={quoteattr(v.unit)}")
        if v.start is not None and v.initial != "calculated":
            inner.append(f'start="{_xml_number(v.start, v.type)}"')
        if v.min is not None:
            inner.append(f'min="{_xml_number(v.min, v.type)}"')
        if v.max is not None:
            inner.append(f'max="{_xml_number(v.max, v.type)}"')
        if v.der_of:
            inner.append(f'derivative="{index[v.der_of]}"')
        out.append(f"    <!-- {k} --><ScalarVariable {attrs}><{v.type} {' '.join(inner)}/></ScalarVariable>")
    outputs, derivatives, initial = [], [], []
    for v in model.variables:
        if v.causality == "output":
            deps = sorted(index[d] for d in v.depends + state_names)
            dep_text = " ".join(map(str, deps))
            kinds = " ".join("dependent" for _ in deps)
            outputs.append(f'      <Unknown index="{index[v.name]}" dependencies="{dep_text}" dependenciesKind="{kinds}"/>')
    for _, d in model.states:
        derivatives.append(f'      <Unknown index="{index[d.name]}"/>')
    for v in model.variables:
        if v.causality in ("output", "calculatedParameter") and v.initial == "calculated" or \
                v.der_of and v.initial == "calculated":
            initial.append(f'      <Unknown index="{index[v.name]}"/>')
    out += ["  </ModelVariables>", "  <ModelStructure>"]
    for tag, unknowns in (("Outputs", outputs), ("Derivatives", derivatives), ("InitialUnknowns", initial)):
        if unknowns:  # the schema wants at least one Unknown in each element present
            out += [f"    <{tag}>", *unknowns, f"    </{tag}>"]
    out += ["  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(out)


def model_folders() -> list[Path]:
    return sorted(p for p in MODELS_DIR.iterdir() if (p / "variables.yaml").is_file())


def find_model(name: str) -> Model:
    for folder in model_folders():
        if folder.name == name:
            return load_model(folder)
    raise KeyError(name)


README_VARIABLES = "## Variables"
README_PREAMBLE = ("Generated from `variables.yaml` (the single source of `modelDescription.xml` and `model_vars.h`) by\n"
                   "`rths fmus readme`. States are the variables named in a `der:` entry; their derivatives are locals.")


def variable_table(model: Model) -> str:
    """The readme's variable section: one row per declared variable (arrays once, as `name[…]`)."""
    rows = [README_VARIABLES, "", README_PREAMBLE, "",
            "| name | causality | type | unit | start | description |", "|---|---|---|---|---|---|"]
    seen: set[str] = set()
    for v in model.variables:
        if v.base in seen:
            continue
        seen.add(v.base)
        is_array = v.name != v.base
        start = "see variables.yaml" if is_array and v.start is not None else "" if v.start is None else f"{v.start:g}" \
            if v.type == "Real" else str(v.start).lower()
        rows.append(f"| `{v.base}{'[…]' if is_array else ''}` | {v.causality} | {v.type} | {v.unit or ''} | {start} "
                    f"| {v.description} |")
    return "\n".join(rows) + "\n"


def update_readme(model: Model) -> bool:
    """Rewrite the readme's variable section from variables.yaml; True if the file changed."""
    path = model.folder / "readme.md"
    text = path.read_text()
    head, found, _ = text.partition(README_VARIABLES)
    if not found:
        raise ModelError(f"{path}: no '{README_VARIABLES}' section")
    new = head + variable_table(model)
    if new != text:
        path.write_text(new)
    return new != text
