"""The scenario schema: the JSON Schema generated from the loader's definitions, checked with the independent
``jsonschema`` package against every shipped scenario, the documentation's examples and a set of bad
documents (which the loader must refuse too); the committed schema and reference equal the generated ones."""

import copy
import json
import re

import jsonschema
import pytest
import yaml

from conftest import REPO
from orchestrator import schema
from orchestrator.cli import main
from orchestrator.runner import load_scenario as load
from orchestrator.scenario import ScenarioError
from orchestrator import yamlio
from orchestrator.yamlio import read_yaml

VALIDATOR = jsonschema.Draft202012Validator(schema.json_schema())
SCENARIOS = sorted((REPO / "scenarios").glob("*.yaml"))
VDP = read_yaml(REPO / "scenarios" / "van_der_pol.yaml")


def test_the_schema_is_a_valid_draft_2020_12_schema():
    jsonschema.Draft202012Validator.check_schema(schema.json_schema())


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.name for p in SCENARIOS])
def test_every_shipped_scenario_validates_as_written(path):
    errors = [e.message for e in VALIDATOR.iter_errors(yaml.safe_load(path.read_text()))]
    assert errors == []


def _yaml_blocks(text: str):
    return re.findall(r"```yaml[^\n]*\n(.*?)```", text, re.S)


def test_the_documentation_examples_validate():
    """Every YAML example in docs/ is a valid scenario document; the README's examples that are YAML too."""
    checked = 0
    for md in [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]:
        for block in _yaml_blocks(md.read_text()):
            try:
                document = yaml.load(block, Loader=yamlio._Loader)  # YAML 1.2 numbers, as the editors read them
            except yaml.YAMLError:
                assert md.name == "README.md", f"{md}: an example is not YAML"
                continue
            # a scenario (not a sweep, a CI job or a fragment of another file)
            if isinstance(document, dict) and "matrix" not in document and {"benchmark", "fmus"} & set(document):
                assert [e.message for e in VALIDATOR.iter_errors(document)] == [], (md, block)
                checked += 1
    assert checked >= 3


BAD = [  # a document, and the key the problem is at
    ({"tau": -1}, "tau"),
    ({"tau": "fast"}, "tau"),
    ({"stop_time": [1]}, "stop_time"),
    ({"fmuss": {}}, "fmuss"),
    ({"fmus": {"plant": {"model": "van_der_pol_plant", "rate": 0}}}, "fmus.plant.rate"),
    ({"fmus": {"plant": {"model": "van_der_pol_plant", "rate": 1.5}}}, "fmus.plant.rate"),
    ({"fmus": {"plant": {"model": 3}}}, "fmus.plant.model"),
    ({"fmus": {"plant": {"model": "x", "paramters": {}}}}, "fmus.plant.paramters"),
    ({"fmus": {"plant": {"model": "x", "parameters": {"M": [["a"]]}}}}, "fmus.plant.parameters.M"),
    ({"fmus": {"plant": {"model": "x", "step": 0}}}, "fmus.plant.step"),
    ({"fmus": {"plant": {"model": "x", "tolerance": -1e-6}}}, "fmus.plant.tolerance"),
    ({"excitations": {"g": {"type": "chirp", "f1": 1, "f2": 2, "T": "long"}}}, "excitations.g.T"),
    ({"excitations": {"g": {"type": "chirp", "f1": 1, "f2": 2, "T": 1, "phase": 0}}}, "excitations.g.phase"),
    ({"excitations": {"g": {"type": "white_noise", "power": 1, "seed": -1}}}, "excitations.g.seed"),
    ({"excitations": {"g": {"type": "kanai_tajimi", "omega_g": 0, "zeta_g": 0.3, "peak": 1, "duration": 5,
                            "seed": 1}}}, "excitations.g.omega_g"),
    ({"connections": [{"from": "a.y"}]}, "connections[0].to"),
    ({"connections": [{"from": "a.y", "to": "b.u", "coupling": "exactly"}]}, "connections[0].coupling"),
    ({"connections": [{"from": "a.y", "to": "b.u", "delay": "yes"}]}, "connections[0].delay"),
    ({"connections": [{"from": "a.y", "to": "b.u", "units": "SI"}]}, "connections[0].units"),
    ({"coupling_scheme": "newton"}, "coupling_scheme"),
    ({"algebraic_loops": {"iterations": 0, "tolerance": 1e-9}}, "algebraic_loops.iterations"),
    ({"log": {"every": 0}}, "log.every"),
    ({"log": {"signals": "plant.x"}}, "log.signals"),
    ({"evaluation": {"tracking": {"x": ["plant.x"]}}}, "evaluation.tracking.x"),
    ({"interlocks": [{"signal": "plant.x", "limit": 0}]}, "interlocks[0].limit"),
    ({"interlocks": [{"signal": "plant.x", "limit": 1, "action": "stop"}]}, "interlocks[0].action"),
    ({"output": {"format": "xlsx"}}, "output.format"),
    ({"output": {"precision": "float16"}}, "output.precision"),
    ({"benchmark": {"case": 9}}, "benchmark.case"),
    ({"benchmark": {"plant": [1]}}, "benchmark.plant"),
    ({"benchmark": {"plant": {"perturbation_seed": -3}}}, "benchmark.plant.perturbation_seed"),
    ({"benchmark": {"inner_rate": "2"}}, "benchmark.inner_rate"),
    ({"benchmark": {"noise_seeds": 4}}, "benchmark.noise_seeds"),
    ({"benchmark": {"damper_voltage": -1}}, "benchmark.damper_voltage"),
    ({"version": 3}, "version"),
]


