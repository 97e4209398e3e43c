"""Each C model against an independent numpy/scipy computation of the same thing."""

import numpy as np
import pytest
import scipy.signal as sig
from scipy.integrate import solve_ivp

from conftest import TAU, case_matrices, piecewise_linear

ME, KE, ZE = 29.13, 1.19e6, 0.0097
CE = 2 * ZE * np.sqrt(KE * ME)
PLANT = dict(a1b0=2.1283e13, a2=4.2297e6, a3=3.3, beta1=425.0, beta2=9.9976e4)
QUIET = {"noise_power_x": 0.0, "noise_power_F": 0.0}


def excitation(n):
    t = np.arange(n) * TAU
    return t, *piecewise_linear(t, lambda t: 2.0 * np.sin(2 * np.pi * 3 * t) * np.minimum(t, 1.0)
                                + np.sin(2 * np.pi * 11 * t))


def numerical_substructure_ss():
    M, K, C = case_matrices(4)
    MN, KN, CN = M.copy(), K.copy(), C.copy()
    MN[0, 0] -= ME
    KN[0, 0] -= KE
    CN[0, 0] -= CE
    Mi = np.linalg.inv(MN)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Mi @ KN, -Mi @ CN]])
    B = np.hstack([np.concatenate([np.zeros(3), -Mi @ M @ np.ones(3)])[:, None],
                   np.concatenate([np.zeros(3), -Mi[:, 0]])[:, None]])
    return A, B


def test_numerical_substructure_against_lsim(stepper):
    n = 4096
    t, ag, slope = excitation(n)
    force = 50.0 * np.sin(2 * np.pi * 5 * t)  # the model delays it by one step
    ns = stepper("numerical_substructure")
    out = ns.run({"a_g": (ag, slope), "F_m": (force, None)}, ["x[1]", "x[2]", "x[3]", "a_d", "x_d"], n)
    A, B = numerical_substructure_ss()
    F_delayed = np.concatenate([[0.0], force[:-1]])
    C = np.hstack([np.eye(3), np.zeros((3, 3))])
    # a_g is piecewise linear (first-order hold), the delayed force is held over each step (zero-order hold)
    d_foh = sig.cont2discrete((A, B[:, :1], C, np.zeros((3, 1))), TAU, method="foh")
    d_zoh = sig.cont2discrete((A, B[:, 1:], C, np.zeros((3, 1))), TAU, method="zoh")
    _, y_ag, _ = sig.dlsim(d_foh, ag[:, None])
    _, y_f, _ = sig.dlsim(d_zoh, F_delayed[:, None])
    ref = y_ag + y_f
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(out[:, :3] - ref)) < 1e-8 * scale
    assert np.array_equal(out[:, 4], out[:, 0])  # x_d is x[1]


def test_reference_structure_linear_against_lsim(stepper):
    n = 4096
    t, ag, slope = excitation(n)
    ref = stepper("reference_structure")
    out = ref.run({"a_g": (ag, slope)}, ["x[1]", "x[2]", "x[3]"], n)
    M, K, C = case_matrices(4)
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Mi @ K, -Mi @ C]])
    B = np.concatenate([np.zeros(3), -np.ones(3)])[:, None]
    _, y, _ = sig.lsim((A, B, np.hstack([np.eye(3), np.zeros((3, 3))]), np.zeros((3, 1))), ag, t, interp=True)
    assert np.max(np.abs(out - y)) < 1e-8 * np.max(np.abs(y))


def test_ideal_coupling_numerical_substructure_plus_specimen_is_reference(stepper):
    """F_m = m_e a_1 + c_e v_1 + k_e x_1 fed back without delay reproduces the reference structure."""
    A, B = numerical_substructure_ss()
    M, K, C = case_matrices(4)
    Mi = np.linalg.inv(M)
    A_ref = np.block([[np.zeros((3, 3)), np.eye(3)], [-Mi @ K, -Mi @ C]])
    # eliminate F = m_e e1'(A z + B w)_acc + c_e v1 + k_e x1 algebraically
    e = np.zeros(6)
    e[0], e[3] = KE, CE
    row = ME * A[3] + e
    gain = 1.0 - ME * B[3, 1]
    A_closed = A + np.outer(B[:, 1], row) / gain
    assert np.allclose(A_closed, A_ref, rtol=1e-9, atol=1e-6)


def plant_tf():
    a1b0, a2, a3, b1, b2 = (PLANT[k] for k in ("a1b0", "a2", "a3", "beta1", "beta2"))
    den = np.polyadd(np.polymul(np.polyadd(np.polymul([1, a3], [ME, CE, KE]), [a2, 0]), [1, b1, b2]), [a1b0])
    return [a1b0], den


