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
    check_verdicts(list(csv.DictReader(open(tmp_path / "map" / "criteria.csv"))))


def check_verdicts(rows):
    """The verdicts and ranges that docs/reproduction.md states, cell by cell."""
    assert len(rows) == 90
    stopped = []
    for row in rows:
        z, a3 = (float(row["beta2"]) - 9.9976e4) / SIGMA_BETA2, float(row["a3"])
        mark, j2, j4 = cell_mark(row), row["J2_measured"], row["J4_measured"]
        if row["controller"] == "paper_calibrated":
            assert mark is None and 8.16 < float(j2) < 9.53 and 7.88 < float(j4) < 8.88 and 3.17 < float(row["J4"]) < 4.04
        elif z <= -1.5 or (z == pytest.approx(-1.0) and a3 > 0):
            unstable = z == pytest.approx(-2.0) and a3 == 3.3
            assert mark == ("unstable" if unstable else "diverged"), row
            if unstable:
                assert round(float(j2)) == 293
            else:
                stopped.append(float(row["reason"].split("at t = ")[1].split(" ")[0]))
        else:
            assert mark is None and 3.36 < float(j2) < 3.64 and 3.41 < float(j4) < 3.73, row
    assert len(stopped) == 23 and 22.8 <= min(stopped) and max(stopped) < 40.7
