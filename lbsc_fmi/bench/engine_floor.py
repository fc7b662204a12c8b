"""An engine's floor: what it costs per step when the controller FMU costs nothing.

:func:`floor_fmu` packs a controller FMU's own model description (its variables, value
references and model identifier) over the binary of ``fmus/EngineFloor``, which keeps what is
set, reads it back and computes nothing in ``doStep``. An engine steps it with the same calls
as the controller, so its cost per step is the engine's own: no controller FMU with that
interface can step faster in that engine. :func:`floor_ssp` puts it in an SSP loop in place of
one component.
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from pathlib import Path

from lbsc_fmi._resources import fmu_sources_dir
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.plant.fmu_file import read_fmu
from lbsc_fmi.plant.toolchain import (
    binary_platform,
    compile_library,
    compiler,
    shared_library_suffix,
)

__all__ = ["floor_fmu", "floor_ssp"]

_SOURCE = "engine_floor.c"
_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_DESCRIPTION = "modelDescription.xml"


def floor_fmu(fmu: Path, out: Path) -> Path:
    """Write to ``out`` the FMI 2.0 co-simulation ``fmu``'s model description over the
    EngineFloor binary; return ``out``."""
    description = read_fmu(fmu).model_description
    if description.fmiVersion != "2.0" or description.coSimulation is None:
        raise ConfigError(
            f"{fmu}: an engine floor takes an FMI 2.0 co-simulation FMU "
            f"(this one is FMI {description.fmiVersion})"
        )
    identifier = description.coSimulation.modelIdentifier
    binary = f"binaries/{binary_platform(2)}/{identifier}{shared_library_suffix()}"
    sources = fmu_sources_dir()
    with tempfile.TemporaryDirectory(prefix="lbsc-floor-") as tmp:
        staging = Path(tmp)
        shutil.copy2(sources / "EngineFloor" / "sources" / _SOURCE, staging / _SOURCE)
        for header in _HEADERS:
            shutil.copy2(sources / "third_party" / "fmi" / header, staging / header)
        library = staging / "build" / binary
        compile_library(compiler(), [_SOURCE], staging, library)
        with zipfile.ZipFile(fmu) as original:
            model_description = original.read(_DESCRIPTION)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(_DESCRIPTION, model_description)
            archive.write(library, binary)
    return out


def floor_ssp(ssp: Path, component: str, out: Path) -> Path:
    """Write to ``out`` a copy of the SSP archive ``ssp`` with ``component``'s FMU replaced by
    its floor (:func:`floor_fmu`); return ``out``."""
    member = f"resources/{component}.fmu"
    with zipfile.ZipFile(ssp) as original:
        if member not in original.namelist():
            raise ConfigError(f"{ssp}: no component {component!r} ({member})")
        with tempfile.TemporaryDirectory(prefix="lbsc-floor-") as tmp:
            own = Path(tmp) / "own.fmu"
            own.write_bytes(original.read(member))
            floor = floor_fmu(own, Path(tmp) / "floor.fmu")
            with zipfile.ZipFile(out, "w") as archive:
                for info in original.infolist():
                    if info.filename == member:
                        archive.write(floor, member, compress_type=zipfile.ZIP_STORED)
                    else:
                        archive.writestr(info, original.read(info.filename))
    return out
