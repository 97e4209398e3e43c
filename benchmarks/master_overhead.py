"""Master overhead per coupled step, as ratios measured in one run (the machines here are shared and noisy).

    python benchmarks/master_overhead.py [--seconds 10] [--repeat 3]

The system is the benchmark loop of El Centro, case 4, Intact w/o d (numerical substructure, plant,
adaptive controller, reference structure) over ``--seconds`` of simulated time. The same FMUs run under:

* the compiled loop (numba driver), the Python fallback driver, and a plain C master (``c_master.c``, the
  same loop over the same tables), all through ``orchestrator.master``'s tables;
* fmpy's ``FMU2Slave`` methods called from a Python loop (the usual way to script FMUs);
* ecospy and libcosimpy, two C++ co-simulation engines (Jacobi: inputs held, no excitation, so this part
  compares the per-step cost of the same FMUs, not trajectories);
* "FMU work only": every FMU steps, nothing is exchanged (C), which is subtracted to give the master's own
  overhead per step.

Then the wall time of a whole El Centro run (Damaged w/ d, 168,674 steps, 4 FMUs, criteria, storage, no
plots) in fresh processes. Results: printed, and written to build/benchmarks/master_overhead.json.
"""

from __future__ import annotations

import argparse
import ctypes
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
from orchestrator.fmu import free, instantiate  # noqa: E402
from orchestrator.master import Wiring, load_fmus  # noqa: E402
from orchestrator.runner import load_scenario  # noqa: E402

SCENARIO = REPO / "scenarios" / "elcentro_case4_damaged.yaml"
P = ctypes.c_void_p


def compile_c_master(folder: Path) -> ctypes.CDLL:
    lib_path = folder / "c_master.so"
    subprocess.run(["cc", "-O2", "-shared", "-fPIC", "-o", str(lib_path), str(Path(__file__).with_name("c_master.c")),
                    "-lm"], check=True)
    lib = ctypes.CDLL(str(lib_path))
    i64, f64 = ctypes.c_int64, ctypes.c_double
    lib.loop.argtypes = [i64, i64, i64, f64, f64, P, i64, P, P, i64, P, P, P, i64, i64, P, P, P]
    lib.steps_only.argtypes = [i64, i64, f64, f64, P, i64, P]
    return lib


def system(seconds: float, excitation: bool = True, hold: bool = False, h_max: float | None = None):
    sets = ["benchmark.structure=intact_without_damper", f"stop_time={seconds}"]
    scenario = load_scenario(SCENARIO, sets)
    s = scenario.system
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
    """Loaded, instantiated FMUs and the master's tables; freed afterwards."""
    fmus = load_fmus(s)
    wiring = Wiring(s, fmus)
    ops, log_vars = wiring.tables()
    for name, fmu in fmus.items():
        instantiate(fmu, s.fmus[name][1], 0.0, (s.n_points - 1) * s.tau)
    try:
        arrays = dict(
            components=np.array([f.component for f in fmus.values()], dtype=np.int64),
            functions=np.array([f.function_addresses() for f in fmus.values()], dtype=np.int64),
            ops=ops, log_vars=log_vars,
            values=np.array([s.excitations[n][0] for n in s.excitations]).reshape(-1, s.n_points),
            slopes=np.array([s.excitations[n][1] for n in s.excitations]).reshape(-1, s.n_points),
            log=np.full((s.n_points, len(log_vars)), np.nan), previous=np.zeros(len(ops)),
            outcome=np.zeros(4, dtype=np.int64), fast=np.zeros(len(fmus), dtype=np.int64),
            poly=np.zeros((len(ops), 4)))
        yield fmus, wiring, arrays
    finally:
        for fmu in fmus.values():
            free(fmu)


