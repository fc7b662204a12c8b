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
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from lbsc_fmi import numerics
from lbsc_fmi.binding.model import ProblemBinding
from lbsc_fmi.control.base import QP_STATUS
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.truth import band_covers, barrier_values, channels, clf_values
from lbsc_fmi.verification.requirements.comfort import (
    SpeedBound,
    input_jumps,
    window_mean,
    window_steps,
    windowed_jerk,
)

if TYPE_CHECKING:
    from lbsc_fmi.verification.requirements.catalogue import Requirement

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
    optional: tuple[str, ...] = ()  # Requirement fields it may take (a default otherwise)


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
    decay = h * np.maximum(eta[:-1], 0.0) + req.tolerance - (V[1:] - numerics.exp(-c * h) * V[:-1])
    u, lo, hi = ctx.inputs()
    span = hi - lo
    saturated = np.any((u <= lo + 1e-9 * span) | (u >= hi - 1e-9 * span), axis=1)
    active = traj["safety_residual"] >= -req.active_tolerance
    free = ~(saturated | active | _rate_limited(ctx, u))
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


def _rate_limited(ctx: MonitorContext, u: np.ndarray) -> np.ndarray:
    """Per step, whether lbsc's input-rate level bound the decision (its change is the
    design's ``input_rate_max * h`` to 1e-6): the stability slack may then be nonzero. In a
    Jacobi record the inputs are the decisions one step late."""
    rate = getattr(ctx.scenario.design, "input_rate_max", None)
    limited = np.zeros(len(u), dtype=bool)
    if rate is None or len(u) < 1:
        return limited
    step = rate * ctx.scenario.control_period
    # the first decision moves from 0 (lbsc's previous input before it has decided)
    decided = np.vstack([np.zeros((1, u.shape[1])), u])
    change = np.max(np.abs(np.diff(decided, axis=0)), axis=1)  # one per step
    bound = np.abs(change - step) <= 1e-6 * step
    if ctx.scenario.coupling == "jacobi":  # the record holds decision k - 1 at step k
        limited[:-1] = bound[1:]
        limited[0] |= bound[0]
    else:
        limited[:] = bound
    return limited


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


# -- comfort: the signals are named by the requirement (each problem's FMU names its own) --

JERK_WINDOW = 1.0  # s, ISO 15622's jerk is averaged over 1 s
ACCEL_WINDOW = 2.0  # s, and its deceleration over 2 s

Steps = Callable[["Requirement", MonitorContext], np.ndarray | None]


def _column(req: Requirement, ctx: MonitorContext, field: str) -> np.ndarray:
    """The record column the requirement's ``field`` names: a true output of the plant, or
    for ``input`` a control input."""
    name = getattr(req, field)
    inputs, outputs = tuple(ctx.problem.input_names), tuple(ctx.binding.measurement_names)
    known = inputs if field == "input" else outputs + inputs if field == "signal" else outputs
    if name not in known:
        what = {"input": "control input", "signal": "plant output or control input"}.get(
            field, "plant output (measurement)"
        )
        raise ConfigError(
            f"{req.id}.{field}: {name!r} is not a {what} of problem {ctx.binding.name!r} "
            f"({', '.join(known)})"
        )
    values = np.asarray(ctx.trajectory[name], dtype=float)
    scale = req.scale if field == "signal" and req.scale is not None else 1.0
    return values * scale


def _speed_bound(req: Requirement, high: float | None, low: float | None) -> SpeedBound:
    assert high is not None and low is not None
    assert req.speed_high is not None and req.speed_low is not None
    return SpeedBound(high, low, req.speed_high, req.speed_low)


def _safety_active(req: Requirement, ctx: MonitorContext) -> np.ndarray | None:
    """Per step, whether a barrier row of the controller's QP bound (``active_tolerance``
    given: comfort yields to safety there); None: the requirement does not yield."""
    if req.active_tolerance is None:
        return None
    residual = np.asarray(ctx.trajectory["safety_residual"], dtype=float)
    return np.asarray(np.isfinite(residual) & (residual >= -req.active_tolerance))


