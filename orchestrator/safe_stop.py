"""The safe stop: after the loop stopped, the plant keeps running for a while before it is terminated.

A hybrid test on a real rig must not end with the actuator left wherever the last command put it. With
``safe_stop: {command: FMU.input, ramp: zero | hold, time: T}`` in a scenario, every stop (a signal, lost real
time, an operator's Stop, an abort interlock, a non-finite value, an FMU error elsewhere) is followed by a ramp:
the master steps that one FMU alone for T seconds at its step (tau, or tau / rate), its command input ramped
linearly from the last value it stepped with to zero (``zero``), or held at it (``hold``), paced to the clock
when the run was; then the usual sequence goes on (terminate, write the results). The ramp is skipped when the
run completed or was ended by an FMU (fmi2Terminated), and when the command's own FMU failed (an FMU that
returned fmi2Error may only be freed). The ramp's steps are logged (the command and the FMU's logged signals)
and returned for run.json and ``safe_stop.csv``.

Which input is the plant's command is the scenario's word (the benchmark layer sets it for a drop-in plant,
``benchmark/safety.py``): the master knows no model.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from . import drivers
from .fmu import get_value, set_value

RAMPS = ("zero", "hold", "none")


@dataclass
class SafeStop:
    command: str            # "fmu.input"
    ramp: str = "zero"      # zero | hold | none
    time: float = 0.5       # s


def problems(system, fmus: dict, max_steps: int, memory_bytes: int) -> list[str]:
    """'safe_stop.command: ...' lines: the command must be a Real input of an FMU without a step of its own;
    'safe_stop.time: ...': the ramp is a run of that FMU, held to the run's own bounds (steps, memory)."""
    config = system.safe_stop
    if config is None or config.ramp == "none":
        return []
    name = config.command.partition(".")[0]
    steps = config.time / (system.tau / system.rates.get(name, 1))
    logged = 2 + sum(ref.startswith(name + ".") for ref in system.log)  # time, command, the FMU's logged signals
    if steps > max_steps:
        return [f"safe_stop.time: {config.time:g} s is {steps:.3g} steps of '{name}', more than {max_steps:.3g}: "
                f"shorten the ramp"]
    if 8.0 * (steps + 1) * logged > memory_bytes:
        return [f"safe_stop.time: {config.time:g} s is {steps:,.0f} steps of '{name}', whose log would need "
                f"{8.0 * (steps + 1) * logged / 2**30:,.3g} GiB, more than {memory_bytes / 2**30:,.3g} GiB: shorten the ramp"]
    variable = config.command.partition(".")[2]
    var = fmus[name].variables.get(variable) if name in fmus else None
    if var is None or var.causality != "input" or var.type not in ("Real", "Float64"):
        return [f"safe_stop.command: '{config.command}' is not a Real input of FMU '{name}'"]
    if abs(system.steps.get(name, system.tau) - system.tau) > 1e-12:
        return [f"safe_stop.command: the ramp steps '{name}' at tau (or tau / rate); it has its own step"]
    return []


def _command_op(wiring, ref: str) -> int | None:
    return next((j for j, r in enumerate(wiring.order) if r["target"] == ref), None)


