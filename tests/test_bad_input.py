"""Bad input, systematically: a table-driven corpus (input, expected exit code, the phrase the message must
hold), by family. Every case is checked for: the exit code, one line per problem naming the file (or the
option), no traceback and no warning, nothing written, nothing left running. The base scenario is the
embedded Van der Pol example, so the suite needs nothing from outside the repository. Most cases run the
command line in this process (fast); a sample runs it as a subprocess too (what a user sees)."""

import copy
import io
import json
import os
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import pytest

from conftest import REPO
from orchestrator.cli import main
from orchestrator.yamlio import read_yaml

BASE = read_yaml(REPO / "scenarios" / "van_der_pol.yaml")
CONNECTION = {c["to"]: k for k, c in enumerate(BASE["connections"])}
DELETE = object()
ROOT = os.geteuid() == 0  # root writes anywhere: the permission cases cannot be made


def scenario(changes=None, **files):
    """A scenario file from BASE with dotted-path changes ({"fmus.plant.rate": 0}); ``files``: name -> text
    of other files beside it (a value may use {tmp} for the folder)."""
    def make(tmp):
        data = copy.deepcopy(BASE)
        for path, value in (changes or {}).items():
            node = data
            *head, last = path.split(".")
            for key in head:
                node = node[int(key)] if isinstance(node, list) else node.setdefault(key, {})
            value = value(tmp) if callable(value) else value
            if value is DELETE:
                del node[int(last) if isinstance(node, list) else last]
            elif isinstance(node, list):
                node[int(last)] = value
            else:
                node[last] = value
        for name, text in files.items():
            (tmp / name).write_bytes(text if isinstance(text, bytes) else text.format(tmp=tmp).encode())
        (tmp / "s.yaml").write_text(json.dumps(data), encoding="utf-8")
        return ["run", str(tmp / "s.yaml"), "--out", str(tmp / "results"), "--quiet"]
    return make


def text(yaml_text, *extra, command="run"):
    def make(tmp):
        (tmp / "s.yaml").write_text(yaml_text, encoding="utf-8")
        out = ["--out", str(tmp / "results")] if command in ("run", "sweep") else []
        return [command, str(tmp / "s.yaml"), *out, *extra]
    return make


def sets(*assignments):
    def make(tmp):
        argv = scenario()(tmp)
        for a in assignments:
            argv += ["--set", a]
        return argv
    return make


def record(name, content, **more):
    return scenario({"excitations.ground": lambda tmp: {"type": "record", "file": str(tmp / name), **more}},
                    **{name: content})


def excitation(**entry):
    return scenario({"excitations.ground": entry})


def connect(**changes):
    conns = copy.deepcopy(BASE["connections"])
    for target, new in changes.items():
        conns[CONNECTION[target]] = new
    return scenario({"connections": [c for c in conns if c is not None]})


def at2(header):
    return "PEER\nX\nACCELERATION IN G\n" + header + "\n" + "0.1 0.2 0.3\n"


def mat_3xn():
    from scipy.io import savemat
    buffer = io.BytesIO()
    savemat(buffer, {"x": [[0, 1], [1, 2], [2, 3]]})
    return buffer.getvalue()


BOMB = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"{chr(98 + k)}: &{chr(98 + k)} [{', '.join([f'*{chr(97 + k)}'] * 9)}]\n" for k in range(8))
LAUGHS = {"description": "description: *i\n", "parameter": "fmus: {plant: {model: van_der_pol_plant, "
                                                            "parameters: {mu: *i}}}\n"}
GOOD_TABLE = "case,plant,status," + ",".join(f"J{i}" for i in range(1, 10)) + "\n4,nominal,complete" + ",0" * 9 + "\n"


def compare(*extra, results=GOOD_TABLE, baseline=GOOD_TABLE):
    def make(tmp):
        (tmp / "r.csv").write_text(results)
        (tmp / "b.csv").write_text(baseline)
        return ["compare", str(tmp / "r.csv"), str(tmp / "b.csv"), *extra]
    return make


def sweep(yaml_text, *extra):
    return text(yaml_text, "--quiet", *extra, command="sweep")


SWEEP_TEXT = "matrix: {case: [4]}\n"
MAP_TEXT = "x: {key: benchmark.case, values: [4]}\ny: {key: benchmark.damper_voltage, values: [1]}\ncontrollers: {a: {}}\n"
SCENARIO_TEXT = json.dumps(BASE)


def given(command, content, *extra):
    """A command given a file of another kind (or none: missing)."""
    def make(tmp):
        if content is not None:
            (tmp / "f.yaml").write_text(content, encoding="utf-8")
        return [command, str(tmp / "f.yaml"), *extra]
    return make


def ssp(members: dict):
    def make(tmp):
        with zipfile.ZipFile(tmp / "p.ssp", "w") as z:
            for name, content in members.items():
                z.writestr(name, content)
        return ["run", str(tmp / "p.ssp"), "--out", str(tmp / "results"), "--quiet"]
    return make


SSD = ('<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
       'SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
       'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" name="x" version="1.0">{body}'
       '</ssd:SystemStructureDescription>')
COMPONENT = ('<ssd:System name="s"><ssd:Elements><ssd:Component name="plant" source="resources/p.fmu">'
             '<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet name="p">'
             '<ssv:Parameters><ssv:Parameter name="mu">{value}</ssv:Parameter></ssv:Parameters></ssv:ParameterSet>'
             '</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component></ssd:Elements>'
             '</ssd:System>')


EXPERIMENT = '<ssd:DefaultExperiment startTime="0" stopTime="{stop}"/>'


def ssp_with_fmu(value, name="x0", stop="0.25"):
    """A package of one built FMU (van_der_pol_plant) with one parameter value."""
    def make(tmp):
        from fmus.build import fmu_path
        body = COMPONENT.format(value=value).replace('name="mu"', f'name="{name}"') + EXPERIMENT.format(stop=stop)
        return ssp({"SystemStructure.ssd": SSD.format(body=body),
                    "resources/p.fmu": fmu_path("van_der_pol_plant").read_bytes()})(tmp)
    return make


def out_exists_as_file(tmp):
    (tmp / "taken").write_text("x")
    return scenario()(tmp)[:-3] + ["--out", str(tmp / "taken"), "--quiet"]


def export(out):
    def make(tmp):
        argv = scenario()(tmp)
        return ["export-ssp", argv[1], "--out", out.format(tmp=tmp)]
    return make


