"""The master algorithm: wire FMUs, order the value propagation by direct feedthrough, step them all.

Semantics: at each communication point t_k every input is given its value *at t_k* (outputs are read only
after all inputs they depend on directly have been set; a connection with ``delay`` takes its source's value
as it stands before any input of t_k is set), then every FMU steps from t_k to t_{k+1}. Coupled inputs carry
input derivatives over the step (per connection: ``exact`` from the source's output derivatives,
``extrapolate`` from the last two values, or ``hold``). At t = 0 the same propagation runs once in
initialisation mode, before fmi2ExitInitializationMode. The master knows nothing about any particular model;
``docs/any-fmu.md`` describes the options.
"""

from __future__ import annotations

import contextlib
import resource
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import drivers, excitation_window, log_ring, outcomes, realtime as rt, safe_stop, stop
from .excitation import Signal, initial_values
from .fmu import (FMUError, LoadedFMU, exit_initialisation, free, get_value, instantiate, read_fmu, reported,
                  set_value)
from .safe_stop import SafeStop
from .wiring import Wiring, WiringError  # noqa: F401  (WiringError: the master's public name)

CHUNK = 4096  # communication points per call of the compiled loop (progress and Ctrl-C in between)


@dataclass
class Connection:
    source: str            # "fmu.variable" or the name of an excitation
    target: str            # "fmu.variable"
    coupling: str | None = None  # hold | extrapolate | exact; None: the best the two ends support
    delay: bool = False          # take the source's value from the previous communication point (breaks loops)
    scale: float = 1.0           # target = scale * source + offset
    offset: float = 0.0
    convert: bool = False        # allow a Real <-> Integer/Boolean connection
    units: str | None = None     # "convert": derive scale and offset from the two ends' declared units


@dataclass
class System:
    """Everything the master needs, fully resolved."""
    fmus: dict[str, tuple[Path, dict]]           # name -> (FMU path, parameter/start values)
    excitations: dict[str, Signal]               # name (or name.channel) -> the signal, made chunk by chunk
    connections: list[Connection]
    log: list[str]                               # "fmu.variable" or the name of an excitation
    tau: float
    n_points: int                                # communication points t_k = k tau, k = 0 .. n_points-1
    log_every: int = 1
    rates: dict[str, int] = field(default_factory=dict)  # FMU -> steps per tau (1 if absent): one inner group
    interlocks: list["Interlock"] = field(default_factory=list)
    steps: dict[str, float] = field(default_factory=dict)       # FMU -> own communication step (s), k*tau or tau/k
    tolerances: dict[str, float] = field(default_factory=dict)  # FMU -> fmi2SetupExperiment tolerance
    coupling_scheme: str = "gauss_seidel"                       # gauss_seidel (ordered by feedthrough) | jacobi
    loop_solver: dict | None = None                             # {iterations, tolerance}: fixed point per step
    safe_stop: SafeStop | None = None                           # the plant's ramp after a stop (safe_stop.py)


@dataclass
class Interlock:
    """|signal (- minus)| >= limit at a communication point (held for ``window`` s, if given): abort the run
    there, or warn (count)."""
    signal: str
    limit: float
    action: str = "abort"          # abort | warn
    minus: str | None = None       # a tracking error: signal - minus
    window: float = 0.0            # s the condition must hold (at window / tau + 1 points in a row)
    label: str = ""                # what it guards (run.json, the summary)


@dataclass
class RunResult:
    time: np.ndarray
    signals: dict[str, np.ndarray]
    completed_points: int
    status: str                                  # complete | incomplete
    reason: str = ""
    timings: dict[str, float] = field(default_factory=dict)
    coupling: list[dict] = field(default_factory=list)  # resolved connections, in execution order
    interlocks: list[dict] = field(default_factory=list)  # each with its count and first trip
    ended_by: dict | None = None   # {"fmu", "time"} when an FMU ended the run (fmi2Discard + fmi2Terminated)
    warnings: dict = field(default_factory=dict)  # FMU -> fmi2Warning returns, logged warnings/errors (fmu.reported)
    stopped_by: str = ""                         # what set the stop flag (stop.cause_name), if anything did
    safe_stop: dict | None = None                # the ramp after the stop (safe_stop.ramp), with its log


