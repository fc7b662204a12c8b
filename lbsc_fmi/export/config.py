"""What an exported FMU carries: the problem, the controller, the scenario, the interface.

An export writes one :class:`ControllerExport` as JSON into the FMU's resources; the FMU's
runtime (:mod:`lbsc_fmi.export.runtime`) reads it back. The controller design values become
FMU parameters (:class:`DesignParameter`), named by their path in the scenario's design
section (``design.clf_rate``, ``design.gp.window``), with the unit and range the scenario
schema states for them.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from lbsc_fmi.errors import ConfigError

__all__ = [
    "CONFIG_FILE",
    "FORMAT",
    "ControllerExport",
    "DesignParameter",
    "apply_design",
    "design_parameters",
    "read_document",
]

CONFIG_FILE = "lbsc_export.json"
FORMAT = 1

ParameterKind = Literal["Real", "Integer", "Boolean"]


@dataclass(frozen=True)
class DesignParameter:
    """One controller design value as an FMU parameter."""

    name: str  # design.<field>[.<field>]
    kind: ParameterKind
    value: float | int | bool
    unit: str | None = None
    min: float | None = None  # inclusive, as FMI states them; the *_strict flags say when a
    max: float | None = None  # bound itself is not allowed
    min_strict: bool = False
    max_strict: bool = False
    doc: str = ""

    def problem(self, value: Any) -> str | None:
        """What is wrong with ``value`` for this parameter, or None."""
        if self.kind == "Boolean":
            return None
        try:
            number = float(value)
        except (TypeError, ValueError):
            return f"{self.name}: {value!r} is not a number"
        if not math.isfinite(number):
            return f"{self.name}: must be finite, got {value!r}"
        low, high = self.min, self.max
        if low is not None and (number < low or (self.min_strict and number == low)):
            return f"{self.name}: must be {'>' if self.min_strict else '>='} {low}, got {value!r}"
        if high is not None and (number > high or (self.max_strict and number == high)):
            return f"{self.name}: must be {'<' if self.max_strict else '<='} {high}, got {value!r}"
        return None

    def description(self) -> str:
        parts = [self.doc] if self.doc else []
        if self.min_strict:
            parts.append(f"must be > {self.min}")
        if self.max_strict:
            parts.append(f"must be < {self.max}")
        return "; ".join(parts) or f"controller design value {self.name}"


def design_parameters(design: Any, prefix: str = "design") -> tuple[DesignParameter, ...]:
    """Every number of a design dataclass tree (None-valued options are left out)."""
    out: list[DesignParameter] = []
    for field in dataclasses.fields(design):
        value = getattr(design, field.name)
        name = f"{prefix}.{field.name}"
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.extend(design_parameters(value, name))
            continue
        if isinstance(value, bool):
            kind: ParameterKind = "Boolean"
        elif isinstance(value, int):
            kind = "Integer"
        elif isinstance(value, float):
            kind = "Real"
        else:
            continue
        meta = field.metadata
        # (spec() states every bound key, None when not given)
        low = meta.get("ge") if meta.get("ge") is not None else meta.get("gt")
        high = meta.get("le") if meta.get("le") is not None else meta.get("lt")
        out.append(
            DesignParameter(
                name=name,
                kind=kind,
                value=value,
                unit=meta.get("unit"),
                min=None if kind == "Boolean" else low,
                max=None if kind == "Boolean" else high,
                min_strict=meta.get("gt") is not None,
                max_strict=meta.get("lt") is not None,
                doc=meta.get("doc", ""),
            )
        )
    return tuple(out)


def apply_design(design: Any, values: Mapping[str, Any], prefix: str = "design") -> Any:
    """The design with the given parameter values (names as :func:`design_parameters`)."""
    changes: dict[str, Any] = {}
    for field in dataclasses.fields(design):
        name = f"{prefix}.{field.name}"
        current = getattr(design, field.name)
        if dataclasses.is_dataclass(current) and not isinstance(current, type):
            changed = apply_design(current, values, name)
            if changed is not current:
                changes[field.name] = changed
        elif name in values:
            value = values[name]
            if isinstance(current, bool):
                value = bool(value)
            elif isinstance(current, int):
                value = int(value)
            else:
                value = float(value)
                if not math.isfinite(value):
                    raise ConfigError(f"{name}: must be finite, got {value!r}")
            if value != current:
                changes[field.name] = value
    return dataclasses.replace(design, **changes) if changes else design


@dataclass(frozen=True)
class ControllerExport:
    """The JSON document an exported controller FMU reads at instantiation."""

    problem: str  # a problem name, or "file:<name in resources>"
    controller: str
    scenario: dict[str, Any]  # the scenario, as scenario_to_dict writes it
    measurements: tuple[str, ...]
    inputs: tuple[str, ...]
    # the record columns the FMU outputs besides the inputs (record.schema.diagnostics_layout)
    diagnostics: tuple[str, ...]
    initial_outputs: tuple[float, ...]  # the plant's measured outputs at t = 0
    control_period: float
    lbsc_fmi_version: str
    python_version: str
    # measurements the plant computes from its state alone (empty: not known, watch all)
    state_outputs: tuple[str, ...] = ()
    # the scenario's reference input kind (lbsc_fmi.scenario.reference): kinds problem and
    # signal the FMU computes from the scenario; for kind fmu the scenario holds none and
    # the FMU has the inputs reference_inputs (one per controlled input, in input order)
    reference: str = "none"
    reference_inputs: tuple[str, ...] = ()
    # kind fmu: the nominal controller it was exported with (its file name, inputs, outputs
    # and parameters as the scenario states them), for the reader
    nominal: dict[str, Any] = dataclasses.field(default_factory=dict)
    format: int = FORMAT

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), indent=1, allow_nan=True)

    @classmethod
    def read(cls, path: Path) -> ControllerExport:
        data = read_document(path, "export")
        fields = {f.name for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in data.items() if k in fields
        }
        return cls(**kwargs)


def read_document(path: Path, what: str) -> dict[str, Any]:
    """A JSON document an export wrote into an FMU's resources, in this lbsc-fmi's format."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{path}: not a readable lbsc-fmi {what} ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else None
        raise ConfigError(f"{path}: {what} format {found!r}; this lbsc-fmi reads {FORMAT}")
    return data


def unique(names: Sequence[str], what: str) -> None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise ConfigError(f"{what}: the FMU variable name {name!r} occurs twice")
        seen.add(name)