CASES = [  # id, builder (tmp folder -> argv), exit code, the phrase the message holds
    # YAML and files
    ("yaml_malformed", text("fmus: [\n"), 2, "malformed YAML"),
    ("yaml_unbalanced_brace", text("fmus: {plant: {model: x}\n"), 2, "malformed YAML"),
    ("yaml_tab_indent", text("fmus:\n\tplant: 1\n"), 2, "malformed YAML"),
    ("yaml_list", text("- 1\n- 2\n"), 2, "a scenario file is a mapping of keys"),
    ("yaml_scalar", text("42\n"), 2, "a scenario file is a mapping of keys"),
    ("yaml_empty", text(""), 2, "a scenario file is a mapping of keys"),
    ("yaml_duplicate_key", text("tau: 0.001\ntau: 0.002\n"), 2, "duplicate key 'tau'"),
    ("yaml_duplicate_nested", text("fmus: {a: {model: x}, a: {model: y}}\n"), 2, "duplicate key 'a'"),
    ("yaml_binary", lambda tmp: [(tmp / "s.yaml").write_bytes(b"\xff\xfe\x00\x01" * 20),
                                 ["run", str(tmp / "s.yaml")]][1], 2, "cannot read the scenario"),
    ("yaml_missing_file", lambda tmp: ["run", str(tmp / "s.yaml")], 2, "scenario file not found"),
    ("yaml_a_folder", lambda tmp: (tmp / "s.yaml").mkdir() or ["run", str(tmp / "s.yaml")], 2,
     "a folder, not a scenario"),
    ("yaml_a_device", lambda tmp: ["run", "/dev/zero"], 2, "not a regular file"),
    ("yaml_a_fifo", lambda tmp: os.mkfifo(tmp / "s.yaml") or ["run", str(tmp / "s.yaml")], 2, "not a regular file"),
    ("sweep_a_fifo", lambda tmp: os.mkfifo(tmp / "s.yaml") or ["sweep", str(tmp / "s.yaml")], 2,
     "not a regular file"),
    ("map_a_device", lambda tmp: ["map", "/dev/zero"], 2, "not a regular file"),
    ("table_a_fifo", lambda tmp: compare()(tmp)[:2] + [os.mkfifo(tmp / "f.csv") or str(tmp / "f.csv")], 2,
     "not a regular file"),
    ("ssp_a_device", lambda tmp: ["run", str(tmp / "p.ssp")] if os.symlink("/dev/zero", tmp / "p.ssp") is None
     else None, 2, "not a regular file"),
    ("yaml_recursive_alias", text("a: &a [*a]\n"), 2, "refused"),
    ("yaml_bomb_description", text(BOMB + LAUGHS["description"]), 2, "expands to more than"),
    ("yaml_bomb_parameter", text(BOMB + LAUGHS["parameter"]), 2, "expands to more than"),
    ("yaml_too_big", lambda tmp: [(tmp / "s.yaml").write_text("description: " + "x" * (17 << 20)),
                                  ["run", str(tmp / "s.yaml")]][1], 2, "more than a scenario file's"),
    ("yaml_deeply_nested", text("values: " + "[" * 5000 + "]" * 5000 + "\n"), 2, "nesting depth"),
    ("extends_missing", text("extends: nowhere.yaml\n"), 2, "extends: file not found"),
    ("extends_not_text", text("extends: [a.yaml]\n"), 2, "extends: expected the path"),
    ("version_future", text("version: 3\n"), 2, "version: 3 is newer than this rths reads"),
    ("version_text", text("version: two\n"), 2, "version: expected a positive integer"),
    ("version_zero", text("version: 0\n"), 2, "version: expected a positive integer"),
    ("yaml_key_list", text("? [a, b]\n: 1\n"), 2, "a key must be a name or a number, not a list"),
    ("yaml_key_mapping_nested", text("description: {? {a: 1}: 2}\n"), 2,
     "a key must be a name or a number, not a mapping"),
    ("kind_sweep_given_to_run", given("run", SWEEP_TEXT), 2,
     "this is a sweep file (it has matrix:), not a scenario file: run it with `rths sweep"),
    ("kind_map_given_to_run", given("run", MAP_TEXT), 2,
     "this is a map file (it has controllers:, x:, y:), not a scenario file: run it with `rths map"),
    ("kind_sweep_given_to_identify", given("identify", SWEEP_TEXT), 2, "this is a sweep file"),
    ("kind_map_given_to_export", given("export-ssp", MAP_TEXT, "--out", "x.ssp"), 2, "this is a map file"),
    ("kind_scenario_given_to_recover", given("recover", SCENARIO_TEXT), 2,
     "this is a scenario file, not a run folder; rths recover takes the folder a run wrote its results to"),
    ("kind_sweep_folder_given_to_recover", lambda tmp: (tmp / "sweep").mkdir() or (tmp / "sweep" / "criteria.csv")
     .write_text(GOOD_TABLE) and ["recover", str(tmp / "sweep")], 2,
     "this is a sweep or map folder without run.json, not a run folder"),
    ("kind_missing_folder_given_to_monitor", lambda tmp: ["monitor", str(tmp / "none")], 2,
     "none: not a run folder: there is no such folder; rths monitor replays the folder a run wrote"),
    ("kind_sweep_given_to_monitor", given("monitor", SWEEP_TEXT), 2, "this is a sweep file, not a run folder"),
    # top level
    ("unknown_top_key", scenario({"fmuss": {}}), 2, "did you mean 'fmus'"),
    ("unknown_top_key_stoptime", scenario({"stoptime": 3}), 2, "did you mean 'stop_time'"),
    ("unknown_top_key_conections", scenario({"conections": []}), 2, "did you mean 'connections'"),
    ("unknown_top_key_excitation", scenario({"excitation": {}}), 2, "did you mean 'excitations'"),
    ("tau_negative", scenario({"tau": -1e-3}), 2, "tau: expected a positive number"),
    ("tau_zero", scenario({"tau": 0}), 2, "tau: expected a positive number"),
    ("tau_text", scenario({"tau": "fast"}), 2, "tau: expected a positive number"),
    ("tau_list", scenario({"tau": [0.001]}), 2, "tau: expected a positive number"),
    ("tau_bool", scenario({"tau": True}), 2, "tau: expected a positive number"),
    ("tau_nan", text("tau: .nan\nfmus: {a: {model: van_der_pol_plant}}\n"), 2, "tau: expected a positive number"),
    ("tau_inf", text("tau: .inf\nfmus: {a: {model: van_der_pol_plant}}\n"), 2, "tau: expected a positive number"),
    ("stop_negative", scenario({"stop_time": -5}), 2, "stop_time: expected a positive number"),
    ("stop_zero", scenario({"stop_time": 0}), 2, "stop_time: expected a positive number"),
    ("stop_text", scenario({"stop_time": "end"}), 2, "stop_time: expected a positive number"),
    ("stop_list", scenario({"stop_time": [1]}), 2, "stop_time: expected a positive number"),
    ("stop_below_one_step", scenario({"stop_time": 1e-6}), 2, "stop_time: expected at least one step"),
    ("stop_off_grid", scenario({"stop_time": 0.3}), 2, "not a multiple of tau"),
    ("stop_off_grid_coarse_tau", scenario({"stop_time": 1.05, "tau": 0.1}), 2, "the nearest are 1.0 and 1.1"),
    ("stop_none_without_excitation", scenario({"excitations": DELETE, "connections": []}), 2,
     "no excitation gives a duration"),
    ("description_list", scenario({"description": ["a"]}), 2, "description: expected a text"),
    ("values_list", scenario({"values": [1]}), 2, "values: expected a mapping"),
    ("values_group_scalar", scenario({"values": {"g": 3}}), 2, "values.g: expected a mapping"),
    ("fmus_empty", scenario({"fmus": {}, "connections": [], "log": {}, "evaluation": {}}), 2,
     "fmus: expected at least one FMU"),
    ("fmus_empty_one_line", scenario({"fmus": {}}), 2, "fmus: expected at least one FMU"),
    ("fmus_list", scenario({"fmus": ["plant"]}), 2, "fmus: expected a mapping"),
    ("excitations_list", scenario({"excitations": [1]}), 2, "excitations: expected a mapping"),
    ("connections_mapping", scenario({"connections": {"a": 1}}), 2, "connections: expected a list"),
    ("log_list", scenario({"log": ["plant.x"]}), 2, "log: expected a mapping"),
    ("evaluation_list", scenario({"evaluation": [1]}), 2, "evaluation: expected a mapping"),
    ("output_list", scenario({"output": ["a"]}), 2, "output: expected a mapping"),
    ("interlocks_mapping", scenario({"interlocks": {"a": 1}}), 2, "interlocks: expected a list"),
    ("coupling_scheme", scenario({"coupling_scheme": "newton"}), 2, "expected gauss_seidel or jacobi"),
    ("algebraic_loops_iterations", scenario({"algebraic_loops": {"iterations": 0, "tolerance": 1e-9}}), 2,
     "algebraic_loops.iterations: expected a positive integer"),
    ("algebraic_loops_tolerance", scenario({"algebraic_loops": {"iterations": 3, "tolerance": 0}}), 2,
     "algebraic_loops.tolerance: expected a positive number"),
    ("algebraic_loops_missing", scenario({"algebraic_loops": {"iterations": 3}}), 2, "tolerance: missing"),
    ("provenance_list", scenario({"provenance": [1]}), 2, "provenance: expected a mapping"),
    # FMU entries
    ("fmu_unknown_key", scenario({"fmus.plant.paramters": {}}), 2, "did you mean 'parameters'"),
    ("fmu_unknown_key_modle", scenario({"fmus.plant.modle": "x"}), 2, "did you mean 'model'"),
    ("fmu_entry_scalar", scenario({"fmus.plant": 3}), 2, "fmus.plant: expected a mapping"),
    ("fmu_entry_null", scenario({"fmus.plant": None}), 2, "fmus.plant: expected a mapping"),
    ("fmu_unknown_model", scenario({"fmus.plant.model": "van_der_pol_plnt"}), 2, "did you mean 'van_der_pol_plant'"),
    ("fmu_model_number", scenario({"fmus.plant.model": 3}), 2, "fmus.plant.model: expected a model name"),
    ("fmu_model_and_fmu", scenario({"fmus.plant.fmu": "x.fmu"}), 2, "give exactly one of 'model'"),
    ("fmu_neither", scenario({"fmus.plant": {"parameters": {}}}), 2, "give exactly one of 'model'"),
    ("fmu_not_found", scenario({"fmus.plant": {"fmu": "missing.fmu"}}), 2, "file not found"),
    ("fmu_unzipped_folder", scenario({"fmus.plant": lambda tmp: (tmp / "plant").mkdir() or {"fmu": "plant"}}), 2,
     "is a folder (an unzipped FMU?): give the .fmu archive"),
    ("fmu_text_file", scenario({"fmus.plant": {"fmu": "p.fmu"}}, **{"p.fmu": "not a zip"}), 2, "not an FMU"),
    ("fmu_empty_zip", scenario({"fmus.plant": {"fmu": "p.fmu"}}, **{"p.fmu": b"PK\x05\x06" + b"\0" * 18}), 2,
     "no modelDescription.xml"),
    ("fmu_rate_zero", scenario({"fmus.plant.rate": 0}), 2, "rate: expected a positive integer"),
    ("fmu_rate_fraction", scenario({"fmus.plant.rate": 1.5}), 2, "rate: expected a positive integer"),
    ("fmu_rate_text", scenario({"fmus.plant.rate": "2"}), 2, "rate: expected a positive integer"),
    ("fmu_rate_bool", scenario({"fmus.plant.rate": True}), 2, "rate: expected a positive integer"),
    ("fmu_step_zero", scenario({"fmus.plant.step": 0}), 2, "step: expected a positive number"),
    ("fmu_step_off", scenario({"fmus.plant.step": 0.0003}), 2, "neither a multiple nor a divisor of tau"),
    ("fmu_tolerance", scenario({"fmus.plant.tolerance": -1}), 2, "tolerance: expected a positive number"),
    ("fmu_map_list", scenario({"fmus.plant.map": ["x"]}), 2, "map: expected a mapping"),
    ("fmu_map_value", scenario({"fmus.plant.map": {"x": 3}}), 2, "map.x: expected a variable name"),
    ("fmu_use_text", scenario({"fmus.plant.use": "g"}), 2, "use: expected a list"),
    ("fmu_use_unknown", scenario({"values": {"gains": {"mu": 1}}, "fmus.plant.use": ["gain"]}), 2,
     "'gain' is not a group in 'values' (did you mean 'gains'?)"),
    ("fmu_parameters_list", scenario({"fmus.plant.parameters": [1]}), 2, "parameters: expected a mapping"),
    ("parameter_null", scenario({"fmus.controller.parameters.b_hat0": None}), 2, "b_hat0: expected a number"),
    ("parameter_mapping", scenario({"fmus.controller.parameters.b_hat0": {"a": 1}}), 2, "b_hat0: expected a number"),
    ("parameter_list_of_text", scenario({"fmus.controller.parameters.alpha_hat0": ["a", "b"]}), 2,
     "expected a number, true or false, a text or a (nested) list of numbers"),
    ("parameter_ragged", scenario({"fmus.controller.parameters.alpha_hat0": [[1, 2], [3]]}), 2,
     "rectangular (nested) list"),
    ("parameter_empty_list", scenario({"fmus.controller.parameters.alpha_hat0": []}), 2,
     "alpha_hat0: expected a number"),
    ("parameter_partial_array", scenario({"fmus.controller.parameters.alpha_hat0": [1]}), 2,
     "a 1 array; the FMU's alpha_hat0 is 2"),
    ("parameter_long_array", scenario({"fmus.controller.parameters.alpha_hat0": [1, 2, 3]}), 2,
     "a 3 array; the FMU's alpha_hat0 is 2"),
    ("parameter_matrix_for_vector", scenario({"fmus.controller.parameters.alpha_hat0": [[1, 2], [3, 4]]}), 2,
     "a 2x2 array; the FMU's alpha_hat0 is 2"),
    ("parameter_reference_missing", scenario({"fmus.controller.parameters.b_hat0": "$gains.b"}), 2,
     "'$gains.b' does not name an entry of 'values'"),
    ("parameter_boolean", scenario({"fmus.controller.parameters.online_bounds": 3}), 2, "is Boolean; got 3"),
    ("parameter_unknown", scenario({"fmus.controller.parameters.lamda": 100}), 2, "did you mean 'lambda'"),
    ("parameter_text_for_real", scenario({"fmus.controller.parameters.b_hat0": "one"}), 2, "is Real; got 'one'"),
    ("parameter_group_never_used", scenario({"values": {"gains": {"b_hat0": 2.0}}}), 2,
     "values.gains: never used: no FMU takes the group (use: [gains]) or one of its values"),
    ("parameter_group_value_never_used", scenario({"values": {"gains": {"b_hat0": 2.0}},
                                                   "fmus.controller.use": ["gains"]}), 2,
     "values.gains.b_hat0: never used: every FMU that takes the group sets b_hat0 itself"),
    # excitations
    ("excitation_type_typo", scenario({"excitations.trajectory.type": "trajectry"}), 2, "did you mean 'trajectory'"),
    ("excitation_type_missing", excitation(f1=1, f2=2, T=1), 2, "type must be one of"),
    ("excitation_type_number", excitation(type=3), 2, "type must be one of"),
    ("excitation_scalar", scenario({"excitations.ground": 3}), 2, "type must be one of"),
    ("excitation_key_typo", scenario({"excitations.trajectory.durration": 8}), 2, "did you mean 'duration'"),
    ("excitation_name_twice", scenario({"excitations.plant": {"type": "chirp", "f1": 1, "f2": 2, "T": 1}}), 2,
     "names must be unique"),
    ("record_missing", excitation(type="record", file="nowhere.csv"), 2, "record file not found"),
    ("record_without_file", excitation(type="record"), 2, "a record needs file"),
    ("record_file_number", excitation(type="record", file=3), 2, "file: expected a path"),
    ("record_unreadable", record("r.csv", b"\xff\xfe\x00\x01" * 50), 2, "cannot read the record"),
    ("record_empty", record("r.csv", ""), 2, "r.csv"),
    ("record_header_only", record("r.csv", "t,a\n"), 2, "r.csv"),
    ("record_one_row", record("r.csv", "t,a\n0,1\n"), 2, "at least two samples"),
    ("record_one_column", record("r.csv", "t\n0\n1\n2\n"), 2, "two comma-separated columns"),
    ("record_text_values", record("r.csv", "t,a\n0,x\n1,y\n"), 2, "line 2: '0,x' is not two numbers"),
    ("record_nan", record("r.csv", "t,a\n0,0\n0.01,nan\n0.02,1\n"), 2, "non-finite value in row 3"),
    ("record_inf", record("r.csv", "t,a\n0,0\n0.01,inf\n0.02,1\n"), 2, "non-finite value in row 3"),
    ("record_not_increasing", record("r.csv", "t,a\n0,0\n0.02,1\n0.01,2\n"), 2, "does not increase"),
    ("record_repeated_time", record("r.csv", "t,a\n0,0\n0.01,1\n0.01,2\n"), 2, "does not increase"),
    ("record_not_uniform", record("r.csv", "t,a\n0,0\n0.01,1\n0.03,2\n"), 2, "not uniform"),
    ("record_no_header", record("r.csv", "0,0\n0.01,1\n0.02,2\n"), 2, "line 1 is data"),
    ("record_three_columns", record("r.csv", "t,a,b\n0,0,0\n0.01,1,1\n"), 2, "the header names 3 column"),
    ("record_ragged_row", record("r.csv", "t,a\n0,0\n0.01,1,5\n"), 2, "line 3 holds 3 values"),
    ("record_unknown_unit", record("r.csv", "time (min),a\n0,0\n0.01,1\n"), 2, "unknown unit 'min'"),
    ("record_time_not_first", record("r.csv", "a,t\n0,0\n0.01,1\n"), 2, "it must be the time"),
    ("record_starts_late", record("r.csv", "t,a\n100,0\n100.01,1\n"), 2, "starts at t = 100 s"),
    ("record_negative_time", record("r.csv", "t,a\n-0.01,0\n0,1\n0.01,2\n"), 2, "starts at t = -0.01 s"),
    ("record_huge_values", record("r.csv", "t,a\n0,1e308\n0.01,1e308\n"), 2, "beyond +-1000 m/s^2"),
    ("record_format_unknown", record("r.xlsx", "t,a\n0,0\n0.01,1\n"), 2, "not .xlsx"),
    ("record_folder", excitation(type="record", file="."), 2, "a folder, not a record file"),
    ("record_scale_text", record("r.csv", "t,a\n0,0\n0.01,1\n", scale="big"), 2, "scale: expected a number"),
    ("peer_broken_header", record("r.AT2", at2("NPTS 3")), 2, "NPTS and DT"),
    ("peer_count", record("r.AT2", at2("NPTS=  7, DT= .0050 SEC")), 2, "NPTS=7"),
    ("peer_short", record("r.AT2", "PEER\n"), 2, "four header lines"),
    ("mat_shape", record("r.mat", mat_3xn()), 2, "2xN matrix"),
    ("mat_garbage", record("r.mat", b"MATLAB garbage"), 2, "cannot read the record"),
    ("chirp_without_T", excitation(type="chirp", f1=0.1, f2=40), 2, "a chirp needs T"),
    ("chirp_T_zero", excitation(type="chirp", f1=0.1, f2=40, T=0), 2, "T: expected a positive number"),
    ("chirp_T_text", excitation(type="chirp", f1=0.1, f2=40, T="long"), 2, "T: expected a positive number"),
    ("chirp_f1_negative", excitation(type="chirp", f1=-1, f2=40, T=1), 2, "f1: expected a non-negative number"),
    ("chirp_unknown_key", excitation(type="chirp", f1=0.1, f2=40, T=1, phase=0), 2, "phase: unknown key"),
    ("kanai_omega_overflow", excitation(type="kanai_tajimi", omega_g=1e300, zeta_g=0.6, peak=3, duration=1, seed=1),
     2, "the kanai_tajimi cannot be computed with these parameters"),
    ("chirp_overflow", excitation(type="chirp", f1=0.1, f2=40, T=8, scale=1e308), 2, "the chirp is not finite"),
    ("noise_power", excitation(type="white_noise", power=-1, seed=1), 2, "power: expected a positive number"),
    ("noise_power_zero", excitation(type="white_noise", power=0, seed=1), 2, "power: expected a positive number"),
    ("noise_seed_negative", excitation(type="white_noise", power=1, seed=-1), 2, "seed: expected a non-negative"),
    ("noise_seed_fraction", excitation(type="white_noise", power=1, seed=1.5), 2, "seed: expected a non-negative"),
    ("noise_seed_bool", excitation(type="white_noise", power=1, seed=True), 2, "seed: expected a non-negative"),
    ("noise_without_seed", excitation(type="white_noise", power=1), 2, "a white_noise needs seed"),
    ("noise_sample_time_zero", excitation(type="white_noise", power=1, seed=1, sample_time=0), 2,
     "sample_time: expected a positive number"),
    ("noise_cutoff_above_nyquist", scenario({"excitations.ground": {"type": "white_noise", "power": 1, "seed": 1,
                                                                    "cutoff": 5000.0}, "stop_time": 1.0}), 2,
     "Nyquist"),
    ("kanai_omega_zero", excitation(type="kanai_tajimi", omega_g=0, zeta_g=0.3, peak=1, duration=5, seed=1), 2,
     "omega_g: expected a positive number"),
    ("kanai_peak_negative", excitation(type="kanai_tajimi", omega_g=15, zeta_g=0.3, peak=-1, duration=5, seed=1), 2,
     "peak: expected a positive number"),
    ("kanai_without_peak", excitation(type="kanai_tajimi", omega_g=15, zeta_g=0.3, duration=5, seed=1), 2,
     "a kanai_tajimi needs peak"),
    ("kanai_envelope", excitation(type="kanai_tajimi", omega_g=15, zeta_g=0.3, peak=1, duration=5, seed=1, rise=4,
                                  plateau=2), 2, "rise + plateau < duration"),
    ("kanai_zeta_text", excitation(type="kanai_tajimi", omega_g=15, zeta_g="x", peak=1, duration=5, seed=1), 2,
     "zeta_g: expected a positive number"),
    ("trajectory_bands", scenario({"excitations.trajectory.f_pass": 8.0}), 2, "f_pass < f_stop"),
    ("trajectory_rate_zero", scenario({"excitations.trajectory.sample_rate": 0}), 2, "sample_rate: expected a positive"),
    ("trajectory_duration_negative", scenario({"excitations.trajectory.duration": -8}), 2, "duration: expected a pos"),
    ("trajectory_seed_text", scenario({"excitations.trajectory.seed": "1"}), 2, "seed: expected a non-negative"),
    # sizes that cannot run
    ("size_chirp_above_nyquist", excitation(type="chirp", f1=1, f2=1e12, T=1), 2,
     "above the Nyquist frequency of tau (2048 Hz)"),
    ("size_log_every_longer_than_the_run", scenario({"log.every": 10**12}), 2, "log.every: 1e+12 steps is longer"),
    ("size_stop_1e9", scenario({"stop_time": 1e9}), 2, "more than"),
    ("size_tau_1e-15", scenario({"tau": 1e-15, "stop_time": 1.0}), 2, "steps, more than"),
    ("size_noise_sample_time", scenario({"excitations.ground": {"type": "white_noise", "power": 1, "seed": 1,
                                                                "sample_time": 1e-300}, "stop_time": 1.0}), 2,
     "the white_noise computes 1e+300 samples over 1 s, more than"),
    ("size_trajectory_rate", scenario({"excitations.trajectory.sample_rate": 1e300}), 2, "samples over 8 s, more than"),
    ("size_stop_1e7", scenario({"stop_time": 1e7}), 2, "steps, more than"),
    ("size_fmu_rate", scenario({"fmus.plant.rate": 100000000}), 2, "steps per tau over"),
    ("size_fmu_step", scenario({"fmus.plant.step": 1e-12}), 2, "FMU steps, more than"),
    ("size_natural_duration", scenario({"excitations.trajectory.duration": 1e7}), 2,
     "the longest excitation's duration 1e+07 s"),
    ("size_stop_5e5", scenario({"stop_time": 5e5}), 2, "the excitations would hold 45.8 GiB of memory"),
    # connections
    ("connect_to_unknown_fmu", connect(**{"plant.u": {"from": "controller.u", "to": "plantt.u"}}), 2,
     "'plantt.u' is not fmu.variable of a known FMU"),
    ("connect_from_unknown", connect(**{"plant.u": {"from": "controler.u", "to": "plant.u"}}), 2,
     "is neither an excitation signal"),
    ("connect_from_channel_missing", connect(**{"controller.x_d": {"from": "trajectory", "to": "controller.x_d"}}), 2,
     "did you mean 'trajectory.x_d'"),
    ("connect_unknown_variable", connect(**{"plant.u": {"from": "controller.uu", "to": "plant.u"}}), 2,
     "has no variable 'uu' (did you mean 'u'?)"),
    ("connect_output_to_output", scenario({"connections": BASE["connections"] + [{"from": "controller.u",
                                                                                  "to": "plant.x"}]}), 2,
     "'x' is an output; the scenario uses it as an input"),
    ("connect_input_as_source", connect(**{"controller.x": {"from": "controller.x_d", "to": "controller.x"}}), 2,
     "'x_d' is an input; the scenario uses it as an output"),
    ("connect_input_unconnected", connect(**{"plant.u": None}), 2, "input not connected: FMU 'plant': 'u' (connect it"),
    ("connect_none_at_all", scenario({"connections": []}), 2, "inputs not connected: FMU 'plant': 'u'; FMU 'controller': 'x_d'"),
    ("connect_two_sources", scenario({"connections": BASE["connections"] + [{"from": "controller.k",
                                                                             "to": "plant.u"}]}), 2, "driven twice"),
    ("connect_algebraic_loop", connect(**{"controller.a_d": {"from": "plant.a", "to": "controller.a_d"}}), 2,
     "algebraic loop"),
    ("connect_unit_mismatch", connect(**{"controller.v": {"from": "plant.x", "to": "controller.v"}}), 2,
     "unit m into unit m/s"),
    ("connect_coupling_unknown", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u",
                                                        "coupling": "exactly"}}), 2, "(did you mean 'exact'?)"),
    ("connect_coupling_number", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u", "coupling": 1}}), 2,
     "coupling: expected hold or extrapolate or exact"),
    ("connect_exact_without_derivatives", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u",
                                                                 "coupling": "exact"}}), 2,
     "provides no output derivatives"),
    ("connect_item_scalar", scenario({"connections": BASE["connections"] + [3]}), 2, "connections[7]: expected a map"),
    ("connect_without_to", scenario({"connections": BASE["connections"] + [{"from": "plant.x"}]}), 2,
     "connections[7].to: a connection needs to"),
    ("connect_from_number", connect(**{"plant.u": {"from": 3, "to": "plant.u"}}), 2, "from: expected a signal"),
    ("connect_unknown_key", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u", "coupeling": "hold"}}), 2,
     "did you mean 'coupling'"),
    ("connect_delay_text", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u", "delay": "yes"}}), 2,
     "delay: expected true or false"),
    ("connect_scale_text", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u", "scale": "x"}}), 2,
     "scale: expected a number"),
    ("connect_offset_list", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u", "offset": [1]}}), 2,
     "offset: expected a number"),
    ("connect_units", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u", "units": "SI"}}), 2,
     "units: expected convert"),
    ("connect_convert_number", connect(**{"plant.u": {"from": "controller.u", "to": "plant.u", "convert": 1}}), 2,
     "convert: expected true or false"),
    # log, evaluation, interlocks, output
    ("log_unknown_signal", scenario({"log.signals": ["plant.xx"]}), 2, "has no variable 'xx'"),
    ("log_signals_text", scenario({"log.signals": "plant.x"}), 2, "log.signals: expected a list"),
    ("log_signals_numbers", scenario({"log.signals": [1, 2]}), 2, "log.signals[0]: expected a signal"),
    ("log_optional_text", scenario({"log.optional": "plant.x"}), 2, "log.optional: expected a list"),
    ("log_every_zero", scenario({"log.every": 0}), 2, "log.every: expected a positive integer"),
    ("log_every_fraction", scenario({"log.every": 2.5}), 2, "log.every: expected a positive integer"),
    ("log_unknown_key", scenario({"log.signal": []}), 2, "did you mean 'signals'"),
    ("evaluation_tracking_pair", scenario({"evaluation.tracking.displacement": ["plant.x"]}), 2,
     "evaluation.tracking.displacement: expected a 2 list"),
    ("evaluation_tracking_text", scenario({"evaluation.tracking": "plant.x"}), 2, "evaluation.tracking: expected a"),
    ("evaluation_criteria_text", scenario({"evaluation.criteria": "yes"}), 2, "criteria: expected true or false"),
    ("evaluation_criteria_floors", scenario({"evaluation.criteria": True, "evaluation.designated": ["plant.x"],
                                             "evaluation.reference": ["plant.x"]}), 2, "three 'designated'"),
    ("evaluation_experimental_list", scenario({"evaluation.experimental": ["plant.x"]}), 2,
     "evaluation.experimental: expected a mapping"),
    ("evaluation_unknown_key", scenario({"evaluation.trackin": {}}), 2, "did you mean 'tracking'"),
    ("interlock_action", scenario({"interlocks": [{"signal": "plant.x", "limit": 1, "action": "stop"}]}), 2,
     "expected abort or warn"),
    ("interlock_limit_zero", scenario({"interlocks": [{"signal": "plant.x", "limit": 0}]}), 2,
     "limit: expected a positive number"),
    ("interlock_limit_text", scenario({"interlocks": [{"signal": "plant.x", "limit": "1"}]}), 2,
     "limit: expected a positive number"),
    ("interlock_without_limit", scenario({"interlocks": [{"signal": "plant.x"}]}), 2, "an interlock needs limit"),
    ("interlock_unknown_fmu", scenario({"interlocks": [{"signal": "plnt.x", "limit": 1}]}), 2,
     "expected fmu.variable of a known FMU"),
    ("interlock_unknown_variable", scenario({"interlocks": [{"signal": "plant.xx", "limit": 1}]}), 2,
     "has no variable 'xx'"),
    ("interlock_minus_unknown", scenario({"interlocks": [{"signal": "plant.x", "minus": "traj.x_d", "limit": 1}]}),
     2, "interlocks[0].minus"),
    ("interlock_unknown_key", scenario({"interlocks": [{"signal": "plant.x", "limit": 1, "actoin": "warn"}]}), 2,
     "did you mean 'action'"),
    ("interlock_optional_text", scenario({"interlocks": [{"signal": "plant.x", "limit": 1, "optional": "y"}]}), 2,
     "optional: expected true or false"),
    ("log_monitor_dangling_minus", scenario({"log.monitor": {"tracking": ["plant.x -"]}}), 2,
     "log.monitor.tracking[0]: expected a signal fmu.variable (or an excitation name), or a difference 'a - b'"),
    ("log_monitor_three_terms", scenario({"log.monitor": {"tracking": ["plant.x - plant.v - plant.a"]}}), 2,
     "got 'plant.x - plant.v - plant.a'"),
    ("log_monitor_unknown_fmu", scenario({"log.monitor": {"tracking": ["plant.x - trajectry.x_d"]}}), 2,
     "log.monitor.tracking[0]: 'trajectry.x_d' names neither an FMU nor an excitation (did you mean 'trajectory'?)"),
    ("output_format", scenario({"output.format": "xlsx"}), 2, "output.format: expected parquet or csv or mat, got 'xlsx'"),
    ("output_precision", scenario({"output.precision": "float16"}), 2, "expected float64 or float32"),
    ("output_plots_text", scenario({"output.plots": "no"}), 2, "plots: expected true or false"),
    ("output_folder_number", scenario({"output.folder": 3}), 2, "folder: expected a text"),
    ("output_unknown_key", scenario({"output.fromat": "csv"}), 2, "did you mean 'format'"),
    # the benchmark block
    ("benchmark_key", text("benchmark: {cas: 4}\n"), 2, "benchmark.cas: unknown key (did you mean 'case'?)"),
    ("benchmark_case", text("benchmark: {case: 9}\n"), 2, "expected 1 or 2 or 3 or 4, got 9"),
    ("benchmark_case_text", text("benchmark: {case: '4'}\n"), 2, "benchmark.case: expected 1 or 2 or 3 or 4"),
    ("benchmark_case_list", text("benchmark: {case: [4]}\n"), 2, "benchmark.case: expected 1 or 2"),
    ("benchmark_structure", text("benchmark: {structure: damaged}\n"), 2, "benchmark.structure: expected intact_without_damper or"),
    ("benchmark_controller", text("benchmark: {controller: adaptive}\n"), 2, "did you mean 'adaptive_smc'"),
    ("benchmark_configuration", text("benchmark: {configuration: papers}\n"), 2, "did you mean 'paper'"),
    ("benchmark_plant_list", text("benchmark: {plant: [1]}\n"), 2, "benchmark.plant: expected"),
    ("benchmark_plant_negative", text("benchmark: {plant: -3}\n"), 2, "benchmark.plant: expected"),
    ("benchmark_plant_seed_negative", text("benchmark: {plant: {perturbation_seed: -1}}\n"), 2,
     "benchmark.plant.perturbation_seed: expected a non-negative integer"),
    ("benchmark_plant_seed_key", text("benchmark: {plant: {seed: 1}}\n"), 2, "benchmark.plant.seed: unknown key"),
    ("benchmark_plant_text", text("benchmark: {plant: perturbed}\n"), 2, "benchmark.plant: expected"),
    ("benchmark_excitation_name", text("benchmark: {excitation: elcentr}\n"), 2, "benchmark.excitation: 'elcentr'"),
    ("benchmark_excitation_entry", text("benchmark: {excitation: {type: chirp, f1: 1}}\n"), 2, "a chirp needs T"),
    ("benchmark_excitation_number", text("benchmark: {excitation: 3}\n"), 2, "benchmark.excitation: expected"),
    ("benchmark_inner_rate", text("benchmark: {inner_rate: 0}\n"), 2, "inner_rate: expected a positive integer"),
    ("benchmark_inner_rate_text", text("benchmark: {inner_rate: '2'}\n"), 2, "inner_rate: expected a positive"),
    ("benchmark_noise_seeds_number", text("benchmark: {noise_seeds: 4}\n"), 2, "noise_seeds: expected a mapping"),
    ("benchmark_noise_seeds_partial", text("benchmark: {noise_seeds: {x: 1}}\n"), 2, "noise_seeds.F: missing"),
    ("benchmark_noise_seed_negative", text("benchmark: {noise_seeds: {x: -1, F: 2}}\n"), 2, "noise_seeds.x"),
    ("benchmark_pi_p_coupling", text("benchmark: {controller: pi_p, command_coupling: u}\n"), 2, "y_gc_held only"),
    ("benchmark_command_coupling", text("benchmark: {command_coupling: y_gc}\n"), 2, "command_coupling: expected"),
    ("benchmark_damper_voltage", text("benchmark: {damper_voltage: -1}\n"), 2, "damper_voltage: expected a number of volts >= 0, got -1"),
    ("benchmark_tune_number", text("benchmark: {tune: 3}\n"), 2, "tune: expected a path"),
    ("benchmark_values_nan_the_expansion_also_sets", text("benchmark: {controller: pi_p}\nstop_time: 0.0625\n"
                                                          "values: {command_filter: {beta1: .nan}}\n"), 2,
     "FMU 'plant': parameter 'beta1' is nan; it must be finite"),
    ("benchmark_list", text("benchmark: [1]\n"), 2, "benchmark: expected a mapping"),
    ("benchmark_set_type", lambda tmp: text("benchmark: {case: 4}\n")(tmp) + ["--set", "benchmark.case=x"], 2,
     "benchmark.case: expected 1 or 2"),
    ("benchmark_excitation_trajectory", text("benchmark: {excitation: {type: trajectory, power: 1.0e-6, seed: 1, "
                                             "duration: 1}}\n"), 2, "type: record | chirp | white_noise | kanai_tajimi"),
    ("benchmark_fmus_list", text("benchmark: {case: 4}\nfmus: [plant]\n"), 2, "fmus: expected a mapping of FMU"),
    ("benchmark_fmu_entry_number", text("benchmark: {case: 4}\nfmus: {plant: 3}\n"), 2, "fmus.plant: expected"),
    ("benchmark_provenance_list", text("benchmark: {case: 4}\nprovenance: [1, 2]\n"), 2,
     "provenance: expected a mapping of keys"),
    ("benchmark_set_fmus_list", lambda tmp: text("benchmark: {case: 4}\n")(tmp) + ["--set", "fmus=[plant]"], 2,
     "fmus: expected a mapping of FMU"),
    # --set
    ("set_without_value", sets("stop_time"), 2, "expected dotted.path=value"),
    ("set_without_path", sets("=3"), 2, "expected dotted.path=value"),
    ("set_empty_key", sets("fmus..x=1"), 2, "an empty key"),
    ("set_bad_index", sets("connections.99.coupling=hold"), 2, "is not an index"),
    ("set_index_text", sets("connections.x.coupling=hold"), 2, "is not an index"),
    ("set_into_scalar", sets("description.x=1"), 2, "is a scalar"),
    ("set_unbalanced_bracket", sets("fmus.controller.parameters.alpha_hat0=[1, 2"), 2, "--set fmus.controller"),
    ("set_unbalanced_brace", sets("log={signals: [plant.x]"), 2, "malformed YAML"),
    ("set_unbalanced_quote", sets('description="abc'), 2, "malformed YAML"),
    ("set_unbalanced_single_quote", sets("description='abc"), 2, "malformed YAML"),
    ("set_bomb", sets("description=" + BOMB.replace("\n", "\n") + "x: *i"), 2, "--set description"),
    ("set_wrong_type", sets("tau=abc"), 2, "tau: expected a positive number"),
    ("set_unknown_key", sets("fmus.plant.rat=2"), 2, "did you mean 'rate'"),
    ("set_off_grid", sets("stop_time=0.3"), 2, "not a multiple of tau"),
    # output paths
    ("out_is_a_file", out_exists_as_file, 2, "is a file, not a folder"),
    ("out_parent_is_a_file", lambda tmp: [(tmp / "f").write_text("x"), scenario()(tmp)[:-3] +
                                          ["--out", str(tmp / "f" / "run"), "--quiet"]][1], 2, "is not a folder"),
    ("export_missing_folder", export("{tmp}/nowhere/x.ssp"), 2, "does not exist"),
    ("export_to_a_folder", export("{tmp}"), 2, "is a folder, not a file"),
    ("compare_plot_missing_folder", compare("--plot", "/nonexistent/folder/p.png"), 2, "does not exist"),
    ("compare_plot_is_a_folder", lambda tmp: compare("--plot", str(tmp))(tmp), 2, "is a folder, not a file"),
    ("compare_plot_format_unknown", lambda tmp: compare("--plot", str(tmp / "p.bmpx"))(tmp), 2,
     "matplotlib cannot write .bmpx figures (it writes"),
    ("sweep_out_is_a_file", lambda tmp: [(tmp / "f").write_text("x"), sweep("matrix: {case: [4]}\n")(tmp)[:2] +
                                         ["--out", str(tmp / "f")]][1], 2, "is a file, not a folder"),
    ("out_empty", lambda tmp: scenario()(tmp)[:-3] + ["--out", "", "--quiet"], 2, "expected the path of a folder"),
    ("out_in_proc", lambda tmp: scenario()(tmp)[:-3] + ["--out", "/proc/rths-out", "--quiet"], 2,
     "--out /proc/rths-out: cannot write in /proc"),
    ("out_name_too_long", lambda tmp: scenario()(tmp)[:-3] + ["--out", str(tmp / ("x" * 300) / "run"), "--quiet"], 2,
     "cannot write (file name too long)"),
    ("out_scenario_folder_empty", lambda tmp: scenario({"output.folder": ""})(tmp)[:-3] + ["--quiet"], 2,
     "output.folder '': expected the path of a folder"),
    ("out_scenario_folder_is_a_file", lambda tmp: scenario({"output.folder": lambda t: str(t / "taken")},
                                                           taken="x")(tmp)[:-3] + ["--quiet"], 2,
     "taken: is a file, not a folder"),
    ("out_scenario_folder_in_proc", lambda tmp: scenario({"output.folder": "/proc/rths-out"})(tmp)[:-3] +
     ["--quiet"], 2, "output.folder /proc/rths-out: cannot write in /proc"),
    ("export_in_proc", export("/proc/x.ssp"), 2, "--out /proc/x.ssp: cannot write in /proc"),
    ("export_empty", export(""), 2, "expected the path of a file"),
    ("compare_plot_in_proc", compare("--plot", "/proc/x.png"), 2, "--plot /proc/x.png: cannot write in /proc"),
    ("compare_junit_in_proc", compare("--junit", "/proc/x.xml"), 2, "--junit /proc/x.xml: cannot write in /proc"),
    ("compare_markdown_in_proc", compare("--markdown", "/proc/x.md"), 2, "--markdown /proc/x.md: cannot write"),
    ("compare_plot_name_too_long", lambda tmp: compare("--plot", str(tmp / ("x" * 300 + ".png")))(tmp), 2,
     "cannot write (file name too long)"),
    ("compare_markdown_empty", compare("--markdown", ""), 2, "--markdown '': expected the path of a file"),
    ("compare_junit_is_a_folder", lambda tmp: compare("--junit", str(tmp))(tmp), 2, "is a folder, not a file"),
    ("compare_outputs_all_listed", compare("--plot", "/proc/x.png", "--junit", "/proc/x.xml"), 2, "--junit"),
    ("scenarios_copy_in_proc", lambda tmp: ["scenarios", "--copy", "/proc/rths-scenarios"], 2,
     "--copy /proc/rths-scenarios: cannot write in /proc"),
    ("scenarios_copy_empty", lambda tmp: ["scenarios", "--copy", ""], 2, "expected the path of a folder"),
    ("scenarios_copy_under_a_file", lambda tmp: [(tmp / "f").write_text("x"),
                                                 ["scenarios", "--copy", str(tmp / "f" / "s")]][1], 2,
     "is not a folder"),
    ("identify_out_is_a_file", lambda tmp: ["identify", scenario(taken="x")(tmp)[1], "--duration", "10", "--out",
                                            str(tmp / "taken")], 2, "is a file, not a folder"),
    ("identify_out_in_proc", lambda tmp: ["identify", scenario()(tmp)[1], "--duration", "10", "--out", "/proc/x"], 2,
     "--out /proc/x: cannot write in /proc"),
    ("identify_write_scenario_in_proc", lambda tmp: ["identify", scenario()(tmp)[1], "--out", str(tmp / "id"),
                                                     "--write-scenario", "/proc/x.yaml"], 2,
     "--write-scenario /proc/x.yaml: cannot write in /proc"),
    ("sweep_out_empty", lambda tmp: sweep("matrix: {case: [4]}\n")(tmp)[:2] + ["--out", ""], 2,
     "expected the path of a folder"),
    ("sweep_out_in_proc", lambda tmp: sweep("matrix: {case: [4]}\n")(tmp)[:2] + ["--out", "/proc/x"], 2,
     "--out /proc/x: cannot write in /proc"),
    ("map_out_in_proc", lambda tmp: ["map", str(tmp / "m.yaml"), "--out", "/proc/x"], 2, "cannot write in /proc"),
    ("fmus_build_out_in_proc", lambda tmp: ["fmus", "build", "--out", "/proc/x"], 2, "cannot write in /proc"),
    ("port_too_high", lambda tmp: scenario()(tmp) + ["--monitor", "--port", "99999"], 2,
     "--port: expected a port 0..65535"),
    ("port_negative", lambda tmp: ["monitor", str(tmp), "--port", "-1"], 2, "--port: expected a port 0..65535"),
    ("port_text", lambda tmp: ["rig-emulator", "--port", "http"], 2, "--port: expected a port 0..65535"),
    ("bind_not_an_address", lambda tmp: scenario()(tmp) + ["--monitor", "--bind", "not..an..address"], 2,
     "--bind not..an..address: not an address or host name"),
    ("bind_empty", lambda tmp: scenario()(tmp) + ["--monitor", "--bind", ""], 2, "--bind '': give an address"),
    ("bind_not_this_machine", lambda tmp: scenario()(tmp) + ["--monitor", "--bind", "192.0.2.1"], 2,
     "--bind 192.0.2.1 --port 8765: the monitor cannot listen there"),
    ("bind_replay_not_an_address", lambda tmp: ["monitor", str(tmp), "--bind", "not..an..address"], 2,
     "--bind not..an..address: not an address or host name"),
    ("rig_host_unresolvable", lambda tmp: ["rig-emulator", "--host", "not..an..address"], 2,
     "--host not..an..address --port 47000: cannot listen on udp"),
    # sweeps
    ("sweep_matrix_empty", sweep("matrix: {}\n"), 2, "matrix: expected a mapping"),
    ("sweep_matrix_missing", sweep("benchmark: {case: 4}\n"), 2, "matrix: missing"),
    ("sweep_matrix_list_empty", sweep("matrix: []\n"), 2, "matrix: expected"),
    ("sweep_matrix_number", sweep("matrix: 3\n"), 2, "matrix: expected"),
    ("sweep_values_empty", sweep("matrix: {case: []}\n"), 2, "non-empty list"),
    ("sweep_values_scalar", sweep("matrix: {case: 4}\n"), 2, "matrix.case: expected a non-empty list"),
    ("sweep_key_typo", sweep("matrx: {case: [4]}\n"), 2, "did you mean 'matrix'"),
    ("sweep_coordinate_typo", sweep("matrix: {cases: [4]}\n"), 2, "did you mean 'case'"),
    ("sweep_case_value", sweep("matrix: {case: [4, 9]}\n"), 2, "matrix.case[1]: expected 1 or 2 or 3 or 4"),
    ("sweep_plant_negative", sweep("matrix: {plant: [nominal, -1]}\n"), 2, "matrix.plant[1]"),
    ("sweep_plant_list", sweep("matrix: {plant: [[1]]}\n"), 2, "matrix.plant[0]"),
    ("sweep_structure_typo", sweep("matrix: {structure: [damaged]}\n"), 2, "matrix.structure[0]"),
    ("sweep_inner_rate", sweep("matrix: {inner_rate: [0]}\n"), 2, "matrix.inner_rate[0]"),
    ("sweep_block_value", sweep("matrix: [{case: [4]}, {case: [x]}]\n"), 2, "matrix[1].case[0]"),
    ("sweep_given_a_scenario", given("sweep", SCENARIO_TEXT), 2,
     "this is a scenario file (it has connections:, evaluation:, excitations:, fmus:, log:, output:), not a sweep"),
    ("sweep_given_a_map", given("sweep", MAP_TEXT), 2, "not a sweep file: run it with `rths map"),
    ("sweep_missing_file", given("sweep", None), 2, "sweep file not found"),
    ("map_given_a_scenario", given("map", SCENARIO_TEXT), 2,
     "not a map file: run it with `rths run"),
    ("map_given_a_sweep", given("map", SWEEP_TEXT), 2, "this is a sweep file (it has matrix:), not a map file"),
    ("map_missing_file", given("map", None), 2, "map file not found"),
    ("map_a_list", given("map", "- 1\n"), 2, "a map file is a mapping of keys: x: and y:"),
    ("sweep_block_number", sweep("matrix: [{case: [4]}, 3]\n"), 2, "matrix[1]: expected a mapping"),
    ("sweep_perturbations_count", sweep("perturbations: {count: 0, seed: 1}\nmatrix: {case: [4]}\n"), 2,
     "perturbations.count: expected an integer >= 1 and <= 100000"),
    ("sweep_perturbations_count_huge", sweep("perturbations: {count: 1000000000, seed: 1}\nmatrix: {case: [4]}\n"),
     2, "perturbations.count: expected an integer >= 1 and <= 100000, got 1000000000"),
    ("sweep_matrix_too_many_runs", sweep("matrix: {case: [1, 2, 3, 4], inner_rate: [" + ", ".join(map(str, range(1, 201)))
                                         + "], damper_voltage: [" + ", ".join(str(v / 10) for v in range(200)) + "]}\n"),
     2, "matrix: 160,000 runs, more than 100,000"),
    ("sweep_scenario_stop_not_multiple", sweep("matrix: {case: [4, 3]}\nscenario: {stop_time: 0.0626}\n"), 2,
     "run case=4: stop_time: 0.0626 s is not a multiple of tau"),
    ("sweep_scenario_parameter_range", sweep("matrix: {case: [4]}\nscenario: {stop_time: 0.0625, fmus: {plant: "
                                             "{parameters: {command_input: 9}}}}\n"), 2,
     "parameter 'command_input' = 9 is outside its declared range"),
    ("sweep_scenario_record_missing", sweep("matrix: {case: [4]}\nbenchmark: {excitation: {type: record, file: "
                                            "nothere.csv}}\n"), 2, "record file not found"),
    ("sweep_scenario_stop_huge", sweep("matrix: {case: [4]}\nscenario: {stop_time: 1.0e9}\n"), 2,
     "steps, more than"),
    ("sweep_perturbations_seed", sweep("perturbations: {count: 2, seed: -1}\nmatrix: {case: [4]}\n"), 2,
     "perturbations.seed: expected a non-negative integer"),
    ("sweep_perturbations_partial", sweep("perturbations: {count: 2}\nmatrix: {case: [4]}\n"), 2,
     "perturbations.seed: missing"),
    ("sweep_benchmark_type", sweep("benchmark: {case: [4]}\nmatrix: {plant: [nominal]}\n"), 2, "benchmark.case"),
    ("sweep_scenario_type", sweep("scenario: {tau: -1}\nmatrix: {case: [4]}\n"), 2, "scenario.tau: expected"),
    ("sweep_scenario_key", sweep("scenario: {lg: {every: 4}}\nmatrix: {case: [4]}\n"), 2, "did you mean 'log'"),
    ("sweep_combination", sweep("benchmark: {command_coupling: u}\nmatrix: {controller: [smc, pi_p]}\n"), 2,
     "run controller=pi_p"),
    ("sweep_run_type", sweep("scenario: {log: {every: 0}}\nmatrix: {case: [4]}\n"), 2, "log.every"),
    ("sweep_duplicate_runs", sweep("matrix: [{case: [4]}, {case: [4]}]\n"), 2, "appears twice"),
    ("sweep_jobs_zero", lambda tmp: sweep("matrix: {case: [4]}\n")(tmp) + ["--jobs", "0"], 2,
     "--jobs: expected 1.."),
    ("sweep_jobs_negative", lambda tmp: sweep("matrix: {case: [4]}\n")(tmp) + ["--jobs", "-1"], 2,
     "--jobs: expected 1.."),
    ("sweep_jobs_text", lambda tmp: sweep("matrix: {case: [4]}\n")(tmp) + ["--jobs", "many"], 2,
     "--jobs: expected 1.."),
    ("sweep_jobs_huge", lambda tmp: sweep("matrix: {case: [4]}\n")(tmp) + ["--jobs", "100000"], 2,
     "cores), got 100000"),
    ("sweep_address_without_dask", lambda tmp: sweep("matrix: {case: [4]}\n")(tmp) + ["--address", "tcp://h:1"], 2,
     "only with --executor dask"),
    ("map_jobs_huge", lambda tmp: ["map", "generic_delay_stiffness", "--jobs", "100000"], 2, "cores), got 100000"),
    ("identify_seed_negative", lambda tmp: ["identify", "default", "--seed", "-1"], 2,
     "--seed: expected an integer >= 0, got -1"),
    ("usage_command_typo", lambda tmp: ["rn", "x.yaml"], 2, "invalid choice: 'rn'"),
    ("usage_fmus_command_typo", lambda tmp: ["fmus", "biuld"], 2, "(did you mean 'build'?)"),
    ("usage_fmus_build_unknown_model", lambda tmp: ["fmus", "build", "plantt"], 2,
     "no built-in model 'plantt' (did you mean 'plant'?)"),
    ("usage_fmus_reference_unknown_model", lambda tmp: ["fmus", "reference", "nomodel"], 2,
     "no built-in model 'nomodel'; the models: adaptive_smc"),
    ("usage_driver_typo", lambda tmp: scenario()(tmp) + ["--driver", "numb"], 2, "(did you mean 'numba'?)"),
    ("usage_no_scenario", lambda tmp: ["run"], 2, "the following arguments are required: scenario"),
    ("run_max_misses_zero", lambda tmp: scenario()(tmp) + ["--realtime", "--max-misses", "0"], 2,
     "--max-misses 0: must be at least 1"),
    # comparisons
    ("compare_duplicate_rows", compare(results=GOOD_TABLE + GOOD_TABLE.splitlines()[1] + "\n"), 2,
     "line 3 repeats the coordinates of line 2 (case=4, plant=nominal): one row per run"),
    ("compare_truncated_row", compare(results=GOOD_TABLE + "4,1,compl\n"), 2,
     "r.csv: line 3 holds 3 values; the header names 12"),
    ("compare_tol_trailing_comma", compare("--tol", "J2=0.1,"), 2, "--tol '': expected J1..J9 or all"),
    ("compare_tol_twice", compare("--tol", "J2=0.1,J2=0.2"), 2, "J2 is given twice"),
    ("compare_tol_nan", compare("--tol", "J2=nan"), 2, "--tol 'J2=nan'"),
    ("compare_tol_negative", compare("--tol", "all=-1"), 2, "--tol 'all=-1'"),
    ("compare_tol_inf", compare("--tol", "J3=inf"), 2, "--tol 'J3=inf'"),
    ("compare_tol_name", compare("--tol", "J10=1"), 2, "expected J1..J9 or all"),
    ("compare_tol_without_value", compare("--tol", "J2"), 2, "expected J1..J9 or all"),
    ("compare_tol_text", compare("--tol", "J2=small"), 2, "expected J1..J9 or all"),
    ("compare_without_j_columns", compare(results="case,plant,status\n4,nominal,complete\n"), 2,
     "not a criteria table"),
    ("compare_baseline_without_j_columns", compare(baseline="case,plant\n4,nominal\n"), 2, "not a criteria table"),
    ("compare_baseline_missing_columns", compare(baseline="case,plant,J1,J2\n4,nominal,0,0.4\n"), 2,
     "missing criteria columns"),
    ("compare_empty_table", compare(results="case,plant,J1\n"), 2, "has no rows"),
    ("compare_missing_file", lambda tmp: ["compare", str(tmp / "none.csv"), str(tmp / "none.csv")], 2,
     "criteria table not found"),
    ("compare_binary", compare(results="\x00\x01\x02"), 2, "r.csv"),
    ("compare_given_a_scenario", lambda tmp: given("compare", SCENARIO_TEXT)(tmp) + [str(tmp / "f.yaml")], 2,
     "this is a scenario file, not a criteria table; a criteria table is the criteria.csv"),
    ("compare_given_a_folder_without_table", lambda tmp: ["compare", str(tmp), str(tmp)], 2,
     "a folder without criteria.csv, not a sweep folder"),
    ("compare_ragged_row", compare(results=GOOD_TABLE + "4,nominal,complete" + ",0" * 10 + "\n"), 2,
     "line 3 holds 13 values; the header names 12"),
    ("compare_select_unknown_column", compare("--select", "nonexistent=1"), 2,
     "--select nonexistent=1: neither table has a column 'nonexistent'"),
    ("compare_select_typo", compare("--select", "cse=4"), 2, "(did you mean 'case'?)"),
    ("compare_select_no_row", compare("--select", "case=9"), 2, "--select case=9: no row of"),
    ("compare_select_no_row_in_baseline", compare("--select", "case=1", results=GOOD_TABLE + GOOD_TABLE.replace(
        "\n4,", "\n1,").split("\n", 1)[1]), 2, "b.csv has case=1 (it has 4)"),
    ("compare_select_without_value", compare("--select", "case"), 2, "--select 'case': expected COLUMN=VALUE"),
    ("compare_select_without_column", compare("--select", "=4"), 2, "--select '=4': expected COLUMN=VALUE"),
    ("compare_j_nan", compare(results=GOOD_TABLE.replace(",0,0\n", ",0,nan\n")), 2, "J9 'nan' is not a number"),
    ("compare_j_text", compare(results=GOOD_TABLE.replace("complete,0,", "complete,abc,")), 2,
     "line 2 (case=4, plant=nominal): J1 'abc' is not a number"),
    ("compare_j_inf_in_baseline", compare(baseline=GOOD_TABLE.replace(",0,0\n", ",inf,0\n")), 2,
     "b.csv: line 2 (case=4, plant=nominal): J8 'inf' is not a number"),
    ("compare_j_two_cells", compare(results=GOOD_TABLE.replace(",0,0\n", ",x,y\n")), 2, "J8 'x', J9 'y' are not"),
    ("compare_j_many_rows", compare(results=GOOD_TABLE + "".join(f"{k},nominal,complete" + ",x" * 9 + "\n"
                                                               for k in range(10, 15))), 2, "and 3 more lines"),
    # SSP packages
    ("ssp_not_a_zip", lambda tmp: [(tmp / "p.ssp").write_text("x"), ["run", str(tmp / "p.ssp")]][1], 2,
     "not a readable SSP"),
    ("ssp_without_ssd", ssp({"x.txt": "x"}), 2, "not a readable SSP"),
    ("ssp_broken_xml", ssp({"SystemStructure.ssd": "<ssd:System"}), 2, "not a readable SSP"),
    ("ssp_without_system", ssp({"SystemStructure.ssd": SSD.format(body="")}), 2, "has no System"),
    ("ssp_missing_source", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(
        value='<ssv:Real value="1.0"/>'))}), 2, "is not in the package"),
    ("ssp_real_text", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(value='<ssv:Real value="abc"/>')),
                           "resources/p.fmu": "x"}), 2, "parameter 'mu': expected"),
    ("ssp_boolean_maybe", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(
        value='<ssv:Boolean value="maybe"/>')), "resources/p.fmu": "x"}), 2, "parameter 'mu': expected"),
    ("ssp_integer_fraction", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(
        value='<ssv:Integer value="1.5"/>')), "resources/p.fmu": "x"}), 2, "parameter 'mu': expected"),
    ("ssp_value_missing", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(value='<ssv:Real/>')),
                               "resources/p.fmu": "x"}), 2, "parameter 'mu': expected"),
    ("ssp_no_value_element", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(value="")),
                                  "resources/p.fmu": "x"}), 2, "parameter 'mu': expected"),
    ("ssp_junk_fmu", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(value='<ssv:Real value="1"/>')),
                          "resources/p.fmu": "junk"}), 2, "p.ssp: component 'plant': resources/p.fmu: not an FMU"),
    ("ssp_empty_zip_fmu", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(value='<ssv:Real value="1"/>')),
                               "resources/p.fmu": b"PK\x05\x06" + b"\0" * 18}), 2,
     "resources/p.fmu: not an FMU (no modelDescription.xml"),
    ("ssp_parameter_nan", ssp_with_fmu('<ssv:Real value="nan"/>'), 2, "parameter 'x0' is nan"),
    ("ssp_parameter_inf", ssp_with_fmu('<ssv:Real value="-inf"/>'), 2, "parameter 'x0' is -inf"),
    ("ssp_parameter_unknown", ssp_with_fmu('<ssv:Real value="1"/>', name="x00"), 2, "has no parameter 'x00'"),
    ("ssp_stop_time_text", ssp_with_fmu('<ssv:Real value="1"/>', stop="soon"), 2, "stopTime 'soon' is not a number"),
    ("ssp_stop_time_off_grid", ssp_with_fmu('<ssv:Real value="1"/>', stop="0.3"), 2, "not a multiple of tau"),
    ("ssp_annotation_not_json", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(
        value='<ssv:Real value="1"/>') + '<ssd:DefaultExperiment><ssd:Annotations><ssc:Annotation type="org.rths">{'
        '</ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>'), "resources/p.fmu": "x"}), 2,
     "is not a JSON object"),
    ("ssp_stop_time_negative", ssp_with_fmu('<ssv:Real value="1"/>', stop="-1"), 2, "stop_time: expected"),
    ("ssp_start_time_not_zero", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(
        value='<ssv:Real value="1"/>') + '<ssd:DefaultExperiment startTime="1" stopTime="2"/>'),
        "resources/p.fmu": "x"}), 2, "DefaultExperiment startTime 1: rths runs from t = 0"),
    ("ssp_stop_time_two_values", ssp({"SystemStructure.ssd": SSD.format(body=COMPONENT.format(
        value='<ssv:Real value="1"/>') + '<ssd:DefaultExperiment stopTime="-1"><ssd:Annotations><ssc:Annotation '
        'type="org.rths">{"stop_time": 0.25}</ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>'),
        "resources/p.fmu": "x"}), 2, "stopTime -1 disagrees with the org.rths annotation's stop_time 0.25"),
]
PERMISSIONS = [  # cases that need a folder this user cannot write
    ("out_unwritable_parent", lambda tmp: _read_only(tmp / "ro") or scenario()(tmp)[:-3] +
     ["--out", str(tmp / "ro" / "run"), "--quiet"], 2, "permission denied"),
    ("export_unwritable", lambda tmp: _read_only(tmp / "ro") or export("{tmp}/ro/x.ssp")(tmp), 2,
     "permission denied"),
]


