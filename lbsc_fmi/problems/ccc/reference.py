"""An independent implementation of the CCC plant equations, integrated with SciPy's adaptive
DOP853, to check the ``CCCPlant`` FMU against (and to write its cross-check reference file
``fmus/CCCPlant/CCCPlant_ref.csv``).

It shares nothing with the C model but the equations as SPEC states them: car i follows car
i-1; car 1 realizes an acceleration command, cars 2, 3, 5 drive by the optimal-velocity law,
car 4 takes the wheel force u4; every force is saturated to ``[-c_d M g, c_a M g]``.
Inputs are held over each communication step, exactly as a co-simulation master holds them.
Regenerate the cross-check reference with ``python -m lbsc_fmi.problems.ccc.reference``.
"""

from __future__ import annotations

import numpy as np

from lbsc_fmi.plant import crosscheck
from lbsc_fmi.plant.reference_base import FloatArray, ReferenceResult, simulate_held_inputs
from lbsc_fmi.problems.ccc.plant import CARS, INPUTS, MODEL, OUTPUTS, PlantParameters

__all__ = [
    "CROSSCHECK",
    "CROSSCHECK_COLUMNS",
    "ReferenceResult",
    "plant_outputs",
    "simulate_reference",
]

#: Columns of ``CCCPlant_ref.csv`` after ``time``: the states and the headway.
CROSSCHECK_COLUMNS = (*(f"p{i}" for i in range(1, 6)), *(f"v{i}" for i in range(1, 6)), "headway")


def _forces(par: PlantParameters, p: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
    """Saturated wheel forces of the five cars; ``u`` = (u4, a1_cmd, f_roll, g_dtheta)."""
    u4, a1_cmd, f_roll, g_dtheta = u
    drag = par.f0 + par.f1 * v + par.f2 * v**2
    rolling = f_roll * par.M * par.g
    gap = p[:-1] - p[1:] - par.car_length  # B_i for cars 2..5
    v_opt = np.where(
        gap <= par.B_st,
        0.0,
        np.where(gap >= par.B_go, par.v_max, par.ov_slope * (gap - par.B_st)),
    )
    human = par.k_b * (v_opt - v[1:]) + par.k_p * (v[:-1] - v[1:])
    raw = np.empty(5)
    raw[0] = par.M * (a1_cmd - g_dtheta) + drag[0] + rolling
    raw[1:] = human
    raw[3] = u4
    return np.clip(raw, -par.c_d * par.M * par.g, par.c_a * par.M * par.g)


def _acceleration(par: PlantParameters, p: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
    force = _forces(par, p, v, u)
    drag = par.f0 + par.f1 * v + par.f2 * v**2
    return (force - drag - u[2] * par.M * par.g) / par.M + u[3]


def plant_outputs(par: PlantParameters, state: FloatArray, u: FloatArray) -> FloatArray:
    """The FMU's OUTPUTS vector for a state (p1..p5, v1..v5) and inputs."""
    p, v = state[:5], state[5:]
    force = _forces(par, p, v, u)
    acc = _acceleration(par, p, v, u)
    headway = p[2] - p[3] - par.car_length
    return np.concatenate([p, v, acc, force, [headway]])


def _derivative(par: PlantParameters, x: FloatArray, u: FloatArray) -> FloatArray:
    return np.concatenate([x[5:], _acceleration(par, x[:5], x[5:], u)])


def simulate_reference(
    par: PlantParameters,
    inputs: FloatArray,
    step: float,
    *,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> ReferenceResult:
    """Integrate over ``len(inputs)`` steps; ``inputs[k]`` = (u4, a1_cmd, f_roll, g_dtheta)
    held over ``[k*step, (k+1)*step)``. Outputs at each point use the inputs applying from
    it (the last row reuses the last inputs)."""
    positions = [getattr(par, f"p0_{i}") for i in CARS]
    state = np.array([*positions, *(getattr(par, f"v0_{i}") for i in CARS)])
    return simulate_held_inputs(
        lambda x, u: _derivative(par, x, u),
        lambda x, u: plant_outputs(par, x, u),
        OUTPUTS,
        state,
        inputs,
        step,
        rtol=rtol,
        atol=atol,
    )


#: The cross-check case; ``CROSSCHECK.write_reference()`` regenerates ``CCCPlant_ref.csv``.
CROSSCHECK = crosscheck.CrosscheckCase(
    MODEL,
    INPUTS,
    CROSSCHECK_COLUMNS,
    lambda inputs, h: simulate_reference(PlantParameters(), inputs, h),
)


if __name__ == "__main__":
    print(CROSSCHECK.write_reference())
