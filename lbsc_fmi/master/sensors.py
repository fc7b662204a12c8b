"""What the controller measures: the plant's true outputs through noise and faults.

The master keeps the true outputs of every step; a measurement at step k takes each signal
from some earlier step (a link dropout freezes the binding's ``remote`` measurements, a delay
shifts them, a stuck sensor holds one signal) and adds zero-mean Gaussian noise at the level
the scenario states for the measurement's kind. An angle (a measurement with
``noise="angle"``) is then wrapped to [-pi, pi), as a compass or an encoder reports a heading:
always, noise or not, so the controller sees the same kind of value whatever the noise level
(the record keeps the FMU's true, unwrapped output). Index arrays and noise are drawn once per
episode, so a step costs one fancy-indexing read.

Link data is time-stamped (a V2V message carries its generation time), so the controller knows
how old each measurement is under a link dropout or delay: :meth:`SensorModel.data_age`. A
stuck sensor is a fault the controller cannot see: its age is not reported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.binding.model import Measurement
from lbsc_fmi.scenario.sensors import NOISE_KINDS, Fault, Sensors

__all__ = ["SensorModel", "wrap_angle"]

FloatArray = NDArray[np.float64]


def wrap_angle(angle: FloatArray) -> FloatArray:
    """``angle`` (rad) wrapped to [-pi, pi): ``pi`` itself becomes ``-pi``; an angle already
    inside is returned as it is, to the bit."""
    wrapped = np.mod(angle + np.pi, 2.0 * np.pi) - np.pi
    # np.mod of a tiny negative number rounds to 2 pi itself: keep the interval half-open
    wrapped = np.where(wrapped >= np.pi, wrapped - 2.0 * np.pi, wrapped)
    out: FloatArray = np.where((angle >= -np.pi) & (angle < np.pi), angle, wrapped)
    return out


def _sources(
    faults: Sequence[Fault],
    names: Sequence[str],
    remote: Sequence[int],
    n_steps: int,
    period: float,
) -> NDArray[np.int64]:
    """Per step and measurement, the step whose true output it reads under ``faults``."""
    source = np.repeat(np.arange(n_steps)[:, None], len(names), axis=1)
    for fault in faults:
        k0 = min(n_steps, round(fault.start / period))
        k1 = min(n_steps, round((fault.start + fault.duration) / period))
        if fault.kind == "stuck":
            assert fault.signal is not None
            source[k0:k1, [names.index(fault.signal)]] = k0
        elif fault.kind == "dropout":
            source[k0:k1, remote] = max(k0 - 1, 0)
        else:
            assert fault.delay is not None
            lag = round(fault.delay / period)
            source[k0:k1, remote] = np.maximum(source[k0:k1, remote] - lag, 0)
    return source


class SensorModel:
    """Measurements of ``measurements`` for an episode of ``n_steps`` steps of ``period`` s."""

    def __init__(
        self, sensors: Sensors, measurements: Sequence[Measurement], n_steps: int, period: float
    ) -> None:
        self.sensors = sensors
        names = [m.name for m in measurements]
        n_out = len(names)
        self._angles = np.array([j for j, m in enumerate(measurements) if m.noise == "angle"], int)
        self.ideal = sensors.ideal and not self._angles.size
        remote = [j for j, m in enumerate(measurements) if m.remote]
        self._source = _sources(sensors.faults, names, remote, n_steps, period)
        self._cols = np.arange(n_out)
        # what the controller knows: the age of link data; a stuck sensor's is not known
        link_faults = [f for f in sensors.faults if f.kind != "stuck"]
        self._ages: FloatArray | None = None
        self._stale: list[bool] | None = None
        if link_faults and remote:
            lag = np.arange(n_steps)[:, None] - _sources(
                link_faults, names, remote, n_steps, period
            )
            self._ages = lag * period
            self._stale = np.any(lag > 0, axis=1).tolist()
        rng = np.random.default_rng(sensors.seed)
        scale = np.array(
            [getattr(sensors, NOISE_KINDS[m.noise]) if m.noise else 0.0 for m in measurements]
        )
        self._noise = rng.standard_normal((n_steps, n_out)) * scale if np.any(scale) else None

    def data_age(self, k: int) -> FloatArray | None:
        """How old (s) each measurement of step k is, as the controller knows it from the link
        data's time stamps; None when every measurement is fresh (no link dropout or delay)."""
        if self._stale is None or not self._stale[k]:
            return None
        assert self._ages is not None
        age: FloatArray = self._ages[k]
        return age

    def measure(self, k: int, history: FloatArray) -> FloatArray:
        """The measurement at step k; ``history[j]`` holds the true outputs of step j <= k."""
        if self.ideal:
            return history[k]
        y = history[self._source[k], self._cols]
        if self._noise is not None:
            y = y + self._noise[k]
        if self._angles.size:  # y is a copy: fancy indexing or a sum
            y[self._angles] = wrap_angle(y[self._angles])
        return y
