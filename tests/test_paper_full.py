"""The README's full-matrix claims, on demand (`pytest -m slow`, minutes): the 288 runs of
scenarios/sweeps/paper.yaml against the stored project results, the monolithic reference and the published
tables; and the memory of a 10-minute run.

Set RTHS_PAPER_SWEEP=DIR to run the sweep into DIR and keep it (a rerun skips finished runs); by default it
runs into a temporary folder.
"""

import importlib.util
import os
from pathlib import Path

import pytest

from conftest import DATA, REPO
from orchestrator.benchmark.criteria import NAMES
from orchestrator.compare import compare, read_table

BASELINES = REPO / "scenarios" / "baselines"
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not (DATA / "ground_motions" / "elcentro.csv").exists(),
                                 reason="benchmark data not beside the repository")]
ON_TRACK = NAMES[3:]  # J4-J9: the tracking of the whole structure


@pytest.fixture(scope="module")
def paper_sweep(tmp_path_factory):
    from orchestrator.sweep import run_sweep
    out = Path(os.environ["RTHS_PAPER_SWEEP"]) if os.environ.get("RTHS_PAPER_SWEEP") else \
        tmp_path_factory.mktemp("paper_sweep")
    rows, failed = run_sweep(REPO / "scenarios" / "sweeps" / "paper.yaml", out, jobs=os.cpu_count())
    assert failed == 0 and len(rows) == 288
    return out


def checks_against(results, baseline, tol, on="estimated", **select):
    checks, problems = compare(read_table(results), read_table(BASELINES / baseline), {"all": tol}, on,
                               {k: str(v) for k, v in select.items()})
    assert not problems, problems
    return checks


def outside(checks):
    return [(c.coords, c.criterion, c.value, c.baseline) for c in checks if not c.ok]


@pytest.mark.parametrize("on", ["estimated", "measured", "true"])
def test_full_matrix_reproduces_the_stored_project_results(paper_sweep, on):
    """scenarios/baselines/project_full.csv: all 288 runs, every criterion on x_hat, x_m and the true x."""
    checks = checks_against(paper_sweep, "project_full.csv", 0.01, on)  # 0.01: another compiler's last digit
    assert len(checks) == 288 * len(NAMES) and not outside(checks)


def test_paper_configuration_within_0_04_pp_of_the_monolithic_reference(paper_sweep):
    """README: 'ours lie within 0.04 pp of it' (54 of 54 values)."""
    checks = checks_against(paper_sweep, "monolithic_paper.csv", 0.04, configuration="paper")
    assert len(checks) == 54 and not outside(checks)


def test_calibration_check_paper_calibrated_within_0_5_pp_of_the_published_tables(paper_sweep):
    """A calibration check, not a reproduction: `paper_calibrated` was tuned to the published tables, so this
    shows the calibration still holds (72 of 72 values within 0.5 pp: nominal rows one by one, the perturbed
    groups as ranges widened by 0.5 pp)."""
    checks = checks_against(paper_sweep, "published_elcentro.csv", 0.5, configuration="paper_calibrated")
    assert len(checks) == 72 and not outside(checks)


def test_calibration_check_nominal_rows_within_0_14_pp_of_the_published_tables(paper_sweep):
    """A calibration check: 'the calibrated configuration matches every published nominal value within 0.14 pp'."""
    checks = checks_against(paper_sweep, "published_elcentro.csv", 0.14, configuration="paper_calibrated",
                            plant="nominal")
    assert len(checks) == 36 and not outside(checks)


@pytest.mark.parametrize("configuration", ["paper", "paper_calibrated"])
def test_j1_to_j3_match_the_published_tables_within_0_02_pp(paper_sweep, configuration):
    """'J1-J3 match the published tables in both configurations (+-0.02 pp)': nominal rows and perturbed ranges."""
    checks = [c for c in checks_against(paper_sweep, "published_elcentro.csv", 0.02, configuration=configuration)
              if c.criterion in NAMES[:3]]
    assert len(checks) == 24 and not outside(checks)


