"""The project needs nothing beside it: benchmark data are package data, FMUs go to a cache keyed by their
sources, built-in scenarios are found by name, and a wheel installed in a fresh venv runs on its own."""

import json
import os
import signal
import subprocess
import sys
import tomllib
import venv

import numpy as np
import pytest
from scipy.linalg import eigh

from conftest import REPO
from orchestrator.benchmark.building_cases import BUILDING_CASES
from orchestrator.benchmark.expand import PACKAGE_DATA, expand
from orchestrator.excitation import read_record

RECORDS = {"elcentro": (0.02, 2060), "kobe": (0.01, 5095), "morgan": (0.005, 7995)}  # data/README.md


def test_the_package_data_are_inside_the_package_and_not_beside_the_repository():
    assert PACKAGE_DATA.is_relative_to(REPO / "orchestrator")
    for name in RECORDS:
        entry = expand({"excitation": name})["excitations"]["ground"]
        assert entry["file"] == str(PACKAGE_DATA / "ground_motions" / f"{name}.csv") and entry["scale"] == 0.4


@pytest.mark.parametrize("name", RECORDS)
def test_the_records_are_as_their_readme_describes(name):
    dt, samples = RECORDS[name]
    t, a = read_record(PACKAGE_DATA / "ground_motions" / f"{name}.csv")
    assert len(t) == samples and np.allclose(np.diff(t), dt, rtol=0, atol=1e-12)
    assert t[-1] == pytest.approx(dt * (samples - 1)) and np.all(a[t < 5.0 - 1e-9] == 0.0)


@pytest.mark.parametrize("case, mass, zeta", [(1, 1000, 0.05), (2, 1100, 0.04), (3, 1300, 0.03), (4, 1000, 0.03)])
def test_the_building_cases_have_the_documented_mass_and_modal_damping(case, mass, zeta):
    """Oracle: C's modal damping ratios from scipy's generalised eigenproblem of (K, M); C is classical (diagonal
    in the modes), its ratios are the stated ones to 1e-3 (the source built C from rounded frequencies)."""
    M, K, C = (np.array(BUILDING_CASES[case][k]) for k in "MKC")
    assert np.array_equal(M, mass * np.eye(3)) and np.array_equal(K, np.array(BUILDING_CASES[1]["K"]))
    omega2, modes = eigh(K, M)
    modal_c = modes.T @ C @ modes
    assert np.allclose(modal_c - np.diag(np.diag(modal_c)), 0, atol=1e-12 * np.abs(modal_c).max())
    assert np.allclose(np.diag(modal_c) / (2 * np.sqrt(omega2)), zeta, rtol=1e-3)
    stored = json.loads((PACKAGE_DATA / "building_cases" / f"case{case}.json").read_text())
    assert stored["zetas"] == [zeta] * 3


def test_rths_data_dir_adds_the_users_own_records_and_keeps_the_built_in_ones(tmp_path, monkeypatch):
    (tmp_path / "ground_motions").mkdir()
    (tmp_path / "ground_motions" / "lab_quake.csv").write_text("time_s,accel_m_s2\n0,0\n0.01,1\n0.02,0\n")
    monkeypatch.setenv("RTHS_DATA_DIR", str(tmp_path))
    assert expand({"excitation": "lab_quake"})["excitations"]["ground"]["file"] == \
        str(tmp_path / "ground_motions" / "lab_quake.csv")
    assert expand({"excitation": "kobe"})["excitations"]["ground"]["file"] == str(PACKAGE_DATA / "ground_motions" / "kobe.csv")


def test_every_packaged_scenario_loads_from_elsewhere_with_nothing_beside_the_repository(tmp_path, monkeypatch):
    """From another folder, with RTHS_DATA_DIR pointing at an empty one: every scenario in scenarios/ loads."""
    from orchestrator.runner import load_scenario
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RTHS_DATA_DIR", str(tmp_path))
    for path in sorted((REPO / "scenarios").glob("*.yaml")):
        scenario = load_scenario(path, ["stop_time=0.009765625"])
        assert scenario.system.n_points == 41, path


def test_the_wheel_lists_every_package_of_the_checkout():
    """pyproject.toml names the packages (so that models/ and scenarios/ can be mapped in): none is missing."""
    from setuptools import find_namespace_packages
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {p for p in find_namespace_packages(str(REPO), include=["orchestrator*", "fmus*"]) if "__pycache__" not in p}
    assert found - {"orchestrator.benchmark.data", "orchestrator.benchmark.data.ground_motions",
                    "orchestrator.benchmark.data.building_cases"} <= listed


def test_fmus_are_cached_per_source_fingerprint(tmp_path, monkeypatch):
    """Two versions of a model's sources get two cache folders; the same sources find the FMU already built."""
    import shutil

    from fmus.build import build_model, cache_dir, fmu_path
    from fmus.model import MODELS_DIR, load_model
    monkeypatch.setenv("RTHS_FMU_CACHE", str(tmp_path / "cache"))
    original = fmu_path("signal_table")
    assert original.parent.parent == cache_dir() == tmp_path / "cache" and original.name == "signal_table.fmu"
    changed = tmp_path / "signal_table"
    shutil.copytree(MODELS_DIR / "signal_table", changed)
    with open(changed / "model.c", "a") as f:
        f.write("\n/* another version */\n")
    other, rebuilt, _ = build_model(load_model(changed))
    assert rebuilt and other != original and original.is_file() and other.is_file()
    assert fmu_path("signal_table") == original and build_model(load_model(changed))[1] is False


