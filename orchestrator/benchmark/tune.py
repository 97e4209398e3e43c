"""The seed controller tuned from an identification of the plant (``benchmark.tune: identification.json``).

Rules (the seed method's reformed plant, G_pr(s) = d1 (1 + d2 s) / ((1 + d3 s)(s^2 + alpha2 s + alpha1))):

* follow from the fit: the command filter d1, d3 (identified); the initial estimates alpha_hat(0) =
  [alpha1, alpha2] (identified); the error bounds alpha_bar = alpha_hat(0) (the seed's Eq. 76 rule); the Kalman
  model A(0) = [0 1; -alpha1 -alpha2] (through alpha_hat(0)) and its measurement noise R_k = sigma_x^2 of the
  displacement measured during the identification's quiet lead-in;
* stay design choices (the configuration's values): d2 (fixed in the identification), the sliding surface
  lambda, lambda1, the reaching margin eta, the BLS filter z1, z2 and forgetting theta0, k0, P0, the phase
  lead. V-SMC (``smc``) takes the command filter and its model alpha; its bounds keep their 10 % / 36 % shares.

Also here: how the benchmark's built-in plant is identified (before the test: intact, no damper, driven by
the actuator command y_gc).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..input_files import InputFileError, read_text

IDENTIFY_PLANT = {"command_input": 0, "damper": False, "damage": False}
SMC_BOUND_SHARES = (0.1, 0.36)  # V-SMC's alpha_bar as shares of its model alpha (5429 / 54290, 79.79 / 221.64)


MAX_IDENTIFICATION_BYTES = 16 << 20  # an identification.json is a few kB


class TuneError(ValueError):
    pass


def read(path: Path) -> dict:
    """The identified values {alpha1, alpha2, d1, d2, d3, sigma_x_m} of an identification.json."""
    try:
        record = json.loads(read_text(path, "identification file", MAX_IDENTIFICATION_BYTES))
    except InputFileError as e:
        raise TuneError(f"benchmark.tune: {e}") from None
    except ValueError as e:
        raise TuneError(f"benchmark.tune: {path} is not JSON ({e})") from None
    try:
        values = {k: float(record["parameters"][k]["value"]) for k in ("alpha1", "alpha2", "d1", "d2", "d3")}
        values["sigma_x_m"] = float(record["noise"]["sigma_x_m"])
    except (KeyError, TypeError, ValueError):
        raise TuneError(f"benchmark.tune: {path} is not an identification.json of rths identify (it needs "
                        "parameters.alpha1/alpha2/d1/d2/d3.value and noise.sigma_x_m)") from None
    if record.get("status") != "complete" or not all(v > 0 for v in values.values()):
        raise TuneError(f"benchmark.tune: {path}: the identification did not complete or gave a non-positive value")
    return values


def tuning(identified: dict, controller: str) -> tuple[dict, dict]:
    """(command filter {d1, d2, d3}, controller parameters) from the identified values."""
    command_filter = {k: identified[k] for k in ("d1", "d2", "d3")}
    alpha = [identified["alpha1"], identified["alpha2"]]
    if controller == "adaptive_smc":
        return command_filter, {"alpha_hat0": alpha, "alpha_bar": list(alpha), "R_k": identified["sigma_x_m"] ** 2}
    if controller == "smc":
        return command_filter, {"alpha": alpha, "alpha_bar": [a * s for a, s in zip(alpha, SMC_BOUND_SHARES)]}
    raise TuneError(f"benchmark.tune: tunes adaptive_smc and smc (the controllers designed on the reformed "
                    f"plant), not {controller}")
