"""An independent implementation of the adaptive-cruise-control plant, integrated with SciPy's
adaptive DOP853, to check the ``ACCPlant`` FMU against (and to write its cross-check reference
file ``fmus/ACCPlant/ACCPlant_ref.csv``).

It shares nothing with the C model but the equations (see :mod:`lbsc_fmi.problems.acc.plant`).
Inputs are held over each communication step, exactly as a co-simulation master holds them.
Regenerate the cross-check reference with ``python -m lbsc_fmi.problems.acc.reference``.
"""

from __future__ import annotations

import numpy as np

from lbsc_fmi.plant import crosscheck
from lbsc_fmi.plant.reference_base import FloatArray, ReferenceResult, simulate_held_inputs
from lbsc_fmi.problems.acc.plant import ACC_INPUTS, ACC_OUTPUTS, MODEL, AccPlantParameters

__all__ = [
    "CROSSCHECK",
    "CROSSCHECK_COLUMNS",
    "acc_outputs",
    "simulate_acc_reference",
]

#: Columns of ``ACCPlant_ref.csv`` after ``time``.
CROSSCHECK_COLUMNS = ("p", "v", "z")


def _force(par: AccPlantParameters, f_w: float) -> float:
    return float(np.clip(f_w, -par.c_d * par.m * par.g, par.c_a * par.m * par.g))


def _rhs(par: AccPlantParameters, x: FloatArray, u: FloatArray) -> FloatArray:
    _, v, _ = x
    drag = par.f0 + par.f1 * v + par.f2 * v**2
    return np.array([v, (_force(par, u[0]) - drag) / par.m, u[1] - v])


def acc_outputs(par: AccPlantParameters, state: FloatArray, u: FloatArray) -> FloatArray:
    """The FMU's ACC_OUTPUTS for a state (p, v, z) and inputs (F_w, v_lead)."""
    dx = _rhs(par, state, u)
    return np.array([*state, dx[1], dx[2], _force(par, u[0])])


def simulate_acc_reference(
    par: AccPlantParameters,
    inputs: FloatArray,
    step: float,
    *,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> ReferenceResult:
    """Integrate over ``len(inputs)`` steps; ``inputs[k]`` = (F_w, v_lead) held over
    ``[k*step, (k+1)*step)``. Outputs at each point use the inputs applying from it (the last
    row reuses the last inputs)."""
    return simulate_held_inputs(
        lambda x, u: _rhs(par, x, u),
        lambda x, u: acc_outputs(par, x, u),
        ACC_OUTPUTS,
        np.array([par.p_init, par.v_init, par.z_init]),
        inputs,
        step,
        rtol=rtol,
        atol=atol,
    )


#: The cross-check case; ``CROSSCHECK.write_reference()`` regenerates ``ACCPlant_ref.csv``.
CROSSCHECK = crosscheck.CrosscheckCase(
    MODEL,
    ACC_INPUTS,
    CROSSCHECK_COLUMNS,
    lambda inputs, h: simulate_acc_reference(AccPlantParameters(), inputs, h),
)


if __name__ == "__main__":
    print(CROSSCHECK.write_reference())