def time_driver(s, name: str, lib=None) -> float:
    """Seconds for the whole loop of one driver."""
    with prepared(s) as (fmus, wiring, a):
        buffers = np.zeros(1, dtype=np.uint32), np.zeros(1), np.zeros(1, dtype=np.int32)
        t0 = time.perf_counter()
        if name == "c":
            lib.loop(0, s.n_points, s.n_points, 0.0, s.tau, a["components"].ctypes.data, len(fmus),
                     a["functions"].ctypes.data, a["ops"].ctypes.data, len(a["ops"]), a["values"].ctypes.data,
                     a["slopes"].ctypes.data, a["log_vars"].ctypes.data, len(a["log_vars"]), 1, a["log"].ctypes.data,
                     a["previous"].ctypes.data, a["outcome"].ctypes.data)
        elif name == "fmu_only":
            lib.steps_only(0, s.n_points - 1, 0.0, s.tau, a["components"].ctypes.data, len(fmus),
                           a["functions"].ctypes.data)
            a["outcome"][0] = s.n_points
        elif name == "fmpy":
            fmpy_loop(s, fmus, wiring)
            a["outcome"][0] = s.n_points
        else:
            drivers.DRIVERS[name](0, s.n_points, s.n_points, 0.0, s.tau, a["components"], a["functions"], a["ops"],
                                  a["values"], a["slopes"], a["log_vars"], 1, a["log"], a["previous"], a["outcome"],
                                  *buffers, a["fast"], 1, a["poly"], np.zeros((0, 5), dtype=np.int64), np.zeros(0),
                                  np.zeros((0, 3)), np.zeros(32, dtype=np.int64), np.zeros((0, 2), dtype=np.int64))
        elapsed = time.perf_counter() - t0
        assert a["outcome"][0] == s.n_points and a["outcome"][1] == 0, (name, a["outcome"])
        return elapsed


def fmpy_loop(s, fmus, wiring) -> None:
    """The same semantics with fmpy's FMU2Slave methods, as a script would write it."""
    order = wiring.order
    slaves = {name: f.slave for name, f in fmus.items()}
    excitations = {name: s.excitations[name] for name in s.excitations}
    previous = [0.0] * len(order)
    log = [(slaves[wiring.fmu_log()[j].split(".")[0]], v) for j, v in enumerate(
        fmus[ref.split(".")[0]].variable(ref.split(".", 1)[1]).valueReference for ref in wiring.fmu_log())]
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


def fresh_process_runs(repeat: int) -> list[float]:
    walls = []
    with tempfile.TemporaryDirectory() as out:
        for _ in range(repeat + 1):  # the first also fills the compile cache if it is cold
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(SCENARIO), "--no-plots", "--quiet",
                            "--out", out], check=True, cwd=REPO, stdout=subprocess.DEVNULL)
            walls.append(time.perf_counter() - t0)
    return walls[1:]



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per measurement")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved repetitions (the best is reported)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        lib = compile_c_master(Path(tmp))
        s = system(args.seconds)
        steps = s.n_points - 1
        drivers._compile_numba()
        time_driver(system(0.01), "numba")  # load the compiled loop from the cache outside the measurement
        jacobi = system(args.seconds, excitation=False, hold=True)
        ns_step = system(args.seconds, excitation=False, hold=True, h_max=round(s.tau * 1e9) * 1e-9)
        # interleaved repetitions, best of each: on a shared machine the minimum is the least disturbed run
        samples: dict[str, list] = {}
        for rep in range(args.repeat):
            for name, run in (("fmu_only", lambda: time_driver(s, "fmu_only", lib)),
                              ("c", lambda: time_driver(s, "c", lib)), ("numba", lambda: time_driver(s, "numba")),
                              ("numba_held", lambda: time_driver(jacobi, "numba")),
                              ("fmu_only_held", lambda: time_driver(jacobi, "fmu_only", lib)),
                              ("ecospy", lambda: time_ecospy(jacobi)), ("libcosimpy", lambda: time_libcosim(ns_step)),
                              ("python", lambda: time_driver(s, "python")), ("fmpy", lambda: time_driver(s, "fmpy"))):
                if rep > 0 and name in ("python", "fmpy", "libcosimpy"):
                    continue  # slow and far off: once is enough
                samples.setdefault(name, []).append(run())
        median = {k: min(v) for k, v in samples.items() if all(isinstance(x, float) for x in v)}
        engines = {k: (median.pop(k) if k in median else samples[k][0]) for k in ("ecospy", "libcosimpy")}
    us = {k: 1e6 * v / steps for k, v in median.items()}
    overhead = {k: us[k] - us["fmu_only"] for k in ("c", "numba", "python", "fmpy")}
    report = {"steps": steps, "us_per_step": us, "master_overhead_us_per_step": overhead,
              "ratios": {"numba / c (total)": us["numba"] / us["c"],
                         "numba / c (overhead)": overhead["numba"] / overhead["c"],
                         "numba / python": us["numba"] / us["python"], "numba / fmpy": us["numba"] / us["fmpy"]}}
    for name, value in engines.items():
        if isinstance(value, float):
            report["us_per_step"][name] = 1e6 * value / steps
            report["ratios"][f"numba (held) / {name}"] = us["numba_held"] / report["us_per_step"][name]
        else:
            report[name] = value
    walls = fresh_process_runs(args.repeat)
    report["elcentro_fresh_process_s"] = {"median": statistics.median(walls), "best": min(walls), "all": walls}
    save("master_overhead", report)


if __name__ == "__main__":
    main()
