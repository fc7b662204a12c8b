"""Inputs: every control input within its bounds."""

from __future__ import annotations

import numpy as np

from lbsc_fmi.verification.requirements.monitors.base import (
    MonitorContext,
    MonitorKind,
    NoParams,
    time_at,
)

__all__ = ["KINDS"]


def _input_slack(ctx: MonitorContext) -> np.ndarray:
    """Per step: the distance of the closest input to its closest bound."""
    u, lo, hi = ctx.inputs()
    return np.minimum(np.min(u - lo, axis=1), np.min(hi - u, axis=1))


def _input_bounds(p: NoParams, ctx: MonitorContext) -> float:
    u, lo, hi = ctx.inputs()
    return float(min(np.min(u - lo), np.min(hi - u)))


def _input_time(p: NoParams, ctx: MonitorContext) -> float | None:
    return time_at(ctx, _input_slack(ctx))


KINDS = (
    MonitorKind("input_bounds", NoParams, _input_bounds, "inputs within their bounds", _input_time),
)
