"""Where the project's own folders (``models/``, ``scenarios/``) are, in a checkout and in an installed wheel.

In a checkout (an editable install, or running from the source tree) they are the repository's top-level
folders. A wheel carries them as package data under ``fmus/_project/`` (pyproject.toml maps them there), so
that an installed copy needs nothing beside it.
"""

from __future__ import annotations

from pathlib import Path

CHECKOUT = Path(__file__).resolve().parents[1]
INSTALLED = Path(__file__).resolve().parent / "_project"


def project_path(name: str) -> Path:
    """``models`` or ``scenarios``: the checkout's folder when this is a checkout, else the wheel's copy."""
    return CHECKOUT / name if (CHECKOUT / "pyproject.toml").is_file() else INSTALLED / name
