"""Expand a compact benchmark scenario into FMUs, parameters, excitations and wiring.

    benchmark:
      structure: damaged_with_damper   # intact_without_damper | intact_with_damper | damaged_with_damper
      case: 4                          # partitioning (building) case 1-4
      excitation: chirp_0.1_40         # elcentro | kobe | morgan | chirp_0.1_40 | chirp_0_10 | {record: file}
      plant: nominal                   # nominal | {perturbation_seed: N}
      controller: adaptive_smc         # adaptive_smc | smc (V-SMC) | pi_p (the benchmark's sample controller)
      configuration: paper             # paper | paper_calibrated (seed-method.md §5.9)
      command_coupling: u              # u: the plant applies the command filter to the adjusted command
                                       # u_held: the same, u held over each step (a plant sampling it once)
                                       # y_gc_held: the actuator command y_gc, held over each step (a D/A)
      inner_rate: 1                    # controller and plant exchange N times per step of tau (multi-rate)

The result is an ordinary explicit scenario (the master does not know it came from here). The coupling
defaults are the ones that reproduce the benchmark's continuous-time semantics (vrths-benchmark.md §10.1):
x_d, v_d, a_d exact from the numerical substructure's output derivatives, x_m extrapolated linearly, the
adjusted command u extrapolated linearly into the plant, which applies the command filter itself.
"""

from __future__ import annotations

import os
from pathlib import Path

from fmus.model import TAU

from .building_cases import BUILDING_CASES
from .perturbation import draw

REPO_DIR = Path(__file__).resolve().parents[2]
STRUCTURES = {
    "intact_without_damper": {"damper": False, "damage": False},
    "intact_with_damper": {"damper": True, "damage": False},
    "damaged_with_damper": {"damper": True, "damage": True},
}
RECORDS = {"elcentro": "elcentro.csv", "kobe": "kobe.csv", "morgan": "morgan.csv"}
CHIRPS = {"chirp_0.1_40": {"f1": 0.1, "f2": 40.0, "T": 90.0}, "chirp_0_10": {"f1": 0.0, "f2": 10.0, "T": 90.0}}
CONTROLLERS = ("adaptive_smc", "smc", "pi_p")
COMMAND_COUPLINGS = ("u", "u_held", "y_gc_held")
CONTROLLER_LOG = {  # what is stored of each controller (criteria signals are added by the loader)
    "adaptive_smc": ["x_hat", "v_hat", "u", "y_gc", "E", "Phi", "alpha_hat1", "alpha_hat2"],
    "smc": ["x_hat", "v_hat", "u", "y_gc", "E", "Phi"],
    "pi_p": ["y_p", "y_gc", "error"],
}
COMMAND_FILTER = {"d1": 53354.0, "d2": 1.0595e-4, "d3": 2.1072e-2}
CONFIGURATIONS = {
    "paper": {"controller": {"z2": 10.0, "theta0": 10.0}, "k_d": 6.5e-3},
    "paper_calibrated": {"controller": {"z2": 2.0, "theta0": 0.1}, "k_d": 7.8e-3},
}
SCALE = 0.4
KEYS = {"structure", "case", "excitation", "plant", "controller", "configuration", "noise_seeds", "command_coupling",
        "inner_rate"}


class BenchmarkError(ValueError):
    pass


def data_dir() -> Path:
    """The benchmark's data folder: $RTHS_DATA_DIR, else shared/data beside the repository."""
    return Path(os.environ.get("RTHS_DATA_DIR", REPO_DIR.parent / "shared" / "data"))


def _choice(spec: dict, key: str, options, default=None):
    value = spec.get(key, default)
    if value not in options:
        raise BenchmarkError(f"benchmark.{key}: {value!r} is not one of {list(options)}")
    return value


def excitation_entry(name_or_spec) -> dict:
    if isinstance(name_or_spec, dict):
        return dict(name_or_spec, scale=name_or_spec.get("scale", SCALE))
    if name_or_spec in RECORDS:
        return {"type": "record", "file": str(data_dir() / "ground_motions" / RECORDS[name_or_spec]), "scale": SCALE}
    if name_or_spec in CHIRPS:
        return {"type": "chirp", **CHIRPS[name_or_spec], "scale": SCALE}
    raise BenchmarkError(f"benchmark.excitation: {name_or_spec!r} is not one of "
                         f"{list(RECORDS) + list(CHIRPS)} or a mapping such as {{type: record, file: ...}}")


def expand(spec: dict, tau: float = TAU) -> dict:
    unknown = set(spec) - KEYS
    if unknown:
        raise BenchmarkError(f"benchmark: unknown keys {sorted(unknown)} (known: {sorted(KEYS)})")
    structure = STRUCTURES[_choice(spec, "structure", STRUCTURES, "damaged_with_damper")]
    case = _choice(spec, "case", BUILDING_CASES, 4)
    controller = _choice(spec, "controller", CONTROLLERS, "adaptive_smc")
    configuration = CONFIGURATIONS[_choice(spec, "configuration", CONFIGURATIONS, "paper")]
    plant = spec.get("plant", "nominal")
    if plant == "nominal":
        seed = None
    elif isinstance(plant, dict) and set(plant) == {"perturbation_seed"} and isinstance(plant["perturbation_seed"], int):
        seed = plant["perturbation_seed"]
    elif isinstance(plant, int) and not isinstance(plant, bool):
        seed = plant
    else:
        raise BenchmarkError("benchmark.plant: expected 'nominal', a perturbation seed N or {perturbation_seed: N}")
    command = _choice(spec, "command_coupling", COMMAND_COUPLINGS, "y_gc_held" if controller == "pi_p" else "u")
    if controller == "pi_p" and command != "y_gc_held":
        raise BenchmarkError("benchmark.command_coupling: pi_p drives the actuator through its D/A: y_gc_held only")
    inner_rate = spec.get("inner_rate", 1)
    if not (isinstance(inner_rate, int) and not isinstance(inner_rate, bool) and inner_rate >= 1):
        raise BenchmarkError(f"benchmark.inner_rate: expected a positive integer, got {inner_rate!r}")
    drawn = draw(seed)
    noise = spec.get("noise_seeds", {"x": 1, "F": 2})

    building = {k: BUILDING_CASES[case][k] for k in "MKC"}
    damper = {"damper": structure["damper"], "k_d": configuration["k_d"], "voltage": 1.0}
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
        plant_parameters["command_gain"] = 1.0261  # the sample controller's plant (vrths-benchmark.md §3.2, §7.5)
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
        "values": {"building": building, "command_filter": COMMAND_FILTER, "damper": damper, "damage": damage,
                   "specimen": specimen},
        "fmus": fmus,
        "excitations": {"ground": excitation_entry(spec.get("excitation", "chirp_0.1_40"))},
        "connections": connections,
        "log": {"signals": log, "optional": optional},
        # the benchmark's behaviour: the plant clips the actuator force and the run goes on; clips are counted
        "interlocks": [{"signal": "plant.f_a", "limit": 8900.0, "action": "warn", "optional": True}],
        "evaluation": {
            "criteria": True,
            "designated": ["numerical_substructure.x[1]", "numerical_substructure.x[2]", "numerical_substructure.x[3]"],
            "reference": ["reference.x[1]", "reference.x[2]", "reference.x[3]"],
            "experimental": {"estimated": None if controller == "pi_p" else "controller.x_hat", "measured": "plant.x_m",
                             "true": "plant.x"},
        },
        "provenance": {"benchmark": dict(spec), "perturbation": drawn if seed is not None else "nominal"},
    }