def _read_only(folder):
    folder.mkdir()
    folder.chmod(0o555)


def _children() -> set[int]:
    """Processes whose parent is this one (a run's forked child, a pool worker)."""
    out = set()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == os.getpid():
                        out.add(int(entry))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _files(folder):
    return {p.relative_to(folder) for p in folder.rglob("*")}


def _check(tmp_path, build, code, phrase, capsys):
    folder = tmp_path / "dir with spaces ü"  # paths with spaces and non-ASCII characters throughout
    folder.mkdir()
    before_children = _children()
    argv = build(folder)
    before = _files(folder)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            got = main(argv)
        except SystemExit as e:  # argparse
            got = e.code
    err = capsys.readouterr().err
    assert got == code, (got, err)
    assert "Traceback" not in err
    assert [str(w.message) for w in caught] == []  # nothing printed before the message
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 3, err
    assert any(phrase in line for line in lines), err
    names = [a for a in argv if "/" in a or a.startswith("--")] + ["(usage: rths"]  # a usage error: the command
    assert all(any(n in line for n in names) for line in lines), err  # names the input (file or option)
    assert _files(folder) == before, "something was written"
    assert _children() <= before_children, "a process was left running"


@pytest.mark.parametrize("case, build, code, phrase", CASES, ids=[c[0] for c in CASES])
def test_bad_input(tmp_path, case, build, code, phrase, capsys):
    _check(tmp_path, build, code, phrase, capsys)