def _last_applied(wiring, loop_args, j: int, k: int, before_point: bool) -> float:
    """The command the plant last stepped with: the value set last (``before_point``: the stop came before
    point k set it, or the plant stepped with it), else point k - 1's, from the log where its source is logged
    (a command that tripped an interlock at k never reaches the plant)."""
    r, ring, every = wiring.order[j], loop_args.log, loop_args.every
    column = list(wiring.log_table).index(r["source"]) if r["source"] in wiring.log_table else None
    if before_point or k == 0 or column is None or (k - 1) % every:  # point k - 1 not logged: the value set last
        return float(loop_args.previous[j])
    return float(ring[((k - 1) // every) % len(ring), column]) * r["scale"] + r["offset"]  # the log ring's row


def applies(kind: int, failed_fmu: int, plant: int) -> bool:
    """A ramp follows every stop but a complete run, one an FMU ended, and a failure of the plant itself."""
    return kind not in (drivers.DONE, drivers.TERMINATED) and not (kind == drivers.FMI_ERROR and failed_fmu == plant)


def law(c0: float, ramp: str, elapsed: np.ndarray, duration: float) -> np.ndarray:
    """The command at ``elapsed`` seconds into the ramp."""
    return np.full_like(elapsed, c0) if ramp == "hold" else c0 * np.clip(1.0 - elapsed / duration, 0.0, 1.0) + 0.0


def ramp(system, wiring, loop_args, outcome: np.ndarray, paced: bool) -> dict | None:
    """Step the command's FMU alone through the ramp; the record for run.json (with the logged ``signals``)."""
    config = system.safe_stop
    if config is None or config.ramp == "none":
        return None
    name, _, variable = config.command.partition(".")
    plant, fmu = wiring.index[name], wiring.fmus[name]
    kind, k, failed = int(outcome[1]), int(outcome[0]), int(outcome[2])
    if not applies(kind, failed, plant):
        return None if kind in (drivers.DONE, drivers.TERMINATED) else \
            {"command": config.command, "skipped": f"FMU '{name}' itself failed: it is not stepped again"}
    # a failure in the step phase of another FMU comes after the plant stepped (FMUs step in index order, the
    # multi-rate group after the others)
    in_step = kind == drivers.FMI_ERROR and outcome[3] == -1
    if in_step and wiring.fast[plant] == 1 and wiring.fast[failed] == 1:
        return {"command": config.command, "skipped": f"FMU '{list(wiring.fmus)[failed]}' failed within a "
                f"multi-rate step: the time of '{name}' is not known"}
    stepped = in_step and wiring.fast[plant] == 0 and (failed > plant or wiring.fast[failed] == 1)
    h = system.tau / system.rates.get(name, 1)
    start = (k + stepped) * system.tau
    j = _command_op(wiring, config.command)
    var = fmu.variable(variable)
    c0 = _last_applied(wiring, loop_args, j, k, kind == drivers.STOPPED or stepped) if j is not None \
        else get_value(fmu, var)
    derivatives = int(loop_args.poly[j, 3]) if j is not None else 0  # what the loop set with the command
    steps = max(1, round(config.time / h))
    commands = law(c0, config.ramp, np.arange(steps + 1) * h, steps * h)
    slope = 0.0 if config.ramp == "hold" else -c0 / (steps * h)
    logged = [ref for ref, (f, _, _) in wiring.log_table.items() if f == plant]
    logged_vars = [fmu.variable(ref.partition(".")[2]) for ref in logged]  # looked up once, not at every step
    rows = np.full((steps + 1, len(logged)), np.nan)
    record = {"command": config.command, "ramp": config.ramp, "time": steps * h, "from_time": start,
              "from_value": c0, "steps": steps, "paced": paced}
    began = _time.perf_counter()
    for i in range(steps + 1):
        try:
            set_value(fmu, var, float(commands[i]))
            if derivatives:  # the input between the points: the ramp's own slope, not the loop's last one
                fmu.slave.setRealInputDerivatives([var.valueReference], [1], [slope if i < steps else 0.0])
            if derivatives > 1 and i == 0:
                fmu.slave.setRealInputDerivatives([var.valueReference], [2], [0.0])
            rows[i] = [get_value(fmu, v) for v in logged_vars]
            if i < steps:
                if paced:
                    _wait_until(began + (i + 1) * h)
                fmu.slave.doStep(start + i * h, h)
        except Exception:
            record.update(failed=f"FMU '{name}' failed at t = {start + i * h:.6f} s of the ramp: {fmu.last_error()}",
                          steps=i)
            commands, rows = commands[:i + 1], rows[:i + 1]
            break
    record["signals"] = {"time": start + np.arange(len(commands)) * h, config.command: commands,
                         **{ref: rows[:, m] for m, ref in enumerate(logged) if ref != config.command}}
    return record


def _wait_until(deadline: float) -> None:
    """Sleep while the deadline is far, then spin (a real-time ramp keeps the step's pace)."""
    while (left := deadline - _time.perf_counter()) > 0:
        if left > 2e-3:
            _time.sleep(left - 1e-3)


def summary(record: dict | None) -> str:
    """One line for the run's output."""
    if not record:
        return ""
    if "skipped" in record:
        return f"safe stop skipped: {record['skipped']}"
    to = "0" if record["ramp"] == "zero" else f"{record['from_value']:.6g} (held)"
    line = (f"safe stop: {record['command']} from {record['from_value']:.6g} to {to} over {record['time']:g} s "
            f"(t = {record['from_time']:.6f} s, {record['steps']} steps{', paced' if record['paced'] else ''}), "
            f"logged in safe_stop.csv")
    return line + (f"; {record['failed']}" if "failed" in record else "")
