"""``rths run`` and what belongs to a run: its real-time flags, the live monitor, ``rths recover`` and
``rths monitor`` (the replay). The rest of the command line is in cli.py."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from .progress import long_run_notice, progress_display, saying
from .project_files import file_or_builtin


def cmd_run(args) -> int:
    from .benchmark import criteria as j_criteria, tracking
    from .benchmark.expand import shared_value_warnings
    from .cliargs import output_folder
    from . import stop
    from .runner import load_scenario, run_scenario
    output_folder(args.out)
    if args.monitor:
        _check_listen(args)
    with saying(f"loading and checking {args.scenario} (the FMUs it names are built if needed)"):
        scenario = load_scenario(Path(args.scenario), args.set)
    if args.out is None:  # the scenario's folder: the same check, before anything runs
        output_folder(scenario.output["folder"], f"{args.scenario}: output.folder")
    for line in shared_value_warnings(scenario.data, {n: p for n, (_, p) in scenario.system.fmus.items()}):
        print(f"rths: warning: {line}", file=sys.stderr)
    notice = long_run_notice(scenario.system)
    if notice:
        print(f"rths: note: {notice}", file=sys.stderr)
    if args.csv:
        scenario.output["format"] = "csv"
    if args.no_plots:
        scenario.output["plots"] = False
    realtime = _realtime_options(args)
    monitor = _start_monitor(scenario, args) if args.monitor else None
    if monitor is False:
        return EXIT_BAD_INPUT
    try:
        record, criteria = run_scenario(scenario, Path(args.out) if args.out else None, args.driver,
                                        progress=None if args.quiet or monitor else progress_display(Path(args.scenario).stem),
                                        realtime=realtime, isolate=not args.in_process, monitor=monitor)
    finally:
        if monitor:
            monitor.finish(*((record["status"], record["reason"]) if "record" in locals() else ("incomplete", "")))
    stop.ignore_signals()  # the run is over: a signal from now on changes neither its results nor its exit code
    if args.realtime and "realtime" in record["timings"]:
        from .realtime import summary_line
        print(summary_line(record["timings"]["realtime"]))
    if criteria and "measured" in criteria:
        print(j_criteria.table(criteria))
        note = ((scenario.data.get("provenance") or {}).get("reference") or {}).get("mismatch")
        if note:  # a drop-in plant: which reference J4-J9 used
            print(f"note: {note}")
    if criteria and "tracking" in criteria:
        print(tracking.table(criteria["tracking"]))
    for il in record.get("interlocks", []):
        if il["count"]:
            what = f"{il['signal']} ({il['label']})" if il.get("label") else il["signal"]
            points = f"{il['count']} communication point{'s' if il['count'] > 1 else ''}"
            print(f"rths: interlock {what} reached {il['limit']:g} at {points} "
                  f"(first at t = {il['first_time']:.4f} s, {il['action']})", file=sys.stderr)
    for name, entry in (record.get("fmu_warnings") or {}).items():  # one line per FMU, whatever it logged
        if entry.get("logged") and entry["logged_last"][-1] not in record["reason"]:  # not the failure's own line
            counts = ", ".join(f"{n} {status}" for status, n in entry["logged"].items())
            print(f"rths: FMU '{name}' logged {counts} (last: {entry['logged_last'][-1]})", file=sys.stderr)
    if record.get("safe_stop"):
        from .safe_stop import summary
        print(summary(record["safe_stop"]))
    print(f"results: {record['folder']}")
    return _exit_code(record)


def _exit_code(record: dict) -> int:
    from .stop import EXIT_CODES
    if record["status"] != "complete":
        print(f"rths: run stopped early: {record['reason']}", file=sys.stderr)
        return EXIT_CODES.get(record.get("stopped_by"), EXIT_FAILED)
    if record["reason"]:
        print(f"rths: {record['reason']}", file=sys.stderr)
    validity = record["validity"]
    print("valid: " + ("yes" if validity["valid"] else "NO"))
    if not validity["valid"]:
        for line in validity["failed"]:
            print(f"rths: the run is not valid: {line}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _realtime_options(args) -> dict | None:
    """The real-time flags; each needs --realtime. Bad values: one line, exit 2."""
    given = {"--cpu": args.cpu, "--priority": args.priority, "--max-misses": args.max_misses,
             "--max-lateness": args.max_lateness}
    problems = [f"{flag} needs --realtime" for flag, value in given.items() if value is not None and not args.realtime]
    import os
    if args.cpu is not None and args.cpu not in os.sched_getaffinity(0):
        problems.append(f"--cpu {args.cpu}: not one of the CPUs this process may use "
                        f"({', '.join(map(str, sorted(os.sched_getaffinity(0))))})")
    if args.priority is not None and not 0 <= args.priority <= 99:
        problems.append(f"--priority {args.priority}: SCHED_FIFO priorities are 1-99 (0: do not ask)")
    if args.max_misses is not None and args.max_misses < 1:
        problems.append(f"--max-misses {args.max_misses}: must be at least 1")
    if args.max_lateness is not None and not args.max_lateness > 0:
        problems.append(f"--max-lateness {args.max_lateness}: must be a positive number of seconds")
    if problems:
        from .scenario import ScenarioError
        raise ScenarioError(problems)
    if not args.realtime:
        return None
    return {"cpu": args.cpu, "priority": args.priority, "max_misses": args.max_misses,
            "max_lateness": args.max_lateness}


def cmd_recover(args) -> int:
    from .recover import RecoverError
    from .runner import recover_run
    try:
        record = recover_run(Path(args.folder))
    except RecoverError as e:
        print(f"rths: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"recovered {record['completed_points']} of {record['points']} communication points: {record['folder']}")
    return EXIT_OK


def _start_monitor(scenario, args):
    """The live monitor, serving before the run starts (False: it cannot listen, already said why)."""
    from .monitor import LiveMonitor
    try:
        return LiveMonitor(scenario, args.bind, args.port).start()
    except OSError as e:
        print(f"rths: --monitor: {e}", file=sys.stderr)
        return False


def _check_listen(args) -> None:
    """--bind / --port before anything runs: one line, exit 2."""
    from .monitor.server import listen_problem
    from .scenario import ScenarioError
    problem = listen_problem(args.bind, args.port)
    if problem:
        raise ScenarioError([problem])


def cmd_monitor(args) -> int:
    import time
    from .monitor import replay_server
    _check_listen(args)
    try:
        server = replay_server(Path(args.run_dir), args.bind, args.port).start()
    except ValueError as e:
        print(f"rths: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:
        print(f"rths: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"monitor: replay of {args.run_dir} at {server.url()} (Ctrl-C ends it)", file=sys.stderr, flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        server.close()
    return EXIT_OK


def _monitor_arguments(p: argparse.ArgumentParser) -> None:
    from .cliargs import port
    p.add_argument("--port", type=port, default=8765, metavar="P", help="the monitor's port (default 8765; 0: any free)")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDRESS",
                   help="the address the monitor listens on (default 127.0.0.1, this machine only; "
                        "0.0.0.0 exposes it to the network)")


def _add_realtime_flags(r) -> None:
    r.add_argument("--max-misses", type=int, metavar="N",
                   help="with --realtime: stop after N consecutive missed deadlines (default 200)")
    r.add_argument("--max-lateness", type=float, metavar="SECONDS",
                   help="with --realtime: stop when a step finishes more than SECONDS late (default 0.05)")
    r.add_argument("--cpu", type=int, metavar="N",
                   help="with --realtime: the CPU the FMU process runs on (default: the last one)")
    r.add_argument("--priority", type=int, metavar="P",
                   help="with --realtime: ask for SCHED_FIFO at priority P (default 80; 0: do not ask)")


def add_run_commands(sub) -> None:
    """The subcommands run, recover and monitor."""
    r = sub.add_parser("run", help="run a scenario YAML and print J1-J9")
    r.add_argument("scenario", type=file_or_builtin,
                   help="scenario YAML file, an SSP package (.ssp), or a built-in scenario's name (rths scenarios)")
    r.add_argument("--out", help="results folder (default: the scenario's output.folder)")
    r.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                   help="override a scalar, e.g. --set fmus.plant.parameters.voltage=1.5 (repeatable)")
    r.add_argument("--driver", choices=("numba", "python"), default="numba",
                   help="compiled loop (default) or the bit-identical Python fallback")
    r.add_argument("--csv", action="store_true", help="store time histories as CSV instead of Parquet")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--in-process", action="store_true",
                   help="run the FMUs in this process. It trades away the results: an FMU that crashes or calls "
                        "exit() then ends rths too (one line, exit 139 or 1; only the rows the log writer drained "
                        "are left, for rths recover). By default the FMUs run in a forked child, so that such an "
                        "FMU leaves the results so far (it costs nothing measurable)")
    r.add_argument("--isolate", action="store_true", help=argparse.SUPPRESS)  # the default; kept for scripts
    r.add_argument("--realtime", action="store_true",
                   help="pace the steps to the wall clock (absolute deadlines); timing statistics in run.json")
    _add_realtime_flags(r)
    r.add_argument("--monitor", action="store_true",
                   help="serve a live monitor page while the run goes (strip charts, interlocks, real-time "
                        "statistics, Stop); the URL with its Stop token is printed")
    _monitor_arguments(r)
    r.set_defaults(func=cmd_run)
    rc = sub.add_parser("recover", help="turn the log of a run whose rths process was killed into results")
    rc.add_argument("folder", help="the results folder of the killed run")
    rc.set_defaults(func=cmd_recover)
    mo = sub.add_parser("monitor", help="replay a stored (or interrupted) run in the monitor page, with a time slider")
    mo.add_argument("run_dir", help="a results folder of rths run")
    _monitor_arguments(mo)
    mo.set_defaults(func=cmd_monitor)
