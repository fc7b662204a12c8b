"""The figures of one run: per-phase tracking MAE (paper eq. 24; for a problem with a
set-point, its binding's ``tracked`` and ``reference``), the range of each safety quantity,
barrier violations, GP band coverage, compute times.

:func:`summarize` gives a :class:`RunSummary`; its :meth:`~RunSummary.to_dict` is the layout
of the JSON outputs (``summary.json``, the reproduction report, a campaign's metrics), each
range as a ``min_<q>`` and a ``max_<q>`` key. Without a set-point the keys stay, null:
``tracked``, ``reference`` and every ``mae``.

With a reference input u_ref (the scenario's active ``reference_input``) the summary also
holds how much the controller departed from it, per controlled input
(:mod:`lbsc_fmi.master.intervention`: the JSON key ``intervention``, after
``qp_fallback_steps``); without one that key is absent, so the layout of such a run's JSON is
what it always was."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.binding.registry import load_problem
from lbsc_fmi.control.base import QpStatus
from lbsc_fmi.master.cosim import RunResult
from lbsc_fmi.master.intervention import (
    ACTIVE_TOLERANCE,
    InputIntervention,
    Intervention,
    input_intervention,
    run_intervention,
)
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.status import RunStatus
from lbsc_fmi.master.truth import band_coverage, true_barrier_columns

__all__ = [
    "ACTIVE_TOLERANCE",
    "FmuRecord",
    "InputIntervention",
    "Intervention",
    "PhaseSummary",
    "Quantiles",
    "Range",
    "RunSummary",
    "input_intervention",
    "range_items",
    "summarize",
]


@dataclass(frozen=True)
class Range:
    """The least and greatest value of a safety quantity over some steps (None: no step, or
    a non-finite extreme)."""

    min: float | None
    max: float | None


def range_items(ranges: Mapping[str, Range]) -> dict[str, float | None]:
    """``min_<q>`` and ``max_<q>`` of each quantity q, in order: the JSON layout."""
    out: dict[str, float | None] = {}
    for column, r in ranges.items():
        out[f"min_{column}"] = r.min
        out[f"max_{column}"] = r.max
    return out


@dataclass(frozen=True)
class Quantiles:
    """Of a compute time over the steps (None: no finite sample)."""

    median: float | None
    p99: float | None

    def to_dict(self) -> dict[str, float | None]:
        return {"median": self.median, "p99": self.p99}


@dataclass(frozen=True)
class PhaseSummary:
    """One phase of the scenario: the steps with ``t_start <= t < t_end``."""

    name: str
    t_start: float
    t_end: float
    samples: int
    mae: float | None  # None: no step, or no set-point to track
    ranges: dict[str, Range]  # safety quantity -> its range over the phase
    safety_violation_steps: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "t_start": self.t_start,
            "t_end": self.t_end,
            "samples": self.samples,
            "mae": self.mae,
            **range_items(self.ranges),
            "safety_violation_steps": self.safety_violation_steps,
        }


@dataclass(frozen=True)
class FmuRecord:
    """The plant FMU the run stepped."""

    path: str
    sha256: str
    token: str
    fmi_version: str

    def to_dict(self) -> dict[str, str]:
        return {
            "path": self.path,
            "sha256": self.sha256,
            "token": self.token,
            "fmi_version": self.fmi_version,
        }


@dataclass(frozen=True)
class RunSummary:
    """The figures of one run (see the module docstring)."""

    problem: str
    scenario: str
    controller: str
    coupling: str
    zero_first_inputs: bool
    clock: str
    engine: str
    status: RunStatus
    reason: str | None
    failed_step: int | None
    steps: int
    steps_planned: int
    phases: tuple[PhaseSummary, ...]
    tracked: str | None  # the tracked column (None: the problem has no set-point)
    reference: float | None  # what it should be
    mae: float | None  # None: no step, or no set-point
    ranges: dict[str, Range]  # safety quantity -> its range over the whole run
    safety_violation_steps: int
    gp_coverage: dict[str, float | None]  # channel -> fraction of steps inside the band
    qp_fallback_steps: int
    step_time_us: Quantiles
    step_cpu_us: Quantiles
    qp_time_us: Quantiles
    wall_time_s: float
    fmu: FmuRecord
    intervention: Intervention | None = None  # None: the scenario has no reference input

    @property
    def completed(self) -> bool:
        return self.status == RunStatus.COMPLETED

    def to_dict(self) -> dict[str, Any]:
        """The JSON layout: these keys in this order, the ranges as ``min_<q>``/``max_<q>``,
        ``intervention`` only with a reference input."""
        return {
            "problem": self.problem,
            "scenario": self.scenario,
            "controller": self.controller,
            "coupling": self.coupling,
            "zero_first_inputs": self.zero_first_inputs,
            "clock": self.clock,
            "engine": self.engine,
            "status": str(self.status),
            "reason": self.reason,
            "failed_step": self.failed_step,
            "steps": self.steps,
            "steps_planned": self.steps_planned,
            "phases": [p.to_dict() for p in self.phases],
            "tracked": self.tracked,
            "reference": self.reference,
            "mae": self.mae,
            **range_items(self.ranges),
            "safety_violation_steps": self.safety_violation_steps,
            "gp_coverage": dict(self.gp_coverage),
            "qp_fallback_steps": self.qp_fallback_steps,
            **(
                {"intervention": self.intervention.to_dict()}
                if self.intervention is not None
                else {}
            ),
            "step_time_us": self.step_time_us.to_dict(),
            "step_cpu_us": self.step_cpu_us.to_dict(),
            "qp_time_us": self.qp_time_us.to_dict(),
            "wall_time_s": self.wall_time_s,
            "fmu": self.fmu.to_dict(),
        }


def _quantiles(values: np.ndarray) -> Quantiles:
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return Quantiles(None, None)
    return Quantiles(float(np.median(values)), float(np.percentile(values, 99)))


def _finite(x: Any) -> float | None:
    return float(x) if np.isfinite(x) else None


def _ranges(
    binding: ProblemBinding, traj: Trajectory, derived: dict[str, np.ndarray], mask: np.ndarray
) -> dict[str, Range]:
    """The range of each safety quantity q over the masked steps (q a recorded column or a
    derived ``true_<barrier>`` one)."""
    out: dict[str, Range] = {}
    for trace in binding.safety_traces:
        column = derived[trace.column] if trace.column in derived else traj[trace.column]
        values = column[mask]
        if values.size:
            out[trace.column] = Range(_finite(values.min()), _finite(values.max()))
        else:
            out[trace.column] = Range(None, None)
    return out


@dataclass(frozen=True)
class _Tracking:
    """A run's tracked signal and its set-point."""

    column: str
    values: np.ndarray
    reference: float


