"""The master, the scenario loader and the CLI, end to end."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import REPO
from orchestrator.master import Connection, System, WiringError, run
from orchestrator.runner import load_scenario, run_scenario
from orchestrator.scenario import ScenarioError

SHORT = ["stop_time=3.0"]


def test_drivers_agree_bit_for_bit_and_a_rerun_is_identical(tmp_path):
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", SHORT)
    a = run(scenario.system, "numba")
    b = run(scenario.system, "python")
    c = run(scenario.system, "numba")
    assert a.status == b.status == "complete"
    for key in a.signals:
        assert np.array_equal(a.signals[key], b.signals[key]), key
        assert np.array_equal(a.signals[key], c.signals[key]), key


def test_stored_run_reproduces_bit_for_bit(tmp_path):
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", SHORT)
    record, _ = run_scenario(scenario, tmp_path / "first")
    stored = json.loads((tmp_path / "first" / "run.json").read_text())["scenario"]
    again, _ = run_scenario(load_scenario(stored), tmp_path / "second")
    first = pd.read_parquet(tmp_path / "first" / "timeseries.parquet")
    second = pd.read_parquet(tmp_path / "second" / "timeseries.parquet")
    assert first.equals(second)
    assert record["status"] == again["status"] == "complete"


def test_feedthrough_order_and_algebraic_loop(built):
    fmus = {"a": (built["adaptive_smc"], {}), "b": (built["adaptive_smc"], {})}
    loop = [Connection("a.u", "b.x_d"), Connection("b.u", "a.x_d")]
    with pytest.raises(WiringError, match="algebraic loop"):
        run(System(fmus, {}, loop, [], 1 / 4096, 10))
    twice = [Connection("a.u", "b.x_m"), Connection("a.y_gc", "b.x_m")]
    with pytest.raises(WiringError, match="driven twice"):
        run(System(fmus, {}, twice, [], 1 / 4096, 10))
    wrong = [Connection("a.x_d", "b.x_m")]
    with pytest.raises(WiringError, match="input, a connection needs an output"):
        run(System(fmus, {}, wrong, [], 1 / 4096, 10))


def test_a_failing_fmu_stops_the_run_cleanly_and_keeps_the_results(tmp_path):
    # a plant without mass diverges: the FMU reports a non-finite state and the run stops there
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", SHORT + ["fmus.plant.parameters.m_e=1e-9"])
    record, criteria = run_scenario(scenario, tmp_path)
    assert record["status"] == "incomplete" and "failed in fmi2DoStep" in record["reason"]
    assert "became inf" in record["reason"] and "t = " in record["reason"]  # names the state and the time
    assert criteria is None
    saved = pd.read_parquet(tmp_path / "timeseries.parquet")
    assert 0 < len(saved) == record["completed_points"] < record["points"]
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "incomplete"


def test_bad_scenarios_give_one_line_per_problem(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("tau: -1\nfmuss: {}\nbenchmark: {case: 9}\n")
    with pytest.raises(ScenarioError, match=r"benchmark.case: expected 1 or 2 or 3 or 4, got 9"):
        load_scenario(bad)
    bad.write_text("tau: -1\nfmus: {x: {model: plnat}}\nfmuss: 1\n")
    with pytest.raises(ScenarioError, match="did you mean 'fmus'") as e:
        load_scenario(bad)
    text = "\n".join(e.value.problems)
    assert "did you mean 'fmus'" in text and "did you mean 'plant'" in text and "tau" in text
    assert all(line.startswith(str(bad)) for line in e.value.problems)


def test_many_problems_print_the_first_ones_and_how_many_more(tmp_path):
    """400 unused value groups are 400 problems: the first nine lines, then one that counts the rest."""
    from orchestrator.errors import MAX_PROBLEM_LINES
    bad = tmp_path / "many.yaml"
    groups = "".join(f"  g{i}: {{a: 1}}\n" for i in range(400))
    bad.write_text(f"extends: {REPO / 'scenarios' / 'default.yaml'}\nvalues:\n{groups}")
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(bad), "--out", str(tmp_path / "r")],
                         capture_output=True, text=True, cwd=REPO)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == MAX_PROBLEM_LINES == 10, out.stderr[:2000]
    assert all("never used" in line for line in lines[:-1])
    assert lines[-1] == f"rths: ... and {400 - MAX_PROBLEM_LINES + 1} more problems"


@pytest.mark.parametrize("fragment, where, says", [
    ("connections: [{from: e, to: p.u}]\nfmus: {p: {model: van_der_pol_plant, parameters: {u: 1.0}}}",
     "connections[0].to", "connected and also given under fmus.p.parameters"),
    ("connections: [{from: e, to: p.u}]\nfmus: {p: {model: van_der_pol_plant, rate: 4, step: 0.0009765625}}",
     "fmus.p.step", "given together with rate"),
])
def test_contradictory_keys_are_refused_not_one_of_them_ignored(tmp_path, fragment, where, says):
    """An input both connected and given a value, an FMU with both rate and step: which one would win is not
    the user's to guess (each was silently ignored)."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"stop_time: 0.0625\nexcitations: {{e: {{type: chirp, f1: 1, f2: 2, T: 1}}}}\n{fragment}\n")
    with pytest.raises(ScenarioError, match=says) as e:
        load_scenario(bad)
    assert len(e.value.problems) == 1 and e.value.problems[0].startswith(f"{bad}: {where}: ")


