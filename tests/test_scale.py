"""Scale-out: Monte Carlo of perturbed plants, sweeps on Dask (bit-identical to the local pool), and a worker
that dies mid-run."""

import csv
import os
import threading

import numpy as np
import pandas as pd
import pytest


SWEEP = """benchmark: {controller: adaptive_smc, excitation: elcentro, structure: damaged_with_damper, case: 4}
scenario: {stop_time: 8.0}
"""


def sweep_file(tmp_path, text):
    path = tmp_path / "sweep.yaml"
    path.write_text(SWEEP + text)
    return path


def rows(folder):
    with open(folder / "criteria.csv") as f:
        return list(csv.DictReader(f))


def test_monte_carlo_draws_the_plants_and_summarises_them(tmp_path):
    from orchestrator.sweep import run_sweep
    path = sweep_file(tmp_path, "perturbations: {count: 4, seed: 3}\nmatrix: {configuration: [paper_calibrated]}\n")
    out = tmp_path / "mc"
    done, failed = run_sweep(path, out, jobs=2)
    assert failed == 0
    seeds = [int(x) for x in np.random.SeedSequence(3).generate_state(4, dtype=np.uint32)]
    assert [int(r["plant"]) for r in rows(out)] == seeds
    stats = pd.read_csv(out / "statistics.csv")
    table = pd.read_csv(out / "criteria.csv")
    for n in ("J2", "J4", "J9"):  # against numpy on the table itself
        row = stats[stats.criterion == n].iloc[0]
        assert row["plants"] == 4 and row["mean"] == pytest.approx(table[n].mean())
        assert row["std"] == pytest.approx(table[n].std(ddof=1)) and row["max"] == table[n].max()
    assert (out / "histograms_1.png").stat().st_size > 10_000 and "J9" in (out / "statistics.md").read_text()


def test_dask_sweep_is_bit_identical_to_the_local_pool(tmp_path):
    from orchestrator.sweep import run_sweep
    path = sweep_file(tmp_path, "matrix: {plant: [nominal, 2], configuration: [paper, paper_calibrated]}\n")
    run_sweep(path, tmp_path / "local", jobs=2)
    run_sweep(path, tmp_path / "dask", jobs=2, executor="dask")
    assert (tmp_path / "local" / "criteria.csv").read_text() == (tmp_path / "dask" / "criteria.csv").read_text()
    for run in (tmp_path / "local").glob("run-*"):
        assert pd.read_parquet(run / "timeseries.parquet").equals(
            pd.read_parquet(tmp_path / "dask" / run.name / "timeseries.parquet"))


def test_a_worker_that_dies_mid_sweep_loses_nothing(tmp_path):
    from distributed import Client, LocalCluster

    from orchestrator.sweep import run_sweep
    path = sweep_file(tmp_path, "matrix: {plant: [nominal, 1, 2, 3, 4, 5]}\n")
    out = tmp_path / "dask"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        killed = threading.Event()

        def progress(done, total):
            if 0 < done < total and not killed.is_set():
                killed.set()
                os.kill(pids[0], 9)  # a worker dies while the others run
        done, failed = run_sweep(path, out, progress=progress, executor="dask", address=cluster.scheduler_address)
    assert killed.is_set() and failed == 0 and len(done) == 6
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == sorted(r for r in os.listdir(out) if r.startswith("run-"))
    assert not list(out.glob("*.part"))  # the sweep folder is consistent: no half-written run
    assert len({r["plant"] for r in rows(out)}) == 6 and all(r["status"] == "complete" for r in rows(out))
