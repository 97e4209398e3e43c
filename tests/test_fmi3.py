"""FMI 3.0 co-simulation FMUs from the same scenario syntax: a foreign-style C model written against the FMI 3.0
headers (tests/data/foreign/stepper3.c, no rths runtime) run by `rths run` and checked against independent
oracles: fmpy.simulate_fmu alone, hand-written loops over fmpy's FMU3Slave and FMU2Slave coupled. Measure:
max |error| over the run / the signal's range <= 1e-12."""

import ctypes
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pandas as pd
import pytest
import yaml
from fmpy.fmi2 import FMU2Slave
from conftest import export_python_fmu
from fmpy.fmi3 import FMU3Slave
from test_any_fmu import (FOREIGN, NOISE, STOP, TAU, excitation_values, lag, relative_error,  # noqa: F401
                          rezip, rths, scenario, stepper)

from orchestrator.cli import main
from orchestrator.fmu import STEP_FUNCTIONS, free, instantiate, read_fmu

HEADERS = Path(fmpy.__file__).parent / "c-code"
INPUTS = {"mode": 0, "enable": True}  # the discrete inputs not connected: given as start values
PARAMETERS = {"mode": 1, "enable": True, "gain": 2.0, "shift": 3, "label": "crane"}  # Int32, Boolean, Float64,
# UInt8, String


@pytest.fixture(scope="module")
def stepper3(tmp_path_factory) -> Path:
    """stepper3.c compiled against fmpy's copy of the FMI 3.0 headers and zipped with stepper3.xml."""
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    root = tmp_path_factory.mktemp("stepper3")
    binary = root / "binaries" / fmpy.platform_tuple / "stepper3.so"
    binary.parent.mkdir(parents=True)
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", f"-I{HEADERS}", "-o", str(binary),
                    str(FOREIGN / "stepper3.c"), "-lm"], check=True)
    fmu = root.parent / "stepper3.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(FOREIGN / "stepper3.xml", "modelDescription.xml")
        z.write(binary, binary.relative_to(root).as_posix())
    return fmu


@pytest.fixture(scope="module")
def lag3(tmp_path_factory) -> Path:
    """tests/data/foreign/lag3.py exported by pythonfmu3 (an FMI 3.0 exporter other than our C model)."""
    return export_python_fmu("pythonfmu3", FOREIGN / "lag3.py", tmp_path_factory.mktemp("lag3"))


def excitation_input(tmp_path, data):
    u = excitation_values(tmp_path, data)
    return u, np.array(list(zip(np.arange(len(u)) * TAU, u)), dtype=[("time", float), ("u", float)])


class Slave3:
    """fmpy's FMU3Slave set up as the master does: parameters, initialisation mode with start and stop."""

    def __init__(self, path, parameters: dict, name="oracle"):
        md = fmpy.read_model_description(str(path))
        self.v = {v.name: v for v in md.modelVariables}
        self.s = FMU3Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate()
        for key, value in parameters.items():
            self.set(key, value)
        self.s.enterInitializationMode(startTime=0.0, stopTime=STOP)

    def set(self, name, value):
        getattr(self.s, "set" + self.v[name].type)([self.v[name].valueReference], [value])

    def get(self, name):
        return getattr(self.s, "get" + self.v[name].type)([self.v[name].valueReference])[0]


