"""The learner under stale link data: measurements that arrive late or not at all.

Link data is time-stamped, so the controller knows each measurement's age (s):
:meth:`lbsc_fmi.master.sensors.SensorModel.data_age`, zero for a fresh one. A learned channel
is stale when a measurement its target or its features depend on is older than 0; its age is
the largest of those ages. Its target is then computed from past data and is the model error
of that past instant (the measurements of one link come from the same instant, so they are
consistent with each other). Hence, for a stale channel:

* the target is observed with the time feature ``t - age``, the instant it describes, and only
  when that instant is newer than the latest one in the window (a dropout repeats old data; a
  delay's onset re-delivers data already seen);
* the prediction is made for now (time feature ``t``, the other features as measured) and its
  band widened by what the error can have changed over the age: the half-width
  ``c_delta sigma`` grows by ``age r``, where ``r`` is the fastest rate of change of the GP
  mean over the window, measured over spans of at least ``min(age, window span)`` (the mean,
  not the targets: a target's noise is not a change of the error). This assumes the error
  changes over the next ``age`` seconds no faster than it did within the window.

Which measurements a channel depends on is probed once, at the first stale step, by finite
differences at the initial measurement (as :func:`lbsc_fmi.control.learning.propagated_noise`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.problem import ControlProblem, model_error

__all__ = ["channel_ages", "channel_dependence", "staleness_widening", "window_of"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


def channel_dependence(problem: ControlProblem, y0: FloatArray) -> BoolArray:
    """``(q, n_y)``: True where channel j's target or features change with measurement i at
    the measurement ``y0`` (and zero input)."""
    y0 = np.asarray(y0, dtype=np.float64)
    u0 = np.zeros(len(problem.u_min))
    base_errors = model_error(problem, problem.model(y0), y0, u0)
    base_features = problem.features(0.0, y0)
    out = np.zeros((len(base_features), len(y0)), dtype=bool)
    for i in range(len(y0)):
        y = y0.copy()
        y[i] += 1e-6 * max(1.0, abs(float(y0[i])))
        errors = model_error(problem, problem.model(y), y, u0)
        features = problem.features(0.0, y)
        for j, (f, f0) in enumerate(zip(features, base_features, strict=True)):
            out[j, i] = bool(errors[j] != base_errors[j]) or bool(np.any(f != f0))
    return out


def channel_ages(dependence: BoolArray, data_age: FloatArray) -> list[float]:
    """Per channel, the largest age of the measurements it depends on (0: fresh)."""
    ages = np.where(dependence, np.asarray(data_age, dtype=np.float64)[None, :], 0.0)
    return [float(a) for a in ages.max(axis=1, initial=0.0)]


def staleness_widening(times: Sequence[float], means: Sequence[float], age: float) -> float:
    """``age r``: how far the error can have moved over ``age`` s at the fastest rate ``r`` at
    which ``means`` (the GP mean at the window's points, observed at ``times``) changed over
    spans of at least ``min(age, window span)``; 0 with fewer than two points."""
    T = np.asarray(times, dtype=np.float64)
    order = np.argsort(T, kind="stable")
    T, M = T[order], np.asarray(means, dtype=np.float64)[order]
    n = len(T)
    if n < 2 or not age > 0.0 or not T[-1] > T[0]:
        return 0.0
    span = min(age, float(T[-1] - T[0]))
    # the smallest lag m whose every pair spans at least `span` (to rounding: samples h apart
    # span h)
    lag, shortest = 1, span * (1.0 - 1e-9)
    while lag < n - 1 and float(np.min(T[lag:] - T[:-lag])) < shortest:
        lag += 1
    gaps = T[lag:] - T[:-lag]
    rates = np.abs(M[lag:] - M[:-lag]) / np.where(gaps > 0.0, gaps, np.inf)
    rate = float(np.max(rates))
    return age * rate if math.isfinite(rate) else 0.0


def window_of(gp: Any) -> tuple[FloatArray, FloatArray]:
    """A GP's filled window: its inputs (first column time) and its mean at them."""
    X = np.asarray(gp.X_[: gp.n_obs_], dtype=np.float64)
    if not len(X):
        return X, np.zeros(0)
    means = np.asarray(gp.predict_batch(X)[0], dtype=np.float64)
    return X, means
