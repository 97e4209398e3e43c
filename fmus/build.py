"""Compile a model into an FMI 2.0 co-simulation FMU, and rebuild only when a source changed.

An FMU is ``modelDescription.xml`` + ``binaries/<platform>/<id>.so`` + ``sources/`` (runtime, the model, the
generated header, the FMI headers), so that any importer can rebuild it (``fmpy`` reads the SourceFiles list).
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from .model import Model, generate_header, generate_model_description, load_model, model_folders, model_inputs

CFLAGS = ["-std=c99", "-O3", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-pedantic"]


class BuildError(RuntimeError):
    """The C compiler failed or warned; the message carries its output."""


def fmi_platform() -> str:
    machine = platform.machine().lower()
    bits = "64" if sys.maxsize > 2**32 else "32"
    if sys.platform.startswith("linux"):
        return "linux" + bits if machine in ("x86_64", "amd64", "i386", "i686") else f"{machine}-linux"
    if sys.platform == "darwin":
        return "darwin" + bits
    return "win" + bits


def cache_dir() -> Path:
    """Where built FMUs are kept: $RTHS_FMU_CACHE, else the user's cache folder (e.g. ~/.cache/rths/fmus)."""
    if os.environ.get("RTHS_FMU_CACHE"):
        return Path(os.environ["RTHS_FMU_CACHE"])
    from platformdirs import user_cache_dir
    return Path(user_cache_dir("rths", appauthor=False)) / "fmus"


def cached_folder(name: str, fingerprint: str) -> Path:
    """One folder per model and source fingerprint: two checkouts or versions never share a stale FMU."""
    return cache_dir() / f"{name}-{fingerprint[:16]}"


def _fingerprint(folder: Path) -> str:
    """Everything a model's FMU is made of, hashed: without parsing anything, so that an up-to-date FMU is
    found in microseconds."""
    h = hashlib.sha256()
    for path in model_inputs(folder) + [Path(__file__), Path(__file__).with_name("model.py")]:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    h.update(" ".join(CFLAGS).encode())
    return h.hexdigest()


def _compile(model: Model, stage: Path) -> str:
    sources = stage / "sources"
    sources.mkdir(parents=True)
    for path in model.source_files() + model.header_files():
        shutil.copy2(path, sources / path.name)
    (sources / "model_vars.h").write_text(generate_header(model))
    (stage / "modelDescription.xml").write_text(generate_model_description(model))
    if (model.folder / "readme.md").exists():
        (stage / "documentation").mkdir()
        shutil.copy2(model.folder / "readme.md", stage / "documentation" / "readme.md")
    binary = stage / "binaries" / fmi_platform() / f"{model.name}.so"
    binary.parent.mkdir(parents=True)
    cc = os.environ.get("CC", "cc")
    cmd = [cc, *CFLAGS, "-I", str(sources), "-o", str(binary),
           *[str(sources / p.name) for p in model.source_files()], "-lm"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildError(f"{model.name}: the C compiler failed:\n{result.stderr}")
    return result.stderr  # warnings, if any


def build_model(model: Model, out_dir: Path | None = None, force: bool = False) -> tuple[Path, bool, str]:
    """Build ``<out_dir>/<name>.fmu`` (default: the cache folder of its fingerprint). Returns (path, rebuilt,
    compiler warnings)."""
    fingerprint = _fingerprint(model.folder)
    out_dir = Path(out_dir or cached_folder(model.name, fingerprint))
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = out_dir / f"{model.name}.fmu"
    stamp = out_dir / f".{model.name}.fingerprint"
    if not force and _up_to_date(fmu, stamp, fingerprint):
        return fmu, False, ""
    with tempfile.TemporaryDirectory(prefix=f"rths-{model.name}-") as tmp:
        stage = Path(tmp) / "fmu"
        warnings = _compile(model, stage)
        # a private partial file: processes building the same FMU at once never write into each other's
        with tempfile.NamedTemporaryFile(dir=out_dir, prefix=f".{model.name}-", suffix=".fmu.part", delete=False) as f:
            partial = Path(f.name)
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(stage.rglob("*")):
                if path.is_file():
                    # fixed timestamps: the same sources give the same archive, byte for byte
                    info = zipfile.ZipInfo(path.relative_to(stage).as_posix(), date_time=(2020, 1, 1, 0, 0, 0))
                    info.compress_type = zipfile.ZIP_DEFLATED
                    info.external_attr = 0o644 << 16
                    zf.writestr(info, path.read_bytes())
        partial.chmod(0o644)
        partial.replace(fmu)  # atomic: a crash never leaves a half-written .fmu
    stamp_part = stamp.with_name(f"{stamp.name}.{os.getpid()}.part")
    stamp_part.write_text(fingerprint)
    stamp_part.replace(stamp)
    return fmu, True, warnings


def _up_to_date(fmu: Path, stamp: Path, fingerprint: str) -> bool:
    return fmu.exists() and stamp.exists() and stamp.read_text() == fingerprint


def build_all(out_dir: Path | None = None, names: list[str] | None = None, force: bool = False):
    """Build every model (or the named ones); yields (model, fmu path, rebuilt, warnings)."""
    for folder in model_folders():
        if names and folder.name not in names:
            continue
        model = load_model(folder)
        yield (model, *build_model(model, out_dir, force))


def fmu_path(name: str) -> Path:
    """The built FMU of a built-in model, built or rebuilt if it is missing or stale."""
    folder = next((f for f in model_folders() if f.name == name), None)
    if folder is None:
        raise KeyError(name)
    fingerprint = _fingerprint(folder)
    fmu = cached_folder(name, fingerprint) / f"{name}.fmu"
    if _up_to_date(fmu, fmu.with_name(f".{name}.fingerprint"), fingerprint):
        return fmu
    path, _, _ = build_model(load_model(folder))
    return path


def builtin_names() -> list[str]:
    return [f.name for f in model_folders()]
