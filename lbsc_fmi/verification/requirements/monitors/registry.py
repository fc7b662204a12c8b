"""The monitors a catalogue's requirements may name, and a requirement's margin on one run."""

from __future__ import annotations

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.verification.requirements.monitors import (
    comfort,
    inputs,
    learning,
    safety,
    stability,
    temporal,
    timing,
)
from lbsc_fmi.verification.requirements.monitors.base import Judged, MonitorContext, MonitorKind

__all__ = ["MONITORS", "margin", "worst_time"]

MONITORS: dict[str, MonitorKind] = {
    k.name: k
    for family in (safety, stability, inputs, timing, learning, comfort, temporal)
    for k in family.KINDS
}


def margin(
    requirement: Judged, trajectory: Trajectory, scenario: ScenarioBase, binding: ProblemBinding
) -> float | None:
    if trajectory.n == 0:
        return None
    ctx = MonitorContext(binding, scenario, trajectory, requirement.id)
    return MONITORS[requirement.monitor].monitor(requirement.params, ctx)


def worst_time(
    requirement: Judged, trajectory: Trajectory, scenario: ScenarioBase, binding: ProblemBinding
) -> float | None:
    """The time [s] of the step where the requirement's margin is attained (for a step:
    its start), or None: no run, a monitor without one such instant (qp_solved, gp_coverage)
    or a requirement that does not apply."""
    kind = MONITORS[requirement.monitor]
    if trajectory.n == 0 or kind.worst is None:
        return None
    ctx = MonitorContext(binding, scenario, trajectory, requirement.id)
    return kind.worst(requirement.params, ctx)