@pytest.mark.parametrize("document, key", BAD, ids=[k for _, k in BAD])
def test_bad_documents_are_refused_by_the_json_schema_and_by_the_loader(document, key):
    assert list(VALIDATOR.iter_errors(document)), "the JSON Schema accepts it"
    with pytest.raises(ScenarioError, match=re.escape(f"{key}:")):
        load(dict(copy.deepcopy(VDP), **document))


def test_the_committed_schema_and_reference_are_the_generated_ones():
    for kind in ("scenario", "sweep"):
        for path in (REPO / "docs" / "reference" / f"{kind}.schema.json", REPO / "orchestrator" / f"{kind}.schema.json"):
            assert json.loads(path.read_text()) == schema.json_schema(kind), f"regenerate: rths schema {kind} > {path}"
    assert (REPO / "docs" / "reference" / "scenario.md").read_text() == schema.reference_markdown(), \
        "regenerate: python -m orchestrator.schema --markdown > docs/reference/scenario.md"


def test_the_reference_names_every_key_of_every_section():
    text = schema.reference_markdown()
    for key, kind in schema.SECTIONS.items():
        assert f"| `{key}` |" in text
        for sub in kind.children():
            assert f"| `{key}.{sub}" in text


SWEEPS = sorted((REPO / "scenarios" / "sweeps").glob("*.yaml"))


@pytest.mark.parametrize("path", SWEEPS, ids=[p.name for p in SWEEPS])
def test_every_shipped_sweep_validates_as_written(path):
    validator = jsonschema.Draft202012Validator(schema.json_schema("sweep"))
    assert [e.message for e in validator.iter_errors(yaml.safe_load(path.read_text()))] == []


def test_rths_schema_prints_it(capsys):
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == schema.json_schema()
    assert main(["schema", "sweep"]) == 0
    assert json.loads(capsys.readouterr().out) == schema.json_schema("sweep")
    assert main(["schema", "--markdown"]) == 0
    assert capsys.readouterr().out == schema.reference_markdown()


def test_versions(tmp_path):
    assert load(dict(copy.deepcopy(VDP), version=2)).data == load(copy.deepcopy(VDP)).data  # 1 and 2 read alike
    with pytest.raises(ScenarioError, match="version: 7 is newer than this rths reads"):
        load(dict(copy.deepcopy(VDP), version=7))
    with pytest.raises(ScenarioError, match="version: expected a positive integer"):
        load(dict(copy.deepcopy(VDP), version="two"))


