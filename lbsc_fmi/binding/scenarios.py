"""The binding's rules for scenarios, and the ready-made pieces of a problem whose scenarios
are :class:`~lbsc_fmi.scenario.generic.GenericScenario` (start values and exogenous signals by
FMU variable name)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.scenario.generic import GenericScenario
from lbsc_fmi.scenario.signals import ExogenousInputs, communication_times

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding, Variable

__all__ = ["generic_exogenous", "generic_problems", "generic_start_values", "with_defaults"]


def generic_problems(binding: ProblemBinding, scenario: ScenarioBase) -> list[str]:
    out = []
    if scenario.problem is not None and scenario.problem != binding.name:
        out.append(f"problem: the scenario is for {scenario.problem!r}, not {binding.name!r}")
    measured = set(binding.measurement_names)
    for i, fault in enumerate(scenario.sensors.faults):
        if fault.signal is not None and fault.signal not in measured:
            out.append(f"sensors.faults[{i}].signal: {fault.signal!r} is not a measured output")
    if isinstance(scenario, GenericScenario):
        out += _generic_sections(binding, scenario)
    return out


def _generic_sections(binding: ProblemBinding, scenario: GenericScenario) -> list[str]:
    out = []
    params = {p.name for p in binding.parameters}
    for name in scenario.parameters:
        if name not in params:
            out.append(f"parameters.{name}: not a parameter of this problem ({sorted(params)})")
    exogenous = set(binding.exogenous_names)
    for name in scenario.exogenous:
        if name not in exogenous:
            out.append(f"exogenous.{name}: not an exogenous input ({sorted(exogenous)})")
    for name in sorted(exogenous - set(scenario.exogenous)):
        out.append(f"exogenous.{name}: required (a signal for this FMU input)")
    settings = {s.name: s for s in binding.settings}
    for name in scenario.settings:
        if name not in settings:
            out.append(f"settings.{name}: unknown setting (known: {sorted(settings)})")
    for name, setting in settings.items():
        if setting.default is None and name not in scenario.settings:
            out.append(f"settings.{name}: required ({setting.doc or setting.unit or 'a number'})")
    return out


def with_defaults(binding: ProblemBinding, scenario: Any) -> Any:
    """A generic scenario with every setting the binding declares (stated or default)."""
    if not isinstance(scenario, GenericScenario):
        return scenario
    merged = {s.name: s.default for s in binding.settings if s.default is not None}
    merged.update(scenario.settings)
    return scenario.replace(settings=merged)


def generic_start_values(scenario: GenericScenario) -> dict[str, float]:
    return dict(scenario.parameters)


def generic_exogenous(
    variables: ProblemBinding | Sequence[str | Variable],
) -> Callable[[GenericScenario], ExogenousInputs]:
    """``exogenous_inputs`` for a generic-scenario problem: each signal at ``t_k``, in the
    order of ``variables`` (the binding's ``exogenous``, or a binding: its exogenous names)."""
    if isinstance(variables, Sequence):
        names = tuple(v if isinstance(v, str) else v.name for v in variables)
    else:
        names = variables.exogenous_names

    def exogenous_inputs(scenario: GenericScenario) -> ExogenousInputs:
        time = communication_times(scenario.n_steps, scenario.control_period)
        columns = [scenario.exogenous[name].sample(time[:-1]) for name in names]
        values = np.column_stack(columns) if columns else np.zeros((scenario.n_steps, 0))
        return ExogenousInputs(names=names, time=time, values=values)

    return exogenous_inputs
