"""The figures the documentation states, checked against the stored results (scenarios/baselines/) and
against independent computations: a doc table that drifts from the data fails here."""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest
import scipy.linalg

from conftest import REPO
from orchestrator.benchmark.building_cases import BUILDING_CASES
from orchestrator.benchmark.criteria import unrounded

BASELINES = REPO / "scenarios" / "baselines"
J = [f"J{i}" for i in range(1, 10)]


def rows(name):
    with open(BASELINES / name, newline="") as f:
        return list(csv.DictReader(f))


PUBLISHED, MONOLITHIC, OURS = rows("published_elcentro.csv"), rows("monolithic_paper.csv"), rows("project_full.csv")


def select(table, **coords):
    return [r for r in table if all(r[k] == str(v) for k, v in coords.items())]


def one(table, **coords):
    found = select(table, **coords)
    assert len(found) == 1, (coords, len(found))
    return found[0]


def gap(a, b) -> float:
    """|a - b| of two stated values, in their own 0.01 resolution."""
    return round(abs(float(a) - float(b)), 2)


def markdown_tables(path):
    """Every table of a Markdown file as (header cells, body rows of cells)."""
    tables, current = [], None
    for line in path.read_text(encoding="utf-8").splitlines() + [""]:
        if line.startswith("|"):
            cells = [c.strip().replace("*", "").replace("`", "") for c in line.strip().strip("|").split("|")]
            if current is None:
                current = (cells, [])
            elif not set("".join(cells)) <= set("-: "):
                current[1].append(cells)
        elif current is not None:
            tables.append(current)
            current = None
    return tables


def source_row(source, structure, case):
    """The stored row a table row's 'source' names, for El Centro and the nominal plant."""
    where = dict(structure=structure, case=case, plant="nominal")
    if source == "published":
        return one(PUBLISHED, excitation="elcentro", **where)
    configuration = source.split(", ")[1]
    if source.startswith("monolithic"):
        return one(MONOLITHIC, excitation="elcentro", configuration=configuration, **where)
    return one(OURS, excitation="elcentro", configuration=configuration, **where)


def criteria_tables():
    for path in (REPO / "docs" / "reproduction.md", REPO / "README.md"):
        for header, body in markdown_tables(path):
            if "source" in header and "J1" in header:
                yield path, header, body


def test_the_nominal_tables_equal_the_stored_results():
    checked = 0
    for path, header, body in criteria_tables():
        for cells in body:
            row = dict(zip(header, cells))
            structure = row.get("structure", "damaged_with_damper")
            stored = source_row(row["source"], structure, int(row.get("case", 4)))
            for name in J:
                assert float(row[name]) == float(stored[name]), (path.name, row["source"], structure, name)
                checked += 1
    assert checked >= 9 * (16 + 6 + 4)


def _range(table, name):
    values = [float(r[name]) for r in table]
    return f"{min(values):.2f}–{max(values):.2f}"


def test_the_perturbed_ranges_equal_the_stored_results():
    (header, body), = [t for t in markdown_tables(REPO / "docs" / "reproduction.md")
                       if t[0][:2] == ["case", "source"] and "J1" not in t[0]]
    assert len(body) == 12
    for cells in body:
        row = dict(zip(header, cells))
        case = int(row["case"])
        if row["source"].startswith("published"):
            group = select(PUBLISHED, case=case, plant="perturbed")
        else:
            configuration = row["source"].split(", ")[1].split(" ")[0]
            group = [r for r in select(OURS, structure="damaged_with_damper", case=case, excitation="elcentro",
                                       configuration=configuration) if r["plant"] in "12345"]
        assert len(group) == 5
        for name in header[2:]:
            assert row[name] == _range(group, name), (row["source"], case, name)


def test_the_other_excitations_table_equals_the_stored_results():
    (header, body), = [t for t in markdown_tables(REPO / "docs" / "reproduction.md") if t[0][0] == "excitation"]
    assert len(body) == 12
    for cells in body:
        excitation, structure, *maxima = cells
        for configuration, stated in zip(("paper", "paper_calibrated"), maxima):
            group = select(OURS, structure=structure, case=4, excitation=excitation, configuration=configuration)
            assert len(group) == 6
            assert float(stated) == max(float(r[n]) for r in group for n in J[3:]), (excitation, structure)


