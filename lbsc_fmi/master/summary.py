"""The figures of one run: per-phase tracking MAE (paper eq. 24), the range of each safety
quantity, barrier violations, GP band coverage, compute times."""

from __future__ import annotations

from typing import Any

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.master.cosim import RunResult
from lbsc_fmi.master.truth import band_coverage, true_barrier_columns

__all__ = ["summarize"]


def _quantiles(values: np.ndarray) -> dict[str, float | None]:
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return {"median": None, "p99": None}
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99))}


def _finite(x: Any) -> float | None:
    return float(x) if np.isfinite(x) else None


def _ranges(
    binding: ProblemBinding, traj: Any, derived: dict[str, np.ndarray], mask: np.ndarray
) -> dict[str, float | None]:
    """``min_<q>`` and ``max_<q>`` of each safety quantity q over the masked steps (q a
    recorded column or a derived ``true_<barrier>`` one)."""
    out: dict[str, float | None] = {}
    for trace in binding.safety_traces:
        column = derived[trace.column] if trace.column in derived else traj[trace.column]
        values = column[mask]
        out[f"min_{trace.column}"] = _finite(values.min()) if values.size else None
        out[f"max_{trace.column}"] = _finite(values.max()) if values.size else None
    return out


def summarize(result: RunResult, problem: ProblemBinding | None = None) -> dict[str, Any]:
    binding = load_problem(problem or result.problem or None)
    sc = result.scenario
    traj = result.trajectory
    t = traj["time"]
    tracked = traj[binding.tracked.column]
    reference = binding.reference(sc)
    control = binding.control_problem(sc)
    derived = true_barrier_columns(binding, control, traj)  # h of each barrier, true state
    violated = np.zeros(traj.n, dtype=bool)
    for h in derived.values():
        violated |= h < 0.0
    rows = []
    for phase in sc.episode_phases():
        mask = (t >= phase.start) & (t < phase.end)
        rows.append(
            {
                "name": phase.name,
                "t_start": phase.start,
                "t_end": phase.end,
                "samples": int(mask.sum()),
                "mae": _finite(np.mean(np.abs(tracked[mask] - reference))) if mask.any() else None,
                **_ranges(binding, traj, derived, mask),
                "safety_violation_steps": int(np.sum(violated[mask])),
            }
        )
    everything = np.ones(traj.n, dtype=bool)
    status_codes = traj["qp_status"]
    return {
        "problem": binding.name,
        "scenario": sc.name,
        "controller": result.controller,
        "coupling": result.coupling,
        "zero_first_inputs": result.zero_first_inputs,
        "clock": result.clock,
        "engine": result.engine,
        "status": result.status,
        "reason": result.reason,
        "failed_step": result.failed_step,
        "steps": traj.n,
        "steps_planned": sc.n_steps,
        "phases": rows,
        "tracked": binding.tracked.column,
        "reference": reference,
        "mae": _finite(np.mean(np.abs(tracked - reference))) if traj.n else None,
        **_ranges(binding, traj, derived, everything),
        "safety_violation_steps": int(np.sum(violated)),
        "gp_coverage": band_coverage(traj, sc.design.gp.c_delta),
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
