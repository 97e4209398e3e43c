"""The four partitioning cases of the benchmark's reference structure, read from the package data
(``data/building_cases/caseN.json``, full precision).

M in kg, K in N/m, C in N.s/m, row-major. K is the same in all four cases.
"""

import json
from pathlib import Path

CASES_DIR = Path(__file__).resolve().parent / "data" / "building_cases"

BUILDING_CASES = {n: {k: case[k] for k in "MKC"} for n in (1, 2, 3, 4)
                  for case in [json.loads((CASES_DIR / f"case{n}.json").read_text())]}
