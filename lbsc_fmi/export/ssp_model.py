"""The parts of an SSP system as lbsc-fmi writes it: components, connectors and connections,
read from and checked against each component's FMU before anything is written
(:func:`lbsc_fmi.export.ssp.write_ssp`)."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, cast

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.export.ssp_check import TYPES
from lbsc_fmi.plant.fmu_file import read_fmu

__all__ = [
    "ConnectorKind",
    "ConnectorType",
    "FmuInfo",
    "ParameterValue",
    "SspComponent",
    "SspConnection",
    "SspConnector",
    "connectors_of",
]

ConnectorKind = Literal["input", "output", "parameter"]
ConnectorType = Literal["Real", "Integer", "Boolean", "String"]
ParameterValue = float | int | bool | str


_KINDS = ("input", "output", "parameter")
#: FMI 2 and FMI 3 variable types -> SSP connector types.
SSP_TYPE: Mapping[str, ConnectorType] = {
    "Real": "Real",
    "Float32": "Real",
    "Float64": "Real",
    "Integer": "Integer",
    **dict.fromkeys(
        ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64"), "Integer"
    ),
    "Boolean": "Boolean",
    "String": "String",
}
_INT32 = (-(2**31), 2**31 - 1)  # ssv:Integer/@value is an xs:int
_MIN_STEP = 1e-9  # libcosim's time grid is whole nanoseconds
_BAD_COMPONENT_CHARS = re.compile(r"[./\\\x00-\x1f]")
BASE_UNIT_FIELDS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad", "factor", "offset")


@dataclass(frozen=True)
class SspConnector:
    """A connector of a component: an FMU variable by name, with its SSP kind, type and unit."""

    name: str
    kind: ConnectorKind
    type: ConnectorType
    unit: str | None = None


@dataclass(frozen=True)
class SspComponent:
    """An FMU in the system; ``parameters`` become its inline ParameterBinding values."""

    name: str
    fmu: Path
    connectors: tuple[SspConnector, ...]
    parameters: Mapping[str, ParameterValue] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # A read-only copy: the caller's dict may change after construction.
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))
        object.__setattr__(self, "connectors", tuple(self.connectors))


@dataclass(frozen=True)
class SspConnection:
    """Output ``start_element.start_connector`` drives input ``end_element.end_connector``."""

    start_element: str
    start_connector: str
    end_element: str
    end_connector: str


# ----------------------------------------------------------------------------------------------
# The FMU side: variables and unit definitions
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FmuInfo:
    variables: Mapping[str, Any]  # name -> fmpy ModelVariable
    units: Mapping[str, tuple[float, ...]]  # unit name -> BaseUnit exponents, factor, offset


def fmu_info(fmu: Path) -> FmuInfo:
    """What the SSP needs of ``fmu``'s model description (FmuFileError: not a readable FMU)."""
    md = read_fmu(fmu).model_description
    units = {}
    for unit in md.unitDefinitions:
        base = unit.baseUnit
        units[unit.name] = tuple(
            float(getattr(base, f)) if base is not None else (1.0 if f == "factor" else 0.0)
            for f in BASE_UNIT_FIELDS
        )
    return FmuInfo({v.name: v for v in md.modelVariables}, units)


def _unit_of(variable: Any) -> str | None:
    unit = variable.unit
    if unit is None and variable.declaredType is not None:
        unit = variable.declaredType.unit
    return cast("str | None", unit)


def _connector(fmu: Path, variable: Any) -> SspConnector:
    ssp_type = SSP_TYPE.get(variable.type)
    if ssp_type is None:
        raise ConfigError(
            f"variable {variable.name!r} of {fmu} has type {variable.type}, which an SSP "
            f"connector cannot carry here (one of Real, Integer, Boolean, String)"
        )
    if variable.causality not in _KINDS:
        raise ConfigError(
            f"variable {variable.name!r} of {fmu} has causality {variable.causality}, "
            f"not input, output or parameter"
        )
    return SspConnector(variable.name, variable.causality, ssp_type, _unit_of(variable))


def _connectors(fmu: Path, info: FmuInfo, names: Iterable[str]) -> tuple[SspConnector, ...]:
    names = list(names)
    missing = [n for n in names if n not in info.variables]
    if missing:
        raise ConfigError(f"{fmu} has no variable {', '.join(map(repr, missing))}")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ConfigError(f"connector names repeated for {fmu}: {', '.join(duplicates)}")
    return tuple(_connector(fmu, info.variables[n]) for n in names)


def connectors_of(fmu: Path, names: Iterable[str]) -> tuple[SspConnector, ...]:
    """Connectors for the named variables of ``fmu`` (FMI 2 or 3), with kind, type and unit
    from its modelDescription; a name the FMU does not have raises ConfigError."""
    fmu = Path(fmu)
    return _connectors(fmu, fmu_info(fmu), names)


# ----------------------------------------------------------------------------------------------
# Validation of the inputs of write_ssp
# ----------------------------------------------------------------------------------------------


def check_times(step_size: float, stop_time: float, start_time: float) -> None:
    for label, value in (
        ("step_size", step_size),
        ("stop_time", stop_time),
        ("start_time", start_time),
    ):
        if not math.isfinite(value):
            raise ConfigError(f"{label} must be finite, got {value!r}")
    if not step_size >= _MIN_STEP:
        raise ConfigError(
            f"step_size must be >= {_MIN_STEP} s (libcosim's 1 ns grid), got {step_size!r}"
        )
    if not stop_time > start_time:
        raise ConfigError(f"stop_time {stop_time!r} must be after start_time {start_time!r}")