@pytest.mark.skipif(ROOT, reason="running as root: every folder is writable, the case cannot be made")
@pytest.mark.parametrize("case, build, code, phrase", PERMISSIONS, ids=[c[0] for c in PERMISSIONS])
def test_unwritable_outputs(tmp_path, case, build, code, phrase, capsys):
    _check(tmp_path, build, code, phrase, capsys)


def test_the_corpus_is_large_and_covers_every_family():
    assert len(CASES) >= 200
    families = {c[0].split("_")[0] for c in CASES}
    assert {"yaml", "tau", "stop", "fmu", "parameter", "record", "chirp", "noise", "kanai", "size", "connect",
            "log", "interlock", "output", "benchmark", "set", "out", "export", "sweep", "compare", "ssp"} <= families


SAMPLE = ["yaml_malformed", "yaml_bomb_parameter", "fmus_empty_one_line", "record_empty", "size_stop_1e9",
          "connect_algebraic_loop", "benchmark_plant_list", "set_unbalanced_bracket", "out_is_a_file",
          "sweep_plant_negative", "compare_tol_nan", "ssp_real_text"]


@pytest.mark.parametrize("case", SAMPLE)
def test_as_a_user_sees_it(tmp_path, case):
    """The same cases through a real `rths` process: exit code, one line on stderr, no traceback."""
    _, build, code, phrase = next(c for c in CASES if c[0] == case)
    argv = build(tmp_path)
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", *argv], capture_output=True, text=True,
                         cwd=REPO, timeout=120)
    assert out.returncode == code and "Traceback" not in out.stderr and phrase in out.stderr, out.stderr
    assert len(out.stderr.strip().splitlines()) <= 3, out.stderr


