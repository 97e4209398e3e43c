"""The robustness maps of the reproduction report, rerun from scratch (slow: 90 runs of El Centro)."""

import csv
import subprocess
import sys

import pytest

from conftest import REPO
from orchestrator.robustness_plot import cell_mark

SIGMA_BETA2 = 3.3e3  # 1/s2, the benchmark's standard deviation of beta2 (benchmark/perturbation.py)


@pytest.mark.slow
def test_the_monte_carlo_map_reproduces_where_paper_diverges(tmp_path):
    """scenarios/maps/monte_carlo_perturbation.yaml (docs/reproduction.md): paper fails in every cell with beta2
    at or below -1.5 sigma and at -1 sigma for every a3 but 0 (23 diverged, one unstable: beta2 -2 sigma, a3
    nominal), tracks everywhere else with J2 on x_m 3.37-3.63 %; paper_calibrated tracks in all 45 cells."""
    done = subprocess.run([sys.executable, "-m", "orchestrator.cli", "map",
                           str(REPO / "scenarios" / "maps" / "monte_carlo_perturbation.yaml"), "--out",
                           str(tmp_path / "map"), "--quiet"], capture_output=True, text=True, cwd=REPO)
    assert done.returncode == 0, done.stderr
    rows = list(csv.DictReader(open(tmp_path / "map" / "criteria.csv")))
    assert len(rows) == 90
    for row in rows:
        z, a3 = (float(row["beta2"]) - 9.9976e4) / SIGMA_BETA2, float(row["a3"])
        mark = cell_mark(row)
        if row["controller"] == "paper_calibrated":
            assert mark is None and 8.1 < float(row["J2_measured"]) < 9.6, row
        elif z <= -1.5 or (z == pytest.approx(-1.0) and a3 > 0):
            expected = "unstable" if (z == pytest.approx(-2.0) and a3 == 3.3) else "diverged"
            assert mark == expected, row
        else:
            assert mark is None and 3.36 < float(row["J2_measured"]) < 3.64, row
