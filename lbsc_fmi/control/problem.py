"""What a controller needs to know about a plant: the interface every control problem offers.

The library's controllers (LBSC, CBF-CLF-QP, GPAS) are written against this protocol only;
the problems of :mod:`lbsc_fmi.problems` are instances, and
:class:`~lbsc_fmi.control.affine.ControlAffineProblem` is a base to write one from f, g, h, V.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from lbsc_fmi.control.constraints import AffineModel, Barrier, ControlLyapunovFunction

__all__ = ["ControlProblem", "ErrorModel", "model_error"]

FloatArray = NDArray[np.float64]

#: ``error_model(channel, step, features (N, k)) -> mean (N,)``: the learned model error that
#: a rollout adds at prediction step ``step``.
ErrorModel = Callable[[int, int, FloatArray], FloatArray]


class ControlProblem(Protocol):
    """A control-affine plant seen through its measured outputs ``y`` (a flat array)."""

    input_names: tuple[str, ...]
    channel_names: tuple[str, ...]  # learned model-error channels
    barriers: tuple[Barrier, ...]
    clf: ControlLyapunovFunction

    @property
    def error_map(self) -> FloatArray:
        """(q, n) a left inverse of B: channel errors from x' residuals."""
        ...

    u_min: FloatArray  # (m,)
    u_max: FloatArray  # (m,)
    H: FloatArray  # (m, m) input cost of the QP

    def state(self, y: FloatArray) -> FloatArray:
        """The controller's state x from the measured outputs."""
        ...

    def model(self, y: FloatArray) -> AffineModel:
        """The nominal model (f, g, B, J_f) at the measured outputs."""
        ...

    def features(self, t: float, y: FloatArray) -> list[FloatArray]:
        """The GP input of each learned channel at time t."""
        ...

    def measured_derivative(self, y: FloatArray) -> FloatArray:
        """The state derivative x' as measured (e.g. accelerations from the sensors)."""
        ...

    def rollout(
        self,
        t: float,
        y: FloatArray,
        controls: FloatArray,
        dt: float,
        error_model: ErrorModel | None,
    ) -> FloatArray:
        """Predicted states (N, steps + 1, n) for control sequences (N, steps, m)."""
        ...


def model_error(
    problem: ControlProblem, model: AffineModel, y: FloatArray, u: FloatArray
) -> FloatArray:
    """The model error per learned channel: ``B^+ (x'_measured - f - g u)``."""
    error: FloatArray = problem.error_map @ (problem.measured_derivative(y) - model.f - model.g @ u)
    return error
