"""What every monitor is built on: the record it is registered by (:class:`MonitorKind`) and
what its function may look at (:class:`MonitorContext`)."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.truth import barrier_values
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = ["Judged", "MonitorContext", "MonitorKind", "NoParams", "time_at"]


class MonitorContext:
    """One run as a monitor sees it: the binding, the scenario, the recorded trajectory and
    (computed once, on demand) the control problem and its barriers. ``requirement`` is the
    id of the requirement judged, for messages."""

    def __init__(
        self,
        binding: ProblemBinding,
        scenario: ScenarioBase,
        trajectory: Trajectory,
        requirement: str = "",
    ) -> None:
        self.binding = binding
        self.scenario = scenario
        self.trajectory = trajectory
        self.requirement = requirement

    @functools.cached_property
    def problem(self) -> Any:
        return self.binding.control_problem(self.scenario)

    @functools.cached_property
    def barriers(self) -> dict[str, np.ndarray]:
        return barrier_values(self.binding, self.problem, self.trajectory)

    def inputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, m) recorded inputs and the (m,) bounds."""
        u = np.column_stack([self.trajectory[name] for name in self.problem.input_names])
        return u, np.asarray(self.problem.u_min), np.asarray(self.problem.u_max)


Monitor = Callable[[Any, MonitorContext], float | None]
WorstTime = Callable[[Any, MonitorContext], float | None]

#: ``validate(params, binding) -> what is wrong``: a monitor's parameters checked against the
#: problem when the catalogue is loaded, before anything runs
Validate = Callable[[Any, ProblemBinding], list[str]]


@dataclass(frozen=True)
class MonitorKind:
    """A monitor a requirement may name: its parameters (a frozen dataclass loaded with
    :func:`lbsc_fmi.schema.load` from the requirement's other keys) and
    ``monitor(params, context) -> margin`` (None: the requirement does not apply to the run)."""

    name: str
    params: type
    monitor: Monitor
    doc: str = ""
    worst: WorstTime | None = None  # when the margin is attained (None: not one instant)
    # the margin measures the machine (CPU time), not the run: a scenario that fails it is
    # re-run, the requirement's `remeasure` times (which it must then state; others may not)
    timing: bool = False
    safety: bool = False  # it judges the safe set: the controller comparison ranks on it
    traced: bool = False  # the report keeps and draws the worst case's trajectory
    validate: Validate | None = None


class Judged(Protocol):
    """What :func:`~.registry.margin` reads of a requirement (a catalogue's
    :class:`~lbsc_fmi.verification.requirements.catalogue.Requirement`)."""

    @property
    def id(self) -> str: ...

    @property
    def monitor(self) -> str: ...

    @property
    def params(self) -> Any: ...


@dataclass(frozen=True)
class NoParams:
    """A monitor that takes no parameters."""


def time_at(ctx: MonitorContext, values: np.ndarray) -> float | None:
    """The time of the step where ``values`` (one per step) is smallest."""
    if values.size == 0 or not np.any(np.isfinite(values)):
        return None
    return float(ctx.trajectory["time"][int(np.argmin(values))])
