"""What the run plots need to know about the benchmark and the seed method's Van der Pol example.

- the benchmark's tracking figure: the designated first-floor displacement x_d against the experimental
  displacements (measured x_m, estimated x̂, true x);
- the true values beside a controller's estimates where they exist: the Van der Pol plant's time-varying
  coefficients for the controller designed on the original plant (the reformed plants' estimates absorb the
  model error and have no true value); the drawn parameters of a perturbed benchmark plant.
"""

from __future__ import annotations

from ..signal_labels import symbol
from .perturbation import NOMINAL

VAN_DER_POL_TRUTH = {"alpha_hat1": "alpha_v1", "alpha_hat2": "alpha_v2", "b_hat": "b_v"}


def tracking_groups(evaluation: dict) -> list[tuple[str, str, str, dict[str, str]]]:
    """[(title, desired label, desired signal, {response label: response signal})]: the benchmark's interface
    tracking, x_d against each experimental displacement (x_m measured, x̂ estimated, x true)."""
    named = evaluation.get("experimental") or {}
    experimental = {f"{symbol(named[c].rpartition('.')[2])} ({c})": named[c]  # the noisy x_m drawn first, under
                    for c in ("measured", "true", "estimated") if named.get(c)}
    if not evaluation.get("criteria") or not experimental:
        return []
    return [("Interface displacement: designated x_d against the experimental displacements", "x_d (designated)",
             evaluation["designated"][0], experimental)]


def _entries(data: dict, model: str) -> list[tuple[str, dict]]:
    return [(name, entry) for name, entry in (data.get("fmus") or {}).items()
            if isinstance(entry, dict) and entry.get("model") == model]


def true_values(data: dict) -> dict[str, str]:
    """estimate signal -> the logged signal of its true value (the Van der Pol plant, original control plant)."""
    plants = _entries(data, "van_der_pol_plant")
    out = {}
    for name, entry in _entries(data, "bls_smc"):
        if plants and (entry.get("parameters") or {}).get("control_plant", 1) == 0:
            out.update({f"{name}.{estimate}": f"{plants[0][0]}.{truth}" for estimate, truth in VAN_DER_POL_TRUTH.items()})
    return out


def figure_note(data: dict, unit_of) -> str | None:
    """Under the adaptation figure: the drawn parameters of a perturbed benchmark plant beside their nominal
    values, or why a reformed Van der Pol control plant has no true values; None otherwise."""
    drawn = (data.get("provenance") or {}).get("perturbation")
    if isinstance(drawn, dict):
        plant = (data["provenance"].get("benchmark") or {}).get("plant")
        seed = plant.get("perturbation_seed") if isinstance(plant, dict) else plant
        parts = [f"{symbol(k)} = {v:.4g} {unit_of('plant.' + k) or ''} (nominal {NOMINAL[k]:.4g})".replace("  ", " ")
                 for k, v in drawn.items() if k in NOMINAL]
        return f"Perturbed plant (seed {seed}): " + ", ".join(parts)
    if _entries(data, "van_der_pol_plant") and _entries(data, "bls_smc") and not true_values(data):
        return ("Controller designed on a reformed plant: its estimates absorb the model error and stand for no "
                "true value of the Van der Pol plant.")
    return None
