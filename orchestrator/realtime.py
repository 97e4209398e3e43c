"""Real time: the process made ready before the clock starts, the pacing of every communication point inside
the compiled loop, and the statistics a lab reads afterwards.

Pacing (``pace``, called by the loop at the end of each communication point k): step k must be done by
start + (k+1) tau on the monotonic clock (absolute deadlines: no drift). A step done in time sleeps with
``clock_nanosleep(TIMER_ABSTIME)`` until ``spin`` before its deadline, then spins on ``clock_gettime`` (vDSO:
no system call) to the deadline: the kernel wakes a sleeper tens of microseconds late, and sleeping most of
the wait keeps a SCHED_FIFO loop clear of the kernel's real-time throttling. A step done late does not wait.

The stop rule: ``max_misses`` consecutive deadlines missed, or one step later than ``max_lateness`` seconds,
sets the stop flag (``stop.py``) with the cause. Defaults (``DEFAULTS``): a stall of a shared machine of up to
~40 ms trips neither, a loop that cannot keep up trips within 50 ms of falling behind.
"""

from __future__ import annotations

import ctypes
import gc
import os
import resource
import time

import numpy as np

from .fmu import STEP_FUNCTIONS
from .step_record import StepRecord
from .stop import LOST_LATENESS, LOST_MISSES, STOP

# control block slots of the pacing (slot 0 is the stop flag, stop.STOP)
PACED, START_NS, TAU_PS, MAX_MISSES, MAX_LATE_NS, SPIN_NS, GETTIME, SLEEP, WOKE_NS, CONSECUTIVE, TIMESPEC = \
    range(1, 12)  # TIMESPEC: two slots, a struct timespec for the clock calls
LAST_LATE_NS = 13
CLOCK_MONOTONIC, TIMER_ABSTIME = 1, 1
DEFAULTS = {"max_misses": 200, "max_lateness": 0.05, "cpu": None, "priority": 80, "spin": 60e-6}
EDGES_US = [0, 5, 10, 20, 50, 100, 150, 200, 250, 500, 1000, 1e12]


def _pace(k, control, step_times):
    """After the work of communication point k: record its compute time and lateness (row k % R of the ring
    ``step_times``, ``step_record.py``), apply the stop rule, wait for its deadline. Written once: run as
    Python with ctypes callers or compiled (``compiled_pace``)."""
    timespec = control.ctypes.data + 8 * TIMESPEC
    call_gettime(control[GETTIME], CLOCK_MONOTONIC, timespec)
    now = control[TIMESPEC] * 1_000_000_000 + control[TIMESPEC + 1]
    deadline = control[START_NS] + (k + 1) * control[TAU_PS] // 1000
    row = k % step_times.shape[0]
    step_times[row, 0] = now - control[WOKE_NS]
    if now > deadline:
        step_times[row, 1] = now - deadline
        control[CONSECUTIVE] += 1
        control[LAST_LATE_NS] = now - deadline
        if control[STOP] == 0 and control[CONSECUTIVE] >= control[MAX_MISSES]:
            control[STOP] = LOST_MISSES
        if control[STOP] == 0 and now - deadline > control[MAX_LATE_NS]:
            control[STOP] = LOST_LATENESS
        control[WOKE_NS] = now
        return
    step_times[row, 1] = 0
    control[CONSECUTIVE] = 0
    wake = deadline - control[SPIN_NS]
    if wake > now:
        control[TIMESPEC], control[TIMESPEC + 1] = wake // 1_000_000_000, wake % 1_000_000_000
        call_sleep(control[SLEEP], CLOCK_MONOTONIC, TIMER_ABSTIME, timespec, 0)
    while now < deadline:
        call_gettime(control[GETTIME], CLOCK_MONOTONIC, timespec)
        now = control[TIMESPEC] * 1_000_000_000 + control[TIMESPEC + 1]
    control[WOKE_NS] = now


class _Caller:
    def __init__(self, *argtypes):
        self.prototype, self.cache = ctypes.CFUNCTYPE(ctypes.c_int, *argtypes), {}

    def __call__(self, address, *args):
        fn = self.cache.get(int(address))
        if fn is None:
            fn = self.cache[int(address)] = self.prototype(int(address))
        return fn(*(int(a) for a in args))


