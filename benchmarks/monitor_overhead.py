"""Does watching a run cost it real time? A/B, interleaved: whole El Centro runs in real time
(rths run --realtime --monitor) with no page open (A) and with a headless Chromium showing the live page (B).

    python benchmarks/monitor_overhead.py [--pairs 3] [--stop-time SECONDS]

The run always serves the monitor, so the only difference between A and B is a client being fed 30 frames a
second (and the browser rendering them on this machine). Writes benchmarks/results/monitor_overhead.json:
per run the missed deadlines and lateness p50/p99/max, and per mode the medians.
"""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(REPO / "tests"))

from report import save  # noqa: E402


def one_run(stop_time: float, with_client: bool, workdir: Path) -> dict:
    out = workdir / ("B" if with_client else "A")
    proc = subprocess.Popen([sys.executable, "-m", "orchestrator.cli", "run",
                             str(REPO / "scenarios" / "elcentro_case4_damaged.yaml"),
                             *(["--set", f"stop_time={stop_time}"] if stop_time else []),
                             "--realtime", "--max-misses", "100000000", "--no-plots", "--monitor", "--port", "0",
                             "--out", str(out)], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    driver = None
    url = next(line.split()[1] for line in proc.stderr if line.startswith("monitor: "))
    if with_client:
        from test_monitor import _browser
        driver = _browser(workdir)
        driver.get(url)
    proc.communicate()
    if driver:
        driver.quit()
    rt = json.loads((out / "run.json").read_text())["timings"]["realtime"]
    return {"client": with_client, "missed": rt["missed"], "steps": rt["steps"],
            **{f"lateness_{k}_us": rt["lateness_us"][k] for k in ("p50", "p99", "max")},
            **{f"compute_{k}_us": rt["compute_us"][k] for k in ("p50", "p99", "max")}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--stop-time", type=float, help="shorter runs (a multiple of tau); default: the whole record")
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for pair in range(args.pairs):
            for with_client in ((False, True) if pair % 2 == 0 else (True, False)):  # interleaved, alternating
                runs.append(one_run(args.stop_time, with_client, Path(tmp)))
                print(runs[-1], file=sys.stderr)
    modes = {}
    for label, client in (("no client", False), ("headless client", True)):
        mine = [r for r in runs if r["client"] == client]
        modes[label] = {k: statistics.median(r[k] for r in mine) for k in mine[0] if k != "client"}
    save("monitor_overhead", {"stop_time_s": args.stop_time or "the whole record (41.18 s)", "pairs": args.pairs, "runs": runs, "median": modes})


if __name__ == "__main__":
    main()
