"""Real time as a user runs it: whole El Centro runs (168,674 steps at 4096 Hz) with `rths run --realtime` and
its default stop rule, in five modes side by side, interleaved (one run of each mode, then again):

* ``child``: the default (the FMUs in a forked child process, pinned to the last CPU, SCHED_FIFO if granted);
* ``in_process``: ``--in-process``;
* ``cpu_hog``: the default, with a CPU-bound process spinning on another CPU the whole run;
* ``rig_bridge``: the plant replaced by the rig bridge, talking UDP to ``rths rig-emulator`` on loopback
  (the emulator on the other CPUs at SCHED_FIFO 70 where granted, as a rig controller is hardware of its own);
* ``idle_poll``: the default, with the CPUs kept from halting while idle (``/dev/cpu_dma_latency`` held at 0,
  root): in a virtual machine a halted virtual CPU waits for the hypervisor to run it again at every wake-up.

    python benchmarks/realtime_jitter.py [--repeat 5] [--stop-time SECONDS] [--modes ...] [--trace]

``--trace`` (root) traces the loop's CPU during every run and attributes each missed deadline to what the CPU
did (``realtime_trace.py``: the hypervisor not running it, another task keeping it, a page fault...).

For each run: whether it completed, what stopped it, the misses (overall, in the first second, the longest
run of consecutive misses), lateness and compute time (p50, p99, p99.9, max), what the process was granted,
page faults and context switches in the paced section, the CPU time the pacing used. Per mode: how many runs
completed and the worst of each figure. Printed and written to benchmarks/results/realtime_jitter.json. The
machine must be quiet for figures worth quoting (each run takes the record's 41 s).
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from realtime_trace import Trace, traced_run  # noqa: E402
from report import save  # noqa: E402

SCENARIO = REPO / "scenarios" / "elcentro_case4_damaged.yaml"
TAU = 1 / 4096  # the scenario's
MODES = ("child", "in_process", "cpu_hog", "rig_bridge", "idle_poll")
EMULATOR_PRIORITY = 70  # below the loop's (80): on one CPU, the loop would still come first


def rths(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, **kwargs)


def start(*args, priority: int = 0) -> subprocess.Popen:
    """A helper process on the CPUs other than the paced run's (the last): a CPU hog, the rig emulator (the
    stand-in for a rig controller, which is hardware of its own: it answers at SCHED_FIFO ``priority``, where
    granted, as a controller's real-time loop would, instead of waiting for the CPU behind the machine's other
    work)."""
    others = set(os.sched_getaffinity(0)) - {max(os.sched_getaffinity(0))} or None

    def prepare():
        if others:
            os.sched_setaffinity(0, others)
        if priority:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            except OSError:
                pass
    return subprocess.Popen([sys.executable, *map(str, args)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=prepare)


def no_idle_halt() -> int | None:
    """The kernel's PM QoS: no CPU halts while idle, for as long as the returned file stays open (None: not
    permitted here)."""
    try:
        latency = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
    except OSError:
        return None
    os.write(latency, struct.pack("i", 0))  # µs of wake-up latency allowed: 0, the CPUs poll when idle
    return latency


def one_run(mode: str, folder: Path, sets: list[str], port: int | None, trace: bool = False) -> dict:
    scenario, extra, hog, latency = SCENARIO, [], None, None
    if mode == "idle_poll":
        latency = no_idle_halt()
    if mode == "in_process":
        extra = ["--in-process"]
    if mode == "cpu_hog":
        hog = start("-c", "while True: pass")
    if mode == "rig_bridge":
        import yaml
        excitation = yaml.safe_load(SCENARIO.read_text())["benchmark"]["excitation"]
        if isinstance(excitation, dict) and "file" in excitation:  # extends does not resolve a record's file
            excitation["file"] = str((SCENARIO.parent / excitation["file"]).resolve())
        scenario = folder.with_suffix(".yaml")
        scenario.write_text(json.dumps({"extends": str(SCENARIO),
                                        "benchmark": {"command_coupling": "u_held", "excitation": excitation},
                                        "fmus": {"plant": {"model": "rig_bridge", "parameters": {
                                            "port": port, "command_input": 1, "timeout": 0.5}}}}))
    arguments = ["run", scenario, "--realtime", "--out", folder, "--no-plots", "--quiet", *extra,
                 *[a for s in sets for a in ("--set", s)]]
    causes = None
    try:
        if trace:  # the loop's CPU traced, each missed deadline attributed (realtime_trace.py)
            out, causes = traced_run(list(map(str, arguments)), folder, max(os.sched_getaffinity(0)), TAU, REPO)
        else:
            out = rths(*arguments)
    finally:
        if hog:
            hog.kill()
            hog.wait()
        if latency is not None:
            os.close(latency)
    if not (folder / "run.json").exists():
        raise SystemExit(f"{mode}: rths run wrote nothing: {out.stderr.strip()}")
    record = json.loads((folder / "run.json").read_text())
    rt = record.get("timings", {}).get("realtime", {})
    loop_s = record.get("timings", {}).get("loop_s") or 0
    return {"mode": mode, "exit_code": out.returncode, "completed": record["status"] == "complete",
            "stopped_by": record.get("stopped_by", ""), "reason": record.get("reason", ""),
            "steps": rt.get("steps"), "missed": rt.get("missed"), "missed_first_second": rt.get("missed_first_second"),
            "longest_miss_run": rt.get("longest_miss_run"), "lateness_us": rt.get("lateness_us"),
            "compute_us": rt.get("compute_us"), "granted": rt.get("granted"), "page_faults": rt.get("page_faults"),
            "context_switches_involuntary": rt.get("context_switches_involuntary"),
            "cpu_fraction": (rt["cpu_s"] / loop_s) if rt.get("cpu_s") is not None and loop_s else None,
            **({"causes": causes} if causes is not None else {}),
            **({"idle_poll_granted": latency is not None} if mode == "idle_poll" else {})}


def worst(runs: list[dict]) -> dict:
    def top(key, sub=None):
        values = [(r[key] or {}).get(sub) if sub else r[key] for r in runs]
        values = [v for v in values if v is not None]
        return max(values) if values else None
    return {"runs": len(runs), "completed": sum(r["completed"] for r in runs),
            "missed_first_second_max": top("missed_first_second"), "missed_max": top("missed"),
            "longest_miss_run_max": top("longest_miss_run"),
            **{f"lateness_{q}_us_max": top("lateness_us", q) for q in ("p99", "p99.9", "max")},
            **{f"compute_{q}_us_max": top("compute_us", q) for q in ("p99.9", "max")},
            **({"missed_by_cause": dict(sum((Counter(r["causes"]["missed_by_cause"]) for r in runs), Counter()))}
               if all("causes" in r for r in runs) else {})}


def summary_line(mode: str, m: dict) -> str:
    causes = ", ".join(f"{n} {cause}" for cause, n in m.get("missed_by_cause", {}).items())
    return (f"{mode}: completed {m['completed']} of {m['runs']}; misses in the first second (worst run) "
            f"{m['missed_first_second_max']}, overall {m['missed_max']}; lateness p99.9/max (worst run) "
            f"{m['lateness_p99.9_us_max']:.1f}/{m['lateness_max_us_max']:.1f} µs"
            + (f"; missed: {causes}" if causes else ""))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=5, help="runs per mode, interleaved (default 5)")
    p.add_argument("--stop-time", type=float, help="shorter runs, to check the benchmark works (default: whole)")
    p.add_argument("--modes", default=",".join(MODES), help=f"comma-separated subset of {','.join(MODES)}")
    p.add_argument("--trace", action="store_true", help="trace the loop's CPU and attribute every missed deadline "
                   "(realtime_trace.py; root)")
    args = p.parse_args()
    if args.trace and not Trace.available():
        raise SystemExit("realtime_jitter: --trace needs the kernel's tracefs writable (root, /sys/kernel/tracing)")
    sets = [f"stop_time={args.stop_time}"] if args.stop_time else []
    modes = args.modes.split(",")
    emulator, port = None, None
    if "rig_bridge" in modes:
        emulator = start("-m", "orchestrator.cli", "rig-emulator", "--port", "0", "--scenario", SCENARIO,
                         priority=EMULATOR_PRIORITY)
        port = int(emulator.stdout.readline().split("udp 127.0.0.1:")[1].split(";")[0])
    runs = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for repetition in range(args.repeat):
                for mode in modes:
                    runs.append(one_run(mode, Path(tmp) / f"{mode}_{repetition}", sets, port, args.trace))
                    print(f"{mode} #{repetition + 1}: {'complete' if runs[-1]['completed'] else runs[-1]['reason']}",
                          file=sys.stderr)
    finally:
        if emulator:
            emulator.kill()
            emulator.wait()
    per_mode = {m: worst([r for r in runs if r["mode"] == m]) for m in modes}
    save("realtime_jitter", {"scenario": str(SCENARIO.relative_to(REPO)), "stop_time": args.stop_time,
                             "cpus": sorted(os.sched_getaffinity(0)), "modes": per_mode, "runs": runs})
    for mode, m in per_mode.items():
        print(summary_line(mode, m), file=sys.stderr)


if __name__ == "__main__":
    main()