def load_fmus(system: System) -> dict[str, LoadedFMU]:
    return {name: read_fmu(name, path) for name, (path, _) in system.fmus.items()}


def set_initial_inputs(wiring: Wiring, system: System) -> None:
    """Every connected input's t = 0 value, set in initialisation mode in the loop's order: an output is read
    (in initialisation mode) only after the inputs it depends on are set, as FMI 2.0 and fmpy do."""
    fmus = wiring.fmus
    at_zero = initial_values(system.excitations)

    def read(r) -> float:
        fmu = fmus[r["src_fmu"]]
        try:
            return get_value(fmu, r["src"])
        except Exception:
            raise FMUError(f"FMU '{fmu.name}' failed in initialisation mode reading {r['src'].name}: "
                           f"{fmu.last_error()}") from None

    def propagate(j: int, r: dict) -> float:
        value = at_zero[r["source"]] if r["source_kind"] == drivers.EXCITATION \
            else held[j] if j in held else read(r)
        if not np.isfinite(value):
            raise FMUError(f"{r['source']} is {value} at t = 0 (initialisation), feeding {r['target']}")
        target, value = fmus[r["dst_fmu"]], value * r["scale"] + r["offset"]
        try:
            set_value(target, r["dst"], value)
        except Exception:
            raise FMUError(f"FMU '{target.name}' refused {r['dst'].name} = {value!r} in initialisation mode: "
                           f"{target.last_error()}") from None
        return value

    held = {j: read(r) for j, r in enumerate(wiring.order) if r["delay"]}
    segments, (iterations, tolerance) = wiring.segments()
    for first, last, iterate in segments:
        last_pass = None
        for _ in range(int(iterations) if iterate else 1):  # an algebraic loop: iterated as in the loop
            values = [propagate(j, wiring.order[j]) for j in range(first, last)]
            if last_pass is not None and max(abs(a - b) for a, b in zip(values, last_pass)) <= tolerance:
                break
            last_pass = values


def start_fmus(system: System, fmus: dict[str, LoadedFMU], wiring: Wiring) -> None:
    """Instantiate and initialise every FMU: set up (tolerance), parameters, connected inputs at t = 0."""
    stop_time = (system.n_points - 1) * system.tau
    for name, fmu in fmus.items():
        instantiate(fmu, system.fmus[name][1], 0.0, stop_time, tolerance=system.tolerances.get(name),
                    initialise=False)
    set_initial_inputs(wiring, system)
    for fmu in fmus.values():
        exit_initialisation(fmu)


def loop_arrays(system: System, wiring: Wiring, fmus: dict[str, LoadedFMU], log: np.ndarray,
                outcome: np.ndarray, trips: np.ndarray, warnings: np.ndarray, window,
                control: np.ndarray | None = None, step_times: np.ndarray | None = None) -> drivers.LoopArgs:
    """The arguments of ``drivers._loop`` after (k_begin, k_end, n_points, t0, h), for started FMUs; window:
    the excitations' (``excitation_window.Window``), control: the stop path's block (``stop.py``), step_times:
    the pacing's record (none: not paced)."""
    ops, log_vars = wiring.tables()
    typed, gains, delayed, refresh = wiring.general_tables()
    interlocks, limits = wiring.interlock_table()
    segments, loop_limits = wiring.segments()
    return drivers.LoopArgs(
        components=np.array([f.component for f in fmus.values()], dtype=np.int64),
        functions=np.array([f.function_addresses() for f in fmus.values()], dtype=np.int64),
        ops=ops, src_values=window.values, src_slopes=window.slopes, log_vars=log_vars, every=system.log_every,
        log=log, previous=np.zeros(len(ops)), outcome=outcome, vr_buf=np.zeros(1, dtype=np.uint32),
        val_buf=np.zeros(1), order_buf=np.zeros(1, dtype=np.int32), fast=wiring.fast, n_inner=wiring.n_inner,
        poly=np.zeros((len(ops), 4)),  # value, d1, d2, orders set at t_k (multi-rate sub-steps evaluate it)
        interlocks=interlocks, limits=limits, trips=trips, typed=typed, gains=gains, delayed=delayed,
        delay_values=np.zeros(len(ops)), int_buf=np.zeros(1, dtype=np.int32), warnings=warnings,
        period=wiring.period, refresh=refresh, segments=segments, loop_limits=loop_limits,
        loop_prev=np.zeros(len(ops)), control=stop.new_control() if control is None else control,
        step_times=np.zeros((0, 2), dtype=np.int64) if step_times is None else step_times)


