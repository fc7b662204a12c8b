"""The rules of a generic scenario against the problem it is for, and the ready-made binding
pieces of a generic-scenario problem: start values and exogenous signals by FMU variable name.

They take the names a binding declares, not the binding, so the scenario layer stays below
it."""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from typing import Protocol

import numpy as np

from lbsc_fmi.scenario.generic.scenario import GenericScenario, Setting
from lbsc_fmi.scenario.signals import ExogenousInputs, communication_times

__all__ = [
    "generic_exogenous",
    "generic_scenario_problems",
    "generic_start_values",
    "with_defaults",
]


class _Named(Protocol):
    @property
    def name(self) -> str: ...


def generic_scenario_problems(
    scenario: GenericScenario,
    *,
    parameters: Collection[str],
    exogenous: Collection[str],
    settings: Sequence[Setting],
    initial_state: Collection[str] = (),
) -> list[str]:
    """What is wrong with ``scenario`` for a problem with these FMU ``parameters``,
    ``exogenous`` inputs, ``settings`` and ``initial_state`` variables: every name it states
    must be one of them, every exogenous input needs a signal, every setting without a default
    must be stated."""
    out = []
    for name in scenario.parameters:
        if name not in parameters:
            out.append(f"parameters.{name}: not a parameter of this problem ({sorted(parameters)})")
    for name in scenario.initial_state:
        if name not in initial_state:
            known = sorted(initial_state)
            out.append(
                f"initial_state.{name}: not an initial-state variable of this problem "
                f"({known if known else 'it declares none: binding initial_state'})"
            )
    for name in scenario.exogenous:
        if name not in exogenous:
            out.append(f"exogenous.{name}: not an exogenous input ({sorted(exogenous)})")
    for name in sorted(set(exogenous) - set(scenario.exogenous)):
        out.append(f"exogenous.{name}: required (a signal for this FMU input)")
    declared = {s.name: s for s in settings}
    for name in scenario.settings:
        if name not in declared:
            out.append(f"settings.{name}: unknown setting (known: {sorted(declared)})")
    for name, setting in declared.items():
        if setting.default is None and name not in scenario.settings:
            out.append(f"settings.{name}: required ({setting.doc or setting.unit or 'a number'})")
    return out


def with_defaults(scenario: GenericScenario, settings: Sequence[Setting]) -> GenericScenario:
    """``scenario`` with every one of ``settings`` (stated, or its default)."""
    merged = {s.name: s.default for s in settings if s.default is not None}
    merged.update(scenario.settings)
    return scenario.replace(settings=merged)


def generic_start_values(scenario: GenericScenario) -> dict[str, float]:
    """``start_values`` of a generic-scenario problem: the FMU parameters the scenario sets,
    then its initial state (start values of outputs, locals or states); the FMU takes both
    before its initialization."""
    return {**scenario.parameters, **scenario.initial_state}


def generic_exogenous(
    variables: Sequence[str | _Named],
) -> Callable[[GenericScenario], ExogenousInputs]:
    """``exogenous_inputs`` for a generic-scenario problem: each signal at ``t_k``, in the
    order of ``variables`` (the binding's ``exogenous``: variables or their names)."""
    names = tuple(v if isinstance(v, str) else v.name for v in variables)

    def exogenous_inputs(scenario: GenericScenario) -> ExogenousInputs:
        time = communication_times(scenario.n_steps, scenario.control_period)
        columns = [scenario.exogenous[name].sample(time[:-1]) for name in names]
        values = np.column_stack(columns) if columns else np.zeros((scenario.n_steps, 0))
        return ExogenousInputs(names=names, time=time, values=values)

    return exogenous_inputs
