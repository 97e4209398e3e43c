"""Unit conversion between the two ends of a connection (``units: convert``).

A value in a unit is ``factor * value + offset`` in SI (FMI 2.0 ``BaseUnit``). The factor and offset come from
the FMU's own ``UnitDefinitions`` where it declares the unit, else from a small table of the units testing labs
use. Two units convert only when their SI exponents agree (mm into m, kN into N, never mm into N).
"""

from __future__ import annotations

import math

# name -> (SI exponents kg, m, s, A, K, rad; factor, offset)
_L, _F, _T, _ANG, _TEMP, _P = (0, 1, 0, 0, 0, 0), (1, 1, -2, 0, 0, 0), (0, 0, 1, 0, 0, 0), (0, 0, 0, 0, 0, 1), \
    (0, 0, 0, 0, 1, 0), (1, -1, -2, 0, 0, 0)
_V, _A2 = (0, 1, -1, 0, 0, 0), (0, 1, -2, 0, 0, 0)
TABLE = {
    "m": (_L, 1.0, 0.0), "mm": (_L, 1e-3, 0.0), "cm": (_L, 1e-2, 0.0), "km": (_L, 1e3, 0.0), "in": (_L, 0.0254, 0.0),
    "N": (_F, 1.0, 0.0), "kN": (_F, 1e3, 0.0), "MN": (_F, 1e6, 0.0),
    "s": (_T, 1.0, 0.0), "ms": (_T, 1e-3, 0.0),
    "rad": (_ANG, 1.0, 0.0), "deg": (_ANG, math.pi / 180, 0.0),
    "K": (_TEMP, 1.0, 0.0), "degC": (_TEMP, 1.0, 273.15),
    "Pa": (_P, 1.0, 0.0), "kPa": (_P, 1e3, 0.0), "MPa": (_P, 1e6, 0.0), "bar": (_P, 1e5, 0.0),
    "m/s": (_V, 1.0, 0.0), "mm/s": (_V, 1e-3, 0.0),
    "m/s2": (_A2, 1.0, 0.0), "cm/s2": (_A2, 1e-2, 0.0), "mm/s2": (_A2, 1e-3, 0.0),
    "g_n": (_A2, 9.80665, 0.0),
}


def si(description, unit: str) -> tuple[tuple, float, float] | None:
    """(exponents, factor, offset) of a unit, from the FMU's UnitDefinitions, else the table; None if unknown."""
    for u in getattr(description, "unitDefinitions", None) or []:
        if u.name == unit and u.baseUnit is not None:
            b = u.baseUnit
            return (b.kg, b.m, b.s, b.A, b.K, b.rad), float(b.factor), float(b.offset)
    return TABLE.get(unit)


def conversion(src_description, src_unit, dst_description, dst_unit) -> tuple[float, float]:
    """(scale, offset) with target = scale * source + offset; ValueError when the units cannot convert."""
    if not src_unit or not dst_unit:
        raise ValueError(f"units: convert needs a declared unit at both ends (have {src_unit!r} and {dst_unit!r})")
    a, b = si(src_description, src_unit), si(dst_description, dst_unit)
    for unit, known in ((src_unit, a), (dst_unit, b)):
        if known is None:
            raise ValueError(f"unit '{unit}' is neither in the FMU's UnitDefinitions nor a known unit "
                             f"({', '.join(TABLE)}); give scale: and offset: instead")
    if a[0] != b[0]:
        raise ValueError(f"unit {src_unit} cannot be converted into {dst_unit} (different dimensions)")
    return a[1] / b[1], (a[2] - b[2]) / b[1]
