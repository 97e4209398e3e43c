"""Regression: every model's experiment.yaml still gives its stored reference.csv (rths fmus reference)."""

import numpy as np
import pytest

from fmus.build import builtin_names
from fmus.model import find_model
from orchestrator.reference_results import experiment_path, read_reference, run_experiment

WITH_EXPERIMENT = [n for n in builtin_names() if experiment_path(find_model(n)).exists()]


def test_every_model_but_the_rig_bridge_has_a_reference_experiment():
    # no fixed experiment: the bridge needs a rig, the signal table the table an export writes into it
    assert set(builtin_names()) - set(WITH_EXPERIMENT) == {"rig_bridge", "signal_table"}


@pytest.mark.parametrize("name", WITH_EXPERIMENT)
def test_model_reproduces_its_reference_result(name):
    model = find_model(name)
    stored, now = read_reference(model), run_experiment(model)
    assert list(stored) == list(now), "outputs changed: regenerate with `rths fmus reference`"
    np.testing.assert_array_equal(stored["time"], now["time"])
    for column in list(stored)[1:]:
        scale = np.max(np.abs(stored[column])) or 1.0
        # another compiler or libm may round differently; the dynamics must not change
        assert np.max(np.abs(now[column] - stored[column])) <= 1e-7 * scale, column