def check_component_names(components: Sequence[SspComponent]) -> None:
    if not components:
        raise ConfigError("an SSP system needs at least one component")
    seen: set[str] = set()
    for c in components:
        if not c.name or c.name.strip() != c.name:
            raise ConfigError(f"component name {c.name!r} is empty or has surrounding whitespace")
        if _BAD_COMPONENT_CHARS.search(c.name):
            raise ConfigError(
                f"component name {c.name!r} contains '.', a path separator or a control character"
            )
        if c.name in seen:
            raise ConfigError(f"component name {c.name!r} is used twice")
        seen.add(c.name)


def check_component(component: SspComponent, info: FmuInfo) -> None:
    _check_connectors(component, info)
    _check_parameters(component, info)


def _check_connectors(component: SspComponent, info: FmuInfo) -> None:
    where = f"component {component.name!r}"
    expected = _connectors(component.fmu, info, (c.name for c in component.connectors))
    for given, actual in zip(component.connectors, expected, strict=True):
        if given.kind not in _KINDS or given.type not in TYPES:
            raise ConfigError(
                f"{where}: connector {given.name!r} has kind {given.kind!r} / type {given.type!r}"
            )
        for label, declared, found in (
            ("kind", given.kind, actual.kind),
            ("type", given.type, actual.type),
        ):
            if declared != found:
                raise ConfigError(
                    f"{where}: connector {given.name!r} is declared {label} {declared} but the FMU "
                    f"variable's is {found}"
                )
        if given.unit is not None and given.unit not in info.units:
            raise ConfigError(
                f"{where}: unit {given.unit!r} of connector {given.name!r} is not in the "
                f"UnitDefinitions of {component.fmu} (pass unit=None to leave it out)"
            )


def _check_parameters(component: SspComponent, info: FmuInfo) -> None:
    where = f"component {component.name!r}"
    for name, value in component.parameters.items():
        variable = info.variables.get(name)
        if variable is None:
            raise ConfigError(f"{where}: parameter {name!r} is not a variable of {component.fmu}")
        if variable.causality not in ("parameter", "input"):
            # libcosim applies parameter values to these two causalities only
            raise ConfigError(
                f"{where}: parameter {name!r} has causality {variable.causality}, "
                f"not parameter or input"
            )
        parameter_text(where, name, SSP_TYPE.get(variable.type, variable.type), value)


def parameter_text(where: str, name: str, ssp_type: str, value: object) -> str:
    """The ssv value attribute of ``value`` for an FMU variable of ``ssp_type``."""
    bad = ConfigError(
        f"{where}: parameter {name!r} = {value!r} does not fit its {ssp_type} variable"
    )
    if ssp_type == "Real":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad
        if not math.isfinite(value):
            raise ConfigError(f"{where}: parameter {name!r} must be finite, got {value!r}")
        return repr(float(value))
    if ssp_type == "Integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad
        if not _INT32[0] <= value <= _INT32[1]:
            raise ConfigError(f"{where}: parameter {name!r} = {value} is outside the 32-bit range")
        return str(value)
    if ssp_type == "Boolean":
        if not isinstance(value, bool):
            raise bad
        return "true" if value else "false"
    if ssp_type == "String":
        if not isinstance(value, str):
            raise bad
        return value
    raise ConfigError(
        f"{where}: parameter {name!r} has type {ssp_type}, which SSP values cannot carry"
    )


def check_connections(
    components: Sequence[SspComponent], connections: Sequence[SspConnection]
) -> None:
    declared = {(c.name, k.name): k for c in components for k in c.connectors}
    component_names = {c.name for c in components}
    driven: set[tuple[str, str]] = set()
    for conn in connections:
        label = f"connection {conn.start_element}.{conn.start_connector} -> {conn.end_element}.{conn.end_connector}"
        ends = (
            (conn.start_element, conn.start_connector, "output"),
            (conn.end_element, conn.end_connector, "input"),
        )
        for element, connector, kind in ends:
            if element not in component_names:
                raise ConfigError(f"{label}: no component {element!r}")
            found = declared.get((element, connector))
            if found is None:
                raise ConfigError(
                    f"{label}: component {element!r} declares no connector {connector!r}"
                )
            if found.kind != kind:
                raise ConfigError(
                    f"{label}: {element}.{connector} is an {found.kind}, not an {kind}"
                )
        start = declared[(conn.start_element, conn.start_connector)]
        end = declared[(conn.end_element, conn.end_connector)]
        if start.type != end.type:
            raise ConfigError(f"{label}: connects a {start.type} to a {end.type}")
        if (conn.end_element, conn.end_connector) in driven:
            raise ConfigError(
                f"{label}: input {conn.end_element}.{conn.end_connector} is already connected"
            )
        driven.add((conn.end_element, conn.end_connector))


def used_units(
    components: Sequence[SspComponent], infos: Mapping[str, FmuInfo]
) -> dict[str, tuple[float, ...]]:
    units: dict[str, tuple[float, ...]] = {}
    for c in components:
        for k in c.connectors:
            if k.unit is None:
                continue
            definition = infos[c.name].units[k.unit]
            if units.setdefault(k.unit, definition) != definition:
                raise ConfigError(
                    f"unit {k.unit!r} is defined differently in the FMU of {c.name!r}"
                )
    return units