@pytest.mark.parametrize("driver", ["numba", "python"])
def test_fmi3_alone_equals_fmpy(tmp_path, stepper3, driver):
    """Float64 in and out driven by an excitation, Int32 and Boolean outputs logged, a parameter of each type."""
    data = scenario({"s": {"fmu": str(stepper3), "parameters": PARAMETERS}}, [{"from": "u", "to": "s.u"}],
                    ["s.y", "s.count", "s.rising", "s.bad", "s.label_length"], excitations=NOISE)
    code, record, table = rths(tmp_path, data, "--driver", driver)
    assert code == 0 and record["status"] == "complete", record.get("reason")
    u, signal = excitation_input(tmp_path, data)
    oracle = fmpy.simulate_fmu(str(stepper3), stop_time=STOP, step_size=TAU, output_interval=TAU, input=signal,
                               start_values=PARAMETERS, output=["y", "count", "bad", "label_length"])
    for name in ("y", "count", "bad"):
        assert relative_error(table[f"s.{name}"], oracle[name]) <= 1e-12, name
    assert (table["s.label_length"] == len("crane")).all() and (oracle["label_length"] == len("crane")).all()
    # rising = u > x is direct feedthrough: fmpy records before it sets a point's input, so the oracle is a
    # loop over FMU3Slave that reads it after the input of the point is set, as the master does
    s = Slave3(stepper3, PARAMETERS)
    s.set("u", u[0])
    s.s.exitInitializationMode()
    rising = np.zeros(len(u), dtype=bool)
    for k in range(len(u)):
        s.set("u", u[k])
        rising[k] = s.get("rising")
        if k < len(u) - 1:
            s.s.doStep(k * TAU, TAU)
    np.testing.assert_array_equal(table["s.rising"].to_numpy(), rising)
    assert rising.any() and not rising.all()


