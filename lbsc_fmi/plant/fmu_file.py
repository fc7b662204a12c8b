"""An FMU file on disk and its model description, read once: the one reader of an FMU's
``modelDescription.xml`` in lbsc-fmi.

:func:`read_fmu` checks the archive (a zip whose members all unpack inside its directory, with
a ``modelDescription.xml``) and reads the model description with fmpy's
``read_model_description`` (validated against the FMI schema), FMI 2.0 or 3.0. The result is
kept per file (path, inode, size and modification time), so every part of lbsc-fmi that needs
an FMU's description (the binding check, the slave, the exports) reads the file once per
process. :func:`open_fmu` adds what running the FMU here needs: a co-simulation interface and
a binary for this platform. Each problem is one :class:`~lbsc_fmi.errors.FmuFileError` saying
what is wrong.
"""

from __future__ import annotations

import functools
import hashlib
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
from fmpy.model_description import ModelDescription, ScalarVariable
from lxml.etree import XMLSyntaxError

from lbsc_fmi.errors import FmuFileError
from lbsc_fmi.plant.fmu_xml import Tag, decode, start_tags

__all__ = [
    "INITIAL_STATE_CAUSALITIES",
    "INITIAL_STATE_VARIABILITIES",
    "START_INITIALS",
    "TOOL",
    "FmuFile",
    "open_fmu",
    "read_fmu",
    "settable_before_initialization",
]

#: The ``initial`` of a variable whose start value the FMU takes before initialization (FMI
#: 2.0 and 3.0 alike: set in the instantiated state, before enterInitializationMode); one
#: with ``calculated`` is computed at initialization and a start value would be ignored.
START_INITIALS = ("exact", "approx")
#: What an initial-state variable may be besides a continuous state: the causalities and
#: variabilities of a state-like quantity a tool gives a start value
INITIAL_STATE_CAUSALITIES = ("output", "local")
INITIAL_STATE_VARIABILITIES = ("continuous", "discrete")

_SUPPORTED = ("2.0", "3.0")
#: The tool name of lbsc-fmi's own annotation in a model description.
TOOL = "lbsc-fmi"
_MODEL_DESCRIPTION = "modelDescription.xml"


@dataclass(frozen=True)
class FmuFile:
    """A checked FMU on disk: its model description and what identifies it."""

    path: Path
    model_description: ModelDescription
    fmi_version: str
    token: str  # FMI 2 guid / FMI 3 instantiationToken
    sha256: str
    #: The co-simulation interface's providesDirectionalDerivative (FMI 2.0) /
    #: providesDirectionalDerivatives (FMI 3.0) flag; fmpy reads only the former.
    provides_directional_derivatives: bool = False
    #: The archive's member names.
    members: frozenset[str] = frozenset()
    #: lbsc-fmi's annotation (FMI 2.0 ``VendorAnnotations/Tool[@name="lbsc-fmi"]``, FMI 3.0
    #: ``Annotations/Annotation[@type="lbsc-fmi"]``): element name -> its attributes (the first
    #: of each name). fmpy does not read annotations.
    tool_annotation: Mapping[str, Mapping[str, str]] = field(default_factory=dict)

    @property
    def variables(self) -> dict[str, ScalarVariable]:
        return {v.name: v for v in self.model_description.modelVariables}

    @property
    def continuous_states(self) -> frozenset[str]:
        """The names of the continuous states: the variables a ``derivative`` attribute
        points at (FMI 2.0 Derivatives, FMI 3.0 ContinuousStateDerivative)."""
        return frozenset(
            v.derivative.name
            for v in self.model_description.modelVariables
            if isinstance(v.derivative, ScalarVariable)
        )

    @property
    def model_identifier(self) -> str:
        """The co-simulation interface's model identifier (else the model's one)."""
        cs = self.model_description.coSimulation
        return str(cs.modelIdentifier if cs is not None else self.model_description.modelIdentifier)


def settable_before_initialization(variable: ScalarVariable, states: frozenset[str]) -> bool:
    """Whether a master may set ``variable`` before initialization: a parameter or an input,
    or an initial-state variable (an output, a local or one of the continuous ``states``,
    continuous or discrete, whose ``initial`` is exact or approx)."""
    if variable.causality in ("parameter", "input"):
        return True
    return (
        (variable.causality in INITIAL_STATE_CAUSALITIES or variable.name in states)
        and variable.variability in INITIAL_STATE_VARIABILITIES
        and variable.initial in START_INITIALS
    )


def _unsafe_member(name: str) -> bool:
    """An absolute path, a drive letter or a ``..`` component: unpacking it would write
    outside the directory the FMU is unpacked into."""
    parts = name.replace("\\", "/").split("/")
    return name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":") or ".." in parts


