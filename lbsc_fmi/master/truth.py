"""What really happened in a run, from the record's true outputs: the state, each barrier's
value, V, and whether the GP band covered the true model error. The summary, the monitors
and the reports all judge a run by these (never by what the controller measured)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.master.record import Trajectory

if TYPE_CHECKING:
    from lbsc_fmi.binding.model import ProblemBinding
    from lbsc_fmi.control.problem import ControlProblem

__all__ = [
    "band_coverage",
    "band_covers",
    "barrier_values",
    "channels",
    "clf_values",
    "fraction_inside",
    "true_barrier_columns",
    "true_outputs",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def true_outputs(binding: ProblemBinding, traj: Trajectory) -> FloatArray:
    """(n, n_measurements): the plant's true outputs, in the binding's order."""
    return np.column_stack([traj[name] for name in binding.measurement_names])


def barrier_values(
    binding: ProblemBinding, problem: ControlProblem, traj: Trajectory
) -> dict[str, FloatArray]:
    """Each barrier's h on the true state, per step."""
    x = problem.state(true_outputs(binding, traj))
    return {b.name: np.asarray(b.h(x), dtype=float) for b in problem.barriers}


#: The prefix of a derived column: ``true_<barrier>`` is that barrier's h on the true state.
TRUE_PREFIX = "true_"


def true_barrier_columns(
    binding: ProblemBinding, problem: ControlProblem, traj: Trajectory
) -> dict[str, FloatArray]:
    """``true_<name>`` for each barrier: h on the plant's true state, per step (what the
    monitors judge; the record's own ``<name>`` column is what the controller computed from its
    measurements)."""
    if traj.n == 0:
        return {f"{TRUE_PREFIX}{b.name}": np.zeros(0) for b in problem.barriers}
    return {f"{TRUE_PREFIX}{k}": v for k, v in barrier_values(binding, problem, traj).items()}


def clf_values(binding: ProblemBinding, problem: ControlProblem, traj: Trajectory) -> FloatArray:
    x = problem.state(true_outputs(binding, traj))
    return np.asarray(problem.clf.V(x), dtype=float)


def channels(traj: Trajectory) -> list[str]:
    """The learned channels the record has columns for."""
    return [c[3:] for c in traj.columns if c.startswith("mu_")]


def band_covers(traj: Trajectory, channel: str, c_delta: float) -> BoolArray:
    """Per step: the channel's true error inside mu +- c_delta sigma (False where not learned)."""
    mu, sigma, err = traj[f"mu_{channel}"], traj[f"sigma_{channel}"], traj[f"error_{channel}"]
    with np.errstate(invalid="ignore"):
        return np.asarray(np.abs(err - mu) <= c_delta * sigma)


def fraction_inside(
    error: FloatArray, mu: FloatArray, sigma: FloatArray, c_delta: float
) -> tuple[float | None, int]:
    """The fraction of the samples with a prediction (finite mu, sigma, error) at which the
    error lies inside mu +- c_delta sigma, and how many such samples there are."""
    ok = np.isfinite(mu) & np.isfinite(sigma) & np.isfinite(error)
    if not ok.any():
        return None, 0
    inside = np.abs(error[ok] - mu[ok]) <= c_delta * sigma[ok]
    return float(inside.mean()), int(ok.sum())


def band_coverage(traj: Trajectory, c_delta: float) -> dict[str, float | None]:
    """Per learned channel, the fraction of learned steps the band covered (None: not learned)."""
    return {
        ch: fraction_inside(traj[f"error_{ch}"], traj[f"mu_{ch}"], traj[f"sigma_{ch}"], c_delta)[0]
        for ch in channels(traj)
    }
