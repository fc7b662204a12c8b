"""Random scenarios of a generic-scenario problem (the campaign file's ``[space]`` table):
FMU parameters, the binding's settings and initial-state start values drawn uniformly from
stated ranges, each named exogenous input a random profile of segments (ramps at drawn rates
to drawn values, holds, optional sines), and the sensors. Used by any problem whose scenarios
are :class:`GenericScenario` (the ACC benchmark, a user's problem).

The fields added after the first campaigns ran (``settings``, ``initial_state``,
``angle_noise``) are left out of the space's dump while unused and draw nothing then, so an
older campaign keeps its id and draws the very same scenarios."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Collection
from dataclasses import dataclass
from typing import Any, Literal

from lbsc_fmi.scenario.base import Phase
from lbsc_fmi.scenario.draw import Draw, InfeasibleDraw, draw_sensors, ranges_problems
from lbsc_fmi.scenario.generic.scenario import GenericScenario
from lbsc_fmi.scenario.signals import Segment, Signal
from lbsc_fmi.schema import spec

__all__ = ["GenericGenerator", "GenericSpace", "SignalSpace", "generic_space_problems"]

Range = tuple[float, float]
_OMITTED = {"omit_default": True}  # schema.dump leaves the field out while it is empty


@dataclass(frozen=True)
class SignalSpace:
    """A random profile: starts in ``initial``, then ``segments`` pieces at random times, each
    a ramp to a value in ``values`` at a rate in ``rate``, a hold, or (with
    ``sine_probability``) a sine of amplitude ``sine_amplitude`` and frequency ``sine_omega``."""

    initial: Range
    values: Range
    rate: Range
    segments: tuple[int, int] = (1, 4)
    hold_probability: float = spec(0.25, ge=0.0, le=1.0)
    sine_probability: float = spec(0.0, ge=0.0, le=1.0)
    sine_amplitude: Range = (0.0, 0.0)
    sine_omega: Range = (0.1, 1.0)

    def problems(self) -> list[str]:
        out = ranges_problems(self)
        if self.rate[0] <= 0.0:
            out.append(f"rate: must be > 0, got {self.rate[0]}")
        if self.segments[0] < 0:
            out.append("segments: the fewest segments must be >= 0")
        return out


@dataclass(frozen=True)
class GenericSpace:
    duration: float = spec(100.0, unit="s", gt=0.0)
    parameters: dict[str, Range] = dataclasses.field(default_factory=dict)
    # the binding's settings and initial-state variables, by name (drawn uniformly)
    settings: dict[str, Range] = dataclasses.field(default_factory=dict, metadata=_OMITTED)
    initial_state: dict[str, Range] = dataclasses.field(default_factory=dict, metadata=_OMITTED)
    exogenous: dict[str, SignalSpace] = dataclasses.field(default_factory=dict)
    noise_probability: float = spec(0.0, ge=0.0, le=1.0)
    position_noise: Range = (0.0, 0.0)
    velocity_noise: Range = (0.0, 0.0)
    acceleration_noise: Range = (0.0, 0.0)
    angle_noise: tuple[float, float] = spec((0.0, 0.0), unit="rad", ge=0.0, omit_default=True)
    fault_probability: float = spec(0.0, ge=0.0, le=1.0)
    dropout: Range = (0.1, 1.0)  # s
    delay: Range = (0.02, 0.2)  # s
    stuck_probability: float = spec(0.0, ge=0.0, le=1.0)

    def problems(self) -> list[str]:
        return ranges_problems(self)


def generic_space_problems(
    space: GenericSpace,
    *,
    parameters: Collection[str],
    exogenous: Collection[str],
    settings: Collection[str],
    initial_state: Collection[str],
) -> list[str]:
    """What of ``space`` a problem with these FMU ``parameters``, ``exogenous`` inputs,
    declared ``settings`` and ``initial_state`` variables does not have (each message names
    the key, under ``space``)."""
    out = []
    for key, names, what in (
        ("parameters", parameters, "an FMU parameter the binding declares"),
        ("settings", settings, "a setting the binding declares"),
        ("initial_state", initial_state, "an initial-state variable the binding declares"),
        ("exogenous", exogenous, "an exogenous input of the binding"),
    ):
        for name in getattr(space, key):
            if name not in names:
                out.append(f"space.{key}.{name}: not {what} ({sorted(names)})")
    return out


def _profile(draw: Draw, space: SignalSpace, duration: float) -> Signal:
    initial = draw.uniform(*space.initial)
    n = draw.integer(*space.segments)
    starts = sorted(round(draw.uniform(0.0, duration * 0.9), 2) for _ in range(n))
    segments: list[Segment] = []
    for start in starts:
        kind: Literal["hold", "ramp", "sine"] = "ramp"
        if draw.chance(space.sine_probability):
            kind = "sine"
        elif draw.chance(space.hold_probability):
            kind = "hold"
        if kind == "ramp":
            target = draw.uniform(*space.values)
            segments.append(Segment("ramp", start, target=target, rate=draw.uniform(*space.rate)))
        elif kind == "sine":
            amplitude = draw.uniform(*space.sine_amplitude)
            segments.append(
                Segment(
                    "sine",
                    start,
                    amplitude=amplitude,
                    omega=draw.uniform(*space.sine_omega),
                    phase=draw.uniform(0.0, 2 * math.pi),
                )
            )
        else:
            segments.append(Segment("hold", start))
    return Signal(kind="segments", value=initial, segments=tuple(segments))


class GenericGenerator:
    """Draws :class:`GenericScenario` s around a base scenario (its design and settings)."""

    space_type = GenericSpace

    def __init__(
        self,
        stuck_signal: str | None = None,
        check: Callable[[Any], list[str]] | None = None,
    ) -> None:
        self.stuck_signal = stuck_signal
        self.check = check  # the problem's own scenario rules (a draw they refuse is redrawn)

    def draw(self, draw: Any, space: Any, base: Any, name: str) -> Any:
        if not isinstance(base, GenericScenario):
            raise TypeError("GenericGenerator draws generic scenarios only")
        parameters = dict(base.parameters)
        for key, (lo, hi) in space.parameters.items():
            parameters[key] = draw.uniform(lo, hi)
        # after the parameters, before the signals: a space without them draws as it did
        settings = dict(base.settings)
        for key, (lo, hi) in space.settings.items():
            settings[key] = draw.uniform(lo, hi)
        initial_state = dict(base.initial_state)
        for key, (lo, hi) in space.initial_state.items():
            initial_state[key] = draw.uniform(lo, hi)
        exogenous = dict(base.exogenous)
        for key, signal_space in space.exogenous.items():
            exogenous[key] = _profile(draw, signal_space, space.duration)
        sensors = draw_sensors(draw, space, space.duration, self.stuck_signal)
        scenario = base.replace(
            name=name,
            description="drawn by lbsc-fmi verify",
            duration=space.duration,
            parameters=parameters,
            settings=settings,
            initial_state=initial_state,
            exogenous=exogenous,
            sensors=sensors,
            phases=(Phase(name="episode", start=0.0, end=space.duration),),
        )
        problems = scenario.problems() + (self.check(scenario) if self.check else [])
        if problems:
            raise InfeasibleDraw("; ".join(problems))
        return scenario
