"""The baseline controllers smc and pi_p against scipy computations of the same thing."""

import numpy as np
import pytest
import scipy.signal as sig

from conftest import TAU, piecewise_linear

ALPHA1, ALPHA2 = 54290.0, 221.64
D1, D2, D3 = 53354.0, 1.0595e-4, 2.1072e-2


def designated_motion(n, amplitude=2e-3, f=2.0):
    """x_d = A (1 - cos wt), which starts at rest, with v_d, a_d; piecewise linear between the samples (what
    lsim(interp=True) sees)."""
    t = np.arange(n) * TAU
    w = 2 * np.pi * f
    return t, {"x_d": piecewise_linear(t, lambda t: amplitude * (1 - np.cos(w * t))),
               "v_d": piecewise_linear(t, lambda t: amplitude * w * np.sin(w * t)),
               "a_d": piecewise_linear(t, lambda t: amplitude * w**2 * np.cos(w * t))}


def lsim(num, den, t, u):
    return sig.lsim((num, den), u, t, interp=True)[1]


@pytest.mark.parametrize("variant", [0, 1])
def test_smc_with_zero_kalman_gain_is_model_inverse_feedforward(stepper, variant):
    """With L = 0 and E(0) = 0, E stays 0 (the steady-state Kalman gain of the SMC code): x_hat follows the phase-led x_d and
    u = alpha1 x_dc + alpha2 v_dc + a_dc; y_gc is the command filter of u."""
    n = 4096
    t, inputs = designated_motion(n)
    s = stepper("smc", {"variant": variant})
    out = s.run(inputs, ["x_hat", "x_dc", "v_dc", "a_dc", "u", "y_gc", "E"], n)
    x_hat, x_dc, v_dc, a_dc, u, y_gc, E = out.T
    lead = ([2 * TAU, 1.0], [TAU, 1.0])
    for signal, name in ((x_dc, "x_d"), (v_dc, "v_d"), (a_dc, "a_d")):
        ref = lsim(*lead, t, inputs[name][0])
        # after the start transient of the fast pole -1/tau, which RK4 at h lambda = -1 (the benchmark's ode4)
        # integrates with a 2 % error and lsim exactly, has decayed
        assert np.max(np.abs(signal - ref)[50:]) < 1e-6 * np.max(np.abs(ref))
    # x_d, v_d, a_d are consistent to O(tau^2) between the samples, so E stays at that level
    assert np.max(np.abs(x_hat - x_dc)) < 1e-5 * np.max(np.abs(x_dc))
    assert np.max(np.abs(E)) < 1e-4 * np.max(np.abs(v_dc))
    feedforward = ALPHA1 * x_dc + ALPHA2 * v_dc + a_dc
    assert np.max(np.abs(u - feedforward)) < 1e-5 * np.max(np.abs(feedforward))
    # y_gc = D u + D (1/d3 - 1/d2) w is a 200-fold cancellation of two terms, and RK4 meets the filter's pole
    # at h lambda = -2.3: agreement to 1e-3 of the peak is what the benchmark's ode4 gives too
    ref = lsim([D3, 1.0], [D1 * D2, D1], t, u)
    assert np.max(np.abs(y_gc - ref)[50:]) < 1e-3 * np.max(np.abs(ref))


