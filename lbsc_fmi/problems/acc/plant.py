"""The adaptive-cruise-control plant (Ames, Grizzle, Tabuada, CDC 2014; the system of the
CBF-CLF-Helper ACC demo): its parameters and the variable names of the ``ACCPlant`` FMU.

The controlled car (position p, speed v) follows a lead car at speed v_lead at the distance z::

    p' = v,   v' = (F - F_r(v))/m,   z' = v_lead - v,   F_r(v) = f0 + f1 v + f2 v^2,
    F = min(max(F_w, -c_d m g), c_a m g).

These names are the contract between the C model in ``fmus/ACCPlant/`` and every Python user.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lbsc_fmi.plant.parameters_base import FmuParameters
from lbsc_fmi.schema import spec

__all__ = ["ACC_INPUTS", "ACC_OUTPUTS", "ACC_STATES", "MODEL", "AccPlantParameters"]

#: The FMU's model identifier (``fmu_path(version, MODEL)``).
MODEL = "ACCPlant"

#: Inputs, in this order: the wheel force command [N] and the lead car's speed [m/s].
ACC_INPUTS = ("F_w", "v_lead")

#: Outputs: position [m], speed [m/s], distance to the lead car [m], acceleration v' [m/s2],
#: z' = v_lead - v [m/s] and the applied (saturated) wheel force [N].
ACC_OUTPUTS = ("p", "v", "z", "a", "z_dot", "F")

#: The continuous states, in the FMU's order.
ACC_STATES = ("p", "v", "z")


@dataclass(frozen=True)
class AccPlantParameters(FmuParameters):
    """Plant parameters (Ames et al. 2014 as the CBF-CLF-Helper ACC demo uses them).

    Field names equal the FMU parameter names, so ``start_values()`` is a start-value map.
    """

    m: float = spec(1650.0, unit="kg", gt=0.0, doc="kg, mass of the controlled car")
    g: float = spec(9.81, unit="m/s2", gt=0.0, doc="m/s2")
    f0: float = spec(0.1, unit="N", ge=0.0, doc="N, resistance F_r(v) = f0 + f1 v + f2 v^2")
    f1: float = spec(5.0, unit="N.s/m", ge=0.0, doc="N.s/m")
    f2: float = spec(0.25, unit="N.s2/m2", ge=0.0, doc="N.s2/m2")
    c_a: float = spec(0.3, unit="1", gt=0.0, doc="acceleration coefficient: F <= c_a m g")
    c_d: float = spec(0.3, unit="1", gt=0.0, doc="deceleration coefficient: F >= -c_d m g")
    p_init: float = spec(0.0, unit="m", doc="m, initial position")
    v_init: float = spec(20.0, unit="m/s", doc="m/s, initial speed")
    z_init: float = spec(100.0, unit="m", gt=0.0, doc="m, initial distance to the lead car")
    internal_step: float = spec(1e-3, unit="s", gt=0.0, doc="s, fixed RK4 sub-step of the FMU")

    @property
    def mass(self) -> float:
        return self.m

    def problems(self) -> list[str]:
        """Physically meaningless values, one message each (empty when all is well)."""
        out = self.nonfinite()
        for name in ("m", "g", "c_a", "c_d", "z_init", "internal_step"):
            value = getattr(self, name)
            if math.isfinite(value) and not value > 0:
                out.append(f"{name} must be > 0, got {value!r}")
        for name in ("f0", "f1", "f2"):
            value = getattr(self, name)
            if math.isfinite(value) and value < 0:
                out.append(f"{name} must be >= 0, got {value!r}")
        return out