def run(system: System, driver: str = "numba", progress=None, realtime: dict | None = None,
        log_file: Path | None = None, outcome: np.ndarray | None = None,
        control: np.ndarray | None = None, ring: np.ndarray | None = None,
        wiring: Wiring | None = None, on_log=None) -> RunResult:
    """Run a system to its end or to the first failure; what was computed is always returned.

    realtime: options of ``realtime.Pacing`` (max_misses, max_lateness, cpu, priority): paced to the clock.
    log_file: the file the log ring is drained to as the run goes (``log_ring.py``; default: a temporary
    file); the signals are read-only memory-mapped views of it.
    outcome: ``drivers.OUTCOME_SLOTS`` int64 the loop keeps current at every step (points done, what stopped
    it, FMU, value reference; the rows drained), e.g. in memory shared with a watching process.
    control: the stop path's control block (``stop.py``), e.g. shared; signals set its flag during the loop.
    ring: the log ring in the caller's memory (shared with it), which the caller drains (``isolate.py``):
    the result then has no signals.
    wiring: the system's wiring as the loader built and checked it (``Scenario.wiring``); built here if None.
    on_log(ring): called with the log ring before the loop starts (a monitor reading it)."""
    timings: dict[str, float] = {}
    t_start = _time.perf_counter()
    wiring = wiring or Wiring(system, load_fmus(system))
    fmus = wiring.fmus
    trips = np.zeros((len(system.interlocks), 4))  # count, first point, value there, points in a row
    warnings = np.zeros(len(fmus), dtype=np.int64)
    outcome = np.zeros(drivers.OUTCOME_SLOTS, dtype=np.int64) if outcome is None else outcome
    control = stop.new_control() if control is None else control
    writer, ended_by = None, None
    with stop.fmu_calls_end_after_a_stop(stop.grace_seconds(system)):  # none left hanging after a stop
        try:
            start_fmus(system, fmus, wiring)
            timings["setup_s"] = _time.perf_counter() - t_start
            outcome[:] = 0
            window = excitation_window.Window(system.excitations, system.n_points, system.tau, outcome, control)
            window.fill()
            if ring is None:
                ring = np.zeros(log_ring.shape(system, len(wiring.log_columns())))
                writer = log_ring.Writer(ring, outcome, control, system.log_every, log_file)
            if on_log:
                on_log(ring)
            status, reason, stopped_by, completed, safe = _run_loop(system, driver, realtime, wiring, ring, writer,
                                                                    window, outcome, control, trips, warnings,
                                                                    progress, timings)
            if status == "terminated":
                status, (ended_by, reason) = "complete", outcomes.ended(outcome, fmus, system)
            elif status == "failed":
                status, reason = "incomplete", outcomes.describe_failure(outcome, fmus, system, trips)
                stopped_by = outcomes.FAILURES.get(int(outcome[1]), "fmu error")
            fmu_warnings = reported(fmus, warnings)  # before free: the messages stay
        finally:
            for fmu in fmus.values():
                free(fmu)
    time, signals = None, {}  # with the caller's ring: the caller drains it and reads the signals
    if writer is not None:
        time, signals = log_ring.signals(system, wiring, writer.drained(), completed)
        writer.close()  # the memory maps stay valid
    timings["total_s"] = _time.perf_counter() - t_start
    return RunResult(time=time, signals=signals, completed_points=completed, status=status, reason=reason,
                     timings=timings, coupling=wiring.describe(), interlocks=outcomes.tripped(system, trips),
                     ended_by=ended_by, warnings=fmu_warnings, stopped_by=stopped_by, safe_stop=safe)


