"""Where the benchmarks leave their measurements, and the performance tables made from them.

Each benchmark calls ``save(name, data)``: benchmarks/results/<name>.json (committed) and stdout.

    python benchmarks/report.py

writes docs/performance.md from the committed JSON, so the prose cannot drift from the measurement
(tests/test_benchmark_report.py checks that the committed Markdown is what this script makes of the JSON).
"""

from __future__ import annotations

import json
from pathlib import Path

FOLDER = Path(__file__).resolve().parent / "results"
DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"


def save(name: str, data) -> None:
    text = json.dumps(data, indent=2)
    print(text)
    FOLDER.mkdir(parents=True, exist_ok=True)
    (FOLDER / f"{name}.json").write_text(text + "\n")


def load(folder: Path, name: str):
    path = folder / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def table(header: list[str], rows: list[list]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + [
        "| " + " | ".join(str(c) for c in row) + " |" for row in rows]


def number(value, digits=2) -> str:
    return "–" if value is None else f"{value:,.{digits}f}"


def not_measured(script: str) -> list[str]:
    return [f"Not measured yet: run `python benchmarks/{script}`.", ""]


LOOP_ROWS = [  # key in us_per_step, what the row is
    ("fmu_work", "the FMUs' own work in the coupled run (C master minus C master over no-op FMI functions)"),
    ("c", "plain C master over the same tables (`benchmarks/c_master.c`)"),
    ("numba", "**compiled loop (numba)**"),
    ("python", "Python fallback driver"),
    ("fmpy", "fmpy `FMU2Slave` methods from a Python loop"),
    ("fmu_work_held", "the FMUs' own work, inputs held, no excitation (compiled loop minus it over no-ops)"),
    ("numba_held", "compiled loop, inputs held, no excitation (what a Jacobi engine does)"),
    ("ecospy", "ecospy, the same FMUs and connections (held)"),
    ("libcosimpy", "libcosimpy, the same (held)"),
]


def master_overhead(m) -> list[str]:
    out = ["## Master overhead per coupled step", ""]
    if m is None:
        return out + not_measured("master_overhead.py")
    out += [f"`python benchmarks/master_overhead.py --seconds {m['seconds']:g} --repeat {m['repeat']}`: the benchmark "
            f"loop of El Centro, case 4, Intact w/o d (4 FMUs) over {m['steps']:,} steps, every row timed in each of "
            f"{m['repeat']} interleaved repetitions, the best (minimum) reported. The master's own work is the "
            "same loop over the same tables calling FMI functions that do nothing (C master, compiled loop), or, "
            "for the other rows, the row minus the FMUs' own work of the same loop (held or not).", ""]
    us, overhead = m["us_per_step"], m["master_overhead_us_per_step"]
    rows = [[label, number(us[key]), number(overhead.get(key)) if key in overhead else "–"]
            for key, label in LOOP_ROWS if key in us]
    out += table(["loop", "µs per coupled step", "of which the master's own work"], rows) + [""]
    out += [f"- {name}: {value:.3g}" if isinstance(value, float) else
            f"- {name}: " + ", ".join(f"{k} {v:.3g}" for k, v in value.items()) for name, value in m["ratios"].items()]
    out += [f"- {name}: not measured ({why})" for name, why in m.get("unavailable", {}).items()] + [""]
    fresh = m.get("elcentro_fresh_process")
    if fresh:
        out += [f"A whole El Centro run (Damaged w/ d, 168,674 steps, 4 FMUs, criteria, Parquet storage, no plots) "
                f"in a fresh process, {m['repeat']} times each, with the FMUs built and numba's cache warm:", ""]
        rows = [[mode.replace("_", " "), number(r["wall_s"]["median"]), number(r["wall_s"]["best"]),
                 number(r["loop_s"]["median"]), number(r["compile_s"]["median"])] for mode, r in fresh.items()]
        out += table(["FMUs run", "wall s, median", "wall s, best", "loop s, median", "loading compiled code s, median"],
                     rows) + [""]
    return out


def long_run(runs) -> list[str]:
    out = ["## Long runs", ""]
    if runs is None:
        return out + not_measured("long_run.py")
    out += ["`python benchmarks/long_run.py`: a synthetic Kanai–Tajimi record through the benchmark loop, histories "
            "stored every 64th point, criteria at the full rate, plots made. Memory is sampled in the forked child "
            "that steps the FMUs and fills the log ring, and in the `rths run` process (the parent), which drains the "
            "ring to the log file and reads it memory-mapped (file pages the kernel can drop); the kernel's "
            "high-water mark of the largest process bounds the samples.", ""]
    rows = [[number(r["minutes"], 1), f"{r['points']:,}", r["status"], number(r["wall_s"]), number(r["loop_s"]),
             r["child_peak_anon_MB"], r["child_peak_file_MB"], r["parent_peak_anon_MB"], r["parent_peak_file_MB"],
             r["tree_max_rss_MB"], r["full_rate_log_MB"], r["results_on_disk_MB"]] for r in runs]
    header = ["minutes", "steps", "status", "wall s", "loop s", "child heap MB", "child file pages MB",
              "parent heap MB", "parent file pages MB", "max RSS MB", "full-rate log MB", "results on disk MB"]
    out += table(header, rows) + [""]
    staged = [r for r in runs if r.get("parent_stages_MB")]
    if not staged:
        return out
    stages = list(staged[0]["parent_stages_MB"])
    loop = [r["parent_stages_MB"]["loop end"] - r["parent_stages_MB"]["loop start"] for r in staged]
    after = [max(r["parent_stages_MB"].values()) - r["parent_stages_MB"]["loop end"] for r in staged]
    minutes = ", ".join(number(r["minutes"], 0) for r in staged)
    out += ["The parent's heap (MB) as the loop starts (the scenario loaded, its excitations built: a Kanai–Tajimi "
            "motion's peak found by a pass over the run) and as it ends, and its peak in each stage after it. The "
            "stages read the log in chunks (criteria, validity: 2^17 rows; the time history: 2 MiB of rows per "
            "Parquet row group; plots: the envelope of 8192 stretches of the run). The criteria are those of the "
            "whole-array computation: J2–J9 bit for bit, J1's lag correlations to the last ulps "
            f"(`tests/test_chunked.py`). For {minutes} minutes the heap grows during the loop by "
            f"{', '.join(map(str, loop))} MB and from the loop's end to the last stage by "
            f"{', '.join(map(str, after))} MB: the libraries the stages load (pyarrow, matplotlib) and their "
            f"chunks; the parent's peak differs by {staged[-1]['parent_peak_anon_MB'] - staged[0]['parent_peak_anon_MB']} "
            f"MB between the shortest and the longest run.", ""]
    out += table(["minutes", *stages], [[number(r["minutes"], 1), *r["parent_stages_MB"].values()] for r in staged])
    return out + ["", "The time history in CSV is written in the same chunks as Parquet. A MATLAB file cannot be: "
                  "each variable of a MAT v5 file is one compressed block, so the signals are written one at a "
                  "time, under 6 times the stored history of one signal at once (8 bytes a stored row, in "
                  "float64; `tests/test_output_files.py`); store every n-th point (`log.every`) to bound it.", ""]


def monte_carlo(m) -> list[str]:
    out = ["## Monte Carlo throughput", ""]
    if m is None:
        return out + not_measured("monte_carlo_throughput.py")
    out += [f"`python benchmarks/monte_carlo_throughput.py --count {m['runs']}`: {m['runs']} whole El Centro runs of "
            "perturbed plants (case 4, Damaged w/ d, `paper_calibrated`), 2 processes or workers.", ""]
    rows = [[name, number(m[name]["seconds"]), number(m[name]["runs_per_minute"], 1), m[name]["failed"]]
            for name in ("local", "dask") if name in m]
    out += table(["executor", "seconds", "runs per minute", "failed"], rows)
    return out + ["", f"Identical criteria on both executors: {'yes' if m.get('identical_criteria') else 'no'}.", ""]


def realtime_jitter(r) -> list[str]:
    out = ["## Real-time jitter", ""]
    if r is None or "modes" not in r:
        return out + not_measured("realtime_jitter.py")
    runs = r["modes"][next(iter(r["modes"]))]["runs"]
    length = f"{r['stop_time']} s of El Centro" if r.get("stop_time") else "whole El Centro runs (168,674 steps)"
    out += [f"`python benchmarks/realtime_jitter.py`: {length} paced at 4096 Hz with `rths run --realtime` and its "
            f"default stop rule, {runs} per mode, interleaved; per mode the worst of its runs.", ""]
    rows = [[mode, f"{m['completed']} of {m['runs']}", m["missed_first_second_max"], m["missed_max"],
             m["longest_miss_run_max"], number(m["lateness_p99_us_max"]), number(m["lateness_p99.9_us_max"]),
             number(m["lateness_max_us_max"]), number(m["compute_p99.9_us_max"])] for mode, m in r["modes"].items()]
    out += table(["mode", "completed", "misses in the first second", "misses", "longest run of misses",
                  "lateness p99 (µs)", "p99.9 (µs)", "max (µs)", "compute p99.9 (µs)"], rows)
    stopped = sorted({f"{x['mode']}: {x['reason']}" for x in r["runs"] if not x["completed"]})
    causes = [f"- missed deadlines by cause (`--trace`), {mode}: " +
              ", ".join(f"{n:,} {cause}" for cause, n in m["missed_by_cause"].items())
              for mode, m in r["modes"].items() if m.get("missed_by_cause")]
    lines = [f"- stopped: {line}" for line in stopped] + causes
    return out + [""] + lines + ([""] if lines else [])


def monitor_overhead(m) -> list[str]:
    out = ["## The live monitor's cost to a real-time run", ""]
    if m is None:
        return out + not_measured("monitor_overhead.py")
    out += [f"`python benchmarks/monitor_overhead.py --pairs {m['pairs']}`: El Centro ({m['stop_time_s']}) paced "
            "with `rths run --realtime --monitor`, interleaved, without a page open and with a headless Chromium "
            "showing the live page on the same machine; medians of the runs.", ""]
    keys = [("missed", "missed deadlines", 0), ("lateness_p50_us", "lateness p50 (µs)", 2),
            ("lateness_p99_us", "lateness p99 (µs)", 2), ("lateness_max_us", "lateness max (µs)", 1),
            ("compute_p50_us", "compute p50 (µs)", 2), ("compute_p99_us", "compute p99 (µs)", 2)]
    rows = [[label] + [number(m["median"][mode][key], digits) for mode in ("no client", "headless client")]
            for key, label, digits in keys]
    return out + table(["per run", "no client", "headless client"], rows) + [""]


def render(folder: Path = FOLDER) -> str:
    lines = ["# Performance", "",
             "Generated by `python benchmarks/report.py` from the JSON the benchmarks wrote into `benchmarks/results/`:",
             "do not edit by hand, rerun the benchmark and the script. Wall-clock figures depend on the machine and its",
             "load; the ratios within one run are what carries over.", ""]
    lines += master_overhead(load(folder, "master_overhead"))
    lines += long_run(load(folder, "long_run"))
    lines += monte_carlo(load(folder, "monte_carlo_throughput"))
    lines += realtime_jitter(load(folder, "realtime_jitter"))
    lines += monitor_overhead(load(folder, "monitor_overhead"))
    return "\n".join(lines).rstrip() + "\n"


def main() -> None:
    DOC.parent.mkdir(parents=True, exist_ok=True)
    DOC.write_text(render())
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
