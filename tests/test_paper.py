"""Reproducing the paper: the reduced comparison of the default test run (scenarios/sweeps/ci.yaml) against
the stored project results, the monolithic reference and the published tables; coupling and multi-rate."""

import json
import subprocess
import sys

import pytest

from conftest import REPO
from orchestrator.benchmark.criteria import NAMES
from orchestrator.compare import compare, read_table
from orchestrator.runner import load_scenario, run_scenario

BASELINES = REPO / "scenarios" / "baselines"


@pytest.fixture(scope="module")
def ci_sweep(tmp_path_factory):
    from orchestrator.sweep import run_sweep
    out = tmp_path_factory.mktemp("ci_sweep")
    rows, failed = run_sweep(REPO / "scenarios" / "sweeps" / "ci.yaml", out, jobs=2)
    assert failed == 0
    return out


def check(results, baseline, tol, on="estimated", **select):
    checks, problems = compare(read_table(results), read_table(baseline), {"all": tol} if tol else {}, on,
                               {k: str(v) for k, v in select.items()})
    assert checks and not problems, problems
    bad = [(c.coords, c.criterion, c.value, c.baseline) for c in checks if not c.ok]
    assert not bad, bad
    return checks


@pytest.mark.parametrize("on", ["estimated", "measured", "true"])
def test_ci_subset_reproduces_the_stored_project_results(ci_sweep, on):
    check(ci_sweep, BASELINES / "project_ci.csv", 0.01, on)  # 0.01: another compiler may round a last digit


def test_paper_configuration_within_0_04_pp_of_the_monolithic_reference(ci_sweep):
    check(ci_sweep, BASELINES / "monolithic_paper.csv", 0.04, configuration="paper", case=4)  # README: 0.04 pp


def test_paper_configuration_j1_to_j3_match_the_published_tables(ci_sweep):
    checks = compare(read_table(ci_sweep), read_table(BASELINES / "published_elcentro.csv"), {"all": 0.02},
                     select={"configuration": "paper", "case": "4"})[0]  # README: +-0.02 pp
    first_three = [c for c in checks if c.criterion in ("J1", "J2", "J3")]
    assert len(first_three) == 6 and all(c.ok for c in first_three), [(c.coords, c.criterion) for c in first_three]
    assert all(c.value in ("0", "[0, 0]") for c in first_three if c.criterion == "J1")


def test_calibration_check_paper_calibrated_within_0_5_pp_of_the_published_tables(ci_sweep):
    """A calibration check, not a reproduction: `paper_calibrated` was tuned to the published tables, so this
    shows the calibration still holds on case 4 (the nominal row one by one, the perturbed group as a range)."""
    checks = check(ci_sweep, BASELINES / "published_elcentro.csv", 0.5, configuration="paper_calibrated", case=4)
    assert {c.coords["plant"] for c in checks} == {"nominal", "perturbed"}
    check(ci_sweep, BASELINES / "published_elcentro.csv", 0.14, configuration="paper_calibrated", case=4,
          plant="nominal")  # README: every published nominal value within 0.14 pp


def test_every_run_stays_below_five_percent(ci_sweep):
    for row in read_table(ci_sweep):
        assert all(float(row[n]) < 5.0 for n in NAMES[1:]), row


def test_compare_cli_exit_codes(ci_sweep):
    def rths(*args):
        return subprocess.run([sys.executable, "-m", "orchestrator.cli", "compare", str(ci_sweep), *args],
                              capture_output=True, text=True, cwd=REPO)
    ok = rths(str(BASELINES / "monolithic_paper.csv"), "--select", "configuration=paper", "--select", "case=4",
              "--tol", "all=0.04", "--plot", str(ci_sweep / "compare.png"))
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert (ci_sweep / "compare.png").stat().st_size > 10_000
    outside = rths(str(BASELINES / "monolithic_paper.csv"), "--select", "configuration=paper", "--select", "case=4")
    assert outside.returncode == 3 and "**no**" in outside.stdout  # exact match demanded: some differ
    unmatched = rths(str(BASELINES / "monolithic_paper.csv"), "--select", "configuration=paper", "--tol", "all=0.15")
    assert unmatched.returncode == 3 and "no result for baseline row" in unmatched.stdout  # cases 1-3 not run
    bad = rths(str(BASELINES / "monolithic_paper.csv"), "--tol", "J10=1")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def criteria(tmp_path, name, *sets):
    scenario = load_scenario(REPO / "scenarios" / "elcentro_case4_damaged.yaml", ["stop_time=20", *sets])
    scenario.output["plots"] = False
    record, result = run_scenario(scenario, tmp_path / name)
    assert record["status"] == "complete"
    return result


