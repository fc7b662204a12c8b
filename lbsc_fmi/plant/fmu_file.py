"""An FMU file on disk, checked before anything is loaded: a zip with a valid model
description (fmpy's validation), FMI 2.0 or 3.0, a co-simulation interface and a binary for
this platform. Each problem is one :class:`~lbsc_fmi.errors.FmuFileError` saying what is wrong.
"""

from __future__ import annotations

import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import fmpy
from fmpy.model_description import ModelDescription, ScalarVariable

from lbsc_fmi.errors import FmuFileError

__all__ = ["FmuFile", "open_fmu"]

_SUPPORTED = ("2.0", "3.0")


@dataclass(frozen=True)
class FmuFile:
    """A checked FMU on disk: its model description and what identifies it."""

    path: Path
    model_description: ModelDescription
    fmi_version: str
    model_identifier: str
    token: str  # FMI 2 guid / FMI 3 instantiationToken
    sha256: str
    #: The co-simulation interface's providesDirectionalDerivative (FMI 2.0) /
    #: providesDirectionalDerivatives (FMI 3.0) flag; fmpy reads only the former.
    provides_directional_derivatives: bool = False

    @property
    def variables(self) -> dict[str, ScalarVariable]:
        return {v.name: v for v in self.model_description.modelVariables}


def _unsafe_member(name: str) -> bool:
    """An absolute path, a drive letter or a ``..`` component: unpacking it would write
    outside the directory the FMU is unpacked into."""
    parts = name.replace("\\", "/").split("/")
    return name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":") or ".." in parts


def open_fmu(path: str | Path) -> FmuFile:
    """Check that ``path`` is a co-simulation FMU fmpy can run here; FmuFileError says why not."""
    path = Path(path)
    if not path.is_file():
        raise FmuFileError(f"{path}: no such FMU file")
    if not zipfile.is_zipfile(path):
        raise FmuFileError(f"{path}: not a zip archive, so not an FMU")
    with zipfile.ZipFile(path) as archive:
        names = set(archive.namelist())
        unsafe = sorted(n for n in names if _unsafe_member(n))
        if unsafe:
            raise FmuFileError(
                f"{path}: refused: the archive has member(s) that would be unpacked outside its "
                f"directory: {', '.join(map(repr, unsafe[:5]))}"
            )
        if "modelDescription.xml" not in names:
            raise FmuFileError(f"{path}: not an FMU: no modelDescription.xml at the archive's root")
        try:
            root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        except ElementTree.ParseError as exc:
            raise FmuFileError(
                f"{path}: modelDescription.xml is broken: not well-formed XML ({exc})"
            ) from exc
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError) as exc:
            raise FmuFileError(f"{path}: a broken zip archive: {exc}") from None
        version = root.get("fmiVersion")
        if version not in _SUPPORTED:
            raise FmuFileError(
                f"{path}: FMI version {version!r} is not supported (supported: {', '.join(_SUPPORTED)})"
            )
        try:
            md = fmpy.read_model_description(path, validate=True)
        except Exception as exc:  # fmpy raises lxml errors, ValidationError or plain Exception
            raise FmuFileError(f"{path}: modelDescription.xml is broken: {exc}") from exc
        if md.coSimulation is None:
            raise FmuFileError(f"{path}: the FMU has no co-simulation interface")
        identifier = md.coSimulation.modelIdentifier
        platform = fmpy.platform if md.fmiVersion == "2.0" else fmpy.platform_tuple
        binary = f"binaries/{platform}/{identifier}{fmpy.sharedLibraryExtension}"
        if binary not in names:
            present = sorted(
                {n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2}
            )
            raise FmuFileError(
                f"{path}: no binary for this platform ({binary} is missing; binaries present: "
                f"{present or 'none'}); compile it from its sources, e.g. `fmpy compile {path.name}`"
            )
    token = md.guid if md.fmiVersion == "2.0" else md.instantiationToken
    cs = root.find("CoSimulation")
    flag = "providesDirectionalDerivative" + ("" if md.fmiVersion == "2.0" else "s")
    return FmuFile(
        path=path,
        model_description=md,
        fmi_version=md.fmiVersion,
        model_identifier=identifier,
        token=str(token),
        sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
        provides_directional_derivatives=cs is not None and cs.get(flag) in {"true", "1"},
    )
