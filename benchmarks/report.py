"""Where the benchmarks leave their measurements: build/benchmarks/<name>.json (git-ignored), and stdout."""

import json
from pathlib import Path

FOLDER = Path(__file__).resolve().parents[1] / "build" / "benchmarks"


def save(name: str, data) -> None:
    text = json.dumps(data, indent=2)
    print(text)
    FOLDER.mkdir(parents=True, exist_ok=True)
    (FOLDER / f"{name}.json").write_text(text + "\n")
