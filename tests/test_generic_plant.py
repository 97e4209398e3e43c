"""The generic plant against scipy: lsim of the same linear actuator loop, fed the delayed command."""

import numpy as np
import pytest
import scipy.signal as sig
from fmpy.fmi1 import FMICallException

from conftest import TAU, piecewise_linear

QUIET = {"noise_power_x": 0.0, "noise_power_F": 0.0}
M, K, C = 29.13, 1.19e6, 114.22


def command(t):
    return 1e-3 * (np.sin(2 * np.pi * 3 * t) + 0.5 * np.sin(2 * np.pi * 17 * t)) * np.minimum(t / 0.1, 1.0)


def oracle(frequency, damping, delay, n, hold):
    """x, F of x'' = w^2 (y(t - delay) - x) - 2 zeta w x' on a grid 16 times finer than tau."""
    w = 2 * np.pi * frequency
    system = sig.StateSpace([[0, 1], [-w * w, -2 * damping * w]], [[0], [w * w]], np.eye(2), [[0], [0]])
    fine = np.arange((n - 1) * 16 + 1) * TAU / 16
    grid = np.arange(n) * TAU
    y = command(grid)
    held = y[np.minimum((fine / TAU + 1e-9).astype(int), n - 1)] if hold else np.interp(fine - delay, grid, y, left=0.0)
    _, _, states = sig.lsim(system, held, fine, interp=not hold)
    x, v = states[::16, 0], states[::16, 1]
    acc = w * w * (held[::16] - x) - 2 * damping * w * v
    return x, M * acc + C * v + K * x


@pytest.mark.parametrize("frequency, damping, delay", [(20.0, 0.7, 3.3e-3), (40.0, 0.3, 5e-3), (60.0, 1.0, 1e-3)])
def test_generic_plant_follows_the_delayed_command_as_lsim(stepper, frequency, damping, delay):
    n = 4096
    t = np.arange(n) * TAU
    plant = stepper("generic_plant", dict(QUIET, frequency=frequency, damping=damping, delay=delay, m_e=M, k_e=K, c_e=C))
    out = plant.run({"y_gc": piecewise_linear(t, command)}, ["x_m", "F_m"], n)
    x, force = oracle(frequency, damping, delay, n, hold=False)
    assert np.max(np.abs(out[:, 0] - x)) < 2e-3 * np.max(np.abs(x))
    assert np.max(np.abs(out[:, 1] - force)) < 2e-3 * np.max(np.abs(force))


def test_without_delay_the_command_is_held_over_each_step(stepper):
    n = 4096
    t = np.arange(n) * TAU
    plant = stepper("generic_plant", dict(QUIET, frequency=30.0, damping=0.7, delay=0.0))
    out = plant.run({"y_gc": piecewise_linear(t, command)}, ["x_m", "y_gc_applied"], n)
    x, _ = oracle(30.0, 0.7, 0.0, n, hold=True)
    assert np.max(np.abs(out[:, 0] - x)) < 1e-3 * np.max(np.abs(x))
    assert out[:, 1] == pytest.approx(command(t), abs=1e-15)  # no delay: the input set at t_k acts from t_k


def test_generic_plant_noise_levels(stepper):
    n = 20000
    plant = stepper("generic_plant", {"noise_seed_x": 3, "noise_seed_F": 4})
    out = plant.run({}, ["x_m", "F_m"], n)
    assert np.std(out[:, 0]) == pytest.approx(np.sqrt(6.25e-14 / TAU), rel=0.03)
    assert np.std(out[:, 1]) == pytest.approx(np.sqrt(1.16e-3 / TAU), rel=0.03)
    assert abs(np.corrcoef(out[:, 0], out[:, 1])[0, 1]) < 0.03  # independent streams


def test_a_delay_longer_than_the_buffer_fails_the_step(stepper, capfd):
    plant = stepper("generic_plant", dict(QUIET, delay=3.0))
    with pytest.raises(FMICallException, match="fmi2DoStep failed"):
        for _ in range(8200):
            plant.step()
    assert "delay 3 s is longer than the command buffer" in capfd.readouterr().out
