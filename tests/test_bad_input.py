"""Bad input, systematically: every case gives one clear line naming the file and the problem, a non-zero exit
code, no traceback, and nothing written that looks complete. The base scenario is the embedded Van der Pol
example, so the suite needs nothing from outside the repository."""

import copy
import json
import subprocess
import sys

import pytest

from conftest import REPO
from orchestrator.scenario import read_yaml

BASE = read_yaml(REPO / "scenarios" / "van_der_pol.yaml")
CONNECTION = {c["to"]: k for k, c in enumerate(BASE["connections"])}


def edit(change):
    def make(tmp):
        data = copy.deepcopy(BASE)
        change(data, tmp)
        return json.dumps(data)
    return make


def set_key(path, value):
    def change(data, tmp):
        node = data
        *head, last = path.split(".")
        for key in head:
            node = node[int(key)] if isinstance(node, list) else node.setdefault(key, {})
        node[last] = value(tmp) if callable(value) else value
    return edit(change)


def record(tmp, name, text):
    path = tmp / name
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return str(path)


def with_record(name, text):
    return set_key("excitations.ground", lambda tmp: {"type": "record", "file": record(tmp, name, text)})


def connect(**changes):
    def change(data, tmp):
        for target, new in changes.items():
            if new is None:
                del data["connections"][CONNECTION[target]]
            else:
                data["connections"][CONNECTION[target]] = new
    return edit(change)


def at2(header):
    return "PEER\nX\nACCELERATION IN G\n" + header + "\n" + "0.1 0.2 0.3\n"


def mat_3xn():
    import io

    from scipy.io import savemat
    buffer = io.BytesIO()
    savemat(buffer, {"x": [[0, 1], [1, 2], [2, 3]]})
    return buffer.getvalue()


