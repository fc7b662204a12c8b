"""The sliding-window GPs' constructor parameters, shared by the reference
(:class:`~lbsc_fmi.control.gp.SlidingWindowGP`) and the compiled
(:class:`~lbsc_fmi.control.gp.CompiledWindowGP`) implementation: stored as given (the
constructor does nothing else, scikit-learn style), checked with ConfigError naming the
parameter."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from lbsc_fmi.control.gp.fit import RefitLimits, log_bounds, maximize_lml
from lbsc_fmi.control.gp.kernel import FloatArray, lml, sq_differences
from lbsc_fmi.errors import ConfigError


def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ConfigError(f"{name} must be a positive finite number, got {value!r}")
    return v


def _int_at_least(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _bounds(name: str, value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a pair (low, high), got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
        raise ConfigError(f"{name} must satisfy 0 < low <= high < inf, got {value!r}")
    return lo, hi


def checked_params(gp: WindowParams) -> tuple[int, int, float, FloatArray, float]:
    """Check ``gp``'s constructor parameters in the constructor's order and return
    (n_features, window, s2, length scales (one per feature), noise)."""
    d = _int_at_least("n_features", gp.n_features, 1)
    w = _int_at_least("window", gp.window, 1)
    s2 = _positive("signal_variance", gp.signal_variance)
    try:
        ls_in = np.atleast_1d(np.asarray(gp.length_scales, dtype=float))
    except (TypeError, ValueError):
        raise ConfigError(
            f"length_scales must be positive numbers, got {gp.length_scales!r}"
        ) from None
    if ls_in.ndim != 1 or ls_in.size not in (1, d):
        raise ConfigError(
            f"length_scales must be a scalar or have n_features={d} entries, "
            f"got {gp.length_scales!r}"
        )
    for v in ls_in:
        _positive("length_scales", v)
    ls = np.broadcast_to(ls_in, (d,)).astype(float)
    noise = _positive("noise_variance", gp.noise_variance)
    for name, value, current in (
        ("signal_variance_bounds", gp.signal_variance_bounds, [s2]),
        ("length_scale_bounds", gp.length_scale_bounds, ls.tolist()),
        ("noise_variance_bounds", gp.noise_variance_bounds, [noise]),
    ):
        lo, hi = _bounds(name, value)
        if any(not lo <= c <= hi for c in current):
            raise ConfigError(f"{name}={value!r} does not contain the initial value(s) {current}")
    _int_at_least("refit_every", gp.refit_every, 0)
    _int_at_least("refit_max_iter", gp.refit_max_iter, 1)
    _int_at_least("refit_max_evaluations", gp.refit_max_evaluations, 1)
    _int_at_least("refit_max_line_search", gp.refit_max_line_search, 1)
    if gp.refit_time_limit is not None:
        _positive("refit_time_limit", gp.refit_time_limit)
    _int_at_least("refit_min_points", gp.refit_min_points, 2)
    return d, w, s2, ls, noise


class WindowParams:
    """The constructor parameters (see :class:`~lbsc_fmi.control.gp.SlidingWindowGP`), their
    check and the current hyper-parameters in log-space; the learned state is the
    subclass's."""

    signal_variance_: float
    length_scales_: FloatArray
    noise_variance_: float
    n_refits_: int
    _ready: bool = False

    def __init__(
        self,
        n_features: int,
        *,
        window: int = 30,
        signal_variance: float = 1.0,
        length_scales: float | Sequence[float] = 1.0,
        noise_variance: float = 1e-2,
        signal_variance_bounds: tuple[float, float] = (1e-6, 1e6),
        length_scale_bounds: tuple[float, float] = (1e-3, 1e3),
        noise_variance_bounds: tuple[float, float] = (1e-8, 1e3),
        refit_every: int = 0,
        refit_max_iter: int = 30,
        refit_time_limit: float | None = None,
        refit_min_points: int = 10,
        refit_max_evaluations: int = 15000,
        refit_max_line_search: int = 20,
    ) -> None:
        self.n_features = n_features
        self.window = window
        self.signal_variance = signal_variance
        self.length_scales = length_scales
        self.noise_variance = noise_variance
        self.signal_variance_bounds = signal_variance_bounds
        self.length_scale_bounds = length_scale_bounds
        self.noise_variance_bounds = noise_variance_bounds
        self.refit_every = refit_every
        self.refit_max_iter = refit_max_iter
        self.refit_time_limit = refit_time_limit
        self.refit_min_points = refit_min_points
        self.refit_max_evaluations = refit_max_evaluations
        self.refit_max_line_search = refit_max_line_search
        self._validated()

    _PARAMS = (
        "n_features",
        "window",
        "signal_variance",
        "length_scales",
        "noise_variance",
        "signal_variance_bounds",
        "length_scale_bounds",
        "noise_variance_bounds",
        "refit_every",
        "refit_max_iter",
        "refit_time_limit",
        "refit_min_points",
        "refit_max_evaluations",
        "refit_max_line_search",
    )

    def get_params(self) -> dict[str, Any]:
        """The constructor parameters (for provenance and cloning)."""
        return {name: getattr(self, name) for name in self._PARAMS}

    def _validated(self) -> tuple[int, int, float, FloatArray, float]:
        return checked_params(self)

    @property
    def theta_(self) -> FloatArray:
        """Current hyper-parameters as ``log([s2, l_1..l_d, noise])``."""
        return np.log(
            np.concatenate(([self.signal_variance_], self.length_scales_, [self.noise_variance_]))
        )

    def log_marginal_likelihood(
        self, theta: npt.ArrayLike | None = None, eval_gradient: bool = False
    ) -> float | tuple[float, FloatArray]:
        """Log marginal likelihood of the centred window targets under ``theta``.

        ``theta = log([s2, l_1..l_d, noise])`` (default: the current values), the ordering
        and log-space of scikit-learn's ``ConstantKernel * RBF + WhiteKernel``. With
        ``eval_gradient`` the gradient with respect to ``theta`` is returned too.
        """
        if not self._ready:
            self.reset()
        th = self.theta_ if theta is None else np.asarray(theta, dtype=float)
        if th.shape != (self.n_features + 2,):
            raise ConfigError(f"theta must have shape ({self.n_features + 2},), got {th.shape}")
        X, yc = self._centred_window()
        value, grad = lml(th, sq_differences(X), yc, eval_gradient)
        return (value, grad) if eval_gradient else value

    def reset(self) -> WindowParams:
        raise NotImplementedError  # the subclass's: forget the window, initial values

    def _centred_window(self) -> tuple[FloatArray, FloatArray]:
        raise NotImplementedError  # the subclass's: the window's X and centred targets

    def _optimized_theta(self, X: FloatArray, yc: FloatArray, t0: float) -> FloatArray | None:
        """One refit's optimizer run on the window ``(X, yc)`` (centred targets): L-BFGS-B
        in log-space from the current values within the bounds, stopped at
        ``refit_time_limit`` after ``t0``; None if it does not improve on them. Counts the
        refit."""
        bounds = log_bounds(
            self.n_features,
            self.signal_variance_bounds,
            self.length_scale_bounds,
            self.noise_variance_bounds,
        )
        self.n_refits_ += 1
        limits = RefitLimits(
            self.refit_max_iter, self.refit_max_evaluations, self.refit_max_line_search
        )
        return maximize_lml(X, yc, self.theta_, bounds, limits, t0, self.refit_time_limit)
