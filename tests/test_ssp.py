"""SSP 1.0: export a scenario, re-run the package with our master (bit for bit), and run it in an independent
engine (ecospy), whose Jacobi stepping holds every input and delays feedthrough paths by a step."""

import json

import numpy as np
import pandas as pd
import pytest

from conftest import REPO
from orchestrator.runner import load_scenario, run_scenario
from orchestrator.ssp import export_ssp

SETS = ["stop_time=5", "benchmark.structure=intact_without_damper"]  # a loop that tolerates a Jacobi engine


def run(source, folder, sets=()):
    scenario = load_scenario(source, sets)
    scenario.output["plots"] = False
    record, criteria = run_scenario(scenario, folder)
    assert record["status"] == "complete", record["reason"]
    return pd.read_parquet(folder / "timeseries.parquet"), criteria


@pytest.fixture(scope="module")
def package(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ssp")
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", SETS)
    path = export_ssp(scenario, folder / "system ü.ssp")
    return folder, path


def test_the_package_holds_the_system(package):
    import zipfile
    _, path = package
    names = zipfile.ZipFile(path).namelist()
    assert "SystemStructure.ssd" in names
    for fmu in ("numerical_substructure", "plant", "controller", "reference", "ground"):
        assert f"resources/{fmu}.fmu" in names  # the excitation is an FMU too
    ssd = zipfile.ZipFile(path).read("SystemStructure.ssd").decode()
    assert 'startElement="ground" startConnector="y"' in ssd and '"coupling": "exact"' in ssd


def test_our_master_reproduces_the_original_run_from_the_package(package):
    folder, path = package
    original, c1 = run(REPO / "scenarios" / "default.yaml", folder / "original", SETS)
    again, c2 = run(path, folder / "again")
    assert list(original.columns) == list(again.columns)
    assert original.equals(again)  # bit for bit
    assert json.dumps(c1) == json.dumps(c2)


def test_an_independent_engine_runs_the_package(package):
    try:
        from ecospy import EcosLib, EcosSimulation
    except (ImportError, OSError) as e:
        pytest.skip(f"ecospy cannot be imported here: {e}")
    folder, path = package
    ours = pd.read_parquet(folder / "again" / "timeseries.parquet") if (folder / "again").exists() \
        else run(path, folder / "again")[0]
    EcosLib.set_log_level("warn")
    sim = EcosSimulation(ssp_path=str(path), step_size=1 / 4096)
    assert sim.init(parameter_set="values")  # ecos applies a ParameterSet of the SSD by its name
    n = len(ours) - 1
    theirs = np.empty((n, 2))
    for k in range(n):
        sim.step()
        theirs[k] = sim.get_real("numerical_substructure::x_d"), sim.get_real("numerical_substructure::x[3]")
    sim.terminate()
    mine = ours[["numerical_substructure.x[1]", "numerical_substructure.x[3]"]].to_numpy()[1:]
    peak = np.max(np.abs(mine), axis=0)
    difference = np.max(np.abs(theirs - mine), axis=0) / peak
    print(f"ecospy vs our master, peak difference / peak: interface {difference[0]:.3%}, roof {difference[1]:.3%}")
    # the same FMUs: the trajectories agree to the coupling's effect (inputs held, one step of delay on the
    # controller's feedthrough path), not to rounding: 0.17 % of the peaks (README), to +-0.01 pp
    assert np.all(np.abs(difference - 0.0017) <= 0.0001 + 1e-12), difference
