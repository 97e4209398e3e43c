"""The validity verdict: every run says whether its numbers are a result, and which rule decided."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO, TAU
from orchestrator.compare import compare, invalid_runs
from orchestrator.benchmark import validity as benchmark_validity
from orchestrator.master import RunResult
from orchestrator.validity import verdict

BENCHMARK = {"criteria": True, "designated": ["ns.x[1]", "ns.x[2]", "ns.x[3]"],
             "reference": ["ref.x[1]", "ref.x[2]", "ref.x[3]"],
             "experimental": {"estimated": "c.x_hat", "measured": "plant.x_m", "true": "plant.x"},
             "validity": benchmark_validity.section("plant.x_m", "ns.x[1]")}


def result(signals, interlocks=(), status="complete", points=1000):
    return RunResult(time=np.arange(points) * TAU, signals=signals, completed_points=points, status=status,
                     reason="" if status == "complete" else "interrupted", interlocks=list(interlocks))


def tracking_run(error_scale):
    t = np.arange(1000) * TAU
    desired = 0.01 * np.sin(2 * np.pi * 3 * t)
    return {"yd": desired, "y": desired + error_scale * 0.01 * np.cos(2 * np.pi * 7 * t)}


@pytest.mark.parametrize("error_scale, valid", [(0.05, True), (0.9, True), (1.5, False)])
def test_tracking_is_judged_by_peak_error_against_peak_desired(error_scale, valid):
    s = tracking_run(error_scale)
    v = verdict(result(s), {"tracking": {"displacement": ["y", "yd"]}})
    oracle = np.max(np.abs(s["y"] - s["yd"])) < np.max(np.abs(s["yd"]))
    assert v["valid"] is valid is bool(oracle)
    assert v["rule"] and [c["check"] for c in v["checks"]][-1] == "tracking displacement"
    assert (v["failed"] == []) is valid


def test_an_incomplete_run_an_abort_trip_and_a_nan_are_each_invalid():
    trip = {"signal": "plant.x", "limit": 0.01, "action": "abort", "count": 1, "first_time": 0.1, "first_value": 0.02}
    cases = [(result(tracking_run(0.1), status="incomplete"), "completed"),
             (result(tracking_run(0.1), [trip]), "abort interlock plant.x"),
             (result(dict(tracking_run(0.1), y=np.full(1000, np.nan))), "finite signals")]
    for run, check in cases:
        v = verdict(run, {})
        assert not v["valid"] and [f.split(":")[0] for f in v["failed"]] == [check]


def benchmark_signals(track=0.02):
    t = np.arange(1000) * TAU
    x = {f"{side}.x[{k}]": 0.001 * k * np.sin(2 * np.pi * t) for side in ("ns", "ref") for k in (1, 2, 3)}
    return {**x, "plant.x_m": x["ns.x[1]"] * (1 + track)}


@pytest.mark.parametrize("count, limit, valid", [(9, 8900.0, True), (10, 8900.0, False), (500, 2000.0, True)])
def test_the_benchmark_force_clip_may_cover_under_one_percent_of_the_points(count, limit, valid):
    """The warn interlock at the clip counts clipped points; one at a lower limit is the user's alarm."""
    clip = {"signal": "plant.f_a", "limit": limit, "action": "warn", "count": count, "first_time": 0.1,
            "first_value": limit}
    v = verdict(result(benchmark_signals(), [clip]), BENCHMARK)
    assert v["valid"] is valid
    assert any(c["check"] == "tracking x_m - x_d" for c in v["checks"])  # the benchmark's tracking pair


def test_the_benchmark_tracking_pair_is_x_m_against_x_d():
    v = verdict(result(benchmark_signals(track=1.2)), BENCHMARK)
    assert not v["valid"] and v["failed"][0].startswith("tracking x_m - x_d: peak |plant.x_m - ns.x[1]|")


def rths(*args, **kw):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", *args], capture_output=True, text=True, cwd=REPO,
                          **kw)


def test_a_diverging_run_with_a_1000_times_servo_valve_gain_is_invalid(tmp_path):
    gain = 2.1283e13  # the plant's a1b0 (servo-valve gain a1 * beta0)
    runs = {}
    for name, scale in (("nominal", 1), ("diverging", 1000)):
        out = rths("run", str(REPO / "scenarios" / "default.yaml"), "--set", "stop_time=2", "--set",
                   f"fmus.plant.parameters.a1b0={gain * scale}", "--out", str(tmp_path / name), "--no-plots", "--quiet")
        runs[name] = (out, json.loads((tmp_path / name / "run.json").read_text()))
    out, record = runs["nominal"]
    assert out.returncode == 0 and record["validity"]["valid"] and "valid: yes" in out.stdout
    out, record = runs["diverging"]
    assert record["status"] == "complete" and not record["validity"]["valid"]  # the clip keeps it bounded
    assert out.returncode == 1 and "Traceback" not in out.stderr
    failed = [line.split(":")[0] for line in record["validity"]["failed"]]
    assert failed == ["saturation plant.f_a", "tracking x_m - x_d"]
    assert "the run is not valid: saturation plant.f_a" in out.stderr
    assert "Valid: NO" in (tmp_path / "diverging" / "report.md").read_text()


def test_sweep_and_compare_list_invalid_runs_apart(tmp_path):
    """The sample controller diverges on the damaged structure under El Centro after 14 s; adaptive SMC does not."""
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(json.dumps({"benchmark": {"structure": "damaged_with_damper", "case": 4, "excitation": "elcentro"},
                                 "scenario": {"stop_time": 20.0}, "matrix": {"controller": ["adaptive_smc", "pi_p"]}}))
    out = rths("sweep", str(sweep), "--out", str(tmp_path / "runs"), "--jobs", "2", "--quiet")
    assert out.returncode == 0, out.stderr
    assert "2 of 2 runs complete, 1 of them invalid" in out.stdout
    with open(tmp_path / "runs" / "criteria.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["controller"], r["status"], r["valid"]) for r in rows] == [("adaptive_smc", "complete", "yes"),
                                                                        ("pi_p", "complete", "no")]
    assert "saturation plant.f_a" in rows[1]["reason"]
    table = (tmp_path / "runs" / "criteria.md").read_text()
    tables, _, apart = table.partition("## Invalid runs (1): not results")
    assert "controller=pi_p" in apart and "pi_p" not in tables
    # compare: the invalid run is not a result; a baseline row that only it could match has no result
    baseline = [{k: v for k, v in r.items() if k in ("controller", "J1", "J2", "J3", "J4", "J5", "J6", "J7", "J8", "J9")}
                for r in rows]
    baseline[1].update({f"J{i}": "1" for i in range(1, 10)})
    checks, problems = compare(rows, baseline, {"all": 1e9}, "measured")
    assert {c.coords["controller"] for c in checks} == {"adaptive_smc"}
    assert problems == ["no result for baseline row controller=pi_p"]
    assert [r["controller"] for r in invalid_runs(rows)] == ["pi_p"]