def test_calibration_check_perturbed_ranges_overlap_the_published_ones(paper_sweep):
    """A calibration check: 'the calibrated ranges overlap the published ones for every criterion' (J4-J9)."""
    checks = [c for c in checks_against(paper_sweep, "published_elcentro.csv", 0.0, configuration="paper_calibrated")
              if c.coords["plant"] == "perturbed" and c.criterion in ON_TRACK]
    assert len(checks) == 24 and not outside(checks)


def test_stated_parameters_give_a_fraction_of_the_published_j4_to_j9(paper_sweep):
    """With the `paper` configuration the nominal J4-J9 come out at 0.31-0.83 of the published values (J4, J6,
    J7: 0.31-0.50; J5, J8, J9: 0.47-0.83), as the monolithic reference found: to the two decimals stated."""
    published = {(r["case"], n): float(r[n]) for r in read_table(BASELINES / "published_elcentro.csv")
                 if r["plant"] == "nominal" for n in ON_TRACK}
    ratios = {(r["case"], n): float(r[n]) / published[r["case"], n] for r in read_table(paper_sweep)
              if r["structure"] == "damaged_with_damper" and r["excitation"] == "elcentro" and r["plant"] == "nominal"
              and r["configuration"] == "paper" for n in ON_TRACK}
    assert len(ratios) == 24
    first = [v for (_, n), v in ratios.items() if n in ("J4", "J6", "J7")]
    second = [v for (_, n), v in ratios.items() if n in ("J5", "J8", "J9")]
    assert (round(min(first), 2), round(max(first), 2)) == (0.31, 0.50), sorted(first)
    assert (round(min(second), 2), round(max(second), 2)) == (0.47, 0.83), sorted(second)


def test_every_run_stays_below_five_percent_except_one_at_the_limit(paper_sweep):
    """'Every one of the 288 runs stays below 5 % on every criterion except one at the limit: Intact w/ d,
    chirp 0.1-40 Hz, perturbed plant 2, paper_calibrated, J4 = 5.00 %'."""
    rows = read_table(paper_sweep)
    assert len(rows) == 288
    at_or_over = [(r["structure"], r["excitation"], r["plant"], r["configuration"], n, float(r[n]))
                  for r in rows for n in NAMES[1:] if float(r[n]) >= 5.0]
    assert at_or_over == [("intact_with_damper", "chirp_0.1_40", "2", "paper_calibrated", "J4", 5.0)], at_or_over


