"""Any standard FMU, any wiring: foreign-style FMUs built here without our runtime (a C model written against
the FMI 2.0 headers, a pythonfmu model), each with one habit of exported FMUs, run by `rths run` and checked
against independent oracles: fmpy.simulate_fmu for single FMUs, hand-written loops over fmpy's FMU2Slave for
coupled ones. Measure: max |error| over the run / the signal's range <= 1e-12."""

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import export_python_fmu
from fmpy.fmi2 import FMU2Slave

from orchestrator.cli import main
from orchestrator.master import run
from orchestrator.scenario import load

FOREIGN = Path(__file__).parent / "data" / "foreign"
RUNTIME_HEADERS = Path(__file__).parents[1] / "models" / "runtime"
TAU = 1.0 / 1024
STOP = 0.5


def build_stepper(tmp_path_factory, *flags) -> Path:
    """The C model stepper.c, compiled (with the given -D flags) and zipped with stepper.xml."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    root = tmp_path_factory.mktemp("stepper")
    (root / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(FOREIGN / "stepper.xml", root / "modelDescription.xml")
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", *flags, f"-I{RUNTIME_HEADERS}", "-o",
                    str(root / "binaries" / "linux64" / "stepper.so"), str(FOREIGN / "stepper.c")], check=True)
    fmu = tmp_path_factory.mktemp("stepper_fmu") / "stepper.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        for f in ("modelDescription.xml", "binaries/linux64/stepper.so"):
            z.write(root / f, f)
    return fmu


@pytest.fixture(scope="module")
def stepper(tmp_path_factory) -> Path:
    return build_stepper(tmp_path_factory)


@pytest.fixture(scope="module")
def chatty_stepper(tmp_path_factory) -> Path:
    """The stepper that logs an error at initialisation and a warning at every step, each call returning OK."""
    return build_stepper(tmp_path_factory, "-DCHATTY")


@pytest.fixture(scope="module")
def lag(tmp_path_factory) -> Path:
    return export_python_fmu("pythonfmu", FOREIGN / "lag.py", tmp_path_factory.mktemp("lag"))


def scenario(fmus: dict, connections=(), log=(), **extra) -> dict:
    return {"tau": TAU, "stop_time": STOP, "fmus": fmus, "connections": list(connections),
            "log": {"signals": list(log)}, "output": {"plots": False, "format": "csv"}, **extra}


NOISE = {"u": {"type": "white_noise", "power": 1e-3, "seed": 7, "sample_time": 1 / 64, "duration": STOP}}


def rths(tmp_path: Path, data: dict, *args) -> tuple[int, dict, pd.DataFrame | None]:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), *args])
    record = json.loads((out / "run.json").read_text()) if (out / "run.json").exists() else {}
    table = pd.read_csv(out / "timeseries.csv") if (out / "timeseries.csv").exists() else None
    return code, record, table


def relative_error(ours, oracle) -> float:
    ours, oracle = np.asarray(ours, dtype=float), np.asarray(oracle, dtype=float)
    assert ours.shape == oracle.shape
    span = np.ptp(oracle) or max(1.0, float(np.max(np.abs(oracle))))
    return float(np.max(np.abs(ours - oracle)) / span)


def excitation_values(tmp_path, data) -> np.ndarray:
    path = tmp_path / "oracle.yaml"
    path.write_text(yaml.safe_dump(data))
    u = load(path).system.excitations["u"]
    return u.source.whole()[u.channel][0]


@pytest.mark.parametrize("driver", ["numba", "python"])
def test_c_model_alone_equals_fmpy(tmp_path, stepper, driver):
    """Fixed internal step, no input interpolation, Integer and Boolean outputs, an input non-zero at t = 0."""
    data = scenario({"s": {"fmu": str(stepper), "parameters": {"mode": 1, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.y", "s.count", "s.rising", "s.bad"], excitations=NOISE)
    code, record, table = rths(tmp_path, data, "--driver", driver)
    assert code == 0 and record["status"] == "complete", record.get("reason")
    u = excitation_values(tmp_path, data)
    assert u[0] != 0
    signal = np.array(list(zip(np.arange(len(u)) * TAU, u)), dtype=[("time", float), ("u", float)])
    oracle = fmpy.simulate_fmu(str(stepper), stop_time=STOP, step_size=TAU, output_interval=TAU, input=signal,
                               start_values={"mode": 1, "enable": True}, output=["y", "count", "bad"])
    for name in ("y", "count", "bad"):
        assert relative_error(table[f"s.{name}"], oracle[name]) <= 1e-12, name
    # fmpy records after each step, before the next input is set: a direct-feedthrough output is compared with
    # a loop over FMU2Slave that reads it after the input of the point is set, as the master does
    rising = single_loop(stepper, {"mode": 1, "enable": True}, u, "rising")
    assert relative_error(table["s.rising"], rising) <= 1e-12
    assert rising.any() and not rising.all()


def test_logged_integer_and_boolean_keep_their_type(tmp_path, stepper):
    data = scenario({"s": {"fmu": str(stepper), "parameters": {"mode": 1, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.y", "s.count", "s.rising"], excitations=NOISE)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    result = run(load(path).system, driver="python")
    assert result.signals["s.count"].dtype == np.int32 and result.signals["s.rising"].dtype == np.bool_
    np.testing.assert_array_equal(result.signals["s.count"], np.arange(len(result.time)))


def test_discard_with_terminated_ends_the_run_normally(tmp_path, stepper):
    end = 0.25
    data = scenario({"s": {"fmu": str(stepper), "parameters": {"stop_at": end, "mode": 0, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.y", "s.count"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0 and record["status"] == "complete"
    assert "FMU 's' ended the simulation at t = 0.250000 s" in record["reason"]
    assert record["ended_by"] == {"fmu": "s", "time": end}
    u = excitation_values(tmp_path, data)
    signal = np.array(list(zip(np.arange(len(u)) * TAU, u)), dtype=[("time", float), ("u", float)])
    oracle = fmpy.simulate_fmu(str(stepper), stop_time=STOP, step_size=TAU, input=signal, output=["y", "count"],
                               start_values={"stop_at": end})
    oracle = oracle[:-1] if oracle["time"][-1] == oracle["time"][-2] else oracle  # fmpy repeats the last point
    assert table["time"].iloc[-1] == pytest.approx(end) and len(table) == len(oracle)
    assert relative_error(table["s.y"], oracle["y"]) <= 1e-12


def test_nan_in_a_logged_output_stops_the_run_naming_it(tmp_path, stepper):
    data = scenario({"s": {"fmu": str(stepper), "parameters": {"nan_at": 0.125, "mode": 0, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.y", "s.bad"], excitations=NOISE)
    code, record, _ = rths(tmp_path, data)
    assert code == 1 and record["status"] == "incomplete"
    assert "FMU 's' output bad is not finite at t = 0.125000 s" in record["reason"]


def test_pythonfmu_lag_alone_equals_fmpy(tmp_path, lag):
    """Feedthrough without declared dependencies, state set from the t = 0 input in initialisation mode, the
    DefaultExperiment tolerance passed to fmi2SetupExperiment, a String parameter."""
    params = {"T": 0.05, "d": 0.5, "bias": 0.2, "x0": 0.1, "label": "crane"}
    data = scenario({"g": {"fmu": str(lag), "parameters": params}}, [{"from": "u", "to": "g.u"}],
                    ["g.y", "g.steps", "g.above", "g.tolerance_seen"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    u = excitation_values(tmp_path, data)
    signal = np.array(list(zip(np.arange(len(u)) * TAU, u)), dtype=[("time", float), ("u", float)])
    oracle = fmpy.simulate_fmu(str(lag), stop_time=STOP, step_size=TAU, output_interval=TAU, input=signal,
                               start_values=params, output=["steps", "above", "tolerance_seen"])
    assert oracle["tolerance_seen"][0] == 1e-7
    for name in ("steps", "above", "tolerance_seen"):
        assert relative_error(table[f"g.{name}"], oracle[name]) <= 1e-12, name
    assert relative_error(table["g.y"], single_loop(lag, params, u, "y")) <= 1e-12  # feedthrough, as above


def single_loop(path, parameters: dict, u, output: str) -> np.ndarray:
    """One FMU over FMU2Slave: at every point set u, then read the output (t = 0: in initialisation mode too)."""
    md = fmpy.read_model_description(str(path))
    variables = {v.name: v for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="single")
    s.instantiate()
    tolerance = md.defaultExperiment.tolerance if md.defaultExperiment else None
    s.setupExperiment(tolerance=None if tolerance is None else float(tolerance), startTime=0.0)
    for name, value in parameters.items():
        v = variables[name]
        setter = {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean, "String": s.setString}[v.type]
        setter([v.valueReference], [value])
    s.enterInitializationMode()
    s.setReal([variables["u"].valueReference], [u[0]])
    s.exitInitializationMode()
    out = variables[output]
    getter = {"Real": s.getReal, "Integer": s.getInteger, "Boolean": s.getBoolean}[out.type]
    values = np.zeros(len(u))
    for k in range(len(u)):
        s.setReal([variables["u"].valueReference], [u[k]])
        values[k] = getter([out.valueReference])[0]
        if k < len(u) - 1:
            s.doStep(k * TAU, TAU)
    s.terminate()
    s.freeInstance()
    return values


def pair(lag):
    a = {"T": 0.05, "d": 0.5, "bias": 1.0, "x0": 0.3}
    b = {"T": 0.2, "d": -0.4, "bias": 0.0, "x0": -0.2}
    return a, b, {"a": {"fmu": str(lag), "parameters": a}, "b": {"fmu": str(lag), "parameters": b}}


def slaves(lag, parameters: list[dict]):
    md = fmpy.read_model_description(str(lag))
    unzipped = fmpy.extract(str(lag))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out = []
    for k, params in enumerate(parameters):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="lag", instanceName=f"oracle{k}")
        s.instantiate()
        s.setupExperiment(tolerance=1e-7, startTime=0.0, stopTime=STOP)
        s.setReal([vr[n] for n in params], list(params.values()))
        s.enterInitializationMode()
        out.append(s)
    return out, vr


def oracle_pair(lag, a, b, delayed: set[str]) -> np.ndarray:
    """A hand-written loop over FMU2Slave: a.y -> b.u, b.y -> a.u; a delayed connection reads its source before
    any input of the point is set (Jacobi when both are); the other is read after."""
    (sa, sb), vr = slaves(lag, [a, b])
    n = int(round(STOP / TAU)) + 1
    y = np.zeros((n, 2))

    def exchange():
        early = {c: (sa if c == "a.y" else sb).getReal([vr["y"]])[0] for c in delayed}
        for source, src, dst in (("a.y", sa, sb), ("b.y", sb, sa)) if "a.y" in delayed else \
                (("b.y", sb, sa), ("a.y", sa, sb)):
            dst.setReal([vr["u"]], [early[source] if source in early else src.getReal([vr["y"]])[0]])

    exchange()
    sa.exitInitializationMode()
    sb.exitInitializationMode()
    for k in range(n):
        exchange()
        y[k] = sa.getReal([vr["y"]])[0], sb.getReal([vr["y"]])[0]
        if k < n - 1:
            sa.doStep(k * TAU, TAU)
            sb.doStep(k * TAU, TAU)
    for s in (sa, sb):
        s.terminate()
        s.freeInstance()
    return y


def test_feedback_pair_without_declared_dependencies_is_refused_naming_the_loop(tmp_path, lag, capsys):
    _, _, fmus = pair(lag)
    data = scenario(fmus, [{"from": "a.y", "to": "b.u"}, {"from": "b.y", "to": "a.u"}], ["a.y"])
    code, _, _ = rths(tmp_path, data)
    err = capsys.readouterr().err
    assert code == 2
    assert "algebraic loop through direct feedthrough: a.y -> b.u, b.y -> a.u; break it with 'delay: true'" in err


@pytest.mark.parametrize("how", ["jacobi", "delay_a", "delay_b"])
def test_feedback_pair_delayed_equals_a_hand_written_loop(tmp_path, lag, how):
    a, b, fmus = pair(lag)
    connections = [{"from": "a.y", "to": "b.u"}, {"from": "b.y", "to": "a.u"}]
    extra = {"coupling_scheme": "jacobi"} if how == "jacobi" else {}
    if how != "jacobi":
        connections[0 if how == "delay_a" else 1]["delay"] = True
    code, record, table = rths(tmp_path, scenario(fmus, connections, ["a.y", "b.y"], **extra))
    assert code == 0, record.get("reason")
    delayed = {"a.y", "b.y"} if how == "jacobi" else {"a.y"} if how == "delay_a" else {"b.y"}
    oracle = oracle_pair(lag, a, b, delayed)
    assert relative_error(table["a.y"], oracle[:, 0]) <= 1e-12
    assert relative_error(table["b.y"], oracle[:, 1]) <= 1e-12
    assert np.ptp(oracle[:, 1]) > 0.1


def test_integer_boolean_and_unit_converted_connections_equal_a_hand_written_loop(tmp_path, stepper):
    """a.count -> b.mode (Integer), a.rising -> b.enable (Boolean), a.y [mm] -> b.u [m] (units: convert)."""
    fmus = {"a": {"fmu": str(stepper), "parameters": {"mode": -1, "enable": True}},
            "b": {"fmu": str(stepper), "parameters": {"internal_step": 1 / 2048}}}
    connections = [{"from": "u", "to": "a.u"}, {"from": "a.count", "to": "b.mode"},
                   {"from": "a.rising", "to": "b.enable"}, {"from": "a.y", "to": "b.u", "units": "convert"}]
    data = scenario(fmus, connections, ["a.y", "b.y", "b.count"], excitations=NOISE)
    data["stop_time"] = 64 * TAU
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    u = excitation_values(tmp_path, data)
    oracle = hand_loop(stepper, u)
    assert relative_error(table["a.y"], oracle[:, 0]) <= 1e-12
    assert relative_error(table["b.y"], oracle[:, 1]) <= 1e-12
    assert np.ptp(oracle[:, 1]) > 0


def stepper_slaves(stepper, parameters: list[dict]) -> list[FMU2Slave]:
    """Instances of the stepper over fmpy's FMU2Slave, each with its parameters, in initialisation mode."""
    md = fmpy.read_model_description(str(stepper))
    unzipped = fmpy.extract(str(stepper))
    variables = {v.name: v for v in md.modelVariables}
    out = []
    for k, params in enumerate(parameters):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="stepper", instanceName=f"oracle{k}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        for name, value in params.items():
            v = variables[name]
            {"Real": s.setReal, "Integer": s.setInteger, "Boolean": s.setBoolean}[v.type]([v.valueReference], [value])
        s.enterInitializationMode()
        out.append(s)
    return out


