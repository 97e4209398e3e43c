"""The run's figures (labelled, with error panels, zooms and true values) and its self-contained report.html,
rendered in headless Chromium."""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
from html.parser import HTMLParser

import matplotlib
import numpy as np
import pytest

from conftest import REPO, TAU
from orchestrator.master import RunResult
from orchestrator.plots import figures_for
from orchestrator.runner import load_scenario, run_scenario

matplotlib.use("Agg")


def fake_run(names, seconds=4.0, status="complete"):
    """Distinct sines for every signal: what the figures draw can be checked against numpy."""
    t = np.arange(int(seconds / TAU)) * TAU
    signals = {name: (1e-3 * (k + 1)) * np.sin(2 * np.pi * (1 + 0.1 * k) * t) * (1 + t) for k, name in enumerate(names)}
    return RunResult(time=t, signals=signals, completed_points=len(t), status=status)


def axes_by_ylabel(fig):
    return {ax.get_ylabel(): ax for ax in fig.axes if ax.get_ylabel()}


def test_floor_figure_has_an_error_panel_in_mm_and_a_zoom_on_the_peak():
    scenario = load_scenario(REPO / "scenarios" / "default.yaml")
    ev = scenario.evaluation
    result = fake_run(ev["designated"] + ev["reference"])
    fig = figures_for(result, scenario)["floors.png"]
    labels = axes_by_ylabel(fig)
    assert {"x₁ (mm)", "x₂ (mm)", "x₃ (mm)"} <= set(labels)  # symbols and units, not variable names
    assert not any("numerical_substructure" in label for label in labels)
    s, t = result.signals, result.time
    d, r = s[ev["designated"][0]], s[ev["reference"][0]]
    # the error panel under floor 1 draws 1000 (RTHS - reference): the panel below x1's in the same column
    column = [ax for ax in fig.axes if abs(ax.get_position().x0 - labels["x₁ (mm)"].get_position().x0) < 1e-6]
    below = min((ax for ax in column if ax.get_position().y1 < labels["x₁ (mm)"].get_position().y0),
                key=lambda ax: labels["x₁ (mm)"].get_position().y0 - ax.get_position().y1)
    assert below.get_ylabel() == "RTHS − ref. (mm)"
    np.testing.assert_allclose(below.lines[0].get_ydata(), 1e3 * (d - r), rtol=1e-12)
    # the zoom beside it spans one second around the peak of the reference
    zoom = next(ax for ax in fig.axes if ax.get_title() == "zoom on the peak"
                and abs(ax.get_position().y0 - labels["x₁ (mm)"].get_position().y0) < 1e-6)
    x = zoom.lines[0].get_xdata()
    assert x[0] <= t[np.argmax(np.abs(r))] <= x[-1] and x[-1] - x[0] == pytest.approx(1.0, abs=2 * TAU)


def test_tracking_figure_draws_each_experimental_displacement_and_its_error():
    scenario = load_scenario(REPO / "scenarios" / "default.yaml")
    ev = scenario.evaluation
    names = [ev["designated"][0], "plant.x_m", "plant.x", "controller.x_hat"]
    result = fake_run(names)
    fig = figures_for(result, scenario)["tracking.png"]
    main = axes_by_ylabel(fig)["mm"]
    legend = [text.get_text() for text in main.get_legend().get_texts()]
    assert legend == ["x_d (designated)", "x_m (measured)", "x (true)", "x̂ (estimated)"]
    error = axes_by_ylabel(fig)["error (mm)"]
    s = result.signals
    expected = [1e3 * (s[y] - s[ev["designated"][0]]) for y in ("plant.x_m", "plant.x", "controller.x_hat")]
    for line, oracle in zip(error.lines, expected):
        np.testing.assert_allclose(line.get_ydata(), oracle, rtol=1e-12)


