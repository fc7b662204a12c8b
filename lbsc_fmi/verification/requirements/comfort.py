"""Ride comfort of a recorded run: the windowed jerk and acceleration a passenger feels (in
the spirit of ISO 15622's ACC limits), and how much the controller's input chatters.

One implementation serves the comfort monitors (:mod:`lbsc_fmi.verification.requirements.monitors`) and
the reproduction report's comfort table, so the two always agree. Windows are whole numbers
of samples: ``k = round(W / h)`` steps of the control period ``h``, a window starting at
every sample with ``k`` samples after it; a run shorter than one window is judged as one
window over the whole run (a shorter average: never kinder to a jolt).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.errors import ConfigError

__all__ = [
    "PhaseComfort",
    "SpeedBound",
    "input_jumps",
    "phase_comfort",
    "window_mean",
    "window_steps",
    "windowed_acceleration",
    "windowed_jerk",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SpeedBound:
    """A limit that depends on the speed as ISO 15622's do: ``high`` at speeds at or above
    ``speed_high``, ``low`` at or below ``speed_low``, linear in between."""

    high: float
    low: float
    speed_high: float
    speed_low: float

    def __post_init__(self) -> None:
        if not self.speed_low < self.speed_high:
            raise ConfigError(
                f"speed_low ({self.speed_low:g} m/s) must be below speed_high "
                f"({self.speed_high:g} m/s)"
            )

    def at(self, speed: FloatArray | float) -> FloatArray:
        return np.asarray(
            np.interp(speed, [self.speed_low, self.speed_high], [self.low, self.high]),
            dtype=float,
        )


def window_steps(window: float, period: float, n: int | None = None) -> int:
    """The steps a window of ``window`` seconds spans at the period ``period`` (>= 1), at
    most the ``n - 1`` steps of a run of ``n`` samples."""
    if not (window > 0 and period > 0):
        raise ConfigError(f"window: {window!r} s at a period of {period!r} s is not positive")
    k = max(1, round(window / period))
    return k if n is None else max(1, min(k, n - 1))


def window_mean(x: FloatArray, k: int) -> FloatArray:
    """Trapezoidal mean of ``x`` over ``[x_i, x_{i+k}]`` for every start i (n - k values)."""
    x = np.asarray(x, dtype=float)
    if x.size <= k:
        return np.zeros(0)
    total = np.concatenate(([0.0], np.cumsum(x)))
    sums = total[k + 1 :] - total[: -k - 1]  # x_i + ... + x_{i+k}
    return np.asarray((sums - 0.5 * (x[:-k] + x[k:])) / k, dtype=float)


def windowed_jerk(a: FloatArray, period: float, window: float) -> FloatArray:
    """``(a(t + W) - a(t)) / W`` for every window start (signed, n - k values)."""
    a = np.asarray(a, dtype=float)
    if a.size < 2:
        return np.zeros(0)
    k = window_steps(window, period, a.size)
    return np.asarray((a[k:] - a[:-k]) / (k * period), dtype=float)


def windowed_acceleration(a: FloatArray, period: float, window: float) -> FloatArray:
    """The mean acceleration over every window (n - k values)."""
    a = np.asarray(a, dtype=float)
    return window_mean(a, window_steps(window, period, a.size)) if a.size >= 2 else np.zeros(0)


def input_jumps(u: FloatArray) -> FloatArray:
    """``|u_{k+1} - u_k|`` per step (n - 1 values)."""
    return np.abs(np.diff(np.asarray(u, dtype=float)))


@dataclass(frozen=True)
class PhaseComfort:
    """One phase's comfort figures (None where the phase has no full step or window)."""

    name: str
    total_variation: float | None  # sum of |u_{k+1} - u_k| over the phase's steps [input unit]
    max_jump: float | None  # the largest single-step change [input unit]
    jumps_above: int | None  # steps whose change exceeds the chatter bound
    rms_step_jerk: float | None  # RMS of (a_{k+1} - a_k) / h [m/s3]
    worst_jerk: float | None  # max |windowed jerk| over windows starting in the phase [m/s3]
    accel_min: float | None  # the lowest windowed mean acceleration [m/s2]
    accel_max: float | None  # the highest windowed mean acceleration [m/s2]


def _masked(values: FloatArray, starts: FloatArray, lo: float, hi: float) -> FloatArray:
    mask = (starts >= lo) & (starts < hi)
    out = values[mask]
    return out[np.isfinite(out)]


def phase_comfort(
    time: FloatArray,
    u: FloatArray,
    a: FloatArray,
    phases: Sequence[tuple[str, float, float]],
    *,
    jump_max: float | None,
    jerk_window: float = 1.0,
    accel_window: float = 2.0,
) -> list[PhaseComfort]:
    """Per phase ``(name, start, end)``: total variation and largest step of the input ``u``,
    the steps whose change exceeds ``jump_max``, the RMS per-step jerk of the acceleration
    ``a``, the worst windowed jerk and the range of the windowed mean acceleration. A step or
    window belongs to the phase it starts in."""
    time = np.asarray(time, dtype=float)
    if time.size < 2:
        return [PhaseComfort(name, None, None, None, None, None, None, None) for name, *_ in phases]
    period = float(time[1] - time[0])
    jumps = input_jumps(u)
    step_jerk = np.diff(np.asarray(a, dtype=float)) / period
    jerk = np.abs(windowed_jerk(a, period, jerk_window))
    accel = windowed_acceleration(a, period, accel_window)
    rows = []
    for name, lo, hi in phases:
        d = _masked(jumps, time[:-1], lo, hi)
        j = _masked(step_jerk, time[:-1], lo, hi)
        w = _masked(jerk, time[: jerk.size], lo, hi)
        m = _masked(accel, time[: accel.size], lo, hi)
        rows.append(
            PhaseComfort(
                name=name,
                total_variation=float(d.sum()) if d.size else None,
                max_jump=float(d.max()) if d.size else None,
                jumps_above=int(np.sum(d > jump_max)) if d.size and jump_max is not None else None,
                rms_step_jerk=float(np.sqrt(np.mean(j * j))) if j.size else None,
                worst_jerk=float(w.max()) if w.size else None,
                accel_min=float(m.min()) if m.size else None,
                accel_max=float(m.max()) if m.size else None,
            )
        )
    return rows
