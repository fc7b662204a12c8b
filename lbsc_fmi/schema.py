"""Typed data files: frozen dataclasses loaded from and dumped to plain dicts (TOML, JSON).

One loader serves every data file the tool reads (scenarios, the requirement catalogue,
campaign definitions). It validates at the boundary: an unknown key, a wrong type, a wrong unit
or a value out of range raises :class:`~lbsc_fmi.errors.ConfigError` whose message starts with
the full key path (``lead.segments[2].acceleration: ...``). ``load(cls, dump(obj)) == obj``
holds exactly (floats survive TOML and JSON by their shortest repr).

Field metadata (set with :func:`spec`): ``unit`` (SI unit of the stored value; a string value
``"72 km/h"`` is converted), ``ge``/``gt``/``le``/``lt`` bounds, ``doc``, ``finite``,
``omit_default`` (:func:`dump` leaves the field out while it has its default: a field added
later keeps the dumps, and so the content hashes, of data that does not use it as they were).

One rule for every number a file states: it is finite (a field whose ``spec`` says
``finite=False`` may be infinite, e.g. a segment without an end), its magnitude is at most
:data:`MAX_MAGNITUDE` (integers: :data:`MAX_INTEGER`), and it lies within the bounds its field
gives. So products of two stated numbers stay finite, and no stated number is one no physical
quantity or count here can be.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin

from lbsc_fmi.errors import ConfigError

__all__ = ["MAX_INTEGER", "MAX_MAGNITUDE", "dump", "load", "read_toml", "spec"]

T = TypeVar("T")

#: The largest magnitude of a number a data file may state (see the module docstring).
MAX_MAGNITUDE = 1e100
#: The largest integer a data file may state (exact in a float64, as JSON readers keep it).
MAX_INTEGER = 2**53

# Accepted alternative units, as factors to the SI unit the field stores.
_UNIT_FACTORS: dict[str, dict[str, float]] = {
    "m": {"m": 1.0, "km": 1000.0},
    "s": {"s": 1.0, "ms": 1e-3, "min": 60.0},
    "m/s": {"m/s": 1.0, "km/h": 1 / 3.6},
    "m/s2": {"m/s2": 1.0, "m/s^2": 1.0},
    "N": {"N": 1.0, "kN": 1000.0},
    "kg": {"kg": 1.0, "t": 1000.0},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0},
    "rad/s": {"rad/s": 1.0},
    "1/s": {"1/s": 1.0},
    "1": {"1": 1.0, "%": 0.01},
}
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?inf)\s*(\S.*)?$")


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The TOML file ``path`` as a dict; ConfigError names the file, what it was read as
    (``"scenario file"``, ...) and the problem."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: not a {what}: not UTF-8 text (byte {exc.start} is {exc.object[exc.start]:#04x})"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc


def spec(
    default: Any = dataclasses.MISSING,
    *,
    unit: str | None = None,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    doc: str = "",
    default_factory: Any = dataclasses.MISSING,
    finite: bool = True,
    omit_default: bool = False,
) -> Any:
    """A dataclass field with a unit, bounds and a description for the loader; ``finite``
    False lets a file state an infinite value (never NaN); ``omit_default``: not dumped while
    it equals its default (see the module docstring)."""
    metadata = {"unit": unit, "ge": ge, "gt": gt, "le": le, "lt": lt, "doc": doc}
    if not finite:
        metadata["finite"] = False
    if omit_default:
        metadata["omit_default"] = True
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def load(cls: type[T], data: Any, path: str = "") -> T:
    """Build a ``cls`` from plain data, validating every key; raises ConfigError naming it."""
    value: T = _load_value(cls, data, path, {})
    return value


def dump(obj: Any) -> Any:
    """Plain data (dicts, lists, floats, ints, strings, bools) for a dataclass tree."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if value is None or (f.metadata.get("omit_default") and value == _default(f)):
                continue
            out[f.name] = dump(value)
        return out
    if isinstance(obj, tuple | list):
        return [dump(v) for v in obj]
    if isinstance(obj, Mapping):
        return {str(k): dump(v) for k, v in obj.items()}
    return obj


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def _fail(path: str, message: str) -> ConfigError:
    return ConfigError(f"{path}: {message}" if path else message)


