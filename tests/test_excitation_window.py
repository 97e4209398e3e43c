"""The excitations' window (orchestrator/excitation_window.py): the loop reads a bounded window that a feeder
fills ahead. A window of 64 points (the loop waits for the feeder 32 times a second) changes no bit of a run;
a paced run is fed by a thread; a paced loop whose feeder stalls, and a source that fails mid-run, stop with
the reason; the excitations' memory does not grow with the run."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import REPO
from orchestrator import excitation, excitation_window, realtime
from orchestrator.runner import load_scenario, run_scenario

QUAKE = {"type": "kanai_tajimi", "omega_g": 15.6, "zeta_g": 0.6, "peak": 3.0, "duration": 0.5, "seed": 3}
SCENARIO = {"benchmark": {"structure": "damaged_with_damper", "case": 4, "controller": "adaptive_smc",
                          "excitation": QUAKE}, "stop_time": 0.5, "log": {"signals": ["ground"]}}
PACED = dict(realtime.DEFAULTS, max_misses=10**9, max_lateness=1e3)  # a loaded machine's stall stops nothing
FLAT_MIB = 4  # the bound on the growth of the FMUs' process's peak memory from a 20 s to a 160 s run
WHOLE_RUN_MIB = 6 * (160 * 4096 + 1) * 8 / 2**20  # values, slopes and the generation's four arrays, computed whole
MODES = pytest.mark.parametrize("isolate", [False, True], ids=["in process", "child"])


def small_window(monkeypatch, points: int) -> None:
    monkeypatch.setattr(excitation_window, "MIN_POINTS", points)
    monkeypatch.setattr(excitation_window, "WINDOW_SECONDS", 0.0)


def timeseries(folder) -> pd.DataFrame:
    return pd.read_parquet(folder / "timeseries.parquet")


@MODES
def test_a_small_window_changes_nothing(tmp_path, monkeypatch, isolate):
    """A Kanai-Tajimi ground motion through the benchmark loop with a 64-point window, both drivers: the time
    history (the logged excitation included) is bit-identical to the default window's, and the logged
    excitation is the source's whole run."""
    scenario = load_scenario(SCENARIO)
    assert "ground" in scenario.system.log
    run_scenario(scenario, tmp_path / "default", isolate=isolate)
    reference = timeseries(tmp_path / "default")
    np.testing.assert_array_equal(reference["ground"].to_numpy(),
                                  scenario.system.excitations["ground"].source.whole()[""][0])
    small_window(monkeypatch, 64)
    for driver in ("numba", "python"):
        record, _ = run_scenario(load_scenario(SCENARIO), tmp_path / driver, driver=driver, isolate=isolate)
        assert record["status"] == "complete"
        assert timeseries(tmp_path / driver).equals(reference), driver


def test_a_paced_run_is_fed_by_a_thread(tmp_path, monkeypatch):
    """Paced, with a window of 4096 points (1 s) over 2.5 s: the feeder thread refills it as the loop goes,
    and the time history equals the unpaced run's."""
    data = dict(SCENARIO, stop_time=2.5)
    run_scenario(load_scenario(data), tmp_path / "unpaced")
    small_window(monkeypatch, 4096)
    fills = []
    fill = excitation_window.Window.fill

    def counted(self):
        fills.append(int(self.outcome[0]))
        fill(self)
    monkeypatch.setattr(excitation_window.Window, "fill", counted)
    record, _ = run_scenario(load_scenario(data), tmp_path / "paced", realtime=PACED)
    assert record["status"] == "complete", record["reason"]
    assert timeseries(tmp_path / "paced").equals(timeseries(tmp_path / "unpaced"))
    assert any(0 < done < 10241 for done in fills)  # filled while the loop ran


def test_a_paced_loop_whose_feeder_stalls_stops_with_the_reason(tmp_path, monkeypatch):
    """A feeder that never runs during the loop: the paced loop stops through the stop path at the first point
    the window does not hold."""
    import contextlib
    small_window(monkeypatch, 4096)
    monkeypatch.setattr(excitation_window.Window, "in_thread", lambda self: contextlib.nullcontext())
    record, _ = run_scenario(load_scenario(dict(SCENARIO, stop_time=2.5)), tmp_path / "run",
                             realtime=PACED)
    assert record["status"] == "incomplete" and record["stopped_by"] == "excitations behind"
    assert record["completed_points"] == 4096
    assert "the excitation feeder fell behind by the whole window at t = 1.000000 s (step 4096)" in record["reason"]


@MODES
def test_a_source_that_fails_mid_run_stops_it_with_its_message(tmp_path, monkeypatch, isolate):
    chunks = excitation.KanaiTajimi.chunks

    def failing(self, size):
        for n, chunk in enumerate(chunks(self, size)):
            if n == 6:  # the window (four blocks of 1024 points) is filled before the run: this is mid-run
                raise RuntimeError("the generator broke")
            yield chunk
    scenario = load_scenario(dict(SCENARIO, stop_time=2.5))  # built (its peak found) before the failure
    small_window(monkeypatch, 4096)
    monkeypatch.setattr(excitation.KanaiTajimi, "chunks", failing)
    record, _ = run_scenario(scenario, tmp_path / "run", isolate=isolate)
    assert record["status"] == "incomplete" and record["stopped_by"] == "excitations behind"
    # unpaced, the window is refilled after each call of the loop (4096 points): the stop lands at the next point
    assert record["completed_points"] == 4096
    assert record["reason"] == ("the excitations could not be computed (RuntimeError: the generator broke) "
                                "at t = 1.000000 s (step 4096)")
    assert len(timeseries(tmp_path / "run")) == 4096


def test_the_excitations_memory_stays_flat_in_the_run_length(tmp_path):
    """Peak resident memory of the FMUs' process (run.json timings.peak_rss_mib) for a 20 s and a 160 s
    Kanai-Tajimi ground motion through the benchmark loop (both longer than the loader's chunks of 2^16
    points): computed for the whole run up front, the 160 s excitation alone (values, slopes and the
    generation's four arrays) would take 30 MiB."""
    peaks = {}
    for seconds in (20, 160):
        scenario = tmp_path / f"run{seconds}.json"
        scenario.write_text(json.dumps({"benchmark": dict(SCENARIO["benchmark"], excitation=dict(QUAKE, duration=seconds)),
                                        "log": {"every": 64}}))
        out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", str(scenario), "--out",
                              str(tmp_path / str(seconds)), "--quiet", "--no-plots"], capture_output=True, text=True,
                             cwd=REPO)
        assert out.returncode == 0, out.stderr
        record = json.loads((tmp_path / str(seconds) / "run.json").read_text())
        assert record["status"] == "complete" and record["completed_points"] == seconds * 4096 + 1
        peaks[seconds] = record["timings"]["peak_rss_mib"]
    assert peaks[160] - peaks[20] < FLAT_MIB < WHOLE_RUN_MIB / 7, peaks


def test_the_documented_figures_are_the_code_s():
    doc = (REPO / "docs" / "reliability.md").read_text()
    assert (f"**{excitation_window.WINDOW_SECONDS:g} s** of the run and at least "
            f"**{excitation_window.MIN_POINTS:,} points**") in doc
    assert (f"peaks within **{FLAT_MIB} MiB** of each other, where the 160 s excitation computed\nup front was "
            f"{WHOLE_RUN_MIB:.0f} MiB of arrays") in doc