def _run_loop(system: System, driver: str, realtime, wiring: Wiring, ring, writer, window, outcome, control, trips,
              warnings, progress, timings) -> tuple[str, str, str, int, dict | None]:
    """Compile, prepare the pacing, step (the writer drains the ring in a thread meanwhile; paced, a feeder
    thread fills the excitations' window and one drains the step record), then the safe stop's ramp of the
    plant. Returns (status, reason, stopped_by, points completed, the ramp's record)."""
    step = drivers.DRIVERS[driver]
    if driver == "numba":
        t0 = _time.perf_counter()
        drivers._compile_numba()
        timings["compile_s"] = _time.perf_counter() - t0
    pacing = rt.Pacing(realtime, system.tau, system.n_points, control) if realtime is not None else None
    args = loop_arrays(system, wiring, wiring.fmus, ring, outcome, trips, warnings, window, control,
                       pacing.step_times if pacing else None)
    # the threads start before the pacing pins this thread and raises its priority: they keep neither
    with writer.in_thread() if writer else contextlib.nullcontext(), \
            window.in_thread() if pacing else contextlib.nullcontext(), \
            pacing.record.in_thread(outcome) if pacing else contextlib.nullcontext():
        if pacing:
            step(0, 0, system.n_points, 0.0, system.tau, *args)  # no step: loads the compiled loop before the clock
            rt.warm_calls(args.functions, args.components, args.ops, args.log_vars)
            print(pacing.prepare((ring, args.src_values, args.src_slopes, args.previous, args.poly,
                                  pacing.step_times)), flush=True)
        t_loop = _time.perf_counter()
        status, reason, stopped_by = _step_all(step, args, system, outcome, control, pacing, progress, writer,
                                               window)
    timings["loop_s"] = _time.perf_counter() - t_loop
    safe = safe_stop.ramp(system, wiring, args, outcome, pacing is not None)  # the stop sequence's ramp
    timings["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # of the FMUs' process
    if pacing:
        timings["realtime"] = pacing.summary(int(outcome[0]))
    return status, reason, stopped_by, int(outcome[0]), safe


def _step_all(step, args, system: System, outcome, control, pacing, progress, writer,
              window) -> tuple[str, str, str]:
    """The loop from t = 0 to the end or to a stop: in chunks (the excitations filled and progress shown in
    between; a full log ring: wait for the writer, go on at the same point), or paced in one call (no Python
    between the steps). Returns (status, reason, stopped_by); status "failed" or "terminated" (an FMU ended
    the run): see the outcome."""
    k = 0
    with stop.signals_stop(control):
        if pacing:
            pacing.start()
        try:
            while k < system.n_points:
                if not pacing:
                    window.fill()
                step(k, system.n_points if pacing else min(k + CHUNK, system.n_points), system.n_points, 0.0,
                     system.tau, *args)
                k = int(outcome[0])
                if outcome[1] == drivers.WAIT:  # the log ring was full, or point k not filled yet (filled above)
                    if k < outcome[drivers.FILLED]:
                        log_ring.wait_for_writer(outcome, control, writer, len(args.log), system.log_every)
                    outcome[1] = drivers.DONE
                    continue
                if outcome[1] != drivers.DONE:
                    break
                if progress:
                    progress(k, system.n_points)
        finally:
            if pacing:
                pacing.finish()
    if outcome[1] == drivers.STOPPED:
        code = int(outcome[2])
        if code in stop.LOST:
            reason = rt.describe_loss(code, k, system.tau, control)
        elif code in (stop.LOG_BEHIND, stop.LOG_FAILED):
            reason = log_ring.describe(code, k, system.tau, len(args.log), writer.error if writer else "")
        elif code == stop.EXCITATIONS_BEHIND:
            reason = excitation_window.describe(k, system.tau, window.error)
        else:
            reason = stop.describe(code, k, system.tau)
        return "incomplete", reason, stop.cause_name(code)
    if outcome[1] == drivers.TERMINATED:
        return "terminated", "", ""
    return ("complete" if outcome[1] == drivers.DONE else "failed"), "", ""


__all__ = ["System", "Connection", "RunResult", "run", "WiringError", "FMUError"]