def test_adaptation_figure_has_units_and_the_true_values_of_the_van_der_pol_plant():
    scenario = load_scenario(REPO / "scenarios" / "van_der_pol_original.yaml")
    truth = ["plant.alpha_v1", "plant.alpha_v2", "plant.b_v"]
    result = fake_run(["trajectory.x_d", "plant.x", "controller.alpha_hat1", "controller.alpha_hat2",
                       "controller.b_hat", "controller.Phi", *truth])
    figures = figures_for(result, scenario)
    assert set(figures) == {"tracking.png", "adaptation.png"}  # the Van der Pol run has its tracking plot
    fig = figures["adaptation.png"]
    labels = axes_by_ylabel(fig)
    assert set(labels) == {"α̂₁", "α̂₂", "b̂", "Φ (m/s)"}
    for estimate, true in zip(("α̂₁", "α̂₂", "b̂"), truth):
        line = next(x for x in labels[estimate].lines if x.get_label().startswith("true"))
        np.testing.assert_array_equal(line.get_ydata(), result.signals[true])
    # reformed plants estimate other quantities: no true value is drawn beside them
    reformed = figures_for(result, load_scenario(REPO / "scenarios" / "van_der_pol.yaml"))["adaptation.png"]
    assert not any(x.get_label().startswith("true") for ax in reformed.axes for x in ax.lines)
    assert "designed on a reformed plant" in " ".join(text.get_text() for text in reformed.texts)


def test_adaptation_of_a_perturbed_benchmark_plant_shows_the_drawn_parameters():
    scenario = load_scenario(REPO / "scenarios" / "default.yaml", ["benchmark.plant={perturbation_seed: 7}"])
    fig = figures_for(fake_run(["controller.alpha_hat1", "controller.alpha_hat2", "controller.Phi"]), scenario)[
        "adaptation.png"]
    assert set(axes_by_ylabel(fig)) == {"α̂₁ (1/s²)", "α̂₂ (1/s)", "Φ (m/s)"}
    note = " ".join(text.get_text() for text in fig.texts)
    rng = np.random.default_rng(7)  # the benchmark's draw: normal, in the order k_e, beta1, beta2, a3
    k_e = 1.19e6 + 50e3 * rng.standard_normal()
    assert "seed 7" in note and f"k_e = {k_e:.4g} N/m" in note


class Resources(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links = [], []

    def handle_starttag(self, tag, attrs):
        for key, value in attrs:
            if key == "src" and tag == "img":
                self.images.append(value)
            elif key in ("src", "href", "data", "poster", "srcset"):
                self.links.append(value)


@pytest.fixture(scope="module")
def van_der_pol_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("vdp")
    scenario = load_scenario(REPO / "scenarios" / "van_der_pol_original.yaml", ["stop_time=2"])
    record, criteria = run_scenario(scenario, folder, isolate=False)
    return folder, record, criteria


def test_report_html_is_self_contained_with_the_figures_embedded(van_der_pol_run):
    folder, record, criteria = van_der_pol_run
    assert record["plots"] == ["tracking.png", "adaptation.png"]
    text = (folder / "report.html").read_text()
    parser = Resources()
    parser.feed(text)
    assert parser.links == [] and "http://" not in text and "https://" not in text and "url(" not in text
    prefix = "data:image/png;base64,"
    assert [base64.b64decode(src.removeprefix(prefix)) for src in parser.images] == \
        [(folder / png).read_bytes() for png in record["plots"]]
    assert all(src.startswith(prefix) for src in parser.images)
    for value in criteria["tracking"].values():  # the criteria table, as in report.md
        assert f"<td>{value:.3f}</td>" in text and f"| {value:.3f}" in (folder / "report.md").read_text()
    run = json.loads((folder / "run.json").read_text())
    assert run["validity"]["valid"] and "Valid: yes" in text and run["status"] in text


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (Debian: apt-get install chromium; "
                                              ".ci/run installs it)")
def test_report_html_renders_in_headless_chromium(van_der_pol_run, tmp_path):
    folder, record, _ = van_der_pol_run
    shot = tmp_path / "shot.png"
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                    "--disable-component-update", "--disable-sync", "--no-first-run",
                    f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1000,1400", f"--screenshot={shot}",
                    (folder / "report.html").as_uri()], capture_output=True, timeout=180, check=True)
    image = matplotlib.image.imread(shot)
    assert image.shape[:2] == (1400, 1000)
    rgb = image[..., :3]
    ink = np.any(rgb < 0.9, axis=-1)  # pixels that are not (near) white: text, tables, figures
    assert 0.05 < ink.mean() < 0.9
    # the embedded figures rendered: the plot colours (matplotlib's C0 blue, C1 orange) are on the page
    colours = {tuple(c) for c in np.round(rgb[ink] * 255).astype(int)[::7]}
    assert len(colours) > 100
    assert np.any(np.all(np.abs(rgb - np.array([0xff, 0x7f, 0x0e]) / 255) < 0.08, axis=-1))


