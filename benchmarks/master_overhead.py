"""Master overhead per coupled step, as ratios measured in one run (the machines here are shared and noisy).

    python benchmarks/master_overhead.py [--seconds 10] [--repeat 7]

The system is the benchmark loop of El Centro, case 4, Intact w/o d (numerical substructure, plant,
adaptive controller, reference structure) over ``--seconds`` of simulated time. The same FMUs run under:

* the compiled loop (numba driver), the Python fallback driver, and a plain C master (``c_master.c``, the
  same loop over the same tables), all through ``orchestrator.master``'s tables;
* fmpy's ``FMU2Slave`` methods called from a Python loop (the usual way to script FMUs);
* ecospy and libcosimpy, two C++ co-simulation engines (Jacobi: inputs held, no excitation, so this part
  compares the per-step cost of the same FMUs, not trajectories);
* the C master and the compiled loop (as it is, and with inputs held and no excitation) over the same tables
  with FMI functions that do nothing (``noop_*`` in ``c_master.c``): the master's own work per step. The
  FMUs' own work of the coupled run is the difference, e.g. C master minus C master over no-ops; a row's
  master overhead is the row minus the FMUs' work of its loop (held or not). (Stepping the FMUs with nothing
  exchanged does not measure their work in the coupled run: open loop, the adaptive controller's estimator
  decays into subnormal numbers, whose arithmetic is many times slower, and that "FMU work"
  came out above the C master's total.)

Every row is run once to warm up, then timed in each of ``--repeat`` interleaved repetitions; the best (the
minimum: on a shared machine the least disturbed run) is reported, with every sample. Then a whole El
Centro run (Damaged w/ d, 168,674 steps, 4 FMUs, criteria, storage, no plots) in fresh processes,
``--repeat`` times with the FMUs in the forked child (the default of `rths run`) and in-process: median and
best wall time, and the loop and compile times the run records. Results: printed, and written to
benchmarks/results/master_overhead.json
(`python benchmarks/report.py` turns them into docs/performance.md).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from report import save  # noqa: E402

from orchestrator import drivers  # noqa: E402
from orchestrator.fmu import free  # noqa: E402
from orchestrator.excitation_window import Window  # noqa: E402
from orchestrator.master import Wiring, load_fmus, loop_arrays, start_fmus  # noqa: E402
from orchestrator.runner import load_scenario  # noqa: E402

SCENARIO = REPO / "scenarios" / "elcentro_case4_damaged.yaml"
P = ctypes.c_void_p


def compile_c_master(folder: Path) -> ctypes.CDLL:
    lib_path = folder / "c_master.so"
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", "-o", str(lib_path), str(Path(__file__).with_name("c_master.c")),
                    "-lm"], check=True)
    lib = ctypes.CDLL(str(lib_path))
    i64, f64 = ctypes.c_int64, ctypes.c_double
    lib.loop.argtypes = [i64, i64, i64, f64, f64, P, i64, P, P, i64, P, P, P, i64, i64, P, P, P, P]
    return lib


# the no-op standing for each of fmu.STEP_FUNCTIONS (same signatures)
NOOPS = ("noop_set", "noop_get_real", "noop_step", "noop_set_der", "noop_get_der", "noop_set", "noop_get_int",
         "noop_set", "noop_get_int", "noop_status")


def noop_table(lib, functions: np.ndarray) -> np.ndarray:
    """A function table of the same shape whose every FMI function does nothing."""
    row = [ctypes.cast(getattr(lib, name), P).value for name in NOOPS]
    return np.array([row] * functions.shape[0], dtype=np.int64)


def system(seconds: float, excitation: bool = True, hold: bool = False, h_max: float | None = None):
    sets = ["benchmark.structure=intact_without_damper", f"stop_time={seconds}"]
    scenario = load_scenario(SCENARIO, sets)
    s = scenario.system
    s.interlocks = []  # the C master has none: both loops do the same work (the force clip's warn counter off)
    if not excitation:
        s.connections = [c for c in s.connections if c.source not in s.excitations]
        s.excitations = {}
    if hold:
        for c in s.connections:
            c.coupling = "hold"
    if h_max:
        s.fmus = {name: (path, dict(params, hMax=h_max)) for name, (path, params) in s.fmus.items()}
    return s


@contextmanager
def prepared(s):
    """Loaded, started FMUs, the master's wiring and the compiled loop's arguments (as master.run makes
    them); freed afterwards."""
    fmus = load_fmus(s)
    wiring = Wiring(s, fmus)
    log = np.full((s.n_points, len(wiring.log_columns())), np.nan)
    outcome, warnings = np.zeros(drivers.OUTCOME_SLOTS, dtype=np.int64), np.zeros(len(fmus), dtype=np.int64)
    start_fmus(s, fmus, wiring)
    window = Window(s.excitations, s.n_points, s.tau, outcome, np.zeros(32, dtype=np.int64), width=s.n_points)
    window.fill()  # the whole run: the C master reads values[signal * n_points + k]
    try:
        yield fmus, wiring, loop_arrays(s, wiring, fmus, log, outcome, np.zeros((len(s.interlocks), 4)), warnings,
                                        window)
    finally:
        for fmu in fmus.values():
            free(fmu)


def time_driver(s, name: str, lib=None, noop: bool = False) -> float:
    """Seconds for the whole loop of one driver; noop: every FMI function it calls does nothing."""
    with prepared(s) as (fmus, wiring, args):
        if noop:
            args = (args[0], noop_table(lib, args[1]), *args[2:])
        components, functions, ops, values, slopes, log_vars, every, log, previous, outcome = args[:10]
        warnings = args[-1]
        t0 = time.perf_counter()
        if name == "c":
            lib.loop(0, s.n_points, s.n_points, 0.0, s.tau, components.ctypes.data, len(fmus), functions.ctypes.data,
                     ops.ctypes.data, len(ops), values.ctypes.data, slopes.ctypes.data, log_vars.ctypes.data,
                     len(log_vars), 1, log.ctypes.data, previous.ctypes.data, outcome.ctypes.data,
                     warnings.ctypes.data)
        elif name == "fmpy":
            fmpy_loop(s, fmus, wiring)
            outcome[0] = s.n_points
        else:
            drivers.DRIVERS[name](0, s.n_points, s.n_points, 0.0, s.tau, *args)
        elapsed = time.perf_counter() - t0
        assert outcome[0] == s.n_points and outcome[1] == 0, (name, outcome)
        return elapsed


def fmpy_loop(s, fmus, wiring) -> None:
    """The same semantics with fmpy's FMU2Slave methods, as a script would write it."""
    order = wiring.order
    slaves = {name: f.slave for name, f in fmus.items()}
    excitations = {name: e.source.whole()[e.channel] for name, e in s.excitations.items()}
    previous = [0.0] * len(order)
    log = [(slaves[ref.split(".")[0]], fmus[ref.split(".")[0]].variable(ref.split(".", 1)[1]).valueReference)
           for ref in wiring.log_columns() if ref not in excitations]  # a logged excitation: nothing to read
    for k in range(s.n_points):
        t = k * s.tau
        for j, r in enumerate(order):
            dst, dvr = slaves[r["dst_fmu"]], r["dst"].valueReference
            if r["kind"] == 0:
                value = excitations[r["src_fmu"]][0][k]
            else:
                value = slaves[r["src_fmu"]].getReal([r["src"].valueReference])[0]
            dst.setReal([dvr], [value])
            if r["coupling"] == "extrapolate" and k > 0:
                dst.setRealInputDerivatives([dvr], [1], [(value - previous[j]) / s.tau])
            elif r["coupling"] == "exact" and r["kind"] == 0:
                dst.setRealInputDerivatives([dvr], [1], [excitations[r["src_fmu"]][1][k]])
            elif r["coupling"] == "exact":
                for n in range(1, r["order"] + 1):
                    d = slaves[r["src_fmu"]].getRealOutputDerivatives([r["src"].valueReference], [n])[0]
                    dst.setRealInputDerivatives([dvr], [n], [d])
            previous[j] = value
        for slave, vr in log:
            slave.getReal([vr])
        if k < s.n_points - 1:
            for slave in slaves.values():
                slave.doStep(t, s.tau)


