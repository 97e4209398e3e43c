"""A drop-in plant is a rig until proven otherwise: abort interlocks and a safe stop on by default.

When a benchmark scenario's plant is not the built-in virtual plant (``fmus.plant`` names another model or an
.fmu: a foreign model, the rig bridge), the expansion adds, each an abort interlock labelled with its
``benchmark.limits`` key:

=============  ==============================================  ===========================================
key            watches                                          default limit
=============  ==============================================  ===========================================
command        \\|controller.y_gc\\| (the actuator command, m)   the plant's declared range of y_gc, else 0.05
displacement   \\|plant.x_m\\| (m)                               the plant's declared range of x_m, else 0.05
force          \\|plant.F_m\\| (N)                               the plant's declared range of F_m, else 8900
tracking       \\|plant.x_m − numerical_substructure.x_d\\| (m)  2e-3, held for ``tracking_for`` (0.05 s)
=============  ==============================================  ===========================================

(a declared range is the smaller magnitude of the variable's min and max; 8900 N is the benchmark actuator's
capacity, the clip of its force), and ``safe_stop: {command: plant.u or plant.y_gc (the input the controller
drives), ramp: zero, time: 0.5}``. A non-finite value needs no interlock: the master's finite check stops the
run, and the safe stop follows it as any other stop. ``benchmark.limits.KEY: VALUE`` sets a limit, ``false``
switches it off, and given for the built-in plant turns it on there; ``safe_stop`` keys of the scenario win
over the default (``safe_stop: {ramp: none}``: no ramp).
"""

from __future__ import annotations

from pathlib import Path

from .reference import BUILT_IN_PLANT

FALLBACK = {"command": 0.05, "displacement": 0.05, "force": 8900.0, "tracking": 2e-3}
TRACKING_FOR = 0.05  # s: a tracking error that stays, not a transient of a fast chirp
LIMIT_KEYS = tuple(FALLBACK) + ("tracking_for",)
WATCHED = {  # key -> (signal, minus, the plant variable whose declared range gives the limit)
    "command": ("controller.y_gc", None, "y_gc"),
    "displacement": ("plant.x_m", None, "x_m"),
    "force": ("plant.F_m", None, "F_m"),
    "tracking": ("plant.x_m", "numerical_substructure.x_d", None),
}
LIMIT_TEXTS = {  # the schema's description of each benchmark.limits key
    "command": "limit of the magnitude of controller.y_gc (m); default: the plant's declared range of y_gc, else 0.05",
    "displacement": "limit of the magnitude of plant.x_m (m); default: the plant's declared range of x_m, else 0.05",
    "force": "limit of the magnitude of plant.F_m (N); default: the plant's declared range of F_m, else 8900 (the "
             "benchmark actuator's)",
    "tracking": "limit of the magnitude of plant.x_m - numerical_substructure.x_d (m), held for tracking_for; "
                "default 2e-3",
}
LABELS = {"command": "actuator command beyond the plant's range", "displacement": "displacement beyond the plant's "
          "range", "force": "force beyond the plant's capacity", "tracking": "tracking error x_m - x_d held"}


def _plant_file(plant: dict, base_dir: Path | None) -> Path | None:
    try:
        if "fmu" in plant:
            return (base_dir or Path.cwd()) / plant["fmu"]
        from fmus.build import fmu_path
        return fmu_path(plant["model"])
    except Exception:  # an unknown model: the loader reports it
        return None


def declared_range(plant: dict, base_dir: Path | None, variable: str) -> float | None:
    """The smaller magnitude of the plant variable's declared min and max (through the plant's map), if any."""
    from ..fmu import model_description
    path = _plant_file(plant, base_dir)
    name = (plant.get("map") or {}).get(variable, variable)
    try:
        var = next(v for v in model_description(path).modelVariables if v.name == name)
    except Exception:  # unreadable, or no such variable: the loader reports it
        return None
    bounds = [abs(float(b)) for b in (var.min, var.max) if b not in (None, "")]
    return min(bounds) if bounds else None


def apply(data: dict, spec: dict, base_dir: Path | None) -> dict:
    """The resolved benchmark scenario with the default interlocks and safe stop of a drop-in plant."""
    plant = (data.get("fmus") or {}).get("plant") or {}
    given = spec.get("limits") or {}
    drop_in = plant.get("model") != BUILT_IN_PLANT
    interlocks = []
    for key, (signal, minus, variable) in WATCHED.items():
        value = given.get(key, drop_in)
        if value is False or (not drop_in and key not in given):
            continue
        limit = value if value is not True else (variable and declared_range(plant, base_dir, variable)) \
            or FALLBACK[key]
        entry = {"signal": signal, "limit": float(limit), "action": "abort",
                 "label": f"{LABELS[key]}: benchmark.limits.{key}"}
        if minus:
            entry.update(minus=minus, **{"for": float(given.get("tracking_for", TRACKING_FOR))})
        interlocks.append(entry)
    data = dict(data)
    if interlocks and isinstance(data.get("interlocks", []), list):  # a wrong type: the schema says so
        data["interlocks"] = list(data.get("interlocks") or []) + interlocks
    command = next((c["to"] for c in data.get("connections") or [] if isinstance(c, dict)
                    and str(c.get("from")).startswith("controller.") and str(c.get("to")).startswith("plant.")), None)
    if drop_in and command and isinstance(data.get("safe_stop", {}), dict):
        data["safe_stop"] = {"command": command, "ramp": "zero", "time": 0.5, **(data.get("safe_stop") or {})}
    return data
