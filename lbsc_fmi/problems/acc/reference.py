"""An independent implementation of the adaptive-cruise-control plant, integrated with SciPy's
adaptive DOP853, to check the ``ACCPlant`` FMU against (and to write its cross-check reference
file ``fmus/ACCPlant/ACCPlant_ref.csv``).

It shares nothing with the C model but the equations (see :mod:`lbsc_fmi.problems.acc.plant`).
Inputs are held over each communication step, exactly as a co-simulation master holds them.
Regenerate the cross-check reference with ``python -m lbsc_fmi.problems.acc.reference``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from lbsc_fmi._files import atomic_write_text
from lbsc_fmi._resources import fmu_sources_dir
from lbsc_fmi.problems.acc.plant import ACC_INPUTS, ACC_OUTPUTS, MODEL, AccPlantParameters

__all__ = [
    "CROSSCHECK_COLUMNS",
    "AccReferenceResult",
    "acc_outputs",
    "crosscheck_inputs",
    "crosscheck_reference",
    "simulate_acc_reference",
    "write_crosscheck_reference",
]

FloatArray = NDArray[np.float64]

#: Columns of ``ACCPlant_ref.csv`` after ``time``, and its row spacing in communication steps.
CROSSCHECK_COLUMNS = ("p", "v", "z")
CROSSCHECK_EVERY = 25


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


@dataclass(frozen=True)
class AccReferenceResult:
    time: FloatArray  # communication points, n_steps + 1
    outputs: FloatArray  # (n_steps + 1, len(ACC_OUTPUTS)); row k is at time[k] with inputs[k]

    def column(self, name: str) -> FloatArray:
        return self.outputs[:, ACC_OUTPUTS.index(name)]


def simulate_acc_reference(
    par: AccPlantParameters,
    inputs: FloatArray,
    step: float,
    *,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> AccReferenceResult:
    """Integrate over ``len(inputs)`` steps; ``inputs[k]`` = (F_w, v_lead) held over
    ``[k*step, (k+1)*step)``. Outputs at each point use the inputs applying from it (the last
    row reuses the last inputs)."""
    inputs = np.asarray(inputs, dtype=float)
    n = len(inputs)
    time = np.arange(n + 1, dtype=np.float64) * step
    state = np.array([par.p_init, par.v_init, par.z_init])
    rows = np.empty((n + 1, len(ACC_OUTPUTS)))
    for k in range(n):
        u = inputs[k]
        rows[k] = acc_outputs(par, state, u)
        sol = solve_ivp(
            lambda _t, x, u=u: _rhs(par, x, u),
            (time[k], time[k + 1]),
            state,
            method="DOP853",
            rtol=rtol,
            atol=atol,
        )
        state = sol.y[:, -1]
    rows[n] = acc_outputs(par, state, inputs[-1])
    return AccReferenceResult(time=time, outputs=rows)


# ----------------------------------------------------------------------------------------------
# The cross-check case fmus/ACCPlant/ACCPlant_{in.csv, ref.opt, ref.csv}
# ----------------------------------------------------------------------------------------------


def _case_dir() -> Path:
    return fmu_sources_dir() / MODEL


def _read_opt() -> dict[str, float]:
    options = {}
    for line in (_case_dir() / f"{MODEL}_ref.opt").read_text().splitlines():
        if line.strip():
            key, value = line.split(",")
            options[key.strip()] = float(value)
    return options


def crosscheck_inputs() -> tuple[float, FloatArray]:
    """(communication step, inputs held over each step) of the cross-check case: the values
    fmpy's ``simulate_fmu`` applies from ``ACCPlant_in.csv`` before each ``doStep(t_k, h)``
    (by fmpy's own rule, ``Input.interpolate(t_k, after_event=True)``; see fmus/README.md)."""
    from fmpy.simulation import Input
    from fmpy.util import read_csv

    opt = _read_opt()
    table = read_csv(_case_dir() / f"{MODEL}_in.csv")
    values = np.stack([table[name] for name in ACC_INPUTS])
    h = opt["OutputInterval"]  # fmpy's co-simulation communication step
    n = round((opt["StopTime"] - opt["StartTime"]) / h)
    rows = [
        Input.interpolate(
            time=opt["StartTime"] + k * h,
            t=table["time"],
            table=values,
            discrete=False,
            after_event=True,
        )[0]
        for k in range(n)
    ]
    return h, np.array(rows, dtype=np.float64)


def crosscheck_reference() -> FloatArray:
    """(rows, 1 + len(CROSSCHECK_COLUMNS)): time and the states every CROSSCHECK_EVERY steps."""
    h, inputs = crosscheck_inputs()
    ref = simulate_acc_reference(AccPlantParameters(), inputs, h)
    rows = np.arange(0, len(inputs) + 1, CROSSCHECK_EVERY)
    cols = np.array([ACC_OUTPUTS.index(c) for c in CROSSCHECK_COLUMNS])
    return np.column_stack([ref.time[rows], ref.outputs[np.ix_(rows, cols)]])


def write_crosscheck_reference(path: Path | None = None) -> Path:
    path = path or _case_dir() / f"{MODEL}_ref.csv"
    lines = ["time," + ",".join(CROSSCHECK_COLUMNS)]
    lines += [
        ",".join(f"{v:.12g}" if i == 0 else f"{v:.15g}" for i, v in enumerate(row))
        for row in crosscheck_reference()
    ]
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


if __name__ == "__main__":
    print(write_crosscheck_reference())
