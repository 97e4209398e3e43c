"""SSP 1.0: export a scenario, re-run the package with our master (bit for bit), and run it in an independent
engine (ecospy), whose Jacobi stepping holds every input and delays feedthrough paths by a step."""

import json

import numpy as np
import pandas as pd
import pytest

from conftest import REPO
from orchestrator.runner import load_scenario, run_scenario
from orchestrator.ssp_export import export_ssp
from test_any_fmu import lag, stepper  # noqa: F401  (the hand-written C FMU and pythonfmu's, fixtures)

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


def test_a_package_runs_from_a_temporary_folder_and_leaves_nothing_behind(tmp_path):
    """rths run pkg.ssp (its FMUs in the forked FMU process): the same time history as the scenario it was
    exported from, nothing written beside the package, and the temporary folder gone when rths ends."""
    import os
    import subprocess
    import sys
    scenario = tmp_path / "vdp.yaml"
    scenario.write_text(f"extends: {REPO / 'scenarios' / 'van_der_pol.yaml'}\nstop_time: 0.25\n")
    (tmp_path / "pkg").mkdir()
    (tmp_path / "tmp").mkdir()
    env = dict(os.environ, TMPDIR=str(tmp_path / "tmp"))

    def rths(*argv):
        out = subprocess.run([sys.executable, "-m", "orchestrator.cli", *argv], capture_output=True, text=True,
                             cwd=REPO, env=env)
        assert out.returncode == 0, out.stderr

    rths("export-ssp", str(scenario), "--out", str(tmp_path / "pkg" / "p.ssp"))
    rths("run", str(tmp_path / "pkg" / "p.ssp"), "--out", str(tmp_path / "from_package"), "--quiet", "--no-plots")
    rths("run", str(scenario), "--out", str(tmp_path / "from_yaml"), "--quiet", "--no-plots")
    assert os.listdir(tmp_path / "pkg") == ["p.ssp"]
    assert os.listdir(tmp_path / "tmp") == []
    from_package, from_yaml = (pd.read_parquet(tmp_path / name / "timeseries.parquet")
                               for name in ("from_package", "from_yaml"))
    assert list(from_package.columns) == list(from_yaml.columns)  # trajectory.x_d keeps its name
    assert np.array_equal(from_package.to_numpy(), from_yaml.to_numpy())  # bit for bit
    fmus = json.loads((tmp_path / "from_package" / "run.json").read_text())["fmus"]
    assert fmus["plant"] == {"package": str(tmp_path / "pkg" / "p.ssp"), "member": "resources/plant.fmu",
                             "guid": fmus["plant"]["guid"], "sha256": fmus["plant"]["sha256"]}  # not the folder gone


def test_a_package_with_a_problem_leaves_no_extracted_files(tmp_path):
    import zipfile
    from orchestrator import extracted
    from orchestrator.errors import ScenarioError
    with zipfile.ZipFile(tmp_path / "p.ssp", "w") as z:
        z.writestr("SystemStructure.ssd", '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
                   'SystemStructureDescription" name="x" version="1.0"><ssd:System name="s"><ssd:Elements>'
                   '<ssd:Component name="plant" source="resources/plant.fmu"/></ssd:Elements></ssd:System>'
                   '</ssd:SystemStructureDescription>')
        z.writestr("resources/plant.fmu", "not a zip")
    before = set(extracted.root().glob("ssp-*"))
    with pytest.raises(ScenarioError, match=r"p\.ssp: component 'plant': resources/plant\.fmu: not an FMU"):
        load_scenario(tmp_path / "p.ssp")
    assert set(extracted.root().glob("ssp-*")) == before
    assert [p.name for p in tmp_path.iterdir()] == ["p.ssp"]


def _round_trip(tmp_path, data: dict):
    """The scenario's run and the run of its exported package: (from the YAML, from the .ssp, the .ssd text)."""
    import zipfile
    import yaml
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    package = export_ssp(load_scenario(tmp_path / "s.yaml"), tmp_path / "s.ssp")
    from_yaml, _ = run(tmp_path / "s.yaml", tmp_path / "from_yaml")
    from_package, _ = run(package, tmp_path / "from_package")
    return from_yaml, from_package, zipfile.ZipFile(package).read("SystemStructure.ssd").decode()


