"""Memory of long runs: a synthetic (Kanai-Tajimi) ground motion of 1, 10 and 30 minutes through the benchmark loop.

    python benchmarks/long_run.py [--minutes 1 10 30]

Each run is a fresh `rths run` (with its plots), which steps the FMUs in a forked child. Every process of
that tree is sampled from /proc every 20 ms: peak anonymous memory (the heap: what must stay bounded) and
peak resident file pages (the memory-mapped full-rate log, which the kernel can write back and drop), for the
parent (`rths run` itself) and for the child that steps the FMUs. The parent also samples itself every 5 ms
per stage (benchmarks/memory_stages.py): its anonymous memory when the loop starts and its peak in each stage
after it (criteria, time history, validity, plots, report). The kernel's own high-water mark of the largest
process of the tree (getrusage(RUSAGE_CHILDREN).ru_maxrss of a wrapper that only waits for it) bounds the
samples from above. Histories are stored every 64th point; criteria use the full rate.
Results: printed, and written to benchmarks/results/long_run.json.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from report import save  # noqa: E402

# waits for `rths run` and reports the kernel's peak RSS of its largest descendant, in kB (Linux)
WRAPPER = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=False, stdout=subprocess.DEVNULL); "
           "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")


AFTER_THE_LOOP = ("criteria", "timeseries", "plots", "validity", "report")  # in the order the run goes through them


def status(pid: int) -> dict[str, int]:
    out = {}
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            key, _, value = line.partition(":")
            if key in ("RssAnon", "RssFile"):
                out[key] = int(value.split()[0]) // 1024  # MB
    except OSError:
        pass
    return out


def children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def scenario_file(minutes: float, folder: Path) -> Path:
    scenario = folder / "long.json"
    scenario.write_text(json.dumps({
        "benchmark": {"structure": "damaged_with_damper", "case": 4, "controller": "adaptive_smc",
                      "excitation": {"type": "kanai_tajimi", "omega_g": 15.6, "zeta_g": 0.6, "peak": 3.0,
                                     "duration": 60.0 * minutes, "seed": 1}},
        "log": {"every": 64}}))
    return scenario


def run(minutes: float, folder: Path) -> dict:
    stages = folder / "stages.json"
    command = [sys.executable, str(Path(__file__).resolve().parent / "memory_stages.py"), str(stages), "run",
               str(scenario_file(minutes, folder)), "--out", str(folder / "run"), "--quiet"]
    t0 = time.perf_counter()
    wrapper = subprocess.Popen([sys.executable, "-c", WRAPPER, *command], cwd=REPO, stdout=subprocess.PIPE, text=True)
    peaks: dict[str, dict[str, int]] = {"parent": {}, "child": {}}
    while wrapper.poll() is None:
        for parent in children(wrapper.pid):  # `rths run`; its descendants hold the data
            for role, pids in (("parent", [parent]), ("child", children(parent))):
                for pid in pids:
                    for key, value in status(pid).items():
                        peaks[role][key] = max(peaks[role].get(key, 0), value)
        time.sleep(0.02)
    wall = time.perf_counter() - t0
    max_rss_MB = int(wrapper.stdout.read().split()[-1]) // 1024
    record = json.loads((folder / "run" / "run.json").read_text())
    disk = sum(p.stat().st_size for p in (folder / "run").iterdir()) // (1 << 20)
    return {"minutes": minutes, "points": record["points"], "status": record["status"], "wall_s": round(wall, 2),
            "loop_s": record["timings"].get("loop_s"),
            "child_peak_anon_MB": peaks["child"].get("RssAnon"), "child_peak_file_MB": peaks["child"].get("RssFile"),
            "parent_peak_anon_MB": peaks["parent"].get("RssAnon"),
            "parent_peak_file_MB": peaks["parent"].get("RssFile"), "tree_max_rss_MB": max_rss_MB,
            "results_on_disk_MB": disk,
            "full_rate_log_MB": record["points"] * logged_columns(folder / "run") * 8 >> 20,
            "parent_stages_MB": parent_stages(json.loads(stages.read_text()))}


def parent_stages(stages: dict) -> dict[str, int]:
    """The parent's anonymous memory as the loop starts and as it ends, and its peak in each stage after it."""
    return {"loop start": stages["loop"]["start_MB"], "loop end": stages["criteria"]["start_MB"],
            **{stage: stages[stage]["peak_MB"] for stage in AFTER_THE_LOOP if stage in stages}}


def logged_columns(run_folder: Path) -> int:
    """Columns of the full-rate log: those of the stored histories (the same signals, every 64th point)."""
    import pyarrow.parquet as pq
    return len(pq.read_schema(run_folder / "timeseries.parquet").names)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1, 10, 30])
    args = ap.parse_args()
    report = []
    for minutes in args.minutes:
        with tempfile.TemporaryDirectory() as tmp:
            report.append(run(minutes, Path(tmp)))
            print(json.dumps(report[-1]))
    save("long_run", report)


if __name__ == "__main__":
    main()
