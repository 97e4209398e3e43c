"""Expand a compact benchmark scenario into FMUs, parameters, excitations and wiring.

    benchmark:
      structure: damaged_with_damper   # intact_without_damper | intact_with_damper | damaged_with_damper
      case: 4                          # partitioning (building) case 1-4
      excitation: chirp_0.1_40         # elcentro | kobe | morgan | chirp_0.1_40 | chirp_0_10 | {type: record, file: ...}
      plant: nominal                   # nominal | {perturbation_seed: N}
      controller: adaptive_smc         # adaptive_smc | smc (V-SMC) | pi_p (the benchmark's sample controller)
      configuration: paper             # paper | paper_calibrated (the project's calibrated preset, see the docs)
      command_coupling: u              # u: the plant applies the command filter to the adjusted command
                                       # u_held: the same, u held over each step (a plant sampling it once)
                                       # y_gc_held: the actuator command y_gc, held over each step (a D/A)
      inner_rate: 1                    # controller and plant exchange N times per step of tau (multi-rate)
      damper_voltage: 1.0              # the MR damper's voltage (V), in the plant and the reference alike
      tune: identification.json        # the controller tuned from rths identify (benchmark/tune.py)
      limits: {command: 0.02}          # abort interlocks, on by default for a drop-in plant (benchmark/safety.py)

The result is an ordinary explicit scenario (the master does not know it came from here). The coupling
defaults are the ones that reproduce the benchmark's continuous-time semantics (Silva et al. (2020), Benchmark
control problem for real-time hybrid simulation, Mechanical Systems and Signal Processing): x_d, v_d, a_d exact
from the numerical substructure's output derivatives, x_m extrapolated linearly, the adjusted command u
extrapolated linearly into the plant, which applies the command filter itself.

The plant and the reference structure share the value groups damper, damage and specimen: a key of the group
changes both (``--set values.damage.t_damage=10``; the voltage also as ``damper_voltage``), and a run whose plant
and reference differ in one of them warns (``shared_value_warnings``).
"""

from __future__ import annotations

import os
from pathlib import Path

from fmus.model import TAU

from .building_cases import BUILDING_CASES

from .perturbation import draw
from . import validity

PACKAGE_DATA = Path(__file__).resolve().parent / "data"  # the benchmark's records and building cases (data/README.md)
STRUCTURES = {
    "intact_without_damper": {"damper": False, "damage": False},
    "intact_with_damper": {"damper": True, "damage": False},
    "damaged_with_damper": {"damper": True, "damage": True},
}
RECORDS = ("elcentro", "kobe", "morgan")  # data/ground_motions/<name>.csv
CHIRPS = {"chirp_0.1_40": {"f1": 0.1, "f2": 40.0, "T": 90.0}, "chirp_0_10": {"f1": 0.0, "f2": 10.0, "T": 90.0}}
CONTROLLERS = ("adaptive_smc", "smc", "pi_p")
COMMAND_COUPLINGS = ("u", "u_held", "y_gc_held")
CONTROLLER_LOG = {  # what is stored of each controller (criteria signals are added by the loader)
    "adaptive_smc": ["x_hat", "v_hat", "u", "y_gc", "E", "Phi", "alpha_hat1", "alpha_hat2"],
    "smc": ["x_hat", "v_hat", "u", "y_gc", "E", "Phi"],
    "pi_p": ["y_p", "y_gc", "error"],
}
MONITOR = {  # the live monitor's strip charts (rths run --monitor); signals an FMU lacks are left out
    # x_d is the numerical substructure's first floor, x[1], which the criteria log anyway
    "interface displacement: x_d = x[1], x_m, x_hat (m)": ["numerical_substructure.x[1]", "plant.x_m", "controller.x_hat"],
    "tracking error x_m - x_d (m)": ["plant.x_m - numerical_substructure.x[1]"],
    "measured force F_m (N)": ["plant.F_m"],
    "actuator command y_gc (m)": ["controller.y_gc"],
    "estimate alpha_hat1 (1/s^2)": ["controller.alpha_hat1"],
    "estimate alpha_hat2 (1/s)": ["controller.alpha_hat2"],
    "boundary layer Phi (m/s)": ["controller.Phi"],
}
COMMAND_FILTER = {"d1": 53354.0, "d2": 1.0595e-4, "d3": 2.1072e-2}
CONFIGURATIONS = {
    "paper": {"controller": {"z2": 10.0, "theta0": 10.0}, "k_d": 6.5e-3},
    "paper_calibrated": {"controller": {"z2": 2.0, "theta0": 0.1}, "k_d": 7.8e-3},
}
SCALE = 0.4
KEYS = {"structure", "case", "excitation", "plant", "controller", "configuration", "noise_seeds", "command_coupling",
        "inner_rate", "damper_voltage", "tune", "limits"}  # limits: benchmark/safety.py
