"""Peak tracking errors of the seed paper's Van der Pol example (its Eq. 64)."""

from __future__ import annotations

import numpy as np

from .. import chunked
from .criteria import normalised
from ..tables import markdown_table


def peak_error(response: np.ndarray, desired: np.ndarray, label: str = "peak tracking error",
               desired_name: str = "y_d") -> float:
    """max|y - y_d| / max|y_d| in %, read in chunks (no temporary of the run's length); a desired signal that
    is zero throughout: CriteriaError naming it."""
    n = len(desired)
    return float(100.0 * normalised(label, chunked.peak(chunked.difference(response, desired), n),
                                    chunked.peak(chunked.column(desired), n), desired_name, "peak"))


def evaluate(signals: dict[str, np.ndarray], pairs: dict[str, list[str]]) -> dict[str, float]:
    """pairs: label -> [response signal, desired signal]; returns label -> peak error in %."""
    return {label: peak_error(signals[y], signals[y_d], f"tracking.{label}", y_d) for label, (y, y_d) in pairs.items()}


def rows(errors: dict[str, float]) -> tuple[list[str], list[list[str]]]:
    return ["peak error (%)", *errors], [["", *(f"{v:.3f}" for v in errors.values())]]


def table(errors: dict[str, float]) -> str:
    return markdown_table(*rows(errors))
