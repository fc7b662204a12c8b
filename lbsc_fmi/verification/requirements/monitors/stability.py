"""Stability: the CLF decays at its rate, departures explained by the stability slack.

Two clauses (STB-CLF's statement): over every step V decays at the CLF's rate up to what the
recorded stability slack eta explains; and on a *free* step (no input bound, no barrier row
active, no comfort level binding: lbsc's input rate or acceleration bound) a positive eta is
unexplained, unless the controller
weighed the stability slack against the input cost on that step (the record's
``stability_traded`` column is 1: a finite stability weight in the input cost's priority
level, as in CBF-CLF-Helper's ACC demo), where the slack is a deliberate trade and only the
first clause is judged. A record without that column (an older version's) counts as 0.

No claim (``None``: not applicable) for a controller that records no stability slack (an
MPC) or runs without a CLF row (design ``clf_row = false``: a safety filter of a reference
input)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lbsc_fmi import numerics
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.master.truth import clf_values, true_outputs
from lbsc_fmi.scenario.base import ScenarioBase
from lbsc_fmi.schema import spec
from lbsc_fmi.verification.requirements.monitors.base import MonitorContext, MonitorKind, time_at
from lbsc_fmi.verification.requirements.monitors.learning import band_covers_all

__all__ = ["KINDS", "ClfDecayParams", "has_clf_row", "stability_traded"]


@dataclass(frozen=True)
class ClfDecayParams:
    tolerance: float = spec(ge=0.0)
    slack_tolerance: float = spec(ge=0.0)
    active_tolerance: float = spec(ge=0.0)


def _clf_steps(p: ClfDecayParams, ctx: MonitorContext) -> tuple[np.ndarray, np.ndarray] | None:
    """Per step: the decay margin over the step (n - 1 values, inf where the premise does
    not hold) and the slack unexplained on a free step (n values, inf elsewhere)."""
    traj, sc = ctx.trajectory, ctx.scenario
    if not has_clf_row(sc):
        return None
    eta = traj["slack_stability"]
    if traj.n < 2 or not np.all(np.isfinite(eta)):
        return None
    h, c = sc.control_period, ctx.problem.clf.rate
    V = clf_values(ctx.binding, ctx.problem, traj)
    # decay over each step, up to what the recorded slack explains
    decay = h * np.maximum(eta[:-1], 0.0) + p.tolerance - (V[1:] - numerics.exp(-c * h) * V[:-1])
    u, lo, hi = ctx.inputs()
    span = hi - lo
    saturated = np.any((u <= lo + 1e-9 * span) | (u >= hi - 1e-9 * span), axis=1)
    active = traj["safety_residual"] >= -p.active_tolerance
    free = ~(saturated | active | _rate_limited(ctx, u) | _accel_limited(ctx, u))
    # Lemma 2's premise: the true model error lies in the controller's uncertainty set. A
    # learning controller claims decay only while its GP band covers the true error (how
    # often it does is GP-COV's business); a nominal-model controller claims it always.
    premise = band_covers_all(traj, sc.design.gp.c_delta)
    decay = np.where(premise[:-1], decay, np.inf)
    free &= premise
    # on free steps the slack must be zero: nothing forced the controller to depart, unless
    # it traded the slack against the input cost there (then only the decay is judged)
    excess = eta - p.slack_tolerance
    unexplained = np.where(free & ~stability_traded(traj) & (excess > 0.0), -h * excess, np.inf)
    return decay, unexplained


def has_clf_row(scenario: ScenarioBase) -> bool:
    """Whether the scenario's controller has a CLF row (design ``clf_row``, default true);
    without one it is a pure safety filter of a reference input and claims no decay."""
    return bool(getattr(scenario.design, "clf_row", True))


def stability_traded(traj: Trajectory) -> np.ndarray:
    """Per step, whether the controller weighed the stability slack against the input cost
    (the record's ``stability_traded`` column is 1). A record without the column (made by an
    older version) and a non-finite entry count as 0: not traded."""
    if "stability_traded" not in traj.index:
        return np.zeros(traj.n, dtype=bool)
    column = traj["stability_traded"]
    return np.isfinite(column) & (column > 0.5)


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


def _accel_limited(ctx: MonitorContext, u: np.ndarray) -> np.ndarray:
    """Per step, whether lbsc's acceleration bound (design ``accel_max`` / ``decel_max``) bound
    the decision: the predicted acceleration of a learned channel, ``B^+ (f + g u) + mu`` at
    the recorded outputs and mean error, at or beyond a stated limit (to 1e-6 of it). In a
    Jacobi record the inputs are the decisions one step late."""
    design = ctx.scenario.design
    limits = [
        (sign, float(value))
        for sign, value in (
            (1.0, getattr(design, "accel_max", None)),
            (-1.0, getattr(design, "decel_max", None)),
        )
        if value is not None
    ]
    traj, problem = ctx.trajectory, ctx.problem
    limited = np.zeros(len(u), dtype=bool)
    names = [f"mu_{ch}" for ch in problem.channel_names]
    if not limits or len(u) < 1 or not all(n in traj.index for n in names):
        return limited
    decisions = u
    if ctx.scenario.coupling == "jacobi":  # decision k is the record's row k + 1
        decisions = np.vstack([u[1:], u[-1:]])
    Y = true_outputs(ctx.binding, traj)
    mu = np.column_stack([np.nan_to_num(traj[n]) for n in names])
    emap = np.asarray(problem.error_map, dtype=np.float64)
    for k in range(len(u)):
        model = problem.model(Y[k])
        accel = emap @ (model.f + model.g @ decisions[k]) + mu[k]
        limited[k] = any(
            bool(np.any(sign * accel >= limit * (1.0 - 1e-6))) for sign, limit in limits
        )
    if ctx.scenario.coupling == "jacobi":
        limited[-1] = False
    return limited


def _clf_decay(p: ClfDecayParams, ctx: MonitorContext) -> float | None:
    steps = _clf_steps(p, ctx)
    if steps is None:
        return None
    decay, unexplained = steps
    worst = float(min(decay.min(), unexplained.min()))
    return worst if np.isfinite(worst) else None  # the premise held on no step: no claim


def _clf_time(p: ClfDecayParams, ctx: MonitorContext) -> float | None:
    steps = _clf_steps(p, ctx)
    if steps is None:
        return None
    decay, unexplained = steps
    return time_at(ctx, np.minimum(np.append(decay, np.inf), unexplained))


KINDS = (
    MonitorKind(
        "clf_decay",
        ClfDecayParams,
        _clf_decay,
        "V decays at the CLF's rate, departures explained by the stability slack (a "
        "positive slack on a free step only where it was traded against the input cost)",
        _clf_time,
        traced=True,
    ),
)