def time_ecospy(s) -> float | str:
    try:
        from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
    except (ImportError, OSError) as e:
        return f"not available: {e}"
    EcosLib.set_log_level("warn")
    ss = EcosSimulationStructure()
    for name, (path, _) in s.fmus.items():
        ss.add_model(name, str(path))
    for c in s.connections:
        src, dst = c.source.split(".", 1), c.target.split(".", 1)
        ss.make_real_connection(f"{src[0]}::{src[1]}", f"{dst[0]}::{dst[1]}")
    params = {f"{name}::{k}": v for name, (_, p) in s.fmus.items() for k, v in p.items()}
    ss.add_parameter_set("p", params)
    sim = EcosSimulation(structure=ss, step_size=s.tau)
    sim.init(parameter_set="p")
    t0 = time.perf_counter()
    sim.step(s.n_points - 1)
    elapsed = time.perf_counter() - t0
    sim.terminate()
    return elapsed


def time_libcosim(s) -> float | str:
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimSlave import CosimLocalSlave
    except (ImportError, OSError) as e:
        return f"not available: {e}"
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_step_size(step_size=int(round(s.tau * 1e9)))
    index = {}
    for name, (path, params) in s.fmus.items():
        index[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
    from fmpy import read_model_description
    described = {name: {v.name: v for v in read_model_description(str(path)).modelVariables}
                 for name, (path, _) in s.fmus.items()}
    for name, (_, params) in s.fmus.items():
        for k, v in params.items():
            var = described[name][k]
            setter = {"Real": ex.real_initial_value, "Integer": ex.integer_initial_value,
                      "Boolean": ex.boolean_initial_value}[var.type]
            setter(index[name], var.valueReference, {"Real": float, "Integer": int, "Boolean": bool}[var.type](v))
    for c in s.connections:
        (sf, sv), (df, dv) = c.source.split(".", 1), c.target.split(".", 1)
        ex.connect_real_variables(index[sf], described[sf][sv].valueReference, index[df], described[df][dv].valueReference)
    t0 = time.perf_counter()
    ex.step(s.n_points - 1)
    return time.perf_counter() - t0


def fresh_process_runs(repeat: int) -> dict:
    """A whole El Centro run as a user starts it, ``repeat`` times each with the FMUs in the forked child (the
    default of `rths run`) and in-process, interleaved; wall time and the run's own loop and compile times."""
    runs: dict[str, dict[str, list[float]]] = {}
    with tempfile.TemporaryDirectory() as out:
        for rep in range(repeat + 1):  # the first also fills the compile cache if it is cold: not counted
            for mode, flags in (("forked_child", []), ("in_process", ["--in-process"])):
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(SCENARIO), "--no-plots",
                                "--quiet", "--out", out, *flags], check=True, cwd=REPO, stdout=subprocess.DEVNULL)
                wall = time.perf_counter() - t0
                timings = json.loads((Path(out) / "run.json").read_text())["timings"]
                if rep > 0:
                    row = runs.setdefault(mode, {"wall_s": [], "loop_s": [], "compile_s": []})
                    row["wall_s"].append(wall)
                    row["loop_s"].append(timings.get("loop_s", float("nan")))
                    row["compile_s"].append(timings.get("compile_s", float("nan")))
    return {mode: {key: {"median": statistics.median(v), "best": min(v), "all": v} for key, v in row.items()}
            for mode, row in runs.items()}


