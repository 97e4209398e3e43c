"""Values the plant and the reference structure share (damper, damage, specimen): one compact key changes
both, and a run whose plant and reference differ in one of them says so."""

import subprocess
import sys

import pytest

from conftest import REPO
from orchestrator.runner import load_scenario

DEFAULT = REPO / "scenarios" / "default.yaml"
SHORT = ["stop_time=0.5"]  # the criteria need more samples than their largest lag


def parameters(*sets):
    scenario = load_scenario(DEFAULT, SHORT + list(sets))
    return {name: p for name, (_, p) in scenario.system.fmus.items()}


def test_damper_voltage_sets_the_plant_and_the_reference_alike():
    assert parameters()["plant"]["voltage"] == parameters()["reference"]["voltage"] == 1.0
    changed = parameters("benchmark.damper_voltage=1.5")
    assert changed["plant"]["voltage"] == changed["reference"]["voltage"] == 1.5


@pytest.mark.parametrize("how", ["file", "--set"])
def test_a_value_written_in_a_group_beats_the_expansions_own_parameter(tmp_path, how):
    """pi_p: the plant alone takes command_filter, and the expansion gives the plant its own beta1 (the drawn
    plant): a beta1 the user writes in the group is the plant's. Written in fmus.plant.parameters too, the
    group's value would reach no FMU: refused."""
    scenario = tmp_path / "s.yaml"
    written = "values: {command_filter: {beta1: 0.5}}\n" if how == "file" else ""
    scenario.write_text(f"extends: {DEFAULT}\nbenchmark: {{controller: pi_p}}\n{written}")
    sets = SHORT + ([] if how == "file" else ["values.command_filter.beta1=0.5"])
    nominal = load_scenario(DEFAULT, SHORT + ["benchmark.controller=pi_p"]).system.fmus["plant"][1]["beta1"]
    assert nominal != 0.5
    assert load_scenario(scenario, sets).system.fmus["plant"][1]["beta1"] == 0.5
    from orchestrator.scenario import ScenarioError
    with pytest.raises(ScenarioError, match=r"values\.command_filter\.beta1: never used: every FMU that takes the "
                                            r"group sets beta1 itself \(fmus\.plant\.parameters\.beta1\)"):
        load_scenario(scenario, sets + ["fmus.plant.parameters.beta1=0.25"])


def test_a_negative_damper_voltage_is_refused():
    from orchestrator.scenario import ScenarioError
    with pytest.raises(ScenarioError, match=r"benchmark\.damper_voltage: expected a number of volts >= 0, got -1"):
        load_scenario(DEFAULT, SHORT + ["benchmark.damper_voltage=-1"])


def rths_run(tmp_path, *sets):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(DEFAULT), "--out", str(tmp_path),
                           "--quiet", "--no-plots", *[a for s in SHORT + list(sets) for a in ("--set", s)]],
                          capture_output=True, text=True, cwd=REPO)


@pytest.mark.parametrize("override, named, hint", [
    ("fmus.plant.parameters.voltage=1.5", "voltage (plant 1.5, reference 1.0)", "benchmark.damper_voltage sets both"),
    ("fmus.reference.parameters.t_damage=10", "t_damage (plant 14.0, reference 10)", "values.damage.t_damage sets both"),
])
def test_a_run_warns_when_the_plant_and_the_reference_differ(tmp_path, override, named, hint):
    out = rths_run(tmp_path / "one", override)
    assert out.returncode == 0, out.stderr
    warning = [line for line in out.stderr.splitlines() if line.startswith("rths: warning:")]
    assert len(warning) == 1 and named in warning[0] and hint in warning[0], out.stderr


@pytest.mark.parametrize("sets", [[], ["benchmark.damper_voltage=1.5"], ["values.damage.t_damage=10"]])
def test_no_warning_when_both_change_together(tmp_path, sets):
    out = rths_run(tmp_path, *sets)
    assert out.returncode == 0 and "warning" not in out.stderr, out.stderr