def test_the_stated_findings_hold_in_the_stored_results():
    nominal = [(r, one(OURS, structure="damaged_with_damper", case=r["case"], excitation="elcentro", plant="nominal",
                       configuration=c)) for r in select(PUBLISHED, plant="nominal") for c in ("paper", "paper_calibrated")]
    assert max(gap(p[n], o[n]) for p, o in nominal for n in J[:3]) <= 0.02  # J1-J3 +-0.02 pp
    calibrated = [(p, o) for p, o in nominal if o["configuration"] == "paper_calibrated"]
    assert max(gap(p[n], o[n]) for p, o in calibrated for n in J[3:]) <= 0.14
    stated = [(p, o) for p, o in nominal if o["configuration"] == "paper"]
    ratios = [float(o[n]) / float(p[n]) for p, o in stated for n in J[3:]]
    assert 0.3 <= min(ratios) and max(ratios) <= 0.85  # "0.3-0.8x the published values"
    for m in MONOLITHIC:  # "ours lie within 0.04 pp of it"
        o = one(OURS, excitation="elcentro", **{k: m[k] for k in ("structure", "case", "plant", "configuration")})
        if m["structure"] == "damaged_with_damper":
            assert max(gap(m[n], o[n]) for n in J) <= 0.04
    over = [(r["structure"], r["excitation"], r["plant"], r["configuration"], n) for r in OURS for n in J[1:]
            if float(r[n]) >= 5.0]
    assert len(OURS) == 288 and over == [("intact_with_damper", "chirp_0.1_40", "2", "paper_calibrated", "J4")]
    assert float(one(OURS, structure="intact_with_damper", case=4, excitation="chirp_0.1_40", plant="2",
                     configuration="paper_calibrated")["J4"]) == 5.00


def test_the_x_exp_table_of_the_criteria_page_equals_the_stored_results():
    (header, body), = [t for t in markdown_tables(REPO / "docs" / "criteria.md") if t[0][0] == "x_exp"]
    stored = one(OURS, structure="damaged_with_damper", case=4, excitation="elcentro", plant="nominal",
                 configuration="paper")
    for cells, suffix in zip(body, ("", "_measured", "_true")):
        for name, stated in zip(header[1:], cells[1:]):
            assert float(stated) == float(stored[name + suffix]), (cells[0], name)


def test_the_partitioning_cases_table_equals_eigen_analysis_of_the_building_cases():
    """Masses from M, modal damping ratios from the mass-normalised modes (scipy.linalg.eigh), frequencies."""
    (header, body), = [t for t in markdown_tables(REPO / "docs" / "concepts.md") if t[0][0] == "case"]
    assert len(body) == 4
    for case, mass, damping, frequencies in body:
        M, K, C = (np.array(BUILDING_CASES[int(case)][k]) for k in "MKC")
        w2, modes = scipy.linalg.eigh(K, M)  # modes are M-orthonormal
        omega = np.sqrt(w2)
        zeta = np.diag(modes.T @ C @ modes) / (2 * omega)
        assert np.allclose(np.diag(M), float(mass))
        assert [f"{100 * z:.0f} %" for z in zeta] == [damping] * 3  # the same ratio in every mode
        assert [f"{f:.2f}" for f in omega / (2 * np.pi)] == frequencies.split(", ")


def test_the_criteria_formulas_as_the_criteria_page_states_them():
    """J1-J9 written out from docs/criteria.md with numpy's corrcoef and std, against the implementation."""
    rng = np.random.default_rng(7)
    tau, n = 1 / 4096, 3000
    t = np.arange(n) * tau
    xd = [np.sin(2 * np.pi * f * t) + 0.1 * rng.standard_normal(n) for f in (3.0, 3.2, 3.4)]
    r = [x + 0.05 * rng.standard_normal(n) for x in xd]
    x_exp = np.concatenate([np.zeros(5), xd[0][:-5]]) + 0.02 * rng.standard_normal(n)
    rho = [np.corrcoef(x_exp[j:], xd[0][:n - j])[0, 1] for j in range(50)]
    std = lambda a, b: 100 * np.std(a) / np.std(b)
    peak = lambda a, b: 100 * np.max(np.abs(a)) / np.max(np.abs(b))
    by_the_page = [1000 * int(np.argmax(rho)) * tau, std(x_exp - xd[0], xd[0]), peak(x_exp - xd[0], xd[0]),
                   std(x_exp - r[0], r[0]), peak(x_exp - r[0], r[0]), std(xd[1] - r[1], r[1]),
                   std(xd[2] - r[2], r[2]), peak(xd[1] - r[1], r[1]), peak(xd[2] - r[2], r[2])]
    got = unrounded(x_exp, xd, r, tau)
    assert got["J1"] == pytest.approx(1000 * 5 * tau)
    assert [got[name] for name in J] == pytest.approx(by_the_page, rel=1e-9)


