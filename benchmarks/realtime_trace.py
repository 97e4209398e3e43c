"""Where the missed deadlines of a paced run went: the loop's CPU traced by the kernel (ftrace), each episode of
missed deadlines attributed to what that CPU did in it.

    python benchmarks/realtime_trace.py [--cpu N] RTHS-RUN-ARGUMENTS...   (root: the kernel's tracefs)
    python benchmarks/realtime_trace.py scenarios/elcentro_case4_damaged.yaml --realtime --no-plots

``realtime_jitter.py --trace`` traces every one of its runs the same way.

While the run goes, tracefs (/sys/kernel/tracing) records on the loop's CPU, on the monotonic clock, every
scheduler switch, the timer tick, every interrupt and every page fault, and the wake-ups of its tasks. The run
saves its per-step times (a hook of this script in the rths process, not a feature of rths). An episode
(consecutive missed deadlines) is, by what the CPU recorded between the start of its worst step and its end:

* ``vCPU not running``: nothing at all for at least half the worst lateness: no tick (every 1/HZ s while a task
  runs), no interrupt, no switch, not even the wake-up of the loop's timer, due every tau. The hypervisor did
  not run this virtual CPU (or the CPU ran with interrupts off that long);
* ``woken, the CPU kept by another task``: the loop was woken on time, and ran only half the lateness or more
  later: a task of the same or a higher real-time priority, the kernel's real-time throttling, or a kernel
  without preemption (``preempt=none``) letting the task on the CPU finish its system call;
* ``idle until woken by another CPU``: silent as above, the CPU idle, until an interrupt from another CPU woke
  the loop: it was waiting for something else than its timer (the rig bridge: for the rig's reply);
* ``page fault``: the loop took one in the episode;
* ``other``: none of these (e.g. a long interrupt).
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections import Counter
from pathlib import Path

import numpy as np

TRACING = Path("/sys/kernel/tracing")
EVENTS = ("sched/sched_switch", "irq/irq_handler_entry", "irq/softirq_entry", "irq_vectors/local_timer_entry",
          "irq_vectors/reschedule_entry", "irq_vectors/call_function_single_entry", "exceptions/page_fault_user",
          "exceptions/page_fault_kernel")  # on the loop's CPU; and the wake-ups of its tasks, from any CPU
LINE = re.compile(r"^\s*.+?-(\d+)\s+\[(\d+)\]\s+\S+\s+([\d.]+):\s+(\S+):\s*(.*)$")
WOKEN_BY_ANOTHER_CPU = ("reschedule_entry", "call_function_single_entry")
STEPS_FILE = "realtime_steps.npz"  # written into the run's results folder by the hook


class Trace:
    """tracefs recording the loop's CPU while the block runs; ``text`` afterwards. The settings it changes are
    put back (tracing off, the events and their filters, the buffer, the clock)."""

    def __init__(self, cpu: int, buffer_kib: int = 160_000):
        self.cpu, self.buffer_kib, self.text = cpu, buffer_kib, ""

    @staticmethod
    def available() -> bool:
        return os.access(TRACING / "tracing_on", os.W_OK)

    def _write(self, name: str, value) -> None:
        (TRACING / name).write_text(f"{value}\n")

    def __enter__(self):
        self._saved = {"buffer_size_kb": (TRACING / "buffer_size_kb").read_text().split()[0]}
        self._saved["trace_clock"] = re.search(r"\[(\w+)\]", (TRACING / "trace_clock").read_text()).group(1)
        self._write("tracing_on", 0)
        self._write("trace", "")
        self._write("trace_clock", "mono")  # the clock the pacing reads: the trace and the steps line up
        self._write("buffer_size_kb", self.buffer_kib)
        for event in EVENTS:
            self._write(f"events/{event}/filter", f"CPU == {self.cpu}")
            self._write(f"events/{event}/enable", 1)
        self._write("events/sched/sched_wakeup/filter", f"target_cpu == {self.cpu}")
        self._write("events/sched/sched_wakeup/enable", 1)
        self._write("tracing_on", 1)
        return self

    def __exit__(self, *exc):
        self._write("tracing_on", 0)
        self.text = (TRACING / "trace").read_text()
        self._write("events/enable", 0)
        for event in (*EVENTS, "sched/sched_wakeup"):
            self._write(f"events/{event}/filter", 0)
        self._write("trace", "")
        for name in ("buffer_size_kb", "trace_clock"):
            self._write(name, self._saved[name])


def episodes(late: np.ndarray) -> list[tuple[int, int]]:
    """(first, end) of each run of consecutive late steps."""
    edges = np.diff(np.concatenate(([0], (late > 0).astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def attribute(text: str, steps: np.ndarray, start_ns: int, tau: float, pid: int, cpu: int) -> dict:
    """Misses and episodes per cause (see the module's doc), from a trace of the loop's CPU and the run's
    per-step (compute, lateness) in ns."""
    parsed = [(float(m[3]), int(m[1]), int(m[2]), m[4], m[5]) for m in map(LINE.match, text.splitlines()) if m]
    times = np.array([p[0] for p in parsed])
    start, late = start_ns / 1e9, steps[:, 1] / 1e9
    misses, count, longest, kept_by = Counter(), Counter(), {}, Counter()
    traced_from = times[0] if len(times) else np.inf  # an overwritten buffer keeps the end of the run
    for first, end in episodes(late):
        worst = first + int(np.argmax(late[first:end]))
        stop = start + (worst + 1) * tau + late[worst]
        begin = stop - late[worst] - 2 * tau  # from the wake-up before the worst step (its timer), to its end
        if begin < traced_from:
            cause = "not traced"
        else:
            cause = _cause(parsed, times, begin, stop, late[worst], pid, cpu)
        misses[cause] += end - first
        count[cause] += 1
        if cause == "woken, the CPU kept by another task":
            kept_by.update(_tasks_run(parsed, times, begin, stop, pid, cpu))
        longest[cause] = max(longest.get(cause, 0.0), round(float(late[worst]) * 1e3, 3))
    return {"missed_by_cause": dict(misses), "episodes_by_cause": dict(count), "worst_lateness_ms_by_cause": longest,
            "cpu_kept_by": dict(kept_by)}  # episodes in which each task ran while the loop waited for the CPU


def _cause(parsed, times, begin: float, stop: float, worst: float, pid: int, cpu: int) -> str:
    a, b = np.searchsorted(times, begin), np.searchsorted(times, stop)
    here = [p for p in parsed[max(a - 1, 0):b + 1] if p[2] == cpu or p[3] == "sched_wakeup"]
    on_cpu = [p for p in here if p[2] == cpu]  # a wake-up is logged by the waking CPU
    gaps = np.diff([p[0] for p in on_cpu]) if len(on_cpu) > 1 else np.array([np.inf])
    if gaps.max() >= 0.5 * worst:
        silent = int(np.argmax(gaps)) if len(on_cpu) > 1 else -1
        switches = [p for p in on_cpu[:silent + 1] if p[3] == "sched_switch"]
        idle = bool(switches) and "next_pid=0 " in switches[-1][4]
        # idle, until another CPU woke the loop (e.g. the rig's reply): waiting, not stalled
        woken_from_outside = silent >= 0 and on_cpu[silent + 1][3] in WOKEN_BY_ANOTHER_CPU
        return "idle until woken by another CPU" if idle and woken_from_outside else "vCPU not running"
    woken, delay = None, 0.0
    for t, who, _, event, detail in here:
        if event == "sched_wakeup" and f"pid={pid} " in detail:
            woken = t
        elif event == "sched_switch" and f"next_pid={pid} " in detail and woken is not None:
            delay, woken = max(delay, t - woken), None
        elif event.startswith("page_fault") and who == pid:
            return "page fault"
    if max(delay, stop - woken if woken is not None else 0.0) >= 0.5 * worst:
        return "woken, the CPU kept by another task"
    return "other"


def _tasks_run(parsed, times, begin: float, stop: float, pid: int, cpu: int) -> set[str]:
    """The other tasks switched in on the CPU in [begin, stop], as "comm (kernel priority)": < 100 real-time."""
    a, b = np.searchsorted(times, begin), np.searchsorted(times, stop)
    found = set()
    for _, _, on, event, detail in parsed[a:b]:
        task = re.search(r"next_comm=(.*) next_pid=(\d+) next_prio=(\d+)", detail) if event == "sched_switch" else None
        if on == cpu and task and int(task[2]) not in (0, pid):
            found.add(f"{task[1]} (priority {task[3]})")
    return found


def traced_run(run_args: list[str], out: Path, cpu: int, tau: float, cwd: Path):
    """``rths run`` (arguments, with ``--out out``) under a trace of ``cpu``: (the finished process, the
    attribution of its misses)."""
    import subprocess
    with Trace(cpu) as trace:
        done = subprocess.run([sys.executable, __file__, "--hook", *run_args], cwd=cwd, capture_output=True,
                              text=True)
    saved = out / STEPS_FILE
    if not saved.exists():
        return done, {"missed_by_cause": {}, "note": "the run paced no step"}
    record = np.load(saved)
    return done, attribute(trace.text, record["steps"], int(record["start_ns"]), tau, int(record["pid"]), cpu)


def _hook(argv: list[str]) -> int:
    """rths run, with the paced section's per-step times saved to the results folder (forked child included)."""
    from orchestrator import cli, realtime
    folder = Path(argv[argv.index("--out") + 1])
    summary = realtime.Pacing.summary

    def saving_summary(self, done):
        np.savez(folder / STEPS_FILE, steps=np.array(self.record.steps(done)), start_ns=int(self.control[realtime.START_NS]),
                 pid=os.getpid())
        return summary(self, done)
    realtime.Pacing.summary = saving_summary
    return cli.main(argv)


def main() -> None:
    if sys.argv[1:2] == ["--hook"]:
        sys.exit(_hook(sys.argv[2:]))
    import argparse
    import tempfile
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cpu", type=int, help="the loop's CPU (default: the last, as rths run)")
    p.add_argument("--tau", type=float, default=1 / 4096, help="the run's communication step (default 1/4096 s)")
    args, run_args = p.parse_known_args()
    if not Trace.available():
        raise SystemExit("realtime_trace: the kernel's tracefs is not writable here (root, /sys/kernel/tracing)")
    cpu = max(os.sched_getaffinity(0)) if args.cpu is None else args.cpu
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        done, result = traced_run(["run", *run_args, "--out", str(out), "--quiet", "--realtime"] +
                                  (["--cpu", str(cpu)] if args.cpu is not None else []), out, cpu, args.tau,
                                  Path(__file__).resolve().parents[1])
    print(done.stdout + done.stderr + json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
