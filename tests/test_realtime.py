"""rths run --realtime: steps paced to the monotonic clock inside the compiled loop, the process made ready
before the clock starts, statistics recorded, a clean stop when real time is lost. No timing thresholds: the
machines are shared; what is checked is counted (page faults, system calls, steps), not timed."""

import itertools
import json
import platform
import statistics
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest

from conftest import REPO, load_script
from orchestrator import log_ring, realtime


def rths(tmp_path, *args, scenario="default.yaml"):
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / scenario),
                          "--out", str(tmp_path), "--no-plots", "--quiet", *args],
                         capture_output=True, text=True, cwd=REPO)
    return out, json.loads((tmp_path / "run.json").read_text())


def test_realtime_run_is_paced_and_reports_its_timing(tmp_path):
    out, record = rths(tmp_path, "--realtime", "--set", "stop_time=1.5", "--max-misses", "1000000",
                       "--max-lateness", "1000")
    assert out.returncode == 0, out.stderr
    rt = record["timings"]["realtime"]
    assert rt["steps"] == record["points"] == 6145
    assert record["timings"]["loop_s"] >= 1.5  # absolute deadlines: it cannot finish before the clock
    for key in ("compute_us", "lateness_us"):
        q = rt[key]
        assert set(q) == {"p50", "p99", "p99.9", "max"} and q["p50"] <= q["p99"] <= q["p99.9"] <= q["max"]
    assert sum(rt["compute_histogram"]) == sum(rt["lateness_histogram"]) == rt["steps"]
    assert 0 <= rt["missed_first_second"] <= rt["missed"] <= rt["steps"]
    assert (rt["missed"] == 0) == (rt["lateness_us"]["max"] == 0) == (rt["longest_miss_run"] == 0)
    assert rt["longest_miss_run"] <= rt["missed"]
    granted = [line for line in out.stdout.splitlines() if line.startswith("real time: pinned") or
               line.startswith("real time: CPU")]
    assert len(granted) == 1 and "SCHED_FIFO" in granted[0] and "memory" in granted[0]
    assert granted[0] == "real time: " + "; ".join(rt["granted"])
    assert "deadlines missed" in out.stdout


def test_a_paced_run_gives_the_same_results_as_an_unpaced_one(tmp_path):
    a, _ = rths(tmp_path / "paced", "--realtime", "--set", "stop_time=0.5", "--max-misses", "1000000",
                "--max-lateness", "1000")
    b, _ = rths(tmp_path / "free", "--set", "stop_time=0.5")
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    assert pd.read_parquet(tmp_path / "paced" / "timeseries.parquet").equals(
        pd.read_parquet(tmp_path / "free" / "timeseries.parquet"))


def test_losing_real_time_stops_the_run_cleanly(tmp_path):
    out, record = rths(tmp_path, "--realtime", "--set", "stop_time=0.01", "--set", "tau=2e-6", "--max-misses", "5")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert "real time lost: 5 consecutive deadlines missed" in out.stderr
    # the pacing sets the stop flag after the 5th late step: the loop stops at the next communication point
    assert record["status"] == "incomplete" and record["completed_points"] == 5
    assert record["stopped_by"] == "real time lost"
    assert record["timings"]["realtime"]["missed"] == record["timings"]["realtime"]["longest_miss_run"] == 5


def test_a_step_later_than_max_lateness_stops_the_run(tmp_path):
    out, record = rths(tmp_path, "--realtime", "--set", "stop_time=0.01", "--set", "tau=2e-6",
                       "--max-lateness", "1e-9", "--in-process")
    assert out.returncode == 1 and "more than --max-lateness 1e-09 s" in out.stderr
    assert record["completed_points"] == 1 and record["timings"]["realtime"]["missed"] == 1