def test_a_long_run_is_drawn_as_its_envelope_and_its_zoom_at_every_point():
    """Over PLOT_POINTS samples, a whole-run curve is the least and the greatest sample of each of
    PLOT_POINTS/2 equal stretches, in time order (numpy, stretch by stretch); the zoom keeps every sample."""
    from orchestrator.plots import PLOT_POINTS
    scenario = load_scenario(REPO / "scenarios" / "default.yaml")
    ev = scenario.evaluation
    result = fake_run(ev["designated"] + ev["reference"], seconds=40.0)
    fig = figures_for(result, scenario)["floors.png"]
    labels = axes_by_ylabel(fig)
    t, r = result.time, result.signals[ev["reference"][0]]
    stride = -(-len(t) // (PLOT_POINTS // 2))
    expected = []
    for start in range(0, len(r), stride):
        stretch = r[start:start + stride]
        expected += sorted([start + int(np.argmin(stretch)), start + int(np.argmax(stretch))])
    whole = labels["x₁ (mm)"].lines[0]
    assert stride > 1 and len(whole.get_xdata()) == len(expected) <= PLOT_POINTS
    np.testing.assert_array_equal(whole.get_xdata(), t[expected])
    np.testing.assert_allclose(whole.get_ydata(), 1e3 * r[expected], rtol=1e-15)
    assert np.max(np.abs(whole.get_ydata())) == pytest.approx(1e3 * np.max(np.abs(r)), rel=1e-15)  # the peak is drawn
    zoom = next(ax for ax in fig.axes if ax.get_title() == "zoom on the peak"
                and abs(ax.get_position().y0 - labels["x₁ (mm)"].get_position().y0) < 1e-6)
    x = zoom.lines[0].get_xdata()
    inside = (t >= x[0]) & (t <= x[-1])
    np.testing.assert_array_equal(x, t[inside])  # every sample of the window
    np.testing.assert_allclose(zoom.lines[0].get_ydata(), 1e3 * r[inside], rtol=1e-15)
    assert x[0] <= t[np.argmax(np.abs(r))] <= x[-1] and x[-1] - x[0] == pytest.approx(1.0, abs=2 * TAU)


def test_the_report_of_a_plain_fmu_run_says_what_it_ran_in_its_own_units(tmp_path):
    """One built-in FMU, no connection, no figure of the benchmark kinds: the run's length is its last point's
    time, each timing in its unit, and its logged signals drawn (the same curves as the time histories)."""
    data = {"tau": 1 / 1024, "stop_time": 0.5, "fmus": {"p": {"model": "van_der_pol_plant", "parameters": {"u": 1.0}}},
            "log": {"signals": ["p.x", "p.v"]}}
    scenario = load_scenario(data)
    record, _ = run_scenario(scenario, tmp_path / "x" / ".." / "run")
    assert record["folder"] == str(tmp_path / "run")  # normalised
    report = (tmp_path / "run" / "report.md").read_text()
    assert f"{record['points']} of {record['points']} communication points at τ = 0.0009765625 s (t = 0 to 0.5 s)" \
        in report and record["points"] == 513
    assert "(every communication point)" in report and " MiB" in report and "peak_rss_mib" not in report
    assert "## Coupling" not in report and "![signals.png](signals.png)" in report
    import pandas as pd
    table = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    fig = figures_for(RunResult(time=table["time"].to_numpy(), signals={k: table[k].to_numpy() for k in ("p.x", "p.v")},
                                completed_points=513, status="complete"), scenario)["signals.png"]
    for ax, ref in zip(fig.axes, ("p.x", "p.v")):
        assert np.array_equal(ax.lines[0].get_ydata(), table[ref].to_numpy()) and np.ptp(table[ref]) > 0
