"""Controllers and what they are written against: a control-affine problem (f, g, barriers,
CLF, learned channels), the robust constraint rows, the GP learner and the prioritized QP."""

from __future__ import annotations

from lbsc_fmi.control.affine import ControlAffineProblem
from lbsc_fmi.control.base import CONTROLLERS, Controller, Decision
from lbsc_fmi.control.constraints import AffineModel, Barrier, ControlLyapunovFunction, ErrorBound
from lbsc_fmi.control.core import CORES
from lbsc_fmi.control.kernel import StepKernel
from lbsc_fmi.control.problem import ControlProblem

__all__ = [
    "CONTROLLERS",
    "CORES",
    "AffineModel",
    "Barrier",
    "ControlAffineProblem",
    "ControlLyapunovFunction",
    "ControlProblem",
    "Controller",
    "Decision",
    "ErrorBound",
    "StepKernel",
]