@pytest.mark.parametrize("args, message", [
    (["--cpu", "0"], "--cpu needs --realtime"),
    (["--realtime", "--cpu", "4096"], "--cpu 4096: not one of the CPUs"),
    (["--realtime", "--priority", "100"], "--priority 100: SCHED_FIFO priorities are 1-99"),
    (["--realtime", "--max-misses", "0"], "--max-misses 0: must be at least 1"),
    (["--realtime", "--max-lateness", "-1"], "--max-lateness -1.0: must be a positive number"),
])
def test_bad_real_time_flags_are_refused_before_anything_runs(tmp_path, args, message):
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "default.yaml"),
                          "--out", str(tmp_path / "run"), *args], capture_output=True, text=True, cwd=REPO)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and lines[0].startswith(f"rths: {message}"), out.stderr
    assert not (tmp_path / "run").exists()


def test_longest_run_and_quantiles_match_independent_computations():
    rng = np.random.default_rng(7)
    for _ in range(50):
        flags = rng.random(rng.integers(1, 300)) < rng.random()
        expected = max((len(list(g)) for v, g in itertools.groupby(flags) if v), default=0)
        assert realtime.longest_run(flags) == expected
    x = rng.exponential(size=10001)
    q = realtime.quantiles(x)
    cuts = statistics.quantiles(x.tolist(), n=1000, method="inclusive")  # the linear interpolation of numpy
    assert q == pytest.approx({"p50": cuts[499], "p99": cuts[989], "p99.9": cuts[998], "max": max(x)}, rel=1e-12)


# The paced section, run in a process of its own: the compiled loop is wrapped so that the kernel's counters
# are read just before and just after it, and a seccomp filter lets through only the waits (and getrusage,
# exit): any other system call kills the process with SIGSYS. The filter holds for the loop's thread only, and
# the helper threads (log writer, step record, excitation feeder) do their work after the loop here: a helper
# waiting for the GIL would make CPython's hand-over of the GIL as the compiled call begins and ends a futex
# call, outside the paced section but inside the filter.
PACED_SECTION = textwrap.dedent("""
    import contextlib, ctypes, resource, os, sys, threading
    from orchestrator import drivers, excitation_window, log_ring, master, realtime, step_record
    from orchestrator.runner import load_scenario
    ALLOWED = {228: "clock_gettime", 230: "clock_nanosleep", 98: "getrusage", 231: "exit_group", 60: "exit",
               15: "rt_sigreturn"}

    def seccomp_only(allowed):
        class Filter(ctypes.Structure):
            _fields_ = [("code", ctypes.c_uint16), ("jt", ctypes.c_uint8), ("jf", ctypes.c_uint8),
                        ("k", ctypes.c_uint32)]
        class Program(ctypes.Structure):
            _fields_ = [("len", ctypes.c_uint16), ("filter", ctypes.POINTER(Filter))]
        LD, JEQ, RET, KILL, ALLOW = 0x20, 0x15, 0x06, 0x80000000, 0x7FFF0000
        # the architecture must be x86-64, then: the system call's number is one of those allowed, or kill
        rules = [Filter(LD, 0, 0, 4), Filter(JEQ, 1, 0, 0xC000003E), Filter(RET, 0, 0, KILL), Filter(LD, 0, 0, 0)]
        for nr in allowed:
            rules += [Filter(JEQ, 0, 1, nr), Filter(RET, 0, 0, ALLOW)]
        rules.append(Filter(RET, 0, 0, KILL))
        array = (Filter * len(rules))(*rules)
        libc = ctypes.CDLL(None, use_errno=True)
        assert libc.prctl(38, 1, 0, 0, 0) == 0  # PR_SET_NO_NEW_PRIVS
        assert libc.prctl(22, 2, ctypes.byref(Program(len(rules), array)), 0, 0) == 0, ctypes.get_errno()

    compiled = drivers.DRIVERS["numba"]

    def paced_section(*args):
        control, outcome = args[-2], args[14]
        if not control[realtime.PACED]:
            return compiled(*args)
        print(f"absent pages: {realtime.absent_pages()}", flush=True)  # what the loop would fault on
        print(f"threads: {threading.active_count()}", flush=True)
        seccomp_only(ALLOWED)
        before = resource.getrusage(resource.RUSAGE_SELF)
        compiled(*args)
        after = resource.getrusage(resource.RUSAGE_SELF)
        faults = after.ru_minflt - before.ru_minflt + after.ru_majflt - before.ru_majflt
        os._exit(min(faults, 99) if outcome[1] == drivers.DONE and outcome[0] == args[2] else 100)

    drivers.DRIVERS["numba"] = paced_section
    for module in (log_ring, step_record, excitation_window):
        module.periodic = lambda *args: contextlib.nullcontext()
    if sys.argv[2] == "without the lock":  # as where mlockall is not permitted
        realtime._libc.mlockall = lambda flags: -1
    scenario = load_scenario(sys.argv[1], ["stop_time=0.5"])
    master.run(scenario.system, realtime={"max_misses": 10**9, "max_lateness": 1e3})
    os._exit(101)  # not reached: the paced section exits
""")


