"""Excitations, computed up front on the step grid t_k = k tau with their slopes.

Every excitation is multiplied by one ``scale`` (0.4 in the benchmark). The slope at t_k is what the master
passes as the input derivative: the segment's slope for a piecewise-linear record (reproduced exactly inside
a step), the analytic derivative for a chirp or a spline. ``KINDS`` lists every kind with its parameters'
types and ranges; the scenario loader and the JSON Schema read them from there. Random excitations draw
from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .schema_types import Choice, Mapping, Number, Text


class ExcitationError(ValueError):
    """A record that cannot be read or used; the message names the file and the problem."""


@dataclass
class Signal:
    values: np.ndarray
    slopes: np.ndarray
    duration: float  # the excitation's natural end (record t_end, chirp T)


def read_record(path: Path | str) -> tuple[np.ndarray, np.ndarray]:
    """(time, acceleration) from a CSV (time, value), a PEER NGA .AT2 file or the benchmark's .mat."""
    path = Path(path)
    if not path.is_file():
        raise ExcitationError(f"{path}: record file not found")
    suffix = path.suffix.lower()
    try:
        if suffix == ".at2":
            t, a = _read_at2(path)
        elif suffix == ".mat":
            from scipy.io import loadmat
            try:
                data = [v for k, v in loadmat(path).items() if not k.startswith("__")]
            except Exception as exc:  # scipy raises several kinds for a file that is not a MATLAB file
                raise ExcitationError(f"{path}: cannot read the record ({exc})") from None
            if not data or np.asarray(data[0]).shape[0] != 2:
                raise ExcitationError(f"{path}: expected one 2xN matrix (time; acceleration)")
            t, a = np.asarray(data[0], dtype=float)
        else:
            with warnings.catch_warnings():  # an empty file: numpy warns, the check below says it in one line
                warnings.simplefilter("ignore")
                raw = np.genfromtxt(path, delimiter=",", skip_header=1, dtype=float)
            if raw.ndim == 1 and raw.size == 2:  # a single row
                raw = raw[None, :]
            if raw.ndim != 2 or raw.shape[1] < 2:
                raise ExcitationError(f"{path}: expected a header line and two columns time,value")
            t, a = raw[:, 0], raw[:, 1]
    except ExcitationError:
        raise
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise ExcitationError(f"{path}: cannot read the record ({exc})") from None
    _check_record(path, t, a)
    return t, a


def _read_at2(path: Path) -> tuple[np.ndarray, np.ndarray]:
    lines = path.read_text(errors="replace").splitlines()
    if len(lines) < 5:
        raise ExcitationError(f"{path}: a PEER .AT2 file has four header lines, then data")
    header = lines[3].upper().replace(",", " ").split()
    try:
        npts = int(header[header.index("NPTS") + 1 if "NPTS" in header else header.index("NPTS=") + 1])
        dt = float(header[header.index("DT") + 1 if "DT" in header else header.index("DT=") + 1])
    except (ValueError, IndexError):
        raise ExcitationError(f"{path}: line 4 must give NPTS and DT, e.g. 'NPTS=  4000, DT= .0050 SEC'") from None
    values = np.array([float(x) for line in lines[4:] for x in line.split()])
    if len(values) != npts:
        raise ExcitationError(f"{path}: header says NPTS={npts}, the file has {len(values)} values")
    return np.arange(npts) * dt, values * 9.80665  # AT2 is in g


