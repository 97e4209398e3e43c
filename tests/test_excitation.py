"""Excitation sources: record readers and their checks, the chirp, white noise, Kanai-Tajimi, the trajectory;
each made chunk by chunk equals the whole run computed at once, bit for bit."""

import os

import numpy as np
import pytest
import scipy.signal as sig

import excitation_whole_run as whole_run
from conftest import DATA, TAU
from orchestrator import excitation as exc
from orchestrator.excitation import ExcitationError

GRID = np.arange(4096 * 10) * TAU


def signal(kind, n, channel="", tau=TAU, **params):
    """(values, slopes) of one channel of an excitation over n points."""
    return exc.build(kind, params, tau, n).whole()[channel]


def write_at2(path, values, dt=0.005, npts=None):
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD", "TEST 1999, STATION, 0", "ACCELERATION TIME SERIES IN UNITS OF G",
             f"NPTS=  {npts or len(values)}, DT=   {dt:.4f} SEC"]
    lines += ["  ".join(f"{v: .7E}" for v in values[k:k + 5]) for k in range(0, len(values), 5)]
    path.write_text("\n".join(lines) + "\n")


def test_csv_record_is_played_piecewise_linearly_with_exact_slopes(tmp_path):
    f = tmp_path / "r.csv"
    f.write_text("time_s,accel_m_s2\n0,0\n0.02,1\n0.04,-1\n0.06,0\n")
    values, slopes = signal("record", 300, file=f, scale=0.4)
    t = GRID[:300]
    np.testing.assert_allclose(values, 0.4 * np.interp(t, [0, 0.02, 0.04, 0.06], [0, 1, -1, 0]), atol=1e-15)
    assert slopes[10] == pytest.approx(0.4 * 50) and slopes[100] == pytest.approx(-0.4 * 100)
    assert exc.natural_duration("record", {"file": f}) == 0.06
    assert np.all(values[t > 0.06] == 0.0) and np.all(slopes[t > 0.06] == 0.0)  # after the end: at rest


@pytest.mark.parametrize("header, time_factor, accel_factor", [
    ("t,a", 1, 1), ("time_s,accel_m_s2", 1, 1), ("time_ms,acc", 1e-3, 1), ("Time (s),acc (g)", 1, 9.80665),
    ("time [ms],ground_acc_cm_s2", 1e-3, 0.01), ("time,a_gal", 1, 0.01), ("time_sec,a (mm/s^2)", 1, 1e-3)])
def test_csv_header_names_the_units(tmp_path, header, time_factor, accel_factor):
    """The header's units are applied (an oracle: the same rows converted by numpy); without a unit: s, m/s^2."""
    rows = np.column_stack([np.arange(5) * 20.0, [0.0, 1.5, -2.0, 0.25, 0.0]])
    f = tmp_path / "r.csv"
    f.write_text(header + "\n" + "".join(f"{a!r},{b!r}\n" for a, b in rows.tolist()))
    t, a = exc.read_record(f)
    np.testing.assert_allclose(t, rows[:, 0] * time_factor, rtol=1e-15)
    np.testing.assert_allclose(a, rows[:, 1] * accel_factor, rtol=1e-15)


@pytest.mark.parametrize("text, message", [
    ("0,0\n0.01,1\n", "line 1 is data"),
    ("time,a,b\n0,0,0\n0.01,1,1\n", "names 3 column"),
    ("a,time\n0,0\n0.01,1\n", "must be the time"),
    ("time (h),a\n0,0\n0.01,1\n", "unknown unit 'h'"),
    ("t,a\n0,0\n0.01\n", "line 3 holds 1 values"),
    ("t,a\n100,0\n100.01,1\n", r"starts at t = 100 s"),
    ("t,a\n-1,0\n-0.99,1\n", r"starts at t = -1 s"),
    ("t,a\n0,0\n0.01,1e308\n", r"1e\+308 m/s\^2 in row 3 is beyond"),
    ("t,a (mm/s^2)\n0,0\n0.01,1e7\n", r"10000 m/s\^2 in row 3 is beyond"),
])
def test_csv_records_that_cannot_be_read_unambiguously_are_refused(tmp_path, text, message):
    f = tmp_path / "r.csv"
    f.write_text(text)
    with pytest.raises(ExcitationError, match=message):
        exc.read_record(f)


@pytest.mark.parametrize("make, message", [
    (lambda p: p.mkdir(), "a folder, not a record file"),
    (lambda p: os.mkfifo(p), "not a regular file"),
])
def test_record_must_be_a_regular_file(tmp_path, make, message):
    f = tmp_path / "r.csv"
    make(f)
    with pytest.raises(ExcitationError, match=message):
        exc.read_record(f)