@pytest.mark.skipif(platform.machine() != "x86_64", reason="the seccomp filter names x86-64 system calls")
@pytest.mark.parametrize("memory", ["as granted", "without the lock"])
def test_the_paced_section_takes_no_page_fault_and_calls_only_the_waits(tmp_path, memory):
    script = tmp_path / "paced_section.py"
    script.write_text(PACED_SECTION)
    out = subprocess.run([sys.executable, str(script), str(REPO / "scenarios" / "default.yaml"), memory],
                         capture_output=True, text=True, cwd=REPO)
    assert "threads: 1\n" in out.stdout, f"another thread beside the loop's in the paced section\n{out.stdout}"
    assert out.returncode != -31, "a system call other than the waits in the paced section (SIGSYS)"
    assert out.returncode != 100, "the paced run did not complete"
    if "nor faulted in" in out.stdout:  # a kernel older than 5.14 without the lock: an FMU's memory faults
        pytest.skip(f"memory neither locked nor faulted in here ({out.stdout.strip()}); faults: {out.returncode}")
    assert memory == "as granted" or "memory not locked" in out.stdout and "its pages faulted in" in out.stdout
    # every page the process can touch is in its page tables before the clock (read from /proc/self/pagemap):
    # the loop cannot fault on a page the warm-up did not touch, e.g. a library's code it runs first in a step
    assert "absent pages: 0\n" in out.stdout, out.stdout
    assert out.returncode == 0, f"{out.returncode} page faults in the paced section\n{out.stderr}"


def test_the_documented_defaults_are_the_defaults():
    doc = (REPO / "docs" / "realtime.md").read_text()
    d = realtime.DEFAULTS
    assert f"(default **{d['max_misses']}**)" in doc and f"(default **{d['max_lateness']:g} s**)" in doc
    assert f"(default **{d['priority']}**; 0: do not ask)" in doc and f"until {d['spin'] * 1e6:.0f} µs before" in doc
    assert f"{log_ring.RING_SECONDS:g} s of log, at most {log_ring.RING_MAX_BYTES >> 20} MiB" in doc


def _trace_line(t: float, pid: int, cpu: int, event: str, detail: str) -> str:
    return f"          python-{pid}     [{cpu:03d}] d.... {t:.6f}: {event}: {detail}"


@pytest.mark.parametrize("case, cause", [("silent", "vCPU not running"), ("kept", "woken, the CPU kept by another task"),
                                         ("fault", "page fault"), ("idle", "idle until woken by another CPU")])
