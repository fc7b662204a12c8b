"""Safety: the problem's barriers on the true state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lbsc_fmi.errors import ConfigError
from lbsc_fmi.schema import spec
from lbsc_fmi.verification.requirements.monitors.base import MonitorContext, MonitorKind, time_at

__all__ = ["KINDS", "BarrierParams"]


@dataclass(frozen=True)
class BarrierParams:
    barrier: str = spec(doc="the barrier a barrier monitor judges, by name")


def _barrier_values(p: BarrierParams, ctx: MonitorContext) -> np.ndarray:
    if p.barrier not in ctx.barriers:
        raise ConfigError(
            f"{ctx.requirement}: barrier {p.barrier!r} is not a barrier of problem "
            f"{ctx.binding.name!r} ({', '.join(ctx.barriers)})"
        )
    return ctx.barriers[p.barrier]


def _barrier(p: BarrierParams, ctx: MonitorContext) -> float:
    return float(np.min(_barrier_values(p, ctx)))


def _barrier_time(p: BarrierParams, ctx: MonitorContext) -> float | None:
    return time_at(ctx, _barrier_values(p, ctx))


KINDS = (
    MonitorKind(
        "barrier",
        BarrierParams,
        _barrier,
        "min over steps of h on the true state",
        _barrier_time,
        safety=True,
        traced=True,
    ),
)