# the values the reference structure shares with the plant: the criteria compare like with like only if equal
SHARED_GROUPS = ("damper", "damage", "specimen")


class BenchmarkError(ValueError):
    pass


def _own_records() -> Path | None:
    """The user's folder of records, $RTHS_DATA_DIR/ground_motions, if the variable is set."""
    return Path(os.environ["RTHS_DATA_DIR"]) / "ground_motions" if os.environ.get("RTHS_DATA_DIR") else None


def record_names() -> list[str]:
    """Ground-motion records a compact scenario may name: the user's own (<name>.csv in $RTHS_DATA_DIR/
    ground_motions) and the benchmark's three."""
    own = _own_records()
    names = sorted(p.stem for p in own.glob("*.csv")) if own and own.is_dir() else []
    return names + [n for n in RECORDS if n not in names]


def record_file(name: str) -> Path:
    """The user's record of that name if there is one, else the package's."""
    own = _own_records()
    return own / f"{name}.csv" if own and (own / f"{name}.csv").is_file() else PACKAGE_DATA / "ground_motions" / f"{name}.csv"


def _choice(spec: dict, key: str, options, default=None):
    value = spec.get(key, default)
    if value not in options:
        raise BenchmarkError(f"benchmark.{key}: {value!r} is not one of {list(options)}")
    return value


def excitation_entry(name_or_spec) -> dict:
    if isinstance(name_or_spec, dict):
        return dict(name_or_spec, scale=name_or_spec.get("scale", SCALE))
    if name_or_spec in CHIRPS:
        return {"type": "chirp", **CHIRPS[name_or_spec], "scale": SCALE}
    if isinstance(name_or_spec, str) and name_or_spec in record_names():
        return {"type": "record", "file": str(record_file(name_or_spec)), "scale": SCALE}
    raise BenchmarkError(f"benchmark.excitation: {name_or_spec!r} is not one of "
                         f"{record_names() + list(CHIRPS)} or a mapping such as {{type: record, file: ...}}")


def _tune(spec: dict, controller: str, controller_entry: dict, base_dir: Path | None) -> tuple[dict, dict]:
    """(command filter, provenance entry): the benchmark's, or tuned from benchmark.tune (a path relative to
    base_dir, the scenario file's folder), which also sets the controller's parameters in controller_entry."""
    if "tune" not in spec:
        return COMMAND_FILTER, {}
    from . import tune
    if not isinstance(spec["tune"], str):
        raise BenchmarkError(f"benchmark.tune: expected the path of an identification.json, got {spec['tune']!r}")
    try:
        command_filter, parameters = tune.tuning(tune.read((base_dir or Path.cwd()) / spec["tune"]), controller)
    except tune.TuneError as e:
        raise BenchmarkError(str(e)) from None
    controller_entry.setdefault("parameters", {}).update(parameters)
    return command_filter, {"tuning": dict(command_filter, **parameters)}


