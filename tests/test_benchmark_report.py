"""The performance tables in docs/performance.md are what benchmarks/report.py makes of the committed JSON the
benchmarks wrote (benchmarks/results/): the prose cannot drift from the measurement."""


from conftest import load_script


def report_module():
    return load_script("benchmarks/report.py")


def test_performance_doc_is_generated_from_the_committed_json():
    report = report_module()
    assert report.DOC.read_text() == report.render(), "run `python benchmarks/report.py` after a benchmark"


def test_every_committed_measurement_appears_in_the_doc():
    """Each benchmarks/results/<name>.json has its section filled, not the 'not measured yet' line."""
    report = report_module()
    text = report.render()
    for path in sorted(report.FOLDER.glob("*.json")):
        assert f"Not measured yet: run `python benchmarks/{path.stem}.py`" not in text, path.name


def test_the_readme_s_long_run_figure_is_the_benchmark_s():
    """The README's memory figure for 30 minutes is the FMUs' process heap benchmarks/long_run.py measured, the
    same as for one minute."""
    import json

    from conftest import REPO
    runs = {r["minutes"]: r for r in json.loads((REPO / "benchmarks" / "results" / "long_run.json").read_text())}
    heap = runs[30.0]["child_peak_anon_MB"]
    assert heap == runs[1.0]["child_peak_anon_MB"]
    assert f"30 minutes at 4096 Hz: {heap} MB in the FMUs' process, as for one minute" in \
        " ".join((REPO / "README.md").read_text().split())
