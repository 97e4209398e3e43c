"""Safety interlocks: each trips in a scenario built to trip it; warn counts, abort stops cleanly."""

import json
import subprocess
import sys

import pytest

from conftest import REPO



def run(tmp_path, interlocks, *sets, stop_time=8.0):
    scenario = tmp_path / "s.yaml"
    data = {"benchmark": {"excitation": "elcentro", "structure": "damaged_with_damper", "controller": "adaptive_smc"},
            "stop_time": stop_time}
    if interlocks:  # otherwise the benchmark's default stays: count force clips
        data["interlocks"] = interlocks
    scenario.write_text(json.dumps(data))
    sets = [a for s in sets for a in ("--set", s)]
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out", str(tmp_path / "run"),
                          "--no-plots", "--quiet", *sets], capture_output=True, text=True, cwd=REPO)
    return out, json.loads((tmp_path / "run" / "run.json").read_text())


@pytest.mark.parametrize("interlock, shown", [
    ({"signal": "plant.f_a", "limit": 2000.0}, "|plant.f_a|"),                                   # actuator force
    ({"signal": "plant.x", "limit": 1e-3}, "|plant.x|"),                                       # stroke
    ({"signal": "controller.y_gc", "limit": 1e-3}, "|controller.y_gc|"),                         # command
    ({"signal": "plant.x_m", "minus": "numerical_substructure.x_d", "limit": 4e-5},
     "|plant.x_m - numerical_substructure.x_d|"),                                                # tracking error
])
def test_an_abort_interlock_stops_the_run_cleanly(tmp_path, interlock, shown):
    out, record = run(tmp_path, [dict(interlock, action="abort")])
    assert out.returncode == 1 and "Traceback" not in out.stderr
    line = [x for x in out.stderr.splitlines() if "interlock tripped" in x]
    assert len(line) == 1 and shown in line[0] and f"limit {interlock['limit']:g}" in line[0]
    assert "t = " in line[0] and "step " in line[0]
    assert record["status"] == "incomplete" and 0 < record["completed_points"] < record["points"]
    assert record["stopped_by"] == "interlock"
    import pandas as pd
    saved = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    assert len(saved) == record["completed_points"]  # the results up to that step are kept
    watched = record["interlocks"][-1]
    assert watched["count"] == 1 and abs(watched["first_value"]) >= interlock["limit"]


def test_a_warn_interlock_counts_and_the_run_goes_on(tmp_path):
    out, record = run(tmp_path, [{"signal": "plant.f_a", "limit": 2000.0, "action": "warn"}])
    assert out.returncode == 0 and record["status"] == "complete"
    warned = record["interlocks"][-1]
    assert warned["count"] > 10 and warned["first_time"] > 5.0  # the record is quiet for its first 5 s
    assert "interlock plant.f_a reached 2000" in out.stderr


def test_the_benchmark_default_counts_force_clips_without_stopping(tmp_path):
    """The sample controller drives the damaged specimen into the +-8900 N clip: counted, reported, run on,
    and the run judged invalid (it diverges: clipped at a quarter of the points, x_m metres off x_d)."""
    out, record = run(tmp_path, [], "benchmark.controller=pi_p", stop_time=20.0)
    assert out.returncode == 1 and record["status"] == "complete" and not record["validity"]["valid"]
    assert "the run is not valid: saturation plant.f_a" in out.stderr
    clip = next(i for i in record["interlocks"] if i["signal"] == "plant.f_a")
    assert clip["action"] == "warn" and clip["limit"] == 8900 and clip["count"] > 0 and clip["first_time"] > 14.0
    assert "Interlocks" in (tmp_path / "run" / "report.md").read_text()


def test_bad_interlocks_are_refused(tmp_path):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(json.dumps({"benchmark": {"excitation": "elcentro"}, "interlocks": [
        {"signal": "plant.f_a", "limit": -1}, {"signal": "plnt.x", "limit": 1}, {"signal": "plant.x", "limit": 1,
                                                                                  "action": "stop", "lmit": 2}]}))
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario)], capture_output=True,
                         text=True, cwd=REPO)
    assert out.returncode == 2
    text = out.stderr
    assert "interlocks[0].limit" in text and "interlocks[1].signal" in text and "interlocks[2].action" in text
    assert "did you mean 'limit'" in text


def test_a_windowed_interlock_trips_once_the_condition_has_held_that_long(tmp_path):
    """``for: W``: the tracking error counts only where it has stayed at or above the limit for W seconds
    (round(W / tau) + 1 points in a row); oracle: the same streaks computed with numpy from the logged x_m, x[1]."""
    import numpy as np
    import pandas as pd
    tracking = {"signal": "plant.x_m", "minus": "numerical_substructure.x[1]", "limit": 4e-5, "action": "warn"}
    out, record = run(tmp_path, [tracking, dict(tracking, **{"for": 0.005})])
    assert out.returncode == 0, out.stderr
    log = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    above = np.abs(log["plant.x_m"].to_numpy() - log["numerical_substructure.x[1]"].to_numpy()) >= 4e-5
    streak = np.zeros(len(above), dtype=int)  # points in a row at or above the limit, ending at each point
    for k in np.flatnonzero(above):
        streak[k] = streak[k - 1] + 1 if k > 0 else 1
    needed = round(0.005 / record["tau"]) + 1
    instant, held = record["interlocks"][-2:]
    assert instant["count"] == int(above.sum()) and held["count"] == int((streak >= needed).sum())
    assert 0 < held["count"] < instant["count"] and held["for"] == 0.005
    assert held["first_time"] == pytest.approx(np.flatnonzero(streak >= needed)[0] * record["tau"], abs=1e-12)