call_gettime = _Caller(ctypes.c_int, ctypes.c_void_p)
call_sleep = _Caller(ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
_call_values = _Caller(ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p)  # fmi2Get/SetReal
pace = _pace  # the Python driver's
_compiled = None


def compiled_pace():
    global _compiled
    if _compiled is None:
        import sys

        from . import _rt_intrinsics
        from ._compiled import compile_cached
        namespace = dict(globals(), call_gettime=_rt_intrinsics.call_gettime, call_sleep=_rt_intrinsics.call_sleep)
        _compiled = compile_cached(_pace, namespace, (sys.modules[__name__], _rt_intrinsics))
    return _compiled


_libc = ctypes.CDLL(None, use_errno=True)


class Pacing:
    """One paced run: options (``DEFAULTS``), the per-step times, the preparation and what it was granted."""

    def __init__(self, options: dict, tau: float, n_points: int, control: np.ndarray):
        self.options = {**DEFAULTS, **{k: v for k, v in options.items() if v is not None}}
        self.tau, self.control = tau, control
        self.record = StepRecord(n_points, tau)  # a ring drained to a file: bounded whatever the run's length
        self.step_times = self.record.ring
        self.granted: list[str] = []
        self.counts: dict[str, int] = {}  # of the paced section, from getrusage
        self._restore = self._usage = None

    def prepare(self, touch=()) -> str:
        """Before the clock: fault in what the loop touches, lock memory, pin, raise priority, GC off. Returns
        the line saying what was granted."""
        c, o = self.control, self.options
        c[PACED], c[TAU_PS], c[MAX_MISSES] = 0, round(self.tau * 1e12), o["max_misses"]
        c[MAX_LATE_NS], c[SPIN_NS] = round(o["max_lateness"] * 1e9), round(o["spin"] * 1e9)
        c[GETTIME] = ctypes.cast(_libc.clock_gettime, ctypes.c_void_p).value
        c[SLEEP] = ctypes.cast(_libc.clock_nanosleep, ctypes.c_void_p).value
        for array in touch:
            if array.size and array.flags.writeable:
                array.reshape(-1)[::512] = array.reshape(-1)[::512]  # one write per 4 KiB page
            elif array.size:
                float(array.reshape(-1)[::512].sum())
        self._restore = (os.sched_getaffinity(0), os.sched_getscheduler(0), os.sched_getparam(0), gc.isenabled())
        self.granted = [self._pin(o["cpu"]), self._priority(o["priority"]), self._lock_memory()]
        gc.collect()
        gc.disable()
        return "real time: " + "; ".join(self.granted)

    def _pin(self, cpu) -> str:
        cpu = loop_cpu(cpu)
        try:
            os.sched_setaffinity(0, {cpu})
            return f"pinned to CPU {cpu}"
        except OSError as e:
            return f"CPU {cpu} not granted ({e.strerror})"

    @staticmethod
    def _priority(priority: int) -> str:
        if not priority:
            return "normal scheduling (--priority 0)"
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            return f"SCHED_FIFO priority {priority}"
        except OSError as e:
            return f"SCHED_FIFO {priority} not granted ({e.strerror})"

    @staticmethod
    def _lock_memory() -> str:
        MCL_CURRENT = 1  # what is mapped now: everything the loop touches was allocated and touched above
        if _libc.mlockall(MCL_CURRENT) == 0:
            return "memory locked"
        why = os.strerror(ctypes.get_errno())
        limit = resource.getrlimit(resource.RLIMIT_MEMLOCK)[0]
        shown = "unlimited" if limit == resource.RLIM_INFINITY else f"{limit >> 10} KiB"
        return f"memory not locked ({why}; RLIMIT_MEMLOCK {shown}), " + \
            ("its pages faulted in" if _populate() else "nor faulted in")

    def start(self) -> None:
        """The clock starts: t = 0 is now."""
        c = self.control
        self._usage = resource.getrusage(resource.RUSAGE_SELF)
        c[CONSECUTIVE] = 0
        c[START_NS] = c[WOKE_NS] = time.monotonic_ns()
        c[PACED] = 1

    def finish(self) -> None:
        """Back to how the process was (an in-process run leaves the process as it found it)."""
        self.control[PACED] = 0
        usage = resource.getrusage(resource.RUSAGE_SELF)
        self.counts = {"page_faults": usage.ru_minflt + usage.ru_majflt - self._usage.ru_minflt - self._usage.ru_majflt,
                       "context_switches_voluntary": usage.ru_nvcsw - self._usage.ru_nvcsw,
                       "context_switches_involuntary": usage.ru_nivcsw - self._usage.ru_nivcsw,
                       "cpu_s": usage.ru_utime + usage.ru_stime - self._usage.ru_utime - self._usage.ru_stime}
        _libc.munlockall()
        if self._restore:
            affinity, policy, param, gc_on = self._restore
            try:
                os.sched_setscheduler(0, policy, param)
                os.sched_setaffinity(0, affinity)
            except OSError:
                pass
            if gc_on:
                gc.enable()

    def summary(self, done: int) -> dict:
        steps = self.record.steps(done)
        compute, late = steps[:, 0] / 1e3, steps[:, 1] / 1e3
        first_second = min(len(steps), int(round(1.0 / self.tau)))
        lost = {"steps_not_recorded": self.record.not_recorded} if self.record.not_recorded else {}
        return {"steps": done, **lost, "missed": int(np.count_nonzero(late)),
                "missed_first_second": int(np.count_nonzero(late[:first_second])),
                "longest_miss_run": longest_run(late > 0),
                "max_consecutive_allowed": self.options["max_misses"],
                "max_lateness_allowed_s": self.options["max_lateness"], "granted": self.granted, **self.counts,
                "compute_us": quantiles(compute), "lateness_us": quantiles(late),
                "histogram_edges_us": EDGES_US[:-1] + ["inf"],
                "compute_histogram": np.histogram(compute, EDGES_US)[0].tolist(),
                "lateness_histogram": np.histogram(late, EDGES_US)[0].tolist()}


def warm_calls(functions: np.ndarray, components: np.ndarray, ops: np.ndarray, log_vars: np.ndarray) -> None:
    """Before the clock, on the real instances: every variable the loop reads is read and every input it sets
    is set to the value it holds (no step is taken: an FMU bridging to a rig must not move it). The FMUs' code
    and data on these paths is then paged in and cached."""
    get, put = STEP_FUNCTIONS.index("fmi2GetReal"), STEP_FUNCTIONS.index("fmi2SetReal")
    vr, value = np.zeros(1, dtype=np.uint32), np.zeros(1)
    reals = [(f, r) for f, r, type_ in log_vars if type_ == 0 and f >= 0]  # the log's Real FMU columns
    for f, r in reals + [(op[1], op[2]) for op in ops if op[0] == 1]:
        vr[0] = r
        _call_values(functions[f, get], components[f], vr.ctypes.data, 1, value.ctypes.data)
    for op in ops:
        vr[0] = op[4]
        if _call_values(functions[op[3], get], components[op[3]], vr.ctypes.data, 1, value.ctypes.data) < 2:
            _call_values(functions[op[3], put], components[op[3]], vr.ctypes.data, 1, value.ctypes.data)


def _populate() -> bool:
    """Without the lock, what mlockall would have done but the locking: every mapping the process uses
    (``_mappings``) is faulted in now (Linux 5.14), a writable one with madvise(MADV_POPULATE_WRITE) (a private
    page becomes the process's own copy), the others, the code and constants of every library and FMU, with
    MADV_POPULATE_READ: a code path the warm-up did not run would otherwise fault the first time the loop runs
    it. False if the kernel cannot."""
    MADV_POPULATE_READ, MADV_POPULATE_WRITE = 22, 23
    madvise = _libc.madvise
    madvise.argtypes, ok = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int], False
    for low, high, permissions in _mappings():
        advice = MADV_POPULATE_WRITE if permissions[1] == "w" else MADV_POPULATE_READ
        ok = madvise(low, high - low, advice) == 0 or ok
    return ok