def rths(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], capture_output=True, text=True,
                          cwd=cwd or REPO)


def test_cli_bad_input_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("fmus: [\n")
    out = rths("run", str(bad))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().count("\n") == 0 and "malformed YAML" in out.stderr


def test_cli_fmus_list():
    out = rths("fmus", "list", "--brief")
    assert out.returncode == 0 and "adaptive_smc" in out.stdout and "plant" in out.stdout


def test_elcentro_case4_damaged_reproduces_the_monolithic_reference(tmp_path):
    """rths run prints J1-J9; x_hat criteria within 0.04 pp of the monolithic reference (case 4, Damaged w/ d)."""
    out = rths("run", str(REPO / "scenarios" / "elcentro_case4_damaged.yaml"), "--out", str(tmp_path), "--quiet")
    assert out.returncode == 0, out.stderr
    assert "estimated (x_hat)" in out.stdout
    got = json.loads((tmp_path / "criteria.json").read_text())["estimated"]
    for name, target in monolithic("damaged_with_damper").items():  # README: within 0.04 pp
        assert abs(got[name] - target) <= 0.04 + 1e-9, (name, got[name], target)
    assert abs(got["J2"] - 0.46) <= 0.02 + 1e-9 and abs(got["J3"] - 0.56) <= 0.02 + 1e-9  # published: +-0.02 pp
    for png in ("floors.png", "tracking.png", "adaptation.png"):
        assert (tmp_path / png).stat().st_size > 10_000


def test_case4_intact_reproduces_the_monolithic_reference():
    scenario = load_scenario(REPO / "scenarios" / "elcentro_case4_damaged.yaml",
                             ["benchmark.structure=intact_without_damper"])
    from orchestrator.benchmark.criteria import evaluate
    result = run(scenario.system)
    got = evaluate(result.signals, scenario.evaluation, scenario.system.tau)["estimated"]
    for name, target in monolithic("intact_without_damper").items():  # README: within 0.04 pp
        assert abs(got[name] - target) <= 0.04 + 1e-9, (name, got[name], target)


def monolithic(structure, case="4"):
    """J1-J9 of the independent monolithic implementation (scenarios/baselines/monolithic_paper.csv)."""
    import csv
    with open(REPO / "scenarios" / "baselines" / "monolithic_paper.csv") as f:
        row = next(r for r in csv.DictReader(f) if r["structure"] == structure and r["case"] == case)
    return {f"J{k}": float(row[f"J{k}"]) for k in range(1, 10)}


def test_excitation_kinds_are_validated_and_channels_named(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("""
fmus: {c: {model: bls_smc}}
excitations:
  quake: {type: kanai_tajimi, omega_g: 15.6, zeta_g: 0.6, duration: 20, seed: -1}
  motion: {type: trajectory, power: 4.0e-4, seed: 1, duration: 8, f_pas: 3}
  noise: {type: white_nois, power: 1}
connections:
  - {from: motion, to: c.x_d}
  - {from: motion.x_d, to: c.x_d}
""")
    with pytest.raises(ScenarioError, match="a kanai_tajimi needs peak") as e:
        load_scenario(bad)
    text = "\n".join(e.value.problems)
    assert "excitations.quake.peak: a kanai_tajimi needs peak" in text
    assert "excitations.quake.seed: expected a non-negative integer" in text
    assert "did you mean 'f_pass'" in text and "did you mean 'white_noise'" in text
    assert "connections[0].from: 'motion' is neither" in text and "did you mean 'motion.x_d'" in text
    assert "connections[1]" not in text


WHITE_NOISE = {"type": "white_noise", "power": 1e-3, "cutoff": 20.0, "seed": 3}


@pytest.mark.parametrize("how", ["extends", "--set, type first", "--set, type last"])
def test_an_override_that_changes_an_excitations_type_replaces_the_entry(tmp_path, how):
    """The benchmark's chirp has f1, f2, T and scale: none of them belongs to a white noise written over it."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(json.dumps({"extends": str(REPO / "scenarios" / "default.yaml"),
                                    **({"excitations": {"ground": WHITE_NOISE}} if how == "extends" else {})}))
    sets = [f"excitations.ground.{k}={v}" for k, v in WHITE_NOISE.items()] if how != "extends" else []
    loaded = load_scenario(scenario, SHORT + (sets[::-1] if how.endswith("last") else sets))
    assert loaded.data["excitations"]["ground"] == WHITE_NOISE


def test_an_override_that_names_another_fmu_file_replaces_the_entry(tmp_path):
    """fmus.controller: {fmu: ...} over {model: bls_smc, parameters: ...}: one entry of one kind, not both."""
    from fmus.build import fmu_path
    scenario = tmp_path / "s.yaml"
    own = {"fmu": str(fmu_path("bls_smc"))}
    scenario.write_text(json.dumps({"extends": str(REPO / "scenarios" / "van_der_pol.yaml"),
                                    "fmus": {"controller": own}}))
    assert load_scenario(scenario, ["stop_time=0.5"]).data["fmus"]["controller"] == own
    same_kind = load_scenario(REPO / "scenarios" / "van_der_pol.yaml", ["stop_time=0.5", "fmus.controller.model=bls_smc"])
    assert same_kind.data["fmus"]["controller"]["parameters"]["b_hat0"] == 1  # the same kind: merged
