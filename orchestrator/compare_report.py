"""What ``rths compare`` writes: the terminal table, a JUnit XML report for CI, a summary for a pull-request
comment, and a plot with one panel per criterion."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from .benchmark.criteria import NAMES, TITLES
from .compare import Check
from .tables import markdown_table

NOT_COMPARED = {"status", "valid", "reason"}


def output_problems(outputs: dict[str, str | None]) -> list[str]:
    """One line per output file (--junit, --markdown, --plot) that cannot be written, checked before anything is."""
    from .cliargs import figure_file, output_file
    from .errors import ScenarioError
    problems = []
    for flag, name in outputs.items():
        try:
            (figure_file if flag == "--plot" else output_file)(name, flag)
        except ScenarioError as e:
            problems += e.problems
    return problems


def _coords(row: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in row.items() if k not in NOT_COMPARED and not k.startswith("J"))


def _row(c: Check, coords: list[str]) -> list[str]:
    delta = "–" if c.delta is None else f"{c.delta:+.2f}"
    return [*(str(c.coords[k]) for k in coords), c.criterion, c.value, c.baseline, delta, f"{c.tolerance:g}",
            "yes" if c.ok else "**no**"]


def _table(checks: list[Check]) -> str:
    coords = list(checks[0].coords)
    return markdown_table([*coords, "J", "value", "baseline", "Δ", "tol", "ok"], [_row(c, coords) for c in checks])


def _invalid_lines(invalid: list[dict]) -> list[str]:
    if not invalid:
        return []
    return ["", f"Invalid runs, not compared ({len(invalid)}; their numbers are not results):", ""] + \
        [f"- {_coords(r)}: {r.get('reason') or 'judged invalid'}" for r in invalid]


def markdown(checks: list[Check], problems: list[str], invalid: list[dict] = ()) -> str:
    """The full table (every check), the count, the baseline rows without a result and the invalid runs."""
    if not checks:
        return "\n".join(["no values compared"] + problems + _invalid_lines(list(invalid)))
    bad = sum(not c.ok for c in checks)
    lines = [_table(checks), "", f"{len(checks) - bad} of {len(checks)} within tolerance"
             + (f"; {len(problems)} baseline rows without a match" if problems else "")]
    return "\n".join(lines + [f"- {p}" for p in problems] + _invalid_lines(list(invalid)))


def summary(checks: list[Check], problems: list[str], invalid: list[dict], title: str) -> str:
    """For a pull-request comment: the verdict first, the failures, then every check folded away."""
    bad = [c for c in checks if not c.ok]
    passed = checks and not bad and not problems
    lines = [f"### {'✅' if passed else '❌'} {title}", "",
             f"**{len(checks) - len(bad)} of {len(checks)}** criteria within tolerance"
             + (f", **{len(problems)}** baseline rows without a result" if problems else "")
             + (f", **{len(invalid)}** invalid runs not compared" if invalid else "") + "."]
    if bad:
        lines += ["", "#### Outside tolerance", "", _table(bad)]
    if problems:
        lines += ["", "#### Baseline rows without a result", ""] + [f"- {p}" for p in problems]
    lines += _invalid_lines(invalid)
    if checks:
        lines += ["", "<details><summary>All checks</summary>", "", _table(checks), "", "</details>"]
    return "\n".join(lines) + "\n"


def junit(checks: list[Check], problems: list[str], invalid: list[dict], path: Path, name: str) -> None:
    """One testcase per criterion and row (classname: the row's coordinates; name: the criterion), a failure
    with the values and the tolerance when outside; a failing testcase per baseline row without a result; a
    skipped testcase per invalid run."""
    suites = ET.Element("testsuites", name="rths compare")
    suite = ET.SubElement(suites, "testsuite", name=name)
    for c in checks:
        case = ET.SubElement(suite, "testcase", classname=", ".join(f"{k}={v}" for k, v in c.coords.items()),
                             name=f"{c.criterion} {TITLES[c.criterion]}", time="0")
        if not c.ok:
            delta = "no value" if c.delta is None else f"Δ = {c.delta:+.4g}"
            failure = ET.SubElement(case, "failure", type="outside tolerance",
                                    message=f"{c.criterion} = {c.value}, baseline {c.baseline}, {delta}, "
                                            f"tolerance ±{c.tolerance:g}")
            failure.text = failure.get("message")
    for p in problems:
        case = ET.SubElement(suite, "testcase", classname="baseline", name=p, time="0")
        ET.SubElement(case, "failure", type="missing result", message=p).text = p
    for r in invalid:
        case = ET.SubElement(suite, "testcase", classname=_coords(r), name="valid run", time="0")
        ET.SubElement(case, "skipped", message=f"invalid run, not compared: {r.get('reason') or 'judged invalid'}")
    cases = suite.findall("testcase")
    counts = {"tests": len(cases), "failures": sum(c.find("failure") is not None for c in cases), "errors": 0,
              "skipped": sum(c.find("skipped") is not None for c in cases), "time": 0}
    for element in (suites, suite):
        element.attrib.update({k: str(v) for k, v in counts.items() if element is suite or k != "skipped"})
    ET.indent(suites)
    ET.ElementTree(suites).write(path, encoding="utf-8", xml_declaration=True)


def _span(text: str) -> tuple[float, float] | None:
    parts = text.strip("[]").split(",")
    try:
        return float(parts[0]), float(parts[-1])
    except ValueError:
        return None


def figure(checks: list[Check]):
    """One panel per criterion: this run against the baseline (ranges of perturbed plants as boxes), the
    diagonal and the criterion's tolerance band; red outside."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 3, figsize=(11, 10))
    for ax, name in zip(axes.flat, NAMES):
        mine = [(c, _span(c.value), _span(c.baseline)) for c in checks if c.criterion == name]
        mine = [(c, v, b) for c, v, b in mine if v and b]
        top = max([v[1] for _, v, _ in mine] + [b[1] for _, _, b in mine] + [0.0]) * 1.08 or 1.0
        tol = max((c.tolerance for c, _, _ in mine), default=0.0)
        ax.plot([-top, top], [-top, top], "k-", lw=0.7)
        if tol:
            ax.fill_between([-top, top], [-top - tol, top - tol], [-top + tol, top + tol], color="0.87", zorder=0,
                            label=f"±{tol:g}")
            ax.legend(loc="upper left", fontsize=7)
        for c, v, b in mine:
            color = "C0" if c.ok else "C3"
            if v[0] == v[1] and b[0] == b[1]:
                ax.plot(b[0], v[0], "o", color=color, ms=4)
            else:
                ax.add_patch(plt.Rectangle((b[0], v[0]), b[1] - b[0] or top / 200, v[1] - v[0] or top / 200,
                                           fill=False, edgecolor=color, lw=1))
        bad = sum(not c.ok for c, _, _ in mine)
        ax.set_title(f"{name}: {TITLES[name]}\n{len(mine) - bad} of {len(mine)} within tolerance", fontsize=8,
                     color="C3" if bad else "black")
        unit = "ms" if name == "J1" else "%"
        ax.set_xlabel(f"baseline ({unit})", fontsize=8)
        ax.set_ylabel(f"this run ({unit})", fontsize=8)
        ax.set_xlim(-0.04 * top, top)  # a margin: values of 0 (J1 is often 0 ms) stay visible
        ax.set_ylim(-0.04 * top, top)
        ax.tick_params(labelsize=7)
    fig.suptitle("rths compare: this run against the baseline, per criterion (red: outside the tolerance; "
                 "boxes: ranges of perturbed plants)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return fig


def plot(checks: list[Check], path: Path) -> None:
    import matplotlib.pyplot as plt
    fig = figure(checks)
    fig.savefig(path, dpi=100)
    plt.close(fig)
