"""Random scenarios, written once per problem and drawn two ways.

A problem's :class:`~lbsc_fmi.binding.ScenarioGenerator` builds a scenario from a
:class:`Draw` source. With :class:`HypothesisDraw` the choices come from hypothesis (search
mode: ``target`` pushes them toward the boundary and failures shrink to minimal
counterexamples); with :class:`NumpyDraw` they are i.i.d. uniform from a seeded generator
(statistical mode: every draw is from the same stated distribution, so violation counts
support a Clopper-Pearson bound). A generator raises :class:`InfeasibleDraw` for choices that
give a physically impossible scenario; they are drawn again.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Protocol

import numpy as np
from hypothesis import reject
from hypothesis import strategies as st

from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.sensors import Fault, Sensors

__all__ = [
    "Draw",
    "HypothesisDraw",
    "InfeasibleDraw",
    "NumpyDraw",
    "draw_sensors",
    "ranges_problems",
    "sample_scenario",
    "scenarios",
]

Range = tuple[float, float]


class Draw(Protocol):
    def uniform(self, lo: float, hi: float) -> float: ...

    def integer(self, lo: int, hi: int) -> int: ...

    def chance(self, p: float) -> bool: ...


class NumpyDraw:
    """i.i.d. draws from a seeded NumPy generator."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def uniform(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi)) if hi > lo else float(lo)

    def integer(self, lo: int, hi: int) -> int:
        return int(self.rng.integers(lo, hi + 1))

    def chance(self, p: float) -> bool:
        return bool(self.rng.random() < p)


class HypothesisDraw:
    """Draws from hypothesis' ``data.draw`` (inside ``@st.composite``)."""

    def __init__(self, draw: Any) -> None:
        self._draw = draw

    def uniform(self, lo: float, hi: float) -> float:
        if hi <= lo:
            return float(lo)
        value: float = self._draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))
        return value

    def integer(self, lo: int, hi: int) -> int:
        value: int = self._draw(st.integers(lo, hi))
        return value

    def chance(self, p: float) -> bool:
        if p <= 0.0:
            return False
        if p >= 1.0:
            return True
        # False shrinks first: a fault or a grade is the less simple choice
        value: bool = self._draw(st.floats(0.0, 1.0, allow_nan=False)) >= 1.0 - p
        return value


class InfeasibleDraw(Exception):
    """The drawn choices give a physically impossible scenario (rare; drawn again)."""


def ranges_problems(space: Any) -> list[str]:
    """Every (low, high) field of a space dataclass with low above high."""
    out = []
    for f in dataclasses.fields(space):
        value = getattr(space, f.name)
        if isinstance(value, tuple) and len(value) == 2 and value[0] > value[1]:
            out.append(f"{f.name}: low {value[0]} exceeds high {value[1]}")
        if isinstance(value, dict):
            for key, item in value.items():
                if isinstance(item, tuple) and len(item) == 2 and item[0] > item[1]:
                    out.append(f"{f.name}.{key}: low {item[0]} exceeds high {item[1]}")
    return out


def draw_sensors(draw: Draw, space: Any, duration: float, stuck_signal: str | None) -> Sensors:
    """Noise levels and at most one link fault (and one stuck sensor), from a space's
    ``noise_probability``, ``*_noise``, ``fault_probability``, ``dropout``, ``delay`` and
    ``stuck_probability`` fields. ``angle_noise`` is optional (a space without it draws no
    angle noise); an empty range, e.g. its default (0, 0), draws nothing, so the other
    choices are what they were without it."""
    sensors = Sensors()
    if draw.chance(space.noise_probability):
        sensors = Sensors(
            position_noise=draw.uniform(*space.position_noise),
            velocity_noise=draw.uniform(*space.velocity_noise),
            acceleration_noise=draw.uniform(*space.acceleration_noise),
            angle_noise=draw.uniform(*getattr(space, "angle_noise", (0.0, 0.0))),
            seed=draw.integer(0, 2**31 - 1),
        )
    faults: list[Fault] = []
    if draw.chance(space.fault_probability):
        start = round(draw.uniform(0.0, duration * 0.9), 2)
        if draw.chance(0.5):
            faults.append(Fault(kind="dropout", start=start, duration=draw.uniform(*space.dropout)))
        else:
            faults.append(
                Fault(
                    kind="delay",
                    start=start,
                    duration=draw.uniform(1.0, 10.0),
                    delay=draw.uniform(*space.delay),
                )
            )
    if stuck_signal is not None and draw.chance(space.stuck_probability):
        start = round(draw.uniform(0.0, duration * 0.9), 2)
        faults.append(
            Fault(kind="stuck", start=start, duration=draw.uniform(0.1, 2.0), signal=stuck_signal)
        )
    return dataclasses.replace(sensors, faults=tuple(faults))


def scenarios(
    generator: Any, space: Any, base: Any, name: str = "search"
) -> st.SearchStrategy[Any]:
    """The hypothesis strategy of a problem's generator."""

    @st.composite
    def build(draw: Any) -> Any:
        try:
            return _coupled(generator.draw(HypothesisDraw(draw), space, base, name), base)
        except InfeasibleDraw:
            reject()

    return build()


def _coupled(scenario: ScenarioBase, base: ScenarioBase) -> ScenarioBase:
    """A drawn scenario runs under the base's coupling, whatever the generator copied."""
    return (
        scenario if scenario.coupling == base.coupling else scenario.replace(coupling=base.coupling)
    )


def sample_scenario(
    generator: Any, space: Any, base: Any, seed: int, index: int, attempts: int = 100
) -> Any:
    """Scenario ``index`` of a statistical campaign: i.i.d., reproducible from (seed, index)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
    for _ in range(attempts):
        try:
            return _coupled(
                generator.draw(NumpyDraw(rng), space, base, f"scenario-{index:05d}"), base
            )
        except InfeasibleDraw:
            continue
    raise InfeasibleDraw(
        f"no physically possible scenario in {attempts} draws: the space is too wide"
    )
