"""An independent implementation of the plant equations, integrated with SciPy's adaptive
DOP853, to check the FMU against (and to write the FMU's cross-check reference file).

It shares nothing with the C model but the equations as SPEC states them: car i follows car
i-1; car 1 realizes an acceleration command, cars 2, 3, 5 drive by the optimal-velocity law,
car 4 takes the wheel force u4; every force is saturated to ``[-c_d M g, c_a M g]``.
Inputs are held over each communication step, exactly as a co-simulation master holds them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from lbsc_fmi.plant.parameters import OUTPUTS, PlantParameters

__all__ = ["ReferenceResult", "plant_outputs", "simulate_reference"]

FloatArray = NDArray[np.float64]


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


@dataclass(frozen=True)
class ReferenceResult:
    time: FloatArray  # communication points, n_steps + 1
    outputs: FloatArray  # (n_steps + 1, len(OUTPUTS)); row k is at time[k] with inputs[k]

    def column(self, name: str) -> FloatArray:
        return self.outputs[:, OUTPUTS.index(name)]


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
    inputs = np.asarray(inputs, dtype=float)
    n = len(inputs)
    time = np.arange(n + 1, dtype=np.float64) * step
    state = np.array(
        [
            par.p0_1,
            par.p0_2,
            par.p0_3,
            par.p0_4,
            par.p0_5,
            par.v0_1,
            par.v0_2,
            par.v0_3,
            par.v0_4,
            par.v0_5,
        ]
    )
    rows = np.empty((n + 1, len(OUTPUTS)))
    for k in range(n):
        u = inputs[k]
        rows[k] = plant_outputs(par, state, u)

        def rhs(_t: float, x: FloatArray, u: FloatArray = u) -> FloatArray:
            return np.concatenate([x[5:], _acceleration(par, x[:5], x[5:], u)])

        sol = solve_ivp(rhs, (time[k], time[k + 1]), state, method="DOP853", rtol=rtol, atol=atol)
        state = sol.y[:, -1]
    rows[n] = plant_outputs(par, state, inputs[-1])
    return ReferenceResult(time=time, outputs=rows)
