"""The CCC scenario's exogenous inputs per step, and the physics check of the lead car.

Inputs are held over each control period (zero-order hold) — the same values any master, a
CSV input file or the reference model applies. The lead car's acceleration command over
``[t_k, t_k + h)`` is ``(v(t_k + h) - v(t_k)) / h``, so its velocity meets the profile exactly
at every communication point whenever the command is physically possible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.numerics import sin_array
from lbsc_fmi.problems.ccc.plant import EXOGENOUS_INPUTS, PlantParameters
from lbsc_fmi.problems.ccc.scenario import CccScenario, GradeSegment, LeadSegment, Road
from lbsc_fmi.scenario.signals import ExogenousInputs, Segment, communication_times, segment_profile

__all__ = [
    "CccInputs",
    "ccc_inputs",
    "exogenous_inputs",
    "grade",
    "lead_force",
    "lead_velocity",
    "physical_problems",
    "rolling_resistance",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CccInputs:
    """Per-step plant inputs: row k applies over ``[time[k], time[k+1])``."""

    time: FloatArray  # n_steps + 1 communication points
    a1_cmd: FloatArray  # n_steps
    f_roll: FloatArray
    g_dtheta: FloatArray
    lead_velocity: FloatArray  # n_steps + 1, the profile at the communication points

    def stacked(self) -> FloatArray:
        """(n_steps, 3) in the FMU's exogenous input order a1_cmd, f_roll, g_dtheta."""
        return np.column_stack([self.a1_cmd, self.f_roll, self.g_dtheta])


def _as_segment(seg: LeadSegment) -> Segment:
    if seg.kind in ("accelerate", "brake"):
        return Segment("ramp", seg.start, target=seg.target_velocity, rate=seg.acceleration)
    if seg.kind == "sine":
        return Segment("sine", seg.start, amplitude=seg.amplitude, omega=seg.omega, phase=seg.phase)
    return Segment("hold", seg.start)


def lead_velocity(segments: tuple[LeadSegment, ...], v0: float, t: FloatArray) -> FloatArray:
    """The lead car's velocity profile at times ``t`` (continuous across segments)."""
    return segment_profile([_as_segment(s) for s in segments], v0, t)


def rolling_resistance(road: Road, t: FloatArray) -> FloatArray:
    times = np.array([p[0] for p in road.rolling_resistance])
    values = np.array([p[1] for p in road.rolling_resistance])
    idx = np.searchsorted(times, t, side="right") - 1
    return np.asarray(values[np.clip(idx, 0, None)], dtype=float)


def grade(segments: tuple[GradeSegment, ...], t: FloatArray) -> FloatArray:
    out = np.zeros_like(np.asarray(t, dtype=float))
    for seg in segments:
        mask = (t >= seg.start) & (t < seg.end)
        out[mask] += seg.offset + seg.amplitude * sin_array(seg.omega * t[mask] + seg.phase)
    return out


def ccc_inputs(scenario: CccScenario) -> CccInputs:
    time = communication_times(scenario.n_steps, scenario.control_period)
    v = lead_velocity(scenario.lead, scenario.plant.v0_1, time)
    return CccInputs(
        time=time,
        a1_cmd=np.diff(v) / scenario.control_period,
        f_roll=rolling_resistance(scenario.road, time[:-1]),
        g_dtheta=grade(scenario.road.grade, time[:-1]),
        lead_velocity=v,
    )


def exogenous_inputs(scenario: CccScenario) -> ExogenousInputs:
    inputs = ccc_inputs(scenario)
    return ExogenousInputs(names=EXOGENOUS_INPUTS, time=inputs.time, values=inputs.stacked())


def lead_force(plant: PlantParameters, inputs: CccInputs) -> tuple[FloatArray, FloatArray]:
    """Wheel force the lead car needs at the start and at the end of each step [N]."""
    drag = lambda v: plant.f0 + plant.f1 * v + plant.f2 * v * v  # noqa: E731
    base = plant.M * (inputs.a1_cmd - inputs.g_dtheta) + inputs.f_roll * plant.M * plant.g
    v = inputs.lead_velocity
    return base + drag(v[:-1]), base + drag(v[1:])


def physical_problems(scenario: CccScenario) -> list[str]:
    """What the lead car could not physically do in this scenario (empty when all is possible)."""
    inputs = ccc_inputs(scenario)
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


def _lead_key(scenario: CccScenario, t: float) -> str:
    for i in range(len(scenario.lead) - 1, -1, -1):
        if scenario.lead[i].start <= t:
            return f"lead[{i}] ({scenario.lead[i].kind} from {scenario.lead[i].start} s)"
    return "plant.v0_1"
