"""rths identify against independent oracles: the analytic G_p(s) of the benchmark plant, the generic plant's
transfer function; benchmark.tune against the identification it reads; the bad-input lines."""

import json
import subprocess
import sys

import numpy as np
import pytest
import scipy.signal as sig

from conftest import REPO
from orchestrator import identify_fit
from orchestrator.sweep_folders import run_id
from test_models import plant_tf

DC_GAIN = 0.9818872074  # of the analytic G_p (the benchmark paper's plant model, checked in test_models)


def rths(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


@pytest.fixture(scope="module")
def benchmark_identification(tmp_path_factory):
    out = tmp_path_factory.mktemp("identify")
    done = rths("identify", REPO / "scenarios" / "default.yaml", "--out", out / "id",
                "--write-scenario", out / "tuned.yaml")
    assert done.returncode == 0, done.stderr
    return out, json.loads((out / "id" / "identification.json").read_text())


def test_identified_benchmark_plant_matches_the_analytic_gp(benchmark_identification):
    """Noise on, default settings: within 2 % / 2 degrees of G_p at 1, 5, 10, 20 Hz, DC gain within 0.5 %."""
    _, record = benchmark_identification
    values = {k: p["value"] for k, p in record["parameters"].items()}
    f = np.array([1.0, 5.0, 10.0, 20.0])
    _, gp = sig.freqs(*plant_tf(), worN=2 * np.pi * f)
    fitted = identify_fit.reformed_plant(f, **values)
    magnitude, phase = np.abs(np.abs(fitted / gp) - 1), np.abs(np.degrees(np.angle(fitted / gp)))
    print("identified:", values, "|G/Gp| - 1:", magnitude, "phase (deg):", phase, "DC:", record["dc_gain"])
    assert magnitude.max() < 0.02 and phase.max() < 2.0
    assert record["dc_gain"] == pytest.approx(DC_GAIN, rel=0.005)
    seed = {"alpha1": 54290.0, "alpha2": 221.64, "d1": 53354.0, "d3": 2.1072e-2}  # the seed's reformed plant
    for name in ("alpha1", "alpha2", "d1", "d3"):
        lo, hi = record["parameters"][name]["ci95"]
        assert lo < values[name] < hi and hi / lo < 1.2, (name, lo, hi)
        assert lo < seed[name] < hi, (name, seed[name], lo, hi)  # docs/own-plant.md: inside every interval
    assert record["parameters"]["d2"]["identified"] is False
    assert record["noise"]["sigma_x_m"] == pytest.approx(1.6e-5, rel=0.1)  # the benchmark's LVDT noise


def test_written_scenario_runs_the_controller_tuned_from_the_identification(benchmark_identification):
    from orchestrator.runner import load_scenario
    out, record = benchmark_identification
    scenario = load_scenario(out / "tuned.yaml")
    controller = scenario.system.fmus["controller"][1]
    p = {k: v["value"] for k, v in record["parameters"].items()}
    assert [controller["alpha_hat0[1]"], controller["alpha_hat0[2]"]] == [p["alpha1"], p["alpha2"]]
    assert [controller["alpha_bar[1]"], controller["alpha_bar[2]"]] == [p["alpha1"], p["alpha2"]]
    assert controller["R_k"] == pytest.approx(record["noise"]["sigma_x_m"] ** 2)
    assert [controller[k] for k in ("d1", "d2", "d3")] == [p[k] for k in ("d1", "d2", "d3")]
    plant = scenario.system.fmus["plant"][1]  # the built-in plant applies the same command filter to u
    assert [plant[k] for k in ("d1", "d2", "d3")] == [p[k] for k in ("d1", "d2", "d3")]
    assert scenario.data["provenance"]["benchmark"]["structure"] == "damaged_with_damper"  # the scenario's own


def generic_scenario(tmp_path, frequency, damping, delay=0.0):
    path = tmp_path / f"generic_{frequency}.yaml"
    path.write_text("benchmark: {structure: intact_without_damper, controller: adaptive_smc, "
                    "command_coupling: y_gc_held}\n"
                    f"fmus: {{plant: {{model: generic_plant, parameters: {{frequency: {frequency}, damping: {damping}, "
                    f"delay: {delay}}}}}}}\n")
    return path


@pytest.mark.parametrize("frequency, damping, delay", [(40.0, 0.7, 0.0), (15.0, 0.4, 3e-3)])
def test_generic_plant_is_identified_as_its_transfer_function(tmp_path, frequency, damping, delay):
    """The identified model against w^2 e^(-sT) / (s^2 + 2 zeta w s + w^2) over the band."""
    done = rths("identify", generic_scenario(tmp_path, frequency, damping, delay), "--out", tmp_path / "id",
                "--duration", 30, *(["--fit-delay"] if delay else []))
    assert done.returncode == 0, done.stderr
    values = {k: p["value"] for k, p in json.loads((tmp_path / "id" / "identification.json").read_text())
              ["parameters"].items()}
    f = np.linspace(0.5, 20.0, 40)
    w = 2 * np.pi * frequency
    _, g = sig.freqs([w * w], [1, 2 * damping * w, w * w], worN=2 * np.pi * f)
    g = g * np.exp(-2j * np.pi * f * delay)
    fitted = identify_fit.reformed_plant(f, **values)
    assert np.max(np.abs(fitted / g - 1)) < 0.02
    if delay:
        assert values["delay"] == pytest.approx(delay, abs=5e-4)


@pytest.mark.parametrize("args, message", [
    (["--amplitude", "-1"], "--amplitude: expected a positive RMS command in m"),
    (["--band", "30", "10"], "--band: expected 0.5 <= F1 < F2 < 2048 Hz"),
    (["--duration", "3"], "--duration: expected at least 9 s"),
])
def test_bad_identification_settings_give_one_line(tmp_path, args, message):
    done = rths("identify", REPO / "scenarios" / "default.yaml", "--out", tmp_path / "id", *args)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"rths: {message}"), done.stderr
    assert not (tmp_path / "id").exists()