def _check_record(path, t: np.ndarray, a: np.ndarray) -> None:
    if len(t) < 2:
        raise ExcitationError(f"{path}: a record needs at least two samples")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))):
        bad = int(np.flatnonzero(~(np.isfinite(t) & np.isfinite(a)))[0])
        raise ExcitationError(f"{path}: non-finite value in row {bad + 2}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        bad = int(np.flatnonzero(dt <= 0)[0])
        raise ExcitationError(f"{path}: time does not increase at row {bad + 3} (t = {t[bad + 1]})")
    if np.max(np.abs(dt - dt.mean())) > 1e-6 * dt.mean():
        raise ExcitationError(f"{path}: the time grid is not uniform (steps from {dt.min()} to {dt.max()} s)")


def record(t_grid: np.ndarray, file, scale: float = 1.0) -> Signal:
    path = file
    t, a = read_record(path)
    values, slopes = _piecewise_linear(t, a, t_grid)
    return Signal(scale * values, scale * slopes, float(t[-1]))


def record_duration(path) -> float:
    return float(read_record(path)[0][-1])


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


@dataclass
class Kind:
    """An excitation kind: its function, the keys a scenario gives it (their types and ranges: the loader and
    the JSON Schema read them from here), its channels, and how many samples it computes internally (the
    loader refuses sizes that cannot run before computing any)."""
    function: object
    description: str
    parameters: dict
    required: tuple
    channels: tuple = ("",)  # several: referenced as name.channel
    samples: object = None   # (params, stop_time, tau) -> internal samples beyond the step grid

    def schema(self, name: str) -> Mapping:
        return Mapping(description=self.description, noun=f"a{'n' if name[0] in 'aeiou' else ''} {name}",
                       fields={"type": Choice(options=(name,)), **self.parameters}, required=self.required)


def _positive(description: str, **more) -> Number:
    return Number(description=description, exclusive_minimum=0, **more)


SCALE = Number(description="factor applied to every value (the benchmark scales its records by 0.4)", default=1.0)
SEED = Number(description="seed of numpy.random.default_rng", integer=True, minimum=0)
KINDS = {  # adding a kind: its function above and one entry here (see docs/extending.md)
    "record": Kind(record, "a recorded ground acceleration (m/s^2), linear between samples", {
        "file": Text(description="CSV (header line, then time,value), PEER NGA .AT2 (in g) or a 2xN .mat; "
                                 "relative to the scenario file", meaning="a path to a record file"),
        "scale": SCALE}, ("file",)),
    "chirp": Kind(chirp, "sin(2 pi (f1 t + (f2 - f1) t^2 / (2 T))), the Simulink Chirp Signal block", {
        "f1": Number(description="initial frequency (Hz)", minimum=0), "f2": Number(description="frequency at T (Hz)",
                                                                                  minimum=0),
        "T": _positive("time at which the frequency reaches f2 (s); the natural duration"), "scale": SCALE},
        ("f1", "f2", "T")),
    "white_noise": Kind(white_noise, "band-limited white noise as Simulink makes it", {
        "power": _positive("noise power (PSD height)"), "seed": SEED,
        "sample_time": _positive("sample time (s), default tau"),
        "cutoff": _positive("optional Butterworth low-pass cut-off (Hz); the samples are then joined linearly"),
        "scale": SCALE, "duration": _positive("natural duration (s)")}, ("power", "seed"),
        samples=lambda p, stop, tau: stop / p.get("sample_time", tau)),
    "kanai_tajimi": Kind(kanai_tajimi, "synthetic ground acceleration: white noise through the Kanai-Tajimi filter", {
        "omega_g": _positive("ground frequency (rad/s)"), "zeta_g": _positive("ground damping ratio"),
        "peak": _positive("peak |acceleration| (m/s^2)"), "duration": _positive("duration (s)"), "seed": SEED,
        "rise": _positive("envelope rise time (s), default 0.1 duration"),
        "plateau": Number(description="envelope plateau (s), default 0.4 duration", minimum=0), "scale": SCALE},
        ("omega_g", "zeta_g", "peak", "duration", "seed")),
    "trajectory": Kind(tracking_trajectory, "a designated motion x_d, v_d, a_d: filtered white noise and a cubic "
                       "spline (channels name.x_d, name.v_d, name.a_d)", {
        "power": _positive("noise power (m^2 s)"), "seed": SEED, "duration": _positive("duration (s)"),
        "sample_rate": _positive("noise sample rate (Hz)", default=1024.0),
        "f_pass": _positive("pass-band edge (Hz)", default=3.0), "f_stop": _positive("stop-band edge (Hz)", default=6.0),
        "scale": SCALE}, ("power", "seed", "duration"), channels=("x_d", "v_d", "a_d"),
        samples=lambda p, stop, tau: max(p["duration"], stop) * p.get("sample_rate", 1024.0)),
}
CHANNELS = {name: kind.channels for name, kind in KINDS.items() if kind.channels != ("",)}


def generate(kind: str, t_grid: np.ndarray, params: dict) -> dict[str, Signal]:
    """channel -> signal ("" for a single-signal excitation)."""
    out = KINDS[kind].function(t_grid, **params)
    return out.channels if isinstance(out, Trajectory) else {"": out}


def natural_duration(kind: str, params: dict) -> float | None:
    if kind == "record":
        return record_duration(params["file"])
    return params.get("T", params.get("duration"))
