"""rths compare's outputs for CI: JUnit XML, a pull-request summary in Markdown, a plot per criterion."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import matplotlib
import numpy as np

from conftest import REPO
from orchestrator.benchmark.criteria import NAMES
from orchestrator.compare import compare, read_table
from orchestrator.compare_report import figure

matplotlib.use("Agg")
TOL = {"J1": 0.0, **{n: 0.1 for n in NAMES[1:]}}


def write(path, rows):
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return path


def tables(tmp_path):
    """Baseline and results for cases 1-3; case 2 is off in J2 and J5; case 3's only run is invalid."""
    rng = np.random.default_rng(5)
    baseline, results = [], []
    for case in (1, 2, 3):
        values = {n: round(float(v), 2) for n, v in zip(NAMES, rng.uniform(0.5, 5.0, len(NAMES)))}
        values["J1"] = 0.0
        baseline.append({"case": case, **values})
        mine = dict(values)
        if case == 2:
            mine["J2"] += 0.25
            mine["J5"] -= 0.5
        results.append({"case": case, "status": "complete", "valid": "no" if case == 3 else "yes",
                        **{n: f"{v:.2f}" for n, v in mine.items()},
                        "reason": "saturation plant.f_a: limit 8900 reached at 20 % of the points" if case == 3 else ""})
    return write(tmp_path / "results.csv", results), write(tmp_path / "baseline.csv", baseline)


def rths_compare(*args):
    return subprocess.run([sys.executable, "-m", "orchestrator.cli", "compare", *map(str, args)], capture_output=True,
                          text=True, cwd=REPO)


def expected_failures(results_csv, baseline_csv):
    """(case, criterion) outside tolerance, from the two tables, for the rows that are results."""
    res = {r["case"]: r for r in read_table(results_csv) if r["valid"] == "yes"}
    return {(case, n) for case, r in res.items() for n in NAMES
            for b in read_table(baseline_csv) if b["case"] == case
            if abs(float(r[n]) - float(b[n])) > TOL[n] + 1e-9}


def test_junit_report_has_one_testcase_per_criterion_and_row(tmp_path):
    results, baseline = tables(tmp_path)
    out = rths_compare(results, baseline, "--tol", "all=0.1,J1=0", "--junit", tmp_path / "j.xml",
                       "--markdown", tmp_path / "pr.md")
    assert out.returncode == 3 and "Traceback" not in out.stderr
    root = ET.parse(tmp_path / "j.xml").getroot()
    assert root.tag == "testsuites" and [s.tag for s in root] == ["testsuite"]
    suite = root[0]
    cases = suite.findall("testcase")
    assert all(set(c.attrib) == {"classname", "name", "time"} for c in cases)
    compared = [c for c in cases if c.get("name").startswith("J")]
    assert len(compared) == 2 * len(NAMES)  # cases 1 and 2; case 3 is invalid, not compared
    failed = {(c.get("classname").removeprefix("case="), c.get("name").split()[0]) for c in compared
              if c.find("failure") is not None}
    assert failed == expected_failures(results, baseline) == {("2", "J2"), ("2", "J5")}
    failure = next(c for c in compared if c.get("name").startswith("J5") and c.find("failure") is not None)[0]
    b5 = float(read_table(baseline)[1]["J5"])
    assert f"baseline {b5:g}" in failure.get("message") and "tolerance ±0.1" in failure.get("message")
    assert failure.get("type") == "outside tolerance" and failure.text
    missing = [c for c in cases if c.get("classname") == "baseline"]
    assert [c.find("failure").get("type") for c in missing] == ["missing result"]  # case 3 has no valid result
    skipped = [c for c in cases if c.find("skipped") is not None]
    assert len(skipped) == 1 and "invalid run" in skipped[0].find("skipped").get("message")
    for element in (root, suite):  # the counts agree with the content
        assert int(element.get("tests")) == len(cases)
        assert int(element.get("failures")) == sum(c.find("failure") is not None for c in cases) == 3
        assert int(element.get("errors")) == 0
    assert int(suite.get("skipped")) == 1


def test_markdown_summary_for_a_pull_request(tmp_path):
    results, baseline = tables(tmp_path)
    rths_compare(results, baseline, "--tol", "all=0.1,J1=0", "--markdown", tmp_path / "pr.md")
    text = (tmp_path / "pr.md").read_text()
    assert text.startswith("### ❌ rths compare")
    assert "**16 of 18** criteria within tolerance, **1** baseline rows without a result, **1** invalid runs" in text
    outside = text.split("#### Outside tolerance")[1].split("####")[0]
    assert [line.split("|")[2].strip() for line in outside.splitlines() if line.startswith("| 2 ")] == ["J2", "J5"]
    assert "<details><summary>All checks</summary>" in text and "- case=3: saturation plant.f_a" in text


def test_a_passing_comparison_says_so_everywhere(tmp_path):
    results, baseline = tables(tmp_path)
    out = rths_compare(results, baseline, "--tol", "all=1", "--select", "case=1", "--junit", tmp_path / "j.xml",
                       "--markdown", tmp_path / "pr.md")
    assert out.returncode == 0, out.stdout
    root = ET.parse(tmp_path / "j.xml").getroot()
    assert root.get("failures") == "0" and root.get("tests") == str(len(NAMES) + 1)  # + the invalid run, skipped
    assert (tmp_path / "pr.md").read_text().startswith("### ✅")


