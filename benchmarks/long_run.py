"""Memory of long runs: a synthetic (Kanai-Tajimi) ground motion of 1 and 10 minutes through the benchmark loop.

    python benchmarks/long_run.py [--minutes 1 10]

Each run is a fresh `rths run` process whose memory is sampled from /proc every 20 ms: peak anonymous memory
(the heap: what must stay bounded) and peak resident file pages (the memory-mapped full-rate log, which the
kernel can write back and drop). Histories are stored every 64th point; criteria use the full rate.
Results: printed, and written to build/benchmarks/long_run.json.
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


def status(pid: int) -> dict[str, int]:
    out = {}
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            key, _, value = line.partition(":")
            if key in ("RssAnon", "RssFile", "VmHWM"):
                out[key] = int(value.split()[0]) // 1024  # MB
    except OSError:
        pass
    return out


def run(minutes: float, folder: Path) -> dict:
    scenario = folder / "long.json"
    scenario.write_text(json.dumps({
        "benchmark": {"structure": "damaged_with_damper", "case": 4, "controller": "adaptive_smc",
                      "excitation": {"type": "kanai_tajimi", "omega_g": 15.6, "zeta_g": 0.6, "peak": 3.0,
                                     "duration": 60.0 * minutes, "seed": 1}},
        "log": {"every": 64}}))
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out", str(folder / "run"),
                             "--no-plots", "--quiet"], cwd=REPO, stdout=subprocess.PIPE)
    peak: dict[str, int] = {}
    while proc.poll() is None:
        for key, value in status(proc.pid).items():
            peak[key] = max(peak.get(key, 0), value)
        time.sleep(0.02)
    record = json.loads((folder / "run" / "run.json").read_text())
    disk = sum(p.stat().st_size for p in (folder / "run").iterdir()) // (1 << 20)
    return {"minutes": minutes, "points": record["points"], "status": record["status"],
            "wall_s": round(time.perf_counter() - t0, 2), "peak_anon_MB": peak.get("RssAnon"),
            "peak_file_MB": peak.get("RssFile"), "results_on_disk_MB": disk,
            "full_rate_log_MB": record["points"] * (len(record["scenario"]["log"]["signals"]) + 1) * 8 >> 20}



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, nargs="+", default=[1, 10])
    args = ap.parse_args()
    report = []
    for minutes in args.minutes:
        with tempfile.TemporaryDirectory() as tmp:
            report.append(run(minutes, Path(tmp)))
            print(json.dumps(report[-1]))
    save("long_run", report)


if __name__ == "__main__":
    main()