def test_a_renamed_key_says_what_to_write(monkeypatch):
    """The renaming rule, on a rename of the current version (version 2 renames nothing of version 1)."""
    monkeypatch.setitem(schema.RENAMED, schema.VERSION, {"stop": "stop_time"})
    old = dict(copy.deepcopy(VDP), stop=1.0)
    assert load(old).data["stop_time"] == 1.0  # a version-1 file is read in the new names
    with pytest.raises(ScenarioError, match="stop: renamed to 'stop_time' in version 2: write stop_time"):
        load(dict(old, version=schema.VERSION))


def test_a_tau_override_reaches_the_sample_controllers_sample_time():
    """pi_p is discrete: its sample time is its exchange step, tau / inner_rate, whatever tau is."""
    default = REPO / "scenarios" / "default.yaml"
    for tau, rate in ((1 / 2048, 1), (1 / 2048, 2), (1 / 4096, 4)):
        scenario = load(default, ["benchmark.controller=pi_p", f"benchmark.inner_rate={rate}", f"tau={tau!r}",
                                  "stop_time=0.5"])
        assert scenario.system.fmus["controller"][1]["sample_time"] == tau / rate
        assert scenario.system.tau == tau


def test_the_agreed_keys_reach_the_system_and_the_connections():
    data = copy.deepcopy(VDP)
    data["connections"][6].update(delay=True, scale=2.0, offset=0.5, coupling="hold")  # a delayed value is held
    data.update(coupling_scheme="jacobi", algebraic_loops={"iterations": 3, "tolerance": 1e-9})
    data["fmus"]["plant"].update(tolerance=1e-6)
    scenario = load(data)
    c = scenario.system.connections[6]
    assert (c.delay, c.scale, c.offset) == (True, 2.0, 0.5)
    assert scenario.system.coupling_scheme == "jacobi"
    assert scenario.system.loop_solver == {"iterations": 3, "tolerance": 1e-9}
    assert scenario.system.tolerances == {"plant": 1e-6}
    assert scenario.wiring is not None and scenario.wiring.system is scenario.system  # built once, handed on


def test_a_default_stop_time_is_rounded_down_to_the_grid(tmp_path):
    """The excitation's own end need not lie on the grid (a record sampled at 50 Hz): the run ends at the last
    communication point before it, where an explicit stop_time off the grid is refused."""
    (tmp_path / "r.csv").write_text("t,a\n" + "".join(f"{k * 0.02:.2f},{k % 3}\n" for k in range(16)))
    data = {"fmus": {"structure": {"model": "reference_structure"}},
            "excitations": {"ground": {"type": "record", "file": str(tmp_path / "r.csv")}},
            "connections": [{"from": "ground", "to": "structure.a_g"}], "log": {"signals": ["structure.x[1]"]}}
    scenario = load(data)
    assert scenario.system.n_points == int(0.3 * 4096) + 1  # 0.3 s = 1228.8 steps
    with pytest.raises(ScenarioError, match=r"stop_time: 0.3 s is not a multiple of tau .* the nearest are "
                                            r"0.2998046875 and 0.300048828125"):
        load(dict(data, stop_time=0.3))


def test_yaml_merge_keys_give_the_keys_not_written_and_x_keys_hold_anchors(tmp_path):
    """`<<: *d` as YAML 1.1 defines it (the oracle: the same mapping written out); an x- key is dropped."""
    from orchestrator.yamlio import read_file
    f = tmp_path / "s.yaml"
    f.write_text("x-defaults: &d {controller: pi_p, case: 2, plant: 1}\nbenchmark: {<<: *d, case: 4}\n")
    assert read_file(f) == {"benchmark": {"controller": "pi_p", "case": 4, "plant": 1}}
    f.write_text("x-a: &a {case: 2}\nx-b: &b {plant: 1}\nbenchmark: {<<: [*a, *b], controller: smc}\n")
    assert read_file(f) == {"benchmark": {"case": 2, "plant": 1, "controller": "smc"}}
