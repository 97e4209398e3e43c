"""The ``rths`` command line.

Exit codes: 0 success, 1 the run failed or stopped early, 2 bad input or usage, 3 a comparison outside
tolerance, 130 interrupted (SIGINT, Ctrl-C), 143 stopped by SIGTERM, 129 stopped by SIGHUP.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path

from .cli_run import add_run_commands
from .errors import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, EXIT_OUTSIDE_TOLERANCE  # noqa: F401
from .progress import progress_display
from .project_files import file_or_builtin


def cmd_identify(args) -> int:
    from .identify_cli import identify_command
    return identify_command(args)


def cmd_export_ssp(args) -> int:
    from .cliargs import output_file
    from .runner import load_scenario
    from .ssp_export import export_ssp
    output_file(args.out, "--out")
    out = export_ssp(load_scenario(Path(args.scenario), args.set), Path(args.out))
    print(f"wrote {out}")
    return EXIT_OK


def cmd_sweep(args) -> int:
    from .cliargs import output_folder
    from .sweep import run_sweep
    if args.address is not None and args.executor != "dask":
        from .errors import ScenarioError
        raise ScenarioError([f"--address {args.address}: a dask scheduler's address, only with --executor dask"])
    out = args.out if args.out is not None else Path("runs") / Path(args.sweep).stem
    output_folder(out)  # before any work; an empty --out is refused, not read as the working folder
    out = Path(out)
    try:
        shown = None if args.quiet else progress_display(Path(args.sweep).stem, unit="run", delay=0)
        rows, failed = run_sweep(Path(args.sweep), out, args.jobs, progress=shown, executor=args.executor,
                                 address=args.address)
    except KeyboardInterrupt as e:  # the runs in progress stopped and kept what they had; the table has them all
        from . import stop
        print(f"rths: sweep {stop.interrupted(e)}; the runs so far: {out / 'criteria.csv'}", file=sys.stderr)
        return stop.EXIT_CODES[stop.signal_name(e)]
    print((out / "criteria.md").read_text())
    invalid = sum(r.get("valid") == "no" for r in rows)
    print(f"{len(rows) - failed} of {len(rows)} runs complete" + (f", {invalid} of them invalid (listed apart)"
                                                                   if invalid else "") + f"; table: {out / 'criteria.csv'}")
    return EXIT_FAILED if failed else EXIT_OK


def cmd_map(args) -> int:
    from .cliargs import output_folder
    from .robustness import run_map
    out = args.out if args.out is not None else Path("runs") / Path(args.map).stem
    output_folder(out)  # before any work; an empty --out is refused, not read as the working folder
    out = Path(out)
    rows, failed = run_map(Path(args.map), out, args.jobs,
                           progress=None if args.quiet else progress_display(Path(args.map).stem, unit="run", delay=0))
    print(f"{len(rows) - failed} of {len(rows)} cells complete (the others are marked on the maps); "
          f"table: {out / 'criteria.csv'}, maps: {out / 'maps.md'}")
    return EXIT_OK


def cmd_compare(args) -> int:
    from .compare import check_selects, compare, invalid_runs, parse_selects, parse_tolerances, read_table
    from .compare_report import junit, markdown, output_problems, plot, summary
    from .scenario import ScenarioError
    problems = output_problems({"--junit": args.junit, "--markdown": args.markdown, "--plot": args.plot})
    if problems:
        raise ScenarioError(problems)
    select, tolerances = parse_selects(args.select), parse_tolerances(args.tol)
    results, baseline = read_table(Path(args.results)), read_table(Path(args.baseline))
    check_selects(select, {str(args.results): results, str(args.baseline): baseline})
    checks, problems = compare(results, baseline, tolerances, args.on, select, where=args.baseline)
    invalid = invalid_runs(results)
    print(markdown(checks, problems, invalid))
    title = f"rths compare: {args.results} against {args.baseline}"
    if args.junit:
        junit(checks, problems, invalid, Path(args.junit), title)
        print(f"junit: {args.junit}")
    if args.markdown:
        Path(args.markdown).write_text(summary(checks, problems, invalid, title))
        print(f"markdown: {args.markdown}")
    if args.plot and checks:
        plot(checks, Path(args.plot))
        print(f"plot: {args.plot}")
    return EXIT_OUTSIDE_TOLERANCE if problems or not checks or not all(c.ok for c in checks) else EXIT_OK


def cmd_rig_emulator(args) -> int:
    from .rig import Emulator
    from .runner import load_scenario
    scenario = load_scenario(Path(args.scenario), args.set)
    if "plant" not in scenario.system.fmus:
        print(f"rths: {args.scenario}: the scenario has no FMU named 'plant'", file=sys.stderr)
        return EXIT_BAD_INPUT
    path, parameters = scenario.system.fmus["plant"]
    parameters = {k: v for k, v in parameters.items() if k != "command_input"}  # each run's first command says
    try:
        emulator = Emulator(path, parameters, args.port, args.host, args.heartbeat, args.ramp_time)
    except OSError as e:
        print(f"rths: --host {args.host} --port {args.port}: cannot listen on udp ({e.strerror})", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"rig emulator: the plant of {args.scenario} ({path.name}) on udp {args.host}:{emulator.port}; Ctrl-C stops",
          flush=True)
    try:
        emulator.serve()
    except KeyboardInterrupt:
        print(f"rig emulator: stopped after {emulator.runs} runs", file=sys.stderr)
    finally:
        emulator.close()
    return EXIT_OK


def cmd_schema(args) -> int:
    from .schema import json_text, reference_markdown
    print(reference_markdown() if args.markdown else json_text(args.kind), end="")
    return EXIT_OK


def cmd_fmus_build(args) -> int:
    from fmus.build import build_all
    from .cliargs import output_folder
    output_folder(args.out)
    failed = False
    for model, path, rebuilt, warnings in build_all(Path(args.out) if args.out else None, args.names or None,
                                                    args.force):
        print(f"{model.name:24s} {'built' if rebuilt else 'up to date':10s} {path}")
        if warnings:
            failed = True
            print(warnings, file=sys.stderr)
    return EXIT_FAILED if failed else EXIT_OK


def cmd_fmus_list(args) -> int:
    from fmus.model import load_model, model_folders
    for folder in model_folders():
        model = load_model(folder)
        print(f"{model.name}: {model.description}")
        for v in model.variables:
            if v.causality in ("input", "output", "parameter") and not args.brief:
                unit = f" [{v.unit}]" if v.unit else ""
                print(f"    {v.causality:10s} {v.name:22s}{unit:10s} {v.description}")
    return EXIT_OK


def cmd_fmus_readme(args) -> int:
    from fmus.model import load_model, model_folders, update_readme
    for folder in model_folders():
        if update_readme(load_model(folder)):
            print(f"updated {folder / 'readme.md'}")
    return EXIT_OK


def cmd_fmus_reference(args) -> int:
    from fmus.model import find_model
    from fmus.build import builtin_names
    from orchestrator.reference_results import experiment_path, write_reference
    for name in args.names or [n for n in builtin_names() if experiment_path(find_model(n)).exists()]:
        print(f"wrote {write_reference(find_model(name))}")
    return EXIT_OK


def cmd_fmus_info(args) -> int:
    from fmus.build import builtin_names, fmu_path
    from .check import info
    path = fmu_path(args.name) if args.name in builtin_names() else Path(args.name)
    lines, problems = info(path, brief=args.brief)
    for line in problems:
        print(f"rths: {line}", file=sys.stderr)
    print("\n".join(lines))
    return EXIT_BAD_INPUT if problems else EXIT_OK


def cmd_fmus_cache(args) -> int:
    import shutil
    from fmus.build import cache_dir
    if args.clear:
        shutil.rmtree(cache_dir(), ignore_errors=True)
        print(f"cleared {cache_dir()}")
    else:
        print(cache_dir())
    return EXIT_OK


def cmd_scenarios(args) -> int:
    from .project_files import builtin_files, copy_builtin, scenarios_dir
    from .cliargs import output_folder
    if args.copy is not None:
        output_folder(args.copy, "scenarios --copy")
        if Path(args.copy).exists():
            print(f"rths: scenarios --copy: {args.copy} exists; give a new folder", file=sys.stderr)
            return EXIT_BAD_INPUT
        print(f"copied {scenarios_dir()} to {copy_builtin(Path(args.copy))}")
        return EXIT_OK
    print(f"built-in scenarios, sweeps and baselines ({scenarios_dir()}); use them by name, e.g. rths run default:")
    for name, description in builtin_files():
        print(f"  {name:32s} {description}")
    return EXIT_OK


class _Parser(argparse.ArgumentParser):
    """A usage error in one line (with where to find the usage), exit code 2, as every other bad input."""

    def error(self, message):
        import re

        from .errors import suggest
        choice = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        hint = suggest(choice.group(1), re.findall(r"'([^']*)'", choice.group(2))) if choice else ""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message}{hint} (usage: {self.prog} -h)\n")


def add_rig_emulator(sub) -> None:
    from .cliargs import port, positive_seconds
    rig = sub.add_parser("rig-emulator", help="serve a virtual plant behind the rig_bridge UDP protocol")
    rig.add_argument("--port", type=port, default=47000, help="UDP port (default 47000; 0 picks a free one)")
    rig.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    rig.add_argument("--scenario", type=file_or_builtin, default="default",
                     help="the scenario whose plant entry is served (default: the built-in default)")
    rig.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="override a scenario scalar")
    rig.add_argument("--heartbeat", type=positive_seconds, default=0.5, metavar="SECONDS",
                     help="no command for this long during a run: ramp the command to zero alone (default 0.5)")
    rig.add_argument("--ramp-time", type=positive_seconds, default=1.0, metavar="SECONDS",
                     help="length of that ramp (default 1.0)")
    rig.set_defaults(func=cmd_rig_emulator)


def parser() -> argparse.ArgumentParser:
    from .cliargs import worker_count
    p = _Parser(prog="rths", description="Real-time hybrid simulation from FMI 2.0 and 3.0 co-simulation "
                                "FMUs. Exit codes: 0 ok, 1 run failed or stopped early, 2 bad input, "
                                "3 comparison outside tolerance, 130 interrupted, 143 / 129 SIGTERM / SIGHUP.")
    sub = p.add_subparsers(dest="command", required=True)
    add_run_commands(sub)
    from .identify_cli import add_parser as add_identify
    add_identify(sub, cmd_identify)
    ex = sub.add_parser("export-ssp", help="write a scenario's system as an SSP 1.0 package (excitations as FMUs)")
    ex.add_argument("scenario", type=file_or_builtin, help="scenario YAML file, or a built-in scenario's name")
    ex.add_argument("--out", required=True, help="the .ssp file to write")
    ex.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="override a scenario scalar")
    ex.set_defaults(func=cmd_export_ssp)
    sw = sub.add_parser("sweep", help="run a matrix of benchmark runs and tabulate J1-J9")
    sw.add_argument("sweep", type=file_or_builtin, help="sweep YAML file, or a built-in sweep's name, e.g. sweeps/ci")
    sw.add_argument("--out", help="sweep folder (default: runs/<sweep name>); finished runs are not run again")
    sw.add_argument("--jobs", type=worker_count, help="worker processes (default: the number of cores; at most 4 "
                                                    "per core)")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.add_argument("--executor", choices=("local", "dask"), default="local",
                    help="local process pool (default) or a dask.distributed cluster")
    sw.add_argument("--address", help="with --executor dask: the scheduler, e.g. tcp://host:8786 (default: a "
                                      "LocalCluster of --jobs workers)")
    sw.set_defaults(func=cmd_sweep)
    from .robustness import add_parser as add_map
    add_map(sub, cmd_map)
    cp = sub.add_parser("compare", help="compare a criteria table with a baseline; exit 3 outside tolerance")
    cp.add_argument("results", help="criteria.csv or a sweep folder")
    cp.add_argument("baseline", type=file_or_builtin,
                    help="baseline criteria CSV, e.g. scenarios/baselines/published_elcentro.csv (or by its built-in "
                         "name, baselines/published_elcentro)")
    cp.add_argument("--tol", help="absolute tolerances, e.g. J2=0.03,J4=0.35 or all=0.15 (default: exact)")
    cp.add_argument("--on", choices=("estimated", "measured", "true"), default="estimated",
                    help="which experimental displacement's criteria (default: estimated)")
    cp.add_argument("--select", action="append", default=[], metavar="COLUMN=VALUE",
                    help="compare only rows (of both tables) with this coordinate value (repeatable)")
    cp.add_argument("--plot", metavar="PNG", help="also plot value against baseline, one panel per criterion")
    cp.add_argument("--junit", metavar="XML", help="also write a JUnit XML report (one test case per criterion and "
                                                   "row) for a CI system")
    cp.add_argument("--markdown", metavar="MD", help="also write a summary for a pull-request comment")
    cp.set_defaults(func=cmd_compare)
    sc = sub.add_parser("schema", help="print the JSON Schema of scenario (or sweep) files, for editors")
    sc.add_argument("kind", nargs="?", choices=("scenario", "sweep"), default="scenario")
    sc.add_argument("--markdown", action="store_true", help="print the reference of both as Markdown instead")
    sc.set_defaults(func=cmd_schema)
    add_rig_emulator(sub)
    sc = sub.add_parser("scenarios", help="list the built-in scenarios, sweeps and baselines, or --copy them")
    sc.add_argument("--copy", metavar="FOLDER", help="copy them into a new FOLDER, to edit")
    sc.set_defaults(func=cmd_scenarios)
    f = sub.add_parser("fmus", help="build, list and inspect the built-in FMUs")
    fsub = f.add_subparsers(dest="fmus_command", required=True)
    b = fsub.add_parser("build", help="build every FMU (only those whose sources changed)")
    from .cliargs import builtin_model
    models = dict(nargs="*", type=builtin_model, metavar="MODEL")  # an unknown name: a usage error
    b.add_argument("names", **models, help="models to build (default: all)")
    b.add_argument("--out", help="folder for <name>.fmu (default: the FMU cache, see rths fmus cache)")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.set_defaults(func=cmd_fmus_build)
    lst = fsub.add_parser("list", help="name, description and variables of every model")
    lst.add_argument("--brief", action="store_true", help="names and descriptions only")
    lst.set_defaults(func=cmd_fmus_list)
    rd = fsub.add_parser("readme", help="rewrite the variable table of every model readme from variables.yaml")
    rd.set_defaults(func=cmd_fmus_readme)
    ref = fsub.add_parser("reference", help="rerun each model's experiment.yaml and rewrite its reference.csv")
    ref.add_argument("names", **models, help="models (default: all)")
    ref.set_defaults(func=cmd_fmus_reference)
    cache = fsub.add_parser("cache", help="print the folder built FMUs are cached in ($RTHS_FMU_CACHE or the "
                                          "user cache), or --clear it")
    cache.add_argument("--clear", action="store_true", help="delete every cached FMU (they are rebuilt when needed)")
    cache.set_defaults(func=cmd_fmus_cache)
    info = fsub.add_parser("info", help="model description of a built-in model or an .fmu file")
    info.add_argument("name")
    info.add_argument("--brief", action="store_true", help="inputs and outputs only (default: every variable)")
    info.set_defaults(func=cmd_fmus_info)
    return p


def main(argv=None) -> int:
    from .excitation import ExcitationError
    from .errors import ScenarioError
    from fmus.build import BuildError
    from fmus.model import ModelError
    from . import stop
    args = parser().parse_args(argv)
    try:
        with stop.interrupting_signals():  # SIGTERM / SIGHUP end rths as Ctrl-C does (a run: its own stop path)
            return args.func(args)
    except ScenarioError as e:
        for line in e.shown():
            print(f"rths: {line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (ExcitationError, ModelError, BuildError) as e:
        print(f"rths: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as e:  # Ctrl-C, or stop.Stopped: SIGTERM / SIGHUP
        print(f"rths: {stop.interrupted(e)}", file=sys.stderr)
        return stop.EXIT_CODES[stop.signal_name(e)]
    except BrokenPipeError:  # the reader of stdout left (`rths scenarios | head -1`): as a shell tool, quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error when Python flushes it
        return 128 + signal.SIGPIPE
    except OSError as e:  # the results could not be written (disk full, permissions), or similar
        print(f"rths: {e.strerror or e}" if not isinstance(e.strerror, str) or not e.filename else
              f"rths: {e.filename}: {e.strerror}", file=sys.stderr)
        return EXIT_FAILED
    finally:
        if argv is None:  # as the program: what is left is the interpreter's exit, which a signal must not turn
            stop.ignore_signals()  # into death by that signal (the results and the exit code stand)


if __name__ == "__main__":
    sys.exit(main())
