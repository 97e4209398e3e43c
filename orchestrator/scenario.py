"""Scenario YAML: read (``yamlio``), override (--set), expand the benchmark layer, check every key against the
schema (``schema``), check what refers to what (``sections``), then the FMUs themselves (``check``).

Every problem is reported on one line naming the file and the key; all problems are collected before the
run is refused. The reference of every key is docs/reference/scenario.md, generated from the schema.
"""

from __future__ import annotations

import copy
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmus.model import TAU

from . import excitation as exc, log_ring, sections
from .benchmark.expand import BenchmarkError, expand
from .benchmark.reference import mismatch as reference_mismatch
from .benchmark.safety import apply as safe_defaults
from .benchmark.schema import BENCHMARK
from .check import check_system, variables_of
from .errors import ScenarioError, suggest
from .master import System, Wiring, WiringError, load_fmus
from .progress import steps_per_tau
from .safe_stop import problems as ramp_problems
from .schema import SCENARIO, upgrade
from .yamlio import apply_set, kind_changes_first, merge, parse, read_yaml

__all__ = ["Scenario", "ScenarioError", "load", "resolve", "read_yaml", "apply_set", "suggest", "TAU"]
MAX_STEPS = 1 << 31  # about six days at the benchmark's tau; more is a mistake in stop_time or tau


@dataclass
class Scenario:
    path: Path | None
    data: dict          # the fully resolved scenario (what run.json stores)
    system: System
    evaluation: dict
    output: dict
    wiring: Wiring | None = None  # the wiring the loader built (and checked) for this system: reuse it


def _final_tau(data: dict, sets) -> float:
    """tau after the overrides (the benchmark layer needs it before they are applied)."""
    tau = data.get("tau", TAU)
    for s in sets:
        key, _, value = s.partition("=")
        if key == "tau":
            tau = parse(value, "--set tau")
    return tau if isinstance(tau, (int, float)) and not isinstance(tau, bool) and tau > 0 else TAU


def resolve(data: dict, sets=(), path=None) -> dict:
    """Apply overrides and the benchmark layer; return the explicit scenario (its types still unchecked)."""
    label = str(path) if path else "<scenario>"
    data = copy.deepcopy(data)
    sets = kind_changes_first(sets)
    for s in sets:
        if s.startswith("benchmark."):
            apply_set(data, s)
    spec = data.get("benchmark")
    if "benchmark" in data:
        problems: list[str] = []
        BENCHMARK.check(data["benchmark"], "benchmark", problems)
        if problems:
            raise ScenarioError([f"{label}: {p}" for p in problems])
        try:
            expanded = expand(data["benchmark"], tau=_final_tau(data, sets), base_dir=path.parent if path else None)
        except BenchmarkError as e:
            raise ScenarioError([f"{label}: {e}"]) from None
        own = {k: v for k, v in data.items() if k != "benchmark"}
        # an FMU entry naming its own model or file replaces the expanded one (a drop-in plant has its own
        # parameters); any other entry is merged into it
        own_fmus = own.get("fmus") if isinstance(own.get("fmus"), dict) else {}
        for name, entry in own_fmus.items():
            if isinstance(entry, dict) and {"model", "fmu"} & set(entry):
                expanded["fmus"].pop(name, None)
        data = merge(expanded, own)
        if _well_typed(data):  # else load lists every problem, this layer reads nothing of the user's part
            data["provenance"] = expanded["provenance"]
            data["provenance"]["reference"].update(reference_mismatch(data))  # a drop-in plant: which reference
    for s in sets:
        if not s.startswith("benchmark."):
            apply_set(data, s)
    if spec is not None and _well_typed(data):  # after every override: a plant swapped with --set is a drop-in too
        _written_groups_win(data, expanded["fmus"], own, sets)
        data = safe_defaults(data, spec, path.parent if path else None)
    return data


def _written_groups_win(data: dict, generated: dict, own: dict, sets) -> None:
    """A key the user wrote in a values group (file or --set) beats the benchmark expansion's own parameter of
    that name for each FMU that takes the group; the user's own fmus.X.parameters still beat the group. So
    nothing the user wrote is dropped for a value they did not write."""
    written: dict[str, set] = {g: set(v) for g, v in (own.get("values") or {}).items() if isinstance(v, dict)}
    own_parameters: dict[str, set] = {name: set(e["parameters"]) for name, e in (own.get("fmus") or {}).items()
                                      if isinstance(e, dict) and isinstance(e.get("parameters"), dict)}
    for s in sets:
        keys = s.partition("=")[0].split(".")
        if len(keys) == 3 and keys[0] == "values":
            written.setdefault(keys[1], set()).add(keys[2])
        elif len(keys) == 4 and keys[0] == "fmus" and keys[2] == "parameters":
            own_parameters.setdefault(keys[1], set()).add(keys[3])
    for name, entry in generated.items():
        merged = (data.get("fmus") or {}).get(name)
        if not isinstance(merged, dict) or not isinstance(merged.get("parameters"), dict):
            continue
        use = merged.get("use")
        groups = [g for g in use if isinstance(g, str)] if isinstance(use, list) else []
        for key in set(entry.get("parameters") or {}) - own_parameters.get(name, set()):
            if any(key in written.get(g, ()) for g in groups):
                merged["parameters"].pop(key, None)


