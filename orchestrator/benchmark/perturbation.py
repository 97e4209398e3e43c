"""Perturbed plants of the benchmark: its normal distributions of the plant parameters, with explicit seeds.

Normal draws from ``numpy.random.default_rng(seed)`` in the order k_e, beta1, beta2, a3. The same draw goes to
every model that needs it: the plant (k_e, beta1, beta2, a3; c_e follows from k_e), the numerical substructure
(KN = K - KE, CN = C - CE) and the reference structure (the specimen part that the damage scales).
"""

from __future__ import annotations

import numpy as np

NOMINAL = {"k_e": 1.19e6, "beta1": 425.0, "beta2": 9.9976e4, "a3": 3.3}
STD = {"k_e": 50e3, "beta1": 3.3, "beta2": 3.3e3, "a3": 1.3}


def draw(seed: int | None) -> dict[str, float]:
    """The plant parameters for a perturbation seed; ``None`` is the nominal plant."""
    if seed is None:
        return dict(NOMINAL)
    rng = np.random.default_rng(seed)
    return {name: float(NOMINAL[name] + STD[name] * rng.standard_normal()) for name in NOMINAL}
