"""One hybrid test from a scenario to a results folder: load, check, run, evaluate, store."""

from __future__ import annotations

import contextlib
import os
import warnings
from pathlib import Path

import numpy as np

from . import drivers, log_ring, recover, results, stop
from .benchmark import criteria as j_criteria, tracking
from .fmu import FMUError, read_fmu
from .in_process_guard import guarded
from .isolate import run_isolated
from .master import WiringError, run
from .recover import RecoverError
from .scenario import Scenario, ScenarioError, load
from .yamlio import not_a_run_folder

class ResultsError(OSError):
    """The results could not be written (disk full, permissions); the message names the folder."""


def builtin_fmu(name: str) -> Path:
    from fmus.build import fmu_path  # builds the FMU if it is missing or stale
    return fmu_path(name)


def load_scenario(source, sets=()) -> Scenario:
    """A scenario YAML file, a mapping, or an SSP package (.ssp, e.g. one that rths export-ssp wrote)."""
    if isinstance(source, (str, Path)) and Path(source).suffix.lower() == ".ssp":
        from .ssp import load_ssp
        return load_ssp(Path(source), lambda data: load(data, sets, builtin_fmu=builtin_fmu))
    return load(source, sets, builtin_fmu=builtin_fmu)


def fmus_information(scenario: Scenario) -> dict:
    info = {}
    package = (scenario.data.get("provenance") or {}).get("ssp")
    for name, (path, _) in scenario.system.fmus.items():
        fmu = read_fmu(name, path)
        # an SSP's FMUs run from a temporary folder that is gone after the run: the package and the member
        where = {"package": package, "member": f"resources/{Path(path).name}"} if package else {"path": str(path)}
        info[name] = {**where, "guid": fmu.guid, "sha256": fmu.sha256()}
    return info


def run_scenario(scenario: Scenario, out: Path | None = None, driver: str = "numba", progress=None,
                 realtime: dict | None = None, isolate: bool = False, state=None, monitor=None):
    """Returns (run record, criteria or None). Raises ScenarioError for input that cannot run.

    criteria (criteria.json) holds J1-J9 per displacement choice when evaluation.criteria is on, and the
    peak tracking errors under "tracking" when evaluation.tracking names signal pairs.

    isolate: the FMUs run in a child process; if it dies (an FMU crashing the process), the results up to the
    last completed step are kept and the run is marked incomplete.
    state: a ``recover.state_block()`` the caller holds, e.g. a monitor whose Stop button calls
    ``stop.request_stop(state[recover.OUTCOME_SLOTS:])``.
    monitor: a ``monitor.LiveMonitor`` (already serving): it holds the state and reads the log as the run fills it.

    Every stop takes one path (``stop.py``): SIGINT, SIGTERM and SIGHUP set the stop flag, the loop stops at
    its next step, the results so far are written, run.json says why (``stopped_by``, ``reason``)."""
    folder = Path(os.path.abspath(out or scenario.output["folder"]))  # relative to the cwd; runs/../x is x
    system = scenario.system
    problem = recover.leftover(folder) or _no_room(folder, scenario)
    if problem:
        raise ScenarioError([problem])
    try:
        fmus_info = fmus_information(scenario)
        stop.load_handler()
        try:
            created = results.start(folder, scenario)
        except OSError as e:
            raise ResultsError(e.errno, f"cannot write the results folder {folder}: {e.strerror}") from None
        block = monitor.state if monitor else recover.state_block() if state is None else state
        outcome, control = block[:recover.OUTCOME_SLOTS], block[recover.OUTCOME_SLOTS:]
        with stop.python_signals_stop(control):
            try:
                on_log = monitor.attach if monitor else None
                if isolate:
                    result = run_isolated(system, driver, progress, realtime, folder, block, on_log, scenario.wiring)
                else:
                    with guarded(system.fmus, folder, outcome):  # an FMU ending the process: one line first
                        result = run(system, driver=driver, progress=progress, realtime=realtime, outcome=outcome,
                                     wiring=scenario.wiring, control=control, log_file=folder / recover.LOG_FILE,
                                     on_log=on_log)
            except (WiringError, FMUError) as e:
                results.discard(folder, created)  # input that cannot run: nothing written
                raise ScenarioError([f"{scenario.path or '<scenario>'}: {e}"]) from None
            except Exception as e:  # a failure of rths itself: run.json says so (not "running"), the log stays
                results.mark_incomplete(folder, scenario, f"rths failed during the run ({type(e).__name__}: {e})",
                                        "rths failed")
                raise
            criteria = _criteria(scenario, result)
            return _write(folder, scenario, result, criteria, fmus_info, block), criteria
    except (WiringError, FMUError) as e:
        raise ScenarioError([f"{scenario.path or '<scenario>'}: {e}"]) from None


