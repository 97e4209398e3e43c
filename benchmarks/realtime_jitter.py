"""Jitter of a whole El Centro run in real time (rths run --realtime): 168,674 steps paced at 4096 Hz.

    python benchmarks/realtime_jitter.py

Prints and writes build/benchmarks/realtime_jitter.json: per-step compute time and lateness (p50, p99, max),
missed deadlines and the histograms. Takes the record's 41 s.
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from report import save  # noqa: E402


def main() -> None:
    with tempfile.TemporaryDirectory() as out:
        subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "elcentro_case4_damaged.yaml"),
                        "--realtime", "--max-misses", "1000000", "--no-plots", "--quiet", "--out", out], check=True, cwd=REPO)
        rt = json.loads((Path(out) / "run.json").read_text())["timings"]["realtime"]
    save("realtime_jitter", rt)


if __name__ == "__main__":
    main()
