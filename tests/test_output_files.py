"""What a run and a sweep write: Parquet (zstd, float64 or float32), CSV, a MATLAB .mat file read back with
scipy.io.loadmat, short sweep folder names with their runs.csv index, and the progress lines of a log."""

import csv
import io
import json
import re

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.io import loadmat

from conftest import REPO
from orchestrator.results import matlab_names, write_timeseries
from orchestrator.runner import load_scenario, run_scenario

SHORT = ["stop_time=0.0625"]


def run(tmp_path, name, *sets, scenario="van_der_pol"):
    loaded = load_scenario(REPO / "scenarios" / f"{scenario}.yaml", SHORT + list(sets))
    loaded.output["plots"] = False
    record, _ = run_scenario(loaded, tmp_path / name)
    return tmp_path / name / record["timeseries"]


@pytest.fixture(scope="module")
def parquet64(tmp_path_factory):
    """The reference: the same run in the default format, read with pyarrow."""
    return pq.read_table(run(tmp_path_factory.mktemp("p64"), "run")).to_pydict()


def test_parquet_is_zstd_compressed_and_float32_is_the_float64_run_rounded(tmp_path, parquet64):
    path = run(tmp_path, "f32", "output.precision=float32")
    meta = pq.ParquetFile(path).metadata
    assert {meta.row_group(0).column(i).compression for i in range(meta.num_columns)} == {"ZSTD"}
    table = pq.read_table(path)
    assert str(table.schema.field("time").type) == "double"  # time keeps every digit
    for name, values in table.to_pydict().items():
        expected = parquet64[name] if name == "time" else np.float32(parquet64[name])
        assert np.array_equal(np.asarray(values), expected), name
    assert str(table.schema.field("plant.x").type) == "float"


def test_csv_keeps_every_digit_of_the_precision_it_stores(tmp_path, parquet64):
    for precision, dtype in (("float64", np.float64), ("float32", np.float32)):
        path = run(tmp_path, precision, "output.format=csv", f"output.precision={precision}")
        with open(path) as f:
            header = f.readline().strip().split(",")
        data = np.loadtxt(path, delimiter=",", skiprows=1)
        for k, name in enumerate(header):
            expected = np.asarray(parquet64[name], dtype=np.float64 if name == "time" else dtype)
            assert np.array_equal(data[:, k].astype(expected.dtype), expected), (precision, name)


def test_a_mat_file_holds_one_vector_per_signal_the_time_and_the_name_map(tmp_path, parquet64):
    path = run(tmp_path, "mat", "output.format=mat")
    assert path.name == "timeseries.mat"
    mat = loadmat(path)
    names = {str(row[1][0]): str(row[0][0]) for row in mat["signal_names"]}  # signal -> MATLAB name
    assert set(names) == set(parquet64) and names["time"] == "time" and names["plant.x"] == "plant_x"
    for signal, matlab in names.items():
        assert mat[matlab].shape == (len(parquet64["time"]), 1)
        assert np.array_equal(mat[matlab][:, 0], parquet64[signal]), signal


@pytest.mark.parametrize("fmt", ["parquet", "csv", "mat"])
def test_integer_and_boolean_signals_keep_their_values_and_type(tmp_path, fmt):
    """Logged FMI Integer (int32) and Boolean signals are stored as such, whatever the float precision."""
    columns = {"time": np.arange(5) * 0.25, "x": np.linspace(0, 1, 5), "count": np.array([0, -1, 7, 2**31 - 1, -2**31],
               dtype=np.int32), "ready": np.array([True, False, False, True, True])}
    name = write_timeseries(tmp_path, columns, fmt, "float32")
    if fmt == "parquet":
        table = pq.read_table(tmp_path / name)
        assert [str(t) for t in table.schema.types] == ["double", "float", "int32", "bool"]
        stored = {k: table[k].to_numpy() for k in columns}
    elif fmt == "csv":
        rows = list(csv.DictReader(open(tmp_path / name)))
        stored = {k: np.array([float(r[k]) for r in rows]) for k in columns}
        assert [r["ready"] for r in rows] == ["1", "0", "0", "1", "1"]
    else:
        mat = loadmat(tmp_path / name)
        stored = {k: mat[k].ravel() for k in columns}
        assert mat["count"].dtype == np.int32
    np.testing.assert_array_equal(stored["count"], columns["count"])
    np.testing.assert_array_equal(stored["ready"].astype(bool), columns["ready"])


def test_matlab_names_are_valid_unique_and_at_most_63_characters():
    signals = ["numerical_substructure.x[1]", "numerical_substructure.x_1", "1st.signal", "a" * 80 + ".b",
               "a" * 80 + ".c", "plant.F_m", "..."]
    names = matlab_names(signals)
    assert names["numerical_substructure.x[1]"] == "numerical_substructure_x_1"
    assert len(set(names.values())) == len(signals)
    assert all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,62}", n) for n in names.values()), names


def test_an_unknown_format_or_precision_is_refused_naming_the_key(tmp_path):
    from orchestrator.scenario import ScenarioError
    with pytest.raises(ScenarioError, match=r"output\.format: expected parquet or csv or mat, got 'hdf5'"):
        load_scenario(REPO / "scenarios" / "van_der_pol.yaml", SHORT + ["output.format=hdf5"])
    with pytest.raises(ScenarioError, match=r"output\.precision: expected float64 or float32, got 'half'"):
        load_scenario(REPO / "scenarios" / "van_der_pol.yaml", SHORT + ["output.precision=half"])