def test_the_stated_comparisons_pass_with_the_stated_counts():
    """'Both comparisons pass (72 of 72 and 54 of 54 values)': rths compare's own function on the stored
    results of the paper's matrix."""
    from orchestrator.compare import compare, read_table
    ours = read_table(BASELINES / "project_full.csv")
    for baseline, configuration, tol, count in (("published_elcentro.csv", "paper_calibrated", 0.5, 72),
                                                ("monolithic_paper.csv", "paper", 0.15, 54)):
        checks, problems = compare(ours, read_table(BASELINES / baseline), {"all": tol}, "estimated",
                                   {"configuration": configuration})
        assert not problems and len(checks) == count and all(c.ok for c in checks), baseline
    text = (REPO / "docs" / "reproduction.md").read_text(encoding="utf-8")
    assert "Both comparisons pass (72 of 72 and 54 of 54 values)" in text


def test_the_concepts_page_states_the_benchmarks_constants():
    """The specimen, the damage and the intensity scale as the benchmark layer expands them."""
    from orchestrator.benchmark.expand import expand
    expanded = expand({"structure": "damaged_with_damper", "excitation": "chirp_0.1_40"})
    text = (REPO / "docs" / "concepts.md").read_text(encoding="utf-8")
    assert expanded["values"]["damage"] == {"damage": True, "t_damage": 14.0, "damage_factor": 0.1}
    assert "at t = 14 s its stiffness and damping drop to 10 %" in text
    assert expanded["values"]["specimen"] == {"k_e": 1.19e6} and "k_e = 1.19e6 N/m" in text
    assert expanded["excitations"]["ground"]["scale"] == 0.4 and "scales every ground motion by 0.4" in text
    import yaml
    variables = yaml.safe_load((REPO / "models" / "plant" / "variables.yaml").read_text())["variables"]
    assert {v.get("name"): v.get("start") for v in variables}["m_e"] == 29.13 and "m_e = 29.13 kg" in text


def test_the_van_der_pol_table_equals_the_three_runs(tmp_path):
    """The peak tracking errors the reproduction report states, from the three Van der Pol scenarios."""
    from orchestrator.runner import load_scenario, run_scenario
    (header, body), = [t for t in markdown_tables(REPO / "docs" / "reproduction.md") if t[0][0] == "control plant"]
    scenarios = {"original": "van_der_pol_original", "reformed 1": "van_der_pol", "reformed 2": "van_der_pol_reformed2"}
    assert [cells[0] for cells in body] == list(scenarios)
    for plant, displacement, velocity in body:
        scenario = load_scenario(REPO / "scenarios" / f"{scenarios[plant]}.yaml")
        scenario.output["plots"] = False
        record, criteria = run_scenario(scenario, tmp_path / plant.replace(" ", "_"))
        assert record["status"] == "complete"
        errors = criteria["tracking"]
        assert (f"{errors['displacement']:.3f}", f"{errors['velocity']:.3f}") == (displacement, velocity), plant


@pytest.mark.slow
def test_the_command_coupling_table_equals_its_runs(tmp_path):
    """Five whole El Centro runs: the command path and the inner rate as the reproduction report tabulates them."""
    from orchestrator.runner import load_scenario, run_scenario
    (header, body), = [t for t in markdown_tables(REPO / "docs" / "reproduction.md") if t[0][0] == "command path"]
    assert len(body) == 5
    for path, rate, *stated in body:
        benchmark = {"structure": "damaged_with_damper", "case": 4, "excitation": "elcentro", "plant": "nominal",
                     "configuration": "paper", "inner_rate": int(rate),
                     "command_coupling": "u" if path.startswith("u") else "y_gc_held"}
        scenario = load_scenario({"benchmark": benchmark})
        scenario.output["plots"] = False
        record, criteria = run_scenario(scenario, tmp_path / f"{benchmark['command_coupling']}_{rate}")
        assert record["status"] == "complete"
        got = [criteria["estimated"][n] for n in ("J4", "J6", "J9")] + [criteria["true"][n] for n in ("J2", "J3", "J4")]
        assert [f"{v:.2f}" for v in got] == stated, (path, rate)