def test_compare_plot_has_a_labelled_panel_per_criterion(tmp_path):
    results, baseline = tables(tmp_path)
    checks, _ = compare(read_table(results), read_table(baseline), {"all": 0.1, "J1": 0.0})
    fig = figure(checks)
    titles = [ax.get_title() for ax in fig.axes]
    assert [t.split(":")[0] for t in titles] == NAMES
    assert "RMS tracking error" in titles[1] and "1 of 2 within tolerance" in titles[1]
    assert fig.axes[1].title.get_color() == "C3" and fig.axes[2].title.get_color() == "black"
    assert fig.axes[0].get_xlabel() == "baseline (ms)" and fig.axes[1].get_ylabel() == "this run (%)"


def test_the_documented_ci_job_runs_a_sweep_with_an_own_controller_and_compares(tmp_path, built):
    """docs/ci-integration.md: its ci.yaml, a controller FMU of one's own (here a copy of the built-in one), the
    baseline stored from an accepted run, and the compare step of its CI jobs."""
    import re
    doc = (REPO / "docs" / "ci-integration.md").read_text()
    sweep = re.search(r"`ci\.yaml`, a sweep.*?```yaml\n(.*?)```", doc, re.S).group(1)
    (tmp_path / "ci.yaml").write_text(sweep)
    shutil.copy(built["adaptive_smc"], tmp_path / "my_controller.fmu")
    run = subprocess.run([sys.executable, "-m", "orchestrator.cli", "sweep", "ci.yaml", "--out", "runs/ci", "--jobs",
                          "2", "--quiet"], capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    (tmp_path / "baselines").mkdir()
    shutil.copy(tmp_path / "runs" / "ci" / "criteria.csv", tmp_path / "baselines" / "ci.csv")
    step = re.search(r"run: >\n\s+(rths compare .*?)\n\s+- name", doc, re.S).group(1).split()
    out = subprocess.run([sys.executable, "-m", "orchestrator.cli", *step[1:]], capture_output=True, text=True,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    root = ET.parse(tmp_path / "compare.xml").getroot()
    assert root.get("tests") == str(2 * len(NAMES)) and root.get("failures") == "0"
    assert (tmp_path / "compare.md").read_text().startswith("### ✅") and (tmp_path / "compare.png").exists()


def test_outputs_that_cannot_be_written_are_bad_input_and_nothing_is_written(tmp_path):
    results, baseline = tables(tmp_path)
    out = rths_compare(results, baseline, "--junit", tmp_path / "missing" / "j.xml", "--markdown", tmp_path,
                       "--plot", tmp_path / "ok.png")
    assert out.returncode == 2 and out.stdout == "" and "Traceback" not in out.stderr
    assert out.stderr.splitlines() == [f"rths: --junit {tmp_path / 'missing' / 'j.xml'}: the folder "
                                       f"{tmp_path / 'missing'} does not exist",
                                       f"rths: --markdown {tmp_path}: is a folder, not a file"]
    assert not (tmp_path / "ok.png").exists()


def test_select_compares_exactly_the_rows_with_that_value(tmp_path):
    results, baseline = tables(tmp_path)
    out = rths_compare(results, baseline, "--tol", ",".join(f"{k}={v}" for k, v in TOL.items()), "--select", "case=2",
                       "--junit", tmp_path / "j.xml")
    assert out.returncode == 3, out.stderr
    cases = ET.parse(tmp_path / "j.xml").getroot().iter("testcase")
    failed = {(c.get("classname"), c.get("name").split()[0]) for c in cases if c.find("failure") is not None}
    assert failed == {(f"case={case}", n) for case, n in expected_failures(results, baseline) if case == "2"}
    nothing = rths_compare(results, baseline, "--select", "case=7", "--junit", tmp_path / "k.xml")
    assert nothing.returncode == 2 and not (tmp_path / "k.xml").exists()
    assert nothing.stderr.splitlines() == [f"rths: --select case=7: no row of {results} has case=7 (it has 1, 2, 3)",
                                           f"rths: --select case=7: no row of {baseline} has case=7 (it has 1, 2, 3)"]


def test_criteria_that_are_not_numbers_are_named_unless_the_row_is_not_compared(tmp_path):
    results, baseline = tables(tmp_path)
    rows = read_table(results)
    incomplete = {**rows[0], "case": 4, "status": "incomplete", **{n: "x" for n in NAMES}}
    write(results, rows + [incomplete])  # not a result: never read
    assert rths_compare(results, baseline, "--tol", "all=10", "--select", "case=1").returncode == 0
    write(results, [{**rows[0], "J2": "nan", "J7": "abc"}, *rows[1:]])
    out = rths_compare(results, baseline, "--tol", "all=10")
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.splitlines() == [f"rths: {results}: line 2 (case=1): J2 'nan', J7 'abc' are not numbers"]
