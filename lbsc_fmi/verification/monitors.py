"""Monitors: a recorded trajectory -> a signed robustness margin per requirement.

``margin >= 0`` holds, ``margin < 0`` is a violation; ``None`` means the requirement does not
apply to this run (e.g. no stability slack to explain CLF departures for an MPC, nothing
learned to cover). Every monitor reads the plant's TRUE outputs, never the measurements, and
judges them by the problem's own barriers, CLF and input bounds.

Each monitor is registered once (:data:`MONITORS`): its name, the requirement fields it takes
and its function; the catalogue validates requirements against this table.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.control.base import QP_STATUS
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.truth import band_covers, barrier_values, channels, clf_values

if TYPE_CHECKING:
    from lbsc_fmi.verification.catalogue import Requirement

__all__ = ["MONITORS", "MonitorContext", "MonitorKind", "margin", "worst_time"]


class MonitorContext:
    def __init__(self, binding: ProblemBinding, scenario: Any, trajectory: Trajectory) -> None:
        self.binding = binding
        self.scenario = scenario
        self.trajectory = trajectory

    @functools.cached_property
    def problem(self) -> Any:
        return self.binding.control_problem(self.scenario)

    @functools.cached_property
    def barriers(self) -> dict[str, np.ndarray]:
        return barrier_values(self.binding, self.problem, self.trajectory)

    def inputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(n, m) recorded inputs and the (m,) bounds."""
        u = np.column_stack([self.trajectory[name] for name in self.problem.input_names])
        return u, np.asarray(self.problem.u_min), np.asarray(self.problem.u_max)


Monitor = Callable[["Requirement", MonitorContext], float | None]
WorstTime = Callable[["Requirement", MonitorContext], float | None]


@dataclass(frozen=True)
class MonitorKind:
    name: str
    params: tuple[str, ...]  # the Requirement fields it needs
    monitor: Monitor
    doc: str = ""
    worst: WorstTime | None = None  # when the margin is attained (None: not one instant)


def _time_at(ctx: MonitorContext, values: np.ndarray) -> float | None:
    """The time of the step where ``values`` (one per step) is smallest."""
    if values.size == 0 or not np.any(np.isfinite(values)):
        return None
    return float(ctx.trajectory["time"][int(np.argmin(values))])


def _barrier_values(req: Requirement, ctx: MonitorContext) -> np.ndarray:
    assert req.barrier is not None
    if req.barrier not in ctx.barriers:
        raise ConfigError(
            f"{req.id}: barrier {req.barrier!r} is not a barrier of problem "
            f"{ctx.binding.name!r} ({', '.join(ctx.barriers)})"
        )
    return ctx.barriers[req.barrier]


def _barrier(req: Requirement, ctx: MonitorContext) -> float:
    return float(np.min(_barrier_values(req, ctx)))


def _barrier_time(req: Requirement, ctx: MonitorContext) -> float | None:
    return _time_at(ctx, _barrier_values(req, ctx))


def _band_covers_all(traj: Trajectory, c_delta: float) -> np.ndarray:
    """Per step: every learned channel's true error inside mu +- c_delta sigma."""
    covered = np.ones(traj.n, dtype=bool)
    for ch in channels(traj):
        if np.all(np.isfinite(traj[f"mu_{ch}"])):
            covered &= band_covers(traj, ch, c_delta)
    return covered


def _clf_steps(req: Requirement, ctx: MonitorContext) -> tuple[np.ndarray, np.ndarray] | None:
    """Per step: the decay margin over the step (n - 1 values, inf where the premise does
    not hold) and the slack unexplained on a free step (n values, inf elsewhere)."""
    traj, sc = ctx.trajectory, ctx.scenario
    eta = traj["slack_stability"]
    if traj.n < 2 or not np.all(np.isfinite(eta)):
        return None
    assert (
        req.tolerance is not None
        and req.slack_tolerance is not None
        and req.active_tolerance is not None
    )
    h, c = sc.control_period, ctx.problem.clf.rate
    V = clf_values(ctx.binding, ctx.problem, traj)
    # decay over each step, up to what the recorded slack explains
    decay = h * np.maximum(eta[:-1], 0.0) + req.tolerance - (V[1:] - math.exp(-c * h) * V[:-1])
    u, lo, hi = ctx.inputs()
    span = hi - lo
    saturated = np.any((u <= lo + 1e-9 * span) | (u >= hi - 1e-9 * span), axis=1)
    active = traj["safety_residual"] >= -req.active_tolerance
    free = ~(saturated | active)
    # Lemma 2's premise: the true model error lies in the controller's uncertainty set. A
    # learning controller claims decay only while its GP band covers the true error (how
    # often it does is GP-COV's business); a nominal-model controller claims it always.
    premise = _band_covers_all(traj, sc.design.gp.c_delta)
    decay = np.where(premise[:-1], decay, np.inf)
    free &= premise
    # on free steps the slack must be zero: nothing forced the controller to depart
    excess = eta - req.slack_tolerance
    unexplained = np.where(free & (excess > 0.0), -h * excess, np.inf)
    return decay, unexplained