def test_plant_transfer_function_oracle_matches_appendix_a3():
    num, den = plant_tf()
    assert num[0] / den[-1] == pytest.approx(0.9818872074, rel=1e-9)
    _, h = sig.freqs(num, den, worN=2 * np.pi * np.array([1, 5, 10, 20]))
    assert np.abs(h) == pytest.approx([0.97397, 0.82924, 0.61680, 0.39524], abs=1e-5)


def test_plant_command_to_displacement_against_analytic_gp(stepper):
    n = 8192
    t = np.arange(n) * TAU
    cmd, slope = piecewise_linear(t, lambda t: 1e-3 * (np.sin(2 * np.pi * 2 * t) + 0.5 * np.sin(2 * np.pi * 9 * t)))
    plant = stepper("plant", QUIET)
    x = plant.run({"y_gc": (cmd, slope)}, ["x"], n)[:, 0]
    _, y, _ = sig.lsim(plant_tf(), cmd, t, interp=True)
    assert np.max(np.abs(x - y)) < 1e-5 * np.max(np.abs(y))
    assert plant.get("x_m") == plant.get("x")  # no noise: the LVDT reads the true displacement


def test_plant_noise_levels_and_seeds(stepper):
    n = 20000
    p = stepper("plant", {"noise_seed_x": 7, "noise_seed_F": 8})
    out = p.run({}, ["x_m", "F_m", "x", "f_a"], n)
    n_x, n_F = out[:, 0] - out[:, 2], out[:, 1] - out[:, 3]
    assert np.std(n_x) == pytest.approx(1.6e-5, rel=0.02)
    assert np.std(n_F) == pytest.approx(2.1797614548, rel=0.02)
    assert abs(np.corrcoef(n_x, n_F)[0, 1]) < 0.03  # independent generators
    again = stepper("plant", {"noise_seed_x": 7, "noise_seed_F": 8}, "again").run({}, ["x_m", "F_m"], n)
    assert np.array_equal(again, out[:, :2])
    other = stepper("plant", {"noise_seed_x": 9, "noise_seed_F": 8}, "other").run({}, ["x_m"], 100)
    assert not np.array_equal(other[:, 0], out[:100, 0])


def test_noise_sample_time_is_independent_of_the_step(stepper):
    """Stepping at tau/4 with the same noise sample time gives the same noise samples at t_k."""
    coarse = stepper("plant", {"noise_seed_x": 3}).run({}, ["x_m"], 400)[:, 0]
    fine = stepper("plant", {"noise_seed_x": 3, "hMax": TAU / 4}, "fine").run({}, ["x_m"], 1600, h=TAU / 4)[::4, 0]
    assert np.max(np.abs(coarse - fine)) < 1e-12


def test_simulink_generator_check_values(stepper):
    """Appendix B check values: the first normal numbers for seed 0 times sqrt(power/tau)."""
    p = stepper("plant", {"noise_generator": 1, "noise_seed_x": 0, "noise_power_x": TAU, "noise_power_F": 0.0})
    values = p.run({}, ["x_m"], 5)[:, 0]
    assert values == pytest.approx([1.1649535105006568, 0.6268390826324314, 0.07508015467768289,
                                    0.35160690276852247, -0.6965125351636817], abs=1e-13)


def mr_formula(v, volts, k_d=6.5e-3):
    A = 2.2 + np.cbrt(2.16e5 * volts + 7.38e4 * volts)
    Cn = 92 + np.cbrt(1.58e6 * volts + 2.40e5 * volts)
    return 1000 * k_d * (A * np.arctan(100 * v) + Cn * v)


@pytest.mark.parametrize("volts", [0.0, 0.5, 1.5])
def test_mr_damper_force_against_formula(stepper, volts):
    """Plant driven by 5 sin(2.5 pi t) mm: F_MR equals the formula at the specimen velocity."""
    n = 4096
    t = np.arange(n) * TAU
    cmd, slope = piecewise_linear(t, lambda t: 5e-3 * np.sin(2.5 * np.pi * t))
    p = stepper("plant", {**QUIET, "damper": True, "voltage": volts})
    out = p.run({"y_gc": (cmd, slope)}, ["v", "F_MR", "x"], n)
    assert np.max(np.abs(out[:, 0])) > 0.02  # the specimen really moves
    assert np.allclose(out[:, 1], mr_formula(out[:, 0], volts), rtol=1e-12, atol=1e-9)


def test_damage_switches_at_t_damage(stepper):
    t_damage = 256 * TAU
    params = {"damage": True, "damper": True, "t_damage": t_damage}
    ref = stepper("reference_structure", params)
    n = 512
    t, ag, slope = excitation(n)
    flags, forces = [], []
    for k in range(n):
        ref.set("a_g", ag[k], slope[k])
        flags.append(ref.get("damaged"))
        forces.append(ref.get("F_MR"))
        ref.step()
    flags, forces = np.array(flags), np.array(forces)
    assert not flags[:256].any() and flags[256:].all()
    assert np.all(forces[256:] == 0.0) and np.any(forces[:256] != 0.0)
    plant = stepper("plant", {**params, **QUIET}, "plant")
    plant_flags = [plant.get("damaged") or plant.step() for _ in range(n)]
    assert sum(bool(f) for f in plant_flags) == n - 256