@pytest.mark.parametrize("stop_at", [None, 0.25])
def test_a_pythonfmu3_fmu_equals_fmpy(tmp_path, lag3, stop_at):
    """Direct feedthrough without declared dependencies, the state set from the t = 0 input in initialisation
    mode, Int32 and Boolean outputs, a String parameter; and (stop_at) an end by terminateSimulation."""
    params = {"T": 0.05, "d": 0.5, "bias": 0.2, "x0": 0.1, "label": "crane", **({"stop_at": stop_at} if stop_at
                                                                                 else {})}
    data = scenario({"g": {"fmu": str(lag3), "parameters": params}}, [{"from": "u", "to": "g.u"}],
                    ["g.y", "g.steps", "g.above", "g.label_length"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0 and record["status"] == "complete", record.get("reason")
    u, signal = excitation_input(tmp_path, data)
    oracle = fmpy.simulate_fmu(str(lag3), stop_time=STOP, step_size=TAU, output_interval=TAU, input=signal,
                               start_values=params, output=["steps", "above", "label_length"])
    if stop_at:  # fmpy records the point after the step that asked to terminate (not done: the same values)
        assert "FMU 'g' ended the simulation at t = 0.250000 s" in record["reason"]
        oracle = oracle[:-1]
    assert len(table) == len(oracle)
    for name in ("steps", "above", "label_length"):
        np.testing.assert_array_equal(table[f"g.{name}"], oracle[name], err_msg=name)
    s = Slave3(lag3, params)  # y = x + d u: read after the point's input is set, as the master does
    s.set("u", u[0])
    s.s.exitInitializationMode()
    y = np.zeros(len(table))
    for k in range(len(table)):
        s.set("u", u[k])
        y[k] = s.get("y")
        if k < len(table) - 1:
            s.s.doStep(k * TAU, TAU)
    assert relative_error(table["g.y"], y) <= 1e-12
    assert table["g.above"].any() and (table["g.label_length"] == len("crane")).all()


def test_int32_and_boolean_connected_between_fmi3_and_fmi2(tmp_path, stepper3, stepper):
    """An FMI 2.0 Integer output into an FMI 3.0 Int32 input, an FMI 3.0 Boolean output into an FMI 2.0 Boolean
    input, against a loop over FMU2Slave and FMU3Slave in the master's order (rising after its input u)."""
    fmus = {"a": {"fmu": str(stepper), "parameters": {"mode": 0}},
            "b": {"fmu": str(stepper3), "parameters": {"enable": True}}}
    connections = [{"from": "u", "to": "a.u"}, {"from": "u", "to": "b.u"}, {"from": "a.count", "to": "b.mode"},
                   {"from": "b.rising", "to": "a.enable"}]
    data = scenario(fmus, connections, ["a.y", "b.y", "b.rising", "b.count"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    u, _ = excitation_input(tmp_path, data)
    md2 = fmpy.read_model_description(str(stepper))
    v2 = {v.name: v.valueReference for v in md2.modelVariables}
    a = FMU2Slave(guid=md2.guid, unzipDirectory=fmpy.extract(str(stepper)), modelIdentifier="stepper",
                  instanceName="a")
    a.instantiate()
    a.setupExperiment(startTime=0.0, stopTime=STOP)
    a.setInteger([v2["mode"]], [0])
    a.enterInitializationMode()
    b = Slave3(stepper3, {"enable": True})
    oracle = np.zeros((len(u), 3))

    def exchange(k):
        a.setReal([v2["u"]], [u[k]])
        b.set("u", u[k])
        b.set("mode", a.getInteger([v2["count"]])[0])
        a.setBoolean([v2["enable"]], [b.get("rising")])

    exchange(0)
    a.exitInitializationMode()
    b.s.exitInitializationMode()
    for k in range(len(u)):
        exchange(k)  # at t = 0 again after initialisation mode, as the master does
        oracle[k] = a.getReal([v2["y"]])[0], b.get("y"), b.get("rising")
        if k < len(u) - 1:
            a.doStep(k * TAU, TAU)
            b.s.doStep(k * TAU, TAU)
    for j, name in enumerate(("a.y", "b.y", "b.rising")):
        assert relative_error(table[name], oracle[:, j]) <= 1e-12, name
    assert table["b.rising"].any() and not table["b.rising"].all()
    assert record["coupling"][2]["from"] == "a.count" and "types" not in record["coupling"][2]


def test_feedback_pair_fmi3_fmi2_with_delay_equals_a_jacobi_loop(tmp_path, stepper3, lag, capsys):
    """Both outputs depend on their inputs without declaring it: delay: true on one connection breaks the loop;
    the oracle reads the delayed source before any input of the point is set."""
    lag_parameters = {"T": 0.05, "d": 0.5, "bias": 1.0, "x0": 0.3}
    s3_parameters = {"gain": -0.5, "feed": 0.3, **INPUTS}
    fmus = {"g": {"fmu": str(lag), "parameters": lag_parameters}, "s": {"fmu": str(stepper3),
                                                                        "parameters": s3_parameters}}
    loop = [{"from": "g.y", "to": "s.u"}, {"from": "s.y", "to": "g.u"}]
    code, _, _ = rths(tmp_path, scenario(fmus, loop, ["g.y"]))
    err = capsys.readouterr().err
    assert code == 2 and "algebraic loop through direct feedthrough: g.y -> s.u, s.y -> g.u" in err, err
    loop[0]["delay"] = True
    code, record, table = rths(tmp_path, scenario(fmus, loop, ["g.y", "s.y"]))
    assert code == 0, record.get("reason")
    md = fmpy.read_model_description(str(lag))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    g = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(lag)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="g")
    g.instantiate()
    g.setupExperiment(tolerance=float(md.defaultExperiment.tolerance), startTime=0.0, stopTime=STOP)
    for name, value in lag_parameters.items():
        g.setReal([vr[name]], [value])
    g.enterInitializationMode()
    s = Slave3(stepper3, s3_parameters)
    n = int(round(STOP / TAU)) + 1
    oracle = np.zeros((n, 2))

    def exchange():
        held = g.getReal([vr["y"]])[0]  # the delayed source, before any input of the point is set
        s.set("u", held)
        g.setReal([vr["u"]], [s.get("y")])

    exchange()
    g.exitInitializationMode()
    s.s.exitInitializationMode()
    for k in range(n):
        exchange()  # at t = 0 again after initialisation mode, as the master does
        oracle[k] = g.getReal([vr["y"]])[0], s.get("y")
        if k < n - 1:
            g.doStep(k * TAU, TAU)
            s.s.doStep(k * TAU, TAU)
    assert relative_error(table["g.y"], oracle[:, 0]) <= 1e-12
    assert relative_error(table["s.y"], oracle[:, 1]) <= 1e-12
    assert np.ptp(oracle[:, 1]) > 0.1


@pytest.mark.parametrize("ratio", [4, 0.5])
def test_an_fmi3_fmu_at_its_own_step_equals_fmpy(tmp_path, stepper3, ratio):
    """fmus.NAME.step: 4 tau (input at its own points, outputs held in between) and tau/2 (two steps per tau,
    the input held over both), against fmpy.simulate_fmu at the FMU's own step with the same inputs."""
    step = ratio * TAU
    data = scenario({"s": {"fmu": str(stepper3), "step": step, "parameters": PARAMETERS}},
                    [{"from": "u", "to": "s.u"}], ["s.y", "s.count"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0, record.get("reason")
    u = excitation_values(tmp_path, data)
    u_own = u[::int(ratio)] if ratio > 1 else np.repeat(u, int(1 / ratio))  # u at the FMU's own points
    signal = np.array(list(zip(np.arange(len(u_own)) * step, u_own)), dtype=[("time", float), ("u", float)])
    oracle = fmpy.simulate_fmu(str(stepper3), stop_time=STOP, step_size=step, output_interval=step, input=signal,
                               start_values=PARAMETERS, output=["y", "count"])
    for name in ("y", "count"):
        expected = np.repeat(oracle[name], int(ratio))[:len(table)] if ratio > 1 else oracle[name][::int(1 / ratio)]
        assert relative_error(table[f"s.{name}"], expected) <= 1e-12, name
    assert table["s.count"].iloc[-1] == int((len(table) - 1) / ratio)


def test_terminate_simulation_ends_the_run_normally(tmp_path, stepper3):
    end = 0.25
    data = scenario({"s": {"fmu": str(stepper3), "parameters": {"stop_at": end, **INPUTS}}},
                    [{"from": "u", "to": "s.u"}],
                    ["s.y", "s.count"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0 and record["status"] == "complete"
    assert record["reason"] == ("FMU 's' ended the simulation at t = 0.250000 s (fmi3DoStep returned "
                                "terminateSimulation true)")
    _, signal = excitation_input(tmp_path, data)
    oracle = fmpy.simulate_fmu(str(stepper3), stop_time=STOP, step_size=TAU, output_interval=TAU, input=signal,
                               start_values={"stop_at": end}, output=["y", "count"])
    # fmpy records the point after the step that asked to terminate (that step was not done: same values)
    assert oracle["time"][-1] == pytest.approx(end + TAU) and oracle["count"][-1] == oracle["count"][-2]
    oracle = oracle[:-1]
    assert table["time"].iloc[-1] == pytest.approx(end) and len(table) == len(oracle)
    assert relative_error(table["s.y"], oracle["y"]) <= 1e-12
    np.testing.assert_array_equal(table["s.count"], oracle["count"])


def test_terminate_simulation_of_a_slower_fmu_ends_the_run_where_its_step_began(tmp_path, stepper3):
    """At its own step of 4 tau the FMU asks to terminate in the step that begins at 0.25 s: the run ends there
    (not at the last point of that step), as fmpy.simulate_fmu at the FMU's own step sees it."""
    end, step = 0.25, 4 * TAU
    data = scenario({"s": {"fmu": str(stepper3), "step": step, "parameters": {"stop_at": end, **INPUTS}}},
                    [{"from": "u", "to": "s.u"}], ["s.y", "s.count"], excitations=NOISE)
    code, record, table = rths(tmp_path, data)
    assert code == 0 and record["status"] == "complete" and record["ended_by"]["time"] == end, record.get("reason")
    u_own = excitation_values(tmp_path, data)[::4]
    signal = np.array(list(zip(np.arange(len(u_own)) * step, u_own)), dtype=[("time", float), ("u", float)])
    oracle = fmpy.simulate_fmu(str(stepper3), stop_time=STOP, step_size=step, output_interval=step, input=signal,
                               start_values={"stop_at": end}, output=["y", "count"])[:-1]  # fmpy's extra point
    assert table["time"].iloc[-1] == pytest.approx(end) and len(table) == round(end / TAU) + 1
    expected = np.repeat(oracle["y"], 4)[:len(table)]
    assert relative_error(table["s.y"], expected) <= 1e-12


def test_nan_in_a_logged_fmi3_output_stops_the_run_naming_it(tmp_path, stepper3):
    data = scenario({"s": {"fmu": str(stepper3), "parameters": {"nan_at": 0.125, **INPUTS}}},
                    [{"from": "u", "to": "s.u"}],
                    ["s.y", "s.bad"], excitations=NOISE)
    code, record, _ = rths(tmp_path, data)
    assert code == 1 and record["status"] == "incomplete"
    assert "FMU 's' output bad is not finite at t = 0.125000 s" in record["reason"]


@pytest.mark.parametrize("signal, minus", [("s.count", None), ("s.y", "s.bad")])
def test_interlocks_watch_fmi3_variables(tmp_path, stepper3, signal, minus):
    """An Int32 output (count = k) and a difference of two Float64 outputs (y - bad, bad = t), tripping where the
    same signals from fmpy.simulate_fmu first reach the limit."""
    limit = 10 if minus is None else 0.05
    data = scenario({"s": {"fmu": str(stepper3), "parameters": INPUTS}}, [{"from": "u", "to": "s.u"}],
                    ["s.count", "s.y"], excitations=NOISE,
                    interlocks=[{"signal": signal, "limit": limit, "action": "abort", **({"minus": minus} if minus
                                                                                         else {})}])
    code, record, table = rths(tmp_path, data)
    oracle = fmpy.simulate_fmu(str(stepper3), stop_time=STOP, step_size=TAU, output_interval=TAU,
                               start_values=INPUTS, input=excitation_input(tmp_path, data)[1],
                               output=["y", "count", "bad"])
    watched = oracle["count"].astype(float) if minus is None else oracle["y"] - oracle["bad"]
    first = int(np.argmax(np.abs(watched) >= limit))
    assert code == 1 and 0 < first and np.abs(watched[first]) >= limit
    assert f"reached the limit {limit:g} at t = {first * TAU:.6f} s (step {first})" in record["reason"]


def without_co_simulation(stepper3, tmp_path) -> Path:
    xml = (FOREIGN / "stepper3.xml").read_text().replace("<CoSimulation", "<ModelExchange") \
        .replace(' canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="1"', "") \
        .replace(' hasEventMode="false" providesIntermediateUpdate="false"', "")
    return rezip(stepper3, tmp_path / "me.fmu", {"modelDescription.xml": xml.encode()})


def with_a_clock(stepper3, tmp_path) -> Path:
    clock = ('<Clock name="tick" valueReference="17" causality="input" intervalVariability="constant" '
             'intervalDecimal="0.1"/>\n  </ModelVariables>')
    xml = (FOREIGN / "stepper3.xml").read_text().replace("</ModelVariables>", clock)
    return rezip(stepper3, tmp_path / "clocked.fmu", {"modelDescription.xml": xml.encode()})


EXTRA_PARAMETERS = ('<Float64 name="gains" valueReference="20" causality="parameter" variability="fixed" start="0">'
                    '<Dimension start="3"/></Float64>'
                    '<Float32 name="f32p" valueReference="21" causality="parameter" variability="fixed" start="0"/>'
                    '<Float32 name="f32small" valueReference="22" causality="parameter" variability="fixed" start="0" '
                    'min="-1" max="2.5"/>'
                    '<Enumeration name="col" declaredType="Colour" valueReference="23" causality="parameter" '
                    'variability="fixed" start="1"/>'
                    '<UInt64 name="n64" valueReference="24" causality="parameter" variability="fixed" start="0"/>'
                    '\n  </ModelVariables>')
COLOURS = ('<TypeDefinitions><EnumerationType name="Colour"><Item name="red" value="1"/><Item name="green" value="2"/>'
           '<Item name="blue" value="5"/></EnumerationType></TypeDefinitions>\n  <ModelVariables>')


def with_extra_parameters(stepper3, tmp_path, replace=("", "")) -> Path:
    """Parameters the C model does not have (and a text replaced): the scenarios are refused before it runs."""
    xml = (FOREIGN / "stepper3.xml").read_text().replace("</ModelVariables>", EXTRA_PARAMETERS) \
        .replace("<ModelVariables>", COLOURS).replace(*replace)
    return rezip(stepper3, tmp_path / "extra.fmu", {"modelDescription.xml": xml.encode()})


@pytest.mark.parametrize("case, expected", [
    ({"parameters": {"gains": [1, 2, 3]}, "extra": True}, "FMU 's': parameter 'gains' is an array; the master sets "
                                                          "scalar"),
    ({"parameters": {"gains": 5}, "extra": True}, "FMU 's': parameter 'gains' is an array; the master sets scalar"),
    ({"parameters": {"label": [1, 2]}}, "FMU 's': parameter 'label' is a scalar String; got a list (give one value)"),
    ({"parameters": {"gain": [[1, 2], [3, 4]]}}, "FMU 's': parameter 'gain' is a scalar Float64; got a list"),
    ({"parameters": {"f32p": 1e39}, "extra": True}, "FMU 's': parameter 'f32p' = 1e+39 is outside its declared "
                                                     "range [-3.40282e+38, 3.40282e+38]"),
    ({"parameters": {"f32small": 3}, "extra": True}, "parameter 'f32small' = 3 is outside its declared range [-1, "
                                                     "2.5]"),
    ({"parameters": {"col": 3}, "extra": True}, "FMU 's': parameter 'col' = 3 is not an item of Colour; give an "
                                                "item value: 1 (red), 2 (green), 5 (blue)"),
    ({"parameters": {"col": "blue"}, "extra": True}, "parameter 'col' = 'blue' is not an item of Colour; give an "
                                                     "item value: 1 (red), 2 (green), 5 (blue)"),
    ({"parameters": {"mode": 2 ** 31}, "extra": True}, "parameter 'mode' = 2147483648 is outside its declared "
                                                       "range [-5, 5]"),
    ({"parameters": {"n64": 2 ** 64}, "extra": True}, "parameter 'n64' = 18446744073709551616 is outside its "
                                                      "declared range [0, 18446744073709551615]"),
    ({"extra": True, "replace": (' modelIdentifier="stepper3"', "")},
     "extra.fmu: its CoSimulation element has no modelIdentifier (the name of the binary)"),
    ({"extra": True, "replace": ('name="feed" valueReference="7"', 'name="feed"')},
     "extra.fmu: variable 'feed' has no valueReference in modelDescription.xml"),
    ({"extra": True, "replace": ('fmiVersion="3.0"', 'fmiVersion="1.0"')},
     "extra.fmu: FMI 1.0, but the master runs FMI 2.0 and 3.0 co-simulation FMUs"),
    ({"parameters": {"gainz": [1, 2]}}, "has no parameter 'gainz' (did you mean 'gain'?)"),
    ({"log": ["s.vec"]}, "FMU 's': 'vec' is an array (FMI 3.0 arrays are not connected, logged or set)"),
    ({"log": ["s.blob"]}, "FMU 's': 'blob' is Binary; the FMI 3.0 variables connected, logged and watched are "
                          "Float64, Int32, Boolean"),
    ({"coupling": "exact"}, "s.u: FMU 's' is FMI 3.0, whose co-simulation has no input derivatives; use "
                            "coupling: hold"),
    ({"coupling": "extrapolate"}, "s.u: FMU 's' is FMI 3.0, whose co-simulation has no input derivatives"),
    ({"parameters": {"shift": 300}}, "FMU 's': parameter 'shift' = 300 is outside its declared range [0, 255]"),
    ({"parameters": {"shift": 1.5}}, "FMU 's': parameter 'shift' is UInt8; got 1.5 (give an integer)"),
    ({"parameters": {"label": 3}}, "FMU 's': parameter 'label' is String; got 3 (quote it)"),
    ({"model_exchange": True}, "supports Model Exchange only; the master needs Co-Simulation"),
    ({"clock": True}, "FMU 's' has Clock variables (tick); the master runs fixed-step co-simulation without clocks"),
])
def test_unsupported_fmi3_features_are_refused_in_one_line(tmp_path, stepper3, capsys, case, expected):
    path = without_co_simulation(stepper3, tmp_path) if case.get("model_exchange") else \
        with_a_clock(stepper3, tmp_path) if case.get("clock") else \
        with_extra_parameters(stepper3, tmp_path, case.get("replace", ("", ""))) if case.get("extra") else stepper3
    connection = {"from": "u", "to": "s.u", **({"coupling": case["coupling"]} if "coupling" in case else {})}
    data = scenario({"s": {"fmu": str(path), "parameters": {**INPUTS, **case.get("parameters", {})}}}, [connection],
                    ["s.y", *case.get("log", [])], excitations=NOISE)
    code, _, _ = rths(tmp_path, data)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and not (tmp_path / "out").exists()
    assert len(err) == 1 and expected in err[0] and "scenario.yaml" in err[0], err


def test_fmus_info_lists_fmi3_variables(stepper3, capsys):
    assert main(["fmus", "info", str(stepper3)]) == 0
    out = capsys.readouterr().out
    assert "(FMI 3.0 co-simulation" in out and "interpolates inputs: no (FMI 3.0 has no input derivatives)" in out
    md = fmpy.read_model_description(str(stepper3))
    rows = {line.split()[0]: line.split() for line in out.splitlines()[4:] if line and not line.startswith(" ")}
    for v in md.modelVariables:
        assert rows[v.name][1:4] == [v.causality, v.variability, v.type + ("[3]" if v.dimensions else "")], v.name
    assert main(["fmus", "info", str(without_co_simulation(stepper3, stepper3.parent))]) == 2


def test_the_adapter_forwards_each_call_as_fmu3slave_makes_it(stepper3):
    """The loop's FMI 2.0 calls through the adapter against fmpy's FMU3Slave on a second instance: Float64,
    Int32, Boolean (65 values: more than one conversion chunk), output derivatives, the step and the
    terminated flag."""
    fmu = read_fmu("s", stepper3)
    instantiate(fmu, {"gain": 2.0, "stop_at": 2 * TAU}, 0.0, STOP)
    oracle = Slave3(stepper3, {"gain": 2.0, "stop_at": 2 * TAU})
    oracle.s.exitInitializationMode()
    functions = dict(zip(STEP_FUNCTIONS, fmu.function_addresses()))
    c, P = fmu.component, ctypes.c_void_p

    def call(name, restype_args, *args):
        return ctypes.CFUNCTYPE(ctypes.c_int, P, *restype_args)(functions[name])(c, *args)

    U, Y, MODE, RISING, ENABLE = (fmu.variable(n).valueReference for n in ("u", "y", "mode", "rising", "enable"))
    vr, real, ints = ctypes.c_uint * 1, ctypes.c_double * 1, ctypes.c_int * 1
    assert call("fmi2SetReal", (P, ctypes.c_size_t, P), vr(U), 1, real(0.75)) == 0
    assert call("fmi2SetInteger", (P, ctypes.c_size_t, P), vr(MODE), 1, ints(-2)) == 0
    many = (ctypes.c_uint * 65)(*[ENABLE] * 65)
    assert call("fmi2SetBoolean", (P, ctypes.c_size_t, P), many, 65, (ctypes.c_int * 65)(*[7] * 65)) == 0
    for name, value in (("u", 0.75), ("mode", -2), ("enable", True)):
        oracle.set(name, value)
    for k in range(3):
        got_y, got_dy, got_rising = real(), real(), (ctypes.c_int * 65)()
        assert call("fmi2GetReal", (P, ctypes.c_size_t, P), vr(Y), 1, got_y) == 0
        assert call("fmi2GetRealOutputDerivatives", (P, ctypes.c_size_t, P, P), vr(Y), 1, ints(1), got_dy) == 0
        assert call("fmi2GetBoolean", (P, ctypes.c_size_t, P), (ctypes.c_uint * 65)(*[RISING] * 65), 65,
                    got_rising) == 0
        assert got_y[0] == oracle.get("y")
        assert got_dy[0] == oracle.s.getOutputDerivatives([Y], [1])[0]
        assert list(got_rising) == [int(oracle.get("rising"))] * 65
        status = call("fmi2DoStep", (ctypes.c_double, ctypes.c_double, ctypes.c_int), k * TAU, TAU, 1)
        terminate = oracle.s.doStep(k * TAU, TAU)[1]
        flag = ints()
        assert call("fmi2GetBooleanStatus", (ctypes.c_int, P), 3, flag) == 0
        assert (status, flag[0]) == ((2, 1) if terminate else (0, 0)), k
    assert terminate
    assert call("fmi2SetRealInputDerivatives", (P, ctypes.c_size_t, P, P), vr(U), 1, ints(1), real(1.0)) == 3
    free(fmu)


def test_an_fmi3_fmu_reports_its_own_error_message(tmp_path, stepper3):
    """The FMU's logMessage reaches the run's reason: a step of 1 ms, no multiple of its internal step."""
    data = scenario({"s": {"fmu": str(stepper3), "parameters": {"u": 0.5, **INPUTS}}}, [], ["s.y"])
    data["tau"], data["stop_time"] = 0.001, 0.096
    code, record, _ = rths(tmp_path, data)
    assert code == 1, record.get("reason")
    assert "FMU 's' failed in fmi3DoStep at t = 0.000000 s (step 0): [Error] the step is not a multiple of " \
           "1/4096 s" in record["reason"]


def test_export_ssp_refuses_an_fmi3_fmu_in_one_line(tmp_path, stepper3, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(scenario({"s": {"fmu": str(stepper3), "parameters": PARAMETERS}},
                                            [{"from": "u", "to": "s.u"}], ["s.y"], excitations=NOISE)))
    assert main(["export-ssp", str(path), "--out", str(tmp_path / "s.ssp")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"rths: {path}: fmus.s.fmu: FMU 's' is FMI 3.0; export-ssp writes SSP 1.0 systems of FMI 2.0 "
                   f"FMUs"]
    assert not list(tmp_path.glob("s.ssp*"))


def test_without_a_c_compiler_an_fmi3_run_fails_in_one_line(tmp_path, stepper3, monkeypatch, capsys):
    """The adapter is compiled at the first FMI 3.0 run into the FMU cache: here a fresh one, and no compiler.
    In process: an FMU that cannot be instantiated is refused in one line, exit 2."""
    from orchestrator import fmi3
    monkeypatch.setenv("RTHS_FMU_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    fmi3.adapter_library.cache_clear()
    try:
        data = scenario({"s": {"fmu": str(stepper3), "parameters": INPUTS}}, [{"from": "u", "to": "s.u"}],
                        ["s.y"], excitations=NOISE)
        code, _, _ = rths(tmp_path, data, "--in-process")
    finally:
        fmi3.adapter_library.cache_clear()  # the next test finds the adapter in the user's cache again
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "FMU 's' could not be instantiated" in err[0]
    assert f"no C compiler '{tmp_path / 'no-such-cc'}' to build the FMI 3.0 adapter (set CC)" in err[0]


def test_the_safe_stop_ramps_an_fmi3_fmus_command(tmp_path, stepper3):
    """An FMI 3.0 FMU as the plant: an abort interlock stops the run, then the safe stop steps it alone with its
    Float64 command ramped linearly to zero from the excitation's value at the last point (numpy's law)."""
    ramp_time = 64 * TAU
    data = scenario({"s": {"fmu": str(stepper3), "parameters": INPUTS}}, [{"from": "u", "to": "s.u"}],
                    ["s.count", "s.y", "u"], excitations=NOISE,
                    interlocks=[{"signal": "s.count", "limit": 10, "action": "abort"}],
                    safe_stop={"command": "s.u", "ramp": "zero", "time": ramp_time})
    code, record, table = rths(tmp_path, data)
    meta, ramp = record["safe_stop"], pd.read_csv(tmp_path / "out" / "safe_stop.csv")
    assert code == 1 and record["reason"].startswith("interlock tripped") and "failed" not in meta
    assert meta["steps"] == 64 and len(ramp) == 65 and meta["from_value"] == table["u"].iloc[-1]
    elapsed = ramp["time"] - meta["from_time"]
    np.testing.assert_allclose(ramp["s.u"], meta["from_value"] * (1 - elapsed / ramp_time), rtol=1e-12, atol=1e-15)
    assert (np.diff(ramp["s.count"]) == 1).all()  # stepped at every point of the ramp


def test_an_unzipped_fmu_folder_is_refused_as_a_folder(stepper3, tmp_path, capsys):
    folder = tmp_path / "stepper3"
    zipfile.ZipFile(stepper3).extractall(folder)
    assert main(["fmus", "info", str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"rths: {folder}: is a folder (an unzipped FMU?): give the .fmu archive"], err
