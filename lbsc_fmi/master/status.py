"""How a run ended (:attr:`~lbsc_fmi.master.cosim.RunResult.status`): completed, or the
first failure that stopped it at a step (the rows so far are kept)."""

from __future__ import annotations

from enum import StrEnum

__all__ = ["RunStatus"]


class RunStatus(StrEnum):
    COMPLETED = "completed"
    CONTROLLER_ERROR = "controller-error"  # the controller raised or chose a non-finite input
    NON_FINITE = "non-finite"  # the plant's outputs were not finite
    FMU_ERROR = "fmu-error"  # the FMU returned Discard or Error
