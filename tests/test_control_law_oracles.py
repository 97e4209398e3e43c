"""Whole-model oracles: numpy re-derivations of adaptive_smc and bls_smc from the equations in their readmes,
integrated with the FMU's own fixed-step scheme (classical RK4 at tau, inputs linear over each step as the
master passes them), and the reference structure with MR damper and damage against scipy's solve_ivp.

Each FMU is driven through fmpy with a known input history; its outputs and internal estimates are compared
over the whole trajectory. Why the tolerances:
- the controllers: the oracle integrates the same ODE with the same scheme and the same input interpolation,
  but is written independently (other state realisations of the phase lead and the command filter, P and
  Psi_hat of the BLS recovered by numpy's solve and eigvalsh, the matrices as numpy products), so the two can
  differ only by rounding, amplified along the trajectory: 1e-9 of each signal's peak (measured: at most 5e-11).
- the reference structure: solve_ivp (DOP853, rtol 1e-10) gives the continuous solution; RK4 at tau on
  this structure (highest mode 38 Hz in case 4, h omega = 0.06) has a relative error of order
  (h omega)^4 / 120 per radian of motion (measured: at most 3e-7 of the peak); 1e-6 of the peak holds with
  margin, far below any modelling error (a wrong damper sign or a damage that did not switch moves the
  response by percent).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import TAU, case_matrices, piecewise_linear

N = 4096  # one second of communication steps


def rk4_drive(rhs, outputs, state, inputs, n, h=TAU, after_step=None):
    """Step ``state`` from t_0 over n - 1 steps of RK4 with each input linear over the step (value, slope set at
    t_k); returns outputs(t_k, state, inputs at t_k) for k = 0..n-1, as conftest.Stepper.run samples the FMU."""
    names = list(inputs)
    values = np.array([inputs[k][0] for k in names])
    slopes = np.array([inputs[k][1] for k in names])
    out = []
    for k in range(n):
        at = lambda dt: dict(zip(names, values[:, k] + dt * slopes[:, k]))  # noqa: E731
        out.append(outputs(state, at(0.0)))
        if k == n - 1:
            break
        k1 = rhs(state, at(0.0))
        k2 = rhs(state + 0.5 * h * k1, at(0.5 * h))
        k3 = rhs(state + 0.5 * h * k2, at(0.5 * h))
        k4 = rhs(state + h * k3, at(h))
        state = state + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if after_step is not None:
            state = after_step(state)
    return {name: np.array([o[name] for o in out]) for name in out[0]}


def sat(E, Phi):
    """sat(E/Phi): sign(E) where |E| >= Phi (sign(0) = 0), E/Phi otherwise (the readmes' definition)."""
    return np.sign(E) if abs(E) >= Phi else E / Phi


def designated_and_measured(t):
    """A designated motion with exact derivatives and a measurement that lags, misses a little and is noisy."""
    w1, w2 = 2 * np.pi * 1.3, 2 * np.pi * 4.1
    x_d = 4e-3 * np.sin(w1 * t) + 1e-3 * np.sin(w2 * t)
    v_d = 4e-3 * w1 * np.cos(w1 * t) + 1e-3 * w2 * np.cos(w2 * t)
    a_d = -4e-3 * w1**2 * np.sin(w1 * t) - 1e-3 * w2**2 * np.sin(w2 * t)
    lag = 3e-3
    x_m = 0.97 * (4e-3 * np.sin(w1 * (t - lag)) + 1e-3 * np.sin(w2 * (t - lag)))
    x_m += 2e-6 * np.random.default_rng(7).standard_normal(t.size)
    return x_d, v_d, a_d, x_m


def inputs_of(t, **signals):
    """name -> (values, slopes): exact slopes for the designated motion (`exact` coupling), the segment slope
    for the measurement (`extrapolate`, the slope of the last two values, is the segment's in a replay)."""
    derivative = {"x_d": "v_d", "v_d": "a_d"}
    out = {}
    for name, values in signals.items():
        if name in derivative and derivative[name] in signals:
            out[name] = (values, signals[derivative[name]])
        else:
            out[name] = piecewise_linear(t, lambda _: values)
    return out


def drive_fmu(stepper, name, parameters, inputs, outputs, n=N):
    fmu = stepper(name, parameters)
    got = fmu.run(inputs, outputs, n)
    return fmu, {o: got[:, i] for i, o in enumerate(outputs)}


def assert_trajectories_agree(fmu_out, oracle_out, rel):
    worst = max(np.max(np.abs(fmu_out[n] - e)) / max(np.max(np.abs(e)), 1e-300) for n, e in oracle_out.items())
    print(f"largest |FMU - oracle| / peak: {worst:.2e}")
    for name, expected in oracle_out.items():
        peak = np.max(np.abs(expected))
        assert peak > 0 or np.all(fmu_out[name] == 0), name
        error = np.max(np.abs(fmu_out[name] - expected))
        assert error <= rel * peak, f"{name}: max |FMU - oracle| = {error:.3g}, {error / peak:.2e} of the peak"


# ---- adaptive_smc ------------------------------------------------------------------------------------------

def adaptive_smc_oracle(p):
    """The readme's equations; state = [w_x, w_v, w_a (phase lead), z_cmd (command filter), F x_m, (F x_m)',
    F u, (F u)', Psi_hat (2), P (4), x_hat, v_hat, P_k (4), Phi]."""
    tau, d1, d2, d3 = p["tau_lead"], p["d1"], p["d2"], p["d3"]
    z1, z2, lam, lam1, eta = p["z1"], p["z2"], p["lambda"], p["lambda1"], p["eta"]
    alpha_bar = np.array([p["alpha_bar[1]"], p["alpha_bar[2]"]])
    s = z1 if p["regressor_scaling"] else 1.0
    Q, R_k = np.diag([p["Q_k[1]"], p["Q_k[2]"]]), p["R_k"]
    C = np.array([[1.0, 0.0]])

    def unpack(x):
        return (x[0:3], x[3], x[4:6], x[6:8], x[8:10], x[10:14].reshape(2, 2), x[14:16], x[16:20].reshape(2, 2),
                x[20])

    def law(x, i):
        lead, z_cmd, fx, fu, Psi, P, xv, Pk, Phi = unpack(x)
        # phase lead H(s) = (2 tau s + 1)/(tau s + 1) = 2 - 1/(tau s + 1): 2 r - (low-passed r)
        x_dc, v_dc, a_dc = 2 * np.array([i["x_d"], i["v_d"], i["a_d"]]) - lead
        alpha_hat = Psi + np.array([z1, z2])
        E = (xv[1] - v_dc) + lam * (xv[0] - x_dc)
        u_hat = alpha_hat @ xv + a_dc - lam * (xv[1] - v_dc)
        k = lam1 * Phi
        u = u_hat - k * sat(E, Phi)
        # command filter (d3 s + 1)/(d1 (d2 s + 1)) = (1/d1) (d3/d2 + (1 - d3/d2)/(d2 s + 1))
        y_gc = (d3 / d2 * u + (1 - d3 / d2) * z_cmd) / d1
        theta = p["theta0"] * max(0.0, 1 - np.linalg.norm(P, 2) / p["k0"])
        return dict(u=u, y_gc=y_gc, E=E, k=k, x_hat=xv[0], v_hat=xv[1], Phi=Phi, alpha_hat1=alpha_hat[0],
                    alpha_hat2=alpha_hat[1], theta=theta)

    def rhs(x, i):
        lead, z_cmd, fx, fu, Psi, P, xv, Pk, Phi = unpack(x)
        o = law(x, i)
        u, x_m = o["u"], i["x_m"]
        filt = np.array([[0.0, 1.0], [-z1, -z2]])  # F(s) = 1/(s^2 + z2 s + z1) in companion form
        W = -s * fx[None, :]  # [F x_m, s F x_m] scaled
        y = s * (x_m - fu[0])
        e = (W @ Psi)[0] - y
        A = np.array([[0.0, 1.0], [-o["alpha_hat1"], -o["alpha_hat2"]]])
        L = Pk @ C.T / R_k
        return np.concatenate([
            (np.array([i["x_d"], i["v_d"], i["a_d"]]) - lead) / tau,
            [(u - z_cmd) / d2],
            filt @ fx + [0.0, x_m],
            filt @ fu + [0.0, u],
            -(P @ W.T)[:, 0] * e,
            (o["theta"] * P - P @ W.T @ W @ P).ravel(),
            A @ xv + [0.0, u] + L[:, 0] * (x_m - xv[0]),
            (A @ Pk + Pk @ A.T + Q - Pk @ C.T @ C @ Pk / R_k).ravel(),
            [alpha_bar @ np.abs(xv) + eta - o["k"]],
        ])

    def symmetrise(x):
        x = x.copy()
        for a in (10, 16):  # P and P_k
            x[a + 1] = x[a + 2] = 0.5 * (x[a + 1] + x[a + 2])
        return x

    state = np.zeros(21)
    state[8:10] = [p["alpha_hat0[1]"] - z1, p["alpha_hat0[2]"] - z2]
    state[10:14] = (p["P0"] * np.eye(2)).ravel()
    state[16:20] = (p["P_k0"] * np.eye(2)).ravel()
    return rhs, law, state, symmetrise


@pytest.mark.parametrize("configuration", [{}, {"z2": 2.0, "theta0": 0.1}, {"Q_k[2]": 1e-4, "regressor_scaling": 0}],
                         ids=["paper", "paper_calibrated", "process_noise_unscaled"])
def test_adaptive_smc_against_its_readme_equations(stepper, configuration):
    t = np.arange(N) * TAU
    x_d, v_d, a_d, x_m = designated_and_measured(t)
    inputs = inputs_of(t, x_d=x_d, v_d=v_d, a_d=a_d, x_m=x_m)
    names = ["u", "y_gc", "E", "k", "x_hat", "v_hat", "Phi", "alpha_hat1", "alpha_hat2"]
    fmu, got = drive_fmu(stepper, "adaptive_smc", configuration, inputs, names)
    parameters = {v.name: fmu.get(v.name) for v in fmu.md.modelVariables if v.causality == "parameter"}
    rhs, law, state, symmetrise = adaptive_smc_oracle(parameters)
    expected = rk4_drive(rhs, law, state, inputs, N, after_step=symmetrise)
    assert np.ptp(expected["alpha_hat1"]) > 1e-3 and np.ptp(expected["Phi"]) > 0  # the estimator and layer move
    assert_trajectories_agree(got, {n: expected[n] for n in names}, rel=1e-9)


# ---- bls_smc -----------------------------------------------------------------------------------------------

def bls_smc_oracle(p):
    """The readme's equations in the information form it integrates: state = [S (n x n), q (n), Phi]."""
    plant = p["control_plant"]
    m = 1 if plant == 2 else 2  # alpha parameters; the input gain follows them
    n = m + 1

    def regressors(i):
        x, v = i["x"], i["v"]
        return np.array([x, (x * x - 1) * v if plant == 0 else v][:m])

    def unpack(x):
        return x[: n * n].reshape(n, n), x[n * n: n * n + n], x[-1]

    def law(x, i):
        S, q, Phi = unpack(x)
        P = np.linalg.inv(S)
        Psi = np.linalg.solve(S, q)
        alpha_hat, b_hat = Psi[:m], Psi[m]
        f = regressors(i)
        e0, e1 = i["x"] - i["x_d"], i["v"] - i["v_d"]
        E = e1 + p["lambda"] * e0
        h = i["a_d"] - p["lambda"] * e1
        bu_eq = alpha_hat @ f + h  # b_hat u_hat
        if p["online_bounds"]:
            alpha_bar, b_bar = p["bound_factor"] * np.abs(alpha_hat), p["bound_factor"] * abs(b_hat)
        else:
            alpha_bar, b_bar = np.array([p["alpha_bar[1]"], p["alpha_bar[2]"]])[:m], p["b_bar"]
        rho1, rho2 = b_hat / (b_hat - np.sign(b_hat) * b_bar), b_hat / (b_hat + np.sign(b_hat) * b_bar)
        k0 = rho1 * alpha_bar @ np.abs(f) + ((1 - rho2) if p["printed_k0"] else (rho1 - 1)) * abs(bu_eq)
        k = p["lambda1"] * rho2 * Phi
        u = (bu_eq - k * sat(E, Phi)) / b_hat
        theta = p["theta0"] * max(0.0, 1 - np.linalg.eigvalsh(P)[-1] / p["k0"])
        return dict(u=u, E=E, k=k, Phi=Phi, alpha_hat1=alpha_hat[0], alpha_hat2=alpha_hat[1] if m == 2 else 0.0,
                    b_hat=b_hat, theta=theta, Phi_rate=p["eta"] - (k - k0) / (rho1 if k >= k0 else rho2))

    def rhs(x, i):
        S, q, _ = unpack(x)
        o = law(x, i)
        W = np.append(-regressors(i), o["u"])
        return np.concatenate([(-o["theta"] * S + np.outer(W, W)).ravel(), -o["theta"] * q + W * i["a"],
                               [o["Phi_rate"]]])

    def symmetrise(x):
        S, q, Phi = unpack(x)
        return np.concatenate([(0.5 * (S + S.T)).ravel(), q, [Phi]])

    Psi0 = np.array([p["alpha_hat0[1]"], p["alpha_hat0[2]"]][:m] + [p["b_hat0"]])
    state = np.concatenate([(np.eye(n) / p["P0"]).ravel(), Psi0 / p["P0"], [0.0]])
    return rhs, law, state, symmetrise


def recorded_van_der_pol_loop(tmp_path, name, n=N):
    """The controller's inputs as the closed Van der Pol loop of scenarios/<name>.yaml gave them, and the
    controller's parameters there: a realistic history that the control plant can explain."""
    import pandas as pd

    from conftest import REPO
    from orchestrator.runner import load_scenario, run_scenario
    scenario = load_scenario(REPO / "scenarios" / f"{name}.yaml", [f"stop_time={(n - 1) * TAU!r}"])
    scenario.output["plots"] = False
    record, _ = run_scenario(scenario, tmp_path / name)
    assert record["status"] == "complete"
    frame = pd.read_parquet(tmp_path / name / "timeseries.parquet")
    columns = {"x_d": "trajectory.x_d", "v_d": "trajectory.v_d", "x": "plant.x", "v": "plant.v", "a": "plant.a"}
    signals = {k: frame[c].to_numpy()[:n] for k, c in columns.items()}
    assert len(signals["x"]) == n
    return signals, dict(scenario.system.fmus["controller"][1])


@pytest.mark.parametrize("scenario, extra", [
    ("van_der_pol_original", {}),
    ("van_der_pol", {}),
    ("van_der_pol_reformed2", {}),
    ("van_der_pol", {"online_bounds": False, "printed_k0": True}),
], ids=["original", "reformed1", "reformed2", "fixed_bounds_printed_k0"])
def test_bls_smc_against_its_readme_equations(stepper, tmp_path, scenario, extra):
    signals, parameters = recorded_van_der_pol_loop(tmp_path, scenario)
    t = np.arange(N) * TAU
    # replayed as the master passes them: the designated motion with its exact derivatives, the plant's
    # measurements linear over each step (a_d: the slope of v_d's segment, since a_d itself is not logged)
    v_d_slopes = piecewise_linear(t, lambda _: signals["v_d"])[1]
    inputs = {"x_d": (signals["x_d"], signals["v_d"]), "v_d": piecewise_linear(t, lambda _: signals["v_d"]),
              "a_d": (v_d_slopes, None), **{k: piecewise_linear(t, lambda _, k=k: signals[k]) for k in "xva"}}
    names = ["u", "E", "k", "Phi", "alpha_hat1", "alpha_hat2", "b_hat", "theta"]
    fmu, got = drive_fmu(stepper, "bls_smc", {**parameters, **extra}, inputs, names)
    p = {v.name: fmu.get(v.name) for v in fmu.md.modelVariables if v.causality == "parameter"}
    rhs, law, state, symmetrise = bls_smc_oracle(p)
    expected = rk4_drive(rhs, law, state, {k: (v, np.zeros(N) if s is None else s) for k, (v, s) in inputs.items()},
                         N, after_step=symmetrise)
    expected = {n: expected[n] for n in names}
    assert np.ptp(expected["b_hat"]) > 0.1 and np.ptp(expected["alpha_hat1"]) > 0.1  # the estimates move
    if p["control_plant"] == 2:
        assert np.all(got["alpha_hat2"] == 0.0)
        del expected["alpha_hat2"]
    assert_trajectories_agree(got, expected, rel=1e-9)


# ---- reference structure with MR damper and damage ---------------------------------------------------------

def mr_damper_force(v, p):
    """seed-method Eq. 67-69 as the readme writes it: k_d (A_n atan(n0 v) + C_n v), kN -> N."""
    V = abs(p["voltage"])
    A_n = p["q1"] + np.cbrt(p["q2"] * V ** p["voltage_exponent1"] + p["q3"] * V ** p["voltage_exponent2"])
    C_n = p["r1"] + np.cbrt(p["r2"] * V ** p["voltage_exponent1"] + p["r3"] * V ** p["voltage_exponent2"])
    return 1000.0 * p["k_d"] * (A_n * np.arctan(p["n0"] * v) + C_n * v)


@pytest.mark.parametrize("damper, damage", [(True, False), (True, True), (False, True)],
                         ids=["damper", "damper_then_damage", "damage_only"])
def test_reference_structure_with_damper_and_damage_against_solve_ivp(stepper, damper, damage):
    M, K, C = case_matrices(4)
    n = 3 * N // 2  # 1.5 s, the damage at 0.75 s (a communication point)
    t = np.arange(n) * TAU
    t_damage = n // 2 * TAU
    ground = lambda s: 3.0 * np.sin(2 * np.pi * 2.3 * s) * np.exp(-s) + 1.5 * np.sin(2 * np.pi * 7.1 * s)  # noqa
    a_g, slopes = piecewise_linear(t, ground)
    params = {"damper": damper, "damage": damage, "t_damage": t_damage, "voltage": 1.3}
    for (i, j), value in np.ndenumerate(M):
        params[f"M[{i + 1},{j + 1}]"] = value
    for (i, j), value in np.ndenumerate(K):
        params[f"K[{i + 1},{j + 1}]"] = value
    for (i, j), value in np.ndenumerate(C):
        params[f"C[{i + 1},{j + 1}]"] = value
    names = ["x[1]", "x[2]", "x[3]", "F_MR"]
    fmu, got = drive_fmu(stepper, "reference_structure", params, {"a_g": (a_g, slopes)}, names, n)
    p = {v.name: fmu.get(v.name) for v in fmu.md.modelVariables if v.causality in ("parameter", "calculatedParameter")}
    c_e = 2 * p["zeta_e"] * np.sqrt(p["k_e"] * p["m_e"])
    assert fmu.get("c_e") == pytest.approx(c_e, rel=1e-14)
    Minv, iota = np.linalg.inv(M), np.ones(3)

    def rhs(time, y, damaged):
        q, qd = y[:3], y[3:]
        force = -M @ iota * np.interp(time, t, a_g) - K @ q - C @ qd
        if damaged:  # the specimen keeps damage_factor of its stiffness and damping, the damper is gone
            force[0] += (1 - p["damage_factor"]) * (p["k_e"] * q[0] + c_e * qd[0])
        elif damper:
            force[0] -= mr_damper_force(qd[0], p)
        return np.concatenate([qd, Minv @ force])

    switch = n // 2 if damage else n
    pieces, y0 = [], np.zeros(6)
    for lo, hi, damaged in ((0, switch, False), (switch, n, True)):
        if hi - lo < 1:
            continue
        span = t[lo:hi] if hi == n else t[lo:hi + 1]
        sol = solve_ivp(rhs, (span[0], span[-1]), y0, method="DOP853", t_eval=span, rtol=1e-10, atol=1e-14,
                        max_step=TAU, args=(damaged,))
        assert sol.success, sol.message
        y0 = sol.y[:, -1]
        pieces.append(sol.y[:, : hi - lo])
    y = np.concatenate(pieces, axis=1)
    damaged_at = t >= t_damage if damage else np.zeros(n, bool)
    expected = {f"x[{i + 1}]": y[i] for i in range(3)}
    expected["F_MR"] = np.where(damaged_at | (not damper), 0.0, mr_damper_force(y[3], p))
    assert_trajectories_agree(got, expected, rel=1e-6)
    if damper:
        assert np.max(np.abs(got["F_MR"])) > 100.0  # the damper works (N)
