"""The shared FMI runtime and the build tool: validation, warnings, state, instances, clear errors."""

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from conftest import TAU, Stepper
from fmus.build import build_all, builtin_names


def test_every_fmu_builds_without_warnings_and_validates(tmp_path):
    built = list(build_all(tmp_path, force=True))
    assert {m.name for m, *_ in built} == set(builtin_names())
    for model, path, rebuilt, warnings in built:
        assert rebuilt and warnings == "", f"{model.name}: {warnings}"
        assert validate_fmu(str(path)) == [], model.name
    # nothing changed: nothing is rebuilt
    assert not any(rebuilt for _, _, rebuilt, _ in build_all(tmp_path))


def test_fmu_carries_its_sources(built):
    import zipfile
    names = zipfile.ZipFile(built["plant"]).namelist()
    for f in ("sources/runtime.c", "sources/model.c", "sources/model_vars.h", "sources/fmi2Functions.h",
              "modelDescription.xml", "binaries/linux64/plant.so"):
        assert f in names


def test_state_save_and_restore_reproduces_a_trajectory_bit_for_bit(built):
    s = Stepper(built["plant"], {"noise_seed_x": 5})
    for _ in range(100):
        s.set("y_gc", 1e-3)
        s.step()
    state = s.slave.getFMUstate()
    blob = s.slave.serializeFMUstate(state)
    t_saved = s.t
    first = [(s.set("y_gc", 2e-3), s.step(), s.get("x_m", "F_m"))[2] for _ in range(200)]
    s.slave.setFMUstate(s.slave.deSerializeFMUstate(blob))
    s.t = t_saved
    second = [(s.set("y_gc", 2e-3), s.step(), s.get("x_m", "F_m"))[2] for _ in range(200)]
    assert np.array_equal(first, second)
    s.close()


def test_two_instances_in_one_process_are_independent(built):
    a, b = Stepper(built["plant"], name="a"), Stepper(built["plant"], name="b")
    lone = Stepper(built["plant"], name="lone")
    for _ in range(300):
        a.set("y_gc", 1e-3), b.set("y_gc", -5e-3), lone.set("y_gc", 1e-3)
        a.step(), b.step(), lone.step()
    assert a.get("x_m") == lone.get("x_m") != b.get("x_m")
    for s in (a, b, lone):
        s.close()


def test_substeps_to_hmax(built):
    """A step of 8 tau with hMax = tau equals eight steps of tau (inputs held)."""
    one = Stepper(built["plant"], {"noise_power_x": 0.0, "noise_power_F": 0.0}, "one")
    eight = Stepper(built["plant"], {"noise_power_x": 0.0, "noise_power_F": 0.0}, "eight")
    one.set("y_gc", 1e-3), eight.set("y_gc", 1e-3)
    one.step(8 * TAU)
    for _ in range(8):
        eight.step()
    assert one.get("x") == pytest.approx(eight.get("x"), rel=1e-12)
    one.close(), eight.close()


@pytest.mark.parametrize("call, message", [
    (lambda s: s.slave.setReal([100000], [1.0]), "unknown Real value reference 100000"),
    (lambda s: s.set("a_g", float("nan")), "a_g set to nan at t = 0 s"),
    (lambda s: s.set("x_d", 1.0), "x_d is a output and cannot be set"),
    (lambda s: s.set("m_e", 1.0), "m_e (parameter) cannot be set in mode 'step'"),
    (lambda s: s.slave.doStep(1.0, TAU), "fmi2DoStep at t = 1 s, but the FMU is at t = 0 s"),
], ids=["unknown reference", "non-finite input", "output set", "parameter after init", "wrong time"])
def test_clear_errors(built, capfd, call, message):
    """Each refused call returns fmi2Error and logs one message naming the problem (fmpy prints the log)."""
    from fmpy.fmi1 import FMICallException
    s = Stepper(built["numerical_substructure"])
    capfd.readouterr()
    with pytest.raises(FMICallException, match=r"failed with status 3 \(error\)"):
        call(s)
    # fmpy tags it [ERROR]; once orchestrator.fmu has set the process-wide logger, [Error]
    level, _, text = capfd.readouterr().out.strip().partition("] ")
    assert level.lower() == "[error" and text == message, (level, text)
    s.close()


def test_error_messages_name_the_problem(built):
    from orchestrator.fmu import FMUError, instantiate, read_fmu
    fmu = read_fmu("ns", built["numerical_substructure"])
    with pytest.raises(FMUError, match="m_e = -1 is outside"):
        instantiate(fmu, {"m_e": -1.0}, 0.0, 1.0)


def test_guid_mismatch_is_refused(built, capfd):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(str(built["plant"]))
    slave = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=extract(str(built["plant"])),
                      modelIdentifier="plant", instanceName="x")
    with pytest.raises(Exception, match="Failed to instantiate model"):  # fmpy raises a bare Exception here
        slave.instantiate()
    assert f"GUID mismatch: expected {md.guid}" in capfd.readouterr().out
    assert md.guid != "{00000000-0000-0000-0000-000000000000}"


@pytest.mark.parametrize("name", builtin_names())
def test_every_model_readme_states_equations_and_current_variables(name):
    from fmus.model import find_model, variable_table
    model = find_model(name)
    text = (model.folder / "readme.md").read_text()
    assert "## Equations" in text
    assert text.endswith(variable_table(model)), f"{name}: run `rths fmus readme` to refresh the variable table"
