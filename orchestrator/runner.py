"""One hybrid test from a scenario to a results folder: load, check, run, evaluate, store."""

from __future__ import annotations

from pathlib import Path

from . import results
from .benchmark import criteria as j_criteria, tracking
from .fmu import FMUError, read_fmu
from .master import WiringError, run
from .scenario import Scenario, ScenarioError, load


def builtin_fmu(name: str) -> Path:
    from fmus.build import fmu_path  # builds the FMU if it is missing or stale
    return fmu_path(name)


def load_scenario(source, sets=()) -> Scenario:
    return load(source, sets, builtin_fmu=builtin_fmu)


def run_scenario(scenario: Scenario, out: Path | None = None, driver: str = "numba", progress=None,
                 realtime: dict | None = None):
    """Returns (run record, criteria or None). Raises ScenarioError for input that cannot run.

    criteria (criteria.json) holds J1-J9 per displacement choice when evaluation.criteria is on, and the
    peak tracking errors under "tracking" when evaluation.tracking names signal pairs."""
    folder = Path(out or scenario.output["folder"]).absolute()  # a relative folder is relative to the cwd
    try:
        fmus_info = {}
        for name, (path, _) in scenario.system.fmus.items():
            fmu = read_fmu(name, path)
            fmus_info[name] = {"path": str(path), "guid": fmu.guid, "sha256": fmu.sha256()}
        results.start(folder, scenario)
        result = run(scenario.system, driver=driver, progress=progress, realtime=realtime)
    except (WiringError, FMUError) as e:
        raise ScenarioError([f"{scenario.path or '<scenario>'}: {e}"]) from None
    criteria = None
    if result.status == "complete":
        criteria = {}
        if scenario.evaluation.get("criteria"):
            criteria.update(j_criteria.evaluate(result.signals, scenario.evaluation, scenario.system.tau))
        if scenario.evaluation.get("tracking"):
            criteria["tracking"] = tracking.evaluate(result.signals, scenario.evaluation["tracking"])
        criteria = criteria or None
    record = results.write(folder, scenario, result, criteria, fmus_info)
    record["folder"] = str(folder)
    return record, criteria