def test_d_a_hold_error_shrinks_with_the_inner_rate(tmp_path):
    """y_gc held over each step (a D/A converter) against the continuous-time command path, and the same
    with controller and plant exchanging at tau/2 and tau/8 while the numerical substructure stays at tau."""
    reference = criteria(tmp_path, "u")
    again = criteria(tmp_path, "u1", "benchmark.inner_rate=1")
    assert again == reference  # inner_rate 1 is the single-rate loop
    errors = []
    for rate in (1, 2, 8):
        held = criteria(tmp_path, f"held{rate}", "benchmark.command_coupling=y_gc_held", f"benchmark.inner_rate={rate}")
        errors.append(max(abs(held[c][n] - reference[c][n]) for c in ("estimated", "true") for n in NAMES))
    assert errors[0] > 0.5  # the D/A hold at 4096 Hz moves the true-displacement criteria by more than 0.5 pp
    assert errors[0] > errors[1] > errors[2] and errors[2] <= 0.01 + 1e-9, errors  # README: tau/8 all but 0.01 pp
    (tmp_path / "errors.json").write_text(json.dumps(errors))


def test_a_rerun_of_a_sweep_skips_finished_runs(ci_sweep):
    from orchestrator.sweep import run_sweep
    before = {p: p.stat().st_mtime_ns for p in ci_sweep.glob("*/run.json")}
    rows, failed = run_sweep(REPO / "scenarios" / "sweeps" / "ci.yaml", ci_sweep, jobs=1)
    assert failed == 0 and len(rows) == 8
    assert {p: p.stat().st_mtime_ns for p in ci_sweep.glob("*/run.json")} == before
    assert (ci_sweep / "criteria.md").read_text().count("| 4 | nominal |") == 6


@pytest.mark.parametrize("matrix, message", [
    ("matrix: []", "expected a mapping"),
    ("matrix: {case: []}", "non-empty list"),
    ("matrix: {cas: [4]}", "did you mean 'case'"),
    ("matrix: [{case: [4]}, {case: [4]}]", "appears twice"),
])
def test_bad_sweeps_are_refused(tmp_path, matrix, message):
    from orchestrator.scenario import ScenarioError
    from orchestrator.sweep import load_sweep
    f = tmp_path / "bad.yaml"
    f.write_text(matrix + "\n")
    with pytest.raises(ScenarioError, match=message):
        load_sweep(f)


def test_a_sweep_run_is_bit_identical_to_the_same_run_made_directly(ci_sweep, tmp_path):
    """Determinism across executors: a run in the sweep's process pool against the same scenario in-process."""
    import pandas as pd

    from orchestrator.sweep import load_sweep, run_id
    _, runs = load_sweep(REPO / "scenarios" / "sweeps" / "ci.yaml")
    first = runs[0]
    scenario = load_scenario(first["scenario"])
    scenario.output["plots"] = False
    _, criteria = run_scenario(scenario, tmp_path / "direct")
    pooled = ci_sweep / run_id(first["coords"])
    assert json.loads((pooled / "criteria.json").read_text()) == json.loads(json.dumps(criteria))
    assert pd.read_parquet(pooled / "timeseries.parquet").equals(pd.read_parquet(tmp_path / "direct" / "timeseries.parquet"))
