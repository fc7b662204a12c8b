"""What both runtimes of a controller export start from (:func:`~lbsc_fmi.export.controller.prepare_export`)."""

from __future__ import annotations

from dataclasses import dataclass

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.export.build import VariableInfo
from lbsc_fmi.export.config import ControllerExport
from lbsc_fmi.scenario.base import ScenarioBase

__all__ = ["PreparedExport"]


@dataclass(frozen=True)
class PreparedExport:
    """What both runtimes export (:func:`prepare_export`): the configuration the FMU runs,
    its variables' units, ranges and start values, and its description."""

    binding: ProblemBinding
    scenario: ScenarioBase
    config: ControllerExport
    variables: dict[str, VariableInfo]
    description: str
    resources: dict[str, str]