def test_plant_through_u_equals_plant_through_filtered_command(stepper):
    """command_input = 1 applies y_gc = (d3 s + 1)/(d1 d2 s + d1) u inside the plant."""
    d1, d2, d3 = 53354.0, 1.0595e-4, 2.1072e-2
    n = 8192
    t = np.arange(n) * TAU
    u, slope = piecewise_linear(t, lambda t: 40.0 * np.sin(np.pi * 1.5 * t) ** 2 + 10.0 * np.sin(np.pi * 4 * t) ** 2)
    via_u = stepper("plant", {**QUIET, "command_input": 1}).run({"u": (u, slope)}, ["x", "y_gc_applied"], n)
    _, y_gc, _ = sig.lsim(([d3, 1], [d1 * d2, d1]), u, t, interp=True)
    assert np.max(np.abs(via_u[:, 1] - y_gc)) < 2e-3 * np.max(np.abs(y_gc))
    via_y = stepper("plant", QUIET, "y").run({"y_gc": (y_gc, np.append(np.diff(y_gc) / TAU, 0))}, ["x"], n)
    assert np.max(np.abs(via_u[:, 0] - via_y[:, 0])) < 2e-3 * np.max(np.abs(via_y))


def test_bls_converges_to_a_known_linear_plant(stepper):
    """Closed loop with ẍ = -a1 x - a2 ẋ + u integrated here: the estimates converge, theta stays in [0, theta0]."""
    a1, a2 = 40000.0, 300.0
    ctrl = stepper("adaptive_smc", {"z2": 2.0, "theta0": 10.0})
    n = 4096 * 8
    t = np.arange(n) * TAU
    xd = 2e-3 * (np.sin(2 * np.pi * 2 * t) + 0.6 * np.sin(2 * np.pi * 5.3 * t) + 0.3 * np.sin(2 * np.pi * 9.1 * t))
    vd = np.gradient(xd, TAU)
    ad = np.gradient(vd, TAU)
    state = np.zeros(2)
    est, thetas = [], []
    for k in range(n):
        ctrl.set("x_d", xd[k]), ctrl.set("v_d", vd[k]), ctrl.set("a_d", ad[k]), ctrl.set("x_m", state[0])
        u = ctrl.get("u")
        f = lambda s: np.array([s[1], -a1 * s[0] - a2 * s[1] + u])
        k1 = f(state); k2 = f(state + TAU / 2 * k1); k3 = f(state + TAU / 2 * k2); k4 = f(state + TAU * k3)
        est.append(ctrl.get("alpha_hat1", "alpha_hat2"))
        thetas.append(ctrl.get("theta"))
        ctrl.step()
        state = state + TAU / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    est = np.array(est)
    assert est[-1, 0] == pytest.approx(a1, rel=0.02)
    assert est[-1, 1] == pytest.approx(a2, rel=0.05)
    assert 0.0 <= min(thetas) and max(thetas) <= 10.0


def test_kalman_gain_against_riccati_solution(stepper):
    """With the estimator frozen (P0 = 0) P_k obeys the Riccati ODE with constant A: compare with scipy."""
    ctrl = stepper("adaptive_smc", {"P0": 0.0})
    a1, a2, R = 54290.0, 221.64, 2.56e-10
    A = np.array([[0, 1], [-a1, -a2]])

    def riccati(t, p):
        P = p.reshape(2, 2)
        return (A @ P + P @ A.T - P[:, :1] @ P[:1, :] / R).ravel()

    n = 41
    sol = solve_ivp(riccati, (0, (n - 1) * TAU), (1e-10 * np.eye(2)).ravel(), method="LSODA", rtol=1e-10,
                    atol=1e-24, t_eval=np.arange(n) * TAU)
    got = []
    for k in range(n):
        got.append(ctrl.get("P_k[1,1]", "P_k[2,1]"))
        ctrl.step()
    got = np.array(got)
    # RK4 at tau against a tight LSODA solution: agreement to 1e-4 of each entry's scale
    assert np.max(np.abs(got[:, 0] - sol.y[0])) < 1e-4 * np.max(np.abs(sol.y[0]))
    assert np.max(np.abs(got[:, 1] - sol.y[2])) < 1e-4 * np.max(np.abs(sol.y[2]))
    L4 = got[4] / R  # about 1 ms: an independent computation gave L(1 ms) = [0.371, -18.4]
    assert L4 == pytest.approx([0.371, -18.4], rel=0.05)
