"""The integration the problems' independent plant models share: SciPy's adaptive DOP853 with
the inputs held over each communication step, exactly as a co-simulation master holds them."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

__all__ = ["FloatArray", "ReferenceResult", "simulate_held_inputs"]

FloatArray = NDArray[np.float64]

#: ``(state, inputs) -> array``: the state derivative or the FMU's output vector.
StateFunction = Callable[[FloatArray, FloatArray], FloatArray]


@dataclass(frozen=True)
class ReferenceResult:
    time: FloatArray  # communication points, n_steps + 1
    outputs: FloatArray  # (n_steps + 1, len(names)); row k is at time[k] with inputs[k]
    names: tuple[str, ...]  # the FMU's output names, in the columns' order

    def column(self, name: str) -> FloatArray:
        return self.outputs[:, self.names.index(name)]


def simulate_held_inputs(
    derivative: StateFunction,
    outputs: StateFunction,
    names: Sequence[str],
    state: FloatArray,
    inputs: FloatArray,
    step: float,
    *,
    rtol: float,
    atol: float,
) -> ReferenceResult:
    """Integrate from ``state`` over ``len(inputs)`` steps, ``inputs[k]`` held over
    ``[k*step, (k+1)*step)``. Outputs at each point use the inputs applying from it (the last
    row reuses the last inputs)."""
    inputs = np.asarray(inputs, dtype=float)
    n = len(inputs)
    time = np.arange(n + 1, dtype=np.float64) * step
    rows = np.empty((n + 1, len(names)))
    for k in range(n):
        u = inputs[k]
        rows[k] = outputs(state, u)
        sol = solve_ivp(
            lambda _t, x, u=u: derivative(x, u),
            (time[k], time[k + 1]),
            state,
            method="DOP853",
            rtol=rtol,
            atol=atol,
        )
        state = sol.y[:, -1]
    rows[n] = outputs(state, inputs[-1])
    return ReferenceResult(time=time, outputs=rows, names=tuple(names))