def _perturbation_seed(plant) -> int | None:
    """benchmark.plant: None for the nominal plant, else the seed of the perturbed plant's draw."""
    if plant == "nominal":
        return None
    if isinstance(plant, dict) and set(plant) == {"perturbation_seed"} and isinstance(plant["perturbation_seed"], int):
        return plant["perturbation_seed"]
    if isinstance(plant, int) and not isinstance(plant, bool):
        return plant
    raise BenchmarkError("benchmark.plant: expected 'nominal', a perturbation seed N or {perturbation_seed: N}")


def _evaluation(controller: str) -> dict:
    """J1-J9 of the three floors against the reference structure, for each experimental displacement, and what
    the validity verdict checks of the benchmark (benchmark/validity.py)."""
    designated = ["numerical_substructure.x[1]", "numerical_substructure.x[2]", "numerical_substructure.x[3]"]
    return {"criteria": True, "designated": designated, "reference": ["reference.x[1]", "reference.x[2]", "reference.x[3]"],
            "experimental": {"estimated": None if controller == "pi_p" else "controller.x_hat", "measured": "plant.x_m",
                             "true": "plant.x"},
            "validity": validity.section("plant.x_m", designated[0])}


def expand(spec: dict, tau: float = TAU, base_dir: Path | None = None) -> dict:  # base_dir: the scenario's folder (tune)
    unknown = set(spec) - KEYS
    if unknown:
        raise BenchmarkError(f"benchmark: unknown keys {sorted(unknown)} (known: {sorted(KEYS)})")
    structure = STRUCTURES[_choice(spec, "structure", STRUCTURES, "damaged_with_damper")]
    case = _choice(spec, "case", BUILDING_CASES, 4)
    controller = _choice(spec, "controller", CONTROLLERS, "adaptive_smc")
    configuration = CONFIGURATIONS[_choice(spec, "configuration", CONFIGURATIONS, "paper")]
    seed = _perturbation_seed(spec.get("plant", "nominal"))
    command = _choice(spec, "command_coupling", COMMAND_COUPLINGS, "y_gc_held" if controller == "pi_p" else "u")
    if controller == "pi_p" and command != "y_gc_held":
        raise BenchmarkError("benchmark.command_coupling: pi_p drives the actuator through its D/A: y_gc_held only")
    inner_rate = spec.get("inner_rate", 1)
    if not (isinstance(inner_rate, int) and not isinstance(inner_rate, bool) and inner_rate >= 1):
        raise BenchmarkError(f"benchmark.inner_rate: expected a positive integer, got {inner_rate!r}")
    drawn = draw(seed)
    noise = spec.get("noise_seeds", {"x": 1, "F": 2})

    building = {k: BUILDING_CASES[case][k] for k in "MKC"}
    voltage = spec.get("damper_voltage", 1.0)
    if not (isinstance(voltage, (int, float)) and not isinstance(voltage, bool) and voltage >= 0):
        raise BenchmarkError(f"benchmark.damper_voltage: expected a number of volts >= 0, got {voltage!r}")
    damper = {"damper": structure["damper"], "k_d": configuration["k_d"], "voltage": float(voltage)}
    damage = {"damage": structure["damage"], "t_damage": 14.0, "damage_factor": 0.1}
    specimen = {"k_e": drawn["k_e"]}
    plant_parameters = {"command_input": 0 if command == "y_gc_held" else 1, "beta1": drawn["beta1"], "beta2": drawn["beta2"],
                        "a3": drawn["a3"], "noise_seed_x": noise["x"], "noise_seed_F": noise["F"]}
    controller_entry = {"model": controller}
    if controller == "adaptive_smc":
        controller_entry.update(use=["command_filter"], parameters=dict(configuration["controller"]))
    elif controller == "smc":
        controller_entry["use"] = ["command_filter"]
    else:
        plant_parameters["command_gain"] = 1.0261  # the benchmark's plant model for its sample controller
    command_filter, tuning = _tune(spec, controller, controller_entry, base_dir)
    fmus = {
        "numerical_substructure": {"model": "numerical_substructure", "use": ["building", "specimen"]},
        "plant": {"model": "plant", "use": ["command_filter", "damper", "damage", "specimen"],
                  "parameters": plant_parameters},
        "controller": controller_entry,
        "reference": {"model": "reference_structure", "use": ["building", "damper", "damage", "specimen"]},
    }
    if inner_rate > 1:
        for name in ("plant", "controller"):
            fmus[name]["rate"] = inner_rate
    if controller == "pi_p" and (inner_rate > 1 or tau != TAU):  # a discrete controller: its sample time is
        controller_entry["parameters"] = {"sample_time": tau / inner_rate}  # its exchange step (default: TAU)
    designated = [("numerical_substructure.x_d", "controller.x_d")]
    if controller != "pi_p":
        designated += [("numerical_substructure.v_d", "controller.v_d"), ("numerical_substructure.a_d", "controller.a_d")]
    connections = [
        {"from": "ground", "to": "numerical_substructure.a_g"},
        {"from": "ground", "to": "reference.a_g"},
        {"from": "plant.F_m", "to": "numerical_substructure.F_m", "coupling": "hold"},
        *({"from": src, "to": dst, "coupling": "hold" if controller == "pi_p" else "exact"} for src, dst in designated),
        {"from": "plant.x_m", "to": "controller.x_m", "coupling": "hold" if controller == "pi_p" else "extrapolate"},
        {"from": "controller.y_gc", "to": "plant.y_gc", "coupling": "hold"} if command == "y_gc_held" else
        {"from": "controller.u", "to": "plant.u", "coupling": "extrapolate" if command == "u" else "hold"},
    ]
    log = ["numerical_substructure.x[1]", "numerical_substructure.x[2]", "numerical_substructure.x[3]",
           "numerical_substructure.a_d", "reference.x[1]", "reference.x[2]", "reference.x[3]",
           "plant.x_m", "plant.F_m"]
    # the plant contract's diagnostics, and the controller's signals: logged where the FMUs have them
    optional = ["plant.x", "plant.f_a", "plant.F_MR", "plant.y_gc_applied"]
    optional += [f"controller.{name}" for name in CONTROLLER_LOG[controller]]
    return {
        "values": {"building": building, "command_filter": command_filter, "damper": damper, "damage": damage,
                   "specimen": specimen},
        "fmus": fmus,
        "excitations": {"ground": excitation_entry(spec.get("excitation", "chirp_0.1_40"))},
        "connections": connections,
        "log": {"signals": log, "optional": optional, "monitor": MONITOR},
        # the benchmark's behaviour: the plant clips the actuator force and the run goes on; clips are counted
        "interlocks": [{"signal": validity.CLIP_SIGNAL, "limit": validity.FORCE_CLIP, "action": "warn", "optional": True}],
        "evaluation": _evaluation(controller),
        "provenance": {"benchmark": dict(spec), "perturbation": drawn if seed is not None else "nominal",
                       "reference": dict(structure, structure=spec.get("structure", "damaged_with_damper")), **tuning},
    }


def shared_value_warnings(data: dict, parameters: dict[str, dict]) -> list[str]:
    """One line per value of the damper, damage or specimen the plant and the reference structure are given
    differently (e.g. --set fmus.plant.parameters.voltage=1.5 changes only the plant): the criteria then
    compare the test with another structure. data: the resolved scenario; parameters: FMU -> its parameters."""
    if "benchmark" not in (data.get("provenance") or {}) or not {"plant", "reference"} <= set(parameters):
        return []
    plant, reference = parameters["plant"], parameters["reference"]
    lines = []
    for group in SHARED_GROUPS:
        for key in (data.get("values") or {}).get(group) or {}:
            if key in plant and key in reference and plant[key] != reference[key]:
                hint = "benchmark.damper_voltage" if key == "voltage" else f"values.{group}.{key}"
                lines.append(f"the plant and the reference structure differ in {key} (plant {plant[key]!r}, "
                             f"reference {reference[key]!r}): the criteria compare the test with another "
                             f"structure; {hint} sets both")
    return lines