def test_extends_cycle(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(tmp_path / "a.yaml")],
                         capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 2 and "extends itself" in out.stderr and len(out.stderr.strip().splitlines()) == 1


def test_a_valid_run_in_a_path_with_spaces_and_non_ascii(tmp_path):
    folder = tmp_path / "Prüfstand 1"
    folder.mkdir()
    scenario_file = folder / "vdp ü.yaml"
    data = copy.deepcopy(BASE)
    data["stop_time"] = 0.5
    scenario_file.write_text(json.dumps(data), encoding="utf-8")
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario_file), "--out",
                          str(folder / "résultats"), "--quiet", "--no-plots"], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert json.loads((folder / "résultats" / "run.json").read_text())["status"] == "complete"


def test_the_reliability_page_gives_the_corpus_counts():
    """docs/reliability.md's table: the cases of each family (the comment lines that head them in CASES)."""
    import re
    source = Path(__file__).read_text()
    counts, family = {}, None
    for line in source[source.index("CASES = ["):source.index("PERMISSIONS = [")].splitlines():
        heading = re.match(r"    # (.*)", line)
        if heading:
            family = heading.group(1)
            counts[family] = 0
        elif re.match(r'    \("', line):
            counts[family] += 1
    assert sum(counts.values()) == len(CASES)
    doc = (REPO / "docs" / "reliability.md").read_text()
    assert f"a corpus of\n**{len(CASES)} cases** (and {len(PERMISSIONS)} more" in doc
    for family, n in counts.items():
        assert f"| {family} | {n} |" in doc, family