@pytest.mark.parametrize("tune, content, message", [
    ("missing.json", None, "identification file not found"),
    ("bad.json", "{not json", "is not JSON"),
    ("other.json", '{"parameters": {}}', "is not an identification.json of rths identify"),
])
def test_bad_tune_file_gives_one_line(tmp_path, tune, content, message):
    if content is not None:
        (tmp_path / tune).write_text(content)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"benchmark: {{controller: adaptive_smc, tune: {tune}}}\n")
    done = rths("run", scenario, "--out", tmp_path / "run")
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and message in lines[0] and "benchmark.tune" in lines[0], done.stderr
    assert not (tmp_path / "run").exists()


def test_tune_refuses_the_pi_controller(tmp_path, benchmark_identification):
    out, _ = benchmark_identification
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"benchmark: {{controller: pi_p, tune: {out / 'id' / 'identification.json'}}}\n")
    done = rths("run", scenario, "--out", tmp_path / "run")
    assert done.returncode == 2 and "tunes adaptive_smc and smc" in done.stderr, done.stderr


def test_a_drop_in_plant_run_says_which_reference_j4_j9_use(tmp_path):
    from orchestrator.runner import load_scenario
    assert "mismatch" not in load_scenario(REPO / "scenarios" / "default.yaml").data["provenance"]["reference"]
    scenario = generic_scenario(tmp_path, 20.0, 0.7)
    done = rths("run", scenario, "--set", "stop_time=0.0625", "--out", tmp_path / "run", "--no-plots", "--quiet")
    assert done.returncode == 0, done.stderr
    assert "note: J4-J9 compare against the benchmark's reference structure 'intact_without_damper' (without " \
           "the MR damper, intact)" in done.stdout and "this run's plant is generic_plant" in done.stdout
    reference = json.loads((tmp_path / "run" / "run.json").read_text())["scenario"]["provenance"]["reference"]
    assert reference["structure"] == "intact_without_damper" and "generic_plant" in reference["mismatch"]


