"""Evaluation criteria J1-J9 of the vRTHS benchmark, exactly as its evaluation scripts compute them (docs/criteria.md).

J1 is the tracking delay in ms (lag search over 0..49 samples), J2-J9 are normalised errors in percent.
Rounding is MATLAB's (half away from zero), not Python's (half to even).
"""

from __future__ import annotations

import numpy as np

from .. import chunked
from ..tables import markdown_table

MAX_LAG = 50
NAMES = [f"J{i}" for i in range(1, 10)]
TITLES = {  # what each criterion measures (x_exp: the experimental interface displacement)
    "J1": "tracking delay x_exp vs x_d (ms)", "J2": "RMS tracking error x_exp − x_d (%)",
    "J3": "peak tracking error x_exp − x_d (%)", "J4": "RMS error floor 1, x_exp − reference (%)",
    "J5": "peak error floor 1, x_exp − reference (%)", "J6": "RMS error floor 2 vs reference (%)",
    "J7": "RMS error floor 3 vs reference (%)", "J8": "peak error floor 2 vs reference (%)",
    "J9": "peak error floor 3 vs reference (%)",
}


class CriteriaError(ValueError):
    """A criterion that cannot be computed from these signals; the message says which, and why, plainly."""


def normalised(criterion: str, error: float, norm: float, signal: str, measure: str) -> float:
    """error / norm, where norm is the ``measure`` of ``signal``; a norm of zero (the signal does not move), or a
    ratio that is not a finite number, is a CriteriaError naming the signal."""
    what = f"{criterion} ({TITLES[criterion]})" if criterion in TITLES else criterion
    if norm == 0:
        raise CriteriaError(f"{what} is normalised by the {measure} of {signal}, which is 0: {signal} does not "
                            f"move in this run")
    with np.errstate(over="ignore"):
        ratio = error / norm
    if not np.isfinite(ratio):
        raise CriteriaError(f"{what}: {error:g} normalised by the {measure} of {signal}, {norm:g}, is {ratio:g}")
    return ratio


def matlab_round(value: float, decimals: int) -> float:
    scale = 10.0**decimals
    return float(np.sign(value) * np.floor(abs(value) * scale + 0.5) / scale)


def correlation_by_lag(x_exp: np.ndarray, x_d: np.ndarray, lags: int = MAX_LAG,
                       names: tuple[str, str] = ("x_exp", "x_d")) -> np.ndarray:
    """rho_j = corr(x_exp[j:], x_d[:N-j]) for j = 0 .. lags-1, as np.corrcoef computes it, from running sums
    (one dot product per lag instead of a covariance matrix), in chunks of the run (orchestrator/chunked.py).
    A signal that is constant over a window has no correlation: a CriteriaError naming it."""
    n = len(x_d)
    if n <= lags:
        raise CriteriaError(f"J1 ({TITLES['J1']}): {n} points are too few for the lag search over {lags} lags")
    x_mean, y_mean = chunked.mean(chunked.column(x_exp), n), chunked.mean(chunked.column(x_d), n)

    def x(lo, hi):  # centred once: the running sums then lose no digits
        return chunked.column(x_exp)(lo, hi) - x_mean

    def y(lo, hi):
        return chunked.column(x_d)(lo, hi) - y_mean

    def squares(signal):
        return lambda lo, hi: np.square(signal(lo, hi))
    j = np.arange(lags)
    ends_x, ends_y = np.append(j, n), n - j  # x's sums run from j to n, y's from 0 to n - j
    sx, sxx = chunked.running_sums(x, n, ends_x), chunked.running_sums(squares(x), n, ends_x)
    sy, syy = chunked.running_sums(y, n, ends_y), chunked.running_sums(squares(y), n, ends_y)
    dots = chunked.lagged_dots(x, y, n, lags)
    m = n - j
    a, aa = sx[-1] - sx[:-1], sxx[-1] - sxx[:-1]
    cov = dots - a * sy / m
    for variance, name in ((aa - a * a / m, names[0]), (syy - sy * sy / m, names[1])):
        if not np.all(variance > 0):
            raise CriteriaError(f"J1 ({TITLES['J1']}) correlates {names[0]} with {names[1]}: {name} is constant "
                                f"over the run (its variance is 0), it has no correlation")
    return cov / np.sqrt((aa - a * a / m) * (syy - sy * sy / m))


