"""What car 4 measures: the plant's true outputs through noise and faults.

The master keeps the true outputs of every step; a measurement at step k takes each signal
from some earlier step (a V2V dropout freezes car 2's and car 3's data, a delay shifts it, a
stuck sensor holds one signal) and adds zero-mean Gaussian noise. Index arrays and noise are
drawn once per episode, so a step costs one fancy-indexing read.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.plant.parameters import OUTPUTS
from lbsc_fmi.scenario.model import Sensors

__all__ = ["V2V_SIGNALS", "SensorModel"]

FloatArray = NDArray[np.float64]

#: Signals car 4 receives from the cars ahead by V2V communication (paper Sec. V-A).
V2V_SIGNALS = ("p2", "v2", "a2", "p3", "v3", "a3")
_NOISY = {"p": "position_noise", "v": "velocity_noise", "a": "acceleration_noise"}


class SensorModel:
    """Measurements for an episode of ``n_steps`` steps of ``period`` seconds."""

    def __init__(self, sensors: Sensors, n_steps: int, period: float) -> None:
        self.sensors = sensors
        n_out = len(OUTPUTS)
        self.ideal = not sensors.faults and all(getattr(sensors, f) == 0.0 for f in _NOISY.values())
        source = np.repeat(np.arange(n_steps)[:, None], n_out, axis=1)
        for fault in sensors.faults:
            k0 = min(n_steps, round(fault.start / period))
            k1 = min(n_steps, round((fault.start + fault.duration) / period))
            if fault.kind == "stuck":
                assert fault.signal is not None
                cols = [OUTPUTS.index(fault.signal)]
                source[k0:k1, cols] = k0
            else:
                cols = [OUTPUTS.index(s) for s in V2V_SIGNALS]
                if fault.kind == "dropout":
                    source[k0:k1, cols] = max(k0 - 1, 0)
                else:
                    assert fault.delay is not None
                    lag = round(fault.delay / period)
                    source[k0:k1, cols] = np.maximum(source[k0:k1, cols] - lag, 0)
        self._source = source
        self._cols = np.arange(n_out)
        rng = np.random.default_rng(sensors.seed)
        scale = np.array(
            [
                getattr(sensors, _NOISY[name[0]])
                if name[0] in _NOISY and name[1:].isdigit()
                else 0.0
                for name in OUTPUTS
            ]
        )
        self._noise = rng.standard_normal((n_steps, n_out)) * scale if np.any(scale) else None

    def measure(self, k: int, history: FloatArray) -> FloatArray:
        """The measurement at step k; ``history[j]`` holds the true outputs of step j <= k."""
        if self.ideal:
            return history[k]
        y = history[self._source[k], self._cols]
        if self._noise is not None:
            y = y + self._noise[k]
        return y
