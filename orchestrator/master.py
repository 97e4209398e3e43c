"""The master algorithm: wire FMUs, order the value propagation by direct feedthrough, step them all.

Semantics (``shared/spec/architecture.md``): at each communication point t_k every input is given its value
*at t_k* (outputs are read only after all inputs they depend on directly have been set), then every FMU steps
from t_k to t_{k+1}. Coupled inputs carry input derivatives over the step (per connection: ``exact`` from the
source's output derivatives, ``extrapolate`` from the last two values, or ``hold``). The master knows nothing
about any particular model.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import drivers, realtime as rt, stop
from .fmu import FMUError, LoadedFMU, free, instantiate, read_fmu

COUPLINGS = {"hold": drivers.HOLD, "extrapolate": drivers.EXTRAPOLATE, "exact": drivers.EXACT}
CHUNK = 4096  # communication points per call of the compiled loop (progress and Ctrl-C in between)


class WiringError(ValueError):
    """A connection that cannot work: unknown FMU or variable, wrong causality, loop, double driver."""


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
    excitations: dict[str, tuple[np.ndarray, np.ndarray]]  # name -> (values, slopes) on the step grid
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


@dataclass
class Interlock:
    """|signal (- minus)| >= limit at a communication point: abort the run there, or warn (count)."""
    signal: str
    limit: float
    action: str = "abort"          # abort | warn
    minus: str | None = None       # a tracking error: signal - minus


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
    stopped_by: str = ""                         # what set the stop flag (stop.cause_name), if anything did


def _split(ref: str) -> tuple[str, str]:
    name, dot, var = ref.partition(".")
    if not dot:
        raise WiringError(f"'{ref}' is not of the form fmu.variable")
    return name, var


class Wiring:
    """Connection tables for the drivers, from loaded (not yet instantiated) FMUs."""

    def __init__(self, system: System, fmus: dict[str, LoadedFMU]):
        self.system, self.fmus = system, fmus
        self.index = {name: k for k, name in enumerate(fmus)}
        self.excitation_index = {name: k for k, name in enumerate(system.excitations)}
        self.n_inner, self.fast = self._rates(system, fmus)
        resolved = [self._resolve(c) for c in system.connections]
        self._check_single_driver(resolved)
        self.order = self._order(resolved)

    @staticmethod
    def _rates(system: System, fmus) -> tuple[int, np.ndarray]:
        for name, rate in system.rates.items():
            if name not in fmus:
                raise WiringError(f"rate given for unknown FMU '{name}'")
            if not (isinstance(rate, int) and rate >= 1):
                raise WiringError(f"FMU '{name}': rate must be a positive integer, got {rate!r}")
        rates = {system.rates.get(name, 1) for name in fmus}
        inner = max(rates)
        if rates - {1, inner}:
            raise WiringError(f"one inner rate per run: FMUs step at tau or tau/{inner}, not at {sorted(rates)}")
        return inner, np.array([int(system.rates.get(name, 1) > 1) for name in fmus], dtype=np.int64)

    def _variable(self, ref: str, causality: str):
        name, var = _split(ref)
        if name not in self.fmus:
            raise WiringError(f"connection names unknown FMU '{name}' in '{ref}' (FMUs: {', '.join(self.fmus)})")
        v = self.fmus[name].variable(var)
        if v.causality != causality:
            raise WiringError(f"'{ref}' is a{'n' if v.causality[0] in 'aeiou' else ''} {v.causality}, "
                              f"a connection needs an {causality} there")
        if v.type != "Real":
            raise WiringError(f"'{ref}' is {v.type}; only Real variables can be connected")
        return name, v

    def _resolve(self, c: Connection) -> dict:
        dst_fmu, dst = self._variable(c.target, "input")
        dst_interpolates = self.fmus[dst_fmu].can_interpolate_inputs
        if c.source in self.excitation_index:
            kind, src_fmu, src, order = 0, c.source, None, 1
            best = "exact"
        else:
            src_fmu, src = self._variable(c.source, "output")
            kind, order = 1, min(self.fmus[src_fmu].max_output_derivative_order, 2)
            best = "exact" if order > 0 else "extrapolate"
        coupling = c.coupling or (best if dst_interpolates else "hold")
        if coupling not in COUPLINGS:
            raise WiringError(f"coupling '{coupling}' of {c.source} -> {c.target} is not one of {list(COUPLINGS)}")
        if coupling != "hold" and not dst_interpolates:
            raise WiringError(f"{c.target}: FMU '{dst_fmu}' cannot interpolate inputs (canInterpolateInputs is "
                              f"false); use coupling: hold")
        if coupling == "exact" and order == 0:
            raise WiringError(f"{c.source} -> {c.target}: FMU '{src_fmu}' provides no output derivatives "
                              f"(maxOutputDerivativeOrder = 0); use coupling: extrapolate")
        return {"kind": kind, "src_fmu": src_fmu, "src": src, "dst_fmu": dst_fmu, "dst": dst, "coupling": coupling,
                "order": order if coupling == "exact" else 0, "source": c.source, "target": c.target}

    @staticmethod
    def _check_single_driver(resolved: list[dict]) -> None:
        seen: dict[str, str] = {}
        for r in resolved:
            if r["target"] in seen:
                raise WiringError(f"input {r['target']} is driven twice: by {seen[r['target']]} and {r['source']}")
            seen[r["target"]] = r["source"]

    def _order(self, resolved: list[dict]) -> list[dict]:
        """Topological order of the connections by the FMUs' declared direct feedthrough."""
        feeds = {name: fmu.feedthrough() for name, fmu in self.fmus.items()}
        by_target = {r["target"]: k for k, r in enumerate(resolved)}
        needs: list[set[int]] = []
        for r in resolved:
            deps: set[int] = set()
            if r["kind"] == 1:
                for inp in feeds[r["src_fmu"]].get(r["src"].name, set()):
                    k = by_target.get(f"{r['src_fmu']}.{inp}")
                    if k is not None:
                        deps.add(k)
            needs.append(deps)
        done: list[int] = []
        remaining = set(range(len(resolved)))
        while remaining:
            ready = sorted(k for k in remaining if needs[k] <= set(done))
            if not ready:
                loop = sorted(remaining)
                names = ", ".join(f"{resolved[k]['source']} -> {resolved[k]['target']}" for k in loop)
                raise WiringError(f"algebraic loop through direct feedthrough: {names}")
            done.append(ready[0])
            remaining.discard(ready[0])
        return [resolved[k] for k in done]

    def interlock_table(self) -> tuple[np.ndarray, np.ndarray]:
        table = np.zeros((len(self.system.interlocks), 5), dtype=np.int64)
        limits = np.zeros(len(self.system.interlocks))
        for m, il in enumerate(self.system.interlocks):
            ends = []
            for ref in (il.signal, il.minus):
                ends += [0, -1] if ref is None else self._real_signal(ref, "interlock")
            table[m] = (*ends, drivers.ABORT if il.action == "abort" else drivers.WARN)
            limits[m] = il.limit
        return table, limits

    def _real_signal(self, ref: str, what: str) -> list[int]:
        """[FMU index, value reference] of a Real variable the loop reads."""
        name, var = _split(ref)
        if name not in self.fmus:
            raise WiringError(f"{what} names unknown FMU '{name}' in '{ref}'")
        v = self.fmus[name].variable(var)
        if v.type != "Real":
            raise WiringError(f"{what}: '{ref}' is {v.type}; only Real variables are read")
        return [self.index[name], v.valueReference]

    def fmu_log(self) -> list[str]:
        """The logged signals the driver reads from FMUs (excitations are known up front)."""
        return [ref for ref in self.system.log if ref not in self.excitation_index]

    def tables(self):
        ops = np.zeros((len(self.order), 8), dtype=np.int64)
        for j, r in enumerate(self.order):
            src = self.excitation_index[r["src_fmu"]] if r["kind"] == 0 else self.index[r["src_fmu"]]
            dst = self.index[r["dst_fmu"]]
            inner = 0 if not self.fast[dst] else 2 if r["kind"] == 1 and self.fast[src] else 1
            ops[j] = (r["kind"], src, -1 if r["src"] is None else r["src"].valueReference, dst,
                      r["dst"].valueReference, COUPLINGS[r["coupling"]], r["order"], inner)
        log_vars = np.zeros((len(self.fmu_log()), 2), dtype=np.int64)
        for j, ref in enumerate(self.fmu_log()):
            log_vars[j] = self._real_signal(ref, "log")
        return ops, log_vars