def rths(*args, cwd, env=None, python=sys.executable):
    return subprocess.run([str(python), "-m", "orchestrator.cli", *args], capture_output=True, text=True, cwd=cwd,
                          env=env)


def test_built_in_scenarios_run_by_name_from_any_folder(tmp_path):
    (tmp_path / "default").mkdir()  # a folder of that name (e.g. results) does not hide the built-in scenario
    out = rths("run", "default", "--set", "stop_time=0.0625", "--out", str(tmp_path / "run"), "--quiet", "--no-plots",
               cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert json.loads((tmp_path / "run" / "run.json").read_text())["scenario"]["provenance"]["benchmark"]["case"] == 4
    listing = rths("scenarios", cwd=tmp_path)
    assert "elcentro_case4_damaged" in listing.stdout and "sweeps/ci" in listing.stdout
    copied = rths("scenarios", "--copy", str(tmp_path / "mine"), cwd=tmp_path)
    assert copied.returncode == 0 and (tmp_path / "mine" / "sweeps" / "ci.yaml").is_file()
    again = rths("scenarios", "--copy", str(tmp_path / "mine"), cwd=tmp_path)
    assert again.returncode == 2 and "exists" in again.stderr


def test_a_reader_that_leaves_early_ends_the_listing_quietly(tmp_path):
    """`rths scenarios | head -1`: stdout closed before rths writes: ended as by SIGPIPE, nothing on stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "scenarios"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, cwd=tmp_path)
    proc.stdout.close()
    assert proc.wait(timeout=60) == 128 + signal.SIGPIPE and proc.stderr.read() == b""


SMALL_SWEEP = """description: two short El Centro runs
benchmark: {controller: adaptive_smc, excitation: elcentro, structure: damaged_with_damper, case: 4}
scenario: {stop_time: 6.0}
matrix: {configuration: [paper, paper_calibrated]}
"""


@pytest.mark.slow
def test_a_wheel_in_a_fresh_venv_runs_the_scenarios_and_sweeps_local_and_on_dask(tmp_path):
    """pip wheel . ; a fresh venv outside the checkout; the installed rths runs as the checkout does: the same
    criteria, bit for bit (its FMUs built from the wheel's own sources into a fresh cache); every built-in
    scenario runs; the CI sweep matches the project's stored results."""
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(REPO), "--no-deps", "-q", "-w", str(tmp_path / "dist")],
                   check=True, capture_output=True)
    wheel = next((tmp_path / "dist").glob("rths-*.whl"))
    venv.create(tmp_path / "venv", with_pip=True)
    python = tmp_path / "venv" / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)], check=True, capture_output=True)
    work = tmp_path / "work"
    work.mkdir()
    env = {**os.environ, "RTHS_FMU_CACHE": str(tmp_path / "fmu-cache"), "RTHS_DATA_DIR": str(work)}
    (work / "small.yaml").write_text(SMALL_SWEEP)
    runs = {"default": ["run", "scenarios/default.yaml", "--set", "stop_time=2"],  # the README's command
            "elcentro": ["run", "elcentro_case4_damaged", "--set", "stop_time=8"]}
    for name, args in runs.items():
        installed = rths(*args, "--out", str(work / name), "--quiet", "--no-plots", cwd=work, env=env, python=python)
        assert installed.returncode == 0, installed.stderr
        checkout = rths(*args, "--out", str(tmp_path / "checkout" / name), "--quiet", "--no-plots", cwd=REPO)
        assert checkout.returncode == 0, checkout.stderr
        assert (work / name / "criteria.json").read_text() == (tmp_path / "checkout" / name / "criteria.json").read_text()
        assert str(tmp_path / "fmu-cache") in (work / name / "run.json").read_text()
    for executor in ("local", "dask"):
        swept = rths("sweep", "small.yaml", "--out", executor, "--jobs", "2", "--executor", executor, "--quiet",
                     cwd=work, env=env, python=python)
        assert swept.returncode == 0, swept.stderr
    assert (work / "local" / "criteria.csv").read_text() == (work / "dask" / "criteria.csv").read_text()
    for path in sorted((REPO / "scenarios").glob("*.yaml")):
        short = rths("run", path.stem, "--set", "stop_time=0.5", "--out", f"every/{path.stem}", "--quiet", "--no-plots",
                     cwd=work, env=env, python=python)
        assert short.returncode == 0, (path.stem, short.stderr)
    ci = rths("sweep", "sweeps/ci", "--out", "ci", "--jobs", "2", "--quiet", cwd=work, env=env, python=python)
    assert ci.returncode == 0, ci.stderr
    compared = rths("compare", "ci", "baselines/project_ci", "--tol", "all=0.01", cwd=work, env=env, python=python)
    assert compared.returncode == 0, compared.stdout + compared.stderr
    assert "site-packages" in subprocess.run([str(python), "-c", "import orchestrator; print(orchestrator.__file__)"],
                                             capture_output=True, text=True, cwd=work).stdout
