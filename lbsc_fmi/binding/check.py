"""The binding against its FMU: each variable it names exists in the modelDescription with a
fitting causality, variability, type and (where both declare one) unit; an initial-state
variable also with an ``initial`` that lets a master set its start value (exact or approx).

Like ``fmpy.validation``, :func:`binding_problems` returns a list of problems (empty when all
is well); :func:`check_binding` raises one ConfigError that names the problem's file, the FMU
and every variable at fault.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from lbsc_fmi.binding.model import ProblemBinding, Variable
from lbsc_fmi.errors import ConfigError, FmuFileError
from lbsc_fmi.plant.fmu_file import (
    INITIAL_STATE_CAUSALITIES,
    INITIAL_STATE_VARIABILITIES,
    START_INITIALS,
    read_fmu,
)

__all__ = ["binding_problems", "check_binding"]

_REAL_TYPES = ("Real", "Float64", "Float32")
_ROLES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # role: (accepted causalities, accepted variabilities)
    "measurement": (("output", "local"), ("continuous", "discrete")),
    "input": (("input",), ("continuous", "discrete")),
    "exogenous input": (("input",), ("continuous", "discrete")),
    "parameter": (("parameter",), ("fixed", "tunable")),
}


def _unit_of(variable: Any) -> str | None:
    unit = getattr(variable, "unit", None)
    if unit is None and getattr(variable, "declaredType", None) is not None:
        unit = getattr(variable.declaredType, "unit", None)
    return unit or None


def _role_problems(role: str, wanted: Iterable[Variable], variables: dict[str, Any]) -> list[str]:
    causalities, variabilities = _ROLES[role]
    out = []
    for v in wanted:
        found = variables.get(v.name)
        if found is None:
            near = sorted(n for n, x in variables.items() if x.causality in causalities)
            out.append(
                f"{role} {v.name!r} is not in the FMU (its {'/'.join(causalities)} variables: {near})"
            )
            continue
        if found.causality not in causalities:
            out.append(
                f"{role} {v.name!r} has causality {found.causality!r} in the FMU "
                f"(needs {' or '.join(causalities)})"
            )
        if found.variability not in variabilities:
            out.append(
                f"{role} {v.name!r} has variability {found.variability!r} in the FMU "
                f"(needs {' or '.join(variabilities)})"
            )
        if found.type not in _REAL_TYPES:
            out.append(f"{role} {v.name!r} is of type {found.type} in the FMU (needs a real)")
        declared = _unit_of(found)
        if v.unit is not None and declared is not None and declared != v.unit:
            out.append(
                f"{role} {v.name!r} has unit {declared!r} in the FMU, the binding says {v.unit!r}"
            )
    return out


def _initial_state_problems(
    wanted: Iterable[Variable], variables: dict[str, Any], states: frozenset[str]
) -> list[str]:
    """Each initial-state variable: a Real/Float64 output, local or continuous state,
    continuous or discrete, whose start value the FMU takes (initial exact or approx)."""
    role, out = "initial state", []
    for v in wanted:
        found = variables.get(v.name)
        if found is None:
            near = sorted(
                n
                for n, x in variables.items()
                if x.causality in INITIAL_STATE_CAUSALITIES or n in states
            )
            out.append(f"{role} {v.name!r} is not in the FMU (its output/local variables: {near})")
            continue
        if found.causality not in INITIAL_STATE_CAUSALITIES and v.name not in states:
            out.append(
                f"{role} {v.name!r} has causality {found.causality!r} in the FMU (needs output "
                "or local, or a continuous state)"
            )
        if found.variability not in INITIAL_STATE_VARIABILITIES:
            out.append(
                f"{role} {v.name!r} has variability {found.variability!r} in the FMU "
                f"(needs {' or '.join(INITIAL_STATE_VARIABILITIES)})"
            )
        if found.type not in ("Real", "Float64"):
            out.append(f"{role} {v.name!r} is of type {found.type} in the FMU (needs Real/Float64)")
        if found.initial not in START_INITIALS:
            out.append(
                f"{role} {v.name!r} has initial {found.initial!r} in the FMU (needs exact or "
                "approx: the FMU calculates it at initialization, whatever start value it is given)"
            )
        declared = _unit_of(found)
        if v.unit is not None and declared is not None and declared != v.unit:
            out.append(
                f"{role} {v.name!r} has unit {declared!r} in the FMU, the binding says {v.unit!r}"
            )
    return out


def binding_problems(binding: ProblemBinding, fmu: Path) -> list[str]:
    """Every mismatch between the binding and the FMU ``fmu`` (empty when they fit)."""
    try:
        file = read_fmu(fmu)
    except FmuFileError as exc:
        return [f"cannot read the modelDescription of {fmu}: {exc}"]
    variables = file.variables
    out = binding.problems()
    out += _role_problems("measurement", binding.measurements, variables)
    out += _role_problems("input", binding.inputs, variables)
    out += _role_problems("exogenous input", binding.exogenous, variables)
    out += _role_problems("parameter", binding.parameters, variables)
    out += _initial_state_problems(binding.initial_state, variables, file.continuous_states)
    return out


def check_binding(binding: ProblemBinding, fmu: Path) -> None:
    found = binding_problems(binding, fmu)
    if found:
        where = binding.source or binding.name
        raise ConfigError(
            f"problem {binding.name!r} ({where}) does not fit its FMU {fmu}:\n  - "
            + "\n  - ".join(found)
        )