def tracking_lag(x_exp: np.ndarray, x_d: np.ndarray, names: tuple[str, str] = ("x_exp", "x_d")) -> int:
    """First lag j in 0..49 maximising corr(x_exp[j:], x_d[:N-j])."""
    return int(np.argmax(correlation_by_lag(x_exp, x_d, names=names)))  # the first maximum, as MATLAB's max returns


def _std_ratio(criterion, a, b, n, name):
    """std(a - b) / std(b), ddof 1, of the signals a and b (b, called name: the normalising one)."""
    return normalised(criterion, chunked.std(chunked.difference(a, b), n), chunked.std(chunked.column(b), n), name,
                      "standard deviation")


def _peak_ratio(criterion, a, b, n, name):
    return normalised(criterion, chunked.peak(chunked.difference(a, b), n), chunked.peak(chunked.column(b), n), name,
                      "peak")


def unrounded(x_exp, designated, reference, tau: float, names=None) -> dict[str, float]:
    """J1 (ms) .. J9 (%) for the experimental interface displacement x_exp.

    designated: the numerical substructure's floor displacements (xd1, xd2, xd3);
    reference: the reference structure's (r1, r2, r3). Each is read in chunks (orchestrator/chunked.py): the
    values are those of the whole-array numpy expressions (J2-J9 bit for bit; J1's dot products to the last
    ulps), and no temporary grows with the run. names: (x_exp's, designated's, reference's) signal names, for
    the message of a criterion that cannot be computed (CriteriaError)."""
    (xd1, xd2, xd3), (r1, r2, r3) = designated, reference
    x_name, (d1, d2, d3), (n1, n2, n3) = names or ("x_exp", ("x_d1", "x_d2", "x_d3"), ("x_r1", "x_r2", "x_r3"))
    n = len(x_exp)
    values = [
        1000.0 * tracking_lag(x_exp, xd1, (x_name, d1)) * tau,
        100 * _std_ratio("J2", x_exp, xd1, n, d1), 100 * _peak_ratio("J3", x_exp, xd1, n, d1),
        100 * _std_ratio("J4", x_exp, r1, n, n1), 100 * _peak_ratio("J5", x_exp, r1, n, n1),
        100 * _std_ratio("J6", xd2, r2, n, n2), 100 * _std_ratio("J7", xd3, r3, n, n3),
        100 * _peak_ratio("J8", xd2, r2, n, n2), 100 * _peak_ratio("J9", xd3, r3, n, n3),
    ]
    return {name: float(v) for name, v in zip(NAMES, values)}


def rounded(values: dict[str, float]) -> dict[str, float]:
    """J1 to 0.1 ms, the others to 0.01 %."""
    return {name: matlab_round(v, 1 if name == "J1" else 2) for name, v in values.items()}


def evaluate(signals: dict[str, np.ndarray], evaluation: dict, tau: float) -> dict:
    """criteria.json: rounded J1-J9 per choice of experimental displacement, and the unrounded values.

    A choice whose signal is absent (a controller without a state estimate has no x_hat) is null."""
    designated = [signals[s] for s in evaluation["designated"]]
    reference = [signals[s] for s in evaluation["reference"]]
    out: dict = {}
    unrounded_all: dict = {}
    for choice in ("estimated", "measured", "true"):
        name = (evaluation.get("experimental") or {}).get(choice)
        if not name or name not in signals:
            out[choice] = unrounded_all[choice] = None
            continue
        values = unrounded(signals[name], designated, reference, tau,
                           (name, evaluation["designated"], evaluation["reference"]))
        unrounded_all[choice] = values
        out[choice] = rounded(values)
    out["unrounded"] = unrounded_all
    return out


def rows(criteria: dict) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the J1-J9 table, one labelled row per displacement choice."""
    labels = {"estimated": "estimated (x_hat)", "measured": "measured (x_m)", "true": "true (x)"}
    out = []
    for choice, label in labels.items():
        row = criteria.get(choice)
        cells = ["–"] * len(NAMES) if row is None else [f"{row[n]:.1f}" if n == "J1" else f"{row[n]:.2f}"
                                                          for n in NAMES]
        out.append([label, *cells])
    return ["x_exp", *NAMES], out


def table(criteria: dict) -> str:
    """The J1-J9 table, one labelled row per displacement choice (Markdown)."""
    return markdown_table(*rows(criteria))
