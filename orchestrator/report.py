"""A run's report, twice from the same content: report.md (read in a Git host) and report.html (one
self-contained file: the figures embedded as base64 PNG, no external resource, opens in any browser).

The content is a list of blocks: ("heading", text), ("text", text), ("table", header, rows), ("figure", png)
and ("code", text); each renderer turns them into its format.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from .tables import markdown_table


def _status_blocks(run: dict) -> list[tuple]:
    validity = run.get("validity") or {}
    blocks = [("text", run["scenario"].get("description") or "(the scenario has no description)"),
              ("text", f"Status: {run['status']}" + (f" — {run['reason']}" if run["reason"] else "")),
              ("text", "Valid: yes" if validity.get("valid") else "Valid: NO — these numbers are not a result")]
    blocks += [("text", f"Failed: {line}") for line in validity.get("failed", [])]
    return blocks + [("text", f"Rule: {validity.get('rule', '')}."),
                     ("text", f"{run['completed_points']} of {run['points']} communication points at "
                              f"τ = {run['tau']} s (t = 0 to {(run['points'] - 1) * run['tau']:g} s).")]


def _provenance_blocks(run: dict) -> list[tuple]:
    prov = run["scenario"].get("provenance") or {}
    blocks = []
    if "benchmark" in prov:
        plant = prov["perturbation"]
        plant = plant if isinstance(plant, str) else "perturbed, " + ", ".join(f"{k} = {v:.6g}" for k, v in plant.items())
        blocks += [("text", "Benchmark: " + ", ".join(f"{k} = {v}" for k, v in prov["benchmark"].items())),
                   ("text", f"Plant: {plant}")]
    if "ssp" in prov:
        blocks.append(("text", f"System: the SSP package {prov['ssp']}"))
    return blocks


def _criteria_blocks(criteria: dict | None) -> list[tuple]:
    from .benchmark import criteria as j_criteria, tracking
    blocks = []
    if criteria and "measured" in criteria:
        blocks += [("heading", "Criteria (J1 in ms, J2–J9 in %)"), ("table", *j_criteria.rows(criteria))]
    if criteria and "tracking" in criteria:
        blocks += [("heading", "Peak tracking errors"), ("table", *tracking.rows(criteria["tracking"]))]
    return blocks


def _settings_blocks(run: dict) -> list[tuple]:
    blocks = []
    if run.get("interlocks"):
        rows = [[i["signal"], f"{i['limit']:g}" + (f" for {i['for']:g} s" if i.get("for") else ""), i["action"],
                 i.get("label", ""), i["count"], "–" if i["first_time"] is None else f"{i['first_time']:.4f}"]
                for i in run["interlocks"]]
        blocks += [("heading", "Interlocks"), ("table", ["signal", "limit", "action", "guards", "points reached",
                                                         "first at (s)"], rows)]
    if run.get("safe_stop"):
        from .safe_stop import summary
        blocks += [("heading", "Safe stop"), ("text", summary(run["safe_stop"]) + ".")]
    blocks += _messages_blocks(run.get("fmu_warnings") or {})
    rows = [[c["from"], c["to"], c["coupling"] + (f" (order {c['order']})" if c["order"] else "")]
            for c in run["coupling"]]
    if rows:  # a single FMU without connections has no coupling to show
        blocks += [("heading", "Coupling"), ("table", ["from", "to", "coupling"], rows)]
    blocks += [("heading", "FMUs"), ("table", ["name", "GUID", "sha256"],
                                     [[n, f["guid"], f["sha256"][:16] + "…"] for n, f in run["fmus"].items()])]
    packages = ", ".join(f"{k} {v}" for k, v in run["packages"].items() if v)
    blocks += [("heading", "Provenance"), ("text", f"Python {run['python']} on {run['platform']}; {packages}."),
               ("text", f"Time histories: {run['timeseries']} ({_every(run['log_every'])}). Computing time: "
                        + ", ".join(_timing(k, v) for k, v in run["timings"].items() if isinstance(v, (int, float)))
                        + ".")]
    return blocks


def _every(n: int) -> str:
    return "every communication point" if n == 1 else f"every {n}th communication point"


def _timing(key: str, value: float) -> str:
    """setup_s 0.12 -> "setup 0.12 s", peak_rss_mib 187 -> "peak_rss 187 MiB" (the unit is the key's suffix)."""
    for suffix, unit in (("_s", "s"), ("_mib", "MiB")):
        if key.endswith(suffix):
            return f"{key.removesuffix(suffix)} {value:.3g} {unit}"
    return f"{key} {value:.3g}"


def _messages_blocks(reported: dict) -> list[tuple]:
    """What the FMUs logged with status Warning or worse, and their fmi2Warning returns (fmu.reported)."""
    rows = [[name, ", ".join(f"{n} {status}" for status, n in e.get("logged", {}).items()) or "–", e.get("count", 0),
             (e.get("logged_last") or [e.get("last", "")])[-1]] for name, e in reported.items()]
    return [("heading", "FMU messages"), ("table", ["FMU", "logged", "fmi2Warning returns", "last"], rows)] \
        if rows else []


def blocks(run: dict, criteria: dict | None) -> list[tuple]:
    import json

    import yaml
    plain = json.loads(json.dumps(run["scenario"], default=str))  # numpy numbers and paths as YAML can write them
    scenario = yaml.safe_dump(plain, sort_keys=False, allow_unicode=True, width=110)
    return ([("title", "Run report"), *_status_blocks(run), *_provenance_blocks(run), *_criteria_blocks(criteria),
             *(("figure", png) for png in run["plots"]), *_settings_blocks(run),
             ("heading", "Validity checks"),
             ("table", ["check", "ok", "detail"], [[c["check"], "yes" if c["ok"] else "NO", c["detail"]]
                                                    for c in (run.get("validity") or {}).get("checks", [])]),
             ("heading", "Scenario (as run)"), ("code", scenario)])


MARKDOWN = {
    "title": lambda text: f"# {text}",
    "heading": lambda text: f"## {text}",
    "text": lambda text: text,
    "table": markdown_table,
    "figure": lambda png: f"![{png}]({png})",
    "code": lambda text: f"```yaml\n{text}```",
}


def to_markdown(content: list[tuple]) -> str:
    return "\n\n".join(MARKDOWN[kind](*args) for kind, *args in content) + "\n"


STYLE = """body{font:15px/1.45 system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{margin-bottom:.2em}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:13px}td,th{border:1px solid #ccc;padding:3px 8px}
th{background:#f3f3f3}td:not(:first-child){font-variant-numeric:tabular-nums}
img{max-width:100%;border:1px solid #eee;margin:.5em 0}pre{background:#f7f7f7;padding:1em;overflow:auto;font-size:12px}
.ok{background:#e3f4e1;border-left:5px solid #2e8b3a;padding:.4em .8em}
.bad{background:#fbe4e4;border-left:5px solid #c0392b;padding:.4em .8em}"""


def _html_table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>"
                   for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _html_text(text: str) -> str:
    css = ("bad" if text.startswith(("Valid: NO", "Failed", "Status: incomplete")) else
           "ok" if text.startswith(("Valid: yes", "Status: complete")) else "")
    return f'<p class="{css}">{html.escape(text)}</p>' if css else f"<p>{html.escape(text)}</p>"


def _html_figure(png: str, folder: Path) -> str:
    data = base64.b64encode((folder / png).read_bytes()).decode("ascii")
    return f'<figure><img alt="{html.escape(png)}" src="data:image/png;base64,{data}"></figure>'


HTML = {
    "title": lambda text: f"<h1>{html.escape(text)}</h1>",
    "heading": lambda text: f"<h2>{html.escape(text)}</h2>",
    "text": _html_text,
    "table": _html_table,
    "code": lambda text: f"<details><summary>the resolved scenario (YAML)</summary><pre>{html.escape(text)}</pre></details>",
}


def to_html(content: list[tuple], folder: Path) -> str:
    """One file: the figures read from ``folder`` and embedded, the style inline, nothing loaded from elsewhere."""
    body = "\n".join(_html_figure(args[0], folder) if kind == "figure" else HTML[kind](*args) for kind, *args in content)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>rths run report</title>"
            f"<style>{STYLE}</style></head><body>\n{body}\n</body></html>\n")


def write(folder: Path, run: dict, criteria: dict | None) -> list[str]:
    """report.md and report.html in the run folder; returns their names."""
    content = blocks(run, criteria)
    (folder / "report.md").write_text(to_markdown(content))
    (folder / "report.html").write_text(to_html(content, folder))
    return ["report.md", "report.html"]