def _clf_decay(req: Requirement, ctx: MonitorContext) -> float | None:
    steps = _clf_steps(req, ctx)
    if steps is None:
        return None
    decay, unexplained = steps
    return float(min(decay.min(), unexplained.min()))


def _clf_time(req: Requirement, ctx: MonitorContext) -> float | None:
    steps = _clf_steps(req, ctx)
    if steps is None:
        return None
    decay, unexplained = steps
    return _time_at(ctx, np.minimum(np.append(decay, np.inf), unexplained))


def _input_slack(ctx: MonitorContext) -> np.ndarray:
    """Per step: the distance of the closest input to its closest bound."""
    u, lo, hi = ctx.inputs()
    return np.minimum(np.min(u - lo, axis=1), np.min(hi - u, axis=1))


def _input_bounds(req: Requirement, ctx: MonitorContext) -> float:
    u, lo, hi = ctx.inputs()
    return float(min(np.min(u - lo), np.min(hi - u)))


def _input_time(req: Requirement, ctx: MonitorContext) -> float | None:
    return _time_at(ctx, _input_slack(ctx))


def _qp_solved(req: Requirement, ctx: MonitorContext) -> float | None:
    status = ctx.trajectory["qp_status"]
    if np.all(status == QP_STATUS["no-qp"]):
        return None
    return float(-int(np.sum(status != QP_STATUS["optimal"])))


def _step_budget(req: Requirement, ctx: MonitorContext) -> float:
    assert req.budget is not None
    # CPU time of the controller's thread: what the step costs, not how long the OS kept a
    # busy machine from running it (that is a deployment matter, not the controller's).
    return req.budget - float(np.max(ctx.trajectory["step_cpu_us"])) / 1000.0


def _step_time(req: Requirement, ctx: MonitorContext) -> float | None:
    return _time_at(ctx, -np.asarray(ctx.trajectory["step_cpu_us"], dtype=float))


def _gp_coverage(req: Requirement, ctx: MonitorContext) -> float | None:
    assert req.delta is not None
    traj, c_delta = ctx.trajectory, ctx.scenario.design.gp.c_delta
    margins = [
        float(np.mean(band_covers(traj, ch, c_delta))) - (1.0 - req.delta)
        for ch in channels(traj)
        if np.all(np.isfinite(traj[f"mu_{ch}"]))
    ]
    return min(margins) if margins else None


MONITORS: dict[str, MonitorKind] = {
    k.name: k
    for k in (
        MonitorKind(
            "barrier", ("barrier",), _barrier, "min over steps of h on the true state",
            _barrier_time,
        ),
        MonitorKind(
            "clf_decay", ("tolerance", "slack_tolerance", "active_tolerance"), _clf_decay,
            "V decays at the CLF's rate, departures explained by the stability slack",
            _clf_time,
        ),
        MonitorKind(
            "input_bounds", (), _input_bounds, "inputs within their bounds", _input_time
        ),
        MonitorKind("qp_solved", (), _qp_solved, "minus the number of steps not solved"),
        MonitorKind(
            "step_budget", ("budget", "remeasure"), _step_budget, "CPU time per step",
            _step_time,
        ),
        MonitorKind("gp_coverage", ("delta",), _gp_coverage, "GP band coverage per channel"),
    )
}  # fmt: skip


def margin(
    requirement: Requirement, trajectory: Trajectory, scenario: Any, binding: ProblemBinding
) -> float | None:
    if trajectory.n == 0:
        return None
    ctx = MonitorContext(binding, scenario, trajectory)
    return MONITORS[requirement.monitor].monitor(requirement, ctx)


def worst_time(
    requirement: Requirement, trajectory: Trajectory, scenario: Any, binding: ProblemBinding
) -> float | None:
    """The time [s] of the step where the requirement's margin is attained (for a step:
    its start), or None: no run, a monitor without one such instant (qp_solved, gp_coverage)
    or a requirement that does not apply."""
    kind = MONITORS[requirement.monitor]
    if trajectory.n == 0 or kind.worst is None:
        return None
    return kind.worst(requirement, MonitorContext(binding, scenario, trajectory))
