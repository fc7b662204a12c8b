"""What every scenario states, whatever the problem: its name, length, control period, the
controller design, the sensors, the phases a run is summarized over and how the master couples
plant and controller.

A problem's scenario type subclasses :class:`ScenarioBase` with its own typed sections (the
plant's true parameters, the exogenous signals, the safe set, the nominal model); the
generic one, for a problem that needs nothing more, is :class:`GenericScenario`.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Any, Literal, TypeVar, get_args

from lbsc_fmi.scenario.design import ControllerDesign
from lbsc_fmi.scenario.reference import ReferenceInput
from lbsc_fmi.scenario.sensors import Sensors
from lbsc_fmi.schema import spec

__all__ = ["COUPLINGS", "MAX_STEPS", "Coupling", "Phase", "ScenarioBase", "coupling_problem"]

#: The most control steps an episode may have (its record holds a row per step: 10 million
#: rows of ~40 columns are 3 GB).
MAX_STEPS = 10_000_000

S = TypeVar("S", bound="ScenarioBase")

#: How the master couples plant and controller (:func:`lbsc_fmi.master.cosim.run_episode`):
#: ``gauss-seidel`` runs step k with the decision made from the outputs at t_k; ``jacobi``
#: (co-simulation engines that step every FMU in parallel, e.g. libcosim) with the decision
#: of step k-1 (step 0 with the decision of t_0).
Coupling = Literal["gauss-seidel", "jacobi"]
COUPLINGS: tuple[str, ...] = get_args(Coupling)


def coupling_problem(value: object, name: str = "coupling") -> str | None:
    """Why ``value`` is not a coupling (None: it is one); the message names ``name``."""
    if value in COUPLINGS:
        return None
    return f"{name}: {value!r} is not one of {list(COUPLINGS)}"


@dataclass(frozen=True)
class Phase:
    name: str
    start: float = spec(unit="s", ge=0.0)
    end: float = spec(unit="s", gt=0.0)

    def problems(self) -> list[str]:
        return (
            []
            if self.end > self.start
            else [f"end ({self.end}) must be after start ({self.start})"]
        )


@dataclass(frozen=True)
class ScenarioBase:
    name: str
    description: str = ""
    problem: str | None = spec(None, doc="the problem this scenario is for (checked at load)")
    duration: float = spec(100.0, unit="s", gt=0.0)
    control_period: float = spec(0.02, unit="s", gt=0.0)
    coupling: Coupling = "gauss-seidel"  # how the master couples plant and controller
    design: ControllerDesign = dataclasses.field(default_factory=ControllerDesign)
    sensors: Sensors = dataclasses.field(default_factory=Sensors)
    phases: tuple[Phase, ...] = ()
    # u_ref of every QP controller (none: u_ref = 0, the paper's min-norm input)
    reference_input: ReferenceInput | None = None

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.control_period)

    def episode_phases(self) -> tuple[Phase, ...]:
        """The phases, or one phase over the whole episode when the scenario states none."""
        return self.phases or (Phase(name="episode", start=0.0, end=self.duration),)

    def problems(self) -> list[str]:
        out = []
        steps = self.duration / self.control_period
        if not steps <= MAX_STEPS:
            return [
                f"duration / control_period = {self.duration:g} s / {self.control_period:g} s "
                f"= {steps:.4g} steps; an episode has at most {MAX_STEPS:,}"
            ]
        if abs(steps - round(steps)) > 1e-9 * steps:
            out.append(f"duration ({self.duration}) must be a whole number of control periods")
        for i, phase in enumerate(self.phases):
            if phase.end > self.duration + 1e-9:
                out.append(f"phases[{i}] ends after the episode ({phase.end} > {self.duration})")
        for a, b in itertools.pairwise(self.phases):
            if b.start < a.start:
                out.append("phases must be in order of start time")
                break
        return out

    def replace(self: S, **changes: Any) -> S:
        return dataclasses.replace(self, **changes)
