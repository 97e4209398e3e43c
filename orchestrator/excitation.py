"""Excitations on the step grid t_k = k tau with their slopes, produced chunk after chunk, in order.

Every excitation is multiplied by one ``scale`` (0.4 in the benchmark). The slope at t_k is what the master
passes as the input derivative: the segment's slope for a piecewise-linear record (reproduced exactly inside
a step), the analytic derivative for a chirp or a spline. ``KINDS`` lists every kind with its parameters'
types and ranges; the scenario loader and the JSON Schema read them from there.

An excitation is a ``Source``: built once from its parameters (what needs the whole run, such as the
Kanai-Tajimi scaling to its peak, is found then, chunk by chunk), it then yields its values and slopes in
chunks (``chunks(size)``), as often as asked, so that memory does not grow with the run's length. Any chunk
size gives the same values, bit for bit: random excitations draw from ``numpy.random.default_rng(seed)`` in
order and carry their filters' states from chunk to chunk.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, NamedTuple

import numpy as np

from .records import ExcitationError, read_record
from .schema_types import Choice, Mapping, Number, Text

Chunk = dict  # channel -> (values, slopes) of consecutive points
CHECK_CHUNK = 1 << 16  # points per chunk of a pass over the whole run (the peak, the finiteness check)


class Source:
    """An excitation of ``n_points`` points at ``tau``: a pointwise one defines ``at(t)``; one with state (random
    draws, filters) overrides ``chunks``. ``surely_finite``: a cheap proof from the parameters that no value
    or slope overflows (else ``first_non_finite`` passes over the run)."""
    channels: tuple = ("",)

    def __init__(self, tau: float, n_points: int, scale: float = 1.0):
        self.tau, self.n_points, self.scale = tau, n_points, scale

    def at(self, t: np.ndarray) -> Chunk:
        raise NotImplementedError

    def chunks(self, size: int) -> Iterator[Chunk]:
        for k0 in range(0, self.n_points, size):
            yield self.at(np.arange(k0, min(k0 + size, self.n_points)) * self.tau)

    def whole(self) -> Chunk:
        """Every point at once (tests, an export)."""
        parts = list(self.chunks(CHECK_CHUNK))
        return {c: tuple(np.concatenate([p[c][i] for p in parts]) for i in range(2)) for c in self.channels}

    def surely_finite(self) -> bool:
        return False


class Signal(NamedTuple):
    """One signal of a system: a channel of a source (a trajectory's three channels share one source)."""
    source: Source
    channel: str = ""


def first_non_finite(source: Source) -> tuple[str, int] | None:
    """(channel, first point) where a value or slope is not finite, or None."""
    if source.surely_finite():
        return None
    k0 = 0
    for chunk in source.chunks(CHECK_CHUNK):
        for channel, (values, slopes) in chunk.items():
            bad = ~(np.isfinite(values) & np.isfinite(slopes))
            if bad.any():
                return channel, k0 + int(np.flatnonzero(bad)[0])
        k0 += len(values)
    return None


def initial_values(signals: dict[str, Signal]) -> dict[str, float]:
    """Each signal's value at t = 0 (the FMUs' initialisation)."""
    return {ref: float(next(s.source.chunks(1))[s.channel][0][0]) for ref, s in signals.items()}


class Arrays(Source):
    """Values and slopes given on the grid (an identification's test signal, a test's input)."""

    def __init__(self, values: np.ndarray, slopes: np.ndarray):
        super().__init__(1.0, len(values))
        self.values, self.slopes = np.asarray(values, dtype=float), np.asarray(slopes, dtype=float)

    def chunks(self, size: int) -> Iterator[Chunk]:
        for k0 in range(0, self.n_points, size):
            yield {"": (self.values[k0:k0 + size], self.slopes[k0:k0 + size])}


class Record(Source):
    def __init__(self, tau, n_points, file, scale=1.0):
        super().__init__(tau, n_points, scale)
        self.t, self.a = read_record(file)

    def at(self, t):
        values, slopes = _piecewise_linear(self.t, self.a, t)
        at_rest = t > self.t[-1]  # after its last sample the ground is at rest (records start at 0: read_record)
        values[at_rest] = slopes[at_rest] = 0.0
        return {"": (self.scale * values, self.scale * slopes)}

    def surely_finite(self):  # interpolated values and slopes stay within the record's (x4: rounding)
        with np.errstate(all="ignore"):
            return bool(np.all(np.isfinite(4 * self.scale * self.a))
                        and np.all(np.isfinite(4 * self.scale * np.diff(self.a) / np.diff(self.t))))


class Chirp(Source):
    """sin(2 pi (f1 t + (f2 - f1) t^2 / (2 T))), the Simulink Chirp Signal block."""

    def __init__(self, tau, n_points, f1, f2, T, scale=1.0):
        super().__init__(tau, n_points, scale)
        self.f1, self.f2, self.T = f1, f2, T

    def at(self, t):
        phase = 2 * np.pi * (self.f1 * t + (self.f2 - self.f1) * t**2 / (2 * self.T))
        rate = 2 * np.pi * (self.f1 + (self.f2 - self.f1) * t / self.T)
        return {"": (self.scale * np.sin(phase), self.scale * np.cos(phase) * rate)}

    def surely_finite(self):
        t_end = (self.n_points - 1) * self.tau
        with np.errstate(all="ignore"):
            phase = 2 * np.pi * (abs(self.f1) * t_end + abs(self.f2 - self.f1) * t_end**2 / (2 * self.T))
            rate = 2 * np.pi * max(abs(self.f1), abs(self.f1 + (self.f2 - self.f1) * t_end / self.T))
            return bool(np.isfinite(4 * phase) and np.isfinite(4 * self.scale * rate))


class _Samples:
    """Samples i = 0, 1, ... drawn in order from an iterator of chunks; ``get(i0, i1)`` gives samples i0..i1-1
    (asked in increasing order), drawing more as needed and forgetting those before i0."""

    def __init__(self, chunks: Iterator[np.ndarray]):
        self.first, self.data, self.chunks = 0, np.zeros(0), chunks

    def get(self, i0: int, i1: int) -> np.ndarray:
        while self.first + len(self.data) < i1:
            self.data = np.concatenate([self.data, next(self.chunks)])
        self.data, self.first = self.data[i0 - self.first:], i0
        return self.data[:i1 - i0]


class WhiteNoise(Source):
    """Band-limited white noise as Simulink's block makes it: samples sqrt(power / Ts) N(0, 1) held for Ts
    (slope 0). With ``cutoff`` (Hz) the samples pass a causal 4th-order Butterworth low-pass and are joined
    linearly instead (a smooth signal for a smooth input)."""

    def __init__(self, tau, n_points, power, seed, sample_time=None, cutoff=None, scale=1.0, duration=None):
        super().__init__(tau, n_points, scale)
        self.power, self.seed, self.cutoff, self.ts = power, seed, cutoff, sample_time or tau
        self.n = int(np.floor((n_points - 1) * tau / self.ts + 1e-9)) + 2  # samples through the last point
        if cutoff is not None and not 0 < cutoff < 0.5 / self.ts:
            raise ExcitationError(f"white noise: cutoff {cutoff} Hz must lie between 0 and the Nyquist frequency "
                                  f"{0.5 / self.ts:g} Hz of the sample time")
        from scipy.signal import butter
        self.sos = None if cutoff is None else butter(4, cutoff, fs=1.0 / self.ts, output="sos")

    def _samples(self, size: int) -> Iterator[np.ndarray]:
        from scipy.signal import sosfilt
        rng, sos = np.random.default_rng(self.seed), self.sos
        state = None if sos is None else np.zeros((sos.shape[0], 2))
        for i0 in range(0, self.n, size):
            samples = np.sqrt(self.power / self.ts) * rng.standard_normal(min(size, self.n - i0))
            if sos is not None:
                samples, state = sosfilt(sos, samples, zi=state)
            yield samples

    def chunks(self, size):
        samples = _Samples(self._samples(max(size, 4096)))
        for k0 in range(0, self.n_points, size):
            t = np.arange(k0, min(k0 + size, self.n_points)) * self.tau
            if self.cutoff is None:
                index = np.minimum((t / self.ts + 1e-9).astype(np.int64), self.n - 1)
                values = samples.get(index[0], index[-1] + 1)[index - index[0]]
                slopes = np.zeros_like(values)
            else:  # the samples around the chunk: every segment a point falls in, and the one after it
                i0, i1 = max(0, int(t[0] / self.ts) - 2), min(self.n, int(t[-1] / self.ts) + 3)
                values, slopes = _piecewise_linear(np.arange(i0, i1) * self.ts, samples.get(i0, i1), t)
            yield {"": (self.scale * values, self.scale * slopes)}

    def surely_finite(self):  # |N(0, 1)| < 14 from 53-bit draws; the low-pass gains < 2
        with np.errstate(all="ignore"):
            level = 1e3 * abs(self.scale) * np.sqrt(self.power / self.ts)
            return bool(np.isfinite(level) and np.isfinite(level / self.ts))


class KanaiTajimi(Source):
    """A synthetic ground acceleration: white noise through the Kanai-Tajimi filter
    (2 zeta_g omega_g s + omega_g^2)/(s^2 + 2 zeta_g omega_g s + omega_g^2), under the envelope
    (t/rise)^2 -> 1 until rise + plateau -> exp decay to 5 % at ``duration``, scaled to |a|max = peak
    (the peak is found by a first pass over the run)."""

    def __init__(self, tau, n_points, omega_g, zeta_g, peak, duration, seed, rise=None, plateau=None, scale=1.0):
        from scipy.signal import cont2discrete
        super().__init__(tau, n_points, scale)
        self.rise = 0.1 * duration if rise is None else rise
        self.plateau = 0.4 * duration if plateau is None else plateau
        if not (self.rise > 0 and self.plateau >= 0 and self.rise + self.plateau < duration):
            raise ExcitationError(f"kanai_tajimi: need rise > 0, plateau >= 0 and rise + plateau < duration "
                                  f"({self.rise}, {self.plateau}, {duration})")
        self.peak, self.duration, self.seed = peak, duration, seed
        num, den = [2 * zeta_g * omega_g, omega_g**2], [1.0, 2 * zeta_g * omega_g, omega_g**2]
        b, self.a, _ = cont2discrete((num, den), tau, method="bilinear")
        self.b = np.ravel(b)
        with np.errstate(all="ignore"):
            top = np.max([np.max(np.abs(a)) for a in self._accelerations(CHECK_CHUNK)])  # NaN stays NaN
            self.factor = peak / top

    def _accelerations(self, size: int) -> Iterator[np.ndarray]:
        """The enveloped, filtered noise at every grid point, not yet scaled to the peak."""
        from scipy.signal import lfilter
        rng, state = np.random.default_rng(self.seed), np.zeros(max(len(self.a), len(self.b)) - 1)
        t2 = self.rise + self.plateau
        decay = -np.log(0.05) / (self.duration - t2)
        for k0 in range(0, self.n_points, size):
            t = np.arange(k0, min(k0 + size, self.n_points)) * self.tau
            filtered, state = lfilter(self.b, self.a, rng.standard_normal(len(t)) / np.sqrt(self.tau), zi=state)
            with np.errstate(over="ignore"):  # np.where computes both branches: (t / rise)^2 where it is not used
                envelope = np.where(t < self.rise, (t / self.rise) ** 2,
                                    np.where(t <= t2, 1.0, np.exp(-decay * (t - t2))))
            yield envelope * filtered * (t <= self.duration)

    def chunks(self, size):
        samples = _Samples(a * self.factor for a in self._accelerations(max(size, 4096)))
        for k0 in range(0, self.n_points, size):
            k1 = min(k0 + size, self.n_points)
            i0, i1 = min(k0, self.n_points - 2), min(self.n_points, k1 + 1)  # a segment, and the next point's
            values, slopes = _piecewise_linear(np.arange(i0, i1) * self.tau, samples.get(i0, i1),
                                               np.arange(k0, k1) * self.tau)
            yield {"": (self.scale * values, self.scale * slopes)}

    def surely_finite(self):
        with np.errstate(all="ignore"):
            return bool(np.isfinite(self.factor) and np.isfinite(4 * self.scale * self.peak / self.tau))


class Trajectory(Source):
    """The seed paper's designated trajectory for its Van der Pol example: white noise sqrt(P/Ts) N(0,1) at
    1/sample_rate, a minimum-order elliptic low-pass (f_pass, f_stop, 0.1 dB ripple, 80 dB attenuation) applied
    causally, and a cubic spline through the filtered samples for x_d, v_d, a_d (slopes: the spline's next
    derivative). The spline is built whole (its coefficients: 5 numbers per sample, held for the run)."""
    channels = ("x_d", "v_d", "a_d")

    def __init__(self, tau, n_points, power, seed, duration, sample_rate=1024.0, f_pass=3.0, f_stop=6.0, scale=1.0):
        from scipy.interpolate import CubicSpline
        from scipy.signal import ellip, ellipord, sosfilt
        super().__init__(tau, n_points, scale)
        if not 0 < f_pass < f_stop < sample_rate / 2:
            raise ExcitationError(f"trajectory: need 0 < f_pass < f_stop < sample_rate/2 ({f_pass}, {f_stop}, "
                                  f"{sample_rate})")
        ts = 1.0 / sample_rate
        n = int(np.ceil(max(duration, (n_points - 1) * tau) / ts)) + 1
        noise = np.sqrt(power / ts) * np.random.default_rng(seed).standard_normal(n)
        order, wn = ellipord(f_pass, f_stop, 0.1, 80.0, fs=sample_rate)
        x = sosfilt(ellip(order, 0.1, 80.0, wn, fs=sample_rate, output="sos"), noise)
        self.spline = CubicSpline(np.arange(n) * ts, x)

    def at(self, t):
        d = [self.scale * self.spline(t, k) for k in range(4)]
        return {"x_d": (d[0], d[1]), "v_d": (d[1], d[2]), "a_d": (d[2], d[3])}


def _piecewise_linear(t_samples: np.ndarray, samples: np.ndarray, t_grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    values = np.interp(t_grid, t_samples, samples)
    seg = np.clip(np.searchsorted(t_samples, t_grid, side="right") - 1, 0, len(t_samples) - 2)
    slopes = (samples[seg + 1] - samples[seg]) / (t_samples[seg + 1] - t_samples[seg])
    slopes[t_grid >= t_samples[-1]] = 0.0
    return values, slopes


@dataclass
class Kind:
    """An excitation kind: its source, the keys a scenario gives it (their types and ranges: the loader and
    the JSON Schema read them from here), its channels, how many samples it computes internally (the loader
    refuses counts that cannot be computed before computing any), whether it holds them for the run and the
    highest frequency it plays (the loader refuses one above the Nyquist frequency of tau)."""
    source: type
    description: str
    parameters: dict
    required: tuple
    samples: object = None   # (params, stop_time, tau) -> internal samples beyond the step grid
    holds_samples: bool = False
    top_frequency: object = None  # (params, stop_time) -> the highest frequency (Hz) it plays in the run

    @property
    def channels(self) -> tuple:
        return self.source.channels

    def schema(self, name: str) -> Mapping:
        return Mapping(description=self.description, noun=f"a{'n' if name[0] in 'aeiou' else ''} {name}",
                       fields={"type": Choice(options=(name,)), **self.parameters}, required=self.required)


def _positive(description: str, **more) -> Number:
    return Number(description=description, exclusive_minimum=0, **more)


SCALE = Number(description="factor applied to every value (the benchmark scales its records by 0.4)", default=1.0)
SEED = Number(description="seed of numpy.random.default_rng", integer=True, minimum=0)
KINDS = {  # adding a kind: its source above and one entry here (see docs/extending.md)
    "record": Kind(Record, "a recorded ground acceleration (m/s^2), linear between samples from t = 0, "
                   "then at rest", {
        "file": Text(description="CSV (a header naming time and acceleration with units, e.g. time_s,accel_m_s2; "
                                 "then time,value rows), PEER NGA .AT2 (in g) or a 2xN .mat; "
                                 "relative to the scenario file", meaning="a path to a record file"),
        "scale": SCALE}, ("file",)),
    "chirp": Kind(Chirp, "sin(2 pi (f1 t + (f2 - f1) t^2 / (2 T))), the Simulink Chirp Signal block", {
        "f1": Number(description="initial frequency (Hz)", minimum=0), "f2": Number(description="frequency at T (Hz)",
                                                                                  minimum=0),
        "T": _positive("time at which the frequency reaches f2 (s); the natural duration"), "scale": SCALE},
        ("f1", "f2", "T"), top_frequency=lambda p, stop: max(p["f1"], abs(p["f1"] + (p["f2"] - p["f1"]) * stop / p["T"]))),
    "white_noise": Kind(WhiteNoise, "band-limited white noise as Simulink makes it", {
        "power": _positive("noise power (PSD height)"), "seed": SEED,
        "sample_time": _positive("sample time (s), default tau"),
        "cutoff": _positive("optional Butterworth low-pass cut-off (Hz); the samples are then joined linearly"),
        "scale": SCALE, "duration": _positive("natural duration (s)")}, ("power", "seed"),
        samples=lambda p, stop, tau: stop / p.get("sample_time", tau)),
    "kanai_tajimi": Kind(KanaiTajimi, "synthetic ground acceleration: white noise through the Kanai-Tajimi filter", {
        "omega_g": _positive("ground frequency (rad/s)"), "zeta_g": _positive("ground damping ratio"),
        "peak": _positive("peak |acceleration| (m/s^2)"), "duration": _positive("duration (s)"), "seed": SEED,
        "rise": _positive("envelope rise time (s), default 0.1 duration"),
        "plateau": Number(description="envelope plateau (s), default 0.4 duration", minimum=0), "scale": SCALE},
        ("omega_g", "zeta_g", "peak", "duration", "seed")),
    "trajectory": Kind(Trajectory, "a designated motion x_d, v_d, a_d: filtered white noise and a cubic "
                       "spline (channels name.x_d, name.v_d, name.a_d)", {
        "power": _positive("noise power (m^2 s)"), "seed": SEED, "duration": _positive("duration (s)"),
        "sample_rate": _positive("noise sample rate (Hz)", default=1024.0),
        "f_pass": _positive("pass-band edge (Hz)", default=3.0), "f_stop": _positive("stop-band edge (Hz)", default=6.0),
        "scale": SCALE}, ("power", "seed", "duration"),
        samples=lambda p, stop, tau: max(p["duration"], stop) * p.get("sample_rate", 1024.0), holds_samples=True),
}
CHANNELS = {name: kind.channels for name, kind in KINDS.items() if kind.channels != ("",)}


def build(kind: str, params: dict, tau: float, n_points: int) -> Source:
    return KINDS[kind].source(tau, n_points, **params)


def natural_duration(kind: str, params: dict) -> float | None:
    if kind == "record":
        return float(read_record(params["file"])[0][-1])
    return params.get("T", params.get("duration"))
