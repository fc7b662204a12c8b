"""The controller's step: its QP solved, its CPU time within the budget."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lbsc_fmi.control.base import QpStatus
from lbsc_fmi.schema import spec
from lbsc_fmi.verification.requirements.monitors.base import (
    MonitorContext,
    MonitorKind,
    NoParams,
    time_at,
)

__all__ = ["KINDS", "StepBudgetParams"]


def _qp_solved(p: NoParams, ctx: MonitorContext) -> float | None:
    status = ctx.trajectory["qp_status"]
    if np.all(status == QpStatus.NO_QP):
        return None
    return float(-int(np.sum(status != QpStatus.OPTIMAL)))


@dataclass(frozen=True)
class StepBudgetParams:
    budget: float = spec(gt=0.0)


def _step_budget(p: StepBudgetParams, ctx: MonitorContext) -> float:
    # CPU time of the controller's thread: what the step costs, not how long the OS kept a
    # busy machine from running it (that is a deployment matter, not the controller's).
    return p.budget - float(np.max(ctx.trajectory["step_cpu_us"])) / 1000.0


def _step_time(p: StepBudgetParams, ctx: MonitorContext) -> float | None:
    return time_at(ctx, -np.asarray(ctx.trajectory["step_cpu_us"], dtype=float))


KINDS = (
    MonitorKind("qp_solved", NoParams, _qp_solved, "minus the number of steps not solved"),
    MonitorKind(
        "step_budget", StepBudgetParams, _step_budget, "CPU time per step", _step_time, timing=True
    ),
)
