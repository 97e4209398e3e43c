"""System identification of a scenario's plant: ``rths identify``.

The plant FMU alone (the scenario's ``plant`` entry, as the lab has it before the test: for a benchmark
scenario intact and without the damper), driven through the ordinary master by a small band-limited command
(after a quiet lead-in that measures the displacement noise), with the scenario's interlocks on plant signals
active. The frequency response command -> x_m is the H1 estimate (Welch-averaged cross spectrum over input
spectrum, ``scipy.signal.csd`` / ``welch``) with its coherence; the seed's reformed plant is fitted to it
(``identify_fit``). Writes identification.json, frequency_response.csv and bode.png.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .scenario import ScenarioError

SIGNALS = ("random", "multisine", "chirp")
SEGMENT_S = 4.0    # Welch segment: 0.25 Hz resolution
LEAD_IN_S = 1.0    # zero command: the sensor noise alone
RAMP_S = 0.5       # cosine fade in and out of the test signal
CHECK_HZ = (1.0, 5.0, 10.0, 20.0)
MODEL = "G_pr(s) = d1 (1 + d2 s) / ((1 + d3 s)(s^2 + alpha2 s + alpha1)) e^(-s delay)"
D2_NOTE = ("fixed, not identified: the zero at 1/(2 pi d2) (1.5 kHz for the benchmark's 1.0595e-4 s) lies far "
           "above any band a displacement-controlled rig can be tested in; it is the command filter's "
           "high-frequency pole in the controller, a design choice")


@dataclass
class Settings:
    signal: str = "multisine"
    amplitude: float = 1e-3          # RMS of the command, m
    band: tuple[float, float] = (0.5, 20.0)  # Hz
    duration: float = 60.0           # s of test signal (after the lead-in)
    seed: int = 1
    delay: bool = False              # also fit a pure delay
    d2: float = 1.0595e-4            # s, fixed (see D2_NOTE)


def check_settings(s: Settings, tau: float) -> list[str]:
    """One line per unusable setting."""
    problems = []
    nyquist = 0.5 / tau
    if s.signal not in SIGNALS:
        problems.append(f"--signal: {s.signal!r} is not one of {list(SIGNALS)}")
    if not (s.amplitude > 0 and np.isfinite(s.amplitude)):
        problems.append(f"--amplitude: expected a positive RMS command in m, got {s.amplitude!r}")
    f1, f2 = s.band
    if not (0 < f1 < f2 < nyquist) or f1 < 2.0 / SEGMENT_S:
        problems.append(f"--band: expected {2.0 / SEGMENT_S:g} <= F1 < F2 < {nyquist:g} Hz, got {f1!r} {f2!r}")
    if not (s.duration >= 2 * SEGMENT_S + 2 * RAMP_S):
        problems.append(f"--duration: expected at least {2 * SEGMENT_S + 2 * RAMP_S:g} s (two Welch segments of "
                        f"{SEGMENT_S:g} s), got {s.duration!r}")
    return problems


def test_signal(s: Settings, tau: float) -> np.ndarray:
    """The command on the step grid: lead-in zeros, then the test signal (RMS = amplitude, faded in and out)."""
    n_lead, n = int(round(LEAD_IN_S / tau)), int(round(s.duration / tau))
    t = np.arange(n) * tau
    from scipy import signal
    f1, f2 = s.band
    if s.signal == "random":
        sos = signal.butter(4, [f1, f2], btype="bandpass", fs=1 / tau, output="sos")
        u = signal.sosfiltfilt(sos, np.random.default_rng(s.seed).standard_normal(n))
    elif s.signal == "multisine":  # every Welch bin in the band, Schroeder phases (low crest factor)
        freqs = np.arange(np.ceil(f1 * SEGMENT_S), np.floor(f2 * SEGMENT_S) + 1) / SEGMENT_S
        k = np.arange(1, len(freqs) + 1)
        phases = -np.pi * k * (k - 1) / len(freqs)
        u = np.sum(np.cos(2 * np.pi * freqs[:, None] * t[None, :] + phases[:, None]), axis=0)
    else:
        u = signal.chirp(t, f1, t[-1], f2, method="logarithmic")
    ramp = np.minimum(1.0, np.minimum(t, t[-1] - t) / RAMP_S)
    u = u * 0.5 * (1 - np.cos(np.pi * ramp))
    u *= s.amplitude / np.sqrt(np.mean(u ** 2))
    return np.concatenate([np.zeros(n_lead), u])


def plant_of(scenario, overrides: dict) -> tuple[Path, dict, dict]:
    """(FMU path, parameters, names) of the scenario's plant; names maps y_gc, x_m, F_m to its variables."""
    if "plant" not in scenario.system.fmus:
        raise ScenarioError([f"{scenario.path or '<scenario>'}: the scenario has no FMU named 'plant'"])
    path, parameters = scenario.system.fmus["plant"]
    mapping = (scenario.data.get("fmus", {}).get("plant") or {}).get("map") or {}
    from .check import variables_of
    present = variables_of(path)
    names = {k: mapping.get(k, k) for k in ("y_gc", "x_m", "F_m")}
    for key in ("y_gc", "x_m"):
        if names[key] not in present:
            raise ScenarioError([f"{scenario.path or '<scenario>'}: fmus.plant: the plant has no '{names[key]}' "
                                 f"({key} of the plant contract); identification drives y_gc and records x_m"])
    if names["F_m"] not in present:
        names.pop("F_m")
    return path, dict(parameters, **{k: v for k, v in overrides.items() if k in present}), names


