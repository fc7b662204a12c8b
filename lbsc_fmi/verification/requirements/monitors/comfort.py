"""Ride comfort: windowed jerk and acceleration within speed-dependent bounds, and the
single-step changes of an input (see :mod:`lbsc_fmi.verification.requirements.comfort`).
The signals are named by the requirement: each problem's FMU names its own."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.schema import spec
from lbsc_fmi.verification.requirements.comfort import (
    SpeedBound,
    input_jumps,
    window_mean,
    window_steps,
    windowed_jerk,
)
from lbsc_fmi.verification.requirements.monitors.base import (
    Monitor,
    MonitorContext,
    MonitorKind,
    WorstTime,
    time_at,
)

__all__ = [
    "ACCEL_WINDOW",
    "JERK_WINDOW",
    "KINDS",
    "AccelerationParams",
    "InputJumpsParams",
    "JerkParams",
]

JERK_WINDOW = 1.0  # s, ISO 15622's jerk is averaged over 1 s
ACCEL_WINDOW = 2.0  # s, and its deceleration over 2 s

_ACTIVE_TOLERANCE_DOC = "given: comfort yields to safety where a barrier row of the QP binds"


@dataclass(frozen=True, kw_only=True)
class _Windowed:
    """An acceleration judged over windows, against bounds that depend on the speed."""

    signal: str = spec(
        doc="the acceleration column judged: a true output, or a control input times `scale` "
        "(the commanded acceleration)",
    )
    speed_signal: str = spec(doc="the speed column a speed-dependent bound reads")
    speed_high: float = spec(ge=0.0, unit="m/s", doc="the `_high` bounds apply at or above")
    speed_low: float = spec(ge=0.0, unit="m/s", doc="the `_low` bounds apply at or below")
    window: float | None = spec(None, gt=0.0, unit="s", doc="averaging window")
    active_tolerance: float | None = spec(None, ge=0.0, doc=_ACTIVE_TOLERANCE_DOC)

    def problems(self) -> list[str]:
        if not self.speed_low < self.speed_high:
            return [
                f"speed_low ({self.speed_low:g} m/s) must be below speed_high "
                f"({self.speed_high:g} m/s)"
            ]
        return []


@dataclass(frozen=True, kw_only=True)
class JerkParams(_Windowed):
    jerk_max_high: float = spec(gt=0.0, unit="m/s3")
    jerk_max_low: float = spec(gt=0.0, unit="m/s3")
    scale: float | None = spec(
        None, gt=0.0, doc="multiplies `signal` (e.g. 1/mass: a wheel force as an acceleration)"
    )


@dataclass(frozen=True, kw_only=True)
class AccelerationParams(_Windowed):
    accel_max: float = spec(gt=0.0, unit="m/s2")
    decel_max_high: float = spec(gt=0.0, unit="m/s2")
    decel_max_low: float = spec(gt=0.0, unit="m/s2")


@dataclass(frozen=True, kw_only=True)
class InputJumpsParams:
    input: str = spec(doc="the control input whose step changes are judged")
    jump_max: float = spec(gt=0.0, doc="largest single-step input change, input unit")
    active_tolerance: float | None = spec(None, ge=0.0, doc=_ACTIVE_TOLERANCE_DOC)


Steps = Callable[[Any, MonitorContext], np.ndarray | None]


def _column(ctx: MonitorContext, field: str, name: str, scale: float = 1.0) -> np.ndarray:
    """The record column ``name`` the requirement's ``field`` gives: a true output of the
    plant, or for ``input`` a control input (``signal``: either)."""
    inputs, outputs = tuple(ctx.problem.input_names), tuple(ctx.binding.measurement_names)
    known = inputs if field == "input" else outputs + inputs if field == "signal" else outputs
    if name not in known:
        what = {"input": "control input", "signal": "plant output or control input"}.get(
            field, "plant output (measurement)"
        )
        raise ConfigError(
            f"{ctx.requirement}.{field}: {name!r} is not a {what} of problem "
            f"{ctx.binding.name!r} ({', '.join(known)})"
        )
    return np.asarray(ctx.trajectory[name], dtype=float) * scale


def _safety_active(active_tolerance: float | None, ctx: MonitorContext) -> np.ndarray | None:
    """Per step, whether a barrier row of the controller's QP bound (``active_tolerance``
    given: comfort yields to safety there); None: the requirement does not yield."""
    if active_tolerance is None:
        return None
    residual = np.asarray(ctx.trajectory["safety_residual"], dtype=float)
    return np.asarray(np.isfinite(residual) & (residual >= -active_tolerance))


def _excuse_windows(p: _Windowed, ctx: MonitorContext, values: np.ndarray, k: int) -> np.ndarray:
    """``values`` per window start (k steps each), +inf for windows with an active barrier row."""
    active = _safety_active(p.active_tolerance, ctx)
    if active is None or not values.size:
        return values
    total = np.concatenate(([0], np.cumsum(active)))
    hit = total[k + 1 : k + 1 + values.size] - total[: values.size] > 0
    return np.where(hit, np.inf, values)


def _jerk_steps(p: JerkParams, ctx: MonitorContext) -> np.ndarray | None:
    """Per window start: the speed-dependent bound minus |a(t + W) - a(t)| / W."""
    h = ctx.scenario.control_period
    window = p.window if p.window is not None else JERK_WINDOW
    scale = p.scale if p.scale is not None else 1.0
    a, v = _column(ctx, "signal", p.signal, scale), _column(ctx, "speed_signal", p.speed_signal)
    if a.size < 2:
        return None
    k = window_steps(window, h, a.size)
    bound = SpeedBound(p.jerk_max_high, p.jerk_max_low, p.speed_high, p.speed_low)
    return _excuse_windows(
        p, ctx, bound.at(window_mean(v, k)) - np.abs(windowed_jerk(a, h, window)), k
    )


def _acceleration_steps(p: AccelerationParams, ctx: MonitorContext) -> np.ndarray | None:
    """Per window start: the distance of the mean acceleration to the nearer of its bounds
    [-decel_max(mean speed), accel_max]."""
    window = p.window if p.window is not None else ACCEL_WINDOW
    a, v = _column(ctx, "signal", p.signal), _column(ctx, "speed_signal", p.speed_signal)
    if a.size < 2:
        return None
    k = window_steps(window, ctx.scenario.control_period, a.size)
    mean = window_mean(a, k)
    decel = SpeedBound(p.decel_max_high, p.decel_max_low, p.speed_high, p.speed_low)
    margins = np.minimum(p.accel_max - mean, mean + decel.at(window_mean(v, k)))
    return _excuse_windows(p, ctx, np.asarray(margins), k)


def _jump_steps(p: InputJumpsParams, ctx: MonitorContext) -> np.ndarray | None:
    """Per step: jump_max minus |u_{k+1} - u_k|."""
    u = _column(ctx, "input", p.input)
    if u.size < 2:
        return None
    margins = p.jump_max - input_jumps(u)
    active = _safety_active(p.active_tolerance, ctx)
    if active is None:
        return margins
    return np.where(active[1:] | active[:-1], np.inf, margins)  # the change into or out of it


def _smallest(steps: Steps) -> Monitor:
    def monitor(p: Any, ctx: MonitorContext) -> float | None:
        values = steps(p, ctx)
        if values is None or not values.size or not np.isfinite(values).any():
            return None  # nothing judged (e.g. a barrier row bound in every window)
        return float(np.min(values))

    return monitor


def _when(steps: Steps) -> WorstTime:
    def worst(p: Any, ctx: MonitorContext) -> float | None:
        values = steps(p, ctx)
        return time_at(ctx, values) if values is not None else None

    return worst


KINDS = (
    MonitorKind(
        "jerk", JerkParams, _smallest(_jerk_steps),
        "windowed jerk |a(t+W) - a(t)|/W within a speed-dependent bound", _when(_jerk_steps),
    ),
    MonitorKind(
        "acceleration", AccelerationParams, _smallest(_acceleration_steps),
        "windowed mean acceleration in [-decel_max(v), accel_max]", _when(_acceleration_steps),
    ),
    MonitorKind(
        "input_jumps", InputJumpsParams, _smallest(_jump_steps),
        "largest single-step change of an input", _when(_jump_steps),
    ),
)  # fmt: skip
