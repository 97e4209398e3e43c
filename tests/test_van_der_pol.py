"""The seed method's Van der Pol example: the plant, the BLS + SMC controller, and the published outcome."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import REPO, TAU, piecewise_linear


def coefficients(t):
    return (40 + 4 * np.sin(2 * np.pi * t / 3 + np.pi / 4), 2 + 0.2 * np.sin(4 * np.pi * t / 3 - np.pi / 4),
            1 + 0.1 * np.sin(np.pi * t / 2 + np.pi / 6))


def test_van_der_pol_plant_against_solve_ivp(stepper):
    n = 4 * 4096
    t = np.arange(n) * TAU
    u, du = piecewise_linear(t, lambda t: 30 * np.sin(5 * t) + 10 * np.sin(17 * t))
    plant = stepper("van_der_pol_plant", {"x0": 0.01})
    out = plant.run({"u": (u, du)}, ["x", "v", "a", "alpha_v1", "alpha_v2", "b_v"], n)

    def rhs(tt, z):
        a1, a2, b = coefficients(tt)
        return [z[1], -a1 * z[0] - a2 * (z[0] ** 2 - 1) * z[1] + b * np.interp(tt, t, u)]

    ref = solve_ivp(rhs, (0, t[-1]), [0.01, 0.0], t_eval=t, rtol=1e-11, atol=1e-13, max_step=TAU)
    for k in (0, 1):
        assert np.max(np.abs(out[:, k] - ref.y[k])) < 1e-7 * np.max(np.abs(ref.y[k]))
    np.testing.assert_allclose(out[:, 3:].T, coefficients(t), rtol=1e-12)
    a1, a2, b = coefficients(t)
    np.testing.assert_allclose(out[:, 2], -a1 * out[:, 0] - a2 * (out[:, 0] ** 2 - 1) * out[:, 1] + b * u, rtol=1e-9,
                               atol=1e-9)


def test_van_der_pol_plant_output_derivatives_are_exact(stepper):
    """a' from the chain rule with the input derivative, against a central difference of a."""
    plant = stepper("van_der_pol_plant", {"x0": 0.02, "v0": 0.1})
    vr = {n: plant.vr[n].valueReference for n in ("x", "v", "a")}
    rates = []
    values = []
    for k in range(400):
        tk = k * TAU
        plant.set("u", 5 * np.sin(7 * tk), slope=35 * np.cos(7 * tk))
        values.append(plant.get("x", "v", "a"))
        rates.append(plant.slave.getRealOutputDerivatives(list(vr.values()), [1, 1, 1]))
        plant.step()
    values, rates = np.array(values), np.array(rates)
    central = (values[2:] - values[:-2]) / (2 * TAU)
    for k in range(3):
        assert np.max(np.abs(rates[1:-1, k] - central[:, k])) < 1e-4 * np.max(np.abs(central[:, k]))


def test_bls_forgetting_factor_uses_the_two_norm_of_the_gain():
    """theta = theta0 (1 - |P|_2 / k0), against numpy's eigenvalues of the FMU's P along a closed-loop run,
    for the three-parameter (original) and the two-parameter (reformed 2) estimator."""
    for name, n in (("van_der_pol_original", 3), ("van_der_pol_reformed2", 2)):
        gain = [f"controller.P[{i},{j}]" for i in range(1, n + 1) for j in range(1, n + 1)]
        _, signals = run(name, log=gain + ["controller.theta"], stop_time=2.0)
        P = np.stack([signals[g] for g in gain], axis=1).reshape(-1, n, n)
        assert np.array_equal(P, np.transpose(P, (0, 2, 1)))
        expected = 200 * np.maximum(0.0, 1 - np.linalg.eigvalsh(P)[:, -1] / 4000)
        # atol: the FMU's closed-form eigenvalue loses ~1e-11 of |P|_2 where P is near a multiple of I (the
        # first steps, now that the t = 0 inputs reach the FMU in initialisation mode): 200 * 1e-11 * 5
        np.testing.assert_allclose(signals["controller.theta"], expected, rtol=1e-9, atol=1e-8)
        assert 0 < np.median(expected) < 200  # the forgetting is active, not pinned at a bound


