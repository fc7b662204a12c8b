"""Scenario files: TOML in, validated typed scenario out, and back (atomically).

Loading validates every key against the scenario type (:mod:`lbsc_fmi.schema`), then the
problem's own rules (the binding's ``scenario_problems``: unknown FMU variables, a lead car
beyond its force bounds...); every message names the file and the key.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import tomli_w

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.signals import read_csv_signal
from lbsc_fmi.schema import dump, load, read_toml

__all__ = [
    "SCHEMA",
    "read_scenario_data",
    "save_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
]

SCHEMA = "lbsc-fmi/scenario/1"
S = TypeVar("S", bound=ScenarioBase)


def scenario_from_dict(data: dict[str, Any], scenario_type: type[S], source: str = "scenario") -> S:
    """Validate plain data (a parsed TOML file) into a scenario; ConfigError names the key."""
    data = dict(data)
    schema = data.pop("schema", SCHEMA)
    if schema != SCHEMA:
        raise ConfigError(f"{source}: schema {schema!r} is not supported (expected {SCHEMA!r})")
    try:
        return load(scenario_type, data)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def read_scenario_data(path: Path) -> dict[str, Any]:
    """A scenario file as plain data, CSV signals read in (relative to the file)."""
    data = read_toml(path, "scenario file")
    _read_csv_signals(data.get("exogenous"), path, "exogenous")
    reference = data.get("reference_input")
    if isinstance(reference, dict):
        _read_csv_signals(reference.get("signals"), path, "reference_input.signals")
        fmu = reference.get("path")
        if isinstance(fmu, str):  # the nominal controller FMU, relative to the file
            reference["path"] = str((path.parent / fmu).resolve())
    return data


def _read_csv_signals(signals: Any, path: Path, where: str) -> None:
    """Each ``kind = "csv"`` entry of the table ``signals`` read into a table entry."""
    if isinstance(signals, dict):
        for name, entry in list(signals.items()):
            if isinstance(entry, dict) and entry.get("kind") == "csv":
                signals[name] = read_csv_signal(entry, path.parent, f"{path}: {where}.{name}")


def scenario_to_dict(scenario: ScenarioBase) -> dict[str, Any]:
    out: dict[str, Any] = {"schema": SCHEMA}
    out.update(dump(scenario))
    return out


def save_scenario(scenario: ScenarioBase, path: str | Path) -> Path:
    """Write atomically (temp file + rename), so a reader never sees half a file."""
    path = Path(path)
    atomic_write_text(path, tomli_w.dumps(scenario_to_dict(scenario)))
    return path
