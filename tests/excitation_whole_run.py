"""The excitations computed for the whole run at once, as rths did before it streamed them: the oracle of
the chunked generation (tests/test_excitation.py checks it bit for bit, for many chunk sizes)."""

from dataclasses import dataclass, field

import numpy as np

from orchestrator.records import ExcitationError, read_record


@dataclass
class Signal:
    values: np.ndarray
    slopes: np.ndarray
    duration: float


def record(t_grid: np.ndarray, file, scale: float = 1.0) -> Signal:
    path = file
    t, a = read_record(path)
    values, slopes = _piecewise_linear(t, a, t_grid)
    at_rest = t_grid > t[-1]  # the ground is at rest after the record's end
    return Signal(np.where(at_rest, 0.0, scale * values), np.where(at_rest, 0.0, scale * slopes), float(t[-1]))


def chirp(t_grid: np.ndarray, f1: float, f2: float, T: float, scale: float = 1.0) -> Signal:
    """sin(2 pi (f1 t + (f2 - f1) t^2 / (2 T))), the Simulink Chirp Signal block."""
    phase = 2 * np.pi * (f1 * t_grid + (f2 - f1) * t_grid**2 / (2 * T))
    rate = 2 * np.pi * (f1 + (f2 - f1) * t_grid / T)
    return Signal(scale * np.sin(phase), scale * np.cos(phase) * rate, float(T))


def white_noise(t_grid: np.ndarray, power: float, seed: int, sample_time: float | None = None,
                cutoff: float | None = None, scale: float = 1.0, duration: float | None = None) -> Signal:
    """Band-limited white noise as Simulink's block makes it: samples sqrt(power / Ts) N(0, 1) held for Ts
    (slope 0). With ``cutoff`` (Hz) the samples pass a causal 4th-order Butterworth low-pass and are joined
    linearly instead (a smooth signal for a smooth input)."""
    from scipy.signal import butter, sosfilt
    tau = t_grid[1] - t_grid[0] if len(t_grid) > 1 else 1.0
    ts = sample_time or tau
    n = int(np.floor(t_grid[-1] / ts + 1e-9)) + 2
    samples = np.sqrt(power / ts) * np.random.default_rng(seed).standard_normal(n)
    t_samples = np.arange(n) * ts
    if cutoff is None:
        values = samples[np.minimum((t_grid / ts + 1e-9).astype(np.int64), n - 1)]
        slopes = np.zeros_like(values)
    else:
        if not 0 < cutoff < 0.5 / ts:
            raise ExcitationError(f"white noise: cutoff {cutoff} Hz must lie between 0 and the Nyquist frequency "
                                  f"{0.5 / ts:g} Hz of the sample time")
        filtered = sosfilt(butter(4, cutoff, fs=1.0 / ts, output="sos"), samples)
        values, slopes = _piecewise_linear(t_samples, filtered, t_grid)
    return Signal(scale * values, scale * slopes, float(duration or t_grid[-1]))


def kanai_tajimi(t_grid: np.ndarray, omega_g: float, zeta_g: float, peak: float, duration: float, seed: int,
                 rise: float | None = None, plateau: float | None = None, scale: float = 1.0) -> Signal:
    """A synthetic ground acceleration: white noise through the Kanai-Tajimi filter
    (2 zeta_g omega_g s + omega_g^2)/(s^2 + 2 zeta_g omega_g s + omega_g^2), under the envelope
    (t/rise)^2 -> 1 until rise + plateau -> exp decay to 5 % at ``duration``, scaled to |a|max = peak."""
    from scipy.signal import cont2discrete, lfilter
    tau = t_grid[1] - t_grid[0]
    rise = 0.1 * duration if rise is None else rise
    plateau = 0.4 * duration if plateau is None else plateau
    if not (rise > 0 and plateau >= 0 and rise + plateau < duration):
        raise ExcitationError(f"kanai_tajimi: need rise > 0, plateau >= 0 and rise + plateau < duration "
                              f"({rise}, {plateau}, {duration})")
    w = np.random.default_rng(seed).standard_normal(len(t_grid)) / np.sqrt(tau)
    num, den = [2 * zeta_g * omega_g, omega_g**2], [1.0, 2 * zeta_g * omega_g, omega_g**2]
    b, a, _ = cont2discrete((num, den), tau, method="bilinear")
    filtered = lfilter(np.ravel(b), a, w)
    t2 = rise + plateau
    decay = -np.log(0.05) / (duration - t2)
    envelope = np.where(t_grid < rise, (t_grid / rise) ** 2, np.where(t_grid <= t2, 1.0, np.exp(-decay * (t_grid - t2))))
    accel = envelope * filtered * (t_grid <= duration)
    accel *= peak / np.max(np.abs(accel))
    values, slopes = _piecewise_linear(t_grid, accel, t_grid)
    return Signal(scale * values, scale * slopes, float(duration))


@dataclass
class Trajectory:
    """A designated motion: displacement, velocity and acceleration, mutually consistent."""
    channels: dict[str, Signal] = field(default_factory=dict)


def tracking_trajectory(t_grid: np.ndarray, power: float, seed: int, duration: float, sample_rate: float = 1024.0,
                        f_pass: float = 3.0, f_stop: float = 6.0, scale: float = 1.0) -> Trajectory:
    """The seed paper's designated trajectory for its Van der Pol example: white noise sqrt(P/Ts) N(0,1) at 1/sample_rate, a minimum-order elliptic low-pass
    (f_pass, f_stop, 0.1 dB ripple, 80 dB attenuation) applied causally, and a cubic spline through the
    filtered samples for x_d, v_d, a_d (slopes: the spline's next derivative)."""
    from scipy.interpolate import CubicSpline
    from scipy.signal import ellip, ellipord, sosfilt
    if not 0 < f_pass < f_stop < sample_rate / 2:
        raise ExcitationError(f"trajectory: need 0 < f_pass < f_stop < sample_rate/2 ({f_pass}, {f_stop}, {sample_rate})")
    ts = 1.0 / sample_rate
    n = int(np.ceil(max(duration, t_grid[-1]) / ts)) + 1
    noise = np.sqrt(power / ts) * np.random.default_rng(seed).standard_normal(n)
    order, wn = ellipord(f_pass, f_stop, 0.1, 80.0, fs=sample_rate)
    x = sosfilt(ellip(order, 0.1, 80.0, wn, fs=sample_rate, output="sos"), noise)
    spline = CubicSpline(np.arange(n) * ts, x)
    d = [scale * spline(t_grid, k) for k in range(4)]
    return Trajectory({"x_d": Signal(d[0], d[1], float(duration)), "v_d": Signal(d[1], d[2], float(duration)),
                       "a_d": Signal(d[2], d[3], float(duration))})


def _piecewise_linear(t_samples: np.ndarray, samples: np.ndarray, t_grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    values = np.interp(t_grid, t_samples, samples)
    seg = np.clip(np.searchsorted(t_samples, t_grid, side="right") - 1, 0, len(t_samples) - 2)
    slopes = (samples[seg + 1] - samples[seg]) / (t_samples[seg + 1] - t_samples[seg])
    slopes[t_grid >= t_samples[-1]] = 0.0
    return values, slopes
