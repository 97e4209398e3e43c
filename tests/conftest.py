"""Shared fixtures: built FMUs, the benchmark data folder (package data: always there), and a small stepper
for one FMU."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.build import builtin_names, fmu_path
from orchestrator.benchmark.expand import PACKAGE_DATA

TAU = 1.0 / 4096.0
REPO = Path(__file__).resolve().parents[1]
DATA = PACKAGE_DATA
# the stop rule of a paced run under test for something other than real time: a loaded machine's stalls
# (a test suite on 2 cores) must not stop it
TOLERANT_PACING = ["--max-misses", "100000000", "--max-lateness", "1000"]


def export_python_fmu(tool: str, script: Path, out: Path) -> Path:
    """A Python model exported by pythonfmu or pythonfmu3, another tool's FMU (skipped where the tool is not
    installed); run as this interpreter's module, so an environment that is not activated works too."""
    import subprocess
    import sys
    pytest.importorskip(tool, reason=f"{tool} is not installed (pip install {tool})")
    subprocess.run([sys.executable, "-m", tool, "build", "-f", str(script), "-d", str(out)], check=True,
                   capture_output=True)
    return out / f"{Path(script).stem}.fmu"


def load_script(relative: str):
    """A script of the repository that is not a package module (benchmarks/report.py, docs/generate.py)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(Path(relative).stem, REPO / relative)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def built():
    """name -> path of every built-in FMU (built once per session, rebuilt only when stale)."""
    return {name: fmu_path(name) for name in builtin_names()}


class Stepper:
    """Drives one FMU through fmpy: parameters, inputs with optional slopes, doStep, outputs by name."""

    def __init__(self, path, parameters=None, name="instance"):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v for v in self.md.modelVariables}
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(str(path)),
                               modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.slave.instantiate()
        self.slave.setupExperiment(startTime=0.0)
        for key, value in (parameters or {}).items():
            self.set(key, value)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.t = 0.0

    def set(self, name, value, slope=None):
        v = self.vr[name]
        if v.type == "Real":
            self.slave.setReal([v.valueReference], [float(value)])
            if slope is not None:
                self.slave.setRealInputDerivatives([v.valueReference], [1], [float(slope)])
        elif v.type == "Integer":
            self.slave.setInteger([v.valueReference], [int(value)])
        else:
            self.slave.setBoolean([v.valueReference], [bool(value)])

    def get(self, *names):
        vals = []
        for n in names:
            v = self.vr[n]
            getter = {"Real": self.slave.getReal, "Integer": self.slave.getInteger,
                      "Boolean": self.slave.getBoolean}[v.type]
            vals.append(getter([v.valueReference])[0])
        return vals if len(vals) > 1 else vals[0]

    def step(self, h=TAU):
        self.slave.doStep(self.t, h)
        self.t += h

    def run(self, inputs: dict, outputs: list[str], n: int, h=TAU):
        """inputs: name -> (values[n], slopes[n] or None); returns outputs sampled at t_k, k = 0..n-1."""
        out = np.empty((n, len(outputs)))
        for k in range(n):
            for name, (values, slopes) in inputs.items():
                self.set(name, values[k], None if slopes is None else slopes[k])
            out[k] = self.get(*outputs) if len(outputs) > 1 else [self.get(*outputs)]
            if k < n - 1:
                self.step(h)
        return out

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


@pytest.fixture
def stepper(built):
    made = []

    def make(name, parameters=None, instance="instance"):
        s = Stepper(built[name], parameters, instance)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def case_matrices(n=4):
    from orchestrator.benchmark.building_cases import BUILDING_CASES
    return (np.array(BUILDING_CASES[n][k]) for k in "MKC")


def piecewise_linear(t, values_fn):
    """values at t_k and the exact slope of the segment to t_k+1 (what the master passes)."""
    v = values_fn(t)
    slopes = np.append(np.diff(v) / np.diff(t), 0.0)
    return v, slopes
