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
from lbsc_fmi.verification.requirements.monitors import MONITORS, MonitorKind

__all__ = [
    "Assumption",
    "Catalogue",
    "Requirement",
    "catalogue_from_dict",
    "load_catalogue",
    "monitor_problems",
]

SCHEMA = "lbsc-fmi/requirements/1"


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
    """A requirement: what any monitor's requirement states, and ``params``, the typed
    parameters of its monitor (see :data:`~lbsc_fmi.verification.requirements.monitors.MONITORS`),
    given in the file as the requirement's other keys."""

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
    remeasure: int | None = spec(
        None, ge=0, le=10, doc="re-runs of a scenario that fails a timing requirement"
    )
    zero_tolerance: bool = spec(
        False,
        doc="must hold in every run: any in-envelope violation FAILs it, whatever the "
        "interval; `target` is then the bound it is claimed at for PASS",
    )
    rationale: str | None = spec(None, doc="why the target is what it is (shown in the report)")
    params: Any = None

    def to_dict(self) -> dict[str, Any]:
        """As the file states it: the monitor's parameters beside the common keys."""
        common = dump(dataclasses.replace(self, params=None))
        return {**common, **(dump(self.params) or {})}


_COMMON = tuple(f.name for f in dataclasses.fields(Requirement) if f.name != "params")


def _keys(params: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(params))


def _required(params: type) -> tuple[str, ...]:
    return tuple(
        f.name
        for f in dataclasses.fields(params)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    )


def _refuse_unknown_keys(data: dict[str, Any], kind: MonitorKind, path: str) -> None:
    """A key neither common nor any monitor's is unknown (one of another monitor's is
    named as not applying, later)."""
    anyone = {key for k in MONITORS.values() for key in _keys(k.params)}
    known = (*_COMMON, *_keys(kind.params))
    for key in data:
        if key not in _COMMON and key not in anyone:
            close = difflib.get_close_matches(str(key), known, n=1)
            close = close or difflib.get_close_matches(str(key), sorted(anyone), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(
                f"{path}.{key}: unknown key{hint}; known keys: {', '.join(sorted(known))}"
            )


def _load_requirement(data: Any, path: str) -> Requirement:
    """A requirement: its common keys, then its monitor's (as ``params``)."""
    if not isinstance(data, dict):
        raise ConfigError(
            f"{path}: expected a table of Requirement fields, got {type(data).__name__}"
        )
    name = data.get("monitor")
    kind = MONITORS.get(name) if isinstance(name, str) else None
    if kind is not None:  # else the monitor is named first: which keys it takes is unknown
        _refuse_unknown_keys(data, kind, path)
    head = load(Requirement, {k: v for k, v in data.items() if k in _COMMON}, path)
    if kind is None:
        close = difflib.get_close_matches(head.monitor, MONITORS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(
            f"{path}: monitor {head.monitor!r} is not one of {', '.join(MONITORS)}{hint}"
        )
    # a key given as None (a dict, not TOML) is not given, as for the common keys
    given = {k: v for k, v in data.items() if k not in _COMMON and v is not None}
    own, what = _keys(kind.params), f"monitor {head.monitor!r}"
    found = [f"{key} is required for {what}" for key in _required(kind.params) if key not in given]
    if kind.timing and head.remeasure is None:
        found.append(f"remeasure is required for {what}")
    found += [f"{key} does not apply to {what}" for key in given if key not in own]
    if not kind.timing and head.remeasure is not None:
        found.append(f"remeasure does not apply to {what}")
    if found:
        raise ConfigError(f"{path}: " + "; ".join(found))
    return dataclasses.replace(head, params=load(kind.params, given, path))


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
            "requirement": [r.to_dict() for r in self.requirement],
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
    requirements = data.pop("requirement", [])
    entries = {**data, "assumption": raw, "requirement": requirements}
    try:
        assumptions = tuple(
            _load_assumption(entry, f"assumption[{i}]", kinds) for i, entry in enumerate(raw)
        )
        catalogue = load(Catalogue, data)
        if not isinstance(requirements, list):
            raise ConfigError(f"requirement: expected a list, got {type(requirements).__name__}")
        loaded = tuple(
            _load_requirement(entry, f"requirement[{i}]") for i, entry in enumerate(requirements)
        )
    except ConfigError as exc:
        raise ConfigError(f"{source}: {_named(exc, entries)}") from None
    catalogue = dataclasses.replace(catalogue, assumption=assumptions, requirement=loaded)
    found = catalogue.consistency_problems() + monitor_problems(catalogue, binding)
    if found:
        raise ConfigError(f"{source}: " + "; ".join(found))
    return catalogue


def monitor_problems(catalogue: Catalogue, binding: ProblemBinding) -> list[str]:
    """What the requirements' monitors find wrong with their parameters for this problem (an
    STL formula's syntax and signals), each naming its requirement."""
    out = []
    for i, req in enumerate(catalogue.requirement):
        validate = MONITORS[req.monitor].validate
        if validate is not None:
            out += [f"requirement[{i}] ({req.id}): {p}" for p in validate(req.params, binding)]
    return out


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