def identification_system(scenario, settings: Settings, overrides: dict):
    """(System, names): the plant alone, its command input fed by the test signal, the scenario's plant
    interlocks active."""
    from .excitation import Arrays, Signal
    from .master import Connection, System
    tau = scenario.system.tau
    path, parameters, names = plant_of(scenario, overrides)
    u = test_signal(settings, tau)
    slopes = np.append(np.diff(u) / tau, 0.0)  # piecewise linear between the samples: no half-step lag
    log = ["command"] + [f"plant.{names[k]}" for k in ("x_m", "F_m") if k in names]
    interlocks = [il for il in scenario.system.interlocks
                  if il.signal.startswith("plant.") and (il.minus is None or il.minus.startswith("plant."))]
    system = System(fmus={"plant": (path, parameters)}, excitations={"command": Signal(Arrays(u, slopes))},
                    connections=[Connection("command", f"plant.{names['y_gc']}")], log=log, tau=tau,
                    n_points=len(u), interlocks=interlocks)
    return system, names


def frequency_response(u: np.ndarray, y: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """H1 = S_uy / S_uu (Welch, Hann, 50 % overlap) and the coherence, at every frequency of the grid."""
    from scipy import signal
    nperseg = int(round(SEGMENT_S / tau))
    f, s_uy = signal.csd(u, y, fs=1 / tau, nperseg=nperseg)
    _, s_uu = signal.welch(u, fs=1 / tau, nperseg=nperseg)
    _, coherence = signal.coherence(u, y, fs=1 / tau, nperseg=nperseg)
    with np.errstate(divide="ignore", invalid="ignore"):
        return f, s_uy / s_uu, coherence


def identify(scenario, settings: Settings, out: Path, overrides: dict | None = None, driver: str = "numba") -> dict:
    """Run the test, estimate, fit, write; returns the identification record (identification.json)."""
    from . import identify_fit
    from .master import run  # scipy.optimize: imported when an identification runs, not with the command line
    tau = scenario.system.tau
    problems = check_settings(settings, tau)
    if problems:
        raise ScenarioError(problems)
    system, names = identification_system(scenario, settings, overrides or {})
    result = run(system, driver=driver)
    if result.status != "complete":
        return {"status": "incomplete", "reason": result.reason}
    n_lead = int(round(LEAD_IN_S / tau))
    u, y = result.signals["command"], result.signals[f"plant.{names['x_m']}"]
    f_all, H_all, coh_all = frequency_response(u[n_lead:], y[n_lead:], tau)
    band = (f_all >= settings.band[0]) & (f_all <= settings.band[1])
    f, H, coh = f_all[band], H_all[band], coh_all[band]
    fitted = identify_fit.fit(f, H, coh, settings.d2, settings.delay)
    model = identify_fit.reformed_plant(f, **fitted.values)
    record = _record(scenario, settings, system, fitted, f, H, coh, model, y[:n_lead], result)
    out.mkdir(parents=True, exist_ok=True)
    (out / "identification.json").write_text(json.dumps(record, indent=2) + "\n")
    _write_response(out / "frequency_response.csv", f_all, H_all, coh_all, fitted)
    from .identify_plot import bode
    bode(out / "bode.png", f_all, H_all, coh_all, fitted, settings.band)
    return record


def _record(scenario, settings, system, fitted, f, H, coh, model, quiet, result) -> dict:
    from . import identify_fit
    parameters = {}
    for name in ("alpha1", "alpha2", "d1", "d2", "d3") + (("delay",) if settings.delay else ()):
        entry = {"value": fitted.values[name], "unit": identify_fit.UNITS[name]}
        if name in fitted.ci95:
            entry["ci95"] = fitted.ci95[name]
        else:
            entry.update(identified=False, note=D2_NOTE)
        parameters[name] = entry
    at = []
    for fc in CHECK_HZ:
        if settings.band[0] <= fc <= settings.band[1]:
            k = int(np.argmin(np.abs(f - fc)))
            g = identify_fit.reformed_plant(np.array([fc]), **fitted.values)[0]
            at.append({"f_hz": fc, "fitted": [float(abs(g)), float(np.degrees(np.angle(g)))],
                       "measured": [float(abs(H[k])), float(np.degrees(np.angle(H[k])))], "coherence": float(coh[k])})
    path, plant_parameters = system.fmus["plant"]
    return {
        "status": "complete", "model": MODEL, "parameters": parameters,
        "dc_gain": fitted.values["d1"] / fitted.values["alpha1"],
        "noise": {"sigma_x_m": float(np.std(quiet)), "lead_in_s": LEAD_IN_S},
        "fit": {**identify_fit.errors(f, H, model), "weighted_residual_rms": fitted.residual_rms,
                "converged": fitted.success, "points": int(len(f)), "min_coherence": float(coh.min()),
                "at": at},
        "band_hz": list(settings.band),
        "settings": {"signal": settings.signal, "amplitude_rms_m": settings.amplitude, "duration_s": settings.duration,
                     "seed": settings.seed, "segment_s": SEGMENT_S, "estimator": "H1, Welch (Hann, 50 % overlap)",
                     "weights": "sqrt(coherence / (1 - coherence) / f)", "fit_delay": settings.delay, "tau": system.tau},
        "plant": {"fmu": str(path), "parameters": {k: v for k, v in plant_parameters.items()
                                                   if isinstance(v, (int, float, bool))}},
        "scenario": str(scenario.path) if scenario.path else None,
        "interlocks": result.interlocks,
    }


def _write_response(path: Path, f, H, coh, fitted) -> None:
    from . import identify_fit
    g = identify_fit.reformed_plant(f, **fitted.values)
    rows = np.column_stack([f, np.abs(H), np.degrees(np.angle(H)), coh, np.abs(g), np.degrees(np.angle(g))])[1:]
    np.savetxt(path, rows, delimiter=",", fmt="%.9g", comments="",
               header="f_hz,measured_abs,measured_phase_deg,coherence,fitted_abs,fitted_phase_deg")