def _no_room(folder: Path, scenario: Scenario) -> str | None:
    """The log (every point, drained to the folder as the run goes) and the time history it becomes (every
    ``log.every``-th point) must fit on the disk."""
    import shutil
    system = scenario.system
    stored = (system.n_points - 1) // scenario.output.get("every", 1) + 1
    needed = 8 * len(system.log) * (system.n_points + stored) + 8 * stored  # the log, the history and its time
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    free = shutil.disk_usage(existing).free
    if needed <= free:
        return None
    return (f"{folder}: the run logs {system.n_points:,} points of {len(system.log)} signals, "
            f"{needed / 2**30:,.3g} GiB with its time history, more than the {free / 2**30:,.3g} GiB free on this "
            f"disk: shorten stop_time, log fewer signals, or use another --out")


def _criteria(scenario: Scenario, result) -> dict | None:
    """J1-J9 and tracking of a complete run; criteria that cannot be computed (e.g. a run of a few steps) say
    why in the run's reason, and the results are written all the same."""
    if result.status != "complete":
        return None
    criteria = {}
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # a run too short for them: one reason below, not numpy's warnings
            if scenario.evaluation.get("criteria"):
                criteria.update(j_criteria.evaluate(result.signals, scenario.evaluation, scenario.system.tau))
            if scenario.evaluation.get("tracking"):
                criteria["tracking"] = tracking.evaluate(result.signals, scenario.evaluation["tracking"])
    except j_criteria.CriteriaError as e:  # signals they cannot be computed from: said plainly
        result.reason = f"the criteria could not be computed from {result.completed_points} communication points: {e}"
        return None
    except Exception as e:  # any other failure of the evaluation (of rths): the run itself is kept
        result.reason = (f"the criteria could not be computed from {result.completed_points} communication "
                         f"points ({type(e).__name__}: {e})")
        return None
    return criteria or None


def _write(folder: Path, scenario: Scenario, result, criteria, fmus_info, block=None, ended=None) -> dict:
    """The results; on a full disk run.json says incomplete and why, and the log file stays with how the loop
    ended (``ended``: kept from the first attempt when rths recover retries), for rths recover once there is room."""
    try:
        record = results.write(folder, scenario, result, criteria, fmus_info)
        if "realtime" in result.timings and scenario.output.get("plots", True):
            from .realtime import plot_histogram
            plot_histogram(result.timings["realtime"], folder / "realtime.png")
    except OSError as e:
        error = e.strerror or str(e)
        kept = (folder / recover.LOG_FILE).exists()
        if kept and block is not None:
            _save_state(folder, block)  # should even run.json fail, rths recover finds the loop's state
        results.mark_incomplete(folder, scenario, f"the results could not be written: {error}" +
                                (f"; the log is kept: free space, then rths recover {folder}" if kept else ""),
                                RESULTS_NOT_WRITTEN, (ended or _ending(result, error)) if kept else None)
        raise ResultsError(e.errno, f"cannot write the results to {folder}: {error}") from None
    finally:
        result.signals.clear()  # views of the memory-mapped log file: released before the file goes
    recover.remove_parts(folder)
    record["folder"] = str(folder)
    return record


RESULTS_NOT_WRITTEN = "results not written"
ENDING_FIELDS = ("status", "reason", "stopped_by", "completed_points", "ended_by", "interlocks", "warnings",
                 "timings", "safe_stop")  # how the loop ended: what run.json holds beside the log's rows


def _ending(result, write_error: str) -> dict:
    return {**{name: getattr(result, name) for name in ENDING_FIELDS}, "write_error": write_error}


def _save_state(folder: Path, block) -> bool:
    try:
        np.save(folder / recover.STATE_FILE, block)
        return True
    except OSError:
        (folder / recover.STATE_FILE).unlink(missing_ok=True)
        return False


