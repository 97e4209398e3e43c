"""``rths identify SCENARIO``: identify the scenario's plant, print the result, optionally write the tuned scenario."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from .cliargs import non_negative_int
from .identify import SIGNALS, Settings, identify
from .scenario import ScenarioError


def add_parser(sub, func) -> None:
    d = Settings()
    p = sub.add_parser("identify", help="identify the plant of a scenario (frequency response and reformed-plant fit)")
    p.add_argument("scenario", help="scenario YAML file whose 'plant' FMU is identified")
    p.add_argument("--signal", choices=SIGNALS, default=d.signal, help=f"test command (default {d.signal})")
    p.add_argument("--amplitude", type=float, default=d.amplitude, metavar="A",
                   help=f"RMS of the command in m (default {d.amplitude:g})")
    p.add_argument("--band", type=float, nargs=2, default=list(d.band), metavar=("F1", "F2"),
                   help=f"excited and fitted band in Hz (default {d.band[0]:g} {d.band[1]:g})")
    p.add_argument("--duration", type=float, default=d.duration, metavar="T",
                   help=f"seconds of test signal after a {1:g} s quiet lead-in (default {d.duration:g})")
    p.add_argument("--seed", type=non_negative_int, default=d.seed, help="seed of the random signal (default 1)")
    p.add_argument("--fit-delay", action="store_true", help="also fit a pure delay e^(-s T)")
    p.add_argument("--out", help="folder for identification.json, frequency_response.csv, bode.png "
                                 "(default: runs/identify/<scenario name>)")
    p.add_argument("--write-scenario", metavar="FILE",
                   help="write a scenario that extends SCENARIO with benchmark.tune set to this identification")
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", help="override a scenario scalar")
    p.set_defaults(func=func)


def identify_command(args) -> int:
    from .benchmark.tune import IDENTIFY_PLANT
    from .cliargs import output_file, output_folder
    from .runner import load_scenario
    out = args.out if args.out is not None else Path("runs") / "identify" / Path(args.scenario).stem
    output_folder(out)
    out = Path(out)
    output_file(args.write_scenario, "--write-scenario", must_have_parent=False)
    scenario = load_scenario(Path(args.scenario), args.set)
    benchmark = "benchmark" in (scenario.data.get("provenance") or {})
    if args.write_scenario and not benchmark:
        raise ScenarioError([f"--write-scenario: {args.scenario} is not a benchmark scenario (no benchmark: "
                             "section); set the controller's parameters from identification.json by hand"])
    settings = Settings(signal=args.signal, amplitude=args.amplitude, band=tuple(args.band), duration=args.duration,
                        seed=args.seed, delay=args.fit_delay)
    record = identify(scenario, settings, out, IDENTIFY_PLANT if benchmark else {})
    if record["status"] != "complete":
        print(f"rths: the identification test stopped early: {record['reason']}", file=sys.stderr)
        return 1
    print(summary(record))
    print(f"results: {out}  (identification.json, frequency_response.csv, bode.png)")
    if args.write_scenario:
        path = write_scenario(Path(args.write_scenario), Path(args.scenario), out / "identification.json")
        print(f"tuned scenario: {path}  (rths run {path})")
    return 0


def summary(record: dict) -> str:
    lines = [f"identified {record['model']}  (band {record['band_hz'][0]:g}-{record['band_hz'][1]:g} Hz)",
             "| parameter | value | 95 % interval | unit |", "|---|---|---|---|"]
    for name, p in record["parameters"].items():
        ci = f"{p['ci95'][0]:.5g} - {p['ci95'][1]:.5g}" if "ci95" in p else "fixed (not identifiable)"
        lines.append(f"| {name} | {p['value']:.5g} | {ci} | {p['unit']} |")
    fit = record["fit"]
    lines.append(f"DC gain {record['dc_gain']:.5f}; fit error: magnitude rms {100 * fit['magnitude_rms']:.2f} % "
                 f"(max {100 * fit['magnitude_max']:.2f} %), phase rms {fit['phase_rms_deg']:.2f} deg "
                 f"(max {fit['phase_max_deg']:.2f}); lowest coherence {fit['min_coherence']:.4f}; "
                 f"displacement noise {record['noise']['sigma_x_m']:.3g} m rms")
    return "\n".join(lines)


def write_scenario(path: Path, scenario: Path, identification: Path) -> Path:
    def relative(target: Path) -> str:
        return os.path.relpath(target.resolve(), path.resolve().parent)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"# Written by rths identify: {scenario.name} with the controller tuned from the identified plant\n"
                    f"# (benchmark/tune.py: command filter d1-d3, alpha_hat(0), alpha_bar, Kalman R_k).\n"
                    f"extends: {relative(scenario)}\nbenchmark:\n  tune: {relative(identification)}\n")
    return path