def j2_measured(tmp_path, scenario, name):
    done = rths("run", scenario, "--out", tmp_path / name, "--no-plots", "--quiet")
    if done.returncode != 0:
        return None
    return json.loads((tmp_path / name / "criteria.json").read_text())["measured"]["J2"]


@pytest.mark.slow
def test_tuned_controller_tracks_the_generic_plant(tmp_path):
    """Default chirp, Intact w/o d, paper, zeta 0.7: tuned from rths identify, J2 on x_m within 2x that of the
    reference run (the built-in plant, paper_calibrated) at 10-40 Hz; untuned, the 30 Hz actuator diverges."""
    reference = tmp_path / "reference.yaml"
    reference.write_text("benchmark: {structure: intact_without_damper, controller: adaptive_smc, "
                         "configuration: paper_calibrated}\n")
    j2_reference = j2_measured(tmp_path, reference, "reference")
    assert j2_reference is not None
    assert j2_measured(tmp_path, generic_scenario(tmp_path, 30.0, 0.7), "untuned30") is None
    for frequency in (10.0, 20.0, 30.0, 40.0):
        scenario, tuned = generic_scenario(tmp_path, frequency, 0.7), tmp_path / f"tuned_{frequency}.yaml"
        done = rths("identify", scenario, "--out", tmp_path / f"id_{frequency}", "--write-scenario", tuned)
        assert done.returncode == 0, done.stderr
        j2 = j2_measured(tmp_path, tuned, f"tuned_{frequency}")
        print(f"{frequency} Hz: tuned J2 on x_m {j2} %, reference {j2_reference} %")
        assert j2 is not None and j2 < 2 * j2_reference


MAP = """scenario:
  stop_time: 2.5
  benchmark: {structure: intact_without_damper, controller: adaptive_smc, command_coupling: y_gc_held}
  fmus: {plant: {model: generic_plant}}
x: {key: fmus.plant.parameters.frequency, values: [10, 40]}
y: {key: fmus.plant.parameters.damping, values: [0.7]}
controllers:
  paper: {benchmark: {configuration: paper}}
  tuned: {benchmark: {configuration: paper}, identify: true}
"""


def test_robustness_map_marks_the_untuned_divergence_and_the_tuned_controller_runs(tmp_path):
    import csv
    (tmp_path / "map.yaml").write_text(MAP)
    done = rths("map", tmp_path / "map.yaml", "--out", tmp_path / "map", "--jobs", 1, "--quiet")
    assert done.returncode == 0, done.stderr
    rows = {(r["controller"], r["frequency"]): r for r in csv.DictReader(open(tmp_path / "map" / "criteria.csv"))}
    # a drop-in plant has abort interlocks by default (benchmark/safety.py): the divergence trips the command's
    assert rows["paper", "40"]["status"] == "incomplete" and "interlock tripped: |controller.y_gc|" in \
        rows["paper", "40"]["reason"]
    assert all(rows[c, f]["status"] == "complete" for c, f in [("paper", "10"), ("tuned", "10"), ("tuned", "40")])
    tuned = json.loads((tmp_path / "map" / "identify" / run_id({"frequency": 40, "damping": 0.7}) / "identification.json").read_text())
    assert tuned["parameters"]["alpha1"]["value"] == pytest.approx((2 * np.pi * 40) ** 2, rel=0.03)
    assert (tmp_path / "map" / "map_paper.png").stat().st_size > 0 and (tmp_path / "map" / "map_tuned.png").exists()


def test_bad_map_file_gives_one_line_per_problem(tmp_path):
    (tmp_path / "map.yaml").write_text("x: {key: a.b}\ny: {key: c.d, values: [1]}\ncontrollers: {}\nextra: 1\n")
    done = rths("map", tmp_path / "map.yaml", "--out", tmp_path / "map")
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 3, done.stderr
    assert "extra: unknown key" in lines[0] and "x: expected {key:" in lines[1] and "controllers: expected" in lines[2]
    assert not (tmp_path / "map").exists()


