"""The benchmark's part of the validity verdict, written by its expansion into the scenario's
``evaluation.validity`` (orchestrator/validity.py holds the generic rule and reads only that section):

- tracking: the measured interface displacement x_m against the designated first-floor displacement x_d
  (the pair that J2 and J3 normalise), with a floor of ten times the LVDT noise: at the start of a record,
  where x_d is smaller than the noise, the noise is not a tracking failure;
- the actuator force clip: the plant clips f_a at ±8900 N and the run goes on (clipping is part of the
  benchmark); the warn interlock on plant.f_a at the clip counts the clipped points.
"""

from __future__ import annotations

TRACKING_FLOOR = 1.6e-4  # m: ten times the LVDT noise (sigma 1.6e-5 m); an error below it is the sensor's
FORCE_CLIP = 8900.0  # N, the plant's force_limit and the limit of the benchmark's warn interlock
CLIP_SIGNAL = "plant.f_a"


def section(measured: str, designated: str) -> dict:
    """evaluation.validity of a benchmark scenario."""
    return {"tracking": {"x_m - x_d": {"response": measured, "desired": designated, "floor": TRACKING_FLOOR}},
            "saturations": [{"signal": CLIP_SIGNAL, "limit": FORCE_CLIP}]}