def hand_loop(stepper, u, scale=1e-3, offset=0.0) -> np.ndarray:
    """a: u from the excitation; b: mode = a.count, enable = a.rising, u = scale * a.y + offset."""
    sa, sb = stepper_slaves(stepper, [{"mode": -1}, {"internal_step": 1 / 2048}])

    def exchange(k):
        sa.setReal([0], [u[k]])
        sb.setInteger([1], sa.getInteger([0]))
        sb.setBoolean([1], sa.getBoolean([0]))
        sb.setReal([0], [scale * sa.getReal([1])[0] + offset])

    exchange(0)
    sa.exitInitializationMode()
    sb.exitInitializationMode()
    y = np.zeros((len(u), 2))
    for k in range(len(u)):
        exchange(k)
        y[k] = sa.getReal([1])[0], sb.getReal([1])[0]
        if k < len(u) - 1:
            sa.doStep(k * TAU, TAU)
            sb.doStep(k * TAU, TAU)
    return y


def test_every_wiring_problem_is_listed_at_once(tmp_path, stepper, capsys):
    fmus = {"a": {"fmu": str(stepper), "parameters": {"mode": 0, "enable": True}},
            "b": {"fmu": str(stepper), "parameters": {"enable": True}}}
    connections = [{"from": "u", "to": "a.u"}, {"from": "a.count", "to": "b.u"},
                   {"from": "a.y", "to": "b.mode"}]
    code, _, _ = rths(tmp_path, scenario(fmus, connections, ["a.y"], excitations=NOISE))
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and not (tmp_path / "out").exists()
    assert len(err) == 2, err
    assert "a.count -> b.u: Integer into Real; add 'convert: true'" in err[0]
    assert "a.y -> b.mode: Real into Integer; add 'convert: true'" in err[1]


