"""Operating points of the five-car platoon: every car at the platoon speed v*.

A car holds speed v when its wheel force equals the holding force
``R(v) = F_r(v) + M (f_roll g - g_dtheta)``. The lead holds v* with ``a1_cmd = 0``, car 4
with ``u4 = R(v*)``. A human driver (cars 2, 3, 5) at the speed of the car ahead applies
``k_b (V(B) - v*)``, so it holds v* at the gap where ``V(B*) = v* + R(v*)/k_b``: on the
optimal-velocity ramp ``B* = B_st + (v* + R(v*)/k_b) / ov_slope``. That is an equilibrium
of the platoon (speeds and gaps constant; positions move at v*) iff ``B_st < B* < B_go``,
i.e. ``0 < v* + R(v*)/k_b < v_max``. With Table I (k_b = 30 N s/m) and f_roll = 0.015 it
exists up to about 23 m/s: beyond, the drivers cannot hold v* on the ramp (their gaps grow
and they lag). Then :func:`platoon_point` returns the ramp point at the OV law's inverse of
v*, ``V(B) = v*`` (not an equilibrium: the drivers decelerate by R/M there); the plant's
Jacobian is the same at every point of the ramp with speeds v*, since the gaps enter it only
through the OV slope and the road only additively.

The plant's numbers come from the scenario's start values (``binding.start_values``), by
FMU parameter name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from lbsc_fmi import numerics
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.problems.ccc.inputs import lead_velocity, rolling_resistance
from lbsc_fmi.problems.ccc.scenario import CccScenario

__all__ = [
    "HeldSpeed",
    "PlatoonPoint",
    "held_speeds",
    "holding_force",
    "platoon_point",
    "scenario_point",
]

HUMAN_CARS = (2, 3, 5)


def holding_force(plant: Mapping[str, float], v: float, f_roll: float, g_dtheta: float) -> float:
    """The wheel force that holds speed ``v`` on the road: F_r(v) + M (f_roll g - g_dtheta)."""
    resistance = plant["f0"] + plant["f1"] * v + plant["f2"] * v * v
    return resistance + plant["M"] * (f_roll * plant["g"] - g_dtheta)


@dataclass(frozen=True)
class PlatoonPoint:
    """Every car at ``speed``; ``states`` and ``inputs`` by FMU name. ``equilibrium``: the
    point is one (every acceleration zero); else the human drivers sit at ``V(gap) = speed``
    on the OV ramp. ``needed_v`` = v* + R/k_b, the OV speed the drivers need to hold v*."""

    speed: float
    f_roll: float
    g_dtheta: float
    gap: float  # the human drivers' gap B (cars 2, 3 and 5)
    headway: float  # car 4's gap p3 - p4 - car_length
    needed_v: float
    equilibrium: bool
    states: dict[str, float]
    inputs: dict[str, float]

    @property
    def note(self) -> str:
        if self.equilibrium:
            return f"equilibrium: the human drivers hold v* at B* = {self.gap:.4g} m"
        return (
            f"no equilibrium on the OV ramp: the drivers would need V(B) = {self.needed_v:.4g} "
            f"m/s (beyond the ramp); linearized at V(B) = v*, B = {self.gap:.4g} m"
        )


def platoon_point(
    plant: Mapping[str, float],
    speed: float,
    *,
    f_roll: float,
    g_dtheta: float = 0.0,
    headway: float = 62.5,
) -> PlatoonPoint:
    """The platoon at ``speed`` on the road (``f_roll``, ``g_dtheta``): the equilibrium when
    it exists on the OV ramp, else the ramp point V(B) = speed (see the module docstring).
    Car 5 is last at p5 = 0; car 4 is ``headway`` behind car 3. ConfigError when no car can
    hold the speed (the holding force beyond the force bounds) or the speed is off the
    ramp's range (0, v_max)."""
    slope, b_st, b_go = plant["ov_slope"], plant["B_st"], plant["B_go"]
    v_max, length = plant["v_max"], plant["car_length"]
    if not (0.0 < speed < v_max and slope > 0.0):
        raise ConfigError(f"platoon point: v* = {speed} m/s is not on the OV ramp (0, {v_max})")
    force = holding_force(plant, speed, f_roll, g_dtheta)
    lo, hi = -plant["c_d"] * plant["M"] * plant["g"], plant["c_a"] * plant["M"] * plant["g"]
    if not lo < force < hi:
        raise ConfigError(
            f"platoon point: holding {speed} m/s needs {force:.0f} N, beyond [{lo:.0f}, {hi:.0f}] N"
        )
    needed = speed + force / plant["k_b"] if plant["k_b"] > 0 else math.inf
    equilibrium_gap = b_st + needed / slope
    equilibrium = b_st < equilibrium_gap < b_go
    gap = equilibrium_gap if equilibrium else b_st + speed / slope
    positions = [0.0]  # p5, p4, p3, p2, p1
    for b in (gap, headway, gap, gap):
        positions.append(positions[-1] + b + length)
    states = {f"p{5 - k}": p for k, p in enumerate(positions)}
    states = {f"p{i}": states[f"p{i}"] for i in range(1, 6)} | {f"v{i}": speed for i in range(1, 6)}
    inputs = {"u4": force, "a1_cmd": 0.0, "f_roll": f_roll, "g_dtheta": g_dtheta}
    return PlatoonPoint(speed, f_roll, g_dtheta, gap, headway, needed, equilibrium, states, inputs)


