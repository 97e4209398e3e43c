"""An importer rebuilds every FMU from its sources/ (fmpy's CMake build, as FMPy's GUI does) and the rebuilt
binary reproduces the model's reference result."""

import shutil
import zipfile

import numpy as np
import pytest

from fmus.build import builtin_names
from fmus.model import find_model
from orchestrator.reference_results import experiment_path, read_reference, run_experiment


@pytest.mark.parametrize("name", builtin_names())
def test_fmu_rebuilt_from_its_sources_reproduces_the_reference(built, name, tmp_path):
    if not shutil.which("cmake"):
        pytest.skip("cmake not found (pip install cmake): fmpy builds sources/ with CMake")
    from fmpy import extract
    from fmpy.build import build_platform_binary
    unzipped = tmp_path / "unzipped"
    extract(str(built[name]), str(unzipped))
    shutil.rmtree(unzipped / "binaries")
    build_platform_binary(unzipped, build_dir=None)
    rebuilt = tmp_path / f"{name}.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for f in sorted(unzipped.rglob("*")):
            z.write(f, f.relative_to(unzipped).as_posix())
    model = find_model(name)
    if not experiment_path(model).exists():  # the rig bridge: no model, so no reference; it must validate
        from fmpy.validation import validate_fmu
        assert validate_fmu(str(rebuilt)) == []
        return
    stored, now = read_reference(model), run_experiment(model, fmu=rebuilt)
    for column in list(stored)[1:]:
        scale = np.max(np.abs(stored[column])) or 1.0
        assert np.max(np.abs(now[column] - stored[column])) <= 1e-7 * scale, column
