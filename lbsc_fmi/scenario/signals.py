"""The scenario's exogenous inputs as per-step arrays, and the physics check of the lead car.

Inputs are held over each control period (zero-order hold) — the same values any master, a
CSV input file or the reference model applies. The lead car's acceleration command over
``[t_k, t_k + h)`` is ``(v(t_k + h) - v(t_k)) / h``, so its velocity meets the profile exactly
at every communication point whenever the command is physically possible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.plant.parameters import PlantParameters
from lbsc_fmi.scenario.model import GradeSegment, LeadSegment, Road, Scenario

__all__ = [
    "ExogenousInputs",
    "exogenous_inputs",
    "grade",
    "lead_velocity",
    "physical_problems",
    "rolling_resistance",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ExogenousInputs:
    """Per-step plant inputs: row k applies over ``[time[k], time[k+1])``."""

    time: FloatArray  # n_steps + 1 communication points
    a1_cmd: FloatArray  # n_steps
    f_roll: FloatArray
    g_dtheta: FloatArray
    lead_velocity: FloatArray  # n_steps + 1, the profile at the communication points

    def stacked(self) -> FloatArray:
        """(n_steps, 3) in the FMU's exogenous input order a1_cmd, f_roll, g_dtheta."""
        return np.column_stack([self.a1_cmd, self.f_roll, self.g_dtheta])


def lead_velocity(segments: tuple[LeadSegment, ...], v0: float, t: FloatArray) -> FloatArray:
    """The lead car's velocity profile at times ``t`` (continuous across segments)."""
    t = np.asarray(t, dtype=float)
    v = np.full_like(t, v0)
    v_start = v0
    for i, seg in enumerate(segments):
        end = segments[i + 1].start if i + 1 < len(segments) else math.inf
        mask = (t >= seg.start) & (t < end)
        v_seg = _segment_velocity(seg, v_start, t[mask])
        v[mask] = v_seg
        if math.isfinite(end):
            v_start = float(_segment_velocity(seg, v_start, np.array([end]))[0])
    return v


def _segment_velocity(seg: LeadSegment, v_start: float, t: FloatArray) -> FloatArray:
    dt = t - seg.start
    if seg.kind in ("accelerate", "brake"):
        assert seg.target_velocity is not None and seg.acceleration is not None
        target, rate = seg.target_velocity, seg.acceleration
        if target >= v_start:
            return np.minimum(v_start + rate * dt, target)
        return np.maximum(v_start - rate * dt, target)
    if seg.kind == "sine":
        assert seg.amplitude is not None and seg.omega is not None and seg.phase is not None
        return v_start + seg.amplitude * (
            np.sin(seg.omega * t + seg.phase) - math.sin(seg.omega * seg.start + seg.phase)
        )
    return np.full_like(t, v_start)


def rolling_resistance(road: Road, t: FloatArray) -> FloatArray:
    times = np.array([p[0] for p in road.rolling_resistance])
    values = np.array([p[1] for p in road.rolling_resistance])
    idx = np.searchsorted(times, t, side="right") - 1
    return np.asarray(values[np.clip(idx, 0, None)], dtype=float)


def grade(segments: tuple[GradeSegment, ...], t: FloatArray) -> FloatArray:
    out = np.zeros_like(np.asarray(t, dtype=float))
    for seg in segments:
        mask = (t >= seg.start) & (t < seg.end)
        out[mask] += seg.offset + seg.amplitude * np.sin(seg.omega * t[mask] + seg.phase)
    return out


def exogenous_inputs(scenario: Scenario) -> ExogenousInputs:
    n, h = scenario.n_steps, scenario.control_period
    time = np.arange(n + 1, dtype=np.float64) * h  # start + k*h: no accumulated drift
    v = lead_velocity(scenario.lead, scenario.plant.v0_1, time)
    return ExogenousInputs(
        time=time,
        a1_cmd=np.diff(v) / h,
        f_roll=rolling_resistance(scenario.road, time[:-1]),
        g_dtheta=grade(scenario.road.grade, time[:-1]),
        lead_velocity=v,
    )


def lead_force(plant: PlantParameters, inputs: ExogenousInputs) -> tuple[FloatArray, FloatArray]:
    """Wheel force the lead car needs at the start and at the end of each step [N]."""
    drag = lambda v: plant.f0 + plant.f1 * v + plant.f2 * v * v  # noqa: E731
    base = plant.M * (inputs.a1_cmd - inputs.g_dtheta) + inputs.f_roll * plant.M * plant.g
    v = inputs.lead_velocity
    return base + drag(v[:-1]), base + drag(v[1:])


def physical_problems(scenario: Scenario) -> list[str]:
    """What the lead car could not physically do in this scenario (empty when all is possible)."""
    inputs = exogenous_inputs(scenario)
    plant = scenario.plant
    problems = []
    v = inputs.lead_velocity
    if np.any(v < 0.0):
        k = int(np.argmax(v < 0.0))
        problems.append(
            f"{_lead_key(scenario, inputs.time[k])}: the lead car's velocity falls to "
            f"{v[k]:.3g} m/s at t={inputs.time[k]:.2f} s (it would drive backwards)"
        )
    force_start, force_end = lead_force(plant, inputs)
    tol = 1e-9 * plant.u_max
    for force in (force_start, force_end):
        bad = (force > plant.u_max + tol) | (force < plant.u_min - tol)
        if np.any(bad):
            k = int(np.argmax(bad))
            problems.append(
                f"{_lead_key(scenario, inputs.time[k])}: at t={inputs.time[k]:.2f} s the lead car "
                f"needs a wheel force of {force[k]:.0f} N (acceleration {inputs.a1_cmd[k]:.3g} m/s2 "
                f"with grade {inputs.g_dtheta[k]:.3g} m/s2), beyond its bounds "
                f"[{plant.u_min:.0f}, {plant.u_max:.0f}] N = [-c_d M g, c_a M g]"
            )
            break
    return problems


def _lead_key(scenario: Scenario, t: float) -> str:
    for i in range(len(scenario.lead) - 1, -1, -1):
        if scenario.lead[i].start <= t:
            return f"lead[{i}] ({scenario.lead[i].kind} from {scenario.lead[i].start} s)"
    return "plant.v0_1"
