"""A connected-cruise-control scenario: plant truth, lead-car motion, road, safe set, nominal
model, controller design (paper Sec. V; SPEC readings).

Everything the paper leaves unspecified is a named field here, and the paper scenario file
(``verification/ccc/scenarios/paper.toml``) states each value.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from typing import Literal

from lbsc_fmi.problems.ccc.plant import PlantParameters
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.design import ControllerDesign
from lbsc_fmi.scenario.signals import MAX_OMEGA, MAX_PHASE
from lbsc_fmi.schema import spec

__all__ = [
    "CccDesign",
    "CccScenario",
    "GradeSegment",
    "LeadSegment",
    "NominalModel",
    "Road",
    "SafetySpec",
]


@dataclass(frozen=True)
class LeadSegment:
    """One piece of the lead car's velocity profile, active from ``start`` to the next segment.

    ``accelerate``/``brake``: velocity ramps at ``acceleration`` (a magnitude) to
    ``target_velocity`` and then holds it. ``cruise``: velocity holds. ``sine``:
    ``v(t) = v(start) + amplitude * (sin(omega t + phase) - sin(omega start + phase))``
    with absolute time t.
    """

    kind: Literal["accelerate", "brake", "cruise", "sine"]
    start: float = spec(unit="s", ge=0.0)
    target_velocity: float | None = spec(None, unit="m/s", ge=0.0)
    acceleration: float | None = spec(None, unit="m/s2", gt=0.0)
    amplitude: float | None = spec(None, unit="m/s")
    omega: float | None = spec(None, unit="rad/s", gt=0.0, le=MAX_OMEGA)
    phase: float | None = spec(None, unit="rad", ge=-MAX_PHASE, le=MAX_PHASE)

    def problems(self) -> list[str]:
        needs = {
            "accelerate": ("target_velocity", "acceleration"),
            "brake": ("target_velocity", "acceleration"),
            "cruise": (),
            "sine": ("amplitude", "omega", "phase"),
        }[self.kind]
        out = [
            f"{name} is required for kind {self.kind!r}"
            for name in needs
            if getattr(self, name) is None
        ]
        for f in dataclasses.fields(self):
            if f.name not in (*needs, "kind", "start") and getattr(self, f.name) is not None:
                out.append(f"{f.name} does not apply to kind {self.kind!r}")
        return out


@dataclass(frozen=True)
class GradeSegment:
    """``g*dtheta = offset + amplitude*sin(omega t + phase)`` for ``start <= t < end``."""

    start: float = spec(unit="s", ge=0.0)
    end: float = spec(math.inf, unit="s", finite=False)
    amplitude: float = spec(0.0, unit="m/s2")
    omega: float = spec(0.0, unit="rad/s", ge=0.0, le=MAX_OMEGA)
    phase: float = spec(0.0, unit="rad", ge=-MAX_PHASE, le=MAX_PHASE)
    offset: float = spec(0.0, unit="m/s2")

    def problems(self) -> list[str]:
        return (
            []
            if self.end > self.start
            else [f"end ({self.end}) must be after start ({self.start})"]
        )


@dataclass(frozen=True)
class Road:
    """Road seen by every car at the same time (paper Fig. 2b and Sec. V-A)."""

    rolling_resistance: tuple[tuple[float, float], ...] = spec(
        ((0.0, 0.015),), doc="piecewise-constant schedule of (time s, coefficient) pairs"
    )
    grade: tuple[GradeSegment, ...] = ()

    def problems(self) -> list[str]:
        out = []
        times = [t for t, _ in self.rolling_resistance]
        if not times or times[0] != 0.0:
            out.append("rolling_resistance must start at time 0")
        if any(b <= a for a, b in itertools.pairwise(times)):
            out.append("rolling_resistance times must increase strictly")
        for i, (t, c) in enumerate(self.rolling_resistance):
            if not math.isfinite(t):
                out.append(f"rolling_resistance[{i}] = ({t}, {c}): the time must be finite")
            if not 0.0 <= c < 1.0:
                out.append(f"rolling_resistance[{i}] = ({t}, {c}): coefficient must lie in [0, 1)")
        return out


@dataclass(frozen=True)
class SafetySpec:
    """The safe set of car 4: ``headway_min <= p3 - p4 - l <= headway_max``."""

    headway_min: float = spec(25.0, unit="m", ge=0.0)
    headway_max: float = spec(100.0, unit="m", gt=0.0)

    def problems(self) -> list[str]:
        ok = self.headway_max > self.headway_min
        return (
            []
            if ok
            else [f"headway_max ({self.headway_max}) must exceed headway_min ({self.headway_min})"]
        )


@dataclass(frozen=True)
class NominalModel:
    """Car 4's crude prior knowledge (paper Sec. V-A, "Model Uncertainties").

    Mass, gravity, input bounds and the optimal-velocity law's shape are taken as known
    (equal to the true plant's); these fields are what the paper makes wrong.
    """

    f_roll: float = spec(
        0.2, unit="1", ge=0.0, doc="rolling-resistance coefficient believed for all cars"
    )
    f0: float = spec(0.0, unit="N", ge=0.0)
    f1: float = spec(0.0, unit="N.s/m", ge=0.0)
    f2: float = spec(0.0, unit="N.s2/m2", ge=0.0)
    k_b: float = spec(20.0, unit="N.s/m", ge=0.0, doc="believed human headway gain")
    k_p: float = spec(1000.0, unit="N.s/m", ge=0.0, doc="believed human relative-velocity gain")


@dataclass(frozen=True)
class CccDesign(ControllerDesign):
    """The controller design and car 4's reference speed."""

    desired_velocity: float = spec(20.0, unit="m/s", gt=0.0)


@dataclass(frozen=True)
class CccScenario(ScenarioBase):
    plant: PlantParameters = dataclasses.field(default_factory=PlantParameters)
    lead: tuple[LeadSegment, ...] = ()
    road: Road = dataclasses.field(default_factory=Road)
    safety: SafetySpec = dataclasses.field(default_factory=SafetySpec)
    nominal: NominalModel = dataclasses.field(default_factory=NominalModel)
    design: CccDesign = dataclasses.field(default_factory=CccDesign)

    def problems(self) -> list[str]:
        out = [f"plant: {p}" for p in self.plant.problems()] + super().problems()
        starts = [s.start for s in self.lead]
        if any(b < a for a, b in itertools.pairwise(starts)):
            out.append("lead segments must be in order of start time")
        return out
