"""rths run --realtime: steps paced to the monotonic clock, statistics recorded, a clean stop when real time
is lost. (No timing thresholds beyond the pacing itself: the machines are shared.)"""

import json
import subprocess
import sys

from conftest import REPO


def rths(tmp_path, *args):
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(REPO / "scenarios" / "default.yaml"),
                          "--out", str(tmp_path), "--no-plots", "--quiet", "--realtime", *args],
                         capture_output=True, text=True, cwd=REPO)
    return out, json.loads((tmp_path / "run.json").read_text())


def test_realtime_run_is_paced_and_reports_its_timing(tmp_path):
    out, record = rths(tmp_path, "--set", "stop_time=1.5", "--max-misses", "1000000")
    assert out.returncode == 0, out.stderr
    rt = record["timings"]["realtime"]
    assert rt["steps"] == record["points"] == 6145
    assert record["timings"]["loop_s"] >= 1.5  # absolute deadlines: it cannot finish before the clock
    for key in ("compute_us", "lateness_us"):
        assert set(rt[key]) == {"p50", "p99", "max"} and rt[key]["p50"] <= rt[key]["p99"] <= rt[key]["max"]
    assert sum(rt["compute_histogram"]) == sum(rt["lateness_histogram"]) == rt["steps"]
    assert 0 <= rt["missed"] <= rt["steps"]
    assert (rt["missed"] == 0) == (rt["lateness_us"]["max"] == 0)  # a miss is a step finished after its deadline
    assert "deadlines missed" in out.stdout


def test_losing_real_time_stops_the_run_cleanly(tmp_path):
    out, record = rths(tmp_path, "--set", "stop_time=0.01", "--set", "tau=2e-6", "--max-misses", "5")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert "real time lost: 5 consecutive deadlines missed" in out.stderr
    assert record["status"] == "incomplete" and record["completed_points"] == 5
    assert record["timings"]["realtime"]["missed"] == 5