def _well_typed(data: dict) -> bool:
    """The whole document's types are right, so the benchmark layer may read the user's part of it (an
    ``fmus:`` given as a list is load's problem to report, not a crash here). A missing required key is not
    a problem yet: the layer completes some (the safe stop's command of a drop-in plant)."""
    problems: list[str] = []
    SCENARIO.check(data, "", problems)
    return all(p.endswith(": missing: this key is required") for p in problems)


def _grid(tau: float, stop_time, durations: dict, quiet: bool, problems: list[str]) -> tuple[float, float, int]:
    """(tau, stop_time, number of communication points); stop_time on the step grid. quiet: tau, stop_time
    or an excitation that would have given the duration has a problem of its own."""
    if quiet or (stop_time is None and not durations):
        if not quiet:
            problems.append("stop_time: no excitation gives a duration: set stop_time")
        return tau, tau, 2
    if stop_time is None:  # the excitations' natural end, rounded down to the grid
        stop_time = max(durations.values())
        if stop_time / tau <= MAX_STEPS:
            return tau, stop_time, int(math.floor(stop_time / tau + 1e-9)) + 1
        problems.append(f"stop_time: the longest excitation's duration {stop_time:g} s at tau = {tau:g} s is "
                        f"{stop_time / tau:.3g} steps, more than {MAX_STEPS:.3g}: set stop_time")
        return tau, tau, 2
    steps = stop_time / tau
    if steps < 1 - 1e-9:
        problems.append(f"stop_time: expected at least one step ({tau!r} s), got {stop_time!r}")
    elif steps > MAX_STEPS:
        problems.append(f"stop_time: {stop_time:g} s at tau = {tau:g} s is {steps:.3g} steps, more than "
                        f"{MAX_STEPS:.3g}: shorten stop_time or lengthen tau")
    elif abs(steps - round(steps)) > 1e-6:
        below, above = math.floor(steps) * tau, math.ceil(steps) * tau
        problems.append(f"stop_time: {stop_time!r} s is not a multiple of tau ({tau!r} s): the nearest are "
                        f"{below!r} and {above!r}")
    return tau, stop_time, (round(steps) + 1 if 1 <= steps <= MAX_STEPS else 2)


def _sub_steps(data: dict, options: dict, n_points: int, tau: float) -> list[str]:
    """An FMU stepped N times per tau (``rate``, or a ``step`` of tau / N) makes n_points N steps: a sane count."""
    problems = []
    for name, entry in (data.get("fmus") or {}).items():
        per_tau = steps_per_tau(entry.get("rate", 1), options.get("steps", {}).get(name), tau)
        if n_points * per_tau > MAX_STEPS:
            problems.append(f"fmus.{name}: {per_tau:.3g} steps per tau over {n_points:,} communication points "
                            f"is {n_points * per_tau:.3g} FMU steps, more than {MAX_STEPS:.3g}")
    return problems


def _memory_limit() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def _sizes(exc_params: dict, n_points: int, tau: float) -> list[str]:
    """Excitations that could not be computed: one line each with the figures, before anything is allocated.
    An excitation is made chunk by chunk as the run goes (``excitation_window.py``); what one computes
    internally at its own rate must be a sane count, and what it holds for the run must fit in memory."""
    stop, problems, held = (n_points - 1) * tau, [], 0.0
    for name, (kind, params) in exc_params.items():
        samples = exc.KINDS[kind].samples(params, stop, tau) if exc.KINDS[kind].samples else 0
        if samples > MAX_STEPS:
            problems.append(f"excitations.{name}: the {kind} computes {samples:,.3g} samples over {stop:g} s, more "
                            f"than {MAX_STEPS:.3g}: check its rate or sample time")
        held += 8.0 * 12 * samples * exc.KINDS[kind].holds_samples  # a spline's coefficients, and while it is built
        top = exc.KINDS[kind].top_frequency(params, stop) if exc.KINDS[kind].top_frequency else 0.0
        if top > 0.5 / tau:
            problems.append(f"excitations.{name}: the {kind} reaches {top:.4g} Hz within {stop:g} s, above the "
                            f"Nyquist frequency of tau ({0.5 / tau:g} Hz): the steps could not represent it")
    limit = _memory_limit() - log_ring.RING_MAX_BYTES
    if not problems and held > limit:
        problems.append(f"stop_time {stop:g} s: the excitations would hold {held / 2**30:,.3g} GiB of memory for "
                        f"the run, more than the limit of {limit / 2**30:,.3g} GiB (half this machine's memory, "
                        f"less the log's ring)")
    return problems


