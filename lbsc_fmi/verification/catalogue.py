"""The requirement catalogue (``verification/requirements.toml``): requirements with their
monitors and thresholds, and the operating-envelope assumptions they are claimed under."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from lbsc_fmi._resources import verification_dir
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.schema import dump, load, read_toml, spec

__all__ = ["Assumption", "Catalogue", "Requirement", "default_catalogue_path", "load_catalogue"]

SCHEMA = "lbsc-fmi/requirements/1"

Check = Literal["lead_force_fraction", "initial_safe_set", "plant_ranges", "sensor_limits"]
Monitor = Literal[
    "barrier_min",
    "barrier_max",
    "clf_decay",
    "input_bounds",
    "qp_solved",
    "step_budget",
    "gp_coverage",
]

_CHECK_PARAMS: dict[str, tuple[str, ...]] = {
    "lead_force_fraction": ("limit",),
    "initial_safe_set": (),
    "plant_ranges": (
        "mass_ratio",
        "drag_ratio",
        "human_gain_ratio",
        "rolling_resistance",
        "grade_abs_max",
    ),
    "sensor_limits": (
        "position_noise_max",
        "velocity_noise_max",
        "acceleration_noise_max",
        "dropout_max",
        "delay_max",
        "allow_stuck",
    ),
}
_MONITOR_PARAMS: dict[str, tuple[str, ...]] = {
    "barrier_min": (),
    "barrier_max": (),
    "clf_decay": ("tolerance", "slack_tolerance", "active_tolerance"),
    "input_bounds": (),
    "qp_solved": (),
    "step_budget": ("budget", "remeasure"),
    "gp_coverage": ("delta",),
}


def _presence(
    entry: Any, kind: str, needed: tuple[str, ...], optional: tuple[str, ...]
) -> list[str]:
    out = [f"{name} is required for {kind}" for name in needed if getattr(entry, name) is None]
    out += [
        f"{name} does not apply to {kind}"
        for name in optional
        if name not in needed and getattr(entry, name) is not None
    ]
    return out


@dataclass(frozen=True)
class Assumption:
    id: str
    statement: str
    check: Check
    limit: float | None = spec(None, gt=0.0, le=1.0)
    mass_ratio: tuple[float, float] | None = None
    drag_ratio: tuple[float, float] | None = None
    human_gain_ratio: tuple[float, float] | None = None
    rolling_resistance: tuple[float, float] | None = None
    grade_abs_max: float | None = spec(None, ge=0.0)
    position_noise_max: float | None = spec(None, ge=0.0)
    velocity_noise_max: float | None = spec(None, ge=0.0)
    acceleration_noise_max: float | None = spec(None, ge=0.0)
    dropout_max: float | None = spec(None, ge=0.0)
    delay_max: float | None = spec(None, ge=0.0)
    allow_stuck: bool | None = None

    def problems(self) -> list[str]:
        every = tuple(p for params in _CHECK_PARAMS.values() for p in params)
        return _presence(self, f"check {self.check!r}", _CHECK_PARAMS[self.check], every)


@dataclass(frozen=True)
class Requirement:
    id: str
    title: str
    statement: str
    monitor: Monitor
    unit: str
    target: float = spec(ge=0.0, lt=1.0, doc="claimed bound on the violation probability")
    assumptions: tuple[str, ...] = ()
    deterministic: bool = True
    tolerance: float | None = spec(None, ge=0.0)
    slack_tolerance: float | None = spec(None, ge=0.0)
    active_tolerance: float | None = spec(None, ge=0.0)
    budget: float | None = spec(None, gt=0.0)
    remeasure: int | None = spec(
        None, ge=0, le=10, doc="re-runs of a scenario that fails a timing requirement"
    )
    delta: float | None = spec(None, gt=0.0, lt=1.0)

    def problems(self) -> list[str]:
        every = tuple(p for params in _MONITOR_PARAMS.values() for p in params)
        return _presence(self, f"monitor {self.monitor!r}", _MONITOR_PARAMS[self.monitor], every)


@dataclass(frozen=True)
class Catalogue:
    confidence: float = spec(0.95, gt=0.0, lt=1.0)
    assumption: tuple[Assumption, ...] = ()
    requirement: tuple[Requirement, ...] = ()

    def problems(self) -> list[str]:
        out = []
        if not self.requirement:
            out.append("the catalogue has no requirement")
        lists: tuple[tuple[str, tuple[Assumption | Requirement, ...]], ...] = (
            ("assumption", self.assumption),
            ("requirement", self.requirement),
        )
        for kind, entries in lists:
            seen: set[str] = set()
            for i, entry in enumerate(entries):
                if entry.id in seen:
                    out.append(f"{kind}[{i}] ({entry.id}): duplicate id")
                seen.add(entry.id)
        known = {a.id for a in self.assumption}
        for i, req in enumerate(self.requirement):
            for name in req.assumptions:
                if name not in known:
                    out.append(f"requirement[{i}] ({req.id}): unknown assumption {name!r}")
        return out

    def assumptions_of(self, requirement: Requirement) -> tuple[Assumption, ...]:
        by_id = {a.id: a for a in self.assumption}
        return tuple(by_id[name] for name in requirement.assumptions)

    def to_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, **dump(self)}


def catalogue_from_dict(data: dict[str, Any], source: str = "catalogue") -> Catalogue:
    data = dict(data)
    schema = data.pop("schema", None)
    if schema != SCHEMA:
        raise ConfigError(f"{source}: schema {schema!r} is not supported (expected {SCHEMA!r})")
    try:
        return load(Catalogue, data)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {_named(exc, data)}") from None


def _named(exc: ConfigError, data: dict[str, Any]) -> str:
    """Add the entry's id to a message that starts with ``requirement[i]`` or ``assumption[i]``."""
    message = str(exc)
    for kind in ("requirement", "assumption"):
        prefix = f"{kind}["
        if message.startswith(prefix):
            index = message[len(prefix) : message.index("]")]
            entries = data.get(kind, [])
            if (
                index.isdigit()
                and int(index) < len(entries)
                and isinstance(entries[int(index)], dict)
            ):
                entry_id = entries[int(index)].get("id", "?")
                return f"{kind}[{index}] ({entry_id}){message[message.index(']') + 1 :]}"
    return message


def default_catalogue_path() -> Path:
    return verification_dir() / "requirements.toml"


def load_catalogue(path: str | Path | None = None) -> Catalogue:
    path = Path(path) if path is not None else default_catalogue_path()
    return catalogue_from_dict(read_toml(path, "requirement catalogue"), source=str(path))