def _tracking(binding: ProblemBinding, scenario: Any, traj: Trajectory) -> _Tracking | None:
    """The tracked column and its set-point (None: the problem has none)."""
    if binding.tracked is None or binding.reference is None:
        return None
    column = binding.tracked.column
    return _Tracking(column, traj[column], float(binding.reference(scenario)))


def _mae(tracking: _Tracking | None, mask: np.ndarray) -> float | None:
    """Paper eq. 24 over the masked steps (None: no step, or no set-point)."""
    if tracking is None or not mask.any():
        return None
    return _finite(np.mean(np.abs(tracking.values[mask] - tracking.reference)))


def summarize(result: RunResult, problem: ProblemBinding | None = None) -> RunSummary:
    binding = load_problem(problem or result.problem or None)
    sc = result.scenario
    traj = result.trajectory
    t = traj["time"]
    tracking = _tracking(binding, sc, traj)
    control = binding.control_problem(sc)
    derived = true_barrier_columns(binding, control, traj)  # h of each barrier, true state
    violated = np.zeros(traj.n, dtype=bool)
    for h in derived.values():
        violated |= h < 0.0
    phases = []
    for phase in sc.episode_phases():
        mask = (t >= phase.start) & (t < phase.end)
        phases.append(
            PhaseSummary(
                name=phase.name,
                t_start=phase.start,
                t_end=phase.end,
                samples=int(mask.sum()),
                mae=_mae(tracking, mask),
                ranges=_ranges(binding, traj, derived, mask),
                safety_violation_steps=int(np.sum(violated[mask])),
            )
        )
    everything = np.ones(traj.n, dtype=bool)
    codes = traj["qp_status"]
    return RunSummary(
        problem=binding.name,
        scenario=sc.name,
        controller=result.controller,
        coupling=result.coupling,
        zero_first_inputs=result.zero_first_inputs,
        clock=result.clock,
        engine=result.engine,
        status=RunStatus(result.status),
        reason=result.reason,
        failed_step=result.failed_step,
        steps=traj.n,
        steps_planned=sc.n_steps,
        phases=tuple(phases),
        tracked=tracking.column if tracking is not None else None,
        reference=tracking.reference if tracking is not None else None,
        mae=_mae(tracking, everything),
        ranges=_ranges(binding, traj, derived, everything),
        safety_violation_steps=int(np.sum(violated)),
        gp_coverage=band_coverage(traj, sc.design.gp.c_delta),
        qp_fallback_steps=int(
            np.sum(codes == QpStatus.FALLBACK) + np.sum(codes == QpStatus.INVALID_DATA)
        ),
        step_time_us=_quantiles(traj["step_time_us"]),
        step_cpu_us=_quantiles(traj["step_cpu_us"]),
        qp_time_us=_quantiles(traj["qp_time_us"]),
        wall_time_s=result.wall_time,
        fmu=FmuRecord(
            path=str(result.fmu_path),
            sha256=result.fmu_sha256,
            token=result.fmu_token,
            fmi_version=result.fmi_version,
        ),
        intervention=run_intervention(binding, sc, control, traj),
    )
