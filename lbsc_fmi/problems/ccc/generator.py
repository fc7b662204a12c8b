"""Random connected-cruise-control scenarios (the campaign files' ``[space]`` table).

Lead-car profiles are made of segments (accelerate, cruise, brake, sine) whose rates are drawn
as fractions of what the lead car can physically do on the drawn road, so every scenario is
physically possible; fractions above the envelope's limit produce out-of-envelope scenarios on
purpose (they are classified, not avoided).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from lbsc_fmi.problems.ccc.inputs import lead_velocity, physical_problems
from lbsc_fmi.problems.ccc.scenario import CccScenario, GradeSegment, LeadSegment, Road
from lbsc_fmi.scenario.base import Phase
from lbsc_fmi.scenario.draw import Draw, InfeasibleDraw, draw_sensors, ranges_problems
from lbsc_fmi.schema import spec

__all__ = ["CccGenerator", "ScenarioSpace", "draw_scenario"]

Range = tuple[float, float]


@dataclass(frozen=True)
class ScenarioSpace:
    """The ranges scenarios are drawn from (a campaign file's ``[space]`` table)."""

    duration: float = spec(100.0, unit="s", gt=0.0)
    segments: tuple[int, int] = (2, 5)
    lead_velocity: Range = (12.0, 32.0)  # m/s, initial and target velocities
    effort: Range = (0.1, 1.0)  # fraction of the lead's available force for ramps
    sine_amplitude: Range = (0.2, 2.0)  # m/s
    sine_omega: Range = (0.1, 1.0)  # rad/s
    rolling_resistance: Range = (0.005, 0.04)
    rolling_changes: tuple[int, int] = (0, 4)
    grade_probability: float = spec(0.5, ge=0.0, le=1.0)
    grade_amplitude: Range = (0.0, 2.0)  # m/s2
    grade_omega: Range = (0.1, 1.0)  # rad/s
    mass_ratio: Range = (0.9, 1.1)
    drag_ratio: Range = (0.5, 2.0)
    human_gain_ratio: Range = (0.5, 1.5)
    headway: Range = (30.0, 90.0)  # m, every initial gap
    velocity: Range = (15.0, 25.0)  # m/s, the platoon's initial speed
    relative_velocity: Range = (-1.5, 1.5)  # m/s, per-car deviation
    noise_probability: float = spec(0.5, ge=0.0, le=1.0)
    position_noise: Range = (0.0, 0.3)
    velocity_noise: Range = (0.0, 0.05)
    acceleration_noise: Range = (0.0, 0.1)
    fault_probability: float = spec(0.3, ge=0.0, le=1.0)
    dropout: Range = (0.1, 1.0)  # s
    delay: Range = (0.02, 0.2)  # s
    stuck_probability: float = spec(0.0, ge=0.0, le=1.0)

    def problems(self) -> list[str]:
        return ranges_problems(self)


def _drag(p: Any, v: float) -> float:
    return float(p.f0 + p.f1 * v + p.f2 * v * v)


def draw_scenario(draw: Draw, space: ScenarioSpace, base: CccScenario, name: str) -> CccScenario:
    """A physically possible scenario; design, nominal model and safety come from ``base``."""
    plant = base.plant
    m, dr, hg = (
        draw.uniform(*space.mass_ratio),
        draw.uniform(*space.drag_ratio),
        draw.uniform(*space.human_gain_ratio),
    )
    v0 = draw.uniform(*space.velocity)
    gaps = [draw.uniform(*space.headway) for _ in range(4)]
    v_init = [
        min(max(v0 + draw.uniform(*space.relative_velocity), 1.0), plant.v_max) for _ in range(5)
    ]
    positions = np.cumsum([0.0, *[g + plant.car_length for g in reversed(gaps)]])[::-1]
    plant = plant.replace(
        M=plant.M * m,
        f0=plant.f0 * dr,
        f1=plant.f1 * dr,
        f2=plant.f2 * dr,
        k_b=plant.k_b * hg,
        k_p=plant.k_p * hg,
        **{f"p0_{i + 1}": float(positions[i]) for i in range(5)},
        **{f"v0_{i + 1}": v_init[i] for i in range(5)},
    )
    duration = space.duration
    # road
    n_changes = draw.integer(*space.rolling_changes)
    times = sorted({round(draw.uniform(0.0, duration), 2) for _ in range(n_changes)} - {0.0})
    rolling = tuple((t, round(draw.uniform(*space.rolling_resistance), 4)) for t in [0.0, *times])
    grade: tuple[GradeSegment, ...] = ()
    amp = 0.0
    if draw.chance(space.grade_probability):
        amp = draw.uniform(*space.grade_amplitude)
        start = round(draw.uniform(0.0, duration), 2)
        grade = (
            GradeSegment(
                start=start,
                amplitude=amp,
                omega=draw.uniform(*space.grade_omega),
                phase=draw.uniform(0.0, 2 * math.pi),
            ),
        )
    road = Road(rolling_resistance=rolling, grade=grade)
    # lead car: rates as fractions of the force left after the worst road
    f_max = max(c for _, c in rolling)
    f_min = min(c for _, c in rolling)
    g = plant.g
    v_lo, v_hi = space.lead_velocity
    accel_room = plant.c_a * g - f_max * g - _drag(plant, v_hi) / plant.M - amp
    brake_room = plant.c_d * g + f_min * g + _drag(plant, 0.0) / plant.M - amp
    segments: list[LeadSegment] = []
    n_seg = draw.integer(*space.segments)
    starts = sorted(round(draw.uniform(0.0, duration * 0.9), 2) for _ in range(n_seg))
    for t0 in starts:
        v = float(lead_velocity(tuple(segments), v_init[0], np.array([t0]))[0])
        kind = ("accelerate", "cruise", "brake", "sine")[draw.integer(0, 3)]
        if kind in ("accelerate", "brake"):
            target = draw.uniform(v_lo, v_hi)
            ramp: Literal["accelerate", "brake"] = "accelerate" if target >= v else "brake"
            room = accel_room if ramp == "accelerate" else brake_room
            rate = max(room * draw.uniform(*space.effort), 0.05)
            segments.append(
                LeadSegment(kind=ramp, start=t0, target_velocity=target, acceleration=rate)
            )
        elif kind == "sine":
            omega = draw.uniform(*space.sine_omega)
            room = min(accel_room, brake_room) * draw.uniform(*space.effort)
            amplitude = min(
                draw.uniform(*space.sine_amplitude), max(room, 0.0) / omega, (v - 1.0) / 2.0
            )
            if amplitude > 0.0:
                segments.append(
                    LeadSegment(
                        kind="sine",
                        start=t0,
                        amplitude=amplitude,
                        omega=omega,
                        phase=draw.uniform(0.0, 2 * math.pi),
                    )
                )
        else:
            segments.append(LeadSegment(kind="cruise", start=t0))
    sensors = draw_sensors(draw, space, duration, stuck_signal="v4")
    scenario = base.replace(
        name=name,
        description="drawn by lbsc-fmi verify",
        duration=duration,
        plant=plant,
        lead=tuple(segments),
        road=road,
        sensors=sensors,
        phases=(Phase(name="episode", start=0.0, end=duration),),
    )
    problems = scenario.problems() + physical_problems(scenario)
    if problems:
        raise InfeasibleDraw("; ".join(problems))
    return scenario


class CccGenerator:
    """The CCC problem's scenario generator."""

    space_type = ScenarioSpace

    def draw(self, draw: Any, space: Any, base: Any, name: str) -> Any:
        return draw_scenario(draw, space, base, name)
