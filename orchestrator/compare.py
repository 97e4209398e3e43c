"""Compare two criteria tables (a sweep's criteria.csv against a baseline) on their shared coordinates.

Tolerances are absolute, in the criterion's unit (ms for J1, percentage points otherwise), on rounded
values; a criterion without one must match exactly. A baseline row whose ``plant`` is ``perturbed`` stands
for a group: the results' perturbed rows with the same other coordinates are compared as a range, and
[min, max] of the results must overlap the baseline group's [min, max] widened by the tolerance.

The output (terminal table, JUnit XML, pull-request summary, plot) is in compare_report.py.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from .benchmark.criteria import NAMES
from .errors import ScenarioError, suggest
from .input_files import read_text
from .yamlio import what_is

NON_COORDINATES = {"status", "valid", "reason"}
MAX_TABLE_BYTES = 64 << 20  # a paper's matrix is a few hundred rows


@dataclass
class Check:
    coords: dict
    criterion: str
    value: str          # "1.23" or "[1.10, 1.31]"
    baseline: str
    delta: float | None
    tolerance: float
    ok: bool


A_TABLE = "a criteria table is the criteria.csv that rths sweep and rths map write (or their folder)"


def read_table(path: Path) -> list[dict]:
    path = Path(path)
    if path.is_dir():
        if not (path / "criteria.csv").is_file():
            raise ScenarioError([f"{path}: {what_is(path)} without criteria.csv, not a sweep folder; {A_TABLE}"])
        path = path / "criteria.csv"
    text = read_text(path, "criteria table", MAX_TABLE_BYTES)
    try:
        rows = list(csv.DictReader(io.StringIO(text, newline="")))
    except csv.Error as e:
        raise ScenarioError([f"{path}: cannot read the criteria table ({e})"]) from None
    if not rows or not any(isinstance(c, str) and c.partition("_")[0] in NAMES for c in rows[0]):
        what = what_is(path)  # a YAML file of rths's own kinds
        raise ScenarioError([f"{path}: this is {what}, not a criteria table; {A_TABLE}" if what else
                             f"{path}: the criteria table has no rows" if not rows else
                             f"{path}: not a criteria table (no J1..J9 columns; has {', '.join(map(str, rows[0]))})"])
    _one_row_per_run(rows, path)
    _numbers_only(rows, path)
    return rows


def _one_row_per_run(rows: list[dict], path: Path) -> None:
    """Every row holds the header's number of values (a truncated row is refused, not compared as empty)
    and its coordinates are not those of an earlier row (which of two values would be compared?)."""
    width, seen, bad = len(rows[0]) - (None in rows[0]), {}, []
    coordinates = [c for c in rows[0] if c is not None and c.partition("_")[0] not in NAMES
                   and c not in NON_COORDINATES]
    for line, row in enumerate(rows, start=2):  # line 1 is the header
        given = sum(v is not None for k, v in row.items() if k is not None) + len(row.get(None) or ())
        key = tuple(row.get(c) for c in coordinates)
        if given != width:
            bad.append(f"{path}: line {line} holds {given} values; the header names {width}")
        elif key in seen:
            bad.append(f"{path}: line {line} repeats the coordinates of line {seen[key]} "
                       f"({', '.join(f'{c}={v}' for c, v in zip(coordinates, key))}): one row per run")
        seen.setdefault(key, line)
    _refuse(bad, path, "such lines")


def _numbers_only(rows: list[dict], path: Path) -> None:
    """The criteria of every row that is compared are finite numbers (or empty: not computed)."""
    criteria = [c for c in rows[0] if c.partition("_")[0] in NAMES]
    bad = []
    for line, row in enumerate(rows, start=2):  # line 1 is the header
        cells = [f"{c} {row[c]!r}" for c in criteria if row[c] not in ("", None) and not _finite(row[c])]
        if cells and usable(row):
            bad.append(f"{path}: line {line} ({_label(row, criteria)}): {', '.join(cells)} "
                       f"{'is not a number' if len(cells) == 1 else 'are not numbers'}")
    _refuse(bad, path, "lines with criteria that are not numbers")


def _refuse(bad: list[str], path: Path, what: str) -> None:
    """The table's bad lines, at most three: two, then how many more of ``what``."""
    if len(bad) > 3:
        bad[2:] = [f"{path}: and {len(bad) - 2} more {what}"]
    if bad:
        raise ScenarioError(bad)


def _label(row: dict, criteria: list[str]) -> str:
    return ", ".join(f"{k}={v}" for k, v in row.items() if k not in criteria and k not in NON_COORDINATES)


def parse_selects(items: list[str]) -> dict[str, str]:
    """['case=4', 'plant=nominal'] as {column: value}."""
    out = {}
    for item in items:
        key, eq, value = (part.strip() for part in item.partition("="))
        if not eq or not key:
            raise ScenarioError([f"--select {item!r}: expected COLUMN=VALUE, e.g. case=4"])
        out[key] = value
    return out


