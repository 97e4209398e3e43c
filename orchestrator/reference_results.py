"""Reference results: each model's ``experiment.yaml`` (a small scenario) and the ``reference.csv`` it gives.

As in the Modelica Reference-FMUs, every model folder carries a reference result for regression. The
experiment is an ordinary scenario, run by the orchestrator; every Real output of the model under test (the FMU
entry named like the model) is recorded every ``EVERY`` steps. ``rths fmus reference`` regenerates the files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmus.model import Model

EVERY = 16  # 256 rows per simulated second: small files, every dynamic still visible


def experiment_path(model: Model) -> Path:
    return model.folder / "experiment.yaml"


def reference_path(model: Model) -> Path:
    return model.folder / "reference.csv"


def run_experiment(model: Model, fmu: Path | None = None) -> dict[str, np.ndarray]:
    """time and every Real output of the model, sampled every EVERY steps of the experiment (with the
    built-in FMU, or the given .fmu file in its place)."""
    from .master import run
    from .runner import load_scenario
    from .yamlio import read_yaml
    data = read_yaml(experiment_path(model))
    outputs = [v.name for v in model.variables if v.causality == "output" and v.type == "Real"]
    data["log"] = {"signals": [f"{model.name}.{name}" for name in outputs]}
    if fmu is not None:
        entry = data["fmus"][model.name]
        entry["fmu"] = str(Path(fmu).resolve())
        del entry["model"]
    scenario = load_scenario(data)
    scenario.system.log_every = EVERY
    result = run(scenario.system)
    if result.status != "complete":
        raise RuntimeError(f"{experiment_path(model)}: {result.reason}")
    return {"time": result.time, **{name: result.signals[f"{model.name}.{name}"] for name in outputs}}


def write_reference(model: Model) -> Path:
    import pandas as pd
    path = reference_path(model)
    pd.DataFrame(run_experiment(model)).to_csv(path, index=False, float_format="%.17g")
    return path


def read_reference(model: Model) -> dict[str, np.ndarray]:
    import pandas as pd
    frame = pd.read_csv(reference_path(model))
    return {k: frame[k].to_numpy() for k in frame.columns}