def test_peer_at2_record_in_g(tmp_path):
    f = tmp_path / "r.AT2"
    values = np.sin(np.arange(23) * 0.3)
    write_at2(f, values)
    t, a = exc.read_record(f)
    np.testing.assert_allclose(a, 9.80665 * values, rtol=1e-7)
    assert t[1] == pytest.approx(0.005) and len(t) == 23


@pytest.mark.parametrize("header, message", [("NPTS=  23, DT= SEC", "NPTS and DT"), ("nothing here", "NPTS and DT")])
def test_peer_at2_broken_header(tmp_path, header, message):
    f = tmp_path / "r.AT2"
    write_at2(f, np.zeros(23))
    lines = f.read_text().splitlines()
    lines[3] = header
    f.write_text("\n".join(lines))
    with pytest.raises(ExcitationError, match=message):
        exc.read_record(f)


def test_peer_at2_count_mismatch(tmp_path):
    f = tmp_path / "r.AT2"
    write_at2(f, np.zeros(23), npts=30)
    with pytest.raises(ExcitationError, match="NPTS=30"):
        exc.read_record(f)


def test_benchmark_mat_record(tmp_path):
    from scipy.io import savemat
    f = tmp_path / "r.mat"
    t = np.arange(100) * 0.01
    savemat(f, {"record": np.vstack([t, np.cos(t)])})
    tt, a = exc.read_record(f)
    np.testing.assert_array_equal(tt, t)
    np.testing.assert_array_equal(a, np.cos(t))


@pytest.mark.parametrize("rows, message", [
    ("0,0\n0.02,nan\n0.04,1\n", "non-finite value in row 3"),
    ("0,0\n0.02,1\n0.02,1\n", "does not increase"),
    ("0,0\n0.02,1\n0.05,1\n", "not uniform"),
    ("0,0\n", "at least two samples"),
])
def test_bad_records_are_refused_naming_the_file(tmp_path, rows, message):
    f = tmp_path / "bad record.csv"
    f.write_text("time_s,accel_m_s2\n" + rows)
    with pytest.raises(ExcitationError, match=message) as e:
        exc.read_record(f)
    assert str(f) in str(e.value)


def test_missing_record():
    with pytest.raises(ExcitationError, match="not found"):
        exc.read_record("/nonexistent/record.csv")


def test_benchmark_records_have_the_documented_peaks():
    """The benchmark's records: peak |a| unscaled and t_end of the three records."""
    for name, peak, t_end in (("elcentro", 3.1349, 41.18), ("kobe", 6.3298, 50.94), ("morgan", 2.3892, 39.97)):
        t, a = exc.read_record(DATA / "ground_motions" / f"{name}.csv")
        assert np.max(np.abs(a)) == pytest.approx(peak, abs=1e-4) and t[-1] == pytest.approx(t_end)


def test_chirp_slope_is_its_derivative():
    values, slopes = signal("chirp", len(GRID), f1=0.1, f2=40.0, T=90.0, scale=0.4)
    np.testing.assert_allclose(np.gradient(values, TAU)[1:-1], slopes[1:-1], atol=2e-3 * np.max(np.abs(slopes)))
    assert values[0] == 0.0 and np.max(np.abs(values)) == pytest.approx(0.4, abs=1e-6)


def test_white_noise_level_seed_and_band_limit():
    n = len(GRID)
    held, slopes = signal("white_noise", n, power=2.0 * TAU, seed=3)
    assert np.var(held) == pytest.approx(2.0, rel=0.03)  # variance power / Ts
    assert np.all(slopes == 0)
    assert np.array_equal(held, signal("white_noise", n, power=2.0 * TAU, seed=3)[0])
    assert not np.array_equal(held, signal("white_noise", n, power=2.0 * TAU, seed=4)[0])
    slow = signal("white_noise", n, power=1e-3, seed=3, sample_time=0.01)[0]
    assert np.all(slow[:40] == slow[0]) and slow[41] != slow[0]  # held for 0.01 s
    smooth = signal("white_noise", n, power=2.0 * TAU, seed=3, cutoff=20.0)[0]
    f, p = sig.welch(smooth, fs=1 / TAU, nperseg=8192)
    assert np.mean(p[(f > 100) & (f < 200)]) < 1e-6 * np.mean(p[f < 10])
    with pytest.raises(ExcitationError, match="Nyquist"):
        signal("white_noise", n, power=1.0, seed=1, cutoff=5000.0)