@dataclass(frozen=True)
class HeldSpeed:
    """A speed the lead car holds in a scenario, from ``time`` on, and where it comes from."""

    speed: float
    time: float
    label: str


def held_speeds(scenario: CccScenario) -> tuple[HeldSpeed, ...]:
    """The platoon speeds of a scenario: the initial speed, and those the lead cruises at
    (every accelerate/brake target it reaches before the next segment starts, every cruise,
    the centre of every sine); one entry per distinct speed (its first occurrence, the
    labels joined), in order of speed."""
    lead = scenario.lead
    v0 = scenario.plant.v0_1
    found = [HeldSpeed(v0, 0.0, "the initial state (every car at v0_1)")]

    def held(i: int, speed: float, t: float, what: str) -> None:
        found.append(HeldSpeed(speed, t, f"{_phase(scenario, t)}lead[{i}] {what}, from {t:.3g} s"))

    for i, seg in enumerate(lead):
        end = lead[i + 1].start if i + 1 < len(lead) else scenario.duration
        start_v = float(lead_velocity(lead, v0, np.array([seg.start]))[0])
        if seg.kind in ("accelerate", "brake") and seg.target_velocity and seg.acceleration:
            reached = seg.start + abs(seg.target_velocity - start_v) / seg.acceleration
            if reached < end:
                held(i, seg.target_velocity, reached, f"{seg.kind} target")
        elif seg.kind == "cruise" and seg.start < end:
            held(i, start_v, seg.start, "cruise")
        elif seg.kind == "sine" and seg.amplitude is not None and seg.omega:
            phase = seg.phase or 0.0
            held(
                i,
                start_v - seg.amplitude * numerics.sin(seg.omega * seg.start + phase),
                seg.start,
                "sine centre",
            )
    merged: dict[float, HeldSpeed] = {}
    for h in found:
        key = round(h.speed, 6)
        first = merged.get(key)
        merged[key] = (
            h if first is None else HeldSpeed(first.speed, first.time, f"{first.label}; {h.label}")
        )
    return tuple(sorted(merged.values(), key=lambda h: h.speed))


def _phase(scenario: CccScenario, t: float) -> str:
    for phase in scenario.phases:
        if phase.start <= t < phase.end:
            return f"{phase.name}: "
    return ""


def scenario_point(
    scenario: CccScenario, plant: Mapping[str, float], held: HeldSpeed
) -> PlatoonPoint:
    """:func:`platoon_point` at a held speed on the scenario's road at the time it is first
    held: its rolling-resistance coefficient then, and the mean of the grade (the offsets
    of the grade segments active then; a sine averages out); car 4's headway at the middle
    of the safe set."""
    t = np.array([held.time])
    mean_grade = float(sum(g.offset for g in scenario.road.grade if g.start <= held.time < g.end))
    return platoon_point(
        plant,
        held.speed,
        f_roll=float(rolling_resistance(scenario.road, t)[0]),
        g_dtheta=mean_grade,
        headway=0.5 * (scenario.safety.headway_min + scenario.safety.headway_max),
    )
