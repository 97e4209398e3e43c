"""Axis labels for logged signals, from what the FMUs declare (unit, description) and the variable's name.

``controller.alpha_hat1`` with unit ``1/s2`` becomes the symbol α̂₁ and the unit 1/s²; a displacement in
metres that stays under half a metre is drawn in millimetres.
"""

from __future__ import annotations

import re

GREEK = {"alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "eta": "η", "theta": "θ", "lambda": "λ",
         "mu": "μ", "rho": "ρ", "sigma": "σ", "tau": "τ", "phi": "φ", "Phi": "Φ", "psi": "ψ", "Psi": "Ψ",
         "omega": "ω", "zeta": "ζ"}
SUBSCRIPTS = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
SUPERSCRIPTS = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
HAT = "\u0302"  # combining circumflex: x̂


def symbol(variable: str) -> str:
    """alpha_hat1 -> α̂₁, x_hat -> x̂, x_m -> x_m, Phi -> Φ, x[2] -> x₂."""
    m = re.fullmatch(r"(.+)\[(\d+)\]", variable)
    if m:  # an array element: its index as a subscript
        return symbol(m.group(1)) + m.group(2).translate(SUBSCRIPTS)
    name = variable
    m = re.fullmatch(r"([A-Za-z]+)_hat(\d*)", name)
    if m:
        base, index = m.groups()
        return GREEK.get(base, base) + HAT + index.translate(SUBSCRIPTS)
    m = re.fullmatch(r"([A-Za-z]+?)(\d+)", name)
    if m and (m.group(1) in GREEK or len(m.group(1)) == 1):  # beta1 -> β₁, a3 -> a₃ (not alpha_v1: a name)
        return GREEK.get(m.group(1), m.group(1)) + m.group(2).translate(SUBSCRIPTS)
    base, sep, rest = name.partition("_")
    return GREEK.get(base, base) + sep + rest


def pretty_unit(unit: str | None) -> str:
    """1/s2 -> 1/s², 1/(m2.s) -> 1/(m²·s), N.s/m -> N·s/m."""
    if not unit:
        return ""
    unit = re.sub(r"(?<=[A-Za-z])(\d+)", lambda m: m.group(1).translate(SUPERSCRIPTS), unit)
    return unit.replace(".", "·")


def display_scale(unit: str | None, peak: float) -> tuple[str, float]:
    """(unit to draw in, factor): lengths under half a metre in millimetres."""
    if unit in ("m", "m/s", "m/s2") and peak < 0.5:
        return "m" + unit, 1e3
    return unit or "", 1.0


class SignalLabels:
    """Unit and description of each ``fmu.variable`` of a scenario (excitations have neither)."""

    def __init__(self, scenario):
        from .fmu import model_description
        self._variables = {}
        for name, (path, _) in scenario.system.fmus.items():
            try:
                description = model_description(path)
            except Exception:  # labels are a nicety: a plot without units beats no plot
                continue
            units = {t.name: t.unit for t in description.typeDefinitions}
            for v in description.modelVariables:
                unit = v.unit or (units.get(v.declaredType.name) if v.declaredType is not None else None)
                self._variables[f"{name}.{v.name}"] = (unit, v.description or "")

    def unit(self, ref: str) -> str | None:
        return self._variables.get(ref, (None, ""))[0]

    def description(self, ref: str) -> str:
        return self._variables.get(ref, (None, ""))[1]

    def symbol(self, ref: str) -> str:
        return symbol(ref.rpartition(".")[2])

    def axis(self, ref: str, unit: str | None = None) -> str:
        """'α̂₁ (1/s²)': the symbol and the unit drawn (``unit`` overrides the declared one)."""
        shown = pretty_unit(unit if unit is not None else self.unit(ref))
        return f"{self.symbol(ref)} ({shown})" if shown else self.symbol(ref)
