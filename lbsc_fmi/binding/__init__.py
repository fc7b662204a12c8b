"""Problem bindings: what lbsc-fmi needs to know about a plant FMU and its control problem.

Build one with :class:`ProblemBinding` from :class:`Measurement`, :class:`ControlInput`,
:class:`Variable`, :class:`Trace` and a :class:`~lbsc_fmi.control.ControlAffineProblem`;
find one with :func:`load_problem`; see the README's "Bring your own FMU".
"""

from __future__ import annotations

from lbsc_fmi.binding.check import binding_problems, check_binding
from lbsc_fmi.binding.model import (
    BuiltinFmu,
    CheckKind,
    ControlInput,
    FmuFiles,
    FmuSource,
    Measurement,
    ProblemBinding,
    ScenarioGenerator,
    Setting,
    Trace,
    Variable,
)
from lbsc_fmi.binding.registry import (
    DEFAULT_PROBLEM,
    ProblemInfo,
    available_problems,
    load_problem,
    plant_fmu,
)

__all__ = [
    "DEFAULT_PROBLEM",
    "BuiltinFmu",
    "CheckKind",
    "ControlInput",
    "FmuFiles",
    "FmuSource",
    "Measurement",
    "ProblemBinding",
    "ProblemInfo",
    "ScenarioGenerator",
    "Setting",
    "Trace",
    "Variable",
    "available_problems",
    "binding_problems",
    "check_binding",
    "load_problem",
    "plant_fmu",
]
