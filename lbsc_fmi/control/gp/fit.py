"""The hyper-parameter refit: the log marginal likelihood maximized with L-BFGS-B in
log-space within the bounds, warm-started, optionally under a wall-clock limit (see
:mod:`lbsc_fmi.control.gp`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from scipy.optimize import minimize

from lbsc_fmi.control.gp.kernel import FloatArray, lml, sq_differences


class RefitLimits(NamedTuple):
    """How far one refit may go: L-BFGS-B iterations, objective evaluations (checked, as
    SciPy does, when an iteration ends) and line-search steps per iteration (a longer line
    search ends the refit at the last iterate). The last two bound a refit's worst case;
    SciPy's defaults are 15000 and 20."""

    max_iter: int
    max_evaluations: int = 15000
    max_line_search: int = 20


def log_bounds(
    n_features: int,
    signal_variance_bounds: tuple[float, float],
    length_scale_bounds: tuple[float, float],
    noise_variance_bounds: tuple[float, float],
) -> tuple[FloatArray, FloatArray]:
    """Lower and upper bounds of ``theta = log([s2, l_1..l_d, noise])``."""
    s_lo, s_hi = signal_variance_bounds
    l_lo, l_hi = length_scale_bounds
    n_lo, n_hi = noise_variance_bounds
    d = n_features
    return np.log([s_lo, *[l_lo] * d, n_lo]), np.log([s_hi, *[l_hi] * d, n_hi])


def _deadline(t0: float, limit: float | None) -> Callable[[Any], None] | None:
    """An L-BFGS-B callback that stops it ``limit`` seconds after ``t0`` (None: no limit)."""
    if limit is None:
        return None

    def stop_when_late(intermediate_result: Any) -> None:
        if time.perf_counter() - t0 > limit:
            raise StopIteration  # minimize returns its best iterate so far

    return stop_when_late


def maximize_lml(
    X: FloatArray,
    yc: FloatArray,
    theta: FloatArray,
    bounds: tuple[FloatArray, FloatArray],
    limits: RefitLimits,
    t0: float,
    time_limit: float | None,
) -> FloatArray | None:
    """The L-BFGS-B maximizer of the log marginal likelihood of the centred targets ``yc``
    at ``X``, started from ``theta`` clipped into ``bounds`` (at most ``max_iter``
    iterations, stopped ``time_limit`` seconds after ``t0``), clipped into the bounds; None
    if it is not finite or does not improve on the start."""
    R = sq_differences(X)
    lo, hi = bounds
    theta0 = np.clip(theta, lo, hi)

    def objective(th: FloatArray) -> tuple[float, FloatArray]:
        value, grad = lml(th, R, yc, True)
        if not math.isfinite(value):
            return 1e300, np.zeros_like(th)
        return -value, -grad

    start = objective(theta0)[0]
    res = minimize(
        objective,
        theta0,
        jac=True,
        method="L-BFGS-B",
        bounds=list(zip(lo, hi, strict=True)),
        options={
            "maxiter": limits.max_iter,
            "maxfun": limits.max_evaluations,
            "maxls": limits.max_line_search,
        },
        callback=_deadline(t0, time_limit),
    )
    if np.isfinite(res.x).all() and float(res.fun) < start:
        return np.clip(res.x, lo, hi)
    return None