NOISE = {"u": {"type": "white_noise", "power": 1e-3, "seed": 7, "sample_time": 1 / 64, "duration": 0.25}}
ROUND_TRIPS = {  # each kind of scenario key export-ssp must carry: (fmus, connections, what the .ssd says)
    "scale and offset, units convert": (
        {"a": {"parameters": {"mode": 1, "enable": True}}, "b": {"parameters": {"mode": 1, "enable": True}}},
        [{"from": "u", "to": "a.u", "scale": 2.5, "offset": 1e-3}, {"from": "a.y", "to": "b.u", "units": "convert"}],
        ['<ssc:LinearTransformation factor="2.5" offset="0.001"/>',
         '<ssc:LinearTransformation factor="0.001" offset="0.0"/>']),
    "step slower than tau": (
        {"a": {"step": 4 / 1024, "parameters": {"mode": 1, "enable": True}}}, [{"from": "u", "to": "a.u"}],
        ['"step": 0.00390625']),
    "rate": (
        {"a": {"rate": 2, "parameters": {"mode": 1, "enable": True}}}, [{"from": "u", "to": "a.u"}], ['"rate": 2']),
    "Integer and Boolean with convert": (
        {"a": {}}, [{"from": "u", "to": "a.u"}, {"from": "u", "to": "a.mode", "convert": True, "scale": 100},
                    {"from": "u", "to": "a.enable", "convert": True}],
        ['<ssd:Connector name="mode" kind="input"><ssc:Integer/>', '"convert": true',
         '<ssd:Connector name="rising" kind="output"><ssc:Boolean/>']),
    "jacobi and delay": (
        {"a": {"parameters": {"mode": 1, "enable": True}}, "b": {"parameters": {"mode": 1, "enable": True}}},
        [{"from": "u", "to": "a.u"}, {"from": "a.y", "to": "b.u", "scale": 1e-3}], ['"delay": true']),
}


@pytest.mark.parametrize("case", ROUND_TRIPS)
def test_a_package_runs_as_its_scenario_for_every_kind_of_key(tmp_path, stepper, case):
    """scenario -> .ssp -> run: the same columns (an excitation keeps its name) and the same bits."""
    fmus, connections, said = ROUND_TRIPS[case]
    data = {"tau": 1 / 1024, "stop_time": 0.25, "excitations": NOISE, "connections": connections,
            "fmus": {name: dict(entry, fmu=str(stepper)) for name, entry in fmus.items()},
            "log": {"signals": ["u"] + [f"{name}.{v}" for name in fmus for v in ("y", "count", "rising")]},
            "output": {"plots": False}}
    if case == "jacobi and delay":
        data["coupling_scheme"] = "jacobi"
    from_yaml, from_package, ssd = _round_trip(tmp_path, data)
    for text in said:
        assert text in ssd
    assert list(from_package.columns) == list(from_yaml.columns)
    assert from_package.equals(from_yaml)  # bit for bit
    assert all(np.ptp(from_yaml[c]) > 0 for c in from_yaml.columns if c.endswith(".y"))  # something happens


def test_a_package_carries_a_tolerance_and_the_algebraic_loop_solver(tmp_path, lag):
    """The pythonfmu lag pair in a feedback loop solved at every point; a's tolerance reaches its
    fmi2SetupExperiment (it logs what it was given)."""
    from test_any_fmu import pair
    _, _, fmus = pair(lag)
    fmus["a"]["tolerance"] = 1e-9
    data = {"tau": 1 / 1024, "stop_time": 0.25, "fmus": fmus, "algebraic_loops": {"iterations": 60, "tolerance": 1e-15},
            "connections": [{"from": "a.y", "to": "b.u"}, {"from": "b.y", "to": "a.u"}],
            "log": {"signals": ["a.y", "b.y", "a.tolerance_seen"]}, "output": {"plots": False}}
    from_yaml, from_package, ssd = _round_trip(tmp_path, data)
    assert '"tolerance": 1e-09' in ssd and '"algebraic_loops": {"iterations": 60, "tolerance": 1e-15}' in ssd
    assert from_package.equals(from_yaml) and from_yaml["a.tolerance_seen"].iloc[-1] == 1e-9
    assert np.ptp(from_yaml["a.y"]) > 0


def test_every_connected_variable_is_a_connector_of_its_component(tmp_path, stepper):
    import xml.etree.ElementTree as ET
    import zipfile
    import yaml
    data = {"tau": 1 / 1024, "stop_time": 0.0625, "excitations": NOISE, "fmus": {"a": {"fmu": str(stepper)}},
            "connections": ROUND_TRIPS["Integer and Boolean with convert"][1], "log": {"signals": ["a.y"]}}
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    package = export_ssp(load_scenario(tmp_path / "s.yaml"), tmp_path / "s.ssp")
    root = ET.fromstring(zipfile.ZipFile(package).read("SystemStructure.ssd"))
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    connectors = {(c.get("name"), k.get("name")) for c in root.iterfind(".//ssd:Component", ns)
                  for k in c.iterfind("./ssd:Connectors/ssd:Connector", ns)}
    ends = [(c.get(f"{end}Element"), c.get(f"{end}Connector")) for c in root.iterfind(".//ssd:Connection", ns)
            for end in ("start", "end")]
    assert len(ends) == 6 and set(ends) <= connectors