@pytest.mark.parametrize("variant", [0, 1])
def test_smc_closed_estimator_against_solve_ivp(stepper, variant):
    """With a non-zero Kalman gain, a measurement that differs from the design model and the boundary layer
    active, the whole controller against scipy's solve_ivp of the equations in models/smc/readme.md."""
    from scipy.integrate import solve_ivp
    n = 2048
    t, inputs = designated_motion(n)
    x_m = 1.9e-3 * np.sin(2 * np.pi * 2.0 * t - 0.05)
    L1, L2, lam, lam1, eta = 300.0, 2e4, 188.0, 188.0, 0.1
    ab1, ab2 = 5429.0, 79.7904
    s = stepper("smc", {"variant": variant, "L[1]": L1, "L[2]": L2})
    out = s.run({**inputs, "x_m": piecewise_linear(t, lambda t: 1.9e-3 * np.sin(2 * np.pi * 2.0 * t - 0.05))},
                ["x_hat", "v_hat", "Phi", "u"], n)

    def inp(name, tt):
        return np.interp(tt, t, inputs[name][0])

    def rhs(tt, z):
        w1, w2, w3, x, v, phi, wc = z
        xdc, vdc, adc = 2 * inp("x_d", tt) - w1, 2 * inp("v_d", tt) - w2, 2 * inp("a_d", tt) - w3
        E = (v - vdc) + lam * (x - xdc)
        un = ALPHA1 * x + ALPHA2 * v + adc - lam * (v - vdc)
        if variant == 0:
            dphi = ab1 * abs(xdc) + ab2 * abs(vdc) + eta - lam * phi
            k = ab1 * abs(x) + ab2 * abs(v) + eta - dphi
        else:
            k = lam1 * phi
            dphi = eta + ab1 * abs(x) + ab2 * abs(v) - k
        sat = np.sign(E) if abs(E) >= phi else E / phi
        u = un - k * sat
        innovation = np.interp(tt, t, x_m) - x
        return [(inp("x_d", tt) - w1) / TAU, (inp("v_d", tt) - w2) / TAU, (inp("a_d", tt) - w3) / TAU,
                v + L1 * innovation, -ALPHA1 * x - ALPHA2 * v + u + L2 * innovation, dphi, u - wc / D2]

    ref = solve_ivp(rhs, (0, t[-1]), np.zeros(7), t_eval=t, method="LSODA", rtol=1e-10, atol=1e-14, max_step=TAU)
    for k, (name, j) in enumerate((("x_hat", 3), ("v_hat", 4), ("Phi", 5))):
        scale = np.max(np.abs(ref.y[j]))
        assert np.max(np.abs(out[:, k] - ref.y[j])) < 1e-4 * scale, name


def tustin(num, den):
    b, a, _ = sig.cont2discrete((num, den), TAU, method="bilinear")
    return np.ravel(b), np.ravel(a)


def test_pi_p_tustin_coefficients_are_the_benchmarks():
    b, a = tustin([50.83163360273612, 8570.397339444286], [1.0, 8570.397339444286])
    np.testing.assert_allclose(b, [25.35336272, -24.33078854], rtol=1e-8)
    np.testing.assert_allclose(a, [1.0, 0.02257418], rtol=1e-6)
    b, a = tustin([2.0, 95.0], [1.0, 0.0])
    np.testing.assert_allclose(b, [2.01159668, -1.98840332], rtol=1e-8)


@pytest.mark.parametrize("converters", [False, True])
def test_pi_p_against_scipy_lfilter(stepper, converters):
    n = 2048
    t = np.arange(n) * TAU
    x_d = 4e-3 * np.sin(2 * np.pi * 3 * t)
    x_m = 3.6e-3 * np.sin(2 * np.pi * 3 * t - 0.2) + 1e-5 * np.cos(2 * np.pi * 40 * t)
    s = stepper("pi_p", {"converters": converters})
    out = s.run({"x_d": (x_d, np.gradient(x_d, TAU)), "x_m": (x_m, None)}, ["y_p", "error", "y_gc"], n)
    q, limit = 2.0**-18, 3.8

    def quantise(u):
        return q * np.sign(u) * np.floor(np.abs(u) / q + 0.5) if converters else u  # halves away from zero

    def a_to_d(u):
        return quantise(np.clip(u, -limit, limit)) if converters else u

    def d_to_a(u):
        return np.clip(quantise(u), -limit, limit) if converters else u

    # the discrete chain, sample by sample (input derivatives must not matter: a discrete controller samples)
    y_p = d_to_a(sig.lfilter(*tustin([50.83163360273612, 8570.397339444286], [1.0, 8570.397339444286]),
                             a_to_d(x_d)))
    error = a_to_d(y_p - x_m)
    y_gc = d_to_a(sig.lfilter(*tustin([2.0, 95.0], [1.0, 0.0]), error))
    for k, ref in enumerate((y_p, error, y_gc)):
        assert np.max(np.abs(out[:, k] - ref)) < 1e-12 + (q if converters else 0.0)
    if converters:  # outputs lie on the converter grid
        assert np.allclose(out[:, 2] / q, np.round(out[:, 2] / q), atol=1e-6)


def test_pi_p_refuses_a_step_other_than_its_sample_time(stepper, capfd):
    from fmpy.fmi1 import FMICallException
    s = stepper("pi_p")
    s.step(TAU)
    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 3"):
        s.step(2 * TAU)
    assert "not its sample_time" in capfd.readouterr().out
