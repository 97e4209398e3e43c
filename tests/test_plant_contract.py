"""The plant contract: a foreign plant FMU dropped in through a variable map, and the pre-run check of FMUs."""

import subprocess
import sys
import zipfile

import pytest

from conftest import REPO, export_python_fmu
from orchestrator.benchmark.criteria import NAMES
from orchestrator.runner import load_scenario, run_scenario

HERE = REPO / "tests"
BENCHMARK = {"structure": "intact_without_damper", "case": 4, "plant": "nominal", "controller": "adaptive_smc",
             "excitation": "elcentro"}
QUIET = {"noise_power_x": 0.0, "noise_power_F": 0.0}


@pytest.fixture(scope="module")
def python_plant(tmp_path_factory):
    """A plant FMU built at test time by another tool: pythonfmu, the equations in tests/data/python_plant.py."""
    return export_python_fmu("pythonfmu", HERE / "data" / "python_plant.py", tmp_path_factory.mktemp("pythonfmu"))


def run(tmp_path, name, benchmark, fmus=None, stop_time=10.0):
    scenario = load_scenario({"benchmark": benchmark, "stop_time": stop_time, "fmus": fmus or {}})
    scenario.output["plots"] = False
    record, criteria = run_scenario(scenario, tmp_path / name)
    assert record["status"] == "complete", record["reason"]
    return criteria


def test_foreign_plant_through_the_map_agrees_with_the_built_in_plant(tmp_path, python_plant):
    """Intact w/o d, El Centro (10 s), y_gc held (a pythonfmu FMU takes no input derivatives), noise off in
    both: the criteria are equal (README: 0.00 pp apart)."""
    held = dict(BENCHMARK, command_coupling="y_gc_held")
    built_in = run(tmp_path, "built_in", held, {"plant": {"parameters": QUIET}})
    foreign = run(tmp_path, "foreign", held, {"plant": {"fmu": str(python_plant),
                                                          "map": {"y_gc": "cmd_m", "x_m": "lvdt", "F_m": "loadcell"}}})
    for choice in ("estimated", "measured"):
        assert foreign[choice] == built_in[choice], choice
    assert foreign["true"] is None  # the foreign plant offers no true displacement: that row is null
    # how far the held command lies from the continuous-time command path (reported in docs/reproduction.md)
    interpolated = run(tmp_path, "interpolated", BENCHMARK, {"plant": {"parameters": QUIET}})
    gap = {n: round(built_in["estimated"][n] - interpolated["estimated"][n], 2) for n in NAMES}
    print("held minus interpolated command, x_hat criteria (pp):", gap)
    moved = [abs(gap[n]) for n in NAMES[3:]]  # J4-J9 move by 0.65-1.02 pp (README)
    assert min(moved) == pytest.approx(0.65, abs=0.005) and max(moved) == pytest.approx(1.02, abs=0.005), gap


def rths(*args):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], capture_output=True, text=True, cwd=REPO)


def broken_fmu(built, tmp_path, kind):
    """A copy of the built plant FMU, broken in one way."""
    src = zipfile.ZipFile(built["plant"])
    path = tmp_path / f"{kind}.fmu"
    if kind == "not_a_zip":
        path.write_text("this is no FMU")
        return path
    with zipfile.ZipFile(path, "w") as out:
        for item in src.infolist():
            data = src.read(item)
            if kind == "no_linux_binary" and item.filename.startswith("binaries/linux64"):
                continue
            if kind == "model_exchange_only" and item.filename == "modelDescription.xml":
                text = data.decode()
                start, end = text.index("<CoSimulation"), text.index("</CoSimulation>") + len("</CoSimulation>")
                data = (text[:start] + '<ModelExchange modelIdentifier="plant"/>' + text[end:]).encode()
            if kind == "no_model_description" and item.filename == "modelDescription.xml":
                continue
            out.writestr(item, data)
    return path


@pytest.mark.parametrize("kind, message", [
    ("not_a_zip", "not an FMU (not a zip archive)"),
    ("no_model_description", "no modelDescription.xml"),
    ("model_exchange_only", "supports Model Exchange only"),
    ("no_linux_binary", "no binary for this platform"),
])
def test_each_unusable_fmu_gives_its_one_line(built, tmp_path, kind, message):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"benchmark: {{excitation: elcentro, controller: adaptive_smc}}\n"
                        f"fmus: {{plant: {{fmu: {broken_fmu(built, tmp_path, kind)}}}}}\n")
    out = rths("run", str(scenario))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "FMU 'plant'" in lines[0], out.stderr


def test_every_mismatch_of_a_drop_in_plant_is_listed_before_anything_runs(built, tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"""benchmark: {{excitation: elcentro, controller: adaptive_smc, command_coupling: y_gc_held}}
fmus:
  plant:
    fmu: {built['plant']}
    map: {{y_gc: y_gcc, x_m: x_m}}
    parameters: {{k_ee: 1.0, damper: 3}}
""")
    out = rths("run", str(scenario), "--out", str(tmp_path / "run"))
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 3, out.stderr
    assert "has no variable 'y_gcc' (did you mean 'y_gc'?)" in out.stderr
    assert "has no parameter 'k_ee' (did you mean 'k_e'?)" in out.stderr
    assert "'damper' is Boolean; got 3" in out.stderr
    assert not (tmp_path / "run").exists()  # nothing ran, nothing was written
