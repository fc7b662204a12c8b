"""Exogenous signals as scenario data, and their per-step values.

A :class:`Signal` drives one exogenous FMU input, named by its FMU variable: a constant, a
profile of segments (hold, ramp at a rate to a target, sine relative to where it starts), a
sine, a table of (time, value) points, or a CSV file's column (read into a table when the
scenario file is loaded, so a scenario is self-contained data). Inputs are held over each
control period (zero-order hold): row k applies over ``[t_k, t_k + h)`` and is the signal's
value at ``t_k``.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi import numerics
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.schema import spec

__all__ = [
    "MAX_OMEGA",
    "MAX_PHASE",
    "ExogenousInputs",
    "Segment",
    "Signal",
    "communication_times",
    "read_csv_signal",
    "segment_profile",
]

FloatArray = NDArray[np.float64]

#: The physical range of a sine's angular frequency and phase: far above any frequency a
#: sampled signal resolves (pi / control_period), and no phase needs more than a few 2 pi.
MAX_OMEGA = 1e6  # rad/s
MAX_PHASE = 1e6  # rad


@dataclass(frozen=True)
class ExogenousInputs:
    """Per-step exogenous FMU inputs: ``values[k]`` applies over ``[time[k], time[k+1])``."""

    names: tuple[str, ...]
    time: FloatArray  # n_steps + 1 communication points
    values: FloatArray  # (n_steps, len(names)), in the order of names

    def column(self, name: str) -> FloatArray:
        return self.values[:, self.names.index(name)]


def communication_times(n_steps: int, period: float) -> FloatArray:
    """``k h`` for k = 0..n: products, not sums, so no drift accumulates."""
    return np.arange(n_steps + 1, dtype=np.float64) * period


@dataclass(frozen=True)
class Segment:
    """One piece of a profile, active from ``start`` to the next segment's start.

    ``ramp``: moves at ``rate`` (a magnitude per second) to ``target`` and holds it. ``hold``:
    keeps the value. ``sine``: ``value(start) + amplitude (sin(omega t + phase) - sin(omega
    start + phase))`` with absolute time t (continuous where it starts).
    """

    kind: Literal["hold", "ramp", "sine"]
    start: float = spec(unit="s", ge=0.0)
    target: float | None = None
    rate: float | None = spec(None, gt=0.0)
    amplitude: float | None = None
    omega: float | None = spec(None, unit="rad/s", gt=0.0, le=MAX_OMEGA)
    phase: float | None = spec(None, unit="rad", ge=-MAX_PHASE, le=MAX_PHASE)

    def problems(self) -> list[str]:
        needs = {"hold": (), "ramp": ("target", "rate"), "sine": ("amplitude", "omega", "phase")}
        wanted = needs[self.kind]
        out = [
            f"{n} is required for kind {self.kind!r}" for n in wanted if getattr(self, n) is None
        ]
        for name in ("target", "rate", "amplitude", "omega", "phase"):
            if name not in wanted and getattr(self, name) is not None:
                out.append(f"{name} does not apply to kind {self.kind!r}")
        return out


def _segment_values(seg: Segment, start_value: float, t: FloatArray) -> FloatArray:
    if seg.kind == "ramp":
        assert seg.target is not None and seg.rate is not None
        dt = t - seg.start
        if seg.target >= start_value:
            return np.minimum(start_value + seg.rate * dt, seg.target)
        return np.maximum(start_value - seg.rate * dt, seg.target)
    if seg.kind == "sine":
        assert seg.amplitude is not None and seg.omega is not None and seg.phase is not None
        return start_value + seg.amplitude * (
            numerics.sin_array(seg.omega * t + seg.phase)
            - numerics.sin(seg.omega * seg.start + seg.phase)
        )
    return np.full_like(t, start_value)


def segment_profile(segments: Sequence[Segment], initial: float, t: FloatArray) -> FloatArray:
    """A profile of segments at times ``t``, continuous where one segment hands to the next."""
    t = np.asarray(t, dtype=float)
    out = np.full_like(t, initial)
    start_value = initial
    for i, seg in enumerate(segments):
        end = segments[i + 1].start if i + 1 < len(segments) else math.inf
        mask = (t >= seg.start) & (t < end)
        out[mask] = _segment_values(seg, start_value, t[mask])
        if math.isfinite(end):
            start_value = float(_segment_values(seg, start_value, np.array([end]))[0])
    return out


@dataclass(frozen=True)
class Signal:
    """One exogenous input's time course (see the module docstring for the kinds)."""

    kind: Literal["constant", "segments", "sine", "table"]
    value: float | None = spec(None, doc="constant value; initial value of segments; sine offset")
    segments: tuple[Segment, ...] = ()
    amplitude: float | None = None
    omega: float | None = spec(None, unit="rad/s", ge=0.0, le=MAX_OMEGA)
    phase: float | None = spec(None, unit="rad", ge=-MAX_PHASE, le=MAX_PHASE)
    times: tuple[float, ...] = ()
    values: tuple[float, ...] = ()
    interpolation: Literal["linear", "hold"] = "linear"

    def problems(self) -> list[str]:
        out = []
        if self.kind in ("constant", "segments", "sine") and self.value is None:
            out.append(f"value is required for kind {self.kind!r}")
        if self.kind == "sine" and (self.amplitude is None or self.omega is None):
            out.append("amplitude and omega are required for kind 'sine'")
        if self.kind != "segments" and self.segments:
            out.append(f"segments do not apply to kind {self.kind!r}")
        starts = [s.start for s in self.segments]
        if any(b < a for a, b in itertools.pairwise(starts)):
            out.append("segments must be in order of start time")
        if self.kind == "table":
            if len(self.times) != len(self.values) or not self.times:
                out.append("times and values must be non-empty and of equal length")
            elif any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
                out.append("times must increase strictly")
            if any(not math.isfinite(v) for v in (*self.times, *self.values)):
                out.append("times and values must be finite")
        elif self.times or self.values:
            out.append(f"times and values do not apply to kind {self.kind!r}")
        return out

    def sample(self, t: FloatArray) -> FloatArray:
        t = np.asarray(t, dtype=float)
        if self.kind == "constant":
            assert self.value is not None
            return np.full_like(t, self.value)
        if self.kind == "segments":
            assert self.value is not None
            return segment_profile(self.segments, self.value, t)
        if self.kind == "sine":
            assert self.value is not None and self.amplitude is not None
            assert self.omega is not None
            return self.value + self.amplitude * numerics.sin_array(
                self.omega * t + (self.phase or 0.0)
            )
        times, values = np.array(self.times), np.array(self.values)
        if self.interpolation == "linear":
            return np.interp(t, times, values)
        idx = np.clip(np.searchsorted(times, t, side="right") - 1, 0, None)
        return np.asarray(values[idx], dtype=float)