def _load_dataclass(cls: type, data: Any, path: str) -> Any:
    if not isinstance(data, Mapping):
        raise _fail(path, f"expected a table of {cls.__name__} fields, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = typing.get_type_hints(cls)
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(str(key), fields, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            known = ", ".join(sorted(fields))
            raise _fail(_join(path, str(key)), f"unknown key{hint}; known keys: {known}")
    kwargs = {}
    for name, f in fields.items():
        key_path = _join(path, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise _fail(key_path, "required key is missing")
            continue
        kwargs[name] = _load_value(hints[name], data[name], key_path, f.metadata)
    try:
        obj = cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise _fail(path, str(exc)) from exc
    problems = getattr(obj, "problems", None)
    if callable(problems):
        found = problems()
        if found:
            raise _fail(path, "; ".join(found))
    return obj


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _load_value(tp: Any, data: Any, path: str, meta: Mapping[str, Any]) -> Any:
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return _load_union(tp, data, path, meta)
    if origin is Literal:
        return _load_literal(tp, data, path)
    if origin is dict:
        return _load_dict(tp, data, path, meta)
    if origin is tuple:
        return _load_tuple(tp, data, path, meta)
    if dataclasses.is_dataclass(tp):
        return _load_dataclass(tp, data, path)  # type: ignore[arg-type]
    if tp is float:
        return _load_float(data, path, meta)
    if tp is int:
        return _load_int(data, path, meta)
    if tp is bool:
        return _load_bool(data, path)
    if tp is str:
        return _load_str(data, path)
    raise TypeError(f"schema: unsupported field type {tp!r} at {path}")


def _load_union(tp: Any, data: Any, path: str, meta: Mapping[str, Any]) -> Any:
    options = [a for a in get_args(tp) if a is not type(None)]
    if data is None:
        return None
    if len(options) == 1:
        return _load_value(options[0], data, path, meta)
    errors = []
    for option in options:
        try:
            return _load_value(option, data, path, meta)
        except ConfigError as exc:
            errors.append(str(exc))
    raise _fail(path, "no accepted form: " + " | ".join(errors))


def _load_literal(tp: Any, data: Any, path: str) -> Any:
    choices = get_args(tp)
    if data not in choices:
        close = difflib.get_close_matches(str(data), [str(c) for c in choices], n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise _fail(path, f"{data!r} is not one of {list(choices)}{hint}")
    return data


def _load_dict(tp: Any, data: Any, path: str, meta: Mapping[str, Any]) -> dict[str, Any]:
    key_type, value_type = get_args(tp)
    if key_type is not str:
        raise TypeError(f"schema: mapping keys must be str at {path}")
    if not isinstance(data, Mapping):
        raise _fail(path, f"expected a table, got {type(data).__name__}")
    return {str(k): _load_value(value_type, v, _join(path, str(k)), meta) for k, v in data.items()}


def _load_tuple(tp: Any, data: Any, path: str, meta: Mapping[str, Any]) -> tuple[Any, ...]:
    args = get_args(tp)
    if not isinstance(data, list | tuple):
        raise _fail(path, f"expected a list, got {type(data).__name__}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_load_value(args[0], v, f"{path}[{i}]", meta) for i, v in enumerate(data))
    if len(data) != len(args):
        raise _fail(path, f"expected {len(args)} items, got {len(data)}")
    return tuple(
        _load_value(a, v, f"{path}[{i}]", meta)
        for i, (a, v) in enumerate(zip(args, data, strict=True))
    )


def _load_int(data: Any, path: str, meta: Mapping[str, Any]) -> int:
    if isinstance(data, bool) or not isinstance(data, int):
        raise _fail(path, f"expected an integer, got {data!r}")
    if abs(data) > MAX_INTEGER:
        raise _fail(path, f"{data} is larger than any count here can be (at most 2**53)")
    _check_bounds(data, path, meta)
    return data


def _load_bool(data: Any, path: str) -> bool:
    if not isinstance(data, bool):
        raise _fail(path, f"expected true or false, got {data!r}")
    return data


def _load_str(data: Any, path: str) -> str:
    if not isinstance(data, str):
        raise _fail(path, f"expected a string, got {data!r}")
    return data


def _load_float(data: Any, path: str, meta: Mapping[str, Any]) -> float:
    unit = meta.get("unit")
    if isinstance(data, bool):
        raise _fail(path, f"expected a number, got {data!r}")
    if isinstance(data, int | float):
        value = float(data)
    elif isinstance(data, str):
        value = _parse_quantity(data, unit, path)
    else:
        raise _fail(path, f"expected a number, got {type(data).__name__} {data!r}")
    if math.isnan(value):
        raise _fail(path, "NaN is not a value")
    if math.isinf(value):
        if meta.get("finite", True):
            raise _fail(path, f"must be a finite number, got {value}")
    elif abs(value) > MAX_MAGNITUDE:
        shown = f"{value!r} {unit or ''}".strip()
        raise _fail(
            path, f"{shown} is larger than any quantity here can be (|value| <= {MAX_MAGNITUDE:g})"
        )
    _check_bounds(value, path, meta)
    return value


def _parse_quantity(text: str, unit: str | None, path: str) -> float:
    match = _QUANTITY.match(text)
    if not match:
        raise _fail(path, f"expected a number or '<number> <unit>', got {text!r}")
    number, given = float(match.group(1)), (match.group(2) or "").strip()
    if not given:
        return number
    if unit is None:
        raise _fail(path, f"this value takes no unit, got {given!r}")
    factors = _UNIT_FACTORS.get(unit, {unit: 1.0})
    if given not in factors:
        raise _fail(
            path, f"unit {given!r} does not fit; expected {unit!r} (accepted: {', '.join(factors)})"
        )
    return number * factors[given]


def _check_bounds(value: float, path: str, meta: Mapping[str, Any]) -> None:
    unit = meta.get("unit") or ""
    shown = f"{value!r} {unit}".strip()
    if (ge := meta.get("ge")) is not None and not value >= ge:
        raise _fail(path, f"{shown} is below the minimum {ge}")
    if (gt := meta.get("gt")) is not None and not value > gt:
        raise _fail(path, f"{shown} must be greater than {gt}")
    if (le := meta.get("le")) is not None and not value <= le:
        raise _fail(path, f"{shown} is above the maximum {le}")
    if (lt := meta.get("lt")) is not None and not value < lt:
        raise _fail(path, f"{shown} must be less than {lt}")
