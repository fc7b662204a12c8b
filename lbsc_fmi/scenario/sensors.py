"""What the controller measures, as scenario data: noise levels per kind of quantity and faults.

Which measured signal is a position, a velocity, an acceleration or an angle, and which arrive
over a link (V2V, radar) that can drop out or lag, is the problem binding's business
(:class:`lbsc_fmi.binding.Measurement`); the scenario states only the levels and the faults.
An angle is measured as a compass or an encoder reports a heading: wrapped to [-pi, pi)
(after its noise; :class:`lbsc_fmi.master.sensors.SensorModel`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from lbsc_fmi.schema import spec

__all__ = ["NOISE_KINDS", "Fault", "Sensors"]

#: The kinds of measured quantity a noise level is stated for, by their Sensors field.
NOISE_KINDS = {
    "position": "position_noise",
    "velocity": "velocity_noise",
    "acceleration": "acceleration_noise",
    "angle": "angle_noise",
}


@dataclass(frozen=True)
class Fault:
    """A sensor or link fault over ``[start, start + duration)``.

    ``dropout``: every signal received over the link (the binding's ``remote`` measurements)
    freezes at its last value. ``delay``: that data arrives ``delay`` seconds late. ``stuck``:
    the measured ``signal`` (an output name) freezes.
    """

    kind: Literal["dropout", "delay", "stuck"]
    start: float = spec(unit="s", ge=0.0)
    duration: float = spec(unit="s", gt=0.0)
    delay: float | None = spec(None, unit="s", gt=0.0)
    signal: str | None = None

    def problems(self) -> list[str]:
        out = []
        if (self.kind == "delay") != (self.delay is not None):
            out.append("delay is required for kind 'delay' and only for it")
        if (self.kind == "stuck") != (self.signal is not None):
            out.append("signal is required for kind 'stuck' and only for it")
        return out


@dataclass(frozen=True)
class Sensors:
    """Measurement noise (zero-mean Gaussian, standard deviations) and faults.

    ``angle_noise`` (added later than the others) is left out of a scenario's dump while it is
    0, so scenarios without angles keep the content hashes that identify their results."""

    position_noise: float = spec(0.0, unit="m", ge=0.0)
    velocity_noise: float = spec(0.0, unit="m/s", ge=0.0)
    acceleration_noise: float = spec(0.0, unit="m/s2", ge=0.0)
    angle_noise: float = spec(0.0, unit="rad", ge=0.0, omit_default=True)
    seed: int = spec(0, ge=0)
    faults: tuple[Fault, ...] = ()

    @property
    def ideal(self) -> bool:
        return not self.faults and all(getattr(self, f) == 0.0 for f in NOISE_KINDS.values())