@pytest.mark.slow
def test_the_baseline_controllers_paragraph_equals_its_sweep(tmp_path):
    """The 48 nominal runs of scenarios/sweeps/baseline_controllers.yaml, on x_m, as the paragraph states them."""
    from orchestrator.sweep import run_sweep
    text = (REPO / "docs" / "reproduction.md").read_text(encoding="utf-8")
    assert "J2 2.0 % (Intact w/o d) to 9.1 % (Damaged w/ d) at case 4, El Centro" in text
    assert "J1 4.6–6.1 ms and J2 10–23 % on the intact structures there, and **goes unstable** in 6 of\nthe 8 damaged runs" in text
    rows, failed = run_sweep(REPO / "scenarios" / "sweeps" / "baseline_controllers.yaml", tmp_path / "sweep", jobs=2)
    check_baseline_controllers(rows)


def check_baseline_controllers(rows):
    assert len(rows) == 48
    by = lambda **c: [r for r in rows if all(str(r[k]) == str(v) for k, v in c.items())]
    smc = {s: float(by(controller="smc", structure=s, case=4, excitation="elcentro")[0]["J2_measured"])
           for s in ("intact_without_damper", "intact_with_damper", "damaged_with_damper")}
    assert (f"{smc['intact_without_damper']:.1f}", f"{smc['damaged_with_damper']:.1f}") == ("2.0", "9.1")
    assert smc["intact_without_damper"] <= smc["intact_with_damper"] <= smc["damaged_with_damper"]
    intact = [r for r in by(controller="pi_p", case=4, excitation="elcentro") if r["structure"] != "damaged_with_damper"]
    j1, j2 = [float(r["J1_measured"]) for r in intact], [float(r["J2_measured"]) for r in intact]
    assert (f"{min(j1):.1f}", f"{max(j1):.1f}", f"{min(j2):.0f}", f"{max(j2):.0f}") == ("4.6", "6.1", "10", "23")
    unstable = {(r["structure"], int(r["case"]), r["excitation"]) for r in by(controller="pi_p")
                if r["status"] != "complete" or float(r["J2_measured"]) > 100}
    damaged = {(s, c, e) for s, c, e in unstable if s == "damaged_with_damper"}
    assert damaged == {("damaged_with_damper", c, e) for c, e in [(1, "elcentro"), (4, "elcentro"), (4, "kobe"),
                                                                 (4, "morgan"), (4, "chirp_0.1_40"), (4, "chirp_0_10")]}
    assert unstable - damaged == {("intact_without_damper", 4, "chirp_0_10")}
    assert all(1e5 < float(r["J2_measured"]) < 1e7 for r in by(controller="pi_p", structure="damaged_with_damper")
               if (r["structure"], int(r["case"]), r["excitation"]) in damaged)


@pytest.mark.slow
def test_the_monte_carlo_table_equals_its_sweep(tmp_path):
    """The 200 runs of scenarios/sweeps/monte_carlo.yaml, as the reproduction report tabulates them."""
    from orchestrator.sweep import run_sweep
    rows, failed = run_sweep(REPO / "scenarios" / "sweeps" / "monte_carlo.yaml", tmp_path / "sweep", jobs=2)
    check_monte_carlo(rows)


