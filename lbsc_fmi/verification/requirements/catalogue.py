"""The requirement catalogue (``verification/<problem>/requirements.toml``): requirements with their
monitors and thresholds, and the operating-envelope assumptions they are claimed under."""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lbsc_fmi.binding.model import CheckKind, ProblemBinding
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.schema import dump, load, read_toml, spec
from lbsc_fmi.verification.requirements.envelope import check_kinds

__all__ = ["Assumption", "Catalogue", "Requirement", "catalogue_from_dict", "load_catalogue"]

SCHEMA = "lbsc-fmi/requirements/1"


def _presence(
    entry: Any,
    kind: str,
    needed: tuple[str, ...],
    optional: tuple[str, ...],
    allowed: tuple[str, ...] = (),
) -> list[str]:
    """``needed`` must be set; of ``optional`` only ``needed`` and ``allowed`` may be."""
    out = [f"{name} is required for {kind}" for name in needed if getattr(entry, name) is None]
    out += [
        f"{name} does not apply to {kind}"
        for name in optional
        if name not in needed and name not in allowed and getattr(entry, name) is not None
    ]
    return out


@dataclass(frozen=True)
class Assumption:
    """An operating-envelope assumption: a registered check (see
    :func:`lbsc_fmi.verification.requirements.envelope.check_kinds`) and its typed parameters, given in the
    file as the assumption's other keys."""

    id: str
    statement: str
    check: str
    params: Any = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "statement": self.statement,
            "check": self.check,
            **dump(self.params),
        }


def _load_assumption(data: Any, path: str, kinds: dict[str, CheckKind]) -> Assumption:
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a table, got {type(data).__name__}")
    fields = dict(data)
    head = {}
    for key in ("id", "statement", "check"):
        if not isinstance(fields.get(key), str):
            raise ConfigError(f"{path}.{key}: required (a string)")
        head[key] = fields.pop(key)
    kind = kinds.get(head["check"])
    if kind is None:
        close = difflib.get_close_matches(head["check"], kinds, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(
            f"{path}.check: {head['check']!r} is not a check of this problem{hint}; "
            f"known: {', '.join(sorted(kinds))}"
        )
    params: Any = load(kind.params, fields, path)
    return Assumption(
        id=head["id"], statement=head["statement"], check=head["check"], params=params
    )


@dataclass(frozen=True)
class Requirement:
    id: str
    title: str
    statement: str
    monitor: str
    unit: str
    target: float = spec(
        gt=0.0,
        lt=1.0,
        doc="claimed bound on the violation probability: PASS needs the Clopper-Pearson "
        "upper bound at or below it (0 can never be shown by sampling)",
    )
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
    barrier: str | None = spec(None, doc="the barrier a barrier monitor judges, by name")
    zero_tolerance: bool = spec(
        False,
        doc="must hold in every run: any in-envelope violation FAILs it, whatever the "
        "interval; `target` is then the bound it is claimed at for PASS",
    )
    rationale: str | None = spec(None, doc="why the target is what it is (shown in the report)")
    # comfort monitors (jerk, acceleration, input_jumps): signals by their record column
    signal: str | None = spec(
        None,
        doc="the acceleration column judged: a true output, or a control input times `scale` "
        "(the commanded acceleration)",
    )
    scale: float | None = spec(
        None, gt=0.0, doc="multiplies `signal` (e.g. 1/mass: a wheel force as an acceleration)"
    )
    speed_signal: str | None = spec(None, doc="the speed column a speed-dependent bound reads")
    input: str | None = spec(None, doc="the control input whose step changes are judged")
    window: float | None = spec(None, gt=0.0, unit="s", doc="averaging window")
    speed_high: float | None = spec(
        None, ge=0.0, unit="m/s", doc="the `_high` bounds apply at or above"
    )
    speed_low: float | None = spec(
        None, ge=0.0, unit="m/s", doc="the `_low` bounds apply at or below"
    )
    jerk_max_high: float | None = spec(None, gt=0.0, unit="m/s3")
    jerk_max_low: float | None = spec(None, gt=0.0, unit="m/s3")
    accel_max: float | None = spec(None, gt=0.0, unit="m/s2")
    decel_max_high: float | None = spec(None, gt=0.0, unit="m/s2")
    decel_max_low: float | None = spec(None, gt=0.0, unit="m/s2")
    jump_max: float | None = spec(None, gt=0.0, doc="largest single-step input change, input unit")

    def problems(self) -> list[str]:
        from lbsc_fmi.verification.requirements.monitors import MONITORS

        if self.monitor not in MONITORS:
            close = difflib.get_close_matches(self.monitor, MONITORS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            return [f"monitor {self.monitor!r} is not one of {', '.join(MONITORS)}{hint}"]
        kind = MONITORS[self.monitor]
        every = tuple(p for k in MONITORS.values() for p in (*k.params, *k.optional))
        out = _presence(self, f"monitor {self.monitor!r}", kind.params, every, kind.optional)
        if (
            self.speed_low is not None
            and self.speed_high is not None
            and not self.speed_low < self.speed_high
        ):
            out.append(
                f"speed_low ({self.speed_low:g} m/s) must be below speed_high "
                f"({self.speed_high:g} m/s)"
            )
        return out


@dataclass(frozen=True)
class Catalogue:
    confidence: float = spec(0.95, gt=0.0, lt=1.0)
    assumption: tuple[Assumption, ...] = ()
    requirement: tuple[Requirement, ...] = ()

    def consistency_problems(self) -> list[str]:
        """Duplicate ids and references to unknown assumptions (checked after loading)."""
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
        return {
            "schema": SCHEMA,
            "confidence": self.confidence,
            "assumption": [a.to_dict() for a in self.assumption],
            "requirement": dump(self.requirement),
        }


def catalogue_from_dict(
    data: dict[str, Any], binding: ProblemBinding, source: str = "catalogue"
) -> Catalogue:
    """Validate a parsed catalogue against the problem's checks; ConfigError names the entry."""
    data = dict(data)
    schema = data.pop("schema", None)
    if schema != SCHEMA:
        raise ConfigError(f"{source}: schema {schema!r} is not supported (expected {SCHEMA!r})")
    raw = data.pop("assumption", [])
    if not isinstance(raw, list):
        raise ConfigError(f"{source}: assumption: expected a list of tables")
    kinds = check_kinds(binding)
    try:
        assumptions = tuple(
            _load_assumption(entry, f"assumption[{i}]", kinds) for i, entry in enumerate(raw)
        )
        catalogue = load(Catalogue, data)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {_named(exc, {**data, 'assumption': raw})}") from None
    catalogue = dataclasses.replace(catalogue, assumption=assumptions)
    found = catalogue.consistency_problems()
    if found:
        raise ConfigError(f"{source}: " + "; ".join(found))
    return catalogue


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


def load_catalogue(path: str | Path | None, binding: ProblemBinding) -> Catalogue:
    """A catalogue file (default: the problem's own)."""
    path = Path(path) if path is not None else binding.catalogue
    return catalogue_from_dict(read_toml(path, "requirement catalogue"), binding, str(path))