def recover_run(folder: Path) -> dict:
    """rths recover: the results of a run whose rths process was killed, or whose results could not be written
    (a full disk), from its memory-mapped log."""
    folder = Path(folder).absolute()
    problem = not_a_run_folder(folder, "rths recover takes the folder a run wrote its results to (run.json, "
                                       "log.part.f64)")
    if problem:
        raise RecoverError(problem)
    record = recover.recoverable_record(folder)
    if record is None:
        raise RecoverError(f"{folder}: no run to recover: its run.json is unreadable, or says neither \"running\" "
                           f"nor \"incomplete\" with the log {recover.LOG_FILE} kept for rths recover (a run whose "
                           f"results were written has nothing to recover)")
    if recover.alive(record.get("pid")):
        raise RecoverError(f"{folder}: the run is still in progress (process {record['pid']})")
    where = Path(record.get("scenario_file") or ".").parent
    with contextlib.chdir(where if where.is_dir() else Path.cwd()):  # relative paths as the run saw them
        scenario = load_scenario(record["scenario"])
    scenario.output.update(record.get("output") or {})
    log = log_ring.read_log(folder / recover.LOG_FILE, len(scenario.wiring.log_columns()))
    if record.get("ended"):  # the loop ended, its results could not be written
        return _recover_unwritten(folder, scenario, log, record["ended"])
    block = _saved_state(folder / recover.STATE_FILE)
    if block is None:  # killed with the FMUs (in process, or both processes), or a state cut short: what was drained
        return _recover_drained(folder, scenario, log, record)
    reason = recover.reason_from_state(block, scenario.system.tau)
    result = recover.rebuild_result(scenario.system, log, int(block[0]),
                                    f"{reason}; the results up to there were recovered by rths recover", scenario.wiring)
    result.stopped_by = (stop.cause_name(int(block[2])) if block[1] == drivers.STOPPED
                         else record.get("stopped_by") or "killed")
    return _write(folder, scenario, result, None, fmus_information(scenario))


def _recover_unwritten(folder: Path, scenario: Scenario, log, ended: dict) -> dict:
    """The loop's own ending (run.json's ``ended``) with the rows it drained: the results it would have written."""
    drained = (len(log) - 1) * scenario.system.log_every + 1 if len(log) else 0
    completed = min(int(ended["completed_points"]), drained)
    note = f"its results could not be written at first ({ended['write_error']}); rths recover wrote them from the log"
    result = recover.rebuild_result(scenario.system, log, completed, "; ".join(filter(None, [ended["reason"], note])),
                                    scenario.wiring)
    for name in ("stopped_by", "ended_by", "interlocks", "warnings", "timings", "safe_stop"):
        setattr(result, name, ended[name])
    result.status = ended["status"] if completed == ended["completed_points"] else "incomplete"
    result.stopped_by = result.stopped_by or ("" if result.status == "complete" else RESULTS_NOT_WRITTEN)
    criteria = _criteria(scenario, result)
    return _write(folder, scenario, result, criteria, fmus_information(scenario), ended=ended)


def _saved_state(path: Path):
    """The state the FMU process saved when the rths process died, or None: none saved, or unreadable."""
    try:
        block = np.array(np.load(path, allow_pickle=False))
    except (OSError, ValueError, EOFError):
        return None
    return block if block.dtype == np.int64 and block.shape == (recover.OUTCOME_SLOTS + stop.CONTROL_SLOTS,) else None


def _recover_drained(folder: Path, scenario: Scenario, log, record: dict) -> dict:
    """A killed run that left no (readable) state, or a run rths failed in (run.json says why): only the rows
    its log writer had drained."""
    system = scenario.system
    if len(log) == 0:
        recover.remove_parts(folder)
        results.mark_incomplete(folder, scenario, "the rths process was killed before its log writer wrote a row; "
                                "nothing is left to recover", "killed")
        raise RecoverError(f"{folder}: the killed run left no log rows, nothing to recover; run.json now says "
                           f"incomplete")
    completed = (len(log) - 1) * system.log_every + 1  # the points of the rows drained
    why = (record["reason"] if record["status"] == "incomplete" else
           "the rths process was killed and the FMUs stopped with it, saving no state")
    result = recover.rebuild_result(system, log, completed, (
        f"{why}, after t = {(completed - 1) * system.tau:.6f} s; the {len(log):,} rows its log writer had written "
        f"were recovered by rths recover"), scenario.wiring)
    result.stopped_by = record.get("stopped_by") or "killed"
    return _write(folder, scenario, result, None, fmus_information(scenario))