def check_selects(select: dict[str, str], tables: dict[str, list[dict]]) -> None:
    """Every --select names a column of one table at least, and each table with that column has a row with
    that value (else it selects nothing, or silently everything)."""
    problems = []
    for key, value in select.items():
        having = {name: rows for name, rows in tables.items() if key in rows[0]}
        if not having:
            columns = sorted({c for rows in tables.values() for c in rows[0]
                              if c.partition("_")[0] not in NAMES and c not in NON_COORDINATES})
            problems.append(f"--select {key}={value}: neither table has a column {key!r} (they have "
                            f"{', '.join(columns)}){suggest(key, columns)}")
        for name, rows in having.items():
            values = sorted({str(r[key]) for r in rows})
            if value not in values:
                problems.append(f"--select {key}={value}: no row of {name} has {key}={value} (it has "
                                f"{', '.join(values[:8])}{', ...' if len(values) > 8 else ''})")
    if problems:
        raise ScenarioError(problems)


def parse_tolerances(text: str | None) -> dict[str, float]:
    """'J2=0.03,J4=0.35' or 'all=0.15,J1=0'."""
    out: dict[str, float] = {}
    for item in text.split(",") if text else []:
        key, eq, value = item.partition("=")
        key = key.strip()
        if key in out:
            raise ScenarioError([f"--tol {text!r}: {key} is given twice"])
        try:
            if not eq or (key not in NAMES and key != "all"):
                raise ValueError
            out[key] = float(value)
            if not math.isfinite(out[key]) or out[key] < 0:
                raise ValueError
        except ValueError:
            raise ScenarioError([f"--tol {item!r}: expected J1..J9 or all = a non-negative number, "
                                 f"e.g. J2=0.03"]) from None
    return out


def usable(row: dict) -> bool:
    """A row that is a result: the run completed and was not judged invalid (a table without the columns,
    such as a published one, is all results)."""
    return row.get("status", "complete") == "complete" and row.get("valid", "yes") != "no"


def invalid_runs(rows: list[dict]) -> list[dict]:
    """The completed runs judged invalid: listed apart, never compared."""
    return [r for r in rows if r.get("status", "complete") == "complete" and r.get("valid") == "no"]


def _number(text) -> float | None:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _finite(text) -> bool:
    value = _number(text)
    return value is not None and math.isfinite(value)


def compare(results: list[dict], baseline: list[dict], tolerances: dict[str, float], on: str = "estimated",
            select: dict[str, str] | None = None, where: str = "baseline") -> tuple[list[Check], list[str]]:
    """(checks, problems: baseline rows without a match and missing columns). Rows that are not results
    (incomplete, or judged invalid) are never compared: a baseline row left without a result is a problem."""
    suffix = "" if on == "estimated" else "_" + on

    def selected(rows):  # a row without the column is kept: a published table has no configuration
        return [r for r in rows if all(k not in r or str(r[k]) == v for k, v in (select or {}).items())]

    results, baseline = selected(results), selected(baseline)
    if not baseline:
        raise ScenarioError([f"{where}: no baseline rows left after --select"])
    columns = set(baseline[0])
    b_cols = {n: (n + suffix if n + suffix in columns else n) for n in NAMES}
    missing = [c for c in b_cols.values() if c not in columns]
    if missing:
        raise ScenarioError([f"{where}: missing criteria columns {missing}"])
    # the coordinates both tables have (a baseline's notes, such as the paper's row label, are not compared)
    coords = [c for c in baseline[0] if c not in NON_COORDINATES and c not in set(b_cols.values())
              and not any(c.startswith(n + "_") or c == n for n in NAMES) and (not results or c in results[0])]
    checks: list[Check] = []
    problems: list[str] = []
    groups: dict[tuple, list[dict]] = {}
    for b in baseline:
        key = tuple(b[c] for c in coords)
        if b.get("plant") == "perturbed":
            groups.setdefault(key, []).append(b)
            continue
        matches = [r for r in results if tuple(str(r[c]) for c in coords) == key and usable(r)]
        if not matches:
            problems.append("no result for baseline row " + ", ".join(f"{c}={b[c]}" for c in coords))
            continue
        for r in matches:
            for n in NAMES:
                v, ref = _number(r.get(n + suffix)), _number(b[b_cols[n]])
                if ref is None:
                    continue
                tol = tolerances.get(n, tolerances.get("all", 0.0))
                delta = None if v is None else v - ref
                checks.append(Check(dict(zip(coords, key)), n, "–" if v is None else f"{v:g}", f"{ref:g}", delta, tol,
                                    delta is not None and abs(delta) <= tol + 1e-9))
    for key, members in groups.items():
        others = [i for i, c in enumerate(coords) if c != "plant"]
        matches = [r for r in results if all(str(r[coords[i]]) == key[i] for i in others)
                   and r.get("plant") not in ("nominal", "perturbed") and usable(r)]
        label = dict(zip(coords, key))
        if not matches:
            problems.append("no perturbed results for baseline group " + ", ".join(f"{c}={v}" for c, v in label.items()))
            continue
        for n in NAMES:
            refs = [x for x in (_number(b[b_cols[n]]) for b in members) if x is not None]
            vals = [x for x in (_number(r.get(n + suffix)) for r in matches) if x is not None]
            if not refs:
                continue
            tol = tolerances.get(n, tolerances.get("all", 0.0))
            lo, hi = min(refs) - tol, max(refs) + tol
            ok = bool(vals) and min(vals) <= hi + 1e-9 and max(vals) >= lo - 1e-9
            gap = 0.0 if ok or not vals else (min(vals) - hi if min(vals) > hi else max(vals) - lo)
            checks.append(Check(label, n, f"[{min(vals):g}, {max(vals):g}]" if vals else "–",
                                f"[{min(refs):g}, {max(refs):g}]", gap, tol, ok))
    return checks, problems