def test_the_trace_attributes_a_missed_deadline_to_what_the_loop_cpu_did(case, cause):
    """benchmarks/realtime_trace.py on a made-up trace of CPU 1: a loop (pid 7) paced every tau, one step of it
    late by 2 ms; around it, the CPU records nothing (the hypervisor did not run it), or the loop is woken and
    another task (pid 9) runs until its switch-in, or the loop takes a page fault, or the CPU is idle until
    another CPU's interrupt wakes the loop."""
    trace = load_script("benchmarks/realtime_trace.py")
    tau, start, late_step, late = 1 / 4096, 100.0, 40, 0.002
    steps = np.zeros((80, 2), dtype=np.int64)
    steps[:, 0] = 5_000
    steps[late_step, 1] = late * 1e9
    lines, end = [], start + (late_step + 1) * tau + late  # the late step ends there
    for k in range(80):  # each step: the timer wakes the loop 60 µs before its deadline, it runs, sleeps
        wake = start + k * tau - 60e-6
        if start + late_step * tau - 61e-6 < wake < end + 1e-4:  # the late step and its catching up
            continue
        lines += [_trace_line(wake, 0, 1, "local_timer_entry", "vector=236"),
                  _trace_line(wake, 0, 1, "sched_wakeup", "comm=python pid=7 prio=19 target_cpu=001"),
                  _trace_line(wake + 1e-6, 0, 1, "sched_switch", "prev_comm=swapper/1 prev_pid=0 prev_prio=120 "
                              "prev_state=R ==> next_comm=python next_pid=7 next_prio=19"),
                  _trace_line(wake + 7e-5, 7, 1, "sched_switch", "prev_comm=python prev_pid=7 prev_prio=19 "
                              "prev_state=S ==> next_comm=swapper/1 next_pid=0 next_prio=120")]
    woken = start + late_step * tau - 60e-6
    if case == "kept":
        lines += [_trace_line(woken - 2e-5, 0, 1, "sched_switch", "prev_comm=swapper/1 prev_pid=0 prev_prio=120 "
                              "prev_state=R ==> next_comm=other next_pid=9 next_prio=120"),
                  _trace_line(woken, 9, 1, "sched_wakeup", "comm=python pid=7 prio=19 target_cpu=001")]
        lines += [_trace_line(woken + i * 2e-4, 9, 1, "local_timer_entry", "vector=236") for i in range(1, 11)]
        lines.append(_trace_line(end - 5e-6, 9, 1, "sched_switch", "prev_comm=other prev_pid=9 prev_prio=120 "
                                 "prev_state=R ==> next_comm=python next_pid=7 next_prio=19"))
    if case == "fault":
        lines += [_trace_line(woken + i * 2e-4, 7, 1, "page_fault_user", "address=0x1000 ip=0x2000 error_code=0x6")
                  for i in range(11)]
    if case == "idle":
        lines += [_trace_line(woken - 2e-5, 7, 1, "sched_switch", "prev_comm=python prev_pid=7 prev_prio=19 "
                              "prev_state=S ==> next_comm=swapper/1 next_pid=0 next_prio=120"),
                  _trace_line(end - 5e-6, 0, 1, "reschedule_entry", "vector=253"),
                  _trace_line(end - 4e-6, 3, 0, "sched_wakeup", "comm=python pid=7 prio=19 target_cpu=001")]
    lines.sort(key=lambda line: float(line.split()[3].rstrip(":")))
    result = trace.attribute("\n".join(lines), steps, int(start * 1e9), tau, 7, 1)
    assert result["missed_by_cause"] == {cause: 1} and result["episodes_by_cause"] == {cause: 1}
    assert result["worst_lateness_ms_by_cause"] == {cause: pytest.approx(2.0)}
    assert result["cpu_kept_by"] == ({"other (priority 120)": 1} if case == "kept" else {})


def test_the_report_lists_the_causes_the_trace_found():
    report = load_script("benchmarks/report.py")
    mode = {"runs": 1, "completed": 1, "missed_first_second_max": 2, "missed_max": 5, "longest_miss_run_max": 3,
            "lateness_p99_us_max": 0.0, "lateness_p99.9_us_max": 10.0, "lateness_max_us_max": 900.0,
            "compute_p99.9_us_max": 20.0, "missed_by_cause": {"vCPU not running": 4, "page fault": 1}}
    lines = report.realtime_jitter({"stop_time": None, "modes": {"child": mode}, "runs": [{"completed": True}]})
    assert "- missed deadlines by cause (`--trace`), child: 4 vCPU not running, 1 page fault" in lines
    assert not report.realtime_jitter({"stop_time": None, "modes": {"child": {**mode, "missed_by_cause": {}}},
                                       "runs": [{"completed": True}]})[-1].startswith("- missed")