def test_parameter_values_are_checked_against_type_and_declared_range(tmp_path, stepper, capsys):
    params = {"mode": 9, "enable": 1, "internal_step": "fast", "nan_at": float("inf")}
    code, _, _ = rths(tmp_path, scenario({"s": {"fmu": str(stepper), "parameters": params}},
                                         [{"from": "u", "to": "s.u"}], ["s.y"], excitations=NOISE))
    err = capsys.readouterr().err
    assert code == 2 and not (tmp_path / "out").exists()
    assert "parameter 'mode' = 9 is outside its declared range [-5, 5]" in err
    assert "parameter 'enable' is Boolean; got 1" in err
    assert "parameter 'internal_step' is Real; got 'fast'" in err
    assert "parameter 'nan_at' is inf; it must be finite" in err


def test_an_output_with_a_start_value_takes_the_value_given_as_fmpy_sets_it(tmp_path, stepper):
    """FMI 2.0 lets a master set a variable with initial exact or approx before initialisation: the stepper's
    count (an output, initial exact) starts from the value given under parameters, as fmpy's start_values."""
    start = {"mode": 1, "enable": True, "count": 100}
    data = scenario({"s": {"fmu": str(stepper), "parameters": start}}, [{"from": "u", "to": "s.u"}],
                    ["s.y", "s.count"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    u = excitation_values(tmp_path, data)
    signal = np.array(list(zip(np.arange(len(u)) * TAU, u)), dtype=[("time", float), ("u", float)])
    oracle = fmpy.simulate_fmu(str(stepper), stop_time=STOP, step_size=TAU, output_interval=TAU, input=signal,
                               start_values=start, output=["y", "count"])
    assert np.array_equal(table["s.count"], oracle["count"]) and oracle["count"][0] == 100
    assert relative_error(table["s.y"], oracle["y"]) <= 1e-12


def test_an_output_without_a_start_value_cannot_be_given_one(tmp_path, stepper, capsys):
    """initial calculated (or no initial on an output): no fmi2SetXXX before initialisation, a one-line refusal."""
    xml = (FOREIGN / "stepper.xml").read_text().replace(
        '<ScalarVariable name="bad" valueReference="2" causality="output" variability="continuous" '
        'initial="exact"><Real start="0"/>',
        '<ScalarVariable name="bad" valueReference="2" causality="output" variability="continuous" '
        'initial="calculated"><Real/>')
    fmu = rezip(stepper, tmp_path / "calculated.fmu", {"modelDescription.xml": xml.encode()})
    code, _, _ = rths(tmp_path, scenario({"s": {"fmu": str(fmu), "parameters": {"bad": 1.0}}},
                                         [{"from": "u", "to": "s.u"}], ["s.y"], excitations=NOISE))
    assert code == 2 and not (tmp_path / "out").exists()
    assert "FMU 's': 'bad' is a continuous output with no start value to set" in capsys.readouterr().err


def test_an_error_an_fmu_logs_makes_the_run_invalid_though_its_calls_return_ok(tmp_path, chatty_stepper, capsys):
    """Counted by status in run.json and the report, one console line per FMU at the end (not one per step)."""
    data = scenario({"s": {"fmu": str(chatty_stepper), "parameters": {"mode": 1, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.y", "s.count"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    err = capsys.readouterr().err
    assert record["status"] == "complete" and code == 1  # it ran to the end, and it is not a result
    steps = int(table["s.count"].iloc[-1])  # the FMU's own count of its steps
    assert record["fmu_warnings"]["s"]["logged"] == {"Warning": steps, "Error": 1} and steps == round(STOP / TAU)
    assert record["fmu_warnings"]["s"]["logged_last"][-1] == "[Warning] still no resource file"
    assert "FMU errors: FMU 's' logged 1 error (last: [Error] Failed to open resource file)" in \
        record["validity"]["failed"]
    assert [line for line in err.splitlines() if "still no resource file" in line] == \
        [f"rths: FMU 's' logged {steps} Warning, 1 Error (last: [Warning] still no resource file)"]
    assert f"| s | {steps} Warning, 1 Error | 0 | [Warning] still no resource file |" in \
        (tmp_path / "out" / "report.md").read_text()


def rezip(source: Path, target: Path, replace: dict[str, bytes | None]) -> Path:
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w") as zout:
        for name in zin.namelist():
            if name not in replace:
                zout.writestr(name, zin.read(name))
        for name, data in replace.items():
            if data is not None:
                zout.writestr(name, data)
    return target


def test_guid_mismatch_between_xml_and_binary_is_refused(tmp_path, stepper, capsys):
    xml = (FOREIGN / "stepper.xml").read_text().replace("8c4e810f-3df3-4a00-8276-176fa3c9f000",
                                                       "00000000-1111-2222-3333-444444444444")
    fmu = rezip(stepper, tmp_path / "other.fmu", {"modelDescription.xml": xml.encode()})
    assert main(["fmus", "info", str(fmu)]) == 2
    code, _, _ = rths(tmp_path, scenario({"s": {"fmu": str(fmu), "parameters": {"mode": 0, "enable": True}}},
                                         [{"from": "u", "to": "s.u"}], ["s.y"], excitations=NOISE))
    err = capsys.readouterr().err
    assert code == 2 and not (tmp_path / "out").exists()
    assert "GUID mismatch: modelDescription.xml says {00000000-1111-2222-3333-444444444444}, the binary was " \
           "built for {8c4e810f-3df3-4a00-8276-176fa3c9f000}" in err


def test_fmus_info_lists_every_variable_with_names_whole(tmp_path, stepper, capsys):
    long_name = "a_very_long_parameter_name_that_other_tools_write_in_full_" * 2
    xml = (FOREIGN / "stepper.xml").read_text().replace('name="stop_at"', f'name="{long_name}"')
    fmu = rezip(stepper, tmp_path / "long.fmu", {"modelDescription.xml": xml.encode()})
    assert main(["fmus", "info", str(fmu)]) == 0
    out = capsys.readouterr().out
    md = fmpy.read_model_description(str(fmu))
    rows = {line.split()[0]: line.split() for line in out.splitlines() if line and not line.startswith(" ")}
    for v in md.modelVariables:
        assert rows[v.name][1:4] == [v.causality, v.variability, v.type], v.name
    assert main(["fmus", "info", "--brief", str(fmu)]) == 0
    brief = capsys.readouterr().out
    assert "nan_at" not in brief and "mode " in brief and "count " in brief


@pytest.mark.parametrize("case, expected", [
    ("text", "not an FMU (not a zip archive)"),
    ("empty_zip", "not an FMU (no modelDescription.xml in the archive)"),
    ("broken_xml", "unreadable modelDescription.xml"),
    ("fmi3", "supports Model Exchange only; the master needs Co-Simulation"),
])
def test_fmus_info_refuses_a_broken_or_unsupported_fmu_in_one_line(tmp_path, stepper, capsys, case, expected):
    path = tmp_path / f"{case}.fmu"
    if case == "text":
        path.write_text("not a zip\n")
    elif case == "empty_zip":
        zipfile.ZipFile(path, "w").close()
    elif case == "broken_xml":
        rezip(stepper, path, {"modelDescription.xml": b"<fmiModelDescription fmiVersion='2.0'"})
    else:
        rezip(stepper, path, {"modelDescription.xml": b'<?xml version="1.0"?><fmiModelDescription fmiVersion="3.0" '
                              b'modelName="m" instantiationToken="{x}"><ModelExchange modelIdentifier="m"/>'
                              b'<ModelVariables/><ModelStructure/></fmiModelDescription>'})
    assert main(["fmus", "info", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0] and err[0].startswith("rths: ")


def test_scale_and_offset_on_a_connection_equal_a_hand_written_loop(tmp_path, stepper):
    fmus = {"a": {"fmu": str(stepper), "parameters": {"mode": -1, "enable": True}},
            "b": {"fmu": str(stepper), "parameters": {"internal_step": 1 / 2048}}}
    connections = [{"from": "u", "to": "a.u"}, {"from": "a.count", "to": "b.mode"},
                   {"from": "a.rising", "to": "b.enable"},
                   {"from": "a.y", "to": "b.u", "scale": 0.002, "offset": 0.1}]
    data = scenario(fmus, connections, ["a.y", "b.y"], excitations=NOISE)
    data["stop_time"] = 64 * TAU
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    oracle = hand_loop(stepper, excitation_values(tmp_path, data), scale=0.002, offset=0.1)
    assert relative_error(table["b.y"], oracle[:, 1]) <= 1e-12


def test_different_units_without_conversion_are_refused(tmp_path, stepper, capsys):
    fmus = {"a": {"fmu": str(stepper), "parameters": {"mode": 0, "enable": True}},
            "b": {"fmu": str(stepper), "parameters": {"mode": 0, "enable": True}}}
    code, _, _ = rths(tmp_path, scenario(fmus, [{"from": "u", "to": "a.u"}, {"from": "a.y", "to": "b.u"}], ["b.y"],
                                         excitations=NOISE))
    assert code == 2 and "connection a.y -> b.u: unit mm into unit m" in capsys.readouterr().err


def test_interlock_on_an_integer_output(tmp_path, stepper):
    data = scenario({"s": {"fmu": str(stepper), "parameters": {"mode": 0, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.count"], excitations=NOISE,
                    interlocks=[{"signal": "s.count", "limit": 10, "action": "abort"}])
    code, record, table = rths(tmp_path, data)
    assert code == 1  # count = k: the 11th point (t = 10 tau) reaches the limit
    assert record["reason"] == (f"interlock tripped: |s.count| = 10 reached the limit 10 at t = {10 * TAU:.6f} s "
                                f"(step 10)")
    np.testing.assert_array_equal(table["s.count"], np.arange(len(table)))


def test_fmi2_warning_is_counted_not_fatal(tmp_path, stepper):
    warn_at = 0.25
    data = scenario({"s": {"fmu": str(stepper), "parameters": {"warn_at": warn_at, "mode": 0, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.y"], excitations=NOISE)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    result = run(load(path).system)
    steps = np.arange(int(round(STOP / TAU))) * TAU  # the start time of every fmi2DoStep
    assert result.status == "complete"
    assert result.warnings["s"]["count"] == int(np.count_nonzero(steps >= warn_at)) > 0


def test_a_slower_fmu_equals_fmpy_at_its_own_step_and_holds_in_between(tmp_path, stepper):
    """fmus.NAME.step: 4 tau. Its input is the excitation at its own communication points; in between its
    outputs are those of its last communication point."""
    period = 4
    data = scenario({"s": {"fmu": str(stepper), "step": period * TAU, "parameters": {"mode": 1, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.y", "s.count"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    u = excitation_values(tmp_path, data)[::period]
    signal = np.array(list(zip(np.arange(len(u)) * period * TAU, u)), dtype=[("time", float), ("u", float)])
    oracle = fmpy.simulate_fmu(str(stepper), stop_time=STOP, step_size=period * TAU, output_interval=period * TAU,
                               input=signal, start_values={"mode": 1, "enable": True}, output=["y", "count"])
    for name in ("y", "count"):
        held = np.repeat(oracle[name], period)[:len(table)]
        assert relative_error(table[f"s.{name}"], held) <= 1e-12, name
    assert table["s.count"].iloc[-1] == (len(table) - 1) // period


def test_a_slow_source_feeds_a_fast_target_held(tmp_path, stepper):
    """a at 4 tau -> b at tau: b gets a's value of a's last communication point, against a hand-written loop."""
    period = 4
    fmus = {"a": {"fmu": str(stepper), "step": period * TAU, "parameters": {"mode": -1, "enable": True}},
            "b": {"fmu": str(stepper), "parameters": {"enable": True}}}
    connections = [{"from": "u", "to": "a.u"}, {"from": "a.count", "to": "b.mode"},
                   {"from": "a.y", "to": "b.u", "scale": 1e-3}]
    data = scenario(fmus, connections, ["a.y", "b.y"], excitations=NOISE)
    data["stop_time"] = 64 * TAU
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    u = excitation_values(tmp_path, data)
    sa, sb = stepper_slaves(stepper, [{"mode": -1}, {}])
    sa.setReal([0], [u[0]])
    sb.setInteger([1], sa.getInteger([0]))
    sb.setReal([0], [1e-3 * sa.getReal([1])[0]])
    for s in (sa, sb):
        s.exitInitializationMode()
    b_y = np.zeros(len(u))
    for k in range(len(u)):
        if k % period == 0:  # a's communication point: a's input set, a's outputs read for b
            sa.setReal([0], [u[k]])
            a_y, a_count = sa.getReal([1])[0], sa.getInteger([0])
            sa.doStep(k * TAU, period * TAU)
        sb.setInteger([1], a_count)
        sb.setReal([0], [1e-3 * a_y])
        b_y[k] = sb.getReal([1])[0]
        sb.doStep(k * TAU, TAU)
    assert relative_error(table["b.y"], b_y) <= 1e-12


def test_real_into_integer_with_convert_rounds_to_nearest(tmp_path, stepper):
    data = scenario({"s": {"fmu": str(stepper), "parameters": {"enable": True}}},
                    [{"from": "u", "to": "s.u"}, {"from": "u", "to": "s.mode", "convert": True, "scale": 20.0}],
                    ["s.y"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    u = excitation_values(tmp_path, data)
    (s,) = stepper_slaves(stepper, [{}])
    y = np.zeros(len(u))
    for k in range(len(u)):
        s.setReal([0], [u[k]])
        s.setInteger([1], [int(np.rint(20.0 * u[k]))])
        if k == 0:
            s.exitInitializationMode()
        y[k] = s.getReal([1])[0]
        if k < len(u) - 1:
            s.doStep(k * TAU, TAU)
    assert len(set(np.rint(20.0 * u))) > 3  # the mode takes several integer values
    assert relative_error(table["s.y"], y) <= 1e-12


def test_an_iterated_algebraic_loop_equals_its_exact_solution(tmp_path, lag):
    """algebraic_loops: the pair's loop y_a = x_a + d_a y_b, y_b = x_b + d_b y_a solved at every point (and in
    initialisation mode), against the closed-form solution, with x_a, x_b read from the FMUs at zero input."""
    a, b, fmus = pair(lag)
    connections = [{"from": "a.y", "to": "b.u"}, {"from": "b.y", "to": "a.u"}]
    data = scenario(fmus, connections, ["a.y", "b.y"], algebraic_loops={"iterations": 60, "tolerance": 1e-15})
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    (sa, sb), vr = slaves(lag, [a, b])
    n = int(round(STOP / TAU)) + 1
    oracle = np.zeros((n, 2))

    def solve():
        for s in (sa, sb):
            s.setReal([vr["u"]], [0.0])
        x_a, x_b = sa.getReal([vr["y"]])[0], sb.getReal([vr["y"]])[0]
        y_a = (x_a + a["d"] * x_b) / (1 - a["d"] * b["d"])
        y_b = x_b + b["d"] * y_a
        sa.setReal([vr["u"]], [y_b])
        sb.setReal([vr["u"]], [y_a])
        return y_a, y_b

    solve()
    sa.exitInitializationMode()
    sb.exitInitializationMode()
    for k in range(n):
        oracle[k] = solve()
        if k < n - 1:
            sa.doStep(k * TAU, TAU)
            sb.doStep(k * TAU, TAU)
    assert relative_error(table["a.y"], oracle[:, 0]) <= 1e-12
    assert relative_error(table["b.y"], oracle[:, 1]) <= 1e-12


def test_an_algebraic_loop_that_does_not_converge_stops_the_run(tmp_path, lag):
    _, _, fmus = pair(lag)
    fmus["a"]["parameters"]["d"], fmus["b"]["parameters"]["d"] = 2.0, 1.5  # |d_a d_b| > 1: the iteration diverges
    data = scenario(fmus, [{"from": "a.y", "to": "b.u"}, {"from": "b.y", "to": "a.u"}], ["a.y"],
                    algebraic_loops={"iterations": 10, "tolerance": 1e-12})
    code, record, _ = rths(tmp_path, data)
    assert code == 1 and "algebraic loop not converged in 10 passes to 1e-12 at t = 0.000000 s" in record["reason"]
    assert record["stopped_by"] == "loop not converged"


@pytest.mark.parametrize("change, expected", [
    ({"connections": [{"from": "u", "to": "s.u", "delay": True}]},
     "u -> s.u: delay: an excitation is known at every point; delay FMU outputs only"),
    ({"step": 1.5 * TAU}, "fmus.s.step: 0.00146484375 s is neither a multiple nor a divisor of tau"),
    ({"connections": [{"from": "u", "to": "s.u", "units": "convert"}]},
     "u -> s.u: units: convert needs two FMU ends; give scale: and offset:"),
])
def test_connection_and_step_options_that_cannot_work_are_refused(tmp_path, stepper, capsys, change, expected):
    fmu = {"fmu": str(stepper), "parameters": {"mode": 0, "enable": True}}
    if "step" in change:
        fmu["step"] = change["step"]
    data = scenario({"s": fmu}, change.get("connections", [{"from": "u", "to": "s.u"}]), ["s.y"],
                    excitations=NOISE)
    code, _, _ = rths(tmp_path, data)
    err = capsys.readouterr().err
    assert code == 2 and expected in err and not (tmp_path / "out").exists()


def test_two_runs_of_one_scenario_extract_the_fmu_once(tmp_path, stepper, monkeypatch):
    """Each run forks a child that instantiates the FMU; the archive is unzipped by the first only. Counted by
    a line per extraction in a file (a forked child's calls are not seen by a counter in this process)."""
    from orchestrator import extracted
    fmu = tmp_path / "copy.fmu"  # a file version no other test has extracted
    shutil.copy(stepper, fmu)
    calls = tmp_path / "extractions.txt"

    def counted(filename, unzipdir=None):
        with open(calls, "a") as f:
            f.write(f"{filename}\n")
        return fmpy.extract(filename, unzipdir)

    monkeypatch.setattr(extracted, "extract", counted)
    data = scenario({"s": {"fmu": str(fmu), "parameters": {"mode": 1, "enable": True}}},
                    [{"from": "u", "to": "s.u"}], ["s.y"], excitations=NOISE)
    tables = []
    for run_dir in ("first", "second"):
        (tmp_path / run_dir).mkdir()
        code, _, table = rths(tmp_path / run_dir, data)
        assert code == 0
        tables.append(table)
    assert calls.read_text().splitlines() == [str(fmu)]
    pd.testing.assert_frame_equal(tables[0], tables[1])


def test_the_extracted_folders_are_removed_when_the_process_exits(tmp_path, stepper):
    script = ("from orchestrator import extracted; from orchestrator.fmu import read_fmu, instantiate, free\n"
              f"fmu = read_fmu('s', {str(stepper)!r}); instantiate(fmu, {{}}, 0.0, 1.0); free(fmu)\n"
              "print(extracted.root()); assert any(extracted.root().iterdir())\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    root = Path(done.stdout.strip().splitlines()[-1])
    assert root.name.startswith("rths-fmus-") and not root.exists()


def test_export_ssp_writes_a_string_parameter(tmp_path, lag):
    import xml.etree.ElementTree as ET
    data = scenario({"g": {"fmu": str(lag), "parameters": {"T": 0.05, "label": "crane & <rig>"}}},
                    [{"from": "u", "to": "g.u"}], ["g.y"], excitations=NOISE)
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["export-ssp", str(path), "--out", str(tmp_path / "g.ssp")]) == 0
    with zipfile.ZipFile(tmp_path / "g.ssp") as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    values = {p.get("name"): (child.tag.split("}")[1], child.get("value"))
              for p in root.iter() if p.tag.endswith("}Parameter") for child in p}
    assert values["label"] == ("String", "crane & <rig>") and values["T"] == ("Real", "0.05")
