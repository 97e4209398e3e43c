"""Which reference structure J4-J9 compare against, and a note when the plant is not the benchmark's own."""

from __future__ import annotations

BUILT_IN_PLANT = "plant"


def describe(reference: dict) -> str:
    return (f"'{reference['structure']}' ({'with' if reference['damper'] else 'without'} the MR damper, "
            f"{'damaged at t = 14 s' if reference['damage'] else 'intact'})")


def mismatch(data: dict) -> dict:
    """{"mismatch": note} when a benchmark scenario's plant is not the built-in plant, else {}."""
    reference = (data.get("provenance") or {}).get("reference")
    plant = (data.get("fmus") or {}).get("plant") or {}
    if not reference or plant.get("model") == BUILT_IN_PLANT:
        return {}
    return {"mismatch": f"J4-J9 compare against the benchmark's reference structure {describe(reference)}, the "
                        f"structure of the benchmark's own plant; this run's plant is "
                        f"{plant.get('model') or plant.get('fmu')}: where its specimen, damper or damage differ "
                        f"from that reference, J4-J9 measure the difference, not a failure of the controller"}