CASES = [  # id, scenario text builder, extra CLI arguments, the phrase the one line must hold
    ("malformed_yaml", lambda tmp: "fmus: [\n", [], "malformed YAML"),
    ("not_a_mapping", lambda tmp: "- 1\n- 2\n", [], "a scenario is a mapping"),
    ("duplicate_key", lambda tmp: "tau: 0.001\ntau: 0.002\n", [], "duplicate key 'tau'"),
    ("unknown_top_key", set_key("fmuss", {}), [], "did you mean 'fmus'"),
    ("unknown_fmu_key", set_key("fmus.plant.paramters", {}), [], "did you mean 'parameters'"),
    ("unknown_model", set_key("fmus.plant.model", "van_der_pol_plnt"), [], "did you mean 'van_der_pol_plant'"),
    ("model_and_fmu", set_key("fmus.plant.fmu", "x.fmu"), [], "give exactly one of 'model'"),
    ("fmu_not_found", set_key("fmus.plant", {"fmu": "missing.fmu"}), [], "file not found"),
    ("negative_tau", set_key("tau", -1e-3), [], "tau: expected a positive number"),
    ("zero_tau", set_key("tau", 0), [], "tau: expected a positive number"),
    ("tau_not_a_number", set_key("tau", "fast"), [], "tau: expected a positive number"),
    ("stop_below_one_step", set_key("stop_time", 1e-6), [], "stop_time: expected at least one step"),
    ("stop_negative", set_key("stop_time", -5), [], "stop_time: expected a positive number"),
    ("record_missing", set_key("excitations.ground", {"type": "record", "file": "nowhere.csv"}), [],
     "record file not found"),
    ("record_unreadable", with_record("binary.csv", b"\xff\xfe\x00\x01" * 50), [], "cannot read the record"),
    ("record_nan", with_record("nan.csv", "t,a\n0,0\n0.01,nan\n0.02,1\n"), [], "non-finite value in row 3"),
    ("record_not_increasing", with_record("back.csv", "t,a\n0,0\n0.02,1\n0.01,2\n"), [], "does not increase"),
    ("record_not_uniform", with_record("gaps.csv", "t,a\n0,0\n0.01,1\n0.03,2\n"), [], "not uniform"),
    ("peer_broken_header", with_record("r.AT2", at2("NPTS 3")), [], "NPTS and DT"),
    ("peer_count", with_record("r.AT2", at2("NPTS=  7, DT= .0050 SEC")), [], "NPTS=7"),
    ("mat_shape", with_record("r.mat", mat_3xn()), [], "2xN matrix"),
    ("excitation_type", set_key("excitations.trajectory.type", "trajectry"), [], "did you mean 'trajectory'"),
    ("chirp_without_T", set_key("excitations.ground", {"type": "chirp", "f1": 0.1, "f2": 40}), [],
     "a chirp needs T"),
    ("noise_power", set_key("excitations.ground", {"type": "white_noise", "power": -1, "seed": 1}), [],
     "power: expected a positive number"),
    ("seed_not_integer", set_key("excitations.trajectory.seed", 1.5), [], "expected a non-negative integer"),
    ("excitation_key", set_key("excitations.trajectory.durration", 8), [], "did you mean 'duration'"),
    ("connect_to_unknown_fmu", connect(**{"plant.u": {"from": "controller.u", "to": "plantt.u"}}), [],
     "'plantt.u' is not fmu.variable of a known FMU"),
    ("connect_from_unknown", connect(**{"plant.u": {"from": "controler.u", "to": "plant.u"}}), [],
     "is neither an excitation signal"),
    ("unknown_variable", connect(**{"plant.u": {"from": "controller.uu", "to": "plant.u"}}), [],
     "has no variable 'uu' (did you mean 'u'?)"),
    ("output_to_output", set_key("connections", BASE["connections"] + [{"from": "controller.u", "to": "plant.x"}]),
     [], "'x' is an output; the scenario uses it as an input"),
    ("input_as_source", connect(**{"controller.x": {"from": "controller.x_d", "to": "controller.x"}}), [],
     "'x_d' is an input; the scenario uses it as an output"),
    ("input_left_unconnected", connect(**{"plant.u": None}), [], "input 'u' is not connected"),
    ("two_sources", set_key("connections", BASE["connections"] + [{"from": "controller.k", "to": "plant.u"}]), [],
     "driven twice"),
    ("algebraic_loop", connect(**{"controller.a_d": {"from": "plant.a", "to": "controller.a_d"}}), [],
     "algebraic loop"),
    ("unit_mismatch", connect(**{"controller.v": {"from": "plant.x", "to": "controller.v"}}), [], "unit m into unit m/s"),
    ("coupling_unknown", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u", "coupling": "exactly"}}),
     [], "expected one of hold, extrapolate, exact, got 'exactly' (did you mean 'exact'?)"),
    ("coupling_exact_without_derivatives", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u",
                                                                  "coupling": "exact"}}), [],
     "provides no output derivatives"),
    ("name_twice", set_key("excitations.plant", {"type": "chirp", "f1": 1, "f2": 2, "T": 1}), [],
     "names must be unique"),
    ("boolean_parameter", set_key("fmus.controller.parameters.online_bounds", 3), [], "is Boolean; got 3"),
    ("unknown_parameter", set_key("fmus.controller.parameters.lamda", 100), [], "did you mean 'lambda'"),
    ("parameter_list_of_text", set_key("fmus.controller.parameters.alpha_hat0", ["a", "b"]), [],
     "expected a number, true or false, a text or a (nested) list of numbers"),
    ("log_unknown", set_key("log.signals", ["plant.xx"]), [], "has no variable 'xx'"),
    ("log_every", set_key("log.every", 0), [], "log.every: expected a positive integer"),
    ("rate", set_key("fmus.plant.rate", 1.5), [], "rate: expected a positive integer"),
    ("interlock_action", set_key("interlocks", [{"signal": "plant.x", "limit": 1, "action": "stop"}]), [],
     "expected abort or warn"),
    ("tracking", set_key("evaluation.tracking.displacement", ["plant.x"]), [], "evaluation.tracking"),
    ("output_format", set_key("output.format", "xlsx"), [], "expected one of parquet, csv, mat"),
    ("extends_missing", lambda tmp: "extends: nowhere.yaml\n", [], "extends: file not found"),
    ("benchmark_key", lambda tmp: "benchmark: {cas: 4}\n", [], "benchmark.cas: unknown key (did you mean 'case'?)"),
    ("benchmark_case", lambda tmp: "benchmark: {case: 9}\n", [], "expected one of 1, 2, 3, 4, got 9"),
    ("set_malformed", edit(lambda d, t: None), ["--set", "stop_time"], "expected dotted.path=value"),
    ("set_bad_index", edit(lambda d, t: None), ["--set", "connections.99.coupling=hold"], "is not an index"),
]