def load_fmus(system: System) -> dict[str, LoadedFMU]:
    return {name: read_fmu(name, path) for name, (path, _) in system.fmus.items()}


def run(system: System, driver: str = "numba", progress=None, realtime: dict | None = None,
        log_file: Path | None = None, outcome: np.ndarray | None = None,
        control: np.ndarray | None = None, log_buffer: np.ndarray | None = None) -> RunResult:
    """Run a system to its end or to the first failure; what was computed is always returned.

    realtime: options of ``realtime.Pacing`` (max_misses, max_lateness, cpu, priority): paced to the clock.
    log_file: keep the full-rate log in this memory-mapped .npy file instead of memory (long runs; and a
    process watching this one can read what was logged if it dies); the signals are then views of it.
    outcome: four int64 the loop keeps current at every step (points done, what stopped it, FMU, value
    reference), e.g. in memory shared with a watching process.
    control: the stop path's control block (``stop.py``), e.g. shared; signals set its flag during the loop.
    log_buffer: the log (rows x FMU signals logged) in the caller's memory, e.g. shared; signals are views."""
    timings: dict[str, float] = {}
    t_start = _time.perf_counter()
    fmus = load_fmus(system)
    wiring = Wiring(system, fmus)
    ops, log_vars = wiring.tables()
    interlocks, limits = wiring.interlock_table()
    trips = np.zeros((len(limits), 3))  # count, first point, value there
    stop_time = (system.n_points - 1) * system.tau
    try:
        for name, fmu in fmus.items():
            instantiate(fmu, system.fmus[name][1], 0.0, stop_time)
        timings["setup_s"] = _time.perf_counter() - t_start
        components = np.array([f.component for f in fmus.values()], dtype=np.int64)
        functions = np.array([f.function_addresses() for f in fmus.values()], dtype=np.int64)
        n_rows = (system.n_points - 1) // system.log_every + 1
        shape = (n_rows, len(log_vars))
        log = log_buffer if log_buffer is not None else \
            np.lib.format.open_memmap(log_file, mode="w+", dtype=np.float64, shape=shape) if log_file else np.zeros(shape)
        values = np.array([system.excitations[n][0] for n in system.excitations]).reshape(-1, system.n_points)
        slopes = np.array([system.excitations[n][1] for n in system.excitations]).reshape(-1, system.n_points)
        previous = np.zeros(len(ops))
        poly = np.zeros((len(ops), 4))  # value, d1, d2, orders set at t_k (multi-rate sub-steps evaluate it)
        outcome = np.zeros(4, dtype=np.int64) if outcome is None else outcome
        outcome[:] = 0
        buffers = np.zeros(1, dtype=np.uint32), np.zeros(1), np.zeros(1, dtype=np.int32)
        step = drivers.DRIVERS[driver]
        if driver == "numba":
            t0 = _time.perf_counter()
            drivers._compile_numba()
            timings["compile_s"] = _time.perf_counter() - t0
        control = stop.new_control() if control is None else control
        pacing = rt.Pacing(realtime, system.tau, system.n_points, control) if realtime is not None else None
        step_times = pacing.step_times if pacing else np.zeros((0, 2), dtype=np.int64)
        args = (components, functions, ops, values, slopes, log_vars, system.log_every, log, previous, outcome, *buffers,
                wiring.fast, wiring.n_inner, poly, interlocks, limits, trips, control, step_times)
        if pacing:
            step(0, 0, system.n_points, 0.0, system.tau, *args)  # no step: loads the compiled loop before the clock
            rt.warm_calls(functions, components, ops, log_vars)
            print(pacing.prepare((log, values, slopes, previous, poly, step_times)), flush=True)
        t_loop = _time.perf_counter()
        status, reason, stopped_by = _step_all(step, args, system, outcome, control, pacing, progress)
        if status == "failed":
            status, reason = "incomplete", _describe_failure(outcome, fmus, system, trips)
        stop.before_terminate(fmus, control)
        timings["loop_s"] = _time.perf_counter() - t_loop
        if pacing:
            timings["realtime"] = pacing.summary(int(outcome[0]))
        completed = int(outcome[0])
    finally:
        for fmu in fmus.values():
            free(fmu)
    # rows of the communication points that completed (each is logged before its step)
    rows = min(n_rows, (completed + system.log_every - 1) // system.log_every)
    time = np.arange(n_rows)[:rows] * system.log_every * system.tau
    logged = {ref: log[:rows, j] if log_file or log_buffer is not None else log[:rows, j].copy()
              for j, ref in enumerate(wiring.fmu_log())}
    signals = {ref: logged[ref] if ref in logged else system.excitations[ref][0][::system.log_every][:rows].copy()
               for ref in system.log}
    timings["total_s"] = _time.perf_counter() - t_start
    coupling = [{"from": r["source"], "to": r["target"], "coupling": r["coupling"], "order": r["order"]}
                for r in wiring.order]
    tripped = [{"signal": il.signal if il.minus is None else f"{il.signal} - {il.minus}", "limit": il.limit,
                "action": il.action, "count": int(trips[m, 0]),
                "first_time": None if trips[m, 0] == 0 else float(trips[m, 1] * system.tau),
                "first_value": None if trips[m, 0] == 0 else float(trips[m, 2])}
               for m, il in enumerate(system.interlocks)]
    return RunResult(time=time, signals=signals, completed_points=completed, status=status, reason=reason,
                     timings=timings, coupling=coupling, interlocks=tripped, stopped_by=stopped_by)


def _step_all(step, args, system: System, outcome, control, pacing, progress) -> tuple[str, str, str]:
    """The loop from t = 0 to the end or to a stop: in chunks (progress in between), or paced in one call (no
    Python between the steps). Returns (status, reason, stopped_by); status "failed": see the outcome."""
    k = 0
    with stop.signals_stop(control):
        if pacing:
            pacing.start()
        try:
            while k < system.n_points:
                step(k, system.n_points if pacing else min(k + CHUNK, system.n_points), system.n_points, 0.0,
                     system.tau, *args)
                k = int(outcome[0])
                if outcome[1] != drivers.DONE:
                    break
                if progress:
                    progress(k, system.n_points)
        finally:
            if pacing:
                pacing.finish()
    if outcome[1] == drivers.STOPPED:
        code = int(outcome[2])
        reason = rt.describe_loss(code, k, system.tau, control) if code in stop.LOST else \
            stop.describe(code, k, system.tau)
        return "incomplete", reason, stop.cause_name(code)
    return ("complete" if outcome[1] == drivers.DONE else "failed"), "", ""


def _describe_failure(outcome: np.ndarray, fmus: dict[str, LoadedFMU], system: System, trips: np.ndarray) -> str:
    k, kind, f, vr = (int(x) for x in outcome)
    where = f"at t = {k * system.tau:.6f} s (step {k})"
    if kind == drivers.INTERLOCK:
        il = system.interlocks[f]
        what = il.signal if il.minus is None else f"{il.signal} - {il.minus}"
        return f"interlock tripped: |{what}| = {abs(trips[f, 2]):.6g} reached the limit {il.limit:g} {where}"
    fmu = list(fmus.values())[f] if 0 <= f < len(fmus) else None
    if fmu is None:
        return f"stopped {where}"
    var = next((v.name for v in fmu.description.modelVariables if v.valueReference == vr and v.type == "Real"), None)
    if kind == drivers.NOT_FINITE:
        return f"FMU '{fmu.name}' output {var} is not finite {where}"
    what = "fmi2DoStep" if vr < 0 else f"access to {var}"
    return f"FMU '{fmu.name}' failed in {what} {where}: {fmu.last_error()}"


__all__ = ["System", "Connection", "RunResult", "run", "WiringError", "FMUError"]
