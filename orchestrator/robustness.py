"""Robustness maps: ``rths map FILE`` runs a grid of two plant properties for one or more controllers.

    description: the seed controller on the generic plant, actuator frequency x damping
    scenario:                                  # what every run shares (a scenario, benchmark layer allowed)
      benchmark: {structure: intact_without_damper, controller: adaptive_smc, command_coupling: y_gc_held}
      fmus: {plant: {model: generic_plant}}
    x: {key: fmus.plant.parameters.frequency, values: [10, 20, 40], label: actuator frequency (Hz)}
    y: {key: fmus.plant.parameters.damping, values: [0.3, 0.7, 1.0], label: damping ratio}
    controllers:                               # name -> scenario keys merged over the shared ones
      paper: {benchmark: {configuration: paper}}
      tuned: {benchmark: {configuration: paper}, identify: true}   # tuned from rths identify of each cell

``key`` is a dotted scenario path (as ``--set``), or a list of them that all take the value (e.g. the
specimen stiffness of the plant and of the numerical substructure). ``identify: true`` identifies each cell's plant first
(``rths identify`` with its defaults, in ``identify/<cell>``) and sets ``benchmark.tune`` from it. The runs go
through the sweep machinery (``orchestrator.sweep``: a process pool, one folder per run, finished runs are not
run again, ``criteria.csv``); each controller gets ``map_<name>.png``: J2 and J4 on the measured displacement
per cell, diverged and interlock-tripped cells marked.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path

from . import sweep, sweep_matrix
from .sweep_folders import finished_criteria
from .errors import ScenarioError, suggest as _suggest
from .yamlio import MAP_KEYS, apply_set, merge as _merge, read_yaml

AXIS_KEYS = {"key", "values", "label"}


def load_map(path: Path) -> tuple[dict, dict, dict]:
    """(x axis, y axis, controllers); one line per problem."""
    data = read_yaml(path, kind="map")
    problems = [f"{path}: {k}: unknown key{_suggest(k, MAP_KEYS)}" for k in data if k not in MAP_KEYS]
    axes = {}
    for name in ("x", "y"):
        axis = data.get(name)
        keys = axis.get("key") if isinstance(axis, dict) else None
        keys = [keys] if isinstance(keys, str) else keys
        if not (isinstance(keys, list) and keys and all(isinstance(k, str) for k in keys) and set(axis) <= AXIS_KEYS
                and isinstance(axis.get("values"), list) and axis["values"]):
            problems.append(f"{path}: {name}: expected {{key: dotted.scenario.path (or a list of them), values: [...], "
                            f"label: text}}")
            continue
        axes[name] = dict(axis, keys=keys, label=axis.get("label", keys[0].rsplit(".", 1)[-1]))
    controllers = data.get("controllers")
    if not (isinstance(controllers, dict) and controllers and all(isinstance(v, dict) for v in controllers.values())):
        problems.append(f"{path}: controllers: expected a mapping name: {{scenario keys, identify: true|false}}")
    if not isinstance(data.get("scenario", {}), dict):
        problems.append(f"{path}: scenario: expected a mapping of scenario keys")
    if problems:
        raise ScenarioError(problems)
    shared = copy.deepcopy(data.get("scenario") or {})
    for section, key in (("fmus", "fmu"), ("excitations", "file")):  # paths in the file are relative to it
        for entry in (shared.get(section) or {}).values():
            if isinstance(entry, dict) and key in entry:
                entry[key] = str((path.parent / str(entry[key])).resolve())
    if "tune" in (shared.get("benchmark") or {}):
        shared["benchmark"]["tune"] = str((path.parent / shared["benchmark"]["tune"]).resolve())
    return axes["x"], axes["y"], {name: dict(c, scenario=shared) for name, c in controllers.items()}


def cells(x: dict, y: dict, controllers: dict) -> tuple[list[str], list[dict]]:
    """(coordinate names, runs {coords, scenario, identify}) of the grid, controller by controller."""
    xname, yname = x["keys"][0].rsplit(".", 1)[-1], y["keys"][0].rsplit(".", 1)[-1]
    if xname == yname:
        xname, yname = x["keys"][0], y["keys"][0]
    runs = []
    for name, spec in controllers.items():
        own = {k: v for k, v in spec.items() if k not in ("identify", "scenario")}
        for yv in y["values"]:
            for xv in x["values"]:
                scenario = _merge(spec["scenario"], own)
                for key in x["keys"]:
                    apply_set(scenario, f"{key}={xv}")
                for key in y["keys"]:
                    apply_set(scenario, f"{key}={yv}")
                scenario.setdefault("log", {}).setdefault("every", sweep_matrix.DEFAULT_LOG_EVERY)
                runs.append({"coords": {"controller": name, xname: xv, yname: yv}, "scenario": scenario,
                             "identify": bool(spec.get("identify"))})
    return ["controller", xname, yname], runs


def _tune(run: dict, out: Path) -> str | None:
    """Identify the cell's plant and point its benchmark.tune at the result; the reason if that failed."""
    from .benchmark.tune import IDENTIFY_PLANT
    from .identify import Settings, identify
    from .runner import load_scenario
    folder = out / "identify" / sweep.run_id({k: v for k, v in run["coords"].items() if k != "controller"})
    if not (folder / "identification.json").exists():
        record = identify(load_scenario(run["scenario"]), Settings(), folder, IDENTIFY_PLANT)
        if record["status"] != "complete":
            return f"identification failed: {record['reason']}"
    run["scenario"].setdefault("benchmark", {})["tune"] = str((folder / "identification.json").resolve())
    return None


def run_map(path: Path, out: Path, jobs: int | None = None, progress=None) -> tuple[list[dict], int]:
    """Run every unfinished cell, draw the maps; returns (rows, number of cells that did not complete)."""
    x, y, controllers = load_map(path)
    names, runs = cells(x, y, controllers)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict | None] = [None] * len(runs)
    pending = []
    for i, r in enumerate(runs):
        reason = _tune(r, out) if r["identify"] else None
        done = finished_criteria(out / sweep.run_id(r["coords"]))
        if reason:
            rows[i] = sweep._row(r["coords"], "identification failed", None, reason)
        elif done is not None:
            rows[i] = sweep._row(r["coords"], "complete", done)
        else:
            pending.append(i)

    def finish(i: int, status: str, criteria, reason: str) -> None:
        rows[i] = sweep._row(runs[i]["coords"], status, criteria, reason)
        if progress:
            progress(sum(r is not None for r in rows), len(runs))
        sweep.write_tables(out, names, [r for r in rows if r is not None])

    sweep._run_on_pool(runs, pending, out, jobs or os.cpu_count() or 1, finish)
    complete = [r for r in rows if r is not None]
    sweep.write_tables(out, names, complete)
    from .robustness_plot import draw_maps
    draw_maps(out, names, complete, x, y, list(controllers))
    return complete, sum(r["status"] != "complete" for r in complete)


def add_parser(sub, func) -> None:
    from .cliargs import worker_count
    mp = sub.add_parser("map", help="robustness maps: a grid of two plant properties per controller (J2, J4)")
    mp.add_argument("map", help="map YAML file (orchestrator/robustness.py describes it)")
    mp.add_argument("--out", help="map folder (default: runs/<map name>); finished cells are not run again")
    mp.add_argument("--jobs", type=worker_count, help="worker processes (default: the number of cores; at most 4 "
                                                    "per core)")
    mp.add_argument("--quiet", action="store_true", help="no progress bar")
    mp.set_defaults(func=func)