def check_monte_carlo(rows):
    from orchestrator.benchmark.perturbation import NOMINAL, STD, draw
    (header, body), = [t for t in markdown_tables(REPO / "docs" / "reproduction.md") if t[0][0] == "configuration"
                       and "plants" in t[0]]
    text = (REPO / "docs" / "reproduction.md").read_text(encoding="utf-8")
    z = {}
    for configuration, plants, diverged, j4, j9, largest in body:
        group = [r for r in rows if r["configuration"] == configuration]
        stopped = [r for r in group if r["status"] != "complete"]
        lost = [r for r in group if r["status"] == "complete" and max(float(r[f"J{i}"]) for i in range(2, 10)) >= 5]
        on_track = [r for r in group if r["status"] == "complete" and r not in lost]
        assert len(group) == int(plants) == 100
        assert diverged == ("0" if not stopped else f"{len(stopped)}, and {len(lost)} lost tracking")

        def summary(name):
            v = np.array([float(r[name]) for r in on_track])
            p5, p95 = np.percentile(v, [5, 95])
            return f"{v.mean():.2f} ({p5:.2f}–{p95:.2f})"
        assert j4.split(", ")[0] == summary("J4") and j9 == summary("J9"), configuration
        assert float(largest) == max(float(r[f"J{i}"]) for r in on_track for i in range(4, 10))
        z[configuration] = {r["plant"]: (draw(int(r["plant"]))["beta2"] - NOMINAL["beta2"]) / STD["beta2"]
                            for r in group}, {r["plant"] for r in stopped + lost}
    beta2, bad = z["paper"]
    assert len(bad) == 18 and "loses tracking for one more (J2 above 90 %)" in text
    assert (f"{min(beta2[p] for p in bad):.2f}", f"{max(beta2[p] for p in bad):.2f}") == ("-2.48", "-0.98")
    assert f"{min(v for p, v in beta2.items() if p not in bad):.2f}" == "-0.96"
    times = [float(re.search(r"at t = ([0-9.]+) s", r["reason"]).group(1)) for r in rows
             if r["configuration"] == "paper" and r["status"] != "complete"]
    assert (round(min(times)), round(max(times))) == (25, 41) and "25–41 s into the record" in text


def test_the_van_der_pol_estimate_bias_at_tau_is_as_stated(tmp_path):
    """'at tau ... alpha_hat1 settled near 34 instead of 40': constant plant coefficients, exchange at tau."""
    import pandas as pd
    from orchestrator.runner import load_scenario, run_scenario
    text = (REPO / "docs" / "reproduction.md").read_text(encoding="utf-8")
    assert "α̂₁ settled near 34 instead of 40" in text
    sets = ["fmus.plant.parameters.alpha1_amplitude=0", "fmus.plant.parameters.alpha2_amplitude=0",
            "fmus.plant.parameters.b_amplitude=0", "fmus.controller.parameters.alpha_hat0=[30, 1]",
            "fmus.controller.parameters.b_hat0=1.5"]
    scenario = load_scenario(REPO / "scenarios" / "van_der_pol_original.yaml", sets)
    scenario.output["plots"] = False
    record, _ = run_scenario(scenario, tmp_path / "run")  # the scenario logs the estimates
    assert record["status"] == "complete"
    frame = pd.read_parquet(tmp_path / "run" / "timeseries.parquet")
    late = frame["time"] > 6
    assert round(float(np.median(frame["controller.alpha_hat1"][late]))) == 34


def test_the_configurations_table_equals_the_presets():
    from orchestrator.benchmark.expand import CONFIGURATIONS
    (header, body), = [t for t in markdown_tables(REPO / "docs" / "reproduction.md")
                       if t[0][0] == "benchmark.configuration"]
    for name, z2, theta0, k_d, _ in body:
        preset = CONFIGURATIONS[name.split(" ")[0]]
        assert (preset["controller"]["z2"], preset["controller"]["theta0"], preset["k_d"]) == \
            (float(z2), float(theta0), float(k_d)), name


def test_the_own_structure_snippet_has_the_frequencies_and_damping_it_states():
    """Eigen-analysis of the how-to's M, K, C: its stated natural frequencies and 3 % in modes 1 and 2."""
    import yaml
    text = (REPO / "docs" / "how-to.md").read_text(encoding="utf-8")
    snippet = yaml.safe_load(text.split("## Your own structure", 1)[1].split("```yaml scenario\n", 1)[1].split("```", 1)[0])
    M, K, C = (np.array(snippet["values"]["building"][k], float) for k in "MKC")
    w2, modes = scipy.linalg.eigh(K, M)
    omega = np.sqrt(w2)
    zeta = np.diag(modes.T @ C @ modes) / (2 * omega)
    stated = re.search(r"\(([\d.]+), ([\d.]+), ([\d.]+) Hz\)", snippet["description"]).groups()
    assert [f"{f:.2f}" for f in omega / (2 * np.pi)] == list(stated)
    assert "3 % Rayleigh damping in modes 1 and 2" in snippet["description"]
    assert np.allclose(zeta[:2], 0.03, atol=5e-5)