def test_kanai_tajimi_peak_duration_and_dominant_frequency():
    omega_g = 2 * np.pi * 2.5
    grid = np.arange(4096 * 40) * TAU
    values, _ = signal("kanai_tajimi", len(grid), omega_g=omega_g, zeta_g=0.3, peak=3.0, duration=40.0, seed=7)
    assert np.max(np.abs(values)) == pytest.approx(3.0)
    strong = values[(grid > 4.0) & (grid < 20.0)]
    f, p = sig.welch(strong, fs=1 / TAU, nperseg=16384)
    # |H|^2 of Kanai-Tajimi, the oracle, peaks near omega_g for moderate damping
    w = 2 * np.pi * f
    h2 = (omega_g**4 + (2 * 0.3 * omega_g * w) ** 2) / ((omega_g**2 - w**2) ** 2 + (2 * 0.3 * omega_g * w) ** 2)
    band = (f > 0.5) & (f < 10)
    assert abs(f[band][np.argmax(p[band])] - f[band][np.argmax(h2[band])]) < 1.0
    ratio = p[band] / h2[band]  # flat: the shape of the spectrum is the filter's
    assert np.std(np.log(ratio)) < 1.0
    np.testing.assert_array_equal(values, signal("kanai_tajimi", len(grid), omega_g=omega_g, zeta_g=0.3, peak=3.0,
                                                 duration=40.0, seed=7)[0])


def test_tracking_trajectory_follows_the_seed_method_recipe():
    """The seed paper's Van der Pol trajectory: noise sqrt(P/Ts) N(0,1) at 1024 Hz, causal elliptic 3/6 Hz, cubic spline."""
    traj = exc.build("trajectory", {"power": 4e-4, "seed": 1, "duration": 8.0}, TAU, 8 * 4096 + 1).whole()
    (x, x_slope), (v, v_slope), (a, _) = traj["x_d"], traj["v_d"], traj["a_d"]
    np.testing.assert_array_equal(x_slope, v)  # consistent: x' = v, v' = a
    np.testing.assert_array_equal(v_slope, a)
    # central differences carry tau^2/6 times the spline's piecewise-constant third derivative
    np.testing.assert_allclose(np.gradient(x, TAU)[1:-1], v[1:-1], atol=2e-3 * np.max(np.abs(v)))
    # through the filtered samples (every 4th grid point is a 1024 Hz sample)
    noise = np.sqrt(4e-4 * 1024) * np.random.default_rng(1).standard_normal(8 * 1024 + 1)
    order, wn = sig.ellipord(3.0, 6.0, 0.1, 80.0, fs=1024)
    filtered = sig.sosfilt(sig.ellip(order, 0.1, 80.0, wn, fs=1024, output="sos"), noise)
    np.testing.assert_allclose(x[::4], filtered, rtol=0, atol=1e-12)
    f, p = sig.welch(x, fs=1 / TAU, nperseg=8192)
    assert np.max(p[f > 8]) < 1e-6 * np.max(p)


# ---- chunk by chunk = the whole run at once, bit for bit ------------------------------------------------------

def record_file(tmp_path):
    f = tmp_path / "r.csv"
    t = np.arange(400) * 0.005  # ends before the run: held after its end
    f.write_text("t,a\n" + "".join(f"{a},{b}\n" for a, b in zip(t, np.sin(7 * t) * np.exp(-t))))
    return f


WHOLE_RUN = {  # kind, parameters, the oracle (the computation of the whole run that rths used before)
    "record": ({"scale": 0.4}, lambda t, p: {"": whole_run.record(t, **p)}),
    "chirp": ({"f1": 0.1, "f2": 40.0, "T": 3.0, "scale": 0.4}, lambda t, p: {"": whole_run.chirp(t, **p)}),
    "white_noise": ({"power": 0.1, "seed": 5}, lambda t, p: {"": whole_run.white_noise(t, **p)}),
    "white_noise_slow": ({"power": 0.1, "seed": 5, "sample_time": 0.0037},
                         lambda t, p: {"": whole_run.white_noise(t, **p)}),
    "white_noise_fast": ({"power": 0.1, "seed": 5, "sample_time": TAU / 3, "scale": -2.0},
                         lambda t, p: {"": whole_run.white_noise(t, **p)}),
    "white_noise_smooth": ({"power": 0.1, "seed": 5, "cutoff": 30.0, "sample_time": 0.001},
                           lambda t, p: {"": whole_run.white_noise(t, **p)}),
    "kanai_tajimi": ({"omega_g": 15.6, "zeta_g": 0.6, "peak": 3.0, "duration": 2.5, "seed": 7, "scale": 0.4},
                     lambda t, p: {"": whole_run.kanai_tajimi(t, **p)}),
    "trajectory": ({"power": 4e-4, "seed": 1, "duration": 2.0},
                   lambda t, p: whole_run.tracking_trajectory(t, **p).channels),
}