_KERNEL_PAGES = {"[vvar]", "[vvar_vclock]", "[vsyscall]"}


def _mappings(largest=256 << 20) -> list[tuple[int, int, str]]:
    """(start, end, permissions) of the mappings of this process (/proc/self/maps) that it can read or write,
    up to ``largest`` bytes (a larger one is a reservation the loop does not use), but the kernel's clock and
    system call pages (mapped when used, and no madvise can)."""
    found = []
    with open("/proc/self/maps") as maps:
        for line in maps:
            span, permissions, *rest = line.split()
            low, high = (int(x, 16) for x in span.split("-"))
            if permissions[:2] != "--" and high - low <= largest and rest[-1] not in _KERNEL_PAGES:
                found.append((low, high, permissions))
    return found


def absent_pages() -> int:
    """Pages of the mappings ``_populate`` faults in that are not in the page tables (/proc/self/pagemap, bit
    63: present): each is a page fault when the loop first touches it."""
    absent = 0
    with open("/proc/self/pagemap", "rb") as pagemap:
        for low, high, _ in _mappings():
            pagemap.seek(low // 4096 * 8)
            entries = np.frombuffer(pagemap.read((high - low) // 4096 * 8), dtype=np.uint64)
            absent += int(np.count_nonzero(entries >> np.uint64(63) == 0))
    return absent


def loop_cpu(cpu: int | None) -> int:
    """The CPU the stepping process is pinned to: the one asked for, or the last this process may use."""
    return max(os.sched_getaffinity(0)) if cpu is None else cpu


def quantiles(x: np.ndarray) -> dict:
    if not len(x):
        return {}
    p50, p99, p999 = np.percentile(x, [50, 99, 99.9])
    return {"p50": float(p50), "p99": float(p99), "p99.9": float(p999), "max": float(x.max())}


def longest_run(flags: np.ndarray) -> int:
    """The longest run of consecutive True values."""
    if not flags.any():
        return 0
    edges = np.diff(np.concatenate(([0], flags.astype(np.int8), [0])))
    return int((np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)).max())


def describe_loss(code: int, k: int, tau: float, control: np.ndarray) -> str:
    where = f"at t = {k * tau:.6f} s (step {k})"
    if code == LOST_MISSES:
        return f"real time lost: {int(control[MAX_MISSES])} consecutive deadlines missed {where}"
    return (f"real time lost: a step finished {control[LAST_LATE_NS] / 1e6:.3f} ms after its deadline, more than "
            f"--max-lateness {control[MAX_LATE_NS] / 1e9:g} s, {where}")


def summary_line(rt: dict) -> str:
    c, late = rt["compute_us"], rt["lateness_us"]
    if not c:
        return "real time: no step was paced"
    return (f"real time: {rt['missed']} of {rt['steps']} deadlines missed ({rt['missed_first_second']} in the first "
            f"second, at most {rt['longest_miss_run']} in a row); compute p50/p99/p99.9/max {c['p50']:.1f}/"
            f"{c['p99']:.1f}/{c['p99.9']:.1f}/{c['max']:.1f} µs, lateness p99/p99.9/max {late['p99']:.1f}/"
            f"{late['p99.9']:.1f}/{late['max']:.1f} µs")


def plot_histogram(rt: dict, path) -> None:
    """Compute time and lateness per step as histograms (counts on a log scale), from run.json's numbers."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    edges = rt["histogram_edges_us"]  # the last is "inf"
    labels = [f"{a:g}–{b:g}" for a, b in zip(edges[:-2], edges[1:-1])] + [f"> {edges[-2]:g}"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for ax, key, title in ((axes[0], "compute_histogram", "compute time per step"),
                           (axes[1], "lateness_histogram", "lateness per step (0: on time)")):
        ax.bar(range(len(labels)), rt[key], color="C0" if key.startswith("compute") else "C3")
        ax.set_yscale("symlog", linthresh=1)
        ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=8)
        ax.set_xlabel("µs")
        ax.set_title(title)
    axes[0].set_ylabel("steps")
    fig.suptitle(summary_line(rt).replace("; compute", ";\ncompute"), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