ROWS = ("c_noop", "c", "numba_noop", "numba", "python", "fmpy", "numba_held_noop", "numba_held", "ecospy",
        "libcosimpy")
# the FMUs' own work of a loop: (the loop, the same loop over no-ops); per row: which loop's FMU work it does
FMU_WORK = {"fmu_work": ("c", "c_noop"), "fmu_work_held": ("numba_held", "numba_held_noop")}
WORK_OF = {"c": "fmu_work", "numba": "fmu_work", "python": "fmu_work", "fmpy": "fmu_work",
           "numba_held": "fmu_work_held", "ecospy": "fmu_work_held", "libcosimpy": "fmu_work_held"}


def measure_loops(seconds: float, repeat: int, lib) -> tuple[int, dict[str, list], dict[str, str]]:
    """Seconds of every row, ``repeat`` interleaved repetitions of each (every row in every repetition)."""
    s = system(seconds)
    drivers._compile_numba()
    time_driver(system(0.0625), "numba")  # load the compiled loop from the cache outside the measurement
    jacobi = system(seconds, excitation=False, hold=True)
    ns_step = system(seconds, excitation=False, hold=True, h_max=round(s.tau * 1e9) * 1e-9)
    timers = {"c_noop": lambda: time_driver(s, "c", lib, noop=True), "c": lambda: time_driver(s, "c", lib),
              "numba_noop": lambda: time_driver(s, "numba", lib, noop=True), "numba": lambda: time_driver(s, "numba"),
              "python": lambda: time_driver(s, "python"), "fmpy": lambda: time_driver(s, "fmpy"),
              "numba_held_noop": lambda: time_driver(jacobi, "numba", lib, noop=True),
              "numba_held": lambda: time_driver(jacobi, "numba"), "ecospy": lambda: time_ecospy(jacobi),
              "libcosimpy": lambda: time_libcosim(ns_step)}
    samples: dict[str, list] = {name: [] for name in ROWS}
    unavailable: dict[str, str] = {}
    for rep in range(repeat + 1):  # repetition 0 warms caches and pages up for every row: not counted
        for name in ROWS:
            if name not in unavailable:
                value = timers[name]()
                if isinstance(value, str):
                    unavailable[name] = value
                elif rep > 0:
                    samples[name].append(value)
    return s.n_points - 1, {k: v for k, v in samples.items() if v}, unavailable


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per measurement")
    ap.add_argument("--repeat", type=int, default=7, help="interleaved repetitions of every row (the best is reported)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        steps, samples, unavailable = measure_loops(args.seconds, args.repeat, compile_c_master(Path(tmp)))
    # the best of the repetitions: on a shared machine the minimum is the least disturbed run
    best_us = {k: 1e6 * min(v) / steps for k, v in samples.items()}
    best_us.update({work: best_us[loop] - best_us[noop] for work, (loop, noop) in FMU_WORK.items()})
    # the master's own work: measured over no-ops where the loop can run them, else the row minus the FMUs' work
    overhead = {k: best_us[f"{k}_noop"] if f"{k}_noop" in best_us else best_us[k] - best_us[w]
                for k, w in WORK_OF.items() if k in best_us}
    ratios = {"numba / c (total)": best_us["numba"] / best_us["c"],
              "numba / c (overhead)": best_us["numba_noop"] / best_us["c_noop"],
              "FMU work / C master's total": best_us["fmu_work"] / best_us["c"],
              "numba / python": best_us["numba"] / best_us["python"], "numba / fmpy": best_us["numba"] / best_us["fmpy"]}
    for engine in ("ecospy", "libcosimpy"):
        if engine in best_us:
            ratios[f"numba (held) / {engine} (total)"] = best_us["numba_held"] / best_us[engine]
            ratios[f"numba (held) / {engine} (overhead)"] = overhead["numba_held"] / overhead[engine]
            ratios[f"{engine}: FMU work / total (lower bound of the total ratio)"] = (
                best_us["fmu_work_held"] / best_us[engine])
    report = {"seconds": args.seconds, "steps": steps, "repeat": args.repeat, "statistic": "best (minimum)",
              "us_per_step": best_us, "master_overhead_us_per_step": overhead, "ratios": ratios,
              "all_s": samples, "unavailable": unavailable,
              "elcentro_fresh_process": fresh_process_runs(args.repeat)}
    # the same ratio within each interleaved repetition: its spread shows how disturbed the machine was
    paired = sorted(n / c for n, c in zip(samples["numba"], samples["c"]))
    ratios["numba / c (total), per repetition"] = {"min": paired[0], "median": statistics.median(paired),
                                                   "max": paired[-1]}
    save("master_overhead", report)


if __name__ == "__main__":
    main()
