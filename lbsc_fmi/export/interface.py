"""The exported controller FMU's variables, in value-reference order: one list for both
runtimes (the PythonFMU one, :mod:`lbsc_fmi.export.runtime`, and the native one,
:mod:`lbsc_fmi.export.native`), so both FMUs have the same interface.

Order: the measurements (inputs), the reference inputs (for a nominal controller FMU), the
outputs (the controlled inputs, then the diagnostics), the ``coupling_jacobi`` parameter,
the design parameters. FMI 2.0 numbers them from 0; FMI 3.0 gives 0 to ``time`` and numbers
them from 1.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from lbsc_fmi.export.config import ControllerExport, DesignParameter

__all__ = ["JACOBI_DESCRIPTION", "JACOBI_PARAMETER", "VariableSpec", "controller_variables"]

#: The Boolean parameter that tells the exported controller its engine is Jacobi.
JACOBI_PARAMETER = "coupling_jacobi"
JACOBI_DESCRIPTION = (
    "true when the engine runs the plant with the decision of the step before (Jacobi: "
    "libcosim, FMPy's SSP runner); the learner then learns against that input"
)

Group = Literal["measurement", "reference", "output", "jacobi", "parameter"]


@dataclass(frozen=True)
class VariableSpec:
    """One variable: its group and index there (how a runtime reaches its value)."""

    name: str
    group: Group
    index: int
    causality: Literal["input", "output", "parameter"]
    kind: Literal["Real", "Integer", "Boolean"]
    start: Any
    description: str


def controller_variables(
    config: ControllerExport,
    integers: Collection[str],
    parameters: Sequence[DesignParameter],
    jacobi: bool,
) -> list[VariableSpec]:
    """The controller FMU's variables (``integers``: the diagnostics of Integer type)."""
    out: list[VariableSpec] = []
    for j, name in enumerate(config.measurements):
        start = float(config.initial_outputs[j])
        description = f"measured plant output {name}"
        out.append(VariableSpec(name, "measurement", j, "input", "Real", start, description))
    for j, name in enumerate(config.reference_inputs):
        description = (
            f"reference input u_ref of {config.inputs[j]} (the nominal controller's command, "
            "which the QP changes only as much as its rows require)"
        )
        out.append(VariableSpec(name, "reference", j, "input", "Real", 0.0, description))
    for i, name in enumerate((*config.inputs, *config.diagnostics)):
        kind: Literal["Real", "Integer"] = "Integer" if name in integers else "Real"
        what = "control input" if i < len(config.inputs) else "diagnostic"
        out.append(VariableSpec(name, "output", i, "output", kind, None, what))
    out.append(
        VariableSpec(
            JACOBI_PARAMETER, "jacobi", 0, "parameter", "Boolean", jacobi, JACOBI_DESCRIPTION
        )
    )
    for i, p in enumerate(parameters):
        out.append(
            VariableSpec(p.name, "parameter", i, "parameter", p.kind, p.value, p.description())
        )
    return out