def test_sweep_folders_are_short_and_runs_csv_maps_them_to_their_coordinates(tmp_path):
    from orchestrator.sweep import load_sweep, run_id, run_sweep
    sweep = tmp_path / "tiny.yaml"
    sweep.write_text("benchmark: {excitation: chirp_0.1_40}\nscenario: {stop_time: 0.0625}\n"
                     "matrix: {structure: [intact_without_damper, damaged_with_damper], case: [4]}\n")
    _, runs = load_sweep(sweep)
    assert run_id({"case": 4, "structure": "x"}) == run_id({"structure": "x", "case": 4})
    rows, failed = run_sweep(sweep, tmp_path / "out", jobs=1)
    assert failed == 0
    with open(tmp_path / "out" / "runs.csv") as f:
        index = list(csv.DictReader(f))
    assert [r["folder"] for r in index] == [run_id(r["coords"]) for r in runs]
    for row in index:
        assert re.fullmatch(r"run-[0-9a-f]{8}", row["folder"])
        provenance = json.loads((tmp_path / "out" / row["folder"] / "run.json").read_text())["scenario"]["provenance"]
        assert provenance["benchmark"]["structure"] == row["structure"] and str(provenance["benchmark"]["case"]) == row["case"]


def test_off_a_terminal_progress_is_one_line_per_tenth():
    from orchestrator.progress import progress_display
    log = io.StringIO()
    update = progress_display("default", delay=0.0, stream=log)
    for done in range(0, 1001, 7):
        update(done, 1000)
    update(1000, 1000)
    lines = log.getvalue().splitlines()
    assert len(lines) == 10 and lines[-1] == "default: 100 % (1000 of 1000 steps)"
    assert [int(line.split(": ")[1].split(" %")[0]) // 10 for line in lines] == list(range(1, 11))


@pytest.mark.slow
def test_the_size_of_a_90_s_chirp_run_in_float64_and_float32(tmp_path):
    """docs/installation.md: the default 90 s run (368 641 points, 21 signals) stores 46.3 MB in float64 and
    20.7 MB in float32, where zstd alone (the previous settings) stored 55.3 MB."""
    paths = {p: run(tmp_path, p, "stop_time=90", f"output.precision={p}", scenario="default") for p in ("float64", "float32")}
    sizes = {p: path.stat().st_size / 1e6 for p, path in paths.items()}
    table = pq.read_table(paths["float64"])
    assert table.num_rows == 368641 and table.num_columns == 22
    pq.write_table(table, tmp_path / "previous.parquet", compression="zstd", use_dictionary=False)
    assert (tmp_path / "previous.parquet").stat().st_size / 1e6 == pytest.approx(55.3, rel=0.05)
    assert sizes["float64"] == pytest.approx(46.3, rel=0.05) and sizes["float32"] == pytest.approx(20.7, rel=0.05)


@pytest.mark.parametrize("fmt", ["parquet", "csv", "mat"])
def test_the_writers_in_chunks_store_every_nth_row_of_a_memory_mapped_log(tmp_path, fmt, monkeypatch):
    """Chunks of 7 rows (an odd size, and a last chunk cut short) over strided views of a log file: what is
    read back is numpy's slice [::every] of each column, in its stored type."""
    from orchestrator import results
    monkeypatch.setattr(results, "CHUNK_BYTES", 1)
    monkeypatch.setattr(results, "CHUNK_MIN_ROWS", 7)
    n, every = 1003, 3
    rng = np.random.default_rng(2)
    np.column_stack([rng.standard_normal(n), rng.integers(-5, 5, n)]).tofile(tmp_path / "log.f64")
    log = np.memmap(tmp_path / "log.f64", dtype=np.float64, mode="r", shape=(n, 2))
    columns = {"time": np.arange(n) * 0.25, "x": log[:, 0], "count": log[:, 1].astype(np.int32)}
    name = write_timeseries(tmp_path, columns, fmt, "float32", every)
    expected = {"time": columns["time"][::every], "x": np.float32(log[::every, 0]), "count": columns["count"][::every]}
    if fmt == "parquet":
        assert pq.ParquetFile(tmp_path / name).metadata.num_row_groups == -(-len(expected["x"]) // 7)
        table = pq.read_table(tmp_path / name)
        stored = {k: table[k].to_numpy() for k in table.column_names}
    elif fmt == "csv":
        data = np.loadtxt(tmp_path / name, delimiter=",", skiprows=1)
        stored = {"time": data[:, 0], "x": np.float32(data[:, 1]), "count": data[:, 2]}
    else:
        mat = loadmat(tmp_path / name)
        stored = {k: mat[k].ravel() for k in columns}
    for k, values in expected.items():
        np.testing.assert_array_equal(stored[k], values, err_msg=k)
    assert {k: v.dtype for k, v in stored.items()} == {k: v.dtype for k, v in expected.items()} or fmt == "csv"


def test_a_mat_file_is_written_one_signal_at_a_time(tmp_path):
    """tracemalloc: writing 8 signals of a memory-mapped log to a .mat file holds under 6 times one signal's
    stored history (the signal, scipy's uncompressed copy of it and the compressed block), not all 8."""
    import tracemalloc
    n, k = 1 << 18, 8
    np.random.default_rng(3).standard_normal((n, k)).tofile(tmp_path / "log.f64")
    log = np.memmap(tmp_path / "log.f64", dtype=np.float64, mode="r", shape=(n, k))
    columns = {f"s{j}": log[:, j] for j in range(k)}
    tracemalloc.start()
    try:
        write_timeseries(tmp_path, columns, "mat")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 6 * 8 * n
    assert np.array_equal(loadmat(tmp_path / "timeseries.mat")["s7"][:, 0], log[:, 7])
