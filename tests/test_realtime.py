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

from conftest import REPO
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
# exit): any other system call kills the process with SIGSYS.
PACED_SECTION = textwrap.dedent("""
    import ctypes, resource, os, sys
    from orchestrator import drivers, master, realtime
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
        seccomp_only(ALLOWED)
        before = resource.getrusage(resource.RUSAGE_SELF)
        compiled(*args)
        after = resource.getrusage(resource.RUSAGE_SELF)
        faults = after.ru_minflt - before.ru_minflt + after.ru_majflt - before.ru_majflt
        os._exit(min(faults, 99) if outcome[1] == drivers.DONE and outcome[0] == args[2] else 100)

    drivers.DRIVERS["numba"] = paced_section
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
    assert out.returncode != -31, "a system call other than the waits in the paced section (SIGSYS)"
    assert out.returncode != 100, "the paced run did not complete"
    if "nor faulted in" in out.stdout:  # a kernel older than 5.14 without the lock: an FMU's memory faults
        pytest.skip(f"memory neither locked nor faulted in here ({out.stdout.strip()}); faults: {out.returncode}")
    assert memory == "as granted" or "memory not locked" in out.stdout and "its pages faulted in" in out.stdout
    assert out.returncode == 0, f"{out.returncode} page faults in the paced section\n{out.stderr}"


def test_the_documented_defaults_are_the_defaults():
    doc = (REPO / "docs" / "realtime.md").read_text()
    d = realtime.DEFAULTS
    assert f"(default **{d['max_misses']}**)" in doc and f"(default **{d['max_lateness']:g} s**)" in doc
    assert f"(default **{d['priority']}**; 0: do not ask)" in doc and f"until {d['spin'] * 1e6:.0f} µs before" in doc
    assert f"{log_ring.RING_SECONDS:g} s of log, at most {log_ring.RING_MAX_BYTES >> 20} MiB" in doc
