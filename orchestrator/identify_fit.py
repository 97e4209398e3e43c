"""Frequency-domain fit of the seed method's reformed plant to a measured frequency response.

    G_pr(s) = d1 (1 + d2 s) / ((1 + d3 s)(s^2 + alpha2 s + alpha1)) · e^(-s T)

Weighted least squares (``scipy.optimize.least_squares``) on the complex logarithm of fitted over measured
(its real part is the log-magnitude error, its imaginary part the phase error in radians), each frequency
weighted by sqrt(coherence / (1 - coherence)), the inverse of the H1 estimate's relative standard deviation,
and by sqrt(1 / f), so that each octave weighs the same.
The parameters are fitted as logarithms (all positive, scales from 1e-2 to 1e5); the pure delay T only when
asked. d2 (a zero near 1.5 kHz in the benchmark) cannot be seen below a few hundred hertz: it is fixed.
Confidence intervals come from the Jacobian at the solution (Gauss-Newton covariance scaled by the residual
variance), 95 % (t quantile of the residual degrees of freedom).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

FREE = ("alpha1", "alpha2", "d1", "d3")
UNITS = {"alpha1": "1/s2", "alpha2": "1/s", "d1": "1/s2", "d2": "s", "d3": "s", "delay": "s"}
D3_RANGE = (1e-7, 10.0)  # s: from no pole in the band to a pole far below it


def reformed_plant(f: np.ndarray, alpha1, alpha2, d1, d2, d3, delay=0.0) -> np.ndarray:
    s = 2j * np.pi * np.asarray(f, dtype=float)
    return d1 * (1 + d2 * s) / ((1 + d3 * s) * (s * s + alpha2 * s + alpha1)) * np.exp(-s * delay)


@dataclass
class Fit:
    values: dict[str, float]   # alpha1, alpha2, d1, d2, d3, delay
    ci95: dict[str, list[float]]  # of the fitted parameters
    residual_rms: float        # weighted
    success: bool


def weights(f: np.ndarray, coherence: np.ndarray) -> np.ndarray:
    """sqrt(coherence / (1 - coherence)) (the inverse relative standard deviation of H1), times sqrt(1 / f): on
    the linear Welch grid every octave then weighs the same, as on a Bode plot (else the top octave, with half
    the points, decides the fit)."""
    c = np.clip(coherence, 0.0, 1.0 - 1e-9)
    return np.sqrt(c / (1.0 - c) / f)


def _unpack(p: np.ndarray, d2: float, with_delay: bool) -> dict[str, float]:
    values = dict(zip(FREE, np.exp(p[:4])), d2=d2, delay=float(p[4]) if with_delay else 0.0)
    return {k: float(v) for k, v in values.items()}


def _starts(f: np.ndarray, H: np.ndarray, with_delay: bool):
    """A grid of starting points: natural frequency across and above the band, three damping ratios, two
    command-filter poles; d1 from the low-frequency gain."""
    gain = float(np.abs(H[0]))
    for fn, zeta, d3 in itertools.product(np.geomspace(f[0] * 2, f[-1] * 3, 6), (0.3, 0.7, 1.5), (1e-3, 2e-2)):
        w = 2 * np.pi * fn
        p = [np.log(w * w), np.log(2 * zeta * w), np.log(gain * w * w), np.log(d3)]
        yield np.array(p + ([0.0] if with_delay else []))


def fit(f: np.ndarray, H: np.ndarray, coherence: np.ndarray, d2: float, with_delay: bool = False) -> Fit:
    """The reformed plant fitted to H (measured at f, Hz) with coherence weights."""
    w = weights(f, coherence)

    def residual(p):
        v = _unpack(p, d2, with_delay)
        e = np.log(reformed_plant(f, **v) / H)
        return np.concatenate([w * e.real, w * e.imag])

    lower = [-np.inf, -np.inf, -np.inf, np.log(D3_RANGE[0])] + ([0.0] if with_delay else [])
    upper = [np.inf, np.inf, np.inf, np.log(D3_RANGE[1])] + ([0.1] if with_delay else [])
    best = None
    for p0 in _starts(f, H, with_delay):
        p0 = np.clip(p0, np.array(lower) + 1e-9, np.array(upper) - 1e-9)
        r = optimize.least_squares(residual, p0, bounds=(lower, upper), x_scale="jac")
        if best is None or r.cost < best.cost:
            best = r
    m, n = best.fun.size, best.x.size
    variance = 2 * best.cost / max(m - n, 1)
    try:
        cov = np.linalg.inv(best.jac.T @ best.jac) * variance
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        sd = np.full(n, np.inf)
    q = stats.t.ppf(0.975, max(m - n, 1))
    names = list(FREE) + (["delay"] if with_delay else [])
    ci = {}
    for k, name in enumerate(names):
        lo, hi = best.x[k] - q * sd[k], best.x[k] + q * sd[k]
        ci[name] = [float(lo), float(hi)] if name == "delay" else [float(np.exp(lo)), float(np.exp(hi))]
    return Fit(values=_unpack(best.x, d2, with_delay), ci95=ci, residual_rms=float(np.sqrt(variance)),
               success=bool(best.success))


def errors(f: np.ndarray, H: np.ndarray, fitted: np.ndarray) -> dict[str, float]:
    """Magnitude (relative) and phase (degrees) differences of the fitted response from the measured one."""
    ratio = fitted / H
    magnitude, phase = np.abs(np.abs(ratio) - 1.0), np.abs(np.degrees(np.angle(ratio)))
    return {"magnitude_rms": float(np.sqrt(np.mean(magnitude ** 2))), "magnitude_max": float(magnitude.max()),
            "phase_rms_deg": float(np.sqrt(np.mean(phase ** 2))), "phase_max_deg": float(phase.max())}
