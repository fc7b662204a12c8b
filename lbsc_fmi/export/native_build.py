"""Assembling the native FMUs (the controller and the scenario source): their C sources
staged, the binary compiled once per sources and toolchain with the plant FMUs' toolchain
(:mod:`lbsc_fmi.plant.toolchain`) and cached as the plant FMUs are, the model description
(:mod:`lbsc_fmi.export.native_xml`), zipped reproducibly and renamed into place.

The binary depends on the C sources only (for the controller: and its problem's kernel); what
one export runs is in its resources. So every export of a problem shares one binary, named
``LbscController_<hash>`` after the sources. Each FMU carries its sources (``sources/``, with
FMI 3.0's ``buildDescription.xml`` and FMI 2.0's ``<SourceFiles>``), so any platform's C99
compiler builds its binary (documentation/index.html and the README say how).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from lbsc_fmi._resources import fmu_sources_dir
from lbsc_fmi.export.build import VariableInfo
from lbsc_fmi.export.interface import VariableSpec
from lbsc_fmi.export.native_xml import NativeDescription, build_description, model_description
from lbsc_fmi.plant.build import _zip_directory
from lbsc_fmi.plant.fmu_sources import check_version
from lbsc_fmi.plant.toolchain import (
    binary_platform,
    cache_dir,
    compile_library,
    compiler,
    locked,
    shared_library_suffix,
    toolchain_identity,
)

__all__ = ["CONFIG_FILE", "SOURCE_TABLE", "NativeFmu", "build_native", "native_sources"]

#: The native controller's configuration in the FMU's resources (config.h: its format).
CONFIG_FILE = "lbsc_native.txt"
#: The native source's table in the FMU's resources (source_runtime.c: its format).
SOURCE_TABLE = "lbsc_source.txt"

_HERE = Path(__file__).resolve().parent.parent  # lbsc_fmi/
_NATIVE = ("controller", "gp_window", "gp_refit", "lbfgsb", "detmath", "scalar_qp")
_HEADERS = (
    _HERE / "native" / "clocks.h",
    _HERE / "control" / "gp" / "window_codes.h",
    _HERE / "problems" / "problem_kernel.h",
    _HERE / "problems" / "kernel_checks.h",
)
_TOKEN_HEADER = "controller_token.h"
_LAYOUT = "1"  # bumped when the way a native binary is built changes


def native_sources(kernel_dir: Path | None, fmi_version: int) -> dict[str, Path]:
    """The C sources of a native FMU, by their name in ``sources/``: the controller over the
    kernel in ``kernel_dir``, or (None) the scenario source."""
    runtime = fmu_sources_dir() / "LbscController" / "sources"
    out: dict[str, Path] = {"runtime.h": runtime / "runtime.h"}
    out[f"fmi{fmi_version}Functions.c"] = runtime / f"fmi{fmi_version}Functions.c"
    for header in sorted((fmu_sources_dir() / "third_party" / "fmi").glob(f"fmi{fmi_version}*.h")):
        out[header.name] = header
    if kernel_dir is None:
        out["source_runtime.c"] = runtime / "source_runtime.c"
        return out
    for name in ("runtime.c", "config.c", "config.h"):
        out[name] = runtime / name
    for name in _NATIVE:
        for suffix in (".c", ".h"):
            out[name + suffix] = _HERE / "native" / (name + suffix)
    for header in _HEADERS:
        out[header.name] = header
    out["kernel.c"], out["kernel.h"] = kernel_dir / "kernel.c", kernel_dir / "kernel.h"
    return out


@dataclass(frozen=True)
class NativeFmu:
    """One native FMU to assemble."""

    kind: str  # "controller" or "source"
    kernel_dir: Path | None  # the controller's problem kernel
    specs: Sequence[VariableSpec]
    variables: Mapping[str, VariableInfo]
    description: str
    step_size: float
    resources: Mapping[str, str]
    documentation: str


def _token_header(identifier: str, token: str, kernel_dir: Path | None) -> str:
    text = f'#define MODEL_IDENTIFIER "{identifier}"\n#define MODEL_INSTANTIATION_TOKEN "{token}"\n'
    if kernel_dir is not None:
        text += f'#include "kernel.h"\n#define LBSC_PROBLEM_OPS lbsc_{kernel_dir.name}_ops\n'
    return text


def _binary(spec: NativeFmu, fmi_version: int) -> tuple[Path, str, str, dict[str, Path]]:
    """The cached binary (built on first use), its model identifier and token, the sources."""
    sources = native_sources(spec.kernel_dir, fmi_version)
    command = compiler()
    platform = binary_platform(fmi_version)
    digest = hashlib.sha256(f"{_LAYOUT}\n{spec.kind}\n{fmi_version}\n{platform}\n".encode())
    digest.update(toolchain_identity(command).encode())
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + sources[name].read_bytes() + b"\0")
    key = digest.hexdigest()
    stem = "LbscController" if spec.kind == "controller" else "LbscSource"
    identifier = f"{stem}_{key[:10]}"
    token = f"{{{key[10:18]}-{key[18:22]}-{key[22:26]}-{key[26:30]}-{key[30:42]}}}"
    folder = cache_dir() / f"{identifier}-fmi{fmi_version}"
    binary = folder / (identifier + shared_library_suffix())
    with locked(folder.parent / f"{identifier}-fmi{fmi_version}.lock"):
        if not binary.is_file():
            folder.mkdir(parents=True, exist_ok=True)
            work = Path(tempfile.mkdtemp(prefix=".build-", dir=folder))
            try:
                for name, path in sources.items():
                    shutil.copyfile(path, work / name)
                (work / _TOKEN_HEADER).write_text(
                    _token_header(identifier, token, spec.kernel_dir), encoding="utf-8"
                )
                c_files = sorted(name for name in sources if name.endswith(".c"))
                compile_library(command, c_files, work, work / binary.name)
                os.replace(work / binary.name, binary)
            finally:
                shutil.rmtree(work, ignore_errors=True)
    return binary, identifier, token, sources


def build_native(spec: NativeFmu, fmi_version: int, out: Path) -> Path:
    """The native FMU of ``spec`` at ``out`` (which appears whole or not at all)."""
    fmi_version = check_version(fmi_version)
    binary, identifier, token, sources = _binary(spec, fmi_version)
    c_files = tuple(sorted(name for name in sources if name.endswith(".c")))
    platform = binary_platform(fmi_version)
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".native-", dir=out.parent))
    try:
        tree = work / "fmu"
        staged = tree / "sources"
        staged.mkdir(parents=True)
        for name, path in sources.items():
            shutil.copyfile(path, staged / name)
        (staged / _TOKEN_HEADER).write_text(
            _token_header(identifier, token, spec.kernel_dir), encoding="utf-8"
        )
        if fmi_version == 3:
            (staged / "buildDescription.xml").write_bytes(build_description(identifier, c_files))
        (tree / "resources").mkdir()
        for name, text in spec.resources.items():
            (tree / "resources" / name).write_text(text, encoding="utf-8")
        target = tree / "binaries" / platform / binary.name
        target.parent.mkdir(parents=True)
        shutil.copyfile(binary, target)
        (tree / "documentation").mkdir()
        (tree / "documentation" / "index.html").write_text(spec.documentation, encoding="utf-8")
        what = NativeDescription(
            identifier, token, spec.description, spec.step_size, platform, c_files
        )
        (tree / "modelDescription.xml").write_bytes(
            model_description(spec.specs, spec.variables, what, fmi_version)
        )
        archive = work / out.name
        _zip_directory(tree, archive)
        os.replace(archive, out)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out
