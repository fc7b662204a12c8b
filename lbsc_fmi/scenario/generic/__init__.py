"""The generic-scenario kit, in one place: a problem that needs no scenario type of its own
states FMU start values and exogenous signals by FMU variable name and its named numbers as
settings (:class:`GenericScenario`, :class:`Setting`); the rules such a scenario follows and
the binding pieces that read it (:mod:`.rules`); random scenarios of it for campaigns
(:class:`GenericGenerator` over a :class:`GenericSpace`, :mod:`.space`)."""

from __future__ import annotations

from lbsc_fmi.scenario.generic.rules import (
    generic_exogenous,
    generic_scenario_problems,
    generic_start_values,
    with_defaults,
)
from lbsc_fmi.scenario.generic.scenario import GenericScenario, Setting
from lbsc_fmi.scenario.generic.space import (
    GenericGenerator,
    GenericSpace,
    SignalSpace,
    generic_space_problems,
)

__all__ = [
    "GenericGenerator",
    "GenericScenario",
    "GenericSpace",
    "Setting",
    "SignalSpace",
    "generic_exogenous",
    "generic_scenario_problems",
    "generic_space_problems",
    "generic_start_values",
    "with_defaults",
]