def test_the_step_record_is_a_ring_drained_to_a_file():
    """The pacing's per-step record: a ring of R rows (16 s of steps, no more than the run), drained at irregular
    points while steps are written row k % R; the file holds every step in order. A drain that comes later than
    R steps counts the overwritten ones as not recorded and keeps the rest."""
    from orchestrator.step_record import StepRecord
    assert len(StepRecord(10**9, 1 / 4096).ring) == 65536 and len(StepRecord(1000, 1 / 4096).ring) == 1024
    record = StepRecord(1000, 1 / 4096)
    rows = len(record.ring)
    written = np.random.default_rng(1).integers(0, 10**6, size=(20_000, 2))
    drains = {int(k) for k in np.random.default_rng(2).integers(1, 20_000, size=50) if True}
    for k in range(len(written)):
        record.ring[k % rows] = written[k]
        if k + 1 in drains and (k + 1) % 7:  # drain between some steps, never more than R behind
            record.drain(k + 1)
        if k % (rows // 2) == 0:
            record.drain(k + 1)
    np.testing.assert_array_equal(record.steps(len(written)), written)
    assert record.not_recorded == 0
    stalled = StepRecord(1000, 1 / 4096)
    for k in range(3 * rows):
        stalled.ring[k % rows] = written[k]
    kept = stalled.steps(3 * rows)
    assert stalled.not_recorded == 2 * rows
    np.testing.assert_array_equal(kept, written[2 * rows:3 * rows])


def test_a_long_paced_run_records_every_step_through_a_small_ring(tmp_path, monkeypatch):
    """A paced run of 3 s with a step record of 1024 rows (0.25 s): the drain thread keeps up; the statistics
    count every step, and the steps recorded are as many as the run's."""
    from orchestrator import master, step_record
    from orchestrator.runner import load_scenario
    monkeypatch.setattr(step_record, "RING_SECONDS", 0.25)
    seen = {}
    summary = realtime.Pacing.summary

    def kept(self, done):
        seen["rows"], seen["ring"] = len(self.record.steps(done)), len(self.step_times)
        return summary(self, done)
    monkeypatch.setattr(realtime.Pacing, "summary", kept)
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", ["stop_time=3"])
    result = master.run(scenario.system, realtime=dict(realtime.DEFAULTS, max_misses=10**9, max_lateness=1e3),
                        wiring=scenario.wiring)
    assert result.status == "complete", result.reason
    rt = result.timings["realtime"]
    assert seen == {"rows": 3 * 4096 + 1, "ring": 1024}
    assert rt["steps"] == 3 * 4096 + 1 and "steps_not_recorded" not in rt
    assert sum(rt["compute_histogram"]) == sum(rt["lateness_histogram"]) == rt["steps"]


def test_a_compiled_function_is_cached_under_the_digest_of_every_file_it_depends_on(tmp_path):
    """numba keys its cache on a function's own file: the loop's cached machine code inlines the pacing of
    another file, so its cache name carries a digest of every file it depends on; a changed dependency gives
    another name."""
    import sys
    import types
    from orchestrator import _intrinsics, _rt_intrinsics, drivers
    from orchestrator._compiled import cache_name
    dependency = tmp_path / "dependency.py"
    module = types.SimpleNamespace(__file__=str(dependency))
    names = []
    for text in ("a = 1\n", "a = 2\n"):
        dependency.write_text(text)
        names.append(cache_name(drivers._loop, (sys.modules["orchestrator.drivers"], module)))
    assert names[0] != names[1] and all(n.startswith("_loop_") for n in names)
    compiled = drivers._compile_numba()
    assert compiled.py_func.__qualname__ == cache_name(
        drivers._loop, (sys.modules["orchestrator.drivers"], _intrinsics, realtime, _rt_intrinsics))
