"""Operating-envelope checks: is a scenario inside the assumptions a requirement is claimed
under? A violated assumption is reported with what was violated, never treated as a pass.

Every check is registered once, as a :class:`~lbsc_fmi.binding.CheckKind` (name, parameter
dataclass, function). The generic ones are here and work on any problem, built on its
binding (the barriers' own definitions, the FMU's start values, the exogenous inputs); a
problem adds its own in its binding's ``checks``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.binding.model import CheckKind, ProblemBinding
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.schema import spec

__all__ = [
    "GENERIC_CHECKS",
    "EnvelopeContext",
    "InitialSafeSet",
    "ParameterRanges",
    "SensorLimits",
    "SignalRate",
    "check_kinds",
]

FloatArray = NDArray[np.float64]


class EnvelopeContext:
    """What a check may look at: the scenario, its binding, and (computed once, on demand)
    the control problem, the exogenous inputs and the plant's outputs at t = 0."""

    def __init__(
        self,
        binding: ProblemBinding,
        scenario: ScenarioBase,
        initial_outputs: Callable[[], FloatArray] | None = None,
    ) -> None:
        self.binding = binding
        self.scenario = scenario
        self._initial = initial_outputs

    @functools.cached_property
    def problem(self) -> Any:
        return self.binding.control_problem(self.scenario)

    @functools.cached_property
    def exogenous(self) -> Any:
        return self.binding.exogenous_inputs(self.scenario)

    @functools.cached_property
    def initial_outputs(self) -> FloatArray:
        if self._initial is not None:
            return self._initial()
        from lbsc_fmi.binding.session import initial_outputs

        return initial_outputs(self.binding, self.scenario)


@dataclass(frozen=True)
class InitialSafeSet:
    """No parameters."""


def _initial_safe_set(params: InitialSafeSet, ctx: EnvelopeContext) -> str | None:
    problem, y0 = ctx.problem, ctx.initial_outputs
    x0 = problem.state(y0)
    model = problem.model(y0)
    found = []
    for barrier in problem.barriers:
        h = float(barrier.h(x0))
        if h < 0:
            found.append(f"{barrier.name}(0) = {h:.3g} < 0")
        elif barrier.relative_degree == 2 and (psi := barrier.psi(x0, model)) < 0:
            found.append(f"psi_{barrier.name}(0) = {psi:.3g} < 0")
    return "; ".join(found) or None


@dataclass(frozen=True)
class SensorLimits:
    position_noise_max: float | None = spec(None, ge=0.0)
    velocity_noise_max: float | None = spec(None, ge=0.0)
    acceleration_noise_max: float | None = spec(None, ge=0.0)
    dropout_max: float | None = spec(None, ge=0.0)
    delay_max: float | None = spec(None, ge=0.0)
    allow_stuck: bool | None = None


def _sensor_limits(a: SensorLimits, ctx: EnvelopeContext) -> str | None:
    s = ctx.scenario.sensors
    found = []
    for name, limit in (
        ("position_noise", a.position_noise_max),
        ("velocity_noise", a.velocity_noise_max),
        ("acceleration_noise", a.acceleration_noise_max),
    ):
        if limit is not None and getattr(s, name) > limit:
            found.append(f"{name} {getattr(s, name):g} > {limit:g}")
    for fault in s.faults:
        if fault.kind == "dropout" and a.dropout_max is not None and fault.duration > a.dropout_max:
            found.append(
                f"link dropout of {fault.duration:g} s at t={fault.start:g} s (limit {a.dropout_max:g} s)"
            )
        if fault.kind == "delay" and a.delay_max is not None and (fault.delay or 0.0) > a.delay_max:
            found.append(
                f"link delay of {fault.delay:g} s at t={fault.start:g} s (limit {a.delay_max:g} s)"
            )
        if fault.kind == "stuck" and a.allow_stuck is False:
            found.append(f"stuck {fault.signal} sensor at t={fault.start:g} s")
    return "; ".join(found) or None


@dataclass(frozen=True)
class ParameterRanges:
    """Absolute ranges of FMU start values (plant parameters, initial state) by name."""

    ranges: dict[str, tuple[float, float]]


def _parameter_ranges(a: ParameterRanges, ctx: EnvelopeContext) -> str | None:
    values = ctx.binding.start_values(ctx.scenario)
    found = []
    for name, (lo, hi) in a.ranges.items():
        if name not in values:
            raise ConfigError(f"parameter_ranges: {name!r} is not a start value of the problem")
        if not lo <= values[name] <= hi:
            found.append(f"{name} = {values[name]:g} outside [{lo:g}, {hi:g}]")
    return "; ".join(found) or None


@dataclass(frozen=True)
class SignalRate:
    """How fast an exogenous input may change (per second): between steps, or with
    ``window`` the mean rate over every window of that length (a step of the signal is then
    judged by how much it changes the signal within the window, not as an infinite rate)."""

    signal: str
    rise_max: float | None = spec(None, ge=0.0)
    fall_max: float | None = spec(None, ge=0.0)
    window: float | None = spec(None, gt=0.0, unit="s")


def _signal_rate(a: SignalRate, ctx: EnvelopeContext) -> str | None:
    exo = ctx.exogenous
    if a.signal not in exo.names:
        raise ConfigError(f"signal_rate: {a.signal!r} is not an exogenous input ({exo.names})")
    values = exo.column(a.signal)
    if len(values) < 2:
        return None
    h = ctx.scenario.control_period
    k = 1 if a.window is None else max(1, min(round(a.window / h), len(values) - 1))
    rate = (values[k:] - values[:-k]) / (k * h)
    per = "" if a.window is None else f" over {a.window:g} s"
    found = []
    i = int(np.argmax(rate))
    if a.rise_max is not None and rate[i] > a.rise_max * (1 + 1e-9):
        found.append(
            f"{a.signal} rises at {rate[i]:.3g}/s{per} at t={exo.time[i]:.2f} s "
            f"(limit {a.rise_max:g})"
        )
    i = int(np.argmin(rate))
    if a.fall_max is not None and -rate[i] > a.fall_max * (1 + 1e-9):
        found.append(
            f"{a.signal} falls at {-rate[i]:.3g}/s{per} at t={exo.time[i]:.2f} s "
            f"(limit {a.fall_max:g})"
        )
    return "; ".join(found) or None


GENERIC_CHECKS = (
    CheckKind("initial_safe_set", InitialSafeSet, _initial_safe_set,
              "h_i(0) >= 0, and psi_i(0) >= 0 for barriers of relative degree 2"),
    CheckKind("sensor_limits", SensorLimits, _sensor_limits, "noise levels and faults"),
    CheckKind("parameter_ranges", ParameterRanges, _parameter_ranges, "FMU start values"),
    CheckKind("signal_rate", SignalRate, _signal_rate, "rate of an exogenous input"),
)  # fmt: skip


def check_kinds(binding: ProblemBinding) -> dict[str, CheckKind]:
    """The checks a catalogue of this problem may name: the generic ones and the problem's."""
    kinds = {k.name: k for k in GENERIC_CHECKS}
    for kind in binding.checks:
        if kind.name in kinds:
            raise ConfigError(f"problem {binding.name!r}: check {kind.name!r} is defined twice")
        kinds[kind.name] = kind
    return kinds
