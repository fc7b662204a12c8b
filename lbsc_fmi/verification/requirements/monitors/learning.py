"""Learning: how often the GP's band covers the true model error."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.truth import band_covers, channels
from lbsc_fmi.schema import spec
from lbsc_fmi.verification.requirements.monitors.base import MonitorContext, MonitorKind

__all__ = ["KINDS", "GpCoverageParams", "band_covers_all"]


@dataclass(frozen=True)
class GpCoverageParams:
    delta: float = spec(gt=0.0, lt=1.0)


def band_covers_all(traj: Trajectory, c_delta: float) -> np.ndarray:
    """Per step: every learned channel's true error inside mu +- c_delta sigma."""
    covered = np.ones(traj.n, dtype=bool)
    for ch in channels(traj):
        if np.all(np.isfinite(traj[f"mu_{ch}"])):
            covered &= band_covers(traj, ch, c_delta)
    return covered


def _gp_coverage(p: GpCoverageParams, ctx: MonitorContext) -> float | None:
    traj, c_delta = ctx.trajectory, ctx.scenario.design.gp.c_delta
    margins = [
        float(np.mean(band_covers(traj, ch, c_delta))) - (1.0 - p.delta)
        for ch in channels(traj)
        if np.all(np.isfinite(traj[f"mu_{ch}"]))
    ]
    return min(margins) if margins else None


KINDS = (
    MonitorKind("gp_coverage", GpCoverageParams, _gp_coverage, "GP band coverage per channel"),
)
