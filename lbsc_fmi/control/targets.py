"""Learning targets for channels whose derivative the FMU does not output.

A learned channel's target is its model error ``B^+ (x' - f - g u)``. Most problems measure
the derivative it needs (an acceleration output); a third-party FMU often outputs only
positions and velocities. A problem then names those channels in ``channel_targets``
(``{"hull": "difference"}``): their x' comes from consecutive samples instead.

* Online (the learner, at t_k): the difference quotient ``(x_k - x_{k-1}) / h`` is the mean of
  x' over ``[t_{k-1}, t_k)``, i.e. x' at the midpoint to O(h^2), under the input u_{k-1} the
  plant ran with. So the target is paired with the midpoint: the model at
  ``y_mid = (y_{k-1} + y_k) / 2`` and the features at ``(t_k - h/2, y_mid)``. What the GP
  learns is half a step old; the first step has no target (the GP predicts its prior).
  Pairing the same quotient with (t_k, y_k) instead is only O(h) accurate
  (tests/test_derivative_free.py measures both).
* In the record (the true error the monitors judge, after the run): the central difference
  ``(x_{k+1} - x_{k-1}) / (2h)`` against the mean input ``(u_{k-1} + u_k) / 2``, i.e. the
  error at t_k to O(h^2) (one-sided at the ends). An exogenous input held over each step
  (a wind force) enters as the mean of its two steps' values: where it changes, the error
  "at t_k" is not defined better than that from outputs alone.

Channels with a measured derivative keep ``problem.measured_derivative``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.problem import model_errors
from lbsc_fmi.errors import ConfigError
from lbsc_fmi.numerics import matvec

__all__ = [
    "TARGET_KINDS",
    "central_difference_errors",
    "differenced_channels",
    "midpoint_target",
    "recorded_errors",
]

FloatArray = NDArray[np.float64]
TARGET_KINDS = ("output", "difference")


def differenced_channels(problem: Any) -> tuple[int, ...]:
    """The indices of the channels whose target comes from differences (ConfigError naming
    ``channel_targets`` for an unknown channel or kind)."""
    targets: Mapping[str, str] = getattr(problem, "channel_targets", None) or {}
    names = tuple(problem.channel_names)
    out = []
    for name, kind in targets.items():
        if name not in names:
            raise ConfigError(f"channel_targets: {name!r} is not a learned channel ({names})")
        if kind not in TARGET_KINDS:
            raise ConfigError(f"channel_targets.{name}: {kind!r} is not one of {TARGET_KINDS}")
        if kind == "difference":
            out.append(names.index(name))
    return tuple(sorted(out))


def _residual_errors(problem: Any, model: Any, xdot: FloatArray, u: FloatArray) -> FloatArray:
    residual = xdot - model.f - matvec(model.g, u)
    errors: FloatArray = matvec(problem.error_map, residual)
    return errors


def midpoint_target(
    problem: Any,
    t_prev: float,
    y_prev: FloatArray,
    t: float,
    y: FloatArray,
    u_prev: FloatArray,
) -> tuple[FloatArray, list[FloatArray]]:
    """Per channel the error from the difference quotient over ``[t_prev, t)`` and the
    features at the midpoint (module docstring)."""
    dt = t - t_prev
    y_mid = 0.5 * (np.asarray(y_prev, dtype=np.float64) + np.asarray(y, dtype=np.float64))
    xdot = (problem.state(y) - problem.state(y_prev)) / dt
    errors = _residual_errors(problem, problem.model(y_mid), xdot, u_prev)
    return errors, problem.features(t_prev + 0.5 * dt, y_mid)


def central_difference_errors(
    problem: Any,
    times: FloatArray,
    Y: FloatArray,
    U: FloatArray,
    channels: Sequence[int],
) -> FloatArray:
    """The record's true error of ``channels`` at every row (module docstring): ``(n,
    len(channels))``; U[k] is the input the plant ran with over [t_{k-1}, t_k) (U[0]: the
    input's start value), so step k runs with U[k+1]."""
    n = len(Y)
    out = np.full((n, len(channels)), np.nan)
    if n < 2:
        return out
    X = problem.state(Y)
    for k in range(n):
        lo, hi = max(k - 1, 0), min(k + 1, n - 1)
        xdot = (X[hi] - X[lo]) / (times[hi] - times[lo])
        # the inputs over [t_lo, t_hi): U[lo + 1] .. U[hi]
        u = U[lo + 1 : hi + 1].mean(axis=0)
        errors = _residual_errors(problem, problem.model(Y[k]), xdot, u)
        out[k] = errors[list(channels)]
    return out


def recorded_errors(problem: Any, times: FloatArray, Y: FloatArray, U: FloatArray) -> FloatArray:
    """The record's true model error per channel, ``(n, q)``, from the true outputs Y and the
    inputs U (U[k]: what the plant ran with over [t_{k-1}, t_k), U[0] the input's start
    value): the measured derivative where the problem has one (one vectorized pass,
    :func:`~lbsc_fmi.control.problem.model_errors`), central differences for the channels
    learned from samples."""
    channels = differenced_channels(problem)
    if len(channels) < len(problem.channel_names):
        errors = model_errors(problem, Y, U)
    else:  # no channel needs (or may have) measured_derivative
        errors = np.full((len(Y), len(problem.channel_names)), np.nan)
    if channels:
        errors[:, channels] = central_difference_errors(problem, times, Y, U, channels)
    return errors
