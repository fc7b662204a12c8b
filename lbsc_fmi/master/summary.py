"""The figures of one run: per-phase tracking MAE (paper eq. 24), headway extremes, safety
violations, GP band coverage, compute times."""

from __future__ import annotations

from typing import Any

import numpy as np

from lbsc_fmi.master.cosim import RunResult
from lbsc_fmi.scenario.model import Phase

__all__ = ["summarize"]


def _quantiles(values: np.ndarray) -> dict[str, float | None]:
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return {"median": None, "p99": None}
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99))}


def _finite(x: Any) -> float | None:
    return float(x) if np.isfinite(x) else None


def summarize(result: RunResult) -> dict[str, Any]:
    """SUMMARY of the issue: phases, headway, violations, coverage, times, status."""
    sc = result.scenario
    traj = result.trajectory
    t, v4, headway = traj["time"], traj["v4"], traj["headway"]
    lo, hi = sc.safety.headway_min, sc.safety.headway_max
    phases = sc.phases or (Phase(name="episode", start=0.0, end=sc.duration),)
    rows = []
    for phase in phases:
        mask = (t >= phase.start) & (t < phase.end)
        rows.append(
            {
                "name": phase.name,
                "t_start": phase.start,
                "t_end": phase.end,
                "samples": int(mask.sum()),
                "mae": _finite(np.mean(np.abs(v4[mask] - sc.design.desired_velocity)))
                if mask.any()
                else None,
                "min_headway": _finite(headway[mask].min()) if mask.any() else None,
                "max_headway": _finite(headway[mask].max()) if mask.any() else None,
                "safety_violation_steps": int(np.sum((headway[mask] < lo) | (headway[mask] > hi))),
            }
        )
    coverage: dict[str, float | None] = {}
    c_delta = sc.design.gp.c_delta
    for ch in (c[3:] for c in traj.columns if c.startswith("mu_")):
        mu, sigma, err = traj[f"mu_{ch}"], traj[f"sigma_{ch}"], traj[f"error_{ch}"]
        ok = np.isfinite(mu) & np.isfinite(sigma)
        coverage[ch] = (
            float(np.mean(np.abs(err[ok] - mu[ok]) <= c_delta * sigma[ok])) if ok.any() else None
        )
    status_codes = traj["qp_status"]
    return {
        "scenario": sc.name,
        "controller": result.controller,
        "status": result.status,
        "reason": result.reason,
        "failed_step": result.failed_step,
        "steps": traj.n,
        "steps_planned": sc.n_steps,
        "phases": rows,
        "mae": _finite(np.mean(np.abs(v4 - sc.design.desired_velocity))) if traj.n else None,
        "min_headway": _finite(headway.min()) if traj.n else None,
        "max_headway": _finite(headway.max()) if traj.n else None,
        "safety_violation_steps": int(np.sum((headway < lo) | (headway > hi))),
        "gp_coverage": coverage,
        "qp_fallback_steps": int(np.sum(status_codes == 1) + np.sum(status_codes == 2)),
        "step_time_us": _quantiles(traj["step_time_us"]),
        "step_cpu_us": _quantiles(traj["step_cpu_us"]),
        "qp_time_us": _quantiles(traj["qp_time_us"]),
        "wall_time_s": result.wall_time,
        "fmu": {
            "path": str(result.fmu_path),
            "sha256": result.fmu_sha256,
            "token": result.fmu_token,
            "fmi_version": result.fmi_version,
        },
    }