def read_fmu(path: str | Path) -> FmuFile:
    """The FMU ``path`` and its model description, read once per file and process;
    FmuFileError says why it is not a readable FMI 2.0 / 3.0 FMU."""
    path = Path(path)
    if not path.is_file():
        raise FmuFileError(f"{path}: no such FMU file")
    st = path.stat()
    return _read(str(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


@functools.lru_cache(maxsize=64)
def _read(name: str, *identity: int) -> FmuFile:
    """``identity`` (device, inode, size, mtime, ctime) makes a changed file a new entry."""
    path = Path(name)
    if not zipfile.is_zipfile(path):
        raise FmuFileError(f"{path}: not a zip archive, so not an FMU")
    with zipfile.ZipFile(path) as archive:
        names = frozenset(archive.namelist())
        unsafe = sorted(n for n in names if _unsafe_member(n))
        if unsafe:
            raise FmuFileError(
                f"{path}: refused: the archive has member(s) that would be unpacked outside its "
                f"directory: {', '.join(map(repr, unsafe[:5]))}"
            )
        if _MODEL_DESCRIPTION not in names:
            raise FmuFileError(f"{path}: not an FMU: no modelDescription.xml at the archive's root")
        try:
            xml = archive.read(_MODEL_DESCRIPTION)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError) as exc:
            raise FmuFileError(f"{path}: a broken zip archive: {exc}") from None
    version, cs_flags, annotation = _raw_facts(xml)
    try:
        md = fmpy.read_model_description(path, validate=True)
    except XMLSyntaxError as exc:
        raise FmuFileError(
            f"{path}: modelDescription.xml is broken: not well-formed XML ({exc})"
        ) from exc
    except Exception as exc:  # fmpy raises ValidationError or plain Exception
        _check_version(path, version)  # fmpy fails on an FMI version it reads otherwise
        raise FmuFileError(f"{path}: modelDescription.xml is broken: {exc}") from exc
    _check_version(path, md.fmiVersion)
    flag = "providesDirectionalDerivative" + ("" if md.fmiVersion == "2.0" else "s")
    token = md.guid if md.fmiVersion == "2.0" else md.instantiationToken
    return FmuFile(
        path=path,
        model_description=md,
        fmi_version=md.fmiVersion,
        token=str(token),
        sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
        provides_directional_derivatives=cs_flags.get(flag) in {"true", "1"},
        members=names,
        tool_annotation=annotation,
    )


def _check_version(path: Path, version: str | None) -> None:
    if version not in _SUPPORTED:
        raise FmuFileError(
            f"{path}: FMI version {version!r} is not supported (supported: {', '.join(_SUPPORTED)})"
        )


def _raw_facts(
    xml: bytes,
) -> tuple[str | None, dict[str, str], dict[str, dict[str, str]]]:
    """From the raw text, what fmpy's object model does not keep: the root's fmiVersion (for
    the message when fmpy refuses the file), the CoSimulation element's attributes and
    lbsc-fmi's annotation."""
    version: str | None = None
    cs: dict[str, str] = {}
    annotation: dict[str, dict[str, str]] = {}
    try:
        text = decode(xml, errors="replace")
    except LookupError:  # an unknown encoding: fmpy says what is wrong with the file
        return version, cs, annotation
    for tag in start_tags(text):
        if tag.parent is None:
            version = tag.attributes.get("fmiVersion")
        elif tag.path[1:] == ("CoSimulation",) and not cs:
            cs = tag.attributes
        elif len(tag.path) == 4 and _is_ours(tag.parent):
            annotation.setdefault(tag.name, tag.attributes)
    return version, cs, annotation


def _is_ours(owner: Tag) -> bool:
    """A ``Tool name="lbsc-fmi"`` in VendorAnnotations or an ``Annotation type="lbsc-fmi"`` in
    Annotations, each a child of the root."""
    if owner.path[1:] == ("VendorAnnotations", "Tool"):
        return owner.attributes.get("name") == TOOL
    if owner.path[1:] == ("Annotations", "Annotation"):
        return owner.attributes.get("type") == TOOL
    return False


def open_fmu(fmu: str | Path | FmuFile) -> FmuFile:
    """Check that ``fmu`` (a path, or a file :func:`read_fmu` read) is a co-simulation FMU
    fmpy can run here; FmuFileError says why not."""
    file = fmu if isinstance(fmu, FmuFile) else read_fmu(fmu)
    path, md = file.path, file.model_description
    if md.coSimulation is None:
        raise FmuFileError(f"{path}: the FMU has no co-simulation interface")
    platform = fmpy.platform if md.fmiVersion == "2.0" else fmpy.platform_tuple
    binary = f"binaries/{platform}/{file.model_identifier}{fmpy.sharedLibraryExtension}"
    if binary not in file.members:
        present = sorted(
            {
                n.split("/")[1]
                for n in file.members
                if n.startswith("binaries/") and n.count("/") >= 2
            }
        )
        raise FmuFileError(
            f"{path}: no binary for this platform ({binary} is missing; binaries present: "
            f"{present or 'none'}); compile it from its sources, e.g. `fmpy compile {path.name}`"
        )
    return file
