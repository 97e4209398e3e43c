"""Excitation sources: record readers and their checks, the chirp, white noise, Kanai-Tajimi, the trajectory."""

import numpy as np
import pytest
import scipy.signal as sig

from conftest import DATA, TAU
from orchestrator import excitation as exc
from orchestrator.excitation import ExcitationError

GRID = np.arange(4096 * 10) * TAU


def write_at2(path, values, dt=0.005, npts=None):
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD", "TEST 1999, STATION, 0", "ACCELERATION TIME SERIES IN UNITS OF G",
             f"NPTS=  {npts or len(values)}, DT=   {dt:.4f} SEC"]
    lines += ["  ".join(f"{v: .7E}" for v in values[k:k + 5]) for k in range(0, len(values), 5)]
    path.write_text("\n".join(lines) + "\n")


def test_csv_record_is_played_piecewise_linearly_with_exact_slopes(tmp_path):
    f = tmp_path / "r.csv"
    f.write_text("time_s,accel_m_s2\n0,0\n0.02,1\n0.04,-1\n0.06,0\n")
    s = exc.record(GRID[:300], f, scale=0.4)
    t = GRID[:300]
    np.testing.assert_allclose(s.values, 0.4 * np.interp(t, [0, 0.02, 0.04, 0.06], [0, 1, -1, 0]), atol=1e-15)
    assert s.slopes[10] == pytest.approx(0.4 * 50) and s.slopes[100] == pytest.approx(-0.4 * 100)
    assert s.slopes[-1] == 0.0 and s.duration == 0.06  # after the end: held at the last value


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
    s = exc.chirp(GRID, 0.1, 40.0, 90.0, scale=0.4)
    np.testing.assert_allclose(np.gradient(s.values, TAU)[1:-1], s.slopes[1:-1], atol=2e-3 * np.max(np.abs(s.slopes)))
    assert s.values[0] == 0.0 and np.max(np.abs(s.values)) == pytest.approx(0.4, abs=1e-6)


def test_white_noise_level_seed_and_band_limit():
    held = exc.white_noise(GRID, power=2.0 * TAU, seed=3)
    assert np.var(held.values) == pytest.approx(2.0, rel=0.03)  # variance power / Ts
    assert np.all(held.slopes == 0)
    assert np.array_equal(held.values, exc.white_noise(GRID, power=2.0 * TAU, seed=3).values)
    assert not np.array_equal(held.values, exc.white_noise(GRID, power=2.0 * TAU, seed=4).values)
    slow = exc.white_noise(GRID, power=1e-3, seed=3, sample_time=0.01)
    assert np.all(slow.values[:40] == slow.values[0]) and slow.values[41] != slow.values[0]  # held for 0.01 s
    smooth = exc.white_noise(GRID, power=2.0 * TAU, seed=3, cutoff=20.0)
    f, p = sig.welch(smooth.values, fs=1 / TAU, nperseg=8192)
    assert np.mean(p[(f > 100) & (f < 200)]) < 1e-6 * np.mean(p[f < 10])
    with pytest.raises(ExcitationError, match="Nyquist"):
        exc.white_noise(GRID, power=1.0, seed=1, cutoff=5000.0)


def test_kanai_tajimi_peak_duration_and_dominant_frequency():
    omega_g = 2 * np.pi * 2.5
    grid = np.arange(4096 * 40) * TAU
    s = exc.kanai_tajimi(grid, omega_g=omega_g, zeta_g=0.3, peak=3.0, duration=40.0, seed=7)
    assert np.max(np.abs(s.values)) == pytest.approx(3.0)
    assert s.duration == 40.0
    strong = s.values[(grid > 4.0) & (grid < 20.0)]
    f, p = sig.welch(strong, fs=1 / TAU, nperseg=16384)
    # |H|^2 of Kanai-Tajimi, the oracle, peaks near omega_g for moderate damping
    w = 2 * np.pi * f
    h2 = (omega_g**4 + (2 * 0.3 * omega_g * w) ** 2) / ((omega_g**2 - w**2) ** 2 + (2 * 0.3 * omega_g * w) ** 2)
    band = (f > 0.5) & (f < 10)
    assert abs(f[band][np.argmax(p[band])] - f[band][np.argmax(h2[band])]) < 1.0
    ratio = p[band] / h2[band]  # flat: the shape of the spectrum is the filter's
    assert np.std(np.log(ratio)) < 1.0
    np.testing.assert_array_equal(s.values, exc.kanai_tajimi(grid, omega_g, 0.3, 3.0, 40.0, 7).values)


def test_tracking_trajectory_follows_the_seed_method_recipe():
    """The seed paper's Van der Pol trajectory: noise sqrt(P/Ts) N(0,1) at 1024 Hz, causal elliptic 3/6 Hz, cubic spline."""
    traj = exc.tracking_trajectory(GRID[:8 * 4096 + 1], power=4e-4, seed=1, duration=8.0).channels
    x, v, a = traj["x_d"], traj["v_d"], traj["a_d"]
    np.testing.assert_array_equal(x.slopes, v.values)  # consistent: x' = v, v' = a
    np.testing.assert_array_equal(v.slopes, a.values)
    # central differences carry tau^2/6 times the spline's piecewise-constant third derivative
    np.testing.assert_allclose(np.gradient(x.values, TAU)[1:-1], v.values[1:-1], atol=2e-3 * np.max(np.abs(v.values)))
    # through the filtered samples (every 4th grid point is a 1024 Hz sample)
    noise = np.sqrt(4e-4 * 1024) * np.random.default_rng(1).standard_normal(8 * 1024 + 1)
    order, wn = sig.ellipord(3.0, 6.0, 0.1, 80.0, fs=1024)
    filtered = sig.sosfilt(sig.ellip(order, 0.1, 80.0, wn, fs=1024, output="sos"), noise)
    np.testing.assert_allclose(x.values[::4], filtered, rtol=0, atol=1e-12)
    f, p = sig.welch(x.values, fs=1 / TAU, nperseg=8192)
    assert np.max(p[f > 8]) < 1e-6 * np.max(p)
