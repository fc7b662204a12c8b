"""The scenario type of a problem that needs no typed sections of its own.

FMU start values and exogenous signals are named by FMU variable; ``settings`` holds the
problem's named numbers (safe-set bounds, references, the nominal model the controller
believes), which the binding declares with units and defaults (:class:`Setting`).

Start values come in two sections: ``parameters`` (causality parameter) and
``initial_state``, for an FMU whose initial state is the start values of its outputs, locals
or states (``initial="exact"`` or ``"approx"``, as many tools write them). Both are set before
the FMU is initialized; the binding says which names each may use.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.signals import Signal

__all__ = ["GenericScenario", "Setting"]


@dataclass(frozen=True)
class Setting:
    """A named number of a :class:`GenericScenario`'s settings, as a binding declares it."""

    name: str
    default: float | None = None  # None: every scenario must state it
    unit: str | None = None
    doc: str = ""


@dataclass(frozen=True)
class GenericScenario(ScenarioBase):
    parameters: dict[str, float] = dataclasses.field(default_factory=dict)
    exogenous: dict[str, Signal] = dataclasses.field(default_factory=dict)
    settings: dict[str, float] = dataclasses.field(default_factory=dict)
    # left out of the dump while empty: scenarios without it keep their content hashes
    initial_state: dict[str, float] = dataclasses.field(
        default_factory=dict, metadata={"omit_default": True}
    )

    def setting(self, name: str) -> float:
        return self.settings[name]
