"""The documentation: every relative link and anchor resolves, the generated references are current, the
README stays short, and every scenario snippet in the docs loads and runs."""

from __future__ import annotations

import re
import shutil
import unicodedata
from pathlib import Path

import pytest

from conftest import REPO, export_python_fmu, load_script

# Pages other branches write in parallel; links to them are allowed while they are absent.
# Remove this list once they are all merged.
PENDING_FROM_OTHER_BRANCHES: set[str] = set()  # every page has landed
SKIP_DIRS = {"build", "runs", "node_modules", "__pycache__"}
FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.S | re.M)
LINK = re.compile(r"(?<!\!)\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)|!\[[^\]]*\]\(\s*([^)\s]+)\s*\)")


def markdown_files() -> list[Path]:
    return sorted(p for p in REPO.rglob("*.md")
                  if not any(part.startswith(".") or part in SKIP_DIRS for part in p.relative_to(REPO).parts))


def github_anchor(heading: str) -> str:
    """The id GitHub gives a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`|\*\*|__", "", heading.strip()).lower()
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link in a heading keeps its text
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LNM")
    return kept.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in FENCE.sub("", path.read_text(encoding="utf-8")).splitlines():
        m = re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if not m:
            continue
        base = github_anchor(m.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def links(path: Path) -> list[str]:
    text = FENCE.sub("", path.read_text(encoding="utf-8"))
    text = re.sub(r"`[^`\n]*`", "", text)  # code spans are not links
    return [a or b for a, b in LINK.findall(text)]


def broken_links(path: Path, root: Path = REPO) -> list[str]:
    problems = []
    for target in links(path):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto: ...
            continue
        file_part, _, anchor = target.partition("#")
        linked = (path.parent / file_part).resolve() if file_part else path
        where = f"{path.relative_to(root).as_posix()}: {target}"
        try:
            relative = linked.relative_to(root.resolve()).as_posix()
        except ValueError:
            problems.append(f"{where}: points outside the repository")
            continue
        if not linked.exists():
            if relative not in PENDING_FROM_OTHER_BRANCHES:
                problems.append(f"{where}: no such file")
            continue
        if anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            problems.append(f"{where}: no heading with anchor #{anchor}")
    return problems


def test_github_anchors_follow_githubs_rules():
    assert github_anchor("J1–J9: the criteria") == "j1j9-the-criteria"
    assert github_anchor("x̂, x_m and the true x") == "x̂-x_m-and-the-true-x"
    assert github_anchor("`rths run` flags (real time)") == "rths-run-flags-real-time"


def test_the_link_checker_finds_broken_files_and_anchors_and_ignores_code(tmp_path):
    (tmp_path / "other.md").write_text("# Other page\n## Same\n## Same\n")
    page = tmp_path / "page.md"
    page.write_text("# Title\n[ok](#title) [bad](#nowhere) [file](other.md#same-1) [no](other.md#same-2) "
                    "[gone](gone.md) `[code](x.md)`\n```\n[fenced](y.md)\n```\n![img](pic.png)\n")
    assert links(page) == ["#title", "#nowhere", "other.md#same-1", "other.md#same-2", "gone.md", "pic.png"]
    assert broken_links(page, tmp_path) == [
        "page.md: #nowhere: no heading with anchor #nowhere",
        "page.md: other.md#same-2: no heading with anchor #same-2",
        "page.md: gone.md: no such file", "page.md: pic.png: no such file"]


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_and_anchor_resolves(path):
    assert broken_links(path) == []


def test_the_index_links_every_page_of_the_docs():
    index = (REPO / "docs" / "index.md").read_text(encoding="utf-8")
    for page in (REPO / "docs").rglob("*.md"):
        relative = page.relative_to(REPO / "docs").as_posix()
        if relative != "index.md":
            assert f"]({relative}" in index, f"docs/index.md does not link {relative}"


def _generator():
    return load_script("docs/generate.py")


def test_the_generated_references_are_up_to_date():
    for path, text in _generator().generated().items():
        current = path.read_text(encoding="utf-8") if path.exists() else None
        assert current == text, f"{path.relative_to(REPO)} is out of date: run python docs/generate.py"


def test_the_cli_reference_lists_every_command_and_option():
    """An independent walk over the parser: every subcommand and every option string appears in cli.md."""
    from orchestrator.cli import parser
    text = (REPO / "docs" / "reference" / "cli.md").read_text(encoding="utf-8")

    def walk(p, prefix):
        for action in p._actions:
            if hasattr(action, "choices") and isinstance(action.choices, dict):
                for name, sub in action.choices.items():
                    yield from walk(sub, f"{prefix} {name}")
            elif action.help != "==SUPPRESS==":
                for flag in action.option_strings:
                    if flag not in ("-h", "--help"):
                        yield prefix, flag
    pairs = list(walk(parser(), "rths"))
    assert len(pairs) > 20
    for command, flag in pairs:
        section = text.split(f"## {command}\n", 1)[1].split("\n## ", 1)[0]
        assert f"`{flag}" in section, f"{command} {flag} missing from docs/reference/cli.md"


def test_the_readme_is_short_and_starts_with_the_two_commands():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) < 150
    blocks = re.findall(r"```bash\n(.*?)```", readme, re.S)
    assert blocks[:2] == ["pip install -e . && rths run scenarios/default.yaml\n",
                          "pip install -e \".[test]\" && pytest\n"]


# ----- scenario snippets: ```yaml scenario blocks load (and, unless marked load-only, run briefly) -----

SNIPPET = re.compile(r"^```yaml scenario( load-only)?[ \t]*\n(.*?)^```", re.S | re.M)


def snippets():
    out = []
    for path in markdown_files():
        for n, m in enumerate(SNIPPET.finditer(path.read_text(encoding="utf-8"))):
            out.append(pytest.param(m.group(2), bool(m.group(1)), id=f"{path.relative_to(REPO)}#{n + 1}"))
    return out


def write_at2(path: Path):
    """A tiny PEER NGA record (four header lines, then values in g), 0.01 s, a 2 Hz sine."""
    import numpy as np
    values = 0.05 * np.sin(2 * np.pi * 2.0 * np.arange(400) * 0.01)
    rows = [" ".join(f"{v:.7E}" for v in values[i:i + 5]) for i in range(0, len(values), 5)]
    path.write_text("PEER NGA STRONG MOTION DATABASE RECORD\nA SMALL TEST RECORD\nACCELERATION TIME SERIES "
                    "IN UNITS OF G\nNPTS=  400, DT=   .0100 SEC\n" + "\n".join(rows) + "\n")


def python_plant(path: Path):
    export_python_fmu("pythonfmu", REPO / "tests" / "data" / "python_plant.py", path.parent).rename(path)


def copy_builtin(name):
    def provide(path: Path):
        from fmus.build import fmu_path
        shutil.copy(fmu_path(name), path)
    return provide


# Files the snippets name, as a user would have them beside the scenario file.
SNIPPET_FILES = {
    "records/my_station.AT2": write_at2,
    "lab/my_controller.fmu": copy_builtin("smc"),
    "lab/servo_rig.fmu": python_plant,
}


@pytest.mark.filterwarnings("ignore:divide by zero", "ignore:invalid value")  # 0.05 s of a record: all zeros
@pytest.mark.parametrize("text,load_only", snippets())
def test_every_scenario_snippet_in_the_docs_loads_and_runs(tmp_path, text, load_only):
    from orchestrator.runner import load_scenario, run_scenario
    (tmp_path / "scenarios").symlink_to(REPO / "scenarios")
    for name, provide in SNIPPET_FILES.items():
        if name in text:
            (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
            provide(tmp_path / name)
    (tmp_path / "scenario.yaml").write_text(text, encoding="utf-8")
    scenario = load_scenario(tmp_path / "scenario.yaml", ["stop_time=0.0625"])
    if load_only:
        return
    scenario.output["plots"] = False
    record, criteria = run_scenario(scenario, tmp_path / "run")
    assert record["status"] == "complete", record.get("reason")
    assert criteria is None or all(row is None or len(row) == 9 for key, row in criteria.items()
                                   if key in ("estimated", "measured", "true"))


def test_there_are_scenario_snippets_to_check():
    assert len(snippets()) >= 6


def sweep_snippets():
    return [pytest.param(m.group(1), id=f"{path.relative_to(REPO)}#{n + 1}") for path in markdown_files()
            for n, m in enumerate(re.finditer(r"^```yaml sweep[ \t]*\n(.*?)^```", path.read_text(encoding="utf-8"),
                                              re.S | re.M))]


@pytest.mark.parametrize("text", sweep_snippets())
def test_every_sweep_snippet_in_the_docs_loads(tmp_path, text):
    from orchestrator.sweep import load_sweep
    (tmp_path / "sweep.yaml").write_text(text, encoding="utf-8")
    coordinates, runs = load_sweep(tmp_path / "sweep.yaml")
    assert coordinates and runs


INTERNAL_SOURCES = re.compile(r"vrths-benchmark|seed-method\.md|shared/spec|architecture\.md")


def test_no_user_visible_text_cites_the_internal_briefing_files():
    """Users have the public papers, not our briefing notes: cite the papers by title instead."""
    suffixes = {".md", ".py", ".c", ".h", ".yaml", ".yml", ".toml"}
    found = [f"{p.relative_to(REPO)}:{n}" for p in REPO.rglob("*")
             if p.suffix in suffixes and p != Path(__file__)
             and not any(part.startswith(".") or part in SKIP_DIRS or part.endswith(".egg-info")
                         for part in p.relative_to(REPO).parts)
             for n, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
             if INTERNAL_SOURCES.search(line)]
    assert found == []