def _excuse_windows(
    req: Requirement, ctx: MonitorContext, values: np.ndarray, k: int
) -> np.ndarray:
    """``values`` per window start (k steps each), +inf for windows with an active barrier row."""
    active = _safety_active(req, ctx)
    if active is None or not values.size:
        return values
    total = np.concatenate(([0], np.cumsum(active)))
    hit = total[k + 1 : k + 1 + values.size] - total[: values.size] > 0
    return np.where(hit, np.inf, values)


def _jerk_steps(req: Requirement, ctx: MonitorContext) -> np.ndarray | None:
    """Per window start: the speed-dependent bound minus |a(t + W) - a(t)| / W."""
    h = ctx.scenario.control_period
    window = req.window if req.window is not None else JERK_WINDOW
    a, v = _column(req, ctx, "signal"), _column(req, ctx, "speed_signal")
    if a.size < 2:
        return None
    k = window_steps(window, h, a.size)
    bound = _speed_bound(req, req.jerk_max_high, req.jerk_max_low).at(window_mean(v, k))
    return _excuse_windows(req, ctx, bound - np.abs(windowed_jerk(a, h, window)), k)


def _acceleration_steps(req: Requirement, ctx: MonitorContext) -> np.ndarray | None:
    """Per window start: the distance of the mean acceleration to the nearer of its bounds
    [-decel_max(mean speed), accel_max]."""
    assert req.accel_max is not None
    window = req.window if req.window is not None else ACCEL_WINDOW
    a, v = _column(req, ctx, "signal"), _column(req, ctx, "speed_signal")
    if a.size < 2:
        return None
    k = window_steps(window, ctx.scenario.control_period, a.size)
    mean = window_mean(a, k)
    decel = _speed_bound(req, req.decel_max_high, req.decel_max_low).at(window_mean(v, k))
    return _excuse_windows(req, ctx, np.asarray(np.minimum(req.accel_max - mean, mean + decel)), k)


def _jump_steps(req: Requirement, ctx: MonitorContext) -> np.ndarray | None:
    """Per step: jump_max minus |u_{k+1} - u_k|."""
    assert req.jump_max is not None
    u = _column(req, ctx, "input")
    if u.size < 2:
        return None
    margins = req.jump_max - input_jumps(u)
    active = _safety_active(req, ctx)
    if active is None:
        return margins
    return np.where(active[1:] | active[:-1], np.inf, margins)  # the change into or out of it


def _smallest(steps: Steps) -> Monitor:
    def monitor(req: Requirement, ctx: MonitorContext) -> float | None:
        values = steps(req, ctx)
        if values is None or not values.size or not np.isfinite(values).any():
            return None  # nothing judged (e.g. a barrier row bound in every window)
        return float(np.min(values))

    return monitor


def _when(steps: Steps) -> WorstTime:
    def worst(req: Requirement, ctx: MonitorContext) -> float | None:
        values = steps(req, ctx)
        return _time_at(ctx, values) if values is not None else None

    return worst


_SPEED = ("speed_signal", "speed_high", "speed_low")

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
        MonitorKind(
            "jerk", ("signal", *_SPEED, "jerk_max_high", "jerk_max_low"), _smallest(_jerk_steps),
            "windowed jerk |a(t+W) - a(t)|/W within a speed-dependent bound", _when(_jerk_steps),
            optional=("window", "active_tolerance", "scale"),
        ),
        MonitorKind(
            "acceleration", ("signal", *_SPEED, "accel_max", "decel_max_high", "decel_max_low"),
            _smallest(_acceleration_steps),
            "windowed mean acceleration in [-decel_max(v), accel_max]",
            _when(_acceleration_steps), optional=("window", "active_tolerance"),
        ),
        MonitorKind(
            "input_jumps", ("input", "jump_max"), _smallest(_jump_steps),
            "largest single-step change of an input", _when(_jump_steps),
            optional=("active_tolerance",),
        ),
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
