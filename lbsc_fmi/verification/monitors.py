"""Monitors: a recorded trajectory -> a signed robustness margin per requirement.

``margin >= 0`` holds, ``margin < 0`` is a violation; ``None`` means the requirement does not
apply to this run (e.g. no stability slack to explain CLF departures for an MPC, nothing
learned to cover). Every monitor reads the plant's TRUE outputs, never the measurements.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from lbsc_fmi.control.base import QP_STATUS
from lbsc_fmi.master.record import Trajectory
from lbsc_fmi.scenario.model import Scenario
from lbsc_fmi.verification.catalogue import Requirement

__all__ = ["MONITORS", "margin"]

Monitor = Callable[[Requirement, Trajectory, Scenario], float | None]


def _barrier_min(req: Requirement, traj: Trajectory, sc: Scenario) -> float:
    return float(np.min(traj["headway"] - sc.safety.headway_min))


def _barrier_max(req: Requirement, traj: Trajectory, sc: Scenario) -> float:
    return float(np.min(sc.safety.headway_max - traj["headway"]))


def _clf_decay(req: Requirement, traj: Trajectory, sc: Scenario) -> float | None:
    eta = traj["slack_stability"]
    if traj.n < 2 or not np.all(np.isfinite(eta)):
        return None
    assert (
        req.tolerance is not None
        and req.slack_tolerance is not None
        and req.active_tolerance is not None
    )
    h, c = sc.control_period, sc.design.clf_rate
    V = 0.5 * (traj["v4"] - sc.design.desired_velocity) ** 2
    # decay over each step, up to what the recorded slack explains
    decay = h * np.maximum(eta[:-1], 0.0) + req.tolerance - (V[1:] - math.exp(-c * h) * V[:-1])
    u = traj["u4"]
    span = sc.plant.u_max - sc.plant.u_min
    saturated = (u <= sc.plant.u_min + 1e-9 * span) | (u >= sc.plant.u_max - 1e-9 * span)
    active = traj["safety_residual"] >= -req.active_tolerance
    free = ~(saturated | active)
    # Lemma 2's premise: the true model error lies in the controller's uncertainty set. A
    # learning controller claims decay only while its GP band covers the true error (how
    # often it does is GP-COV's business); a nominal-model controller claims it always.
    premise = _band_covers(traj, sc.design.gp.c_delta)
    decay = np.where(premise[:-1], decay, np.inf)
    free &= premise
    # on free steps the slack must be zero: nothing forced the controller to depart
    excess = eta[free] - req.slack_tolerance
    unexplained = -h * float(excess.max()) if np.any(excess > 0.0) else math.inf
    return float(min(decay.min(), unexplained))


def _band_covers(traj: Trajectory, c_delta: float) -> np.ndarray:
    """Per step: every learned channel's true error inside mu +- c_delta sigma."""
    covered = np.ones(traj.n, dtype=bool)
    for ch in (c[3:] for c in traj.columns if c.startswith("mu_")):
        mu = traj[f"mu_{ch}"]
        if np.all(np.isfinite(mu)):
            covered &= np.abs(traj[f"error_{ch}"] - mu) <= c_delta * traj[f"sigma_{ch}"]
    return covered


def _input_bounds(req: Requirement, traj: Trajectory, sc: Scenario) -> float:
    u = traj["u4"]
    return float(min(np.min(u - sc.plant.u_min), np.min(sc.plant.u_max - u)))


def _qp_solved(req: Requirement, traj: Trajectory, sc: Scenario) -> float | None:
    status = traj["qp_status"]
    if np.all(status == QP_STATUS["no-qp"]):
        return None
    return float(-int(np.sum(status != QP_STATUS["optimal"])))


def _step_budget(req: Requirement, traj: Trajectory, sc: Scenario) -> float:
    assert req.budget is not None
    # CPU time of the controller's thread: what the step costs, not how long the OS kept a
    # busy machine from running it (that is a deployment matter, not the controller's).
    return req.budget - float(np.max(traj["step_cpu_us"])) / 1000.0


def _gp_coverage(req: Requirement, traj: Trajectory, sc: Scenario) -> float | None:
    assert req.delta is not None
    c_delta = sc.design.gp.c_delta
    margins = []
    for ch in (c[3:] for c in traj.columns if c.startswith("mu_")):
        mu, sigma, err = traj[f"mu_{ch}"], traj[f"sigma_{ch}"], traj[f"error_{ch}"]
        if not np.all(np.isfinite(mu)):
            continue
        covered = float(np.mean(np.abs(err - mu) <= c_delta * sigma))
        margins.append(covered - (1.0 - req.delta))
    return min(margins) if margins else None


MONITORS: dict[str, Monitor] = {
    "barrier_min": _barrier_min,
    "barrier_max": _barrier_max,
    "clf_decay": _clf_decay,
    "input_bounds": _input_bounds,
    "qp_solved": _qp_solved,
    "step_budget": _step_budget,
    "gp_coverage": _gp_coverage,
}


def margin(requirement: Requirement, trajectory: Trajectory, scenario: Scenario) -> float | None:
    if trajectory.n == 0:
        return None
    return MONITORS[requirement.monitor](requirement, trajectory, scenario)
