"""Build the plant FMUs (FMI 2.0 and FMI 3.0, co-simulation and model exchange in one binary)
of any model in ``fmus/`` (``CCCPlant``, ``ACCPlant``, ...) from their C sources.

The build needs only a C99 compiler (``$CC``, default ``cc``): no CMake, no network. Each FMU is
compiled once per set of (model, sources, compiler, FMI version) and kept in a cache directory
(``$LBSC_FMI_CACHE``, else ``$XDG_CACHE_HOME/lbsc-fmi``, else ``~/.cache/lbsc-fmi``). Several
processes may build at once: an ``fcntl`` lock serializes them, and an FMU is assembled in a
temporary directory and moved into place with an atomic rename, so a half-written ``.fmu`` is
never visible. Which files define a model and how its instantiation token is made is in
:mod:`lbsc_fmi.plant.fmu_sources`; compiler, platform and cache in
:mod:`lbsc_fmi.plant.toolchain`.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import overload

from lbsc_fmi.errors import BuildError
from lbsc_fmi.plant.fmu_sources import (
    BUILTIN_MODELS,
    FMI_VERSIONS,
    MODEL_IDENTIFIER,
    check_model,
    check_version,
    instantiation_token,
    model_description,
    source_digest,
    sources_root,
    stage_sources,
)
from lbsc_fmi.plant.toolchain import (
    binary_platform,
    cache_dir,
    cache_key,
    compile_library,
    compiler,
    locked,
    shared_library_suffix,
)

__all__ = [
    "BUILTIN_MODELS",
    "FMI_VERSIONS",
    "MODEL_IDENTIFIER",
    "FmuVariable",
    "binary_platform",
    "build_fmus",
    "cache_dir",
    "fmu_path",
    "fmu_variables",
    "instantiation_token",
    "source_digest",
]

# Built FMUs of this process: (model, fmi_version, cache key, cache root) -> path.
_BUILT: dict[tuple[str, int, str, str], Path] = {}


@dataclass(frozen=True)
class FmuVariable:
    """One row of an FMU's variable table (as shown by ``lbsc-fmi fmu info``)."""

    name: str
    causality: str
    variability: str
    unit: str | None
    start: float | str | None
    description: str | None
    value_reference: int
    type: str


# ----------------------------------------------------------------------------------------------
# Building
# ----------------------------------------------------------------------------------------------


def _zip_directory(directory: Path, archive: Path) -> None:
    """Zip ``directory`` reproducibly (sorted entries, fixed timestamps)."""
    with zipfile.ZipFile(archive, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(p for p in directory.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(directory).as_posix(), (1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            executable = path.parent.parent.name == "binaries"
            info.external_attr = (0o755 if executable else 0o644) << 16
            zf.writestr(info, path.read_bytes())


def _assemble(model: str, fmi_version: int, command: list[str], destination: Path) -> None:
    """Build the FMU in a temporary directory next to ``destination``, then rename it there."""
    root = sources_root(model)
    token = instantiation_token(model)
    destination.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".build-", dir=destination.parent))
    try:
        tree = work / "fmu"
        c_files = stage_sources(root, model, fmi_version, token, tree / "sources")
        (tree / "modelDescription.xml").write_text(
            model_description(root, model, fmi_version, token), encoding="utf-8"
        )
        library = model + shared_library_suffix()
        binary = tree / "binaries" / binary_platform(fmi_version) / library
        compile_library(command, c_files, tree / "sources", binary)
        archive = work / f"{model}.fmu"
        _zip_directory(tree, archive)
        os.replace(archive, destination)
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if not destination.exists():
            with contextlib.suppress(OSError):
                destination.parent.rmdir()  # only when empty: a failed first build


def _build(model: str, fmi_version: int, *, force: bool) -> Path:
    version = check_version(fmi_version)
    model = check_model(model)
    command = compiler()
    key = cache_key(model, version, command)
    root = cache_dir()
    memo = (model, version, key, str(root))
    if not force and memo in _BUILT and _BUILT[memo].is_file():
        return _BUILT[memo]
    name = f"{model}-fmi{version}-{key}"
    destination = root / name / f"{model}.fmu"
    try:
        with locked(root / f"{name}.lock"):
            if force or not destination.is_file():
                _assemble(model, version, command, destination)
    except OSError as exc:
        raise BuildError(f"cannot write the {model} FMU to the cache {root}: {exc}") from exc
    _BUILT[memo] = destination
    return destination


@overload
def build_fmus(*, force: bool = False, model: str) -> dict[int, Path]: ...


@overload
def build_fmus(*, force: bool = False, model: None = None) -> dict[tuple[str, int], Path]: ...


def build_fmus(
    *, force: bool = False, model: str | None = None
) -> dict[int, Path] | dict[tuple[str, int], Path]:
    """Build the FMI 2.0 and FMI 3.0 FMUs of ``model`` (cached): ``{2: path, 3: path}``; with
    ``model=None`` those of every built-in model: ``{(model, version): path}``.

    With ``force=True`` they are rebuilt even when the cache holds them. Raises
    :class:`~lbsc_fmi.errors.BuildError` naming the compiler command and its output when the
    build fails (no compiler, compile error, unwritable cache), and
    :class:`~lbsc_fmi.errors.ConfigError` for an unknown model.
    """
    if model is not None:
        return {version: _build(model, version, force=force) for version in FMI_VERSIONS}
    return {
        (name, version): _build(name, version, force=force)
        for name in BUILTIN_MODELS
        for version in FMI_VERSIONS
    }


def fmu_path(fmi_version: int = 2, model: str = MODEL_IDENTIFIER) -> Path:
    """Path of the built FMU of ``model`` for ``fmi_version`` (2 or 3), built on first use.

    Raises :class:`~lbsc_fmi.errors.ConfigError` for another version or an unknown model and
    :class:`~lbsc_fmi.errors.BuildError` when the build fails.
    """
    return _build(model, check_version(fmi_version), force=False)


# ----------------------------------------------------------------------------------------------
# Inspection
# ----------------------------------------------------------------------------------------------


def _start_value(raw: object) -> float | str | None:
    if raw is None:
        return None
    try:
        return float(str(raw))
    except ValueError:
        return str(raw)


def fmu_variables(
    fmu: str | os.PathLike[str] | None = None,
    *,
    fmi_version: int = 2,
    model: str = MODEL_IDENTIFIER,
) -> list[FmuVariable]:
    """The variable table of an FMU (default: the FMU of ``model`` for ``fmi_version``), in
    file order.

    Each row has name, causality, variability, unit (the declared type's unit when the variable
    has none), start value (a float when numeric) and description. Raises
    :class:`~lbsc_fmi.errors.FmuFileError` when the file is not a readable FMU.
    """
    from lbsc_fmi.plant.fmu_file import read_fmu  # imports fmpy, slow: only when needed

    path = Path(fmu) if fmu is not None else fmu_path(fmi_version, model)
    description = read_fmu(path).model_description
    rows = []
    for variable in description.modelVariables:
        unit = variable.unit
        if unit is None and variable.declaredType is not None:
            unit = getattr(variable.declaredType, "unit", None)
        rows.append(
            FmuVariable(
                name=variable.name,
                causality=str(variable.causality),
                variability=str(variable.variability),
                unit=unit,
                start=_start_value(variable.start),
                description=variable.description,
                value_reference=int(variable.valueReference),
                type=str(variable.type),
            )
        )
    return rows