@pytest.mark.parametrize("case", WHOLE_RUN)
@pytest.mark.parametrize("size", [1, 7, 4095, 4096, 10007, 1 << 20])
def test_chunks_equal_the_whole_run_bit_for_bit(tmp_path, case, size):
    """3 s at tau (12,289 points, past a Kanai-Tajimi duration and a record's end): every chunk size gives the
    same bytes as the whole run computed at once (signed zeros included)."""
    params, oracle = WHOLE_RUN[case]
    kind = case if case in exc.KINDS else case.rsplit("_", 1)[0]
    if kind == "record":
        params = dict(params, file=record_file(tmp_path))
    n = 3 * 4096 + 1
    source = exc.build(kind, params, TAU, n)
    parts = list(source.chunks(size)) if size > 1 else list(source.chunks(1))[:3000] + list(source.chunks(4096))
    expected = oracle(np.arange(n) * TAU, params)
    for channel, want in expected.items():
        if size == 1:  # single points for the first 3000, then the whole run again
            got = [np.concatenate([p[channel][i] for p in parts[:3000]]) for i in range(2)]
            want_values, want_slopes = want.values[:3000], want.slopes[:3000]
        else:
            got = [np.concatenate([p[channel][i] for p in parts]) for i in range(2)]
            want_values, want_slopes = want.values, want.slopes
        assert got[0].tobytes() == want_values.tobytes(), f"{case}.{channel} values"
        assert got[1].tobytes() == want_slopes.tobytes(), f"{case}.{channel} slopes"


@pytest.mark.parametrize("kind, params", [
    ("chirp", {"f1": 0.1, "f2": 40.0, "T": 8.0, "scale": 1e308}),
    ("white_noise", {"power": 1e300, "seed": 1, "scale": 1e160}),
    ("white_noise", {"power": 1.0, "seed": 1, "scale": 1e306}),
    ("kanai_tajimi", {"omega_g": 15.0, "zeta_g": 0.3, "peak": 1e306, "duration": 1.0, "seed": 1}),
    ("chirp", {"f1": 0.1, "f2": 40.0, "T": 8.0, "scale": 1.0}),
    ("white_noise", {"power": 1.0, "seed": 1, "cutoff": 20.0}),
    ("kanai_tajimi", {"omega_g": 15.0, "zeta_g": 0.3, "peak": 3.0, "duration": 1.0, "seed": 1}),
])
def test_the_first_non_finite_point_is_found_and_a_finite_source_proven_so(kind, params):
    """first_non_finite against numpy over the whole run: the first point where a value or a slope is not
    finite, or None; a source whose bounds prove it finite needs no pass (surely_finite)."""
    n = 2 * 4096 + 1
    with np.errstate(all="ignore"):
        source = exc.build(kind, params, TAU, n)
        values, slopes = source.whole()[""]
        bad = np.flatnonzero(~(np.isfinite(values) & np.isfinite(slopes)))
        assert exc.first_non_finite(source) == (None if len(bad) == 0 else ("", int(bad[0])))
        if len(bad):
            assert not source.surely_finite()
        elif params.get("scale", 1.0) == 1.0 and params.get("peak", 1.0) < 10:
            assert source.surely_finite()


def test_a_window_fills_in_blocks_and_never_overwrites_what_the_loop_has_not_passed():
    """The window of a trajectory's three channels and a chirp, filled as a loop would consume it: every point
    read equals the whole run's, and the feeder never runs further ahead than the window."""
    from orchestrator import drivers
    from orchestrator.excitation_window import Window
    n = 70_001
    trajectory = exc.build("trajectory", {"power": 4e-4, "seed": 1, "duration": 20.0}, TAU, n)
    chirp = exc.build("chirp", {"f1": 0.1, "f2": 40.0, "T": 20.0}, TAU, n)
    signals = {f"t.{c}": exc.Signal(trajectory, c) for c in trajectory.channels} | {"c": exc.Signal(chirp)}
    want = np.array([trajectory.whole()[c][0] for c in trajectory.channels] + [chirp.whole()[""][0]])
    outcome = np.zeros(drivers.OUTCOME_SLOTS, dtype=np.int64)
    window = Window(signals, n, TAU, outcome, np.zeros(32, dtype=np.int64))
    width = window.values.shape[1]
    rng = np.random.default_rng(0)
    done = 0
    while done < n:
        window.fill()
        filled = int(outcome[drivers.FILLED])
        assert done < filled <= done + width
        step = int(rng.integers(1, filled - done + 1))
        k = np.arange(done, done + step)
        np.testing.assert_array_equal(window.values[:, k % width], want[:, k])
        done += step
        outcome[0] = done
