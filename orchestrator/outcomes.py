"""What run.json says of how the loop ended: an FMU that ended the simulation, a failure (an FMU's error, a
value not finite, an interlock, an algebraic loop not converged), and the interlocks' trips."""

from __future__ import annotations

import numpy as np

from . import drivers
from .wiring import LOOP_DEFAULTS


def ended(outcome: np.ndarray, fmus: dict, system) -> tuple[dict, str]:
    """Who ended the run (fmi2Discard + fmi2Terminated, or FMI 3.0 terminateSimulation), and when (the last
    point it completed)."""
    name = list(fmus)[int(outcome[2])]
    ended_by = {"fmu": name, "time": (int(outcome[0]) - 1) * system.tau}
    how = ("fmi3DoStep returned terminateSimulation true" if fmus[name].is_fmi3
           else "fmi2DoStep returned fmi2Discard with fmi2Terminated true")
    return ended_by, f"FMU '{name}' ended the simulation at t = {ended_by['time']:.6f} s ({how})"


def tripped(system, trips: np.ndarray) -> list[dict]:
    return [{"signal": il.signal if il.minus is None else f"{il.signal} - {il.minus}", "limit": il.limit,
             "action": il.action, "count": int(trips[m, 0]), **({"for": il.window} if il.window else {}),
             **({"label": il.label} if il.label else {}),
             "first_time": None if trips[m, 0] == 0 else float(trips[m, 1] * system.tau),
             "first_value": None if trips[m, 0] == 0 else float(trips[m, 2])}
            for m, il in enumerate(system.interlocks)]


FAILURES = {drivers.FMI_ERROR: "fmu error", drivers.NOT_FINITE: "not finite", drivers.INTERLOCK: "interlock",
            drivers.LOOP_DIVERGED: "loop not converged"}  # stopped_by of a loop that ended at a failure


def describe_failure(outcome: np.ndarray, fmus: dict, system, trips: np.ndarray) -> str:
    k, kind, f, vr = (int(x) for x in outcome[:4])
    where = f"at t = {k * system.tau:.6f} s (step {k})"
    if kind == drivers.LOOP_DIVERGED:
        limits = {**LOOP_DEFAULTS, **(system.loop_solver or {})}
        return f"algebraic loop not converged in {limits['iterations']} passes to {limits['tolerance']:g} {where}"
    if kind == drivers.INTERLOCK:
        il = system.interlocks[f]
        what = il.signal if il.minus is None else f"{il.signal} - {il.minus}"
        held = f" for {il.window:g} s" if il.window else ""
        return f"interlock tripped: |{what}| = {abs(trips[f, 2]):.6g} reached the limit {il.limit:g}{held} {where}"
    fmu = list(fmus.values())[f] if 0 <= f < len(fmus) else None
    if fmu is None:
        return f"stopped {where}"
    # a value reference is unique per type: a non-finite value is a Real, an access prefers the Real of that vr
    candidates = sorted((v for v in fmu.description.modelVariables if v.valueReference == vr),
                        key=lambda v: v.type != "Real")
    var = candidates[0] if candidates else None
    if kind == drivers.NOT_FINITE:
        return f"FMU '{fmu.name}' {var.causality} {var.name} is not finite {where}"
    what = ("fmi3DoStep" if fmu.is_fmi3 else "fmi2DoStep") if vr < 0 else f"access to {var.name if var else vr}"
    return f"FMU '{fmu.name}' failed in {what} {where}: {fmu.last_error()}"