def read_csv_signal(entry: dict[str, Any], base_dir: Path, where: str) -> dict[str, Any]:
    """A ``kind = "csv"`` entry (``file``, ``column``, optional ``time_column`` and
    ``interpolation``) as the equivalent table entry; the file is relative to ``base_dir``."""
    known = {"kind", "file", "column", "time_column", "interpolation"}
    unknown = sorted(set(entry) - known)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {unknown} for kind 'csv'; known: {sorted(known)}"
        )
    for key in ("file", "column"):
        if not isinstance(entry.get(key), str):
            raise ConfigError(f"{where}.{key}: required for kind 'csv' (a string)")
    path = base_dir / entry["file"]
    time_column = entry.get("time_column", "time")
    try:
        with path.open(encoding="utf-8", newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise ConfigError(f"{where}.file: cannot read {path}: {exc.strerror or exc}") from exc
    if not rows or entry["column"] not in rows[0] or time_column not in rows[0]:
        columns = list(rows[0]) if rows else []
        raise ConfigError(
            f"{where}: {path} needs columns {time_column!r} and {entry['column']!r}; "
            f"it has {columns}"
        )
    try:
        times = [float(r[time_column]) for r in rows]
        values = [float(r[entry["column"]]) for r in rows]
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: {path}: not a number: {exc}") from None
    out: dict[str, Any] = {"kind": "table", "times": times, "values": values}
    if "interpolation" in entry:
        out["interpolation"] = entry["interpolation"]
    return out