def test_bls_smc_refuses_an_input_gain_estimate_that_changes_sign(stepper, capfd):
    from fmpy.fmi1 import FMICallException
    c = stepper("bls_smc", {"control_plant": 0})
    c.set("a", 1e3)  # an acceleration the control cannot explain: the gain estimate is driven through zero
    c.set("x", 0.05)
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 3"):
        for _ in range(200):
            c.step()
    assert "has lost the sign of b_hat0 = 1 (the method needs a known sign)" in capfd.readouterr().out


def run(name, sets=(), log=(), stop_time=None):
    """Run a Van der Pol scenario; returns (run record with criteria, logged signals)."""
    from orchestrator.runner import load_scenario, run_scenario
    from orchestrator.scenario import read_yaml
    data = read_yaml(REPO / "scenarios" / f"{name}.yaml")
    data["log"]["signals"] += list(log)
    if stop_time:
        data["stop_time"] = stop_time
    scenario = load_scenario(data, sets)
    scenario.output["plots"] = False
    folder = REPO / "build" / "test-runs" / name
    record, criteria = run_scenario(scenario, out=folder)
    import pandas as pd
    frame = pd.read_parquet(folder / "timeseries.parquet")
    return dict(record, criteria=criteria), {k: frame[k].to_numpy() for k in frame.columns}


README_TRACKING = {"van_der_pol_original": (0.129, 0.322), "van_der_pol": (0.171, 0.321),
                   "van_der_pol_reformed2": (0.334, 0.733)}  # peak errors in %: displacement, velocity


@pytest.mark.parametrize("name", ["van_der_pol_original", "van_der_pol", "van_der_pol_reformed2"])
def test_van_der_pol_example_tracks_below_one_percent(name):
    """The seed paper's claim: all three control plants track with peak errors below 1 % (displacement, velocity)."""
    record, _ = run(name)
    assert record["status"] == "complete"
    errors = record["criteria"]["tracking"]
    assert 0 < errors["displacement"] < 1.0 and 0 < errors["velocity"] < 1.0, errors
    stated = README_TRACKING[name]  # the README's table, to the digits it states
    assert errors["displacement"] == pytest.approx(stated[0], abs=5e-4) and \
        errors["velocity"] == pytest.approx(stated[1], abs=5e-4), (errors, stated)


def test_original_plant_estimates_converge_to_a_constant_plant():
    """The original control plant has the true structure: with constant coefficients the estimates converge
    to them. Exchanging at tau/8 (the controller's u meets the plant's u within the step); at tau the
    coupling error of u within a step biases them (alpha_hat1 about 34 instead of 40, measured)."""
    tau = 1.0 / 32768
    sets = ["fmus.plant.parameters.alpha1_amplitude=0", "fmus.plant.parameters.alpha2_amplitude=0",
            "fmus.plant.parameters.b_amplitude=0", "fmus.controller.parameters.alpha_hat0=[30, 1]",
            "fmus.controller.parameters.b_hat0=1.5", f"tau={tau}", f"fmus.plant.parameters.hMax={tau}",
            f"fmus.controller.parameters.hMax={tau}"]
    _, signals = run("van_der_pol_original", sets, log=["controller.b_hat"])
    late = signals["time"] > 6
    # README: alpha_hat1 within 0.3 % of 40 (measured 0.28 %); the others within 1 % (measured 0.44 % for alpha_hat2)
    for name, truth, within in (("alpha_hat1", 40.0, 0.003), ("alpha_hat2", 2.0, 0.01), ("b_hat", 1.0, 0.01)):
        assert abs(np.median(signals[f"controller.{name}"][late]) - truth) < within * truth, name


def test_at_tau_the_coupling_error_biases_the_original_plants_estimate():
    """README: 'the original plant's alpha_hat1 settles near 34 instead of 40 when the two exchange at tau'."""
    sets = ["fmus.plant.parameters.alpha1_amplitude=0", "fmus.plant.parameters.alpha2_amplitude=0",
            "fmus.plant.parameters.b_amplitude=0", "fmus.controller.parameters.alpha_hat0=[30, 1]",
            "fmus.controller.parameters.b_hat0=1.5"]
    _, signals = run("van_der_pol_original", sets)
    settled = np.median(signals["controller.alpha_hat1"][signals["time"] > 6])
    print("alpha_hat1 at tau:", settled)
    assert settled == pytest.approx(34.0, abs=0.5)  # "near 34": to the digits stated