@pytest.mark.slow
def test_tuned_controller_never_diverges_on_the_generic_plant_map(tmp_path):
    """scenarios/maps/generic_plant.yaml: actuator 5-60 Hz x damping 0.3-1.0, default chirp; the tuned seed
    controller completes every cell with J2 on x_m below 2x the reference run's 3.15 % (docs/own-plant.md)."""
    import csv
    done = rths("map", REPO / "scenarios" / "maps" / "generic_plant.yaml", "--out", tmp_path / "map", "--quiet")
    assert done.returncode == 0, done.stderr
    tuned = [r for r in csv.DictReader(open(tmp_path / "map" / "criteria.csv")) if r["controller"] == "tuned"]
    assert len(tuned) == 12 and all(r["status"] == "complete" and float(r["J2_measured"]) < 6.3 for r in tuned), tuned


def driven(fmu, model, var):
    return (f"fmus: {{{fmu}: {{model: {model}}}}}\nexcitations: {{e: {{type: chirp, f1: 1, f2: 2, T: 1}}}}\n"
            f"connections: [{{from: e, to: {fmu}.{var}}}]\n")


@pytest.mark.parametrize("scenario, args, message", [
    (driven("osc", "van_der_pol_plant", "u"), [], "the scenario has no FMU named 'plant'"),
    (driven("plant", "van_der_pol_plant", "u"), [], "the plant has no 'y_gc'"),
    (driven("plant", "generic_plant", "y_gc"), ["--write-scenario", "t.yaml"], "is not a benchmark scenario"),
])
def test_identify_refuses_a_scenario_it_cannot_identify_in_one_line(tmp_path, scenario, args, message):
    (tmp_path / "s.yaml").write_text(scenario)
    done = rths("identify", tmp_path / "s.yaml", "--out", tmp_path / "id", *args, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and message in lines[0], done.stderr
    assert not (tmp_path / "id").exists() and not (tmp_path / "t.yaml").exists()


@pytest.mark.slow
def test_tuned_controller_on_the_delay_and_stiffness_map(tmp_path):
    """scenarios/maps/generic_delay_stiffness.yaml (docs/own-plant.md): tuned, every cell with a delay up to 2 ms
    tracks with J2 on x_m below 2x the reference run's 3.15 %; 5 ms with the x4 specimen grows until the default
    command interlock of a drop-in plant stops it."""
    import csv
    done = rths("map", REPO / "scenarios" / "maps" / "generic_delay_stiffness.yaml", "--out", tmp_path / "map",
                "--quiet")
    assert done.returncode == 0, done.stderr
    tuned = {(float(r["delay"]), float(r["k_e"])): r for r in csv.DictReader(open(tmp_path / "map" / "criteria.csv"))
             if r["controller"] == "tuned"}
    assert all(r["status"] == "complete" and float(r["J2_measured"]) < 6.3 for (delay, _), r in tuned.items()
               if delay <= 2e-3), tuned
    assert tuned[5e-3, 4.76e6]["reason"].startswith("interlock tripped: |controller.y_gc|"), tuned[5e-3, 4.76e6]
    assert "at t = 7.46" in tuned[5e-3, 4.76e6]["reason"] or "at t = 7.47" in tuned[5e-3, 4.76e6]["reason"]
    calibrated = {(float(r["delay"]), float(r["k_e"])): r for r in csv.DictReader(open(tmp_path / "map" / "criteria.csv"))
                  if r["controller"] == "paper_calibrated"}
    tracked = {cell: float(r["J2_measured"]) for cell, r in calibrated.items() if r["status"] == "complete"}
    assert set(tracked) == {(d, 4.76e6) for d in (0.0, 1e-3, 2e-3)} and 3.26 < min(tracked.values()) < max(tracked.values()) < 3.35
    stopped = [float(r["reason"].split("at t = ")[1].split(" ")[0]) for r in calibrated.values() if r["status"] != "complete"]
    assert all(r["reason"].startswith("interlock tripped: |controller.y_gc|") for r in calibrated.values()
               if r["status"] != "complete") and 0.2 < min(stopped) and max(stopped) < 2.63