def _build(exc_params: dict, tau: float, n_points: int) -> tuple[dict, list[str]]:
    """Every excitation's signals (``excitation.Signal``); one problem per excitation whose parameters it refuses
    or whose values are not finite (checked when it is built: by its bounds, else by a pass over the run)."""
    out, problems = {}, []
    for name, (kind, params) in exc_params.items():
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")  # a problem is reported below as one line, not as a warning
                source = exc.build(kind, params, tau, n_points)
                bad = exc.first_non_finite(source)
        except exc.ExcitationError as e:
            problems.append(f"excitations.{name}: {e}")
            continue
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:  # parameters scipy cannot compute with
            problems.append(f"excitations.{name}: the {kind} cannot be computed with these parameters "
                            f"({type(e).__name__}: {e})")
            continue
        if bad:
            channel, first = bad
            problems.append(f"excitations.{name}{'.' + channel if channel else ''}: the {kind} is not finite "
                            f"from t = {first * tau:g} s (check its parameters)")
            continue
        out.update({f"{name}.{c}" if c else name: exc.Signal(source, c) for c in source.channels})
    return out, problems


def load(source: Path | str | dict, sets=(), builtin_fmu=None) -> Scenario:
    """Load and validate a scenario file (or mapping); every problem is listed before anything runs."""
    path = None if isinstance(source, dict) else Path(source)
    label = str(path) if path else "<scenario>"
    raw = upgrade(copy.deepcopy(source), label) if isinstance(source, dict) else read_yaml(path)
    data = resolve(raw, sets, path)
    problems: list[str] = []
    SCENARIO.check(data, "", problems)
    ctx = sections.Context(data, path.parent if path else Path.cwd(), problems)
    bad = ctx.bad

    def refuse(lines):
        raise ScenarioError([f"{label}: {p}" for p in lines])

    fmu_files = sections.fmus(ctx, builtin_fmu)
    exc_params, durations = sections.excitations(ctx)
    quiet = bool({"tau", "stop_time", "excitations"} & bad) or len(exc_params) < len(ctx.names("excitations"))
    tau, stop_time, n_points = _grid(ctx.section("tau", TAU), ctx.section("stop_time", None), durations, quiet,
                                     problems)
    connections = sections.connections(ctx)
    signals, optional, evaluation = sections.log_and_evaluation(ctx)
    interlocks = sections.interlocks(ctx)
    options = dict(sections.system_options(ctx, tau), safe_stop=sections.safe_stop(ctx))
    output = {"folder": "runs/latest", "format": "parquet", "precision": "float64", "plots": True,
              **ctx.section("output", {}), "monitor": sections.monitor(ctx)}
    every = ctx.section("log", {}).get("every", 1)
    if problems:
        refuse(problems)
    sections.array_shapes(ctx, fmu_files, variables_of)
    problems += _sizes(exc_params, n_points, tau) + _sub_steps(ctx.data, options, n_points, tau)
    if every > max(n_points - 1, 1):
        problems.append(f"log.every: {every:g} steps is longer than the run ({n_points - 1:,} steps of tau): the log "
                        f"would hold its first point only")
    if problems:
        refuse(problems)
    signals += [x for x in optional if x.partition(".")[0] in fmu_files
                and x.partition(".")[2] in variables_of(fmu_files[x.partition(".")[0]][0])]
    signals = list(dict.fromkeys(signals))  # each logged once, in the order first named

    def present(ref):
        fmu, _, var = ref.partition(".")
        return var in variables_of(fmu_files[fmu][0])

    # an optional interlock watches a diagnostic where the FMU has it (a drop-in plant may not)
    interlocks = [il for il, opt in interlocks if not opt or (present(il.signal) and (il.minus is None or
                                                                                     present(il.minus)))]
    excitations, exc_problems = _build(exc_params, tau, n_points)
    if exc_problems:
        refuse(exc_problems)
    data = dict(data, tau=tau, stop_time=stop_time)
    rates = {n: e["rate"] for n, e in data["fmus"].items() if e.get("rate", 1) > 1}
    system = System(fmus=fmu_files, excitations=excitations, connections=connections, log=signals, tau=tau,
                    n_points=n_points, log_every=1, rates=rates, interlocks=interlocks, **options)
    fmu_problems = check_system(system)  # every FMU against what the scenario asks of it, before anything runs
    if fmu_problems:
        refuse(fmu_problems)
    try:  # loops, doubly driven inputs, couplings the ends cannot do: before anything runs or is written
        wiring = Wiring(system, load_fmus(system))
    except WiringError as e:
        refuse(e.problems or [str(e)])
    unsafe = ramp_problems(system, wiring.fmus, MAX_STEPS, _memory_limit())  # the ramp after a stop must be possible
    if unsafe:
        refuse(unsafe)
    return Scenario(path=path, data=data, system=system, evaluation=evaluation, output=dict(output, every=every),
                    wiring=wiring)