def rths(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("case, build, extra, phrase", CASES, ids=[c[0] for c in CASES])
def test_bad_scenario(tmp_path, case, build, extra, phrase):
    folder = tmp_path / "dir with spaces ü"  # paths with spaces and non-ASCII characters throughout
    folder.mkdir()
    scenario = folder / f"{case}.yaml"
    scenario.write_text(build(folder), encoding="utf-8")
    out = rths("run", str(scenario), "--out", str(folder / "results"), "--quiet", *extra)
    assert out.returncode == 2, (out.returncode, out.stdout, out.stderr)
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert phrase in lines[0], lines[0]
    assert str(scenario) in lines[0] or "--set" in lines[0], lines[0]  # names the file (or the option)
    assert not (folder / "results").exists()  # nothing was run, nothing written


def test_extends_cycle(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    out = rths("run", str(tmp_path / "a.yaml"))
    assert out.returncode == 2 and "extends itself" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_a_valid_run_in_a_path_with_spaces_and_non_ascii(tmp_path):
    folder = tmp_path / "Prüfstand 1"
    folder.mkdir()
    scenario = folder / "vdp ü.yaml"
    data = copy.deepcopy(BASE)
    data["stop_time"] = 0.5
    scenario.write_text(json.dumps(data), encoding="utf-8")
    out = rths("run", str(scenario), "--out", str(folder / "résultats"), "--quiet", "--no-plots")
    assert out.returncode == 0, out.stderr
    assert json.loads((folder / "résultats" / "run.json").read_text())["status"] == "complete"


@pytest.mark.parametrize("sweep, phrase", [
    ("matrix: {}\n", "matrix: expected a mapping"),
    ("matrix: {case: []}\n", "non-empty list"),
    ("matrx: {case: [4]}\n", "did you mean 'matrix'"),
])
def test_bad_sweep(tmp_path, sweep, phrase):
    path = tmp_path / "sweep ü.yaml"
    path.write_text(sweep)
    out = rths("sweep", str(path), "--out", str(tmp_path / "out"))
    assert out.returncode == 2 and "Traceback" not in out.stderr and phrase in out.stderr
    assert all(str(path) in line for line in out.stderr.strip().splitlines())


def test_baseline_with_missing_columns(tmp_path):
    results = tmp_path / "results.csv"
    results.write_text("case,plant,status," + ",".join(f"J{i}" for i in range(1, 10)) + "\n4,nominal,complete" +
                       ",0" * 9 + "\n")
    baseline = tmp_path / "baseline ü.csv"
    baseline.write_text("case,plant,J1,J2\n4,nominal,0,0.4\n")
    out = rths("compare", str(results), str(baseline))
    assert out.returncode == 2 and "missing criteria columns" in out.stderr and str(baseline) in out.stderr
    out = rths("compare", str(tmp_path / "none.csv"), str(baseline))
    assert out.returncode == 2 and "cannot read the criteria table" in out.stderr
