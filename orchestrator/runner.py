"""One hybrid test from a scenario to a results folder: load, check, run, evaluate, store."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from . import results
from .benchmark import criteria as j_criteria, tracking
from .fmu import FMUError, read_fmu
from .master import RunResult, Wiring, WiringError, load_fmus, run
from .scenario import Scenario, ScenarioError, load

BIG_LOG_BYTES = 64 << 20  # a full-rate log larger than this goes to a memory-mapped file in the results folder


class ResultsError(OSError):
    """The results could not be written (disk full, permissions); the message names the folder."""


def builtin_fmu(name: str) -> Path:
    from fmus.build import fmu_path  # builds the FMU if it is missing or stale
    return fmu_path(name)


def load_scenario(source, sets=()) -> Scenario:
    """A scenario YAML file, a mapping, or an SSP package (.ssp, e.g. one that rths export-ssp wrote)."""
    if isinstance(source, (str, Path)) and Path(source).suffix.lower() == ".ssp":
        from .ssp import import_ssp
        scenario = load(import_ssp(Path(source)), sets, builtin_fmu=builtin_fmu)
        scenario.path = Path(source)
        return scenario
    return load(source, sets, builtin_fmu=builtin_fmu)


def run_scenario(scenario: Scenario, out: Path | None = None, driver: str = "numba", progress=None,
                 realtime: dict | None = None, isolate: bool = False, monitor=None):
    """Returns (run record, criteria or None). Raises ScenarioError for input that cannot run.

    criteria (criteria.json) holds J1-J9 per displacement choice when evaluation.criteria is on, and the
    peak tracking errors under "tracking" when evaluation.tracking names signal pairs.

    isolate: the FMUs run in a child process; if it dies (an FMU crashing the process), the results up to the
    last completed chunk of steps are kept and the run is marked incomplete.

    monitor: a ``monitor.LiveMonitor`` (already serving): it reads the log as the run fills it."""
    folder = Path(out or scenario.output["folder"]).absolute()  # a relative folder is relative to the cwd
    system = scenario.system
    log_file = folder / "log.part.npy"
    big = system.n_points * (len(system.log) + 1) * 8 > BIG_LOG_BYTES
    try:
        fmus_info = {}
        for name, (path, _) in system.fmus.items():
            fmu = read_fmu(name, path)
            fmus_info[name] = {"path": str(path), "guid": fmu.guid, "sha256": fmu.sha256()}
        try:
            results.start(folder, scenario)
        except OSError as e:
            raise ResultsError(e.errno, f"cannot write the results folder {folder}: {e.strerror}") from None
        if isolate:
            result = _run_isolated(scenario, driver, progress, realtime, log_file, monitor)
        elif monitor:
            import _thread
            import numpy as np
            progress_shared = np.zeros(4, dtype=np.int64)
            monitor.attach(log_file, progress_shared, _thread.interrupt_main)
            result = run(system, driver=driver, progress=progress, realtime=realtime, log_file=log_file,
                         outcome=progress_shared)
        else:
            result = run(system, driver=driver, progress=progress, realtime=realtime, log_file=log_file if big else None)
        if monitor and monitor.stopped_by_operator:
            result.reason = result.reason.replace("(Ctrl-C)", "by the operator (the monitor's Stop button)")
    except (WiringError, FMUError) as e:
        raise ScenarioError([f"{scenario.path or '<scenario>'}: {e}"]) from None
    criteria = None
    if result.status == "complete":
        criteria = {}
        if scenario.evaluation.get("criteria"):
            criteria.update(j_criteria.evaluate(result.signals, scenario.evaluation, scenario.system.tau))
        if scenario.evaluation.get("tracking"):
            criteria["tracking"] = tracking.evaluate(result.signals, scenario.evaluation["tracking"])
        criteria = criteria or None
    try:
        record = results.write(folder, scenario, result, criteria, fmus_info)
    except OSError as e:
        results.mark_incomplete(folder, scenario, f"the results could not be written: {e.strerror or e}")
        raise ResultsError(e.errno, f"cannot write the results to {folder}: {e.strerror or e}") from None
    finally:
        result.signals.clear()  # views of the memory-mapped log: released before the file goes
        log_file.unlink(missing_ok=True)
    record["folder"] = str(folder)
    return record, criteria


def _run_isolated(scenario: Scenario, driver: str, progress, realtime, log_file: Path, monitor=None) -> RunResult:
    """master.run in a forked child that logs into a memory-mapped file and reports each finished chunk."""
    import multiprocessing as mp
    import pickle

    import numpy as np
    system = scenario.system
    ctx = mp.get_context("fork")  # the child starts with this process's state: nothing to import again
    shared = np.frombuffer(ctx.RawArray("q", 4), dtype=np.int64)  # the loop's outcome, current at every step
    reader, writer = ctx.Pipe(duplex=False)

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    def child():
        # Ctrl-C at a terminal reaches the whole process group: the child ignores it and stops only when the
        # parent passes it on (once, as SIGUSR1), so that it always gets to report how the run ended
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGUSR1, interrupt)
        outcome = run(system, driver=driver, realtime=realtime, log_file=log_file, outcome=shared)
        signal.signal(signal.SIGUSR1, signal.SIG_IGN)
        outcome.signals, outcome.time = {}, None  # the parent reads the log from the file
        writer.send_bytes(pickle.dumps(outcome))
        os._exit(0)

    process = ctx.Process(target=child, daemon=True)
    process.start()
    writer.close()
    if monitor:
        monitor.attach(log_file, shared, lambda: os.kill(process.pid, signal.SIGUSR1))
    payload = None

    def receive():  # read as soon as the child writes: a full pipe would keep it from exiting
        nonlocal payload
        try:
            if payload is None and reader.poll():
                payload = reader.recv_bytes()
        except EOFError:  # the child died before it could say how it ended
            pass

    try:
        while process.is_alive():
            receive()
            process.join(0.05)
            if progress:
                progress(int(shared[0]), system.n_points)
    except KeyboardInterrupt:
        os.kill(process.pid, signal.SIGUSR1)
        while process.is_alive():
            receive()
            process.join(0.05)
    receive()
    wiring = scenario.wiring or Wiring(system, load_fmus(system))  # the loader built and checked it
    log = np.load(log_file, mmap_mode="r") if log_file.exists() else np.zeros((0, len(wiring.fmu_log())))
    if payload is not None:
        result = pickle.loads(payload)
        completed = result.completed_points
    else:
        completed = int(shared[0])
        cause = (f"signal {signal.Signals(-process.exitcode).name}" if process.exitcode and process.exitcode < 0
                 else f"exit code {process.exitcode}")
        result = RunResult(time=np.zeros(0), signals={}, completed_points=completed, status="incomplete",
                           reason=f"the FMU process died ({cause}) after t = {completed * system.tau:.6f} s "
                                  f"(step {completed}); the results up to that step are kept",
                           coupling=wiring.describe())
    rows = min(len(log), (completed + system.log_every - 1) // system.log_every)
    result.time = np.arange(rows) * system.log_every * system.tau
    columns = wiring.typed_columns(log, rows, copy=False)
    result.signals = {ref: columns[ref] if ref in columns else system.excitations[ref][0][::system.log_every][:rows]
                      for ref in system.log}
    return result
