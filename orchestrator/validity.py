"""Is a run a result? Every run gets a verdict (run.json, report, sweep table, compare) with the rule behind it.

A run can finish "complete" and still mean nothing: a diverging loop that the benchmark's force clip keeps
bounded runs to the end. The default rule, judged from what the run produced:

- the run completed, and no abort interlock tripped;
- every logged signal is finite;
- no FMU logged a message with status fmi2Error or fmi2Fatal (or in a category named error), even where the
  call it logged in returned fmi2OK: the FMU said its result is wrong (a resource file it could not open), and
  a call's OK status does not make that untrue. Logged warnings are counted and shown, not rules;
- every tracking pair (response, desired) tracks: peak |response - desired| < peak |desired| (or below the
  pair's floor, e.g. the sensor noise, where one is given). The pairs are the scenario's
  ``evaluation.tracking`` and ``evaluation.validity.tracking`` (which gives a floor);
- a saturation the run goes through (``evaluation.validity.saturations``: a warn interlock on that signal at
  that limit or above counts the saturated points, e.g. the benchmark's actuator force clip) was reached at
  fewer than 1 % of the communication points. Other warn interlocks are alarms, not rules.

The benchmark's expansion writes its pair and its clip into ``evaluation.validity``
(orchestrator/benchmark/validity.py). The signals are read in chunks (orchestrator/chunked.py): no temporary
grows with the run.
"""

from __future__ import annotations

from . import chunked

WARN_SHARE = 0.01
RULE = ("valid = the run completed, no abort interlock tripped, every logged signal finite, no FMU logged an error, "
        "in every tracking pair peak |response - desired| < peak |desired| (or under its noise floor), and a "
        "saturation (e.g. the benchmark's force clip) reached at under 1 % of the communication points")


def tracking_pairs(evaluation: dict) -> dict[str, tuple]:
    """label -> (response, desired, floor): the scenario's tracking pairs and those of evaluation.validity."""
    pairs = {label: (*pair, 0.0) for label, pair in (evaluation.get("tracking") or {}).items()}
    for label, pair in ((evaluation.get("validity") or {}).get("tracking") or {}).items():
        pairs[label] = (pair["response"], pair["desired"], float(pair.get("floor", 0.0)))
    return pairs


def saturations(evaluation: dict, interlocks: list[dict]) -> list[dict]:
    """The warn interlocks that count a saturation of evaluation.validity.saturations (at its limit or above:
    a lower one is a user's alarm)."""
    counted = (evaluation.get("validity") or {}).get("saturations") or []
    return [il for il in interlocks if il["action"] == "warn"
            and any(il["signal"] == s["signal"] and il["limit"] >= s["limit"] for s in counted)]


def _check(name: str, ok: bool, detail: str) -> dict:
    return {"check": name, "ok": bool(ok), "detail": detail}


def _interlock_checks(interlocks: list[dict], saturated: list[dict], points: int) -> list[dict]:
    checks = [_check(f"abort interlock {il['signal']}", il["count"] == 0, "not tripped" if il["count"] == 0 else
                     f"tripped at t = {il['first_time']:.4f} s (|value| {abs(il['first_value']):.4g}, "
                     f"limit {il['limit']:g})") for il in interlocks if il["action"] == "abort"]
    for il in saturated:
        share = il["count"] / max(points, 1)
        checks.append(_check(f"saturation {il['signal']}", share < WARN_SHARE,
                             f"limit {il['limit']:g} reached at {il['count']} of {points} points "
                             f"({100 * share:.2f} %, must stay under {100 * WARN_SHARE:g} %)"))
    return checks


def _tracking_checks(signals: dict, pairs: dict[str, tuple]) -> list[dict]:
    checks = []
    for label, (response, desired, floor) in pairs.items():
        if response not in signals or desired not in signals or not len(signals[desired]):
            continue  # an optional signal the FMUs do not have
        n = len(signals[desired])
        peak_error = chunked.peak(chunked.difference(signals[response], signals[desired]), n)
        peak_desired = chunked.peak(chunked.column(signals[desired]), n)
        checks.append(_check(f"tracking {label}", peak_error < max(peak_desired, floor),
                             f"peak |{response} - {desired}| = {peak_error:.4g} against peak |{desired}| = "
                             f"{peak_desired:.4g}" + (f" (floor {floor:g})" if floor else "")))
    return checks


def _fmu_errors_check(reported: dict) -> dict:
    """No FMU logged an error (fmu.reported: counts by status, the last messages)."""
    errors = {name: sum(e.get("logged", {}).get(s, 0) for s in ("Error", "Fatal")) for name, e in reported.items()}
    lines = [f"FMU '{name}' logged {n} error{'s' if n > 1 else ''} (last: {reported[name]['last_error']})"
             for name, n in errors.items() if n]
    return _check("FMU errors", not lines, "; ".join(lines) or "none logged")


def verdict(result, evaluation: dict) -> dict:
    """{valid, rule, failed: [one line per failed check], checks: [{check, ok, detail}]}."""
    checks = [_check("completed", result.status == "complete", result.reason or "the run reached its stop time")]
    checks += _interlock_checks(result.interlocks, saturations(evaluation, result.interlocks), result.completed_points)
    bad = [name for name, values in result.signals.items() if not chunked.all_finite(values)]
    checks.append(_check("finite signals", not bad, "all finite" if not bad else "non-finite: " + ", ".join(bad)))
    checks.append(_fmu_errors_check(result.warnings))
    checks += _tracking_checks(result.signals, tracking_pairs(evaluation))
    failed = [f"{c['check']}: {c['detail']}" for c in checks if not c["ok"]]
    return {"valid": not failed, "rule": RULE, "failed": failed, "checks": checks}
