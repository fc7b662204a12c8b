"""The connected-cruise-control plant: its true parameters (paper Table I) and FMU variable names.

These names are the contract between the C model in ``fmus/`` and every Python user of the
plant. Car i follows car i-1 (SPEC reading 1); car 4 is the autonomous car.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lbsc_fmi.plant.parameters_base import FmuParameters
from lbsc_fmi.schema import spec

__all__ = [
    "CARS",
    "EXOGENOUS_INPUTS",
    "INPUTS",
    "MODEL",
    "OUTPUTS",
    "PlantParameters",
]

#: The FMU's model identifier (``fmu_path(version, MODEL)``).
MODEL = "CCCPlant"

CARS = (1, 2, 3, 4, 5)

#: Inputs of the plant FMU, in this order: car 4's wheel force [N], the lead car's
#: acceleration command [m/s2], the road's rolling-resistance coefficient [1], the grade
#: term g*dtheta [m/s2].
INPUTS = ("u4", "a1_cmd", "f_roll", "g_dtheta")
EXOGENOUS_INPUTS = INPUTS[1:]

#: Outputs: position, velocity, acceleration and applied (saturated) wheel force of every
#: car, then the headway p3 - p4 - car_length.
OUTPUTS = (
    *(f"p{i}" for i in CARS),
    *(f"v{i}" for i in CARS),
    *(f"a{i}" for i in CARS),
    *(f"F{i}" for i in CARS),
    "headway",
)


@dataclass(frozen=True)
class PlantParameters(FmuParameters):
    """True plant parameters (paper Table I and Sec. V-A, as SPEC reads them).

    Field names equal the FMU parameter names, so ``start_values()`` is a start-value map.
    """

    M: float = spec(1650.0, unit="kg", gt=0.0, doc="kg, mass of every car")
    g: float = spec(9.81, unit="m/s2", gt=0.0, doc="m/s2")
    k_b: float = spec(
        30.0, unit="N.s/m", ge=0.0, doc="N.s/m, human headway (optimal-velocity) gain"
    )
    k_p: float = spec(2000.0, unit="N.s/m", ge=0.0, doc="N.s/m, human relative-velocity gain")
    f0: float = spec(0.1, unit="N", ge=0.0, doc="N")
    f1: float = spec(5.0, unit="N.s/m", ge=0.0, doc="N.s/m")
    f2: float = spec(0.25, unit="N.s2/m2", ge=0.0, doc="N.s2/m2")
    v_max: float = spec(40.0, unit="m/s", gt=0.0, doc="m/s, optimal-velocity speed limit")
    c_a: float = spec(0.3, unit="1", gt=0.0, doc="acceleration coefficient: u <= c_a M g")
    c_d: float = spec(0.3, unit="1", gt=0.0, doc="deceleration coefficient: u >= -c_d M g")
    B_st: float = spec(25.0, unit="m", ge=0.0, doc="m, human stop distance")
    B_go: float = spec(100.0, unit="m", gt=0.0, doc="m, human go distance")
    ov_slope: float = spec(
        40.0 / 75.0, unit="1/s", ge=0.0, doc="1/s, v_max / (B_go - B_st): continuity of eq. 21"
    )
    car_length: float = spec(0.0, unit="m", ge=0.0, doc="m")
    p0_1: float = spec(240.0, unit="m")
    p0_2: float = spec(180.0, unit="m")
    p0_3: float = spec(120.0, unit="m")
    p0_4: float = spec(60.0, unit="m")
    p0_5: float = spec(0.0, unit="m")
    v0_1: float = spec(18.0, unit="m/s")
    v0_2: float = spec(18.0, unit="m/s")
    v0_3: float = spec(18.0, unit="m/s")
    v0_4: float = spec(18.0, unit="m/s")
    v0_5: float = spec(18.0, unit="m/s")
    internal_step: float = spec(1e-3, unit="s", gt=0.0, doc="s, fixed RK4 sub-step of the FMU")

    @property
    def mass(self) -> float:
        return self.M

    def problems(self) -> list[str]:
        """Physically meaningless values, one message each (empty when all is well)."""
        out = []
        for name in ("M", "g", "v_max", "c_a", "c_d", "internal_step"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                out.append(f"{name} must be finite and > 0, got {value!r}")
        out += self.nonfinite()
        if self.B_go <= self.B_st:
            out.append(f"B_go ({self.B_go}) must exceed B_st ({self.B_st})")
        positions = [self.p0_1, self.p0_2, self.p0_3, self.p0_4, self.p0_5]
        for i in range(1, 5):
            if positions[i - 1] - positions[i] <= self.car_length:
                out.append(f"car {i + 1} must start behind car {i} (p0_{i} > p0_{i + 1} + l)")
        return out
