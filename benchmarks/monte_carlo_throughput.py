"""Throughput of Monte Carlo sweeps: runs per minute on the local process pool and on a two-worker Dask
LocalCluster, for the same perturbed plants (El Centro, case 4, Damaged w/ d, the whole record).

    python benchmarks/monte_carlo_throughput.py [--count 20]

Results: printed, and written to benchmarks/results/monte_carlo_throughput.json (`python benchmarks/report.py`
turns them into docs/performance.md).
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from report import save  # noqa: E402

from orchestrator.sweep import run_sweep  # noqa: E402



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=20, help="perturbed plants")
    args = ap.parse_args()
    report = {"runs": args.count}
    with tempfile.TemporaryDirectory() as tmp:
        sweep = Path(tmp) / "mc.yaml"
        sweep.write_text("benchmark: {controller: adaptive_smc, excitation: elcentro, structure: damaged_with_damper,"
                         f" case: 4, configuration: paper_calibrated}}\nperturbations: {{count: {args.count}, seed: 1}}\n"
                         "matrix: {controller: [adaptive_smc]}\n")
        for executor in ("local", "dask"):
            t0 = time.perf_counter()
            _, failed = run_sweep(sweep, Path(tmp) / executor, jobs=2, executor=executor)
            elapsed = time.perf_counter() - t0
            report[executor] = {"seconds": round(elapsed, 2), "runs_per_minute": round(60 * args.count / elapsed, 1),
                                "failed": failed}
        same = (Path(tmp) / "local" / "criteria.csv").read_text() == (Path(tmp) / "dask" / "criteria.csv").read_text()
        report["identical_criteria"] = same
    save("monte_carlo_throughput", report)


if __name__ == "__main__":
    main()