def long_run_benchmark():
    spec = importlib.util.spec_from_file_location("long_run", REPO / "benchmarks" / "long_run.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_ten_minute_run_keeps_its_full_rate_log_off_the_heap(tmp_path):
    """'A full-rate log above 64 MB goes to a memory-mapped file': measured in the forked child that holds it
    (and in the `rths run` process above it), a 10-minute record's peak heap stays below the size of its
    full-rate log (measured: 224 and 277 MB against 412 MB), and from 1 to 10 minutes the child's heap
    grows by less than half of what the log grows by (the rest of the growth is the excitation's samples)."""
    long_run = long_run_benchmark()
    (tmp_path / "1").mkdir(), (tmp_path / "10").mkdir()
    short, long = long_run.run(1, tmp_path / "1"), long_run.run(10, tmp_path / "10")
    assert short["status"] == long["status"] == "complete"
    assert long["full_rate_log_MB"] > 64
    assert long["child_peak_anon_MB"] < long["full_rate_log_MB"], long
    assert long["parent_peak_anon_MB"] < long["full_rate_log_MB"], long
    growth = long["child_peak_anon_MB"] - short["child_peak_anon_MB"]
    assert growth < 0.5 * (long["full_rate_log_MB"] - short["full_rate_log_MB"]), (short, long)
    assert long["results_on_disk_MB"] < 0.05 * long["full_rate_log_MB"]  # histories every 64th point


# README, "The command coupling, a D/A converter, and multi-rate stepping": El Centro, case 4, Damaged w/ d,
# nominal, `paper`, the whole record; x_hat J4, J6, J9 and true-x J2, J3, J4, to the two decimals stated
COMMAND_PATH_TABLE = {
    ("u", 1): (1.25, 1.18, 1.94, 2.89, 18.93, 2.96),
    ("y_gc_held", 1): (1.48, 1.47, 2.04, 3.92, 20.32, 4.03),
    ("y_gc_held", 2): (1.28, 1.22, 1.96, 2.95, 19.13, 3.04),
    ("y_gc_held", 4): (1.26, 1.19, 1.95, 2.88, 18.99, 2.97),
    ("y_gc_held", 8): (1.25, 1.18, 1.94, 2.88, 18.94, 2.96),
}


@pytest.mark.parametrize("coupling, rate", list(COMMAND_PATH_TABLE))
def test_command_path_and_inner_rate_table(tmp_path, coupling, rate):
    from orchestrator.runner import load_scenario, run_scenario
    scenario = load_scenario(REPO / "scenarios" / "elcentro_case4_damaged.yaml",
                             [f"benchmark.command_coupling={coupling}", f"benchmark.inner_rate={rate}"])
    scenario.output["plots"] = False
    record, criteria = run_scenario(scenario, tmp_path / "run")
    assert record["status"] == "complete"
    got = tuple(criteria["estimated"][n] for n in ("J4", "J6", "J9")) + tuple(
        criteria["true"][n] for n in ("J2", "J3", "J4"))
    assert got == pytest.approx(COMMAND_PATH_TABLE[coupling, rate], abs=0.005 + 1e-9), got


@pytest.fixture(scope="module")
def baseline_controllers_sweep(tmp_path_factory):
    from orchestrator.sweep import run_sweep
    out = tmp_path_factory.mktemp("baseline_controllers")
    rows, failed = run_sweep(REPO / "scenarios" / "sweeps" / "baseline_controllers.yaml", out, jobs=os.cpu_count())
    assert failed == 0 and len(rows) == 48
    return read_table(out)


def test_v_smc_tracks_case_4_el_centro_with_j2_from_2_0_to_9_1_percent(baseline_controllers_sweep):
    """README: 'V-SMC tracks with J2 2.0 % (Intact w/o d) to 9.1 % (Damaged w/ d) at case 4, El Centro' (x_m)."""
    j2 = {r["structure"]: float(r["J2_measured"]) for r in baseline_controllers_sweep
          if r["controller"] == "smc" and r["case"] == "4" and r["excitation"] == "elcentro"}
    assert j2["intact_without_damper"] == pytest.approx(2.0, abs=0.05 + 1e-9), j2
    assert j2["damaged_with_damper"] == pytest.approx(9.1, abs=0.05 + 1e-9), j2
    assert min(j2.values()) == j2["intact_without_damper"] and max(j2.values()) == j2["damaged_with_damper"], j2


def test_pi_p_tracks_the_intact_structures_and_goes_unstable_after_the_damage(baseline_controllers_sweep):
    """pi_p at case 4, El Centro, on the intact structures: J1 4.6-6.1 ms and J2 10-23 % (x_m). After the
    damage it goes unstable (the specimen runs away, J2 in the thousands of percent) in 6 of the 8 damaged runs:
    El Centro cases 1 and 4 and every other excitation; El Centro cases 2 and 3 stay bounded (measured)."""
    pi_p = [r for r in baseline_controllers_sweep if r["controller"] == "pi_p"]
    intact = [r for r in pi_p if r["structure"] != "damaged_with_damper" and r["case"] == "4"
              and r["excitation"] == "elcentro"]
    assert len(intact) == 2
    j1, j2 = [float(r["J1_measured"]) for r in intact], [float(r["J2_measured"]) for r in intact]
    assert (round(min(j1), 1), round(max(j1), 1)) == (4.6, 6.1), sorted(j1)
    assert (round(min(j2)), round(max(j2))) == (10, 23), sorted(j2)
    damaged = {(r["case"], r["excitation"]): float(r["J2_measured"]) for r in pi_p
               if r["structure"] == "damaged_with_damper"}
    unstable = {key for key, j2 in damaged.items() if j2 > 1000}
    assert len(damaged) == 8 and unstable == set(damaged) - {("2", "elcentro"), ("3", "elcentro")}, damaged
