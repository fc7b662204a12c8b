"""Bake start values into a copy of a built-in plant FMU.

FMPy's SSP runner ignores an SSP's ParameterBindings, so a scenario's plant parameters and
initial state must be the FMU's own defaults. A plant FMU that declares the vendor annotation

    FMI 2.0: <VendorAnnotations><Tool name="lbsc-fmi"><StartValues resource="start_values.txt"/>
    FMI 3.0: <Annotations><Annotation type="lbsc-fmi"><StartValues resource="start_values.txt"/>

reads ``resources/start_values.txt`` (``valueReference value`` per line) when it is instantiated
and reset and starts from those values (see ``fmus/README.md``). :func:`bake_start_values`
writes that file into a copy of the FMU and rewrites the ``start`` attributes of the same
variables in ``modelDescription.xml`` (edited in place, byte for byte outside them).

The FMU's model description is read as everywhere in lbsc-fmi, once per file
(:func:`lbsc_fmi.plant.fmu_file.read_fmu`); the edit finds the tags it changes in the raw text
(:mod:`lbsc_fmi.plant.fmu_xml`).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from lbsc_fmi.errors import ConfigError, FmuFileError
from lbsc_fmi.plant.fmu_file import FmuFile, read_fmu
from lbsc_fmi.plant.fmu_xml import encoding, start_tags

__all__ = ["START_VALUES_RESOURCE", "bake_start_values", "bakeable_variables"]

#: The resource the FMU reads its baked start values from (fixed in ``fmu_core.c``).
START_VALUES_RESOURCE = "start_values.txt"
_TOOL = "lbsc-fmi"  # = lbsc_fmi.plant.fmu_file.TOOL, the annotation's owner
_MODEL_DESCRIPTION = "modelDescription.xml"
_RESOURCE_ENTRY = f"resources/{START_VALUES_RESOURCE}"
_REAL_TYPES = {2: ("Real",), 3: ("Float64",)}
_TYPE_ELEMENTS_FMI2 = ("Real", "Integer", "Boolean", "String", "Enumeration")
_START_ATTRIBUTE = re.compile(r"(\s)start(\s*=\s*)(\"[^\"]*\"|'[^']*')")


@dataclass(frozen=True)
class _Variable:
    name: str
    value_reference: int
    causality: str
    variability: str
    initial: str | None
    type: str  # the type element: Real / Float64 / Integer / ...
    index: int  # position among the model variables, in file order


@dataclass(frozen=True)
class _ModelDescription:
    fmi_version: int
    model_name: str
    resource: str | None  # of the lbsc-fmi StartValues annotation; None without one
    variables: tuple[_Variable, ...]

    def by_name(self) -> dict[str, _Variable]:
        return {variable.name: variable for variable in self.variables}


# ----------------------------------------------------------------------------------------------
# Public API
# ----------------------------------------------------------------------------------------------


def bakeable_variables(fmu: Path) -> dict[str, str]:
    """The variables of ``fmu`` that :func:`bake_start_values` accepts: name -> causality, in
    file order (empty when the FMU does not declare support for baked start values)."""
    description = _parse(read_fmu(fmu))
    if description.resource != START_VALUES_RESOURCE:
        return {}
    return {v.name: v.causality for v in description.variables if _can_bake(v, description)}


def bake_start_values(fmu: Path, values: Mapping[str, float], out: Path) -> Path:
    """Copy ``fmu`` to ``out`` with ``values`` (variable name -> value) as its start values.

    The copy has ``resources/start_values.txt`` (the values already baked into ``fmu``, if any,
    updated with ``values``) and the ``start`` attribute of each named variable rewritten in
    ``modelDescription.xml``. ``out`` is written atomically (a temporary file in its directory,
    then renamed); ``out`` may be ``fmu``. Raises :class:`~lbsc_fmi.errors.ConfigError` naming
    the variable for a name that is not in the FMU, a variable that cannot be set before
    initialization, a non-finite value, and for an FMU that does not declare support;
    :class:`~lbsc_fmi.errors.FmuFileError` when ``fmu`` is not a readable FMU.
    """
    fmu, out = Path(fmu), Path(out)
    description = _parse(read_fmu(fmu))
    _require_support(description, fmu)
    checked = _check_values(description, values, fmu)
    infos, contents = _archive_entries(fmu)
    baked = _read_baked(contents.get(_RESOURCE_ENTRY), fmu)
    baked.update({v.value_reference: (v.name, value) for v, value in checked})
    contents[_MODEL_DESCRIPTION] = _rewrite_starts(
        contents[_MODEL_DESCRIPTION], description, checked, fmu
    )
    contents[_RESOURCE_ENTRY] = _start_values_text(baked)
    if _RESOURCE_ENTRY not in {info.filename for info in infos}:
        infos.append(_new_entry(_RESOURCE_ENTRY))
    _write_zip_atomically(out, infos, contents)
    return out


# ----------------------------------------------------------------------------------------------
# Reading the FMU
# ----------------------------------------------------------------------------------------------


def _archive_entries(fmu: Path) -> tuple[list[zipfile.ZipInfo], dict[str, bytes]]:
    try:
        with zipfile.ZipFile(fmu) as archive:
            infos = archive.infolist()
            contents = {info.filename: archive.read(info) for info in infos if not info.is_dir()}
    except (OSError, zipfile.BadZipFile) as exc:
        raise FmuFileError(f"cannot read the FMU {fmu}: {exc}") from exc
    if _MODEL_DESCRIPTION not in contents:
        raise FmuFileError(f"{fmu} has no {_MODEL_DESCRIPTION}")
    return infos, contents


def _parse(file: FmuFile) -> _ModelDescription:
    md = file.model_description
    variables = (
        _Variable(
            name=v.name,
            value_reference=int(v.valueReference),
            causality=str(v.causality),
            variability=str(v.variability),
            initial=v.initial,
            type=str(v.type),
            index=index,
        )
        for index, v in enumerate(md.modelVariables)
    )
    return _ModelDescription(
        fmi_version=2 if file.fmi_version == "2.0" else 3,
        model_name=str(md.modelName or file.path.name),
        resource=file.tool_annotation.get("StartValues", {}).get("resource"),
        variables=tuple(variables),
    )


def _require_support(description: _ModelDescription, fmu: Path) -> None:
    resource = description.resource
    if resource is None:
        raise ConfigError(
            f"{fmu} ({description.model_name}) does not support baked start values: its "
            f"{_MODEL_DESCRIPTION} has no {_TOOL} StartValues annotation"
        )
    if resource != START_VALUES_RESOURCE:
        raise ConfigError(
            f"{fmu} ({description.model_name}) declares start values in the resource "
            f"{resource!r}; only {START_VALUES_RESOURCE!r} is supported"
        )


def _can_bake(variable: _Variable, description: _ModelDescription) -> bool:
    """A real variable that can be set before initialization and is not a constant."""
    if variable.type not in _REAL_TYPES[description.fmi_version]:
        return False
    if variable.variability == "constant":
        return False
    if variable.causality in ("parameter", "input"):
        return True
    return variable.causality not in (
        "independent",
        "calculatedParameter",
    ) and variable.initial in (
        "exact",
        "approx",
    )


def _check_values(
    description: _ModelDescription, values: Mapping[str, float], fmu: Path
) -> list[tuple[_Variable, float]]:
    variables = description.by_name()
    checked = []
    for name, raw in values.items():
        variable = variables.get(name)
        if variable is None:
            raise ConfigError(f"{fmu} ({description.model_name}) has no variable {name!r} to bake")
        if not _can_bake(variable, description):
            raise ConfigError(
                f"variable {name!r} of {fmu} ({description.model_name}) cannot be baked: it is "
                f"a {variable.type} with causality {variable.causality!r}, variability "
                f"{variable.variability!r}, initial {variable.initial!r}; only real parameters, "
                'inputs and initial="exact"/"approx" variables can'
            )
        value = _as_float(name, raw, fmu)
        checked.append((variable, value))
    return checked


def _as_float(name: str, raw: object, fmu: Path) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float):
        raise ConfigError(f"start value of {name!r} for {fmu}: expected a number, got {raw!r}")
    value = float(raw)
    if not math.isfinite(value):
        raise ConfigError(f"start value of {name!r} for {fmu}: must be finite, got {value!r}")
    return value


def _read_baked(data: bytes | None, fmu: Path) -> dict[int, tuple[str, float]]:
    """The pairs of an existing ``start_values.txt`` (vr -> (name comment, value))."""
    baked: dict[int, tuple[str, float]] = {}
    if data is None:
        return baked
    for number, line in enumerate(data.decode("utf-8", errors="replace").splitlines(), 1):
        pair, _, comment = line.partition("#")
        fields = pair.split()
        if not fields:
            continue
        try:
            vr, value = int(fields[0]), float(fields[1])
            if len(fields) != 2:
                raise ValueError(line)
        except (IndexError, ValueError):
            raise ConfigError(
                f"{fmu}: {_RESOURCE_ENTRY}, line {number}, is malformed: {line!r}"
            ) from None
        baked[vr] = (comment.strip(), value)
    return baked


# ----------------------------------------------------------------------------------------------
# Writing the copy
# ----------------------------------------------------------------------------------------------


def _start_values_text(baked: Mapping[int, tuple[str, float]]) -> bytes:
    lines = [
        f"# Start values baked by {_TOOL} (lbsc_fmi.export.bake): one 'valueReference value'",
        "# per line, applied at instantiation and reset. The modelDescription.xml start",
        "# attributes say the same.",
    ]
    for vr in sorted(baked):
        name, value = baked[vr]
        comment = " ".join(name.split())  # one line, whatever the name holds
        lines.append(f"{vr} {value:.17g}" + (f"  # {comment}" if comment else ""))
    return ("\n".join(lines) + "\n").encode("utf-8")


def _type_tags(text: str, description: _ModelDescription) -> list[re.Match[str]]:
    """Start tags holding each variable's ``start``, in file order (index = _Variable.index):
    ``ModelVariables/ScalarVariable/<type>`` (FMI 2.0) or ``ModelVariables/<type>`` (FMI 3.0)."""
    fmi2 = description.fmi_version == 2
    parents = ("ModelVariables", "ScalarVariable") if fmi2 else ("ModelVariables",)
    return [
        tag.match
        for tag in start_tags(text)
        if tag.path[1:-1] == parents and (not fmi2 or tag.name in _TYPE_ELEMENTS_FMI2)
    ]


def _with_start(tag: re.Match[str], value: float) -> str:
    text = tag.group(0)
    attrs_start, attrs_end = tag.start("attrs") - tag.start(), tag.end("attrs") - tag.start()
    attrs = text[attrs_start:attrs_end]
    new_attrs, count = _START_ATTRIBUTE.subn(
        lambda m: f'{m.group(1)}start{m.group(2)}"{value!r}"', attrs
    )
    if count == 0:
        new_attrs = f'{attrs} start="{value!r}"'
    return text[:attrs_start] + new_attrs + text[attrs_end:]


def _rewrite_starts(
    xml: bytes,
    description: _ModelDescription,
    checked: list[tuple[_Variable, float]],
    fmu: Path,
) -> bytes:
    declared = encoding(xml)
    try:
        text = xml.decode(declared)
    except (LookupError, UnicodeDecodeError) as exc:
        raise FmuFileError(
            f"{fmu}: cannot decode {_MODEL_DESCRIPTION} as {declared}: {exc}"
        ) from exc
    tags = _type_tags(text, description)
    if len(tags) != len(description.variables):
        raise FmuFileError(
            f"{fmu}: found {len(tags)} variable type elements in {_MODEL_DESCRIPTION}, expected "
            f"{len(description.variables)}; cannot edit it in place"
        )
    edits = sorted(((tags[v.index], value) for v, value in checked), key=lambda e: e[0].start())
    pieces, position = [], 0
    for tag, value in edits:
        pieces += [text[position : tag.start()], _with_start(tag, value)]
        position = tag.end()
    pieces.append(text[position:])
    return "".join(pieces).encode(declared)


def _new_entry(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, (1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    return info


def _write_zip_atomically(
    out: Path, infos: list[zipfile.ZipInfo], contents: Mapping[str, bytes]
) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    try:
        with os.fdopen(handle, "wb") as stream, zipfile.ZipFile(stream, "w") as archive:
            for info in infos:
                data = b"" if info.is_dir() else contents[info.filename]
                archive.writestr(_copy_entry(info), data)
        os.replace(temporary, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def _copy_entry(info: zipfile.ZipInfo) -> zipfile.ZipInfo:
    """A fresh entry with the name, time, compression and permissions of ``info``."""
    copy = zipfile.ZipInfo(info.filename, info.date_time)
    copy.compress_type = info.compress_type
    copy.external_attr = info.external_attr
    copy.create_system = info.create_system
    copy.comment = info.comment
    return copy
