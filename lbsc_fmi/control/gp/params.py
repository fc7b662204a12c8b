"""The argument checks of :class:`~lbsc_fmi.control.gp.SlidingWindowGP`'s parameters
(ConfigError naming the parameter)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from lbsc_fmi.control.gp.kernel import FloatArray
from lbsc_fmi.errors import ConfigError

if TYPE_CHECKING:
    from lbsc_fmi.control.gp.window import SlidingWindowGP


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


def checked_params(gp: SlidingWindowGP) -> tuple[int, int, float, FloatArray, float]:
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
    if gp.refit_time_limit is not None:
        _positive("refit_time_limit", gp.refit_time_limit)
    _int_at_least("refit_min_points", gp.refit_min_points, 2)
    return d, w, s2, ls, noise
