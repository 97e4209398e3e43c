"""The built FMUs load and step unchanged in two independent engines from PyPI: libcosimpy and ecospy.

Each FMU runs for a second, driven where it has inputs by a free Van der Pol oscillation through a path
without direct feedthrough, and every Real output must equal our master's run of the same system (to the
rounding of the time points). (A Jacobi
engine and our master agree exactly on such paths; on a feedthrough path a Jacobi engine adds a step of
delay.) If an engine cannot be imported the test is skipped with the reason.
"""

import numpy as np
import pytest

from orchestrator.master import Connection, System, run

H = 1.0 / 4000  # libcosim counts time in integer nanoseconds: 1/4096 s is not representable
STEPS = 4000
DRIVER = {"model": "van_der_pol_plant", "parameters": {"x0": 0.01, "hMax": H}, "output": "x"}
CASES = {  # FMU -> (its parameters, the input the oscillation drives)
    "numerical_substructure": ({}, "a_g"),
    "reference_structure": ({"damper": True}, "a_g"),
    "plant": ({"command_input": 0}, "y_gc"),
    "adaptive_smc": ({}, "x_d"),
    "smc": ({}, "x_d"),
    "pi_p": ({"sample_time": H, "x_d": 1e-3}, None),  # every output depends directly on x_d: a constant input
    "van_der_pol_plant": ({"x0": 0.02, "v0": -0.1}, None),
    "bls_smc": ({"x_d": 1e-3, "x": 1e-3}, None),  # at rest on the target: the layer Phi grows, u holds
}


def engine(name):
    try:
        if name == "libcosimpy":
            import libcosimpy.CosimExecution  # noqa: F401
        else:
            import ecospy  # noqa: F401  (needs Debian's libtbb12)
    except (ImportError, OSError) as e:
        pytest.skip(f"{name} cannot be imported here: {e}")


def outputs(path, driven=None):
    """Real outputs (without those that depend directly on the driven input: read after a Jacobi engine's
    step they still see the old input, where our master logs them with the new one)."""
    from fmpy import read_model_description
    md = read_model_description(str(path))
    direct = {u.variable.name for u in md.outputs if any(d.name == driven for d in (u.dependencies or []))}
    return [v for v in md.modelVariables if v.causality == "output" and v.type == "Real" and v.name not in direct], md


def parameters_of(name):
    own, _ = CASES[name]
    return {"hMax": H, **own}


def ours(built, name):
    own, target = CASES[name]
    fmus = {"dut": (built[name], parameters_of(name))}
    connections = []
    if target:
        fmus["driver"] = (built[DRIVER["model"]], DRIVER["parameters"])
        connections = [Connection(f"driver.{DRIVER['output']}", f"dut.{target}", "hold")]
    outs, _ = outputs(built[name], target)
    result = run(System(fmus, {}, connections, [f"dut.{v.name}" for v in outs], H, STEPS + 1), driver="python")
    assert result.status == "complete", result.reason
    return np.stack([result.signals[f"dut.{v.name}"] for v in outs], axis=1)[1:]


def values_for(md, params):
    by_name = {v.name: v for v in md.modelVariables}
    return [(by_name[k], v) for k, v in params.items()]


def run_libcosim(built, name):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    ex = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    dut = ex.add_local_slave(CosimLocalSlave(fmu_path=str(built[name]), instance_name="dut"))
    _, target = CASES[name]
    outs, md = outputs(built[name], target)
    for var, value in values_for(md, parameters_of(name)):
        set_initial(ex, dut, var, value)
    if target:
        driver = ex.add_local_slave(CosimLocalSlave(fmu_path=str(built[DRIVER["model"]]), instance_name="driver"))
        _, dmd = outputs(built[DRIVER["model"]])
        for var, value in values_for(dmd, DRIVER["parameters"]):
            set_initial(ex, driver, var, value)
        source = next(v for v in dmd.modelVariables if v.name == DRIVER["output"])
        sink = next(v for v in md.modelVariables if v.name == target)
        ex.connect_real_variables(driver, source.valueReference, dut, sink.valueReference)
    rows = []
    for _ in range(STEPS):
        assert ex.step(), f"libcosim failed to step {name}"
        rows.append(observer.last_real_values(dut, [v.valueReference for v in outs]))
    return np.array(rows)


def set_initial(ex, slave, var, value):
    if var.type == "Real":
        ex.real_initial_value(slave, var.valueReference, float(value))
    elif var.type == "Integer":
        ex.integer_initial_value(slave, var.valueReference, int(value))
    else:
        ex.boolean_initial_value(slave, var.valueReference, bool(value))


def run_ecos(built, name):
    from ecospy import EcosSimulation, EcosSimulationStructure
    ss = EcosSimulationStructure()
    ss.add_model("dut", str(built[name]))
    params = {f"dut::{k}": v for k, v in parameters_of(name).items()}
    _, target = CASES[name]
    if target:
        ss.add_model("driver", str(built[DRIVER["model"]]))
        ss.make_real_connection(f"driver::{DRIVER['output']}", f"dut::{target}")
        params.update({f"driver::{k}": v for k, v in DRIVER["parameters"].items()})
    assert ss.add_parameter_set("initial", params)
    sim = EcosSimulation(structure=ss, step_size=H)
    assert sim.init(parameter_set="initial")
    outs, _ = outputs(built[name], target)
    rows = []
    for _ in range(STEPS):
        sim.step()
        rows.append([sim.get_real(f"dut::{v.name}") for v in outs])
    sim.terminate()
    return np.array(rows)


@pytest.mark.parametrize("engine_name", ["libcosimpy", "ecospy"])
@pytest.mark.parametrize("name", list(CASES))
def test_fmu_steps_unchanged_in_an_independent_engine(built, engine_name, name):
    engine(engine_name)
    theirs = (run_libcosim if engine_name == "libcosimpy" else run_ecos)(built, name)
    mine = ours(built, name)
    assert theirs.shape == mine.shape
    assert np.any(mine != 0), "the experiment must exercise the FMU"
    # the same binaries and steps; libcosim's time in integer nanoseconds rounds t_k differently in the last bit
    scale = np.max(np.abs(mine), axis=0) + 1e-300
    assert np.max(np.abs(theirs - mine) / scale) < 1e-8
